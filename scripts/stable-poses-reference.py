#!/usr/bin/env python3
"""trimesh's stable poses of the scanned stones, for tests/it/scanned.rs.

Run with trimesh 5.2.5 (`pip install trimesh==5.2.5 numpy scipy networkx`):
    python3 scripts/stable-poses-reference.py ../shared/fixtures/scanned > tests/data/stable-poses-trimesh.json
Each closed stone is loaded as written (process=False); its centre of mass
is trimesh's (uniform density). For each pose: the outward normal of the
face it rests on (the file's axes) and its probability, most probable first.
"""
import json
import sys

import numpy as np
import trimesh

STONES = ["stone_AAA.ply", "stone_E34_mm.ply", "slab_A0_mm.ply", "stone_0.ply",
          "foundation.ply"]

out = {"trimesh": trimesh.__version__, "stones": {}}
for name in STONES:
    m = trimesh.load(f"{sys.argv[1]}/{name}", process=False)
    assert m.is_watertight, name
    transforms, probs = trimesh.poses.compute_stable_poses(m)
    # The pose's rotation has rows x, y, z with z = -normal.
    out["stones"][name] = [
        {"normal": (-np.asarray(t)[2, :3]).tolist(), "probability": float(p)}
        for t, p in zip(transforms, probs)
    ]
json.dump(out, sys.stdout, indent=1)
print()
