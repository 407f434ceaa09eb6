"""Stable-Baselines3's PPO on drystack/Stack-v0: a smoke run.

    python examples/python/sb3_ppo.py --steps 2048

SB3's ``MultiInputPolicy`` takes the observation dict as it is (the maps
flattened and concatenated by its CombinedExtractor); the action is the
flat placement, Discrete(9409). The fast physics by default; --physics
exact for the thesis's.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import drystack  # noqa: F401  registers drystack/Stack-v0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2048)
    ap.add_argument("--envs", type=int, default=2)
    ap.add_argument("--n-steps", type=int, default=128, help="steps per environment per update")
    ap.add_argument("--episode-length", type=int, default=10)
    ap.add_argument("--physics", default="fast")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env_kwargs = {"physics": args.physics, "episode_length": args.episode_length}
    env = make_vec_env("drystack/Stack-v0", n_envs=args.envs, seed=args.seed, env_kwargs=env_kwargs)
    model = PPO("MultiInputPolicy", env, n_steps=args.n_steps, batch_size=64, n_epochs=1,
                policy_kwargs={"net_arch": [64]}, seed=args.seed, verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    wall = time.perf_counter() - t0
    steps = model.num_timesteps
    # One greedy episode of what it learned.
    one = gymnasium.make("drystack/Stack-v0", **env_kwargs)
    obs, info = one.reset(seed=1)
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = one.step(int(action))
        done = terminated or truncated
    print(f"sb3_ppo: {steps} environment steps on {args.envs} environments in {wall:.1f} s "
          f"({steps / wall:.1f} steps/s); a greedy episode's IoU_T {info['iou']:.3f}")


if __name__ == "__main__":
    main()
