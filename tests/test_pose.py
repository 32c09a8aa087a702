"""Pose conventions: Euler conventions, pivots, SE3 round trips."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import Pose, rotations
from smarpod_pin.units import MM


def rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def test_conventions_are_the_documented_products():
    rx, ry, rz = 0.1, -0.2, 0.3
    np.testing.assert_allclose(rotations.matrix(rx, ry, rz, "thesis"),
                               rot("x", rx) @ rot("y", ry) @ rot("z", rz), atol=1e-15)
    np.testing.assert_allclose(rotations.matrix(rx, ry, rz, "smaract"),
                               rot("z", rz) @ rot("y", ry) @ rot("x", rx), atol=1e-15)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_vendor_and_thesis_agree_on_single_axis_rotations(robot, axis):
    for a in np.radians([-17.0, -3.0, 1.0, 10.0]):
        ang = [0.0, 0.0, 0.0]
        ang[axis] = a
        pt = Pose(0, 0, 0, *ang, convention="thesis")
        ps = Pose(0, 0, 0, *ang, convention="smaract")
        np.testing.assert_allclose(pt.rotation, ps.rotation, atol=1e-16)
        np.testing.assert_allclose(robot.igm(pt), robot.igm(ps), atol=1e-17)


def test_vendor_and_thesis_differ_on_combined_rotations(robot):
    ang = np.radians([5.0, 5.0, 5.0])
    pt, ps = Pose(0, 0, 0, *ang), Pose(0, 0, 0, *ang, convention="smaract")
    assert np.abs(robot.igm(pt) - robot.igm(ps)).max() > 1e-6


def test_angles_invert_matrices():
    rng = np.random.default_rng(0)
    A = rng.uniform(-1.2, 1.2, (500, 3))
    for conv in rotations.CONVENTIONS:
        R = rotations.matrices(A, conv)
        np.testing.assert_allclose(rotations.angles(R, conv), A, atol=1e-13)
        for a, r in zip(A[:20], R[:20]):
            np.testing.assert_allclose(rotations.matrix(*a, convention=conv), r, atol=1e-15)


def test_relative_and_fixed_pivot_hand_computed():
    """Quarter turn about z, pivot c 10 mm from E along x; E at home (0, 0, h)."""
    h = 16.71 * MM
    E0 = np.array([0.0, 0.0, h])
    c = (10 * MM, 0.0, h)
    # relative, no translation: E -> c + Rz(90)(E - c) = (10, -10, h) mm
    M = Pose(rz=math.pi / 2, pivot=c).to_se3(E0)
    np.testing.assert_allclose(M.translation, [10 * MM, -10 * MM, h], atol=1e-17)
    # relative with t = (1, 0, 0) mm: E -> (11, -10, h) mm
    M = Pose(x=1 * MM, rz=math.pi / 2, pivot=c).to_se3(E0)
    np.testing.assert_allclose(M.translation, [11 * MM, -10 * MM, h], atol=1e-17)
    # fixed with t = (1, 0, 0) mm: E -> R(E - c + t) + c = Rz(90)(-9, 0, 0) + c = (10, -9, h) mm
    M = Pose(x=1 * MM, rz=math.pi / 2, pivot=c, pivot_mode="fixed").to_se3(E0)
    np.testing.assert_allclose(M.translation, [10 * MM, -9 * MM, h], atol=1e-17)
    np.testing.assert_allclose(M.rotation, rot("z", math.pi / 2), atol=1e-16)
    # without translation both modes agree
    a = Pose(rz=0.3, rx=0.1, pivot=c).to_se3(E0)
    b = Pose(rz=0.3, rx=0.1, pivot=c, pivot_mode="fixed").to_se3(E0)
    np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-17)


def test_fixed_pivot_rotates_the_translation():
    """Fixed pivot: the translation is applied before the rotation, in B at home."""
    E0 = np.array([0.0, 0.0, 0.01])
    M = Pose(x=1 * MM, rx=math.pi / 2, pivot=tuple(E0), pivot_mode="fixed").to_se3(E0)
    np.testing.assert_allclose(M.translation, E0 + [1 * MM, 0, 0], atol=1e-17)
    M = Pose(y=1 * MM, rx=math.pi / 2, pivot=tuple(E0), pivot_mode="fixed").to_se3(E0)
    np.testing.assert_allclose(M.translation, E0 + [0, 0, 1 * MM], atol=1e-17)


@pytest.mark.parametrize("conv", ["thesis", "smaract"])
@pytest.mark.parametrize("mode", ["relative", "fixed"])
@pytest.mark.parametrize("pivot", [None, (1e-3, 2e-3, 30e-3)])
def test_se3_round_trip(robot, conv, mode, pivot):
    rng = np.random.default_rng(7)
    for v in rng.uniform(-1, 1, (50, 6)) * [3e-3, 3e-3, 2e-3, 0.2, 0.2, 0.5]:
        pose = Pose(*v, convention=conv, pivot=pivot, pivot_mode=mode)
        back = robot.pose_from_se3(robot.pose_to_se3(pose), convention=conv, pivot=pivot, pivot_mode=mode)
        np.testing.assert_allclose(back.as_array(), pose.as_array(), atol=1e-15)
        assert back.pivot == pose.pivot and back.pivot_mode == mode


def test_se3_is_platform_frame_in_base(robot):
    pose = Pose.from_mm_deg(x=1, rz=10)
    M = robot.pose_to_se3(pose)
    assert isinstance(M, pin.SE3)
    np.testing.assert_allclose(M.translation, robot.home_position + [1 * MM, 0, 0], atol=1e-17)


def test_mm_deg_constructor_is_explicit():
    p = Pose.from_mm_deg(1, 2, 3, 4, 5, 6)
    np.testing.assert_allclose(p.as_array(), [1e-3, 2e-3, 3e-3, *np.radians([4, 5, 6])], atol=1e-18)
    np.testing.assert_allclose(p.to_mm_deg(), [1, 2, 3, 4, 5, 6], atol=1e-12)


def test_the_rotation_matrix_is_made_on_first_use():
    import pickle

    for conv in ("thesis", "smaract"):
        p = Pose(1e-4, 0.0, -1e-3, 0.02, -0.01, 0.05, conv)
        assert "_R" not in vars(p)  # not made by the constructor
        fresh = pickle.loads(pickle.dumps(p))
        expected = rotations.matrix(0.02, -0.01, 0.05, conv)
        assert p.rotation.tolist() == expected.tolist() and "_R" in vars(p)  # made once, then kept
        assert p._R is vars(p)["_R"]
        again = pickle.loads(pickle.dumps(p))  # with it, or without (fresh): the same pose
        assert again == fresh == p
        assert again.rotation.tolist() == fresh.rotation.tolist() == expected.tolist()
    with pytest.raises(AttributeError, match="'Pose' object has no attribute 'nothing'"):
        Pose().nothing  # noqa: B018 - the lookup is the test
