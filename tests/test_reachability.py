"""Reachability (the vendor's IsPoseReachable with reasons) and the datasheet's single-axis travels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import (
    InvalidInputError,
    LimitViolation,
    NonFiniteInputError,
    Pose,
    ShapeError,
    UnknownOptionError,
)
from smarpod_pin.pose import rigid_motions
from smarpod_pin.workspace import BatchReachability, Collision

MM = 1e-3
DEG = math.pi / 180
# The closed-form IGM is a few products of O(1) numbers with O(1e-2 m) ones: rounding < 1e-15 m.
ROUND = 1e-15


def _key(r):
    return (r.leg, r.joint, r.side) if isinstance(r, LimitViolation) else (r.first, r.second)


def test_home_is_reachable(robot):
    r = robot.reachable(Pose())
    assert r.ok and bool(r) and r.reasons == () and r.tilt == 0.0
    assert str(r) == "reachable"


def test_travel_reasons_by_hand(robot):
    """x = 7 mm: q = x (cos30, sin30, 0), (-cos30, sin30, 0), (0, -1, 0) per leg
    (conventions.md, x = +1 mm): A radial 6.062 > 6, B radial -6.062 < -6, C tangential -7 < -6 mm."""
    r = robot.reachable(Pose.from_mm_deg(x=7.0))
    assert not r.ok and r.collisions == ()
    got = [(v.leg, v.joint, v.side, v.limit, v.unit) for v in r.limit_violations]
    assert got == [
        ("A", "radial", "upper", 6 * MM, "m"),
        ("B", "radial", "lower", -6 * MM, "m"),
        ("C", "tangential", "lower", -6 * MM, "m"),
    ]
    vals = [v.value for v in r.limit_violations]
    c30 = math.cos(30 * DEG)
    np.testing.assert_allclose(vals, [7 * MM * c30, -7 * MM * c30, -7 * MM], atol=ROUND)
    assert "leg A radial" in str(r) and " m " in str(r)


def test_tilt_reason_by_hand(robot):
    """ry = 33 deg about a pivot far above: the tilt is exactly 33 deg > 30 deg."""
    r = robot.reachable(Pose(ry=33 * DEG, pivot=(0.0, 0.0, 0.2)), collisions="none")
    tilt = [v for v in r.limit_violations if v.joint == "rotule_tilt"]
    assert len(tilt) == 1
    assert tilt[0].value == pytest.approx(33 * DEG, abs=1e-15)
    assert tilt[0].limit == robot.limits.rotule_tilt_max and tilt[0].unit == "rad"
    assert not r.collisions_checked and r.collisions == ()


def test_collision_reasons_by_hand(robot):
    """z = -2 mm is within every travel (radial -3.46, passive -4 mm), but the platform's
    underside (1.5 mm above the rotules) sinks 0.8 mm below the tangential carriages' tops."""
    r = robot.reachable(Pose.from_mm_deg(z=-2.0))
    assert not r.ok and r.limit_violations == ()
    assert {(c.first, c.second) for c in r.collisions} == {
        (f"{leg}_tangential_carriage_0", "platform_disc") for leg in "ABC"
    }
    for c in r.collisions:
        assert isinstance(c, Collision) and c.unit == "m"
        assert c.penetration == pytest.approx(0.8 * MM, abs=2e-6)  # coal's GJK/EPA tolerance 1e-6 m
    assert robot.reachable(Pose.from_mm_deg(z=-2.0), collisions="none").ok


def test_single_equals_limits_check(robot):
    """The batch's reasons are those of the pre-existing scalar :meth:`Limits.check`."""
    rng = np.random.default_rng(0)
    P = rng.uniform(-1, 1, (300, 6)) * np.array([8 * MM, 8 * MM, 5 * MM, 20 * DEG, 20 * DEG, 30 * DEG])
    res = robot.reachable_batch(P, collisions="none")
    R, _ = rigid_motions(P, robot.home_position)
    for k in range(len(P)):
        expected = robot.limits.check(res.q[k], R[k])
        assert list(res.reasons(k).limit_violations) == expected


