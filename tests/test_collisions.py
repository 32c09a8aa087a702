"""Collision checker: pair classification, hand-made collisions, data reuse, pickling."""

from __future__ import annotations

import math
import pickle
import threading

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import NonFiniteInputError, Pose, ShapeError
from smarpod_pin.workspace.collisions import ACTIVE_CATEGORIES, CollisionChecker

MM = 1e-3


def _tolerance(checker: CollisionChecker) -> float:
    """coal's GJK/EPA stop on an absolute gap of gjk_tolerance / epa_tolerance [m]: a
    penetration depth is known to the larger of the two (1e-6 m by default)."""
    gd = pin.GeometryData(checker.geometry_model)
    req = gd.distanceRequests[0]
    return 2 * max(req.gjk_tolerance, req.epa_tolerance)


def _geom(robot, name):
    gm = robot.collision_model
    return gm.geometryObjects[gm.getGeometryId(name)]


def test_every_pair_is_checked_or_excluded_once(robot):
    ch = robot.collision_checker
    n = ch.geometry_model.ngeoms
    names = [(p.first, p.second) for p in ch.pairs + ch.excluded]
    assert len(names) == len(set(names)) == n * (n - 1) // 2
    assert len(ch.geometry_model.collisionPairs) == ch.n_pairs
    assert {p.category for p in ch.pairs} == set(ACTIVE_CATEGORIES)
    # the three kinds are all there
    cats = {p.category: p for p in ch.pairs}
    assert "leg-leg" in cats and "leg-platform" in cats
    base = [(p.first, p.second) for p in ch.pairs if p.category == "platform-base"]
    assert base == [("base_plate", "platform_disc")]


def test_excluded_pairs_are_the_construction_ones(robot):
    ch = robot.collision_checker
    for p in ch.excluded:
        a, b = p.first, p.second
        fixed = all(x == "base_plate" or "leg_mount" in x for x in (a, b))
        same_leg = a[:2] == b[:2] and a[1] == "_"
        rotule_body = "platform_disc" in (a, b) and any(k in a + b for k in ("rotule", "slide_carriage"))
        assert fixed or same_leg or rotule_body, (a, b, p.reason)
    # the rotule balls touch the platform's underside at home, by construction (distance 0)
    touching = [p for p in ch.excluded if "rotule" in p.first and p.second == "platform_disc"]
    assert len(touching) == 3
    for p in touching:
        assert abs(p.home_distance) <= _tolerance(ch)
    # the rough shapes of a leg's stacked stages overlap at home: that is why a leg is not
    # checked against itself
    assert any(p.home_distance < 0 for p in ch.excluded if "same leg" in p.reason)


def test_no_checked_pair_collides_at_home(robot):
    ch = robot.collision_checker
    q = robot.configuration(Pose())
    assert not ch.in_collision(q)
    assert ch.collisions(q) == []
    assert min(p.home_distance for p in ch.pairs) > 0


def test_robot_collision_model_untouched(robot):
    before = len(robot.collision_model.collisionPairs)
    CollisionChecker(robot.assembly)
    assert len(robot.collision_model.collisionPairs) == before


def test_platform_lowered_onto_the_tangential_carriages(robot):
    """z = -2 mm: the platform's underside goes below the tangential carriages' tops; the
    expected penetration is the vertical overlap, from the shapes' own placements."""
    ch = robot.collision_checker
    pose = Pose.from_mm_deg(z=-2.0)
    hits = ch.collisions(robot.configuration(pose))
    assert {(c.first, c.second) for c in hits} == {
        (f"{leg}_tangential_carriage_0", "platform_disc") for leg in "ABC"
    }
    data = robot.model.createData()
    gd = pin.GeometryData(robot.collision_model)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gd, robot.configuration(pose))
    gm = robot.collision_model
    carriage = "A_tangential_carriage_0"
    top = gd.oMg[gm.getGeometryId(carriage)].translation[2] + _geom(robot, carriage).geometry.halfSide[2]
    disc = _geom(robot, "platform_disc").geometry
    underside = gd.oMg[gm.getGeometryId("platform_disc")].translation[2] - disc.halfLength
    for c in hits:
        assert c.penetration == pytest.approx(top - underside, abs=_tolerance(ch))
        assert c.unit == "m" and "penetration" in str(c)


