"""Random play in the vector environment: N environments
stepped at once on Rust threads, with Gymnasium's autoreset.

    python examples/python/vector_random.py [--envs 4] [--steps 20] [--physics fast]
"""

import argparse

import numpy as np

import drystack


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--physics", default="fast", choices=["exact", "fast"])
    a = p.parse_args(argv)
    envs = drystack.VecStackEnv(a.envs, episode_length=5, physics=a.physics)
    obs, info = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    finished = 0
    for _ in range(a.steps):
        actions = rng.integers(0, 97 * 97, size=a.envs)
        obs, rewards, terminated, truncated, info = envs.step(actions)
        finished += int((terminated | truncated).sum())
    print(f"{a.envs} environments, {a.steps} steps: {finished} episodes ended; IoU now {np.round(info['iou'], 3)}")
    return finished


if __name__ == "__main__":
    main()
