#!/usr/bin/env python3
"""Independent mass properties of the scanned stones, for tests/it/scanned.rs.

Run with trimesh 5.2.5 (`pip install trimesh==5.2.5 numpy scipy networkx`):
    python3 scripts/scanned-reference.py ../shared/fixtures/scanned > tests/data/scanned-trimesh.json
Each closed stone is loaded as written (process=False), scaled to metres by
its file's units, and given a density of 2 700 kg/m³.
"""
import json
import sys

import numpy as np
import trimesh

UNITS = {"stone_AAA.ply": 1.0, "stone_E34_mm.ply": 1e-3, "slab_A0_mm.ply": 1e-3,
         "stone_0.ply": 1.0, "foundation.ply": 1.0}

out = {"trimesh": trimesh.__version__, "density": 2700.0, "stones": {}}
for name, scale in UNITS.items():
    m = trimesh.load(f"{sys.argv[1]}/{name}", process=False)
    m.apply_scale(scale)
    assert m.is_watertight, name
    m.density = 2700.0
    out["stones"][name] = {
        "metres_per_unit": scale,
        "extents": m.extents.tolist(),
        "volume": m.volume,
        "hull_ratio": m.volume / m.convex_hull.volume,
        "mass": m.mass,
        "com": m.center_mass.tolist(),
        "principal_inertia": sorted(np.linalg.eigvalsh(m.moment_inertia).tolist()),
    }
print(json.dumps(out, indent=1))
