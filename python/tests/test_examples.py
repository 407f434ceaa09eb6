"""The Python examples run (short settings) and give what they print."""

import importlib.util
import pathlib

import drystack

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_episode_example():
    info = load("episode").main(["--policy", "cross-correlation", "--rocks", "3", "--physics", "fast"])
    assert info["t"] == 3 and 0.0 < info["iou"] <= 1.0


def test_the_episode_example_with_the_planner():
    info = load("episode").main(
        ["--policy", "lookahead", "--rocks", "2", "--physics", "fast", "--candidates", "1", "--yaws", "2"]
    )
    assert info["t"] == 2 and 0.0 < info["iou"] <= 1.0


def test_the_scene_planner_example():
    scene = load("scene_planner").main(["--rocks", "2", "--candidates", "1", "--yaws", "2"])
    assert scene.rock_count == 2 and scene.iou() > 0.0


def test_the_vector_example():
    assert load("vector_random").main(["--envs", "2", "--steps", "6"]) == 2
    assert isinstance(drystack.VecStackEnv(1), drystack.VecStackEnv)
