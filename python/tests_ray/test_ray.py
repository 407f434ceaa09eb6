"""drystack.ray: evaluations and labels as Ray tasks give what the command
line gives, and the RLlib and Stable-Baselines3 examples run."""

import json
import pathlib
import subprocess
import sys

import pytest

import drystack
from drystack import ray as dray

import cli

ROOT = pathlib.Path(__file__).resolve().parents[2]


def rows(table):
    lines = table[table.index("policy "):].splitlines()[1:]
    end = next(i for i, l in enumerate(lines) if l.startswith("mean"))
    return [line.split()[:7] for line in lines[:end]]


def test_ray_evaluate_gives_drystack_evaluate_s_table(ray_local):
    args = ("--policy", "random-goal,cross-correlation", "--episodes", "3", "--seed", "2")
    expected = [json.loads(l) for l in cli.run("evaluate", "--json", *args).splitlines() if l.startswith("{")]
    got = dray.evaluate("random-goal,cross-correlation", episodes=3, seed=2, workers=2, progress=False)
    assert rows(got.table) == rows(cli.run("evaluate", *args))
    for ours, theirs in zip(got.reports, expected):
        for key in ("policy", "episodes", "iou", "ad", "truncated_episodes"):
            assert ours[key] == theirs[key], key
    # Chunks of two episodes, one worker: the same.
    again = dray.evaluate("cross-correlation", episodes=3, seed=2, workers=1, chunk=2, progress=False)
    assert again.report("cross-correlation")["iou"] == got.report("cross-correlation")["iou"]
    assert [e["iou"] for e in again.episodes["cross-correlation"]] == [
        e["iou"] for e in got.episodes["cross-correlation"]
    ]


def test_ray_evaluate_of_the_planner_is_drystack_evaluate_s(ray_local):
    planner = {"candidates": 1, "yaws": 2}
    here = drystack.evaluate("lookahead", episodes=2, seed=3, planner=planner)
    there = dray.evaluate("lookahead", episodes=2, seed=3, planner=planner, workers=2, progress=False)
    for key in ("iou", "ad", "prediction", "planner"):
        assert there.reports[0][key] == here.reports[0][key], key
    assert there.reports[0]["planner"]["candidates"] == 1


def test_ray_labels_are_drystack_label_s_and_resume(ray_local, tmp_path):
    ours, theirs = tmp_path / "ours", tmp_path / "theirs"
    cli.run("label", "--out", str(theirs), "--episodes", "3", "--seed", "5", "--rocks", "train",
            "--episode-length", "3", "--physics", "fast", "--candidates", "2", "--yaws", "2")
    kw = dict(seed=5, rocks="train", episode_length=3, physics="fast",
              planner={"candidates": 2, "yaws": 2}, workers=2, progress=False)
    done = dray.label(str(ours), 3, **kw)
    assert (done["shards"], done["made"], done["states"]) == (3, 3, 9)
    names = sorted(p.name for p in theirs.iterdir())
    assert sorted(p.name for p in ours.iterdir()) == names
    for name in names:
        assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name
    # A lost shard is made again, and only it.
    (ours / "shard-000001.dsl").unlink()
    again = dray.label(str(ours), 3, **kw)
    assert (again["made"], again["shards"]) == (1, 3)
    assert (ours / "shard-000001.dsl").read_bytes() == (theirs / "shard-000001.dsl").read_bytes()
    # Other settings in the same folder are refused.
    with pytest.raises(drystack.InvalidArgumentError, match="other settings"):
        dray.label(str(ours), 3, **dict(kw, seed=6))


def test_bad_ray_calls_are_refused(ray_local):
    with pytest.raises(drystack.InvalidArgumentError, match="workers"):
        dray.evaluate("random", episodes=1, workers=0)
    with pytest.raises(drystack.InvalidArgumentError, match="chunk"):
        dray.evaluate("random", episodes=1, chunk=0)
    with pytest.raises(drystack.InvalidArgumentError, match="unknown policy"):
        dray.evaluate("nonsense", episodes=1, progress=False)


def example(name, *args):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "python" / name), *args],
                         check=True, capture_output=True, text=True, timeout=600)
    return out.stdout


def test_the_rllib_example_trains_with_two_env_runners():
    out = example("rllib_ppo.py", "--steps", "400", "--env-runners", "2")
    last = out.strip().splitlines()[-1]
    assert last.startswith("rllib_ppo: ") and "on 2 env runners" in last
    assert int(last.split()[1]) >= 400


def test_the_sb3_example_trains():
    out = example("sb3_ppo.py", "--steps", "256")
    last = out.strip().splitlines()[-1]
    assert last.startswith("sb3_ppo: ")
    assert int(last.split()[1]) >= 256


def test_the_ray_evaluate_example_prints_the_cli_table():
    out = example("ray_evaluate.py", "--policy", "cross-correlation", "--episodes", "2", "--workers", "2")
    expected = cli.run("evaluate", "--policy", "cross-correlation", "--episodes", "2", "--seed", "1")
    assert rows(out) == rows(expected)
