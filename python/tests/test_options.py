"""Every EnvConfig option from Python: a site of another scale and a ground
from a point cloud give the Rust environment's bytes (through the C ABI);
the placing options reach the physics; bad options are refused."""

import ctypes
import pathlib

import capi
import numpy as np
import pytest

import drystack

ROOT = pathlib.Path(__file__).resolve().parents[2]


def bumpy_cloud():
    """A 0.6 × 0.5 m patch of ground, 2 cm bumps, a point every 5 mm."""
    xs, ys = np.meshgrid(np.arange(0.0, 0.6, 0.005), np.arange(0.0, 0.5, 0.005), indexing="ij")
    zs = 0.01 + 0.01 * np.sin(xs * 20.0) * np.cos(ys * 15.0)
    return np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])


def c_maps(site, cloud, seed, actions):
    """The Rust StackEnv's maps through the C ABI, on the site and ground."""
    lib = capi.library()
    pts = np.ascontiguousarray(cloud, np.float64)

    def configure(cfg):
        assert (
            lib.drystack_env_config_set_site(
                cfg,
                ctypes.c_double(site["pixel"]),
                ctypes.c_size_t(site["rows"]),
                ctypes.c_size_t(site["cols"]),
                ctypes.c_size_t(site["object_pixels"]),
                ctypes.c_double(site["max_z"]),
            )
            == 0
        )
        assert (
            lib.drystack_env_config_set_ground_points(
                cfg,
                pts.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                ctypes.c_size_t(len(pts)),
                ctypes.c_double(0.01),
            )
            == 0
        )

    return capi.maps(
        lib,
        seed,
        actions,
        configure=configure,
        rows=site["rows"],
        cols=site["cols"],
        side=site["object_pixels"],
    )


def test_a_site_and_a_ground_of_points_are_the_rust_environments():
    site = drystack.site_for_stones(0.6, 0.5, 0.15, 24)
    assert site["object_pixels"] == 24 and site["pixel"] == pytest.approx(0.15 / 24)
    cloud = bumpy_cloud()
    env = drystack.StackEnv(episode_length=3, site=site, ground_points=cloud, ground_cell=0.01)
    assert env.unwrapped._env.site == site
    rows, cols = site["rows"], site["cols"]
    assert env.observation_space["overhead"].shape == (rows, cols)
    assert env.observation_space["object"].shape == (24, 24)
    n = env.action_space.n
    assert n == (rows - 24 + 1) * (cols - 24 + 1)
    obs, _ = env.reset(seed=2)
    # The ground is in the map (inside the cell centres' rim, which the
    # height field runs through).
    assert obs["overhead"][2:-2, 2:-2].min() > 0.0
    actions = [n // 2, n // 3]
    for a in actions:
        obs, *_ = env.step(a)
    ours = obs["overhead"].tobytes() + obs["goal"].tobytes() + obs["object"].tobytes()
    assert ours == c_maps(site, cloud, 2, actions)
    # A policy decides on this site's maps.
    action, yaw = drystack.policy("cross-correlation").act(obs, site=site)
    assert 0 <= action < n and yaw == 0.0
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.policy("cross-correlation").act(obs)  # the thesis's site: the wrong shapes


def test_a_scaled_site_a_ground_mesh_and_the_placing_options():
    half = drystack.Env(site=0.5, episode_length=2)
    assert half.site["pixel"] == 1 / 512 and half.site["max_z"] == 0.375 / 2
    assert half.map_shape == (128, 128)
    # A ground mesh: a 2 cm step under half the site.
    v = np.array([[0, 0, 0.02], [0.25, 0, 0.02], [0.25, 0.5, 0.02], [0, 0.5, 0.02]], np.float64)
    t = np.array([[0, 1, 2], [0, 2, 3]], np.int64)
    stepped = drystack.Env(ground=(v, t), episode_length=2)
    obs, _ = stepped.reset(1)
    assert obs["overhead"][:60].min() == pytest.approx(0.02, abs=1e-6)
    assert obs["overhead"][70:].max() < 0.02
    # Release at once against the smooth descent: another rest.
    smooth, dropped = drystack.Env(episode_length=1), drystack.Env(episode_length=1, smooth_placing=False)
    smooth.reset(3)
    dropped.reset(3)
    a, *_ = smooth.step(4802)
    b, *_ = dropped.step(4802)
    assert a["overhead"].tobytes() != b["overhead"].tobytes()
    loose = drystack.Env(episode_length=1, velocity_threshold=0.05, min_contacts=1)
    loose.reset(3)
    c, *_ = loose.step(4802)
    assert c["overhead"].tobytes() != a["overhead"].tobytes()


def test_bad_options_are_refused():
    v = np.zeros((3, 3))
    for kwargs, word in [
        ({"site": "mars"}, "site"),
        ({"site": -1.0}, "scale"),
        ({"site": {"pixel": 0.0}}, "pixel"),
        ({"site": {"object_pixels": 500}}, "object map"),
        ({"site": {"colour": 1}}, "unknown site key"),
        ({"ground": (v, np.array([[0, 1, 5]]))}, "outside"),
        ({"ground": v}, "pair"),
        ({"ground_points": np.zeros((5, 2))}, "3 columns"),
        ({"ground_points": np.array([[0.0, 0.0, np.nan]])}, "not finite"),
        ({"ground_points": bumpy_cloud(), "ground_cell": 0.0}, "ground_cell"),
        ({"ground": (v, np.array([[0, 1, 2]])), "ground_points": bumpy_cloud()}, "not both"),
        ({"velocity_threshold": 0.0}, "velocity_threshold"),
        ({"min_contacts": "three"}, "min_contacts"),
        ({"smooth_placing": "yes"}, "smooth_placing"),
    ]:
        with pytest.raises(drystack.InvalidArgumentError, match=word):
            drystack.Env(**kwargs)
    with pytest.raises(TypeError, match="unknown environment option"):
        drystack.Env(colour="grey")
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.site_for_stones(0.1, 0.1, 0.5)
