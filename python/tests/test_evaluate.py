"""Evaluations from Python: the table and reports of `drystack evaluate`
for the same seeds, episodes run apart and put together, and the planner on
an environment."""

import json

import cli
import numpy as np
import pytest

import drystack
from drystack import _drystack

# What the timings aside, the table and the report must be the CLI's.
SAME = ("policy", "episodes", "iou", "ad", "truncated_episodes")


def cli_reports(*args):
    out = cli.run("evaluate", "--json", *args)
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def rows(table):
    """The table's policy, IoU and AD columns (not the timings)."""
    lines = table[table.index("policy ") :].splitlines()[1:]
    return [
        line.split()[:7] for line in lines[: next(i for i, ln in enumerate(lines) if ln.startswith("mean"))]
    ]


def test_evaluate_gives_drystack_evaluate_s_table_and_reports():
    args = ("--policy", "random-goal,cross-correlation", "--episodes", "2", "--seed", "5")
    expected = cli_reports(*args)
    got = drystack.evaluate("random-goal,cross-correlation", episodes=2, seed=5, threads=2)
    assert [r["policy"] for r in got.reports] == ["random-goal", "cross-correlation"]
    for ours, theirs in zip(got.reports, expected):
        for key in SAME:
            assert ours[key] == theirs[key], key
    assert rows(got.table) == rows(cli.run("evaluate", *args))
    assert len(rows(got.table)) == 2
    assert str(got) == got.table
    # Each episode's curve is there, IoU_t after every step.
    episodes = got.episodes["cross-correlation"]
    assert [e["index"] for e in episodes] == [0, 1]
    assert [e["seed"] for e in episodes] == [5, 6]
    assert all(len(e["iou"]) == 30 for e in episodes)
    assert got.report("cross-correlation")["iou"]["mean"] == pytest.approx(
        np.mean([e["iou"][-1] for e in episodes]), abs=0
    )


def test_episodes_run_apart_make_the_same_report():
    whole = _drystack.evaluate_episodes("random", episodes=3, seed=9, threads=1)
    parts = [
        _drystack.evaluate_episodes("random", episodes=1, first=2, seed=9, threads=1),
        _drystack.evaluate_episodes("random", episodes=2, first=0, seed=9, threads=1),
    ]
    a = json.loads(_drystack.evaluation_report("random", [whole], 1.0))
    b = json.loads(_drystack.evaluation_report("random", parts, 1.0))
    for key in SAME:
        assert a[key] == b[key], key
    # One threading or another, the same episodes bit for bit.
    two = _drystack.evaluate_episodes("random", episodes=3, seed=9, threads=2)

    def strip(text):
        return [(e["index"], e["iou"], e["ad"]) for e in json.loads(text)]

    assert strip(two) == strip(whole)
    with pytest.raises(drystack.InvalidArgumentError, match="twice"):
        _drystack.evaluation_report("random", [whole, parts[0]], 1.0)
    with pytest.raises(drystack.InvalidArgumentError, match="not episodes"):
        _drystack.evaluation_report("random", ["{}"], 1.0)


def test_bad_evaluations_are_refused():
    with pytest.raises(drystack.InvalidArgumentError, match="unknown policy"):
        drystack.evaluate("nonsense", episodes=1)
    with pytest.raises(drystack.InvalidArgumentError, match="at least 1"):
        drystack.evaluate("random", episodes=0)
    with pytest.raises(drystack.InvalidArgumentError, match="planner options"):
        _drystack.evaluate_episodes("random", episodes=1, planner={"candidates": 2})
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.evaluate("random", episodes=1, rocks="/no/such/folder")
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.evaluate([], episodes=1)


PLANNER = {"candidates": 1, "yaws": 2}


def test_the_planner_on_an_env_is_drystack_evaluate_s_lookahead():
    env = drystack.StackEnv()
    obs, _ = env.reset(seed=4)
    planner = drystack.Planner(seed=4, **PLANNER)
    assert planner.options["candidates"] == 1 and planner.options["yaws"] == 2
    # A plan leaves the environment as it is.
    plan = planner.plan(env)
    again = env.unwrapped._env.observation()
    for key in obs:
        assert obs[key].tobytes() == again[key].tobytes()
    assert plan["proposals"] == 2 and len(plan["candidates"]) == 2
    assert plan["action"] in [c["action"] for c in plan["candidates"]]
    assert plan["score"] == max(c["score"] for c in plan["candidates"])
    ious = []
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info, _ = planner.step(env)
        ious.append(info["iou"])
    # drystack evaluate seeds episode e's planner with its seed.
    run = json.loads(_drystack.evaluate_episodes("lookahead", episodes=1, seed=4, planner=PLANNER))[0]
    assert run["iou"] == ious
    expected = cli_reports(
        "--policy", "lookahead", "--episodes", "1", "--seed", "4", "--candidates", "1", "--yaws", "2"
    )[0]
    assert expected["iou"]["mean"] == ious[-1]


def test_a_gymnasium_made_env_takes_the_planner_and_bad_options_are_refused():
    import gymnasium

    env = gymnasium.make("drystack/Stack-v0", episode_length=2)
    env.reset(seed=1)
    plan = drystack.Planner(**PLANNER).plan(env)
    assert 0 <= plan["action"] < 97 * 97
    with pytest.raises(drystack.InvalidArgumentError, match="unknown planner option"):
        drystack.Planner(candidatez=3)
    with pytest.raises(drystack.InvalidArgumentError, match="at least 1"):
        drystack.Planner(candidates=0)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Planner(candidates="six")
    with pytest.raises(drystack.InvalidArgumentError, match="no planner"):
        drystack.Planner("random")
    with pytest.raises(drystack.InvalidArgumentError, match="StackEnv"):
        drystack.Planner(**PLANNER).plan(object())


def test_an_env_over_the_callers_rocks():
    rocks = [drystack.Rock.generate(0.5, seed=s) for s in range(3)]
    env = drystack.StackEnv(rocks=rocks, episode_length=3)
    obs, _ = env.reset(seed=2)
    assert obs["object"].max() > 0
    with pytest.raises(drystack.InvalidArgumentError, match="empty"):
        drystack.StackEnv(rocks=[])
    with pytest.raises(drystack.InvalidArgumentError, match="rocks must be"):
        drystack.StackEnv(rocks=3)
