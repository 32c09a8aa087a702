"""Tilt ranges and tilt maps (smarpod_pin.workspace.tilt).

Tolerances follow from the stopping criterion: each side's first violation is bracketed
until the last safe and the first unsafe angle are at most ``tolerance`` (1e-6 rad) apart,
and the bound reported is the last safe one. So the pose at the bound is reachable and the
pose ``tolerance`` beyond it is not (the limits here stay violated past their crossing), a
bound is within ``tolerance`` inside an independent bisection's (``axis_range``, 1e-9 rad),
and two bounds that are equal by the robot's symmetry agree to ``tolerance`` (each is within
it of the same true bound, on the same side).
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest
from matplotlib.figure import Figure

from smarpod_pin import Box, Cylinder, Pose, Scene, SmarPod
from smarpod_pin.atomic import save_figure
from smarpod_pin.exceptions import (
    ArgumentTypeError,
    LimitViolation,
    NonFiniteInputError,
    OutOfRangeError,
    UnreachablePoseError,
)
from smarpod_pin.workspace.collisions import Collision
from smarpod_pin.workspace.plots import plot_tilt_map
from smarpod_pin.workspace.ranges import axis_range
from smarpod_pin.workspace.reachability import ClearanceViolation
from smarpod_pin.workspace.tilt import TiltMap, TiltRange

TOL = 1e-6  # rad, the default resolution


def _at(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z]))


@pytest.fixture(scope="module")
def under_pole(robot) -> SmarPod:
    """The holder of tests/test_scene_robot.py, a pole-piece face 0.5 mm above it at home."""
    top = robot.platform_top
    z_face = robot.home_position[2] + top + 2e-3 + 0.5e-3
    return robot.with_scene(
        Scene()
        .add_sample("holder", Box((10e-3, 10e-3, 2e-3)), _at(0.0, 0.0, top + 1e-3))
        .add_obstacle("pole", Cylinder(5e-3, 4e-3), _at(0.0, 0.0, z_face + 2e-3))
    )


@pytest.fixture(scope="module")
def about_x(robot) -> TiltRange:
    return robot.tilt_range((1.0, 0.0, 0.0), None)


def _just_across(robot: SmarPod, tr: TiltRange, **kw: float) -> None:
    """The poses at the bounds are reachable, those ``TOL`` beyond are not."""
    assert robot.reachable(tr.upper_pose, **kw).ok and robot.reachable(tr.lower_pose, **kw).ok
    assert not robot.reachable(tr.pose(tr.upper + TOL), **kw).ok
    assert not robot.reachable(tr.pose(tr.lower - TOL), **kw).ok


def test_about_x_through_e_at_home(robot, about_x):
    tr = about_x
    assert tr.lower < 0.0 < tr.upper and tr.span == tr.upper - tr.lower
    for reasons in tr.limited_by:  # a joint travel (or the rotule tilt) ends each side
        assert reasons and all(isinstance(r, LimitViolation) for r in reasons)
        assert all(r.unit == "m" or r.joint == "rotule_tilt" for r in reasons)
    _just_across(robot, tr)
    # the poses: fixed pivot at E, zero translation, the angle about x (about one axis the conventions agree)
    p = tr.upper_pose
    assert p.pivot_mode == "fixed" and np.allclose(p.pivot, robot.home_position)
    assert np.allclose(p.as_array(), [0, 0, 0, tr.upper, 0, 0], rtol=0, atol=1e-15)
    assert "deg" in str(tr) and pickle.loads(pickle.dumps(tr)).upper == tr.upper


@pytest.mark.parametrize(
    "axis, name", [((1.0, 0.0, 0.0), "rx"), ((0.0, 1.0, 0.0), "ry"), ((0.0, 0.0, 1.0), "rz")]
)
def test_agrees_with_the_single_axis_bisection(robot, axis, name):
    """About a coordinate axis through E at home the range is that of rx, ry or rz (another bisection)."""
    tr = robot.tilt_range(axis, None)
    lo, hi, _, _ = axis_range(robot.pose_evaluator, name)  # to 1e-9 rad
    assert 0.0 <= hi - tr.upper <= TOL + 1e-9 and 0.0 <= tr.lower - lo <= TOL + 1e-9


def test_a_pole_piece_shrinks_the_range(robot, under_pole, about_x):
    tr = under_pole.tilt_range((1.0, 0.0, 0.0), None)
    assert tr.upper < about_x.upper - 0.05 and tr.lower > about_x.lower + 0.05
    for reasons in tr.limited_by:
        assert any(isinstance(r, Collision) and {r.first, r.second} == {"holder", "pole"} for r in reasons)
    _just_across(under_pole, tr)
    # with a clearance asked for it shrinks further, the pair named in the clearance violation
    cl = under_pole.tilt_range((1.0, 0.0, 0.0), None, min_clearance=0.1e-3)
    assert cl.upper < tr.upper and cl.lower > tr.lower
    (why,) = [r for r in cl.limited_by[1] if isinstance(r, ClearanceViolation)]
    assert (why.first, why.second, why.margin) == ("holder", "pole", 0.1e-3)
    _just_across(under_pole, cl, min_clearance=0.1e-3)


def test_a_base_pose_and_an_off_centre_pivot(robot):
    """From a tilted base about a pivot 5 mm above E: the translation stays, the rotation composes."""
    E = robot.home_position
    c = E + np.array([0.0, 0.0, 5e-3])
    base = Pose(x=0.5e-3, ry=0.05)
    a = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    tr = robot.tilt_range(a, c, base=base)
    _just_across(robot, tr)
    R0, p0 = base.rigid_motion(E)
    for theta in (tr.lower, 0.3 * tr.upper, tr.upper):
        R, p = tr.pose(theta).rigid_motion(E)
        Q = pin.exp3(theta * a)
        np.testing.assert_allclose(R, Q @ R0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(p, Q @ (p0 - c) + c, rtol=0, atol=1e-17)
    np.testing.assert_allclose(tr.pose(0.0).rigid_motion(E)[1], p0, rtol=0, atol=1e-17)


def test_tilt_map_symmetries(robot):
    """The nominal legs are 3-fold symmetric about z and mirror symmetric in x: ranges repeat."""
    az = np.radians([0.0, 25.0, 70.0, 120.0, 145.0, 190.0, 240.0, 265.0, 310.0, 335.0, 290.0])
    m = robot.tilt_map(None, az)
    assert isinstance(m, TiltMap) and len(m) == len(az) and m.span.shape == az.shape
    for i, j in ((0, 3), (3, 6), (1, 4), (4, 7), (2, 5), (5, 8)):  # a and a + 120 deg
        assert abs(m.upper[i] - m.upper[j]) <= TOL and abs(m.lower[i] - m.lower[j]) <= TOL
    # mirror x -> -x: the rotation about (cos a, sin a, 0) maps to the one about azimuth -a
    for i, j in ((1, 9), (2, 10)):  # 25 and 335 deg, 70 and 290 deg
        assert abs(m.upper[i] - m.upper[j]) <= TOL and abs(m.lower[i] - m.lower[j]) <= TOL
    assert abs(m.upper[0] - robot.tilt_range((1.0, 0.0, 0.0), None).upper) <= 1e-15


def test_plot_tilt_map(robot, tmp_path):
    m = robot.tilt_map(None, np.radians(np.arange(0.0, 360.0, 30.0)))
    fig = plot_tilt_map(m)
    assert isinstance(fig, Figure)
    out = save_figure(fig, tmp_path / "tilt_map.png")
    assert out.stat().st_size > 1000
    with pytest.raises(ArgumentTypeError, match="tilt_map"):
        plot_tilt_map(m.ranges[0])


def test_bad_inputs(robot, under_pole):
    with pytest.raises(OutOfRangeError, match="norm of axis"):
        robot.tilt_range((0.0, 0.0, 0.0), None)
    with pytest.raises(NonFiniteInputError, match=r"axis\[1\]"):
        robot.tilt_range((1.0, float("nan"), 0.0), None)
    with pytest.raises(NonFiniteInputError, match="pivot"):
        robot.tilt_range((1.0, 0.0, 0.0), (0.0, 0.0, float("inf")))
    for bad in (0.0, -1e-6, 1e-2):
        with pytest.raises(OutOfRangeError, match=r"tolerance.* rad"):
            robot.tilt_range((1.0, 0.0, 0.0), None, tolerance=bad)
    with pytest.raises(OutOfRangeError, match=r"max_angle.* rad"):
        robot.tilt_range((1.0, 0.0, 0.0), None, max_angle=0.0)
    with pytest.raises(ArgumentTypeError, match="base"):
        robot.tilt_range((1.0, 0.0, 0.0), None, base=(0, 0, 0, 0, 0, 0))
    with pytest.raises(UnreachablePoseError, match="base pose"):
        under_pole.tilt_range((1.0, 0.0, 0.0), None, base=Pose(z=1e-3))  # the holder in the pole
    with pytest.raises(NonFiniteInputError, match="azimuths"):
        robot.tilt_map(None, [0.0, float("nan")])
