"""Path checks (smarpod_pin.workspace.paths): the controller's straight move in pose coordinates.

Tolerances follow from the stopping criterion: the checker cuts the interval holding the
first failing sample until ``motion_bound * (fraction - last_safe) <= tolerance``, where
``motion_bound`` bounds every body's motion per unit of fraction; a body moving at ``v``
per unit of fraction (``v <= motion_bound``) thus meets its obstacle or limit between
``last_safe`` and ``fraction``, within ``tolerance`` [m] of body motion. Analytic contacts
are coal's distances (1e-9 m, tests/test_scene_robot.py), joint crossings the closed-form
IGM solved by Brent's method to 1e-15 in fraction, so ``tolerance + 1e-9`` m bounds every
comparison below.
"""

from __future__ import annotations

import itertools
import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel
from scipy.optimize import brentq

from smarpod_pin import Box, Cylinder, Pose, Scene, SmarPod, Sphere
from smarpod_pin.exceptions import (
    ArgumentTypeError,
    InvalidInputError,
    LimitViolation,
    NonFiniteInputError,
    OutOfRangeError,
    UnknownOptionError,
)
from smarpod_pin.limits import Limits
from smarpod_pin.singularity import gosselin_angeles
from smarpod_pin.velocity import length_scaled
from smarpod_pin.workspace.collisions import Collision, CollisionChecker
from smarpod_pin.workspace.paths import (
    MismatchedPosesError,
    MoveChecks,
    PathCheck,
    PathChecker,
    SingularityCrossing,
    check_path,
)
from smarpod_pin.workspace.reachability import ClearanceViolation, PoseEvaluator

GAP = 3e-3
#: Coal's precision on the analytic distances [m] (CLEARANCE_TOLERANCE).
COAL = 1e-9


def _at(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z]))


@pytest.fixture(scope="module")
def with_holder(robot) -> SmarPod:
    """A 10 x 10 x 2 mm holder on the platform, a flat pole-piece face ``GAP`` above it at home."""
    top = robot.platform_top
    z_face = robot.home_position[2] + top + 2e-3 + GAP
    return robot.with_scene(
        Scene()
        .add_sample("holder", Box((10e-3, 10e-3, 2e-3)), _at(0.0, 0.0, top + 1e-3))
        .add_obstacle("pole", Cylinder(5e-3, 4e-3), _at(0.0, 0.0, z_face + 2e-3))
    )


def _located(check: PathCheck) -> float:
    """Width [m] of body motion across the bracket of the first violation (the stopping criterion)."""
    v = check.first_violation
    assert v is not None and v.last_safe is not None and v.last_safe < v.fraction
    return (v.fraction - v.last_safe) * check.motion_bound


@pytest.mark.parametrize("tolerance", [1e-6, 1e-8])
def test_vertical_move_into_the_pole_piece(with_holder, tolerance):
    travel = 4.3e-3  # the holder moves by z = travel * fraction; contact at z = GAP
    c = with_holder.check_path(Pose(), Pose(z=travel), tolerance=tolerance)
    assert not c.ok and not c
    v = c.first_violation
    assert _located(c) <= tolerance
    assert abs(v.fraction * travel - GAP) <= tolerance + COAL
    assert v.last_safe * travel <= GAP + COAL <= v.fraction * travel + 2 * COAL
    assert any(isinstance(r, Collision) and {r.first, r.second} == {"holder", "pole"} for r in v.reasons)
    assert isinstance(v.pose, Pose) and abs(v.pose.z - v.fraction * travel) <= 1e-15
    # the poses checked: in order, up to the violation, each one's verdict as reachable_batch's
    assert np.all(np.diff(c.fractions) > 0) and c.fractions[0] == 0.0 and c.fractions[-1] == v.fraction
    ok = with_holder.reachable_batch(c.poses).ok
    assert ok[:-1].all() and not ok[-1]
    np.testing.assert_array_equal(c.q, with_holder.igm_batch(c.poses))
    assert c.min_clearance <= 0.0 and c.min_clearance_pair == ("holder", "pole")


