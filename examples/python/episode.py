"""One episode of a policy in the Gymnasium environment, with its IoU and AD.

    python examples/python/episode.py [--policy learned] [--seed 1] [--rocks 30] [--physics exact]

A planner's name (lookahead, lookahead-learned) runs drystack.Planner, which
simulates each decision's proposals (--candidates at each of --yaws yaws).
"""

import argparse

import gymnasium

import drystack


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", default="learned",
                   help="learned, cross-correlation, random-goal, random, lookahead, lookahead-learned")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rocks", type=int, default=30, help="rocks in the episode, T")
    p.add_argument("--physics", default="exact", choices=["exact", "fast"])
    p.add_argument("--candidates", type=int, default=6, help="the planner's proposals per yaw")
    p.add_argument("--yaws", type=int, default=8, help="the planner's yaws")
    a = p.parse_args(argv)
    env = gymnasium.make("drystack/Stack-v0", episode_length=a.rocks, physics=a.physics)
    planner = None
    if a.policy.startswith("lookahead"):
        # drystack evaluate seeds the planner with the episode's seed.
        planner = drystack.Planner(a.policy, seed=a.seed, candidates=a.candidates, yaws=a.yaws)
    else:
        policy = drystack.policy(a.policy, a.seed)
    obs, info = env.reset(seed=a.seed)
    while True:
        if planner is None:
            action, yaw = policy.act(obs)
            obs, reward, terminated, truncated, info = env.unwrapped.step_with_yaw(action, yaw)
        else:
            obs, reward, terminated, truncated, info, plan = planner.step(env)
            action, yaw = plan["action"], plan["yaw"]
        print(f"t {info['t']:2d}: action {action:4d}, yaw {yaw:5.2f} rad, IoU {info['iou']:.3f}, AD {info['ad']:.3f}")
        if terminated or truncated:
            break
    print(f"{a.policy}: IoU_{info['t']} {info['iou']:.3f}, AD_{info['t']} {info['ad']:.3f}")
    return info


if __name__ == "__main__":
    main()
