"""Rocks from Python: the standard set, generated rocks, caller's meshes,
scans in their units, OBJ/URDF writing, and bad input as exceptions."""

import os
import pathlib

import numpy as np
import pytest

import drystack

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = pathlib.Path(os.environ.get("DRYSTACK_FIXTURES", ROOT.parent / "shared" / "fixtures"))


def cube(side):
    h = side / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], dtype=np.float64)
    # Counter-clockwise seen from outside.
    t = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ],
        dtype=np.int64,
    )
    return v, t


def test_a_mesh_gives_its_mass_properties():
    v, t = cube(0.1)
    rock = drystack.Rock.from_mesh(v, t, density=2700.0, friction=0.5)
    assert rock.mass == pytest.approx(2.7, rel=1e-12)
    assert np.allclose(rock.com, 0.0, atol=1e-15)
    assert np.allclose(rock.inertia, np.eye(3) * 2.7 * 0.02 / 12, rtol=1e-9, atol=1e-15)
    assert rock.friction == 0.5 and rock.convex_pieces == 1
    assert rock.vertices.shape == (8, 3) and rock.triangles.shape == (12, 3)


def test_standard_and_generated_rocks():
    rock = drystack.Rock.standard(4950)
    assert rock.mass > 0 and rock.vertices.shape[1] == 3
    with pytest.raises(drystack.OutOfRangeError):
        drystack.Rock.standard(5500)
    a, b = drystack.Rock.generate(0.5, 3), drystack.Rock.generate(0.5, 3)
    assert a.vertices.tobytes() == b.vertices.tobytes() and a.mass == b.mass
    assert drystack.Rock.generate(0.5, 4).vertices.tobytes() != a.vertices.tobytes()
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.generate(float("nan"), 1)


def test_written_obj_reads_back_as_the_same_shape(tmp_path):
    rock = drystack.Rock.generate(0.6, 11)
    obj, urdf = tmp_path / "r.obj", tmp_path / "r.urdf"
    rock.write_obj(str(obj))
    rock.write_urdf(str(urdf), "r.obj")
    back = drystack.Rock.from_file(str(obj), units="m")

    def extent(r):
        return r.vertices.max(axis=0) - r.vertices.min(axis=0)

    assert np.allclose(extent(back), extent(rock), atol=1e-6)
    assert back.triangles.shape == rock.triangles.shape
    assert "r.obj" in urdf.read_text()
    with pytest.raises(drystack.InvalidArgumentError):
        rock.write_obj(str(tmp_path / "no" / "such" / "dir" / "r.obj"))


def test_a_scan_in_millimetres_is_read_in_its_units():
    scan = FIXTURES / "scanned" / "stone_E34_mm.ply"
    if not scan.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{scan} is missing in CI")
        pytest.skip("the scanned fixtures are not here")
    rock = drystack.Rock.from_file(str(scan), units="mm")
    # trimesh 5.2.5's figure (tests/data/scanned-trimesh.json).
    assert rock.mass == pytest.approx(9.801614877800809, rel=1e-9)
    assert rock.convex_pieces > 1
    with pytest.raises(drystack.InvalidArgumentError, match="millimetres"):
        drystack.Rock.from_file(str(scan), units="m")
    with pytest.raises(drystack.InvalidArgumentError, match="not closed"):
        drystack.Rock.from_file(str(FIXTURES / "scanned" / "stone_A13_mm_open.ply"))


def test_bad_meshes_are_exceptions():
    v, t = cube(0.1)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_mesh(v.astype(np.float32), t)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_mesh(v[:, :2].copy(), t)
    bad = t.copy()
    bad[3, 1] = 8
    with pytest.raises(drystack.OutOfRangeError, match="triangle 3"):
        drystack.Rock.from_mesh(v, bad)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_mesh(v, t[:-1].copy())
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_mesh(v, t, density=-1.0)
    nan = v.copy()
    nan[0, 0] = np.nan
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_mesh(nan, t)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Rock.from_file("/no/such/stone.ply")
    with pytest.raises(drystack.InvalidArgumentError, match="units"):
        drystack.Rock.from_file("x.ply", units="feet")