def test_min_clearance_along_the_move(with_holder):
    margin, tol = 1e-3, 1e-6
    c = with_holder.check_path(Pose(), Pose(z=2.7e-3), min_clearance=margin, tolerance=tol)
    v = c.first_violation
    assert abs(v.fraction * 2.7e-3 - (GAP - margin)) <= tol + COAL and _located(c) <= tol
    (why,) = [r for r in v.reasons if isinstance(r, ClearanceViolation)]
    assert (why.first, why.second, why.margin) == ("holder", "pole", margin) and why.distance < margin


def test_a_move_that_stays_clear(with_holder, robot):
    c = with_holder.check_path(Pose(), Pose(z=2e-3))
    assert c.ok and c.first_violation is None
    assert c.min_clearance_pair == ("holder", "pole") and c.min_clearance_fraction == 1.0
    assert abs(c.min_clearance - (GAP - 2e-3)) <= COAL + 1e-12
    assert c.fractions[0] == 0.0 and c.fractions[-1] == 1.0
    bare = robot.check_path(Pose(), Pose(z=2e-3))
    assert bare.ok and bare.min_clearance == np.inf and bare.min_clearance_pair is None


def test_an_obstacle_in_the_middle_of_a_horizontal_move(robot):
    """A tip on the platform passes a post: both ends clear by 2 mm, contact when |x| = 1 mm."""
    top, E = robot.platform_top, robot.home_position
    h = top + 3e-3
    scene = (Scene().add_sample("tip", Sphere(0.5e-3), _at(0.0, 0.0, h))
             .add_obstacle("post", Sphere(0.5e-3), _at(E[0], E[1], E[2] + h)))
    r = robot.with_scene(scene)
    start, end = Pose(x=-3e-3), Pose(x=3e-3)
    assert r.reachable(start).ok and r.reachable(end).ok
    tol = 1e-6
    c = r.check_path(start, end, tolerance=tol)
    v = c.first_violation
    assert abs(v.fraction * 6e-3 - 2e-3) <= tol + COAL and _located(c) <= tol
    assert any(isinstance(x, Collision) and {x.first, x.second} == {"tip", "post"} for x in v.reasons)
    # the way back fails at the mirrored fraction
    back = r.check_path(end, start, tolerance=tol)
    assert abs(back.first_violation.fraction * 6e-3 - 2e-3) <= tol + COAL


def test_a_joint_travel_crossed_midway(robot):
    """Both ends within travel, leg A radial out between: the IGM is not affine in the angles."""
    a = Pose.from_mm_deg(-0.5, 0.4, 1.6, 10.2, -4.6, -17.4)
    b = Pose.from_mm_deg(-1.0, 2.2, 0.95, 6.3, -6.3, 5.7)
    assert robot.reachable(a).ok and robot.reachable(b).ok
    xa, xb = a.as_array(), b.as_array()

    def excess(s: float) -> float:
        return float(robot.igm(Pose.from_array((1 - s) * xa + s * xb))[0, 0] - robot.limits.upper[0, 0])

    s_true = brentq(excess, 0.5, 0.6, xtol=1e-15)  # the first crossing (q below the limit before)
    for tol in (1e-6, 1e-9):
        c = robot.check_path(a, b, tolerance=tol)
        v = c.first_violation
        assert v.last_safe <= s_true <= v.fraction
        assert (v.fraction - s_true) * c.motion_bound <= tol
        (lv,) = [x for x in v.reasons if isinstance(x, LimitViolation)]
        assert (lv.leg, lv.joint, lv.side, lv.unit) == ("A", "radial", "upper", "m")
        assert 0.0 < lv.value - lv.limit <= tol