def test_legs_against_each_other(robot):
    """A hand-made configuration (outside travel, which the checker does not judge): legs
    A and B driven 26 mm inward meet near the centre."""
    ch = robot.collision_checker
    q = pin.neutral(robot.model)
    for leg in robot.assembly.legs[:2]:
        q[leg.idx_q[0]] = -26 * MM
    k = robot.assembly.platform_idx_q
    q[k + 2] = 30 * MM  # lift the platform out of the way
    hits = {(c.first, c.second) for c in ch.collisions(q)}
    assert hits, "legs A and B must collide"
    assert all(a[0] == "A" and b[0] == "B" for a, b in hits)
    assert ("A_radial_carriage_0", "B_radial_carriage_0") in hits


def test_platform_against_base(robot):
    ch = robot.collision_checker
    q = pin.neutral(robot.model)
    k = robot.assembly.platform_idx_q
    q[k + 2] = -robot.home_position[2] - 3 * MM  # platform sunk into the base plate
    hits = {(c.first, c.second) for c in ch.collisions(q)}
    assert ("base_plate", "platform_disc") in hits


def test_batch_equals_single_and_mask(robot):
    ch = robot.collision_checker
    poses = np.array([[0, 0, -2e-3, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0.1, 0, 0]])
    Q = robot.pose_evaluator.configurations(
        robot.igm_batch(poses), *__import__("smarpod_pin").pose.rigid_motions(poses, robot.home_position)
    )
    B = ch.penetrations_batch(Q)
    for n in range(3):
        np.testing.assert_array_equal(B[n], ch.penetrations(Q[n]))
    M = ch.penetrations_batch(Q, mask=np.array([False, True, True]))
    assert np.isnan(M[0]).all()
    np.testing.assert_array_equal(M[1:], B[1:])
    with pytest.raises(ShapeError):
        ch.penetrations_batch(np.zeros((2, 5)))
    with pytest.raises(NonFiniteInputError):
        ch.in_collision(np.full(robot.model.nq, np.nan))


def test_pickle_and_threads(robot):
    ch = robot.collision_checker
    q = robot.configuration(Pose.from_mm_deg(z=-2.0, rx=1.0))
    ref = ch.penetrations(q)
    ch2 = pickle.loads(pickle.dumps(ch))
    np.testing.assert_array_equal(ch2.penetrations(q), ref)
    datas = {}

    def work(i):
        datas[i] = ch._datas[0]
        np.testing.assert_array_equal(ch.penetrations(q), ref)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert datas[0] is not datas[1]  # one Pinocchio Data per thread
    assert ch._datas[0] is ch._datas[0]  # and reused across calls


def test_tilted_platform_penetration_grows(robot):
    """Past the contact, the penetration grows with the tilt (monotone on this segment)."""
    ch = robot.collision_checker
    pens = []
    for ry in (4.0, 6.0, 8.0):
        hits = ch.collisions(robot.configuration(Pose.from_mm_deg(ry=ry)))
        pens.append(max(c.penetration for c in hits))
    assert pens[0] < pens[1] < pens[2]
    assert math.isfinite(pens[2])


def test_answers_do_not_depend_on_the_previous_calls(robot):
    """coal's cached GJK guess is off: the same configuration gives bit-identical
    penetrations whatever was checked before (needed for identical chunked/Dask sweeps)."""
    ch = robot.collision_checker
    q = robot.configuration(Pose.from_mm_deg(z=-2.0))
    ref = ch.penetrations(q)
    rng = np.random.default_rng(7)
    for _ in range(10):
        ch.penetrations(robot.configuration(Pose.from_mm_deg(z=-rng.uniform(0, 2), rx=rng.uniform(3, 8))))
        np.testing.assert_array_equal(ch.penetrations(q), ref)
