"""Collision checker: pair classification, hand-made collisions, data reuse, pickling."""

from __future__ import annotations

import math
import pickle
import threading

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import NonFiniteInputError, Pose, ShapeError
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace.collisions import ROBOT_CATEGORIES, CollisionChecker


def _tolerance(checker: CollisionChecker) -> float:
    """coal's GJK/EPA stop on an absolute gap of gjk_tolerance / epa_tolerance [m]: a
    penetration depth is known to the larger of the two (1e-6 m by default)."""
    gd = pin.GeometryData(checker.geometry_model)
    req = gd.distanceRequests[0]
    return 2 * max(req.gjk_tolerance, req.epa_tolerance)


def _geom(robot, name):
    gm = robot.collision_model
    return gm.geometryObjects[gm.getGeometryId(name)]


def _placements(robot, q_pin):
    """The collision model's geometry placements in ``B`` at ``q_pin`` (independent of coal)."""
    data = robot.model.createData()
    gd = pin.GeometryData(robot.collision_model)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gd, q_pin)
    return gd


def _box_top(robot, gd, name):
    """Height [m] of the top face of an axis-upright box (the stages and the base plate)."""
    k = robot.collision_model.getGeometryId(name)
    return gd.oMg[k].translation[2] + _geom(robot, name).geometry.halfSide[2]


def _box_bottom(robot, gd, name):
    """Height [m] of the lowest point of a box, whatever its orientation: its centre less its half
    extent along z, the sum of its half sides times the z components of its axes."""
    k = robot.collision_model.getGeometryId(name)
    M = gd.oMg[k]
    return M.translation[2] - float(np.abs(M.rotation[2]) @ _geom(robot, name).geometry.halfSide)


def _disc_underside(robot, gd):
    """Height [m] of the platform disc's underside while the platform is not tilted."""
    k = robot.collision_model.getGeometryId("platform_disc")
    return gd.oMg[k].translation[2] - _geom(robot, "platform_disc").geometry.halfLength


def test_every_pair_is_checked_or_excluded_once(robot):
    ch = robot.collision_checker
    n = ch.geometry_model.ngeoms
    names = [(p.first, p.second) for p in ch.pairs + ch.excluded]
    assert len(names) == len(set(names)) == n * (n - 1) // 2
    assert len(ch.geometry_model.collisionPairs) == ch.n_pairs
    assert {p.category for p in ch.pairs} == set(ROBOT_CATEGORIES)
    # the three kinds are all there
    cats = {p.category: p for p in ch.pairs}
    assert "leg-leg" in cats and "leg-platform" in cats
    base = [(p.first, p.second) for p in ch.pairs if p.category == "platform-base"]
    assert base == [("base_plate", "platform_disc"), *(("base_plate", f"{leg}_socket_0") for leg in "ABC")]


