"""RLlib's PPO on drystack/Stack-v0 with several env runners: a smoke run.

    python examples/python/rllib_ppo.py --steps 2000 --env-runners 2

The maps are flattened into one vector (Gymnasium's FlattenObservation)
for RLlib's default fully connected network; the action is the flat
placement, Discrete(9409). Each env runner is a Ray actor with its own
environment (the fast physics by default; --physics exact for the
thesis's). On a cluster: ``ray start --head`` on one node, ``ray start
--address HEAD:6379`` on the others (each with drystack installed), then
the same command with ``--address auto``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import ray
from gymnasium.wrappers import FlattenObservation
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.tune.registry import register_env


def make_env(config: dict):
    import drystack  # noqa: F401  registers drystack/Stack-v0 in the runner's process

    return FlattenObservation(gymnasium.make("drystack/Stack-v0", **config))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2000, help="environment steps to sample in all")
    ap.add_argument("--env-runners", type=int, default=2)
    ap.add_argument("--batch", type=int, default=200, help="train batch per iteration, steps")
    ap.add_argument("--episode-length", type=int, default=10)
    ap.add_argument("--physics", default="fast")
    ap.add_argument("--address", default=None, help='a running cluster ("auto"); default: a local Ray')
    args = ap.parse_args()
    if args.address is None:
        ray.init(num_cpus=args.env_runners + 1, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=args.address, log_to_driver=False)
    register_env("drystack-flat", make_env)
    config = (
        PPOConfig()
        .environment("drystack-flat", env_config={"physics": args.physics, "episode_length": args.episode_length})
        .env_runners(num_env_runners=args.env_runners, rollout_fragment_length="auto")
        .training(train_batch_size_per_learner=args.batch, minibatch_size=min(100, args.batch), num_epochs=1, lr=3e-4)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64]))
    )
    algo = config.build_algo()
    t0 = time.perf_counter()
    sampled, result = 0, {}
    while sampled < args.steps:
        result = algo.train()
        runners = result.get("env_runners", {})
        sampled = int(runners.get("num_env_steps_sampled_lifetime", sampled))
        ret = runners.get("episode_return_mean", float("nan"))
        print(f"iteration {result.get('training_iteration')}: {sampled} steps, "
              f"episode return mean {ret:.3f}, {sampled / (time.perf_counter() - t0):.1f} steps/s", flush=True)
    wall = time.perf_counter() - t0
    print(f"rllib_ppo: {sampled} environment steps on {args.env_runners} env runners in {wall:.1f} s "
          f"({sampled / wall:.1f} steps/s)")
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
