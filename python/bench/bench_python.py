"""make bench-python: what Python costs and what threads and Ray give.

1. The Python step against the Rust step: the same recorded episodes
   (random-goal's actions) stepped through ``drystack.StackEnv.step`` and
   through the Rust ``StackEnv::step`` alone (timed inside Rust), in
   rounds where each goes first in turn; the ratio of the medians.
2. The GIL released: two threads each stepping an environment of their own
   against one thread stepping one, in steps per second.
3. Ray: ``drystack.ray.evaluate`` with 1 and 2 workers (when Ray is
   installed), its table checked equal to the one of ``drystack.evaluate``.

Numbers are printed, not asserted: the machines are shared.
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time

import drystack
from drystack import _drystack


def recorded_actions(seed: int, episodes: int, physics: str) -> list:
    env, policy = drystack.StackEnv(physics=physics), drystack.policy("random-goal", seed)
    actions = []
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        while True:
            action, _ = policy.act(obs)
            actions.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    return actions


def python_step_seconds(actions: list, seed: int, physics: str) -> float:
    env, episode = drystack.StackEnv(physics=physics), seed
    env.reset(seed=episode)
    total = 0.0
    for a in actions:
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        total += time.perf_counter() - t0
        if terminated or truncated:
            episode += 1
            env.reset(seed=episode)
    return total


def stepping(actions: list, seed: int, physics: str) -> None:
    env = drystack.Env(physics=physics)
    episode = seed
    env.reset(episode)
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            episode += 1
            env.reset(episode)


def threads_wall(n: int, actions: list, seed: int, physics: str) -> float:
    workers = [threading.Thread(target=stepping, args=(actions, seed + 100 * k, physics)) for k in range(n)]
    t0 = time.perf_counter()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=3, help="episodes recorded for the step timings")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds of Rust and Python steps")
    ap.add_argument("--physics", default="exact")
    ap.add_argument("--ray-episodes", type=int, default=16, help="episodes per Ray evaluation (0: skip)")
    ap.add_argument("--only-ray", action="store_true", help="skip the step and thread timings")
    args = ap.parse_args()
    seed = 11
    rows = [] if args.only_ray else step_rows(args, seed)
    ray_rows(args, rows)
    width = max(len(k) for k, _ in rows)
    print(f"{'measure':<{width}}  value")
    for k, v in rows:
        print(f"{k:<{width}}  {v}")


def step_rows(args, seed: int) -> list:
    actions = recorded_actions(seed, args.episodes, args.physics)
    rust, python = [], []
    for k in range(args.rounds):
        # Each goes first in every other round, so that neither gains from its place.
        if k % 2 == 0:
            rust.append(_drystack.rust_step_seconds(actions, seed, args.physics))
            python.append(python_step_seconds(actions, seed, args.physics))
        else:
            python.append(python_step_seconds(actions, seed, args.physics))
            rust.append(_drystack.rust_step_seconds(actions, seed, args.physics))
    r, p = statistics.median(rust), statistics.median(python)
    rows = [
        ("steps timed per round", f"{len(actions)} ({args.episodes} episodes, {args.physics})"),
        ("Rust StackEnv::step, median per step", f"{r / len(actions) * 1e3:.3f} ms"),
        ("Python StackEnv.step, median per step", f"{p / len(actions) * 1e3:.3f} ms"),
        ("Python / Rust", f"{p / r:.4f}"),
    ]
    one = statistics.median(threads_wall(1, actions, seed, args.physics) for _ in range(3))
    two = statistics.median(threads_wall(2, actions, seed, args.physics) for _ in range(3))
    rows += [
        ("1 thread, steps/s", f"{len(actions) / one:.1f}"),
        ("2 threads (an env each), steps/s", f"{2 * len(actions) / two:.1f}"),
        ("2 threads / 1 thread", f"{2 * one / two:.2f}"),
    ]
    return rows


def ray_rows(args, rows: list) -> None:
    if args.ray_episodes > 0:
        try:
            import ray
        except ImportError:
            ray = None
        if ray is None:
            rows.append(("Ray", "not installed (pip install './python[ray]')"))
        else:
            from drystack import ray as dray

            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            policy = "cross-correlation"
            t0 = time.perf_counter()
            here = drystack.evaluate(policy, episodes=args.ray_episodes, seed=1, threads=1)
            rows.append((f"drystack.evaluate, 1 thread: {args.ray_episodes} episodes", f"{time.perf_counter() - t0:.2f} s"))
            dray.evaluate(policy, episodes=2, seed=1, workers=2, progress=False)  # warm the workers
            walls = {}
            for w in (1, 2):
                t0 = time.perf_counter()
                got = dray.evaluate(policy, episodes=args.ray_episodes, seed=1, workers=w, progress=False)
                walls[w] = time.perf_counter() - t0
                same = [r["iou"] for r in got.reports] == [r["iou"] for r in here.reports]
                rows.append((f"Ray, {w} worker(s): {args.ray_episodes} episodes", f"{walls[w]:.2f} s, table {'equal' if same else 'DIFFERENT'}"))
            rows.append(("Ray, 2 workers / 1 worker", f"{walls[1] / walls[2]:.2f}"))
            ray.shutdown()


if __name__ == "__main__":
    main()
