"""Policies from Python: the same episode as `drystack evaluate`, decisions
with yaw, and bad observations raised as exceptions."""

import json
import math
import os
import pathlib
import subprocess

import numpy as np
import pytest

import drystack

ROOT = pathlib.Path(__file__).resolve().parents[2]


def episode_iou(policy_name, seed):
    env = drystack.StackEnv()
    policy = drystack.policy(policy_name, seed)
    obs, info = env.reset(seed=seed)
    terminated = truncated = False
    while not (terminated or truncated):
        action, yaw = policy.act(obs)
        obs, _, terminated, truncated, info = env.step_with_yaw(action, yaw)
    return info["iou"], info["t"]


def test_a_policy_episode_is_drystack_evaluate_s():
    binary = os.environ.get("DRYSTACK_BIN", str(ROOT / "target" / "debug" / "drystack"))
    if not pathlib.Path(binary).exists():
        pytest.fail(f"{binary} not found: build it first (cargo build), or set DRYSTACK_BIN")
    out = subprocess.run(
        [binary, "evaluate", "--policy", "cross-correlation", "--episodes", "1", "--seed", "1", "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("{"))
    expected = json.loads(line)["iou"]["mean"]
    iou, t = episode_iou("cross-correlation", 1)
    assert t == 30
    assert iou == expected


def test_the_learned_policy_decides_with_a_yaw():
    env = drystack.StackEnv(episode_length=2)
    obs, _ = env.reset(seed=4)
    policy = drystack.policy("learned", 1)
    assert policy.name == "learned"
    action, yaw = policy.act(obs)
    assert 0 <= action < 97 * 97
    k = yaw / (2 * math.pi / 8)
    assert abs(k - round(k)) < 1e-9 and 0 <= round(k) < 8
    # The same observation, the same decision.
    assert policy.act(obs) == (action, yaw)


def test_bad_observations_and_names_are_exceptions():
    env = drystack.StackEnv(episode_length=1)
    obs, _ = env.reset(seed=1)
    policy = drystack.policy("cross-correlation")
    with pytest.raises(drystack.InvalidArgumentError) as e:
        drystack.policy("no-such-policy")
    assert "no-such-policy" in str(e.value)
    bad = dict(obs, overhead=obs["overhead"].astype(np.float64))
    with pytest.raises(drystack.InvalidArgumentError, match="overhead"):
        policy.act(bad)
    bad = dict(obs, goal=obs["goal"][:64])
    with pytest.raises(drystack.InvalidArgumentError, match="goal"):
        policy.act(bad)
    nan = obs["object"].copy()
    nan[3, 4] = np.nan
    with pytest.raises(drystack.InvalidArgumentError, match="non-finite"):
        policy.act(dict(obs, object=nan))
    with pytest.raises(drystack.InvalidArgumentError, match="object"):
        policy.act({"overhead": obs["overhead"], "goal": obs["goal"]})
    with pytest.raises(ValueError):
        policy.act(dict(obs, overhead=np.zeros((128, 128, 2), np.float32)))
    # Nothing was changed: the good observation still gives its decision.
    assert policy.act(obs) == drystack.policy("cross-correlation").act(obs)


def test_a_checkpoint_loads_as_a_policy_and_a_corrupt_one_is_refused(tmp_path):
    env = drystack.StackEnv(episode_length=1)
    obs, _ = env.reset(seed=2)
    v1 = drystack.Policy.from_checkpoint(str(ROOT / "models" / "cpu-v1.safetensors"))
    action, yaw = v1.act(obs)
    assert 0 <= action < 97 * 97 and yaw == 0.0  # cpu-v1 scores yaw 0 only
    assert v1.act(obs) == (action, yaw)
    bad = tmp_path / "corrupt.safetensors"
    data = (ROOT / "models" / "cpu-v1.safetensors").read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    for path in (bad, tmp_path / "missing.safetensors"):
        with pytest.raises(drystack.InvalidArgumentError) as e:
            drystack.Policy.from_checkpoint(str(path))
        assert path.name in str(e.value)
