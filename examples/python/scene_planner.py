"""A controller's loop: the scene it has built, the rock in its gripper, and
the planner's answer (where to release it), as a robot would call it.

    python examples/python/scene_planner.py [--rocks 4] [--candidates 2] [--yaws 4]
"""

import argparse

import drystack


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rocks", type=int, default=4)
    p.add_argument("--candidates", type=int, default=2)
    p.add_argument("--yaws", type=int, default=4)
    a = p.parse_args(argv)
    scene = drystack.Scene(physics="exact")
    scene.set_goal(0.125, 0.2, 0.375, 0.3)
    for k in range(a.rocks):
        rock = drystack.Rock.standard(4950 + k)
        placed = scene.plan([rock], candidates=a.candidates, yaws=a.yaws)
        rest = placed["predicted_rest"]
        # The robot releases the rock at placed["position"] / ["orientation"];
        # here the planner's own prediction stands in for the measured rest.
        scene.add_rock(rock, rest["position"], rest["orientation"])
        x, y, z = placed["position"]
        print(
            f"rock {k}: release at ({x:.3f}, {y:.3f}, {z:.3f}) m, yaw {placed['yaw']:.2f} rad; "
            f"predicted IoU {placed['predicted_iou']:.3f}"
        )
    print(f"{scene.rock_count} rocks built, IoU {scene.iou():.3f}")
    return scene


if __name__ == "__main__":
    main()