def test_batch_equals_single(robot):
    rng = np.random.default_rng(1)
    P = np.vstack([
        random_poses_within_travel(robot, 60, seed=2),
        rng.uniform(-1, 1, (60, 6)) * np.array([7 * MM, 7 * MM, 4 * MM, 15 * DEG, 15 * DEG, 25 * DEG]),
    ])
    res = robot.reachable_batch(P)
    assert res.ok.any() and (~res.ok).any()
    # The single call builds R with the scalar rotation formula, the batch with the
    # vectorised one: they may differ by an ulp, so values compare to rounding (ROUND m;
    # collision depths to coal's GJK/EPA tolerance 1e-6 m) and no pose lies that close to a limit.
    for k, p in enumerate(P):
        one, many = robot.reachable(Pose(*p)), res.reasons(k)
        assert one.ok == res.ok[k]
        assert [_key(r) for r in one.reasons] == [_key(r) for r in many.reasons]
        np.testing.assert_allclose([v.value for v in one.limit_violations],
                                   [v.value for v in many.limit_violations], atol=ROUND)
        np.testing.assert_allclose([c.penetration for c in one.collisions],
                                   [c.penetration for c in many.collisions], atol=2e-6)
        np.testing.assert_allclose(one.q, res.q[k], atol=ROUND)
    # within-limits verdict is the IGM's
    np.testing.assert_array_equal(
        res.limit_violated[:, :18].any(axis=1), ~robot.limits.within(robot.igm_batch(P))
    )