def test_a_singularity_crossing_is_reported(robot):
    """With every limit widened and no collision, a path through a type II singularity is refused."""
    lim = robot.limits
    wide = Limits(np.full((3, 3), -1.0), np.full((3, 3), 1.0), np.pi, lim.leg_names, lim.joint_names)
    ev = PoseEvaluator.from_assembly(robot.assembly, robot.maps, wide, CollisionChecker(robot.assembly))
    pc = PathChecker(ev, robot.characteristic_length)
    end = Pose(rz=np.radians(100.0))  # about z through E the platform is singular at 90 deg
    tol = 1e-6
    c = check_path(pc, Pose(), end, tolerance=tol, collisions="none")
    v = c.first_violation
    (sc,) = [x for x in v.reasons if isinstance(x, SingularityCrossing)]
    assert sc.crossed and sc.fraction == v.fraction and "singularity" in str(sc)
    assert _located(c) <= tol
    # det A_L changes sign between the last safe pose and the violation
    R = np.array([Pose(rz=s * end.rz).rotation for s in (v.last_safe, v.fraction)])
    rho = np.einsum("nij,kj->nki", R, robot.maps.v - robot.home_position)
    det = np.linalg.det(length_scaled(gosselin_angeles(robot.maps, rho)[0], robot.characteristic_length))
    assert det[0] * det[1] < 0 and v.last_safe * 100.0 <= 90.0 <= v.fraction * 100.0


def test_no_violation_between_samples_is_missed(robot):
    """Against dense sampling (2001 poses a path): no failing dense pose before the reported violation.

    Random moves in a box wider than the travels, with a pole piece 0.8 mm above the holder:
    paths that stay ok, leave the travels, hit the pole or the robot itself.
    """
    top = robot.platform_top
    z_face = robot.home_position[2] + top + 2e-3 + 0.8e-3
    r = robot.with_scene(
        Scene()
        .add_sample("holder", Box((10e-3, 10e-3, 2e-3)), _at(0.0, 0.0, top + 1e-3))
        .add_obstacle("pole", Cylinder(5e-3, 4e-3), _at(0.0, 0.0, z_face + 2e-3))
    )
    rng = np.random.default_rng(21)
    wide = rng.uniform(-1, 1, (2, 40, 6)) * np.array([4e-3, 4e-3, 1.5e-3, *np.radians([8, 8, 10])])
    inside = random_poses_within_travel(robot, 80, seed=21, scale=1.3).reshape(2, 40, 6)
    tol = 1e-6
    s = np.linspace(0.0, 1.0, 2001)
    kinds = set()
    for a, b in zip(np.concatenate([wide[0], inside[0]]), np.concatenate([wide[1], inside[1]])):
        c = r.check_path(Pose.from_array(a), Pose.from_array(b), tolerance=tol)
        dense = r.reachable_batch((1 - s)[:, None] * a + s[:, None] * b).ok
        if c.ok:
            assert dense.all()
            kinds.add("ok")
            continue
        v = c.first_violation
        kinds.add("start" if v.last_safe is None else type(v.reasons[0]).__name__)
        if v.last_safe is not None:
            assert dense[s <= v.last_safe].all()  # certified up to the last safe pose
            assert (v.fraction - v.last_safe) * c.motion_bound <= tol
        if not dense.all():
            assert v.fraction <= s[np.argmax(~dense)] + tol / c.motion_bound
    assert {"ok", "start", "LimitViolation", "Collision"} <= kinds


