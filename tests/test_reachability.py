"""Reachability (the vendor's IsPoseReachable with reasons) and the datasheet's single-axis travels."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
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
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace import BatchReachability, Collision

# The closed-form IGM is a few products of O(1) numbers with O(1e-2 m) ones: rounding < 1e-15 m.
ROUND = 1e-15
# coal's GJK/EPA stop on an absolute gap of 1e-6 m (gjk_tolerance, epa_tolerance): a
# penetration depth is known to twice that.
COAL = 2e-6
# A pose within every limit whose platform hits leg A's tangential carriage
# (rx = -2 deg, ry = 12.5 deg; derivation in test_collision_reasons_by_hand).
TILT_ONTO_A = np.array([0, 0, 0, -2 * DEG, 12.5 * DEG, 0])


def _key(r):
    return (r.leg, r.joint, r.side) if isinstance(r, LimitViolation) else (r.first, r.second)


def test_home_is_reachable(robot):
    r = robot.reachable(Pose())
    assert r.ok and bool(r) and r.reasons == () and r.tilt == 0.0
    assert str(r) == "reachable"


def test_travel_reasons_by_hand(robot):
    """x = 7 mm: q = x (cos30, sin30, 0), (-cos30, sin30, 0), (0, -1, 0) per leg
    (the conventions page, x = +1 mm): A radial 6.062 > 6, B radial -6.062 < -6, C tangential -7 < -6 mm."""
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
    """rx = -2 deg, ry = 12.5 deg (about E) is within every travel and the tilt limit, but
    tilts the platform down towards leg A (azimuth 30 deg) onto A's tangential carriage.

    By hand: the platform normal is n = R e_z = (sin ry, -sin rx cos ry, cos rx cos ry),
    the tilt theta = acos(n_z). The platform's lowest point is on its underside's rim
    (clearance c above E, radius r): z_low = h_E + c cos(theta) - r sin(theta), at
    c sin(theta) + r cos(theta) from the z axis towards n's horizontal part. The carriage
    top is at h_E + 0.29 mm (the dimensions: two 8.5 mm stages on the base plate's top, 17 mm,
    and the rotule centre at h_E = 16.71 mm). The lowest point lies over the inside of
    that top face (checked on the carriage's placement, over 1 mm from its edges), so the
    penetration is the vertical overlap top - z_low = 0.2318 mm: tilting the direction of
    separation off z adds the face's extent beyond that point, and a sideways way out is
    millimetres long.
    """
    pose = Pose(*TILT_ONTO_A)
    r = robot.reachable(pose)
    assert not r.ok and r.limit_violations == ()
    assert [(c.first, c.second) for c in r.collisions] == [("A_tangential_carriage_0", "platform_disc")]
    h_e = robot.home_position[2]
    c = robot.geometry.value("dimensions.platform_clearance")
    rad = robot.geometry.value("dimensions.platform_radius")
    rx, ry = pose.rx, pose.ry
    n = np.array([math.sin(ry), -math.sin(rx) * math.cos(ry), math.cos(rx) * math.cos(ry)])
    theta = math.acos(n[2])
    low = np.append(n[:2] / np.linalg.norm(n[:2]) * (c * math.sin(theta) + rad * math.cos(theta)),
                    h_e + c * math.cos(theta) - rad * math.sin(theta))
    top = h_e + 0.29 * MM
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(robot.model, robot.model.createData(), gm, gd, robot.configuration(pose))
    k = gm.getGeometryId("A_tangential_carriage_0")
    half = gm.geometryObjects[k].geometry.halfSide
    assert gd.oMg[k].translation[2] + half[2] == pytest.approx(top, abs=ROUND)
    assert np.all(np.abs(gd.oMg[k].actInv(low)[:2]) < half[:2] - 1 * MM)
    for col in r.collisions:
        assert isinstance(col, Collision) and col.unit == "m"
        # coal gives 0.24157 mm at its default epa_tolerance (1e-6 m) and converges to the
        # hand value (to 1e-11 m) at epa_tolerance 1e-10 m: the difference is EPA's stop
        assert col.penetration == pytest.approx(top - low[2], abs=COAL)
    assert robot.reachable(pose, collisions="none").ok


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
    P = np.array([[7e-3, 0, 0, 0, 0, 0], TILT_ONTO_A, [0, 0, 0, 0, 0, 0]])
    res = robot.reachable_batch(P)
    c = res.counts()
    assert c["A radial upper"] == 1 and c["C tangential lower"] == 1
    assert c["collision A_tangential_carriage_0 | platform_disc"] == 1
    assert res.ok.tolist() == [False, False, True]
    assert len(res.labels) == res.violated.shape[1] == 19 + robot.collision_checker.n_pairs


def test_feasible_mode_checks_only_feasible(robot):
    """Pose 0, z = -5.5 mm, is beyond the radial and passive travels of every leg
    (sqrt(3) z = -9.53 mm, 2 z = -11 mm), its platform sinks 0.79 mm into the three
    tangential carriages and its rails into the base plate (test_collisions); pose 1 is within
    every limit and collides with A's carriage (test_collision_reasons_by_hand). "feasible"
    checks pose 1 only."""
    P = np.array([[0, 0, -5.5e-3, 0, 0, 0], TILT_ONTO_A])
    res = robot.reachable_batch(P, collisions="feasible")
    assert res.collision_checked.tolist() == [False, True]
    assert res.limit_violated.sum(axis=1).tolist() == [6, 0]
    assert np.isnan(res.penetration[0]).all() and res.colliding[1].sum() == 1
    full = robot.reachable_batch(P, collisions="all")
    assert full.collision_checked.all() and full.colliding.sum(axis=1).tolist() == [6, 1]
    np.testing.assert_array_equal(res.ok, full.ok)  # same verdict: only reasons may be fewer
    np.testing.assert_array_equal(res.penetration[1], full.penetration[1])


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

    Every one lies within the model's travel and rotule-tilt limits, and is collision-free
    with the shapes of the geometry file's [dimensions] (platform underside 5 mm above the rotule
    centres: the value the file documents as chosen for that; with 1.5 mm the platform hit
    the tangential carriages at z = -1.2 mm and tilts of 3-4 deg). The model's own ranges
    are reported beside them; each end is set by a named limit or collision.
    """
    assert ranges.all_within_travel
    assert {r.axis for r in ranges.rows if not r.datasheet_reachable} == set()
    for r in ranges.rows:
        assert r.reachable[0] <= r.datasheet[0] and r.reachable[1] >= r.datasheet[1]
        for b in (r.beyond_lower, r.beyond_upper):
            assert b.limit_violations or b.collisions
    # x, y, z and rz end at actuator travel (hand values: x +-6 mm, z +-6/sqrt(3) mm)
    assert ranges["x"].reachable[1] == pytest.approx(6 * MM, abs=1e-9)
    assert ranges["z"].reachable[0] == pytest.approx(-6 / np.sqrt(3) * MM, abs=1e-9)
    # ry ends where the tangential carriages touch the platform (coal tolerance 1e-6)
    assert all(c.second == "platform_disc" and "tangential_carriage" in c.first
               for c in ranges["ry"].beyond_upper.collisions)
    text = ranges.table()
    assert "yes" in text and "datasheet" in text and "deg" in text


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