def test_counts_and_labels(robot):
    P = np.array([[7e-3, 0, 0, 0, 0, 0], [0, 0, -2e-3, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    res = robot.reachable_batch(P)
    c = res.counts()
    assert c["A radial upper"] == 1 and c["C tangential lower"] == 1
    assert c["collision A_tangential_carriage_0 | platform_disc"] == 1
    assert res.ok.tolist() == [False, False, True]
    assert len(res.labels) == res.violated.shape[1] == 19 + robot.collision_checker.n_pairs


def test_feasible_mode_checks_only_feasible(robot):
    P = np.array([[7e-3, 0, 0, 0, 0, 0], [0, 0, -2e-3, 0, 0, 0]])
    res = robot.reachable_batch(P, collisions="feasible")
    assert res.collision_checked.tolist() == [False, True]
    assert np.isnan(res.penetration[0]).all() and res.colliding[1].sum() == 3
    full = robot.reachable_batch(P, collisions="all")
    np.testing.assert_array_equal(res.ok, full.ok)  # same verdict: only reasons may be fewer


def test_configurations_match_the_robot(robot):
    P = random_poses_within_travel(robot, 30, seed=3)
    ev = robot.pose_evaluator
    R, p = rigid_motions(P, robot.home_position)
    Q = ev.configurations(robot.igm_batch(P), R, p)
    for k in range(len(P)):
        M = robot.platform_placement(Q[k])
        M0 = robot.pose_to_se3(Pose(*P[k]))
        np.testing.assert_allclose(M.homogeneous, M0.homogeneous, atol=1e-15)
        np.testing.assert_allclose(robot.joints_of(Q[k]), robot.igm(Pose(*P[k])), atol=ROUND)
        assert np.abs(robot.closure_residual(Q[k])).max() < 1e-15


def test_input_errors(robot):
    with pytest.raises(InvalidInputError):
        robot.reachable((0, 0, 0, 0, 0, 0))
    with pytest.raises(ShapeError):
        robot.reachable_batch(np.zeros((3, 5)))
    with pytest.raises(NonFiniteInputError):
        robot.reachable_batch(np.full((1, 6), np.nan))
    with pytest.raises(UnknownOptionError):
        robot.reachable(Pose(), collisions="some")
    res = robot.reachable_batch(np.zeros((2, 6)))
    with pytest.raises(InvalidInputError):
        res.reasons(5)
    with pytest.raises(InvalidInputError):
        BatchReachability.concatenate([])


# -- datasheet --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ranges(robot):
    return robot.single_axis_ranges()


def test_translation_ranges_equal_the_exact_polytope(robot, ranges):
    """The general scan-and-bisect path against the closed form: at home orientation the
    travel range along an axis is the polytope's exact line range (bisection tolerance 1e-10 m)."""
    ws = robot.constant_orientation_workspace(0, 0, 0)
    for k, axis in enumerate("xyz"):
        lo, hi = ws.line_range(np.eye(3)[k])
        assert ranges[axis].travel == pytest.approx((lo, hi), abs=1e-10)


def test_range_bounds_and_reasons(robot, ranges):
    """Just inside a bound the pose is reachable, just beyond it is not, for a reason the row gives."""
    for k, row in enumerate(ranges.rows):
        assert row.travel[0] < 0 < row.travel[1]
        assert row.travel[0] <= row.reachable[0] and row.reachable[1] <= row.travel[1]
        tol = 1e-10 if row.unit == "m" else 1e-9
        for bound, beyond in ((row.reachable[0], row.beyond_lower), (row.reachable[1], row.beyond_upper)):
            v = np.zeros(6)
            v[k] = bound
            assert robot.reachable(Pose(*v)).ok
            assert not beyond.ok and beyond.reasons
            v[k] = bound + math.copysign(2 * tol, bound)
            assert not robot.reachable(Pose(*v)).ok
    # By hand: about z through E a rotule moves on its circle of radius e, so
    # q_tangential = -e sin(rz), q_radial = e (cos(rz) - 1), q_passive = 0: the 6 mm
    # tangential stroke ends rz at asin(6 mm / e) (bisection tolerance 1e-9 rad).
    e = robot.geometry.rotule_circumradius
    assert ranges["rz"].travel == pytest.approx((-math.asin(6 * MM / e), math.asin(6 * MM / e)), abs=1e-9)


def test_datasheet_travels_against_the_model(robot, ranges):
    """Datasheet single-axis full travels (thesis Table 2.2), +- half about home.

    Every one lies within the model's travel and rotule-tilt limits. With collisions:

    DOCUMENTED FINDING. With the assumed body shapes of the geometry file ([body]: a
    platform disc of radius 22 mm whose underside is 1.5 mm above the rotule centres,
    thickness 6 mm) the platform's underside is only 1.2 mm above the tangential
    carriages' tops (URDF shapes). So the platform hits the three tangential carriages at
    z = -1.2 mm and at tilts of about 3-4 deg, and the datasheet's Z (-2.5 mm), rx
    (+-8.5 deg) and ry (+-10 deg) travels are not collision-free in the model, though the
    real robot makes them: the rough shapes, not the kinematics, are wrong there. x, y and
    rz are reachable. This test pins the finding; when the shapes are corrected it must
    be updated.
    """
    assert ranges.all_within_travel
    short = {r.axis for r in ranges.rows if not r.datasheet_reachable}
    assert short == {"z", "rx", "ry"}
    for r in ranges.rows:
        if r.axis in short:
            ends = [b for b, lo_hi, d in ((r.beyond_lower, r.reachable[0], r.datasheet[0]),
                                          (r.beyond_upper, r.reachable[1], r.datasheet[1]))
                    if abs(lo_hi) < abs(d)]
            for b in ends:
                assert b.limit_violations == ()
                assert b.collisions and all(c.second == "platform_disc" and "tangential_carriage" in c.first
                                            for c in b.collisions)
    assert ranges["z"].reachable[0] == pytest.approx(-1.2 * MM, abs=2e-6)  # 1.2 mm gap, coal tolerance
    text = ranges.table()
    assert "NO" in text and "datasheet" in text and "deg" in text


def test_datasheet_values_are_read_from_the_geometry(robot, ranges):
    full = np.concatenate([robot.geometry.value("datasheet.full_travel_translation"),
                           robot.geometry.value("datasheet.full_travel_rotation")])
    np.testing.assert_allclose([r.datasheet[1] * 2 for r in ranges.rows], full, rtol=0, atol=0)
    np.testing.assert_allclose(full, [10 * MM, 10 * MM, 5 * MM, 17 * DEG, 20 * DEG, 35 * DEG], rtol=1e-15)


def test_limit_violation_type(robot):
    r = robot.reachable(Pose.from_mm_deg(x=7.0))
    assert all(isinstance(v, LimitViolation) for v in r.reasons)


def test_evaluator_pickles_to_identical_results(robot):
    """What a Dask worker on another process receives: a pickled evaluator, same answers."""
    import pickle

    P = np.random.default_rng(4).uniform(-1, 1, (200, 6)) * np.array([6e-3, 6e-3, 3e-3, 0.1, 0.1, 0.2])
    ev = pickle.loads(pickle.dumps(robot.pose_evaluator))
    a, b = ev.evaluate(P), robot.reachable_batch(P)
    for name in ("q", "tilt", "limit_violated", "penetration", "collision_checked"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