def test_the_rate_bounds_hold(with_holder):
    """The certificates' premise: no body, joint, tilt or type II measure changes faster than bounded.

    Finite differences over 4000 steps of random moves (both conventions, relative and fixed
    pivots, and rotations about an axis): the corners of each body's local box, the joints,
    the rotule tilt and sigma_min(A_L) against :meth:`PathChecker.rates`.
    """
    from smarpod_pin.pose import PoseOptions
    from smarpod_pin.workspace import collision_shapes as shapes
    from smarpod_pin.workspace.paths import LinearMove
    from smarpod_pin.workspace.tilt import AxisRotation

    r, pc, ev = with_holder, with_holder.path_checker, with_holder.pose_evaluator
    gm, tb = r.collision_checker.geometry_model, r.collision_checker.tables
    E = r.home_position
    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 1.0, 4001)
    box = np.array([4e-3, 4e-3, 2e-3, 0.3, 0.3, 0.3])
    corners = []
    for go in gm.geometryObjects:
        lo, hi = np.array(go.geometry.aabb_local.min_), np.array(go.geometry.aabb_local.max_)
        corners.append(np.array(list(itertools.product(*zip(lo, hi)))))  # the 8 corners
    for k in range(16):
        a, b = rng.uniform(-1, 1, (2, 6)) * box
        conv, mode = ("thesis", "smaract")[k % 2], ("relative", "fixed")[(k // 2) % 2]
        pivot = None if k % 3 == 0 else tuple(rng.uniform(-0.02, 0.02, 3))
        if k % 4 == 3:
            axis = rng.normal(size=3)
            R0, p0 = Pose.from_array(a, convention=conv).rigid_motion(E)
            path = AxisRotation(axis / np.linalg.norm(axis), np.array(pivot or E), 0.8, R0, p0, conv)
        else:
            path = LinearMove(a, b, PoseOptions.make(conv, pivot, mode), E)
        rates = pc.rates(path)
        R, p = path.motions(s)
        q = r.maps.joints_batch(R, p)
        Rg, tg = shapes.placements(ev.configurations(q, R, p), tb)
        ds = s[1] - s[0]
        speed = np.zeros(len(corners))
        for g, cg in enumerate(corners):
            X = tg[:, g, None, :] + np.einsum("nij,kj->nki", Rg[:, g], cg)
            speed[g] = np.linalg.norm(np.diff(X, axis=0), axis=2).max() / ds
        pair = speed[pc.pair_first] + speed[pc.pair_second]
        assert (pair <= rates.pairs * (1 + 1e-9)).all() and speed.max() <= rates.motion * (1 + 1e-9)
        assert (np.abs(np.diff(q.reshape(-1, 9), axis=0)).max(axis=0) / ds <= rates.joints * (1 + 1e-9)).all()
        tilt = np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0))
        assert np.abs(np.diff(tilt)).max() / ds <= rates.tilt * (1 + 1e-9)
        sigma = pc._type_ii(R)[0]
        assert np.abs(np.diff(sigma)).max() / ds <= rates.sigma * (1 + 1e-9)


def test_other_conventions_and_a_fixed_pivot(with_holder):
    """Fixed pivot 4 mm above E (near the holder's top), smaract convention: as dense sampling."""
    c0 = tuple(with_holder.home_position + np.array([0.0, 0.0, 4e-3]))
    kw = {"convention": "smaract", "pivot": c0, "pivot_mode": "fixed"}
    s = np.linspace(0.0, 1.0, 2001)
    rng = np.random.default_rng(8)
    seen = set()
    for _ in range(8):
        a, b = rng.uniform(-1, 1, (2, 6)) * np.array([1e-3, 1e-3, 0.5e-3, *np.radians([12, 12, 12])])
        c = with_holder.check_path(Pose.from_array(a, **kw), Pose.from_array(b, **kw))
        dense = with_holder.reachable_batch((1 - s)[:, None] * a + s[:, None] * b, **kw).ok
        seen.add(c.ok)
        assert c.first_violation is None or c.first_violation.pose.pivot == c0
        if c.ok:
            assert dense.all()
        elif c.first_violation.last_safe is not None:
            assert dense[s <= c.first_violation.last_safe].all()
            if not dense.all():
                assert c.first_violation.fraction <= s[np.argmax(~dense)] + 1e-6 / c.motion_bound
    assert seen == {True, False}


def test_degenerate_and_threaded_checks(with_holder):
    """A move of length 0 is its pose's verdict; threads sharing the checker give the serial answers."""
    from concurrent.futures import ThreadPoolExecutor

    assert with_holder.check_path(Pose(x=1e-3), Pose(x=1e-3)).ok
    still = with_holder.check_path(Pose(z=4e-3), Pose(z=4e-3))
    assert not still.ok and still.first_violation.fraction == 0.0
    ends = [(Pose(), Pose(z=z)) for z in (2e-3, 3.5e-3, 4.3e-3, 5e-3)]
    serial = [with_holder.check_path(a, b) for a, b in ends]
    with ThreadPoolExecutor(4) as ex:
        threaded = list(ex.map(lambda ab: with_holder.check_path(*ab), ends * 2))
    for x, y in zip(serial * 2, threaded):
        np.testing.assert_array_equal(x.fractions, y.fractions)
        assert x.first_violation == y.first_violation


