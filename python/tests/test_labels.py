"""The teacher's labels from Python: shards made one by one are the shards
`drystack label` writes, and bad shards are refused."""

import cli
import pytest

import drystack
from drystack import _drystack

ARGS = {
    "seed": 77,
    "rocks": "train",
    "episode_length": 3,
    "physics": "fast",
    "planner": {"candidates": 2, "yaws": 2},
}


def test_shards_made_here_are_drystack_label_s(tmp_path):
    ours, theirs = tmp_path / "ours", tmp_path / "theirs"
    cli.run(
        "label",
        "--out",
        str(theirs),
        "--episodes",
        "2",
        "--seed",
        "77",
        "--rocks",
        "train",
        "--episode-length",
        "3",
        "--physics",
        "fast",
        "--candidates",
        "2",
        "--yaws",
        "2",
        "--jobs",
        "1",
    )
    settings = _drystack.label_settings(**ARGS)
    folder = drystack.LabelFolder(str(ours), settings, 2)
    assert folder.todo() == [0, 1]
    for e in [1, 0]:
        header = folder.add(_drystack.label_episode(settings, e))
        assert header == {"episode": e, "seed": 77 + e, "states": 3}
    assert folder.todo() == [] and folder.states == 6
    names = sorted(p.name for p in theirs.iterdir())
    assert sorted(p.name for p in ours.iterdir()) == names
    for name in names:
        assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name
    # Reopened, it has nothing to do; other settings or junk are refused.
    again = drystack.LabelFolder(str(ours), settings, 2)
    assert again.todo() == []
    other = _drystack.label_settings(**dict(ARGS, seed=78))
    with pytest.raises(drystack.InvalidArgumentError, match="other settings"):
        again.add(_drystack.label_episode(other, 0))
    with pytest.raises(drystack.InvalidArgumentError):
        again.add(b"junk")
    with pytest.raises(drystack.InvalidArgumentError, match="other settings"):
        drystack.LabelFolder(str(ours), other, 2)
    assert (ours / "shard-000000.dsl").read_bytes() == (theirs / "shard-000000.dsl").read_bytes()


def test_bad_label_settings_are_refused():
    with pytest.raises(drystack.InvalidArgumentError, match="rollout"):
        _drystack.label_settings(rollout="someone")
    with pytest.raises(drystack.InvalidArgumentError, match="teacher_share"):
        _drystack.label_settings(rollout="learned", teacher_share=1.5)
    with pytest.raises(drystack.InvalidArgumentError, match="not label settings"):
        _drystack.label_episode("{}", 0)
