"""The thesis's Table 1 as Ray tasks: drystack.ray.evaluate.

    python examples/python/ray_evaluate.py --episodes 100 --workers 2

prints the table `drystack evaluate --episodes 100 --seed 1` prints (the
same IoU_30 and AD_30 to the last digit; the timings are per core). On a
cluster: ``ray start --head`` on one node, ``ray start --address
HEAD:6379`` on the others, each with drystack installed (``pip install
./python[ray]``), then this script with ``--address auto`` and as many
workers as the cluster has cores.
"""

from __future__ import annotations

import argparse
import time

from drystack import ray as dray


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="random,random-goal,cross-correlation")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rocks", default="test")
    ap.add_argument("--physics", default="exact")
    ap.add_argument("--workers", type=int, default=None, help="tasks at once (default: every CPU)")
    ap.add_argument("--address", default=None, help='a running cluster ("auto"); default: a local Ray')
    args = ap.parse_args()
    t0 = time.perf_counter()
    result = dray.evaluate(args.policy, episodes=args.episodes, seed=args.seed, rocks=args.rocks,
                           physics=args.physics, workers=args.workers, address=args.address)
    print(result.table, end="")
    print(f"ray_evaluate: {args.episodes} episodes per policy in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
