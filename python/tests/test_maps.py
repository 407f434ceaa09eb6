"""Maps from a controller's own data: a rock's object map is the
environment's, a turned map comes close to the mesh's, and a point cloud
gives its elevation map; bad input is refused."""

import math

import numpy as np
import pytest

import drystack


@pytest.mark.parametrize("index", [4950, 5000, 5100])
def test_a_rocks_object_map_is_the_observations_and_turns_from_the_map(index):
    rock = drystack.Rock.standard(index)
    obs, _ = drystack.StackEnv(rocks=[rock], episode_length=2).reset(seed=0)
    base = drystack.object_map(rock)
    assert base.dtype == np.float32 and base.shape == (32, 32)
    assert base.tobytes() == obs["object"].tobytes()
    assert drystack.turned_object_map(base, 0.0).tobytes() == base.tobytes()
    # A quarter turn maps pixels onto pixels: the map alone gives the mesh's.
    quarter = drystack.object_map(rock, yaw=math.pi / 2)
    assert np.array_equal(drystack.turned_object_map(base, math.pi / 2), quarter)
    # In between, the resampling: the edge moves by a pixel, heights by the
    # bilinear error (about 0.3 to 0.6 mm on these rocks).
    eighth = drystack.object_map(rock, yaw=math.pi / 4)
    turned = drystack.turned_object_map(base, math.pi / 4)
    on_mesh, on_map = eighth > 1e-4, turned > 1e-4
    assert (on_mesh != on_map).sum() / on_mesh.sum() < 0.12
    assert np.abs(turned - eighth)[on_mesh & on_map].mean() < 1e-3


def test_a_point_cloud_gives_its_elevation_map():
    p = 1 / 256
    # A 10 × 10 cm block 5 cm high, sampled every half pixel, its corner at
    # (0.1, 0.1) m; and one point above the map's top.
    xs = np.arange(0.1, 0.2, p / 2) + p / 4
    grid = np.array([(x, y, 0.05) for x in xs for y in xs])
    cloud = np.vstack([grid, [[0.3, 0.3, 9.0]]])
    m = drystack.elevation_map(cloud, origin=(0.0, 0.0))
    assert m.dtype == np.float32 and m.shape == (128, 128)
    rows = np.unique(np.floor(xs / p).astype(int))
    expected = np.zeros((128, 128), np.float32)
    expected[np.ix_(rows, rows)] = 0.05
    expected[int(0.3 / p), int(0.3 / p)] = 0.375  # clipped to the map's top
    assert np.array_equal(m, expected)
    # fill="lowest" floods the empty cells from the cloud's lowest cells.
    low = drystack.elevation_map(grid, origin=(0.0, 0.0), fill="lowest")
    assert np.all(low == np.float32(0.05))
    small = drystack.elevation_map(grid, origin=(0.1, 0.1), pixel=0.01, rows=10, cols=10)
    assert small.shape == (10, 10) and np.all(small == np.float32(0.05))


def test_bad_maps_are_refused():
    rock = drystack.Rock.standard(4950)
    points = np.zeros((4, 3))
    for call, word in [
        (lambda: drystack.object_map(rock, pixel=0.0), "pixel"),
        (lambda: drystack.object_map(rock, side=0), "side"),
        (lambda: drystack.object_map(rock, yaw=float("nan")), "yaw"),
        (lambda: drystack.elevation_map(np.zeros((4, 2))), "3 columns"),
        (lambda: drystack.elevation_map(points.astype(np.float32)), "float64"),
        (lambda: drystack.elevation_map(np.array([[0.1, 0.1, np.nan]])), "not finite"),
        (lambda: drystack.elevation_map(points, fill="highest"), "fill"),
        (lambda: drystack.elevation_map(points, rows=0), "cells"),
        (lambda: drystack.turned_object_map(np.zeros((16, 16), np.float32), 1.0), "32"),
        (lambda: drystack.turned_object_map(np.full((32, 32), np.nan, np.float32), 1.0), "finite"),
        (lambda: drystack.turned_object_map(np.zeros((32, 32)), 1.0), "float32"),
    ]:
        with pytest.raises(drystack.InvalidArgumentError, match=word):
            call()