def test_excluded_pairs_are_the_construction_ones(robot):
    ch = robot.collision_checker
    for p in ch.excluded:
        a, b = p.first, p.second
        fixed = all(x == "base_plate" or "leg_mount" in x for x in (a, b))
        on_platform = all(x == "platform_disc" or x.endswith("_socket_0") for x in (a, b))
        same_leg = a[:2] == b[:2] and a[1] == "_"  # a leg's socket included
        ball_or_neck = any(x.endswith(("_rotule_0", "_rotule_neck_0")) for x in (a, b))
        rotule = "platform_disc" in (a, b) and ball_or_neck
        assert fixed or on_platform or same_leg or rotule, (a, b, p.reason)
    # A rotule's ball is joined to the platform by its socket. The disc covers the rotule
    # (e = 15.96 mm < its radius 22 mm), so at home the ball's top is the clearance c minus the
    # ball radius r_b below the underside: c - r_b (5 - 1.5 = 3.5 mm nominal); the socket holds
    # the ball (they overlap). GJK distance tolerance: _tolerance.
    joined = [p for p in ch.excluded if p.first.endswith("_rotule_0") and p.second == "platform_disc"]
    assert len(joined) == 3
    clearance = robot.geometry.value("dimensions.platform_clearance")
    for p in joined:
        ball = _geom(robot, p.first).geometry.radius
        assert p.home_distance == pytest.approx(clearance - ball, abs=_tolerance(ch))
    held = [p for p in ch.excluded if p.first.endswith("_rotule_0") and p.second.endswith("_socket_0")]
    assert [p.first[0] for p in held] == [p.second[0] for p in held] == list("ABC")
    assert all(p.home_distance < 0 and "tilt limit" in p.reason for p in held)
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
    """Lowering the platform: its underside meets the three tangential carriages' tops.

    At home the gap is the vertical one between the shapes' placements (by hand: the two
    stages stand on the base plate's top, so the carriage top is 2 x 8.5 = 17 mm above it, and
    the rotule centre is h_E = 16.71 mm above it, so the gap is c - 0.29 mm = 4.71 mm). That is
    more than the z travel 6 mm / sqrt(3) = 3.46 mm (radial stroke sqrt(3) z, docs: conventions),
    so the contact lies beyond travel; the checker does not judge travel, and z = -5.5 mm gives
    the vertical overlap top - underside = 0.79 mm (a horizontal way out is longer: the disc
    reaches 0.54 mm past the carriage's inner edge at home, and the carriage has moved in by
    sqrt(3) 5.5 = 9.5 mm). The rails, moving down with the rotules, reach into the base plate
    there too, by their lowest point's depth (pushing a long thin rail sideways out of the plate
    is longer). Expected values from the shapes' own placements; coal: _tolerance.
    """
    ch = robot.collision_checker
    gd0 = _placements(robot, robot.configuration(Pose()))
    carriages = [p for p in ch.pairs if "tangential_carriage" in p.first and p.second == "platform_disc"]
    assert len(carriages) == 3
    z_travel = -robot.limits.lower[0, 0] / math.sqrt(3)  # radial q = sqrt(3) z hits -6 mm
    clearance = robot.geometry.value("dimensions.platform_clearance")
    for p in carriages:
        gap = _disc_underside(robot, gd0) - _box_top(robot, gd0, p.first)
        assert gap == pytest.approx(clearance - 0.29 * MM, abs=1e-15)  # placements vs hand: rounding
        assert p.home_distance == pytest.approx(gap, abs=_tolerance(ch))
        assert gap > z_travel
    q = robot.configuration(Pose.from_mm_deg(z=-5.5))
    hits = ch.collisions(q)
    assert {(c.first, c.second) for c in hits} == {
        *((f"{leg}_tangential_carriage_0", "platform_disc") for leg in "ABC"),
        *(("base_plate", f"{leg}_slide_rail_0") for leg in "ABC"),
    }
    gd = _placements(robot, q)
    underside = _disc_underside(robot, gd)
    for c in hits:
        if c.first == "base_plate":
            depth = _box_top(robot, gd, "base_plate") - _box_bottom(robot, gd, c.second)
        else:
            depth = _box_top(robot, gd, c.first) - underside
        assert c.penetration == pytest.approx(depth, abs=_tolerance(ch))
        assert c.unit == "m" and "penetration" in str(c)
        assert "(assumed: " in str(c)  # every shape here rests on assumed dimensions


def test_legs_against_each_other(robot):
    """A hand-made configuration (outside travel, which the checker does not judge): legs
    A and B driven 26 mm inward meet near the centre, and C's slide there (its rail reaches to
    4 mm of the centre)."""
    ch = robot.collision_checker
    q = pin.neutral(robot.model)
    for leg in robot.assembly.legs[:2]:
        q[leg.idx_q[0]] = -26 * MM
    k = robot.assembly.platform_idx_q
    q[k + 2] = 30 * MM  # lift the platform out of the way
    hits = {(c.first, c.second) for c in ch.collisions(q)}
    assert hits, "legs A and B must collide"
    assert all(a[0] in "AB" and b[0] in "BC" and a[0] != b[0] for a, b in hits)
    assert ("A_radial_carriage_0", "B_radial_carriage_0") in hits
    assert {b for _, b in hits if b[0] == "C"} <= {"C_slide_rail_0", "C_slide_block_0"}


def test_platform_against_base(robot):
    """A hand-made configuration (platform alone moved): the platform's underside sunk 1 mm
    below the base plate's top. The penetration is that vertical overlap: pushing the disc
    (3 mm thick) down through the 3 mm plate, or sideways out of the 115 x 101.4 mm plate
    (disc radius 22 mm), is longer. Expected value from the shapes' placements; coal: _tolerance.
    The sockets, hanging below the underside, are deeper in the plate."""
    ch = robot.collision_checker
    q = pin.neutral(robot.model)
    k = robot.assembly.platform_idx_q
    clearance = robot.geometry.value("dimensions.platform_clearance")
    q[k + 2] = -robot.home_position[2] - clearance - 1 * MM  # underside at z = -1 mm
    hits = {(c.first, c.second): c.penetration for c in ch.collisions(q)}
    assert ("base_plate", "platform_disc") in hits
    gd = _placements(robot, q)
    overlap = _box_top(robot, gd, "base_plate") - _disc_underside(robot, gd)
    assert overlap == pytest.approx(1 * MM, abs=1e-15)  # the plate's top is z = 0
    assert hits[("base_plate", "platform_disc")] == pytest.approx(overlap, abs=_tolerance(ch))