def test_check_moves(with_holder):
    seq = [Pose(), Pose(z=2e-3), Pose(z=4e-3), Pose(x=1e-3)]
    m = with_holder.check_moves(seq)
    assert isinstance(m, MoveChecks) and len(m) == 3 and not m.ok
    assert m.first_failure == 1 and m.failing is m[1]
    assert m[0].ok and not m[1].ok and not m[2].ok  # the move down from inside the pole fails at once
    assert m[2].first_violation.fraction == 0.0 and m[2].first_violation.last_safe is None
    assert abs(m[1].first_violation.fraction * 2e-3 - (GAP - 2e-3)) <= 1e-6 + COAL
    short = with_holder.check_moves(seq, stop_at_first=True)
    assert len(short) == 2 and short.first_failure == 1
    assert with_holder.check_moves(seq[:2]).ok


def test_the_result_is_a_plain_picklable_record(with_holder):
    c = with_holder.check_path(Pose(), Pose(z=4e-3))
    back = pickle.loads(pickle.dumps(c))
    assert back.first_violation == c.first_violation and back.ok == c.ok
    np.testing.assert_array_equal(back.poses, c.poses)
    held = [v for v in vars(c).values() if isinstance(v, (PathChecker, PoseEvaluator, CollisionChecker))]
    assert not held and "poses checked" in str(c)
    # the checker itself pickles (for workers) and gives the same answer
    pc = pickle.loads(pickle.dumps(with_holder.path_checker))
    again = check_path(pc, Pose(), Pose(z=4e-3))
    np.testing.assert_array_equal(again.fractions, c.fractions)


def test_bad_inputs_raise_typed_errors(robot):
    with pytest.raises(MismatchedPosesError, match="convention") as e:
        robot.check_path(Pose(), Pose(rx=0.01, convention="smaract"))
    assert (e.value.name, e.value.first, e.value.second) == ("convention", "thesis", "smaract")
    with pytest.raises(MismatchedPosesError, match=r"pivot \[m") as e:
        robot.check_path(Pose(pivot=(0.0, 0.0, 0.02)), Pose(x=1e-3))
    assert e.value.first == (0.0, 0.0, 0.02) and e.value.second is None
    with pytest.raises(MismatchedPosesError, match="pivot_mode"):
        robot.check_path(Pose(pivot_mode="fixed"), Pose(x=1e-3))
    with pytest.raises(MismatchedPosesError, match=r"poses\[1\] and poses\[2\]"):
        robot.check_moves([Pose(), Pose(x=1e-3), Pose(convention="smaract")])
    for bad in (0.0, -1e-6, 2e-3):
        with pytest.raises(OutOfRangeError, match=r"tolerance.* m") as e:
            robot.check_path(Pose(), Pose(x=1e-3), tolerance=bad)
        assert e.value.name == "tolerance" and e.value.value == bad
    with pytest.raises(NonFiniteInputError, match="tolerance"):
        robot.check_path(Pose(), Pose(x=1e-3), tolerance=float("nan"))
    with pytest.raises(NonFiniteInputError, match="min_clearance"):
        robot.check_path(Pose(), Pose(x=1e-3), min_clearance=float("nan"))
    with pytest.raises(OutOfRangeError, match=r"min_clearance.* m"):
        robot.check_path(Pose(), Pose(x=1e-3), min_clearance=-1e-3)
    with pytest.raises(NonFiniteInputError, match="x"):
        robot.check_path(Pose(), Pose(x=float("nan")))
    with pytest.raises(ArgumentTypeError, match="end"):
        robot.check_path(Pose(), (1e-3, 0, 0, 0, 0, 0))
    with pytest.raises(ArgumentTypeError, match="poses"):
        robot.check_moves(np.zeros((3, 6)))
    with pytest.raises(InvalidInputError, match="at least two"):
        robot.check_moves([Pose()])
    with pytest.raises(UnknownOptionError, match="collisions"):
        robot.check_path(Pose(), Pose(x=1e-3), collisions="feasible")
