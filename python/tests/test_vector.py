"""The vector environment: equal to single environments, autoreset as
Gymnasium's NEXT_STEP, bad actions refused with nothing moved."""

import numpy as np
import pytest

import drystack


def test_the_vector_environment_is_single_environments_side_by_side():
    vec = drystack.VecStackEnv(3, episode_length=2)
    obs, info = vec.reset(seed=10)
    assert obs["overhead"].shape == (3, 128, 128) and obs["object"].shape == (3, 32, 32)
    assert vec.observation_space["goal"].shape == (3, 128, 128)
    singles = [drystack.Env(episode_length=2) for _ in range(3)]
    first = [s.reset(10 + k)[0] for k, s in enumerate(singles)]
    for k in range(3):
        for key in ("overhead", "goal", "object"):
            assert obs[key][k].tobytes() == first[k][key].tobytes()
    plan = [[4800, 4700, 5000], [3000, 4000, 6000], [100, 200, 300]]
    for _t, actions in enumerate(plan[:2]):
        obs, rewards, terminated, _truncated, info = vec.step(np.array(actions))
        for k, s in enumerate(singles):
            o, r, term, _trunc, i = s.step(actions[k])
            assert obs["overhead"][k].tobytes() == o["overhead"].tobytes()
            assert rewards[k] == r and terminated[k] == term and info["iou"][k] == i["iou"]
    assert terminated.all()
    # Next step: every environment starts its next episode; actions are ignored.
    obs, rewards, terminated, _truncated, info = vec.step(np.array(plan[2]))
    assert (rewards == 0).all() and not terminated.any() and (info["t"] == 0).all()
    for k, s in enumerate(singles):
        o, _ = s.reset(None)
        assert obs["object"][k].tobytes() == o["object"].tobytes()


def test_bad_vector_actions_are_refused_and_move_nothing():
    vec = drystack.VecStackEnv(2, episode_length=2)
    _obs, _ = vec.reset(seed=1)
    with pytest.raises(drystack.OutOfRangeError, match="environment 1"):
        vec.step(np.array([10, 97 * 97]))
    with pytest.raises(drystack.InvalidArgumentError):
        vec.step(np.array([1, 2, 3]))
    with pytest.raises(drystack.InvalidArgumentError):
        vec.step(np.array([1.5, 2.0]))
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.VecStackEnv(0)
    with pytest.raises(drystack.InvalidArgumentError):
        vec.reset(seed=-3)
    after, *_ = vec.step(np.array([10, 20]))
    fresh = drystack.VecStackEnv(2, episode_length=2)
    fresh.reset(seed=1)
    same, *_ = fresh.step(np.array([10, 20]))
    assert after["overhead"].tobytes() == same["overhead"].tobytes()
