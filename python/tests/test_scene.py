"""The scene planner from Python gives the C API's placement bit for bit
(both over the Rust planner), and refuses the impossible."""

import ctypes
import os
import pathlib

import pytest

import drystack

ROOT = pathlib.Path(__file__).resolve().parents[2]


class Pose(ctypes.Structure):
    _fields_ = [("position", ctypes.c_double * 3), ("orientation_xyzw", ctypes.c_double * 4)]


class Placement(ctypes.Structure):
    _fields_ = [
        ("rock", ctypes.c_uint32),
        ("pose", Pose),
        ("yaw", ctypes.c_double),
        ("action", ctypes.c_uint32),
        ("predicted_rest", Pose),
        ("predicted_iou", ctypes.c_double),
        ("predicted_ad", ctypes.c_double),
        ("score", ctypes.c_double),
        ("proposals", ctypes.c_uint32),
        ("truncated", ctypes.c_int32),
    ]


BUILT = (4951, [0.25, 0.25, 0.03])
GOAL = (0.125, 0.125, 0.375, 0.375)


def c_plan(lib, candidates, yaws):
    scene, rock, built, pc = (ctypes.c_void_p() for _ in range(4))
    assert lib.drystack_scene_new(None, ctypes.byref(scene)) == 0
    assert lib.drystack_scene_set_goal(scene, *(ctypes.c_double(x) for x in GOAL)) == 0
    assert lib.drystack_rock_standard(ctypes.c_uint32(BUILT[0]), ctypes.byref(built)) == 0
    at = Pose((ctypes.c_double * 3)(*BUILT[1]), (ctypes.c_double * 4)(0, 0, 0, 1))
    assert lib.drystack_scene_add_rock(scene, built, ctypes.byref(at)) == 0
    assert lib.drystack_rock_standard(ctypes.c_uint32(4950), ctypes.byref(rock)) == 0
    assert lib.drystack_planner_config_new(ctypes.byref(pc)) == 0
    assert lib.drystack_planner_config_set_candidates(pc, ctypes.c_uint32(candidates)) == 0
    assert lib.drystack_planner_config_set_yaws(pc, ctypes.c_uint32(yaws)) == 0
    out = Placement()
    rocks = (ctypes.c_void_p * 1)(rock)
    assert lib.drystack_scene_plan(scene, rocks, ctypes.c_size_t(1), pc, ctypes.byref(out)) == 0
    for free, h in [
        (lib.drystack_planner_config_free, pc),
        (lib.drystack_rock_free, rock),
        (lib.drystack_rock_free, built),
        (lib.drystack_scene_free, scene),
    ]:
        free(h)
    return out


def test_the_scene_planner_gives_the_c_apis_placement():
    path = os.environ.get("DRYSTACK_LIB", str(ROOT / "target" / "debug" / "libdrystack.so"))
    if not pathlib.Path(path).exists():
        pytest.fail(f"{path} not found: build the library first (cargo build), or set DRYSTACK_LIB")
    lib = ctypes.CDLL(path)
    scene = drystack.Scene()
    scene.set_goal(*GOAL)
    scene.add_rock(drystack.Rock.standard(BUILT[0]), BUILT[1])
    assert scene.rock_count == 1
    placed = scene.plan([drystack.Rock.standard(4950)], candidates=2, yaws=2)
    c = c_plan(lib, 2, 2)
    assert placed["action"] == c.action and placed["yaw"] == c.yaw
    assert placed["position"] == list(c.pose.position)
    assert placed["orientation"] == list(c.pose.orientation_xyzw)
    assert placed["predicted_rest"]["position"] == list(c.predicted_rest.position)
    assert placed["predicted_iou"] == c.predicted_iou and placed["score"] == c.score
    assert placed["proposals"] == c.proposals == 4


