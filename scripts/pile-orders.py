#!/usr/bin/env python3
"""The pile's own order against shuffled given orders of the same stones.

For each of N shuffles (seeded), the stones are built once in the shuffled
order (`drystack wall --rocks ...`) and once as a pile listed in that order
(`drystack wall --pile ...`), with the same site, ground, goal (sized to the
stones: the same for every order) and placement error. Prints each pair and
the paired mean difference of the wall's IoU and AD with its standard error,
and the contact graph's figures. Extra arguments go to both commands.

    scripts/pile-orders.py --shuffles 10 --stones DIR_OR_FILES... \
        [-- --ground landscape_a.ply --placement-noise 4mm,2deg]
"""

import argparse
import json
import math
import pathlib
import random
import statistics
import subprocess
import sys


def stones_of(args):
    files = []
    for a in args:
        p = pathlib.Path(a)
        if p.is_dir():
            files += sorted(f for f in p.iterdir() if f.suffix.lower() in (".ply", ".obj", ".stl"))
        else:
            files.append(p)
    return files


def run(binary, flag, files, extra):
    cmd = [binary, "wall", flag, *map(str, files), "--json", *extra]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    lines = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
    return lines[:-1], lines[-1]


def paired(a, b):
    d = [x - y for x, y in zip(a, b)]
    m = statistics.fmean(d)
    se = statistics.stdev(d) / math.sqrt(len(d)) if len(d) > 1 else float("nan")
    return m, se


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stones", nargs="+", required=True)
    ap.add_argument("--shuffles", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--binary", default="target/release/drystack")
    ap.add_argument("extra", nargs="*", help="arguments for both commands, after --")
    a = ap.parse_args()
    files = stones_of(a.stones)
    rng = random.Random(a.seed)
    rows = []
    print(f"{'k':>2} {'given IoU':>9} {'AD':>6} {'group':>5} {'pile IoU':>9} {'AD':>6} {'group':>5} {'median s':>8}  pile order")
    for k in range(a.shuffles):
        order = files[:]
        rng.shuffle(order)
        _, given = run(a.binary, "--rocks", order, a.extra)
        stones, pile = run(a.binary, "--pile", order, a.extra)
        rows.append((given, pile))
        picked = " ".join(str(s["pile_index"]) for s in stones)
        print(
            f"{k:>2} {given['iou']:>9.4f} {given['ad']:>6.3f} {given['largest_group']:>5} "
            f"{pile['iou']:>9.4f} {pile['ad']:>6.3f} {pile['largest_group']:>5} "
            f"{pile['decision_median_s']:>8.2f}  {picked}",
            flush=True,
        )
    for key in ("iou", "ad"):
        m, se = paired([p[key] for _, p in rows], [g[key] for g, _ in rows])
        g = statistics.fmean(g[key] for g, _ in rows)
        p = statistics.fmean(p[key] for _, p in rows)
        print(f"{key}: given {g:.4f}, pile {p:.4f}, pile − given {m:+.4f} ± {se:.4f} (t {m / se if se else float('nan'):.1f})")
    groups = [p["largest_group"] for _, p in rows]
    print(f"pile largest group: min {min(groups)}, mean {statistics.fmean(groups):.2f} of {len(files)}")
    medians = sorted(p["decision_median_s"] for _, p in rows)
    print(f"pile decision median over runs: {statistics.median(medians):.2f} s (runs' medians {medians[0]:.2f}–{medians[-1]:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