def test_batch_equals_single_and_mask(robot):
    ch = robot.collision_checker
    # z = -5.5 mm (3 carriages, 3 rails) and rx = -2, ry = 12.5 deg collide (tests above,
    # test_reachability), home does not
    poses = np.array([[0, 0, -5.5e-3, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, -2 * DEG, 12.5 * DEG, 0]])
    Q = robot.pose_evaluator.configurations(
        robot.igm_batch(poses), *__import__("smarpod_pin").pose.rigid_motions(poses, robot.home_position)
    )
    B = ch.penetrations_batch(Q)
    assert (~np.isnan(B)).sum(axis=1).tolist() == [6, 0, 1]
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
    q = robot.configuration(Pose.from_mm_deg(rx=-2.0, ry=12.5))  # hits A's tangential carriage
    ref = ch.penetrations(q)
    assert (~np.isnan(ref)).sum() == 1
    ch2 = pickle.loads(pickle.dumps(ch))
    np.testing.assert_array_equal(ch2.penetrations(q), ref)
    datas = {}

    def work(i):
        datas[i] = ch.thread_datas[0]
        np.testing.assert_array_equal(ch.penetrations(q), ref)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert datas[0] is not datas[1]  # one Pinocchio Data per thread
    assert ch.thread_datas[0] is ch.thread_datas[0]  # and reused across calls


def test_tilted_platform_penetration_grows(robot):
    """Tilting about y through E lowers the platform's +x side onto leg A's tangential carriage.

    The lowest point of the platform is its underside's rim at azimuth 0 (the point
    E0 + c R e_z + r R e_x), at z_low = h_E + c cos(ry) - r sin(ry) (c clearance, r disc
    radius). While z_low is above the carriages' tops, the horizontal plane through the
    tops separates them: no collision (ry = 12 deg). Past the contact (about 12.07 deg,
    within the ry travel of 13.68 deg) only A's carriage is hit and the penetration grows
    with the tilt (monotone on this segment). It is the smallest overlap over all
    directions, so at most the vertical one, top - z_low (here the rim crosses the
    carriage's side edge, so it is smaller, by 1.4 um at 13 deg): coal's EPA to _tolerance.
    """
    ch = robot.collision_checker
    h_e = robot.home_position[2]
    c = robot.geometry.value("dimensions.platform_clearance")
    r = robot.geometry.value("dimensions.platform_radius")
    pens = []
    for ry in (12.0, 12.5, 13.0, 13.5):
        q = robot.configuration(Pose.from_mm_deg(ry=ry))
        top = _box_top(robot, _placements(robot, q), "A_tangential_carriage_0")
        vertical = top - (h_e + c * math.cos(ry * DEG) - r * math.sin(ry * DEG))
        hits = ch.collisions(q)
        if vertical < 0:
            assert hits == []
            continue
        assert [(h.first, h.second) for h in hits] == [("A_tangential_carriage_0", "platform_disc")]
        assert 0 < hits[0].penetration <= vertical + _tolerance(ch)
        pens.append(hits[0].penetration)
    assert len(pens) == 3 and pens[0] < pens[1] < pens[2]


def test_answers_do_not_depend_on_the_previous_calls(robot):
    """coal's cached GJK guess is off: the same configuration gives bit-identical
    penetrations whatever was checked before (needed for identical chunked/Dask sweeps)."""
    ch = robot.collision_checker
    q = robot.configuration(Pose.from_mm_deg(ry=13.0))  # A's carriage, an edge contact
    ref = ch.penetrations(q)
    assert (~np.isnan(ref)).sum() == 1
    rng = np.random.default_rng(7)
    hit = 0
    for _ in range(10):  # other contacts of the platform with A's carriage before each call
        pose = Pose.from_mm_deg(rx=-rng.uniform(0, 3), ry=rng.uniform(12.3, 13.5))
        other = ch.penetrations(robot.configuration(pose))
        hit += int((~np.isnan(other)).any())
        np.testing.assert_array_equal(ch.penetrations(q), ref)
    assert hit == 10
