"""A robot's placement error from Python: the environment's model
(``placement_noise``), its executed error in ``info``, the same seed the
same noisy episode, bad models refused by value; the robust planner on an
environment and a scene, and evaluations under error."""

import math

import gymnasium
import numpy as np
import pytest

import drystack

NOISE = (0.008, 0.052, 0.0)


def episode(seed, **options):
    env = gymnasium.make("drystack/Stack-v0", episode_length=3, physics="fast", **options)
    env.reset(seed=seed)
    out = []
    for a in (40 * 97 + 40, 46 * 97 + 46, 52 * 97 + 52):
        obs, reward, _terminated, _truncated, info = env.step(a)
        out.append((info.get("placement_error"), reward, info["iou"], info["ad"], obs["overhead"].copy()))
    return out


def test_the_environments_error_is_drawn_per_step_and_repeats_with_its_seed():
    a, b, c = (
        episode(5, placement_noise=NOISE),
        episode(5, placement_noise=NOISE),
        episode(6, placement_noise=NOISE),
    )
    for x, y in zip(a, b):
        assert x[0] == y[0] and x[1:4] == y[1:4]
        assert np.array_equal(x[4], y[4])
    errors = [x[0] for x in a]
    assert all(set(e) == {"dx", "dy", "dyaw", "tilt", "tilt_axis"} for e in errors)
    assert all(e["tilt"] == 0.0 and abs(e["dx"]) < 0.05 for e in errors)
    assert errors[0] != c[0][0]
    exact = episode(5)
    assert all(x[0] is None for x in exact)


def test_bad_models_are_refused_naming_the_value():
    for bad, named in [
        ((math.nan, 0.0), "NaN"),
        ((0.0, -0.1), "-0.1"),
        ((0.0, 0.0, 1.0), "45"),
        ((0.008,), "tuple"),
    ]:
        with pytest.raises(drystack.InvalidArgumentError, match=named):
            drystack.StackEnv(placement_noise=bad)
    with pytest.raises(drystack.InvalidArgumentError, match="tenth of the site"):
        drystack.StackEnv(placement_noise=(0.06, 0.0))


def test_the_vector_environment_draws_each_episodes_own_errors():
    vec = drystack.VecStackEnv(2, episode_length=2, physics="fast", placement_noise=NOISE)
    vec.reset(seed=7)
    actions = np.array([40 * 97 + 40, 50 * 97 + 50])
    obs, *_ = vec.step(actions)
    for k in range(2):
        single = gymnasium.make("drystack/Stack-v0", episode_length=2, physics="fast", placement_noise=NOISE)
        single.reset(seed=7 + k)
        alone, *_ = single.step(int(actions[k]))
        assert np.array_equal(obs["overhead"][k], alone["overhead"])


def test_the_robust_planner_samples_the_environments_model_or_its_own():
    env = gymnasium.make("drystack/Stack-v0", episode_length=3, placement_noise=NOISE)
    env.reset(seed=3)
    options = {"candidates": 1, "yaws": 2, "noise_samples": 3, "screen_samples": 0, "screen_keep": 0}
    planner = drystack.Planner("lookahead-robust", seed=1, **options)
    assert planner.policy == "lookahead-robust"
    assert planner.options["noise_samples"] == 3 and planner.options["risk"] == 1.0
    plan = planner.plan(env)
    mean, std, samples = plan["spread"]
    assert samples == 3 and std >= 0.0
    assert plan["score"] == pytest.approx(mean - std)
    # Where execution is exact, the planner's own model.
    exact = gymnasium.make("drystack/Stack-v0", episode_length=3)
    exact.reset(seed=3)
    assert drystack.Planner("lookahead-robust", **options).plan(exact)["spread"] is None
    own = drystack.Planner("lookahead-robust", noise=NOISE, **options).plan(exact)
    assert own["spread"][2] == 3
    with pytest.raises(drystack.InvalidArgumentError, match="noise"):
        drystack.Planner("lookahead-robust", noise=(0.0, -1.0))
    with pytest.raises(drystack.InvalidArgumentError, match="jitter"):
        drystack.Planner("lookahead-robust", jitter=2)


def test_a_scene_plans_for_its_robot_and_takes_the_measured_pose():
    scene = drystack.Scene(placement_noise=NOISE)
    scene.set_goal(0.15, 0.10, 0.30, 0.35)
    rock = drystack.Rock.standard(5001)
    plan = scene.plan(
        [rock],
        policy="lookahead-robust",
        candidates=1,
        yaws=2,
        noise_samples=2,
        screen_samples=0,
        screen_keep=0,
    )
    assert plan["spread"][2] == 2
    rest = plan["predicted_rest"]
    scene.add_rock(rock, rest["position"], rest["orientation"])
    moved = list(rest["position"])
    moved[0] += 0.002
    scene.set_pose(0, moved, rest["orientation"])
    with pytest.raises(drystack.InvalidArgumentError, match="not in the scene"):
        scene.set_pose(3, moved, rest["orientation"])


def test_evaluations_under_error_repeat_and_differ_from_exact_placing():
    noisy = drystack.evaluate("cross-correlation", episodes=2, seed=4, physics="fast", placement_noise=NOISE)
    again = drystack.evaluate("cross-correlation", episodes=2, seed=4, physics="fast", placement_noise=NOISE)
    exact = drystack.evaluate("cross-correlation", episodes=2, seed=4, physics="fast")

    def iou(ev):
        return [e["iou"] for e in ev.episodes["cross-correlation"]]

    assert iou(noisy) == iou(again)
    assert iou(noisy) != iou(exact)
