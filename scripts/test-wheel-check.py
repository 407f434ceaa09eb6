"""Run by scripts/test-wheel.sh inside a mount namespace where the system's
Bullet libraries are masked: the installed wheel must load its own copies
and give the command line's episodes (EXPECTED: `drystack evaluate --json`
lines for POLICIES), bit for bit."""

import ctypes
import json
import os
import sys

try:
    ctypes.CDLL("/usr/lib/x86_64-linux-gnu/libBulletDynamics-float64.so.3.24")
    sys.exit("test-wheel: the system Bullet is still readable")
except OSError:
    pass

import drystack

evaluation = drystack.evaluate(os.environ["POLICIES"], episodes=2, seed=1)
with open("/proc/self/maps") as f:
    maps = f.read()
bullet = sorted({line.split()[-1] for line in maps.splitlines() if "libBulletDynamics" in line})
assert bullet and all("drystack.libs" in p for p in bullet), bullet
assert "site-packages" in drystack.__file__, drystack.__file__
for line in os.environ["EXPECTED"].splitlines():
    cli = json.loads(line)
    ours = evaluation.report(cli["policy"])
    for key in ("iou", "ad"):
        assert ours[key]["mean"] == cli[key]["mean"], (cli["policy"], key, ours[key], cli[key])
    print(f"{cli['policy']}: IoU_30 {ours['iou']['mean']!r}, AD_30 {ours['ad']['mean']!r}, as the CLI's")
print(f"test-wheel: drystack from {os.path.dirname(drystack.__file__)}, Bullet from {bullet[0]}")
