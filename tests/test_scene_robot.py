"""A robot with a scene: its collision pairs, clearance and reachability, against analytic cases.

Tolerances: clearances are coal's distances at CLEARANCE_TOLERANCE (1e-9 m) on shapes given
exactly, so an analytic gap is reproduced to 1e-6 m (the issue's figure; observed ~1e-15 m).
"""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import Box, Cylinder, Mesh, Pose, Scene, SmarPod, Sphere
from smarpod_pin.exceptions import ArgumentTypeError, OutOfRangeError
from smarpod_pin.workspace.reachability import ClearanceViolation

GAP = 3e-3


def _at(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z]))


@pytest.fixture(scope="module")
def holder_scene(robot) -> Scene:
    """A 10 x 10 x 2 mm holder on the platform, a flat cylinder face ``GAP`` above it at home."""
    top = robot.platform_top
    z_face = robot.home_position[2] + top + 2e-3 + GAP
    return (
        Scene()
        .add_sample("holder", Box((10e-3, 10e-3, 2e-3)), _at(0.0, 0.0, top + 1e-3))
        .add_obstacle("pole", Cylinder(5e-3, 4e-3), _at(0.0, 0.0, z_face + 2e-3))
    )


@pytest.fixture(scope="module")
def with_holder(robot, holder_scene) -> SmarPod:
    return robot.with_scene(holder_scene)


def test_box_under_a_flat_cylinder_face(with_holder):
    c = with_holder.clearance(Pose())
    assert (c.first, c.second) == ("holder", "pole")
    assert abs(c.distance - GAP) <= 1e-6
    assert len(c.pairs) == len(with_holder.collision_checker.scene_pairs)
    # a vertical move: the clearance falls by the motion, contact at the gap
    z = np.array([0.0, 1e-3, 2e-3, GAP - 1e-4, GAP + 1e-4])
    P = np.zeros((5, 6))
    P[:, 2] = z
    np.testing.assert_allclose(with_holder.clearance_batch(P), GAP - z, rtol=0, atol=1e-6)
    assert with_holder.reachable(Pose(z=GAP - 1e-4)).ok
    hit = with_holder.reachable(Pose(z=GAP + 1e-4))
    assert not hit.ok and any({c.first, c.second} == {"holder", "pole"} for c in hit.collisions)


def test_min_clearance_names_the_pair(with_holder):
    r = with_holder.reachable(Pose(z=2.5e-3), min_clearance=1e-3)
    assert not r.ok
    (v,) = [x for x in r.reasons if isinstance(x, ClearanceViolation)]
    assert (v.first, v.second, v.margin) == ("holder", "pole", 1e-3)
    assert abs(v.distance - 0.5e-3) <= 1e-6 and "holder" in str(v) and "pole" in str(v)
    P = np.zeros((3, 6))
    P[:, 2] = [0.0, 1.5e-3, 2.5e-3]
    b = with_holder.reachable_batch(P, min_clearance=1e-3)
    np.testing.assert_array_equal(b.ok, [True, True, False])
    assert b.reasons(2).reasons == r.reasons


def test_batch_clearance_is_the_single_one(with_holder, robot):
    P = random_poses_within_travel(robot, 300, seed=11)
    d = with_holder.clearance_batch(P)
    single = np.array([with_holder.clearance(Pose(*p)).distance for p in P.tolist()])
    np.testing.assert_array_equal(d, single)  # the same coal queries: the pruning keeps the minimum


def test_spheres(robot):
    top = robot.platform_top
    E = robot.home_position
    s = (
        Scene()
        .add_sample("ball", Sphere(2e-3), _at(3e-3, 0.0, top + 2e-3))
        .add_obstacle("probe", Sphere(1e-3), _at(E[0] + 3e-3, E[1], E[2] + top + 4e-3 + 1e-3 + 0.7e-3))
    )
    c = robot.with_scene(s).clearance(Pose())
    assert (c.first, c.second) == ("ball", "probe")
    assert abs(c.distance - 0.7e-3) <= 1e-6


def test_a_mesh_obstacle_equals_its_box(robot, holder_scene, tmp_path):
    """The pole as a box primitive and as an ASCII STL of the same box: the same clearances."""
    a, b, h = 6e-3, 6e-3, 4e-3
    v = np.array([[x, y, z] for x in (-a / 2, a / 2) for y in (-b / 2, b / 2) for z in (-h / 2, h / 2)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = ["solid box"]
    for f in faces:
        vertices = [f"vertex {' '.join(repr(float(x)) for x in v[i])}" for i in f]
        lines += ["facet normal 0 0 0", "outer loop", *vertices, "endloop", "endfacet"]
    path = tmp_path / "box.stl"
    path.write_text("\n".join([*lines, "endsolid box"]) + "\n")
    pole = holder_scene.obstacles[0]
    held = holder_scene.samples[0]
    boxed = Scene().add_sample("holder", held.shape, held.placement)
    prim = robot.with_scene(boxed.add_obstacle("pole", Box((a, b, h)), pole.placement))
    mesh = robot.with_scene(boxed.add_obstacle("pole", Mesh(path), pole.placement))
    P = random_poses_within_travel(robot, 100, seed=12)
    np.testing.assert_allclose(mesh.clearance_batch(P), prim.clearance_batch(P), rtol=0, atol=1e-6)


def test_an_empty_scene_gives_todays_answers(robot):
    P = random_poses_within_travel(robot, 500, seed=13, scale=1.5)
    same = robot.with_scene(Scene())
    a, b = robot.reachable_batch(P), same.reachable_batch(P)
    np.testing.assert_array_equal(a.ok, b.ok)
    np.testing.assert_array_equal(a.penetration, b.penetration)
    assert a.pair_names == b.pair_names
    assert robot.clearance(Pose()).distance == np.inf and robot.clearance(Pose()).first is None


def test_with_scene_leaves_the_robot_unchanged_and_pickles(robot, with_holder, holder_scene):
    assert len(robot.scene) == 0 and with_holder.scene == holder_scene
    n0 = robot.collision_checker.n_pairs
    assert with_holder.collision_checker.n_pairs > n0 and robot.collision_checker.n_pairs == n0
    clone = pickle.loads(pickle.dumps(with_holder))
    assert clone.scene == holder_scene
    assert clone.clearance(Pose()).distance == with_holder.clearance(Pose()).distance


def test_bad_scene_arguments(robot):
    with pytest.raises(ArgumentTypeError, match="scene"):
        robot.with_scene("scene.toml")
    with pytest.raises(OutOfRangeError, match="min_clearance"):
        robot.reachable(Pose(), min_clearance=-1e-3)
