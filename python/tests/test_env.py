"""The Gymnasium environment: Gymnasium's checker, determinism, the same
numbers as the Rust environment (reached through the C ABI), yaw actions,
rendering, the GIL released while stepping, and every bad input raised as
its exception with nothing changed."""

import pathlib
import threading

import capi
import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drystack

ROOT = pathlib.Path(__file__).resolve().parents[2]


def maps_bytes(obs):
    return b"".join(obs[k].tobytes() for k in ("overhead", "goal", "object"))


@pytest.mark.parametrize("physics", ["exact", "fast"])
def test_gymnasium_checker_passes(physics):
    env = drystack.StackEnv(episode_length=3, physics=physics)
    check_env(env, skip_render_check=True)
    made = gymnasium.make("drystack/Stack-v0", episode_length=2, render_mode="rgb_array", yaws=8)
    check_env(made.unwrapped)


def test_registered_with_the_thesis_defaults():
    env = gymnasium.make("drystack/Stack-v0")
    assert env.action_space == gymnasium.spaces.Discrete(97 * 97)
    assert env.observation_space["overhead"].shape == (128, 128)
    assert env.observation_space["object"].shape == (32, 32)
    assert env.unwrapped._env.episode_length == 30
    obs, info = env.reset(seed=0)
    assert all(v.dtype == np.float32 for v in obs.values())
    assert info["iou"] == 0.0 and info["t"] == 0


def test_the_same_seed_gives_the_same_episode_bit_for_bit():
    runs = []
    for _ in range(2):
        env = drystack.StackEnv(episode_length=3)
        obs, _ = env.reset(seed=7)
        seen = [maps_bytes(obs)]
        for a in (4000, 4900, 5000):
            obs, reward, term, trunc, info = env.step(a)
            seen.append((maps_bytes(obs), reward, term, trunc, info["iou"], info["ad"]))
        runs.append(seen)
    assert runs[0] == runs[1]
    assert runs[0][-1][2] is True
    other = drystack.StackEnv(episode_length=3)
    obs, _ = other.reset(seed=8)
    assert maps_bytes(obs) != runs[0][0]


def test_observations_are_the_rust_environments_bytes():
    lib = capi.library()
    env = drystack.StackEnv(episode_length=3)
    obs, _ = env.reset(seed=3)
    assert maps_bytes(obs) == capi.maps(lib, 3, [])
    obs, *_ = env.step(4850)
    obs, *_ = env.step(3000)
    assert maps_bytes(obs) == capi.maps(lib, 3, [4850, 3000])


def test_a_yaw_action_turns_the_rock_as_the_core_does():
    env = drystack.StackEnv(episode_length=2, yaws=4)
    assert env.action_space == gymnasium.spaces.MultiDiscrete([4, 97 * 97])
    env.reset(seed=5)
    obs, *_ = env.step(np.array([1, 4802]))
    core = drystack.Env(episode_length=2)
    core.reset(5)
    same, *_ = core.step(4802, np.pi / 2)
    assert maps_bytes(obs) == maps_bytes(same)
    plain = drystack.Env(episode_length=2)
    plain.reset(5)
    unturned, *_ = plain.step(4802)
    assert maps_bytes(unturned) != maps_bytes(obs)


def test_render_is_the_top_view():
    env = drystack.StackEnv(episode_length=2, render_mode="rgb_array")
    env.reset(seed=1)
    env.step(4800)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.shape[0] >= 128 and image.std() > 0
    assert drystack.StackEnv(episode_length=2).render() is None


def test_threads_step_at_once_and_get_what_one_thread_gets():
    def run(seed, out):
        env = drystack.Env(episode_length=2)
        obs, _ = env.reset(seed)
        obs, reward, *_ = env.step(4700)
        out[seed] = (maps_bytes(obs), reward)

    alone = {}
    for seed in (1, 2):
        run(seed, alone)
    together = {}
    threads = [threading.Thread(target=run, args=(s, together)) for s in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert together == alone


def test_bad_input_is_an_exception_and_changes_nothing():
    env = drystack.StackEnv(episode_length=1)
    _obs, _ = env.reset(seed=2)
    before = maps_bytes(env._env.observation())
    for bad in (-1, 97 * 97, 2**40):
        with pytest.raises(drystack.OutOfRangeError) as e:
            env.step(bad)
        assert isinstance(e.value, ValueError) and isinstance(e.value, drystack.Error)
        assert str(bad) in str(e.value)
    with pytest.raises(drystack.InvalidArgumentError):
        env._env.step(100, float("nan"))
    assert maps_bytes(env._env.observation()) == before
    env.step(4800)
    with pytest.raises(drystack.StateError) as e:
        env.step(4800)
    assert isinstance(e.value, drystack.Error) and not isinstance(e.value, ValueError)
    for kwargs, word in [
        ({"reward": "loss"}, "reward"),
        ({"physics": "quantum"}, "quantum"),
        ({"rocks": "granite"}, "rocks"),
        ({"goal_ratio": 0.0}, "goal_ratio"),
        ({"goal_ratio": float("nan")}, "goal_ratio"),
        ({"episode_length": 0}, "episode_length"),
        ({"place_time_limit": -1.0}, "place_time_limit"),
        ({"render_mode": "human"}, "render_mode"),
        ({"yaws": 0}, "yaws"),
    ]:
        with pytest.raises(drystack.InvalidArgumentError) as e:
            drystack.StackEnv(**kwargs)
        assert word in str(e.value), (kwargs, str(e.value))
    with pytest.raises(TypeError):
        drystack.StackEnv(no_such_option=1)
    yawed = drystack.StackEnv(episode_length=1, yaws=4)
    yawed.reset(seed=1)
    with pytest.raises(drystack.OutOfRangeError):
        yawed.step(np.array([4, 10]))


def test_the_exceptions_base_is_the_cores_and_each_class_is_typed():
    from drystack import _drystack

    assert drystack.Error is _drystack.Error
    assert issubclass(drystack.InvalidArgumentError, ValueError)
    assert issubclass(drystack.OutOfRangeError, drystack.InvalidArgumentError)
    assert issubclass(drystack.StateError, RuntimeError)
    assert issubclass(drystack.PhysicsError, RuntimeError)
    env = _drystack.Env(episode_length=1)
    env.reset(1)
    # The core raises the Python class itself, not a look-alike found by name.
    with pytest.raises(drystack.OutOfRangeError) as e:
        env.step(-1, 0.0)
    assert type(e.value) is drystack.OutOfRangeError