def test_the_scene_refuses_the_impossible():
    scene = drystack.Scene(physics="fast")
    rock = drystack.Rock.standard(4950)
    with pytest.raises(drystack.InvalidArgumentError, match="goal"):
        scene.plan([rock], candidates=1, yaws=1)
    scene.set_goal(*GOAL)
    with pytest.raises(drystack.InvalidArgumentError, match="below the ground"):
        scene.add_rock(rock, [0.25, 0.25, -0.2])
    with pytest.raises(drystack.InvalidArgumentError, match="outside the workspace"):
        scene.add_rock(rock, [0.9, 0.25, 0.1])
    with pytest.raises(drystack.InvalidArgumentError, match="unit quaternion"):
        scene.add_rock(rock, [0.25, 0.25, 0.1], [0.0, 0.0, 0.0, 2.0])
    scene.add_rock(rock, [0.25, 0.25, 0.03])
    with pytest.raises(drystack.InvalidArgumentError, match="inside rock 0"):
        scene.add_rock(rock, [0.25, 0.25, 0.03])
    assert scene.rock_count == 1
    with pytest.raises(drystack.InvalidArgumentError):
        scene.plan([], candidates=1, yaws=1)
    with pytest.raises(drystack.InvalidArgumentError):
        scene.set_goal(0.3, 0.3, 0.1, 0.1)
    with pytest.raises(drystack.InvalidArgumentError):
        drystack.Scene(physics="quantum")
    placed = scene.plan([rock], candidates=1, yaws=1)
    assert 0 <= placed["action"] < 97 * 97 and placed["proposals"] == 1
    assert 0.0 <= scene.iou() <= 1.0


def test_a_scene_on_a_scanned_ground_and_the_planners_options():
    # A 3 cm platform under the whole goal: a rock at z = 0.03 is inside it.
    v = [[0.0, 0.0, 0.03], [0.5, 0.0, 0.03], [0.5, 0.5, 0.03], [0.0, 0.5, 0.03]]
    import numpy as np

    ground = (np.array(v, np.float64), np.array([[0, 1, 2], [0, 2, 3]], np.int64))
    scene = drystack.Scene(physics="fast", ground=ground)
    scene.set_goal(*GOAL)
    rock = drystack.Rock.standard(4951)
    with pytest.raises(drystack.InvalidArgumentError, match="ground"):
        scene.add_rock(rock, BUILT[1])
    plan = scene.plan([drystack.Rock.standard(4950)], candidates=2, yaws=2, seed=1)
    assert plan["proposals"] == 4
    assert plan["predicted_rest"]["position"][2] > 0.03
    with pytest.raises(drystack.InvalidArgumentError, match="unknown planner option"):
        scene.plan([rock], candidatez=2)
    with pytest.raises(TypeError):
        drystack.Scene(colour="grey")


def test_a_scan_planned_on_its_faces_is_the_c_apis_placement():
    path = os.environ.get("DRYSTACK_LIB", str(ROOT / "target" / "debug" / "libdrystack.so"))
    if not pathlib.Path(path).exists():
        pytest.fail(f"{path} not found: build the library first (cargo build), or set DRYSTACK_LIB")
    lib = ctypes.CDLL(path)
    ply = ROOT / "tests" / "data" / "pit_stone.ply"
    stone = drystack.Rock.from_file(str(ply))
    scene = drystack.Scene()
    scene.set_goal(*GOAL)
    placed = scene.plan([stone], faces=2, candidates=2, yaws=2, seed=0)
    assert placed["face"] in (0, 1) and placed["proposals"] == 8
    # The C API's answer for the same scene, stone and settings.
    c_scene, c_rock, pc = (ctypes.c_void_p() for _ in range(3))
    assert lib.drystack_scene_new(None, ctypes.byref(c_scene)) == 0
    assert lib.drystack_scene_set_goal(c_scene, *(ctypes.c_double(x) for x in GOAL)) == 0
    assert (
        lib.drystack_rock_from_file(
            str(ply).encode(),
            b"auto",
            ctypes.c_double(2700.0),
            ctypes.c_double(stone.friction),
            ctypes.byref(c_rock),
        )
        == 0
    )
    assert lib.drystack_planner_config_new(ctypes.byref(pc)) == 0
    assert lib.drystack_planner_config_set_candidates(pc, ctypes.c_uint32(2)) == 0
    assert lib.drystack_planner_config_set_yaws(pc, ctypes.c_uint32(2)) == 0
    out, face, source = Placement(), ctypes.c_uint32(), Pose()
    assert (
        lib.drystack_scene_plan_faces(
            c_scene,
            c_rock,
            ctypes.c_uint32(2),
            pc,
            ctypes.byref(out),
            ctypes.byref(face),
            ctypes.byref(source),
        )
        == 0
    )
    assert placed["face"] == face.value and placed["action"] == out.action and placed["yaw"] == out.yaw
    assert placed["position"] == list(out.pose.position)
    assert placed["orientation"] == list(out.pose.orientation_xyzw)
    assert placed["source_pose"]["position"] == list(source.position)
    assert placed["score"] == out.score
    for free, h in [
        (lib.drystack_planner_config_free, pc),
        (lib.drystack_rock_free, c_rock),
        (lib.drystack_scene_free, c_scene),
    ]:
        free(h)
    with pytest.raises(drystack.InvalidArgumentError, match="faces"):
        scene.plan([stone], faces=0)
