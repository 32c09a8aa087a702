"""Direct geometric model: Newton in the passive values, pose recovery, batch.

Tolerances. The Newton solvers stop when every distance error is at most
``TOL = 1e-15`` m (or the step is at the rounding level). At the solution the
passive values are then exact to about ``cond(J) * 1e-15`` m (cond of the 3 x 3
Jacobian in metres: below 10 inside the travel), the rotule points likewise, and
the rotation, recovered from points ``e = 16 mm`` apart, to ``1e-15 / 0.016``,
about 1e-13 rad. The required 1e-12 m / 1e-12 rad is therefore met with a margin
of 10 or more; where a test asserts a tighter or looser bound it says why.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel, smooth_trajectory

from smarpod_pin import (
    ActuatorLimitError,
    ArgumentTypeError,
    InvalidInputError,
    NoAssemblyError,
    NoFeasibleAssemblyError,
    NonFiniteInputError,
    Pose,
    ShapeError,
    SmarPod,
    UnknownOptionError,
)
from smarpod_pin.dgm import (
    HAS_KERNEL,
    TOL,
    DGMProjection,
    DGMResult,
    DGMSolver,
    ModeSolver,
    solve,
)
from smarpod_pin.dgm.result import new_pose, new_result
from smarpod_pin.exceptions import ConvergenceError
from smarpod_pin.geometry import Geometry, LegDeviation
from smarpod_pin.pose import DEFAULT_POSE_OPTIONS, PoseOptions
from smarpod_pin.rotations import angles as rot_angles
from smarpod_pin.rotations import angles_of_entries, matrix_entries
from smarpod_pin.rotations import matrix as rot_matrix

ROUND_TRIP = 1e-12  # the required accuracy [m] and [rad]; see the module docstring


@pytest.fixture(scope="module")
def poses(robot):
    return random_poses_within_travel(robot, 1200, seed=11)


def _assert_pose(actual: np.ndarray, expected: np.ndarray, tol: float = ROUND_TRIP) -> None:
    err = np.abs(np.asarray(actual) - np.asarray(expected))
    assert err[..., :3].max() <= tol, f"translation error {err[..., :3].max():.3e} m"
    assert err[..., 3:].max() <= tol, f"rotation error {err[..., 3:].max():.3e} rad"


# -- round trip ---------------------------------------------------------------------------
def test_round_trip_batch_1000_poses(robot, poses):
    Q = robot.igm_batch(poses)
    for select in ("feasible", "track", "nearest"):
        res = robot.dgm_batch(Q[:, :, :2], select=select)
        _assert_pose(res.poses, poses)
        np.testing.assert_allclose(res.q, Q, rtol=0, atol=ROUND_TRIP)
        assert res.feasible.all() and (res.mode == 0).all()
        assert res.residual.max() <= ROUND_TRIP


def test_round_trip_single_subset(robot, poses):
    for p in poses[:150]:
        pose = Pose.from_array(p)
        qa = robot.igm(pose)[:, :2]
        cold = robot.dgm(qa)  # no guess: the mode inside the limits
        warm = robot.dgm(qa.ravel(), guess=Pose())  # flat (6,) input, Newton from home
        for r in (cold, warm):
            _assert_pose(r.pose.as_array(), p)
            assert r.residual <= ROUND_TRIP
            assert r.feasible and r.mode == 0 and r.mode_name == "working"


def test_round_trip_other_conventions_and_pivots(robot, poses):
    pivot = np.array([1e-3, -2e-3, 0.02])
    for conv in ("thesis", "smaract"):
        for mode in ("relative", "fixed"):
            # The same numbers in another convention/pivot are another motion: keep those in travel.
            Q = robot.igm_batch(poses, convention=conv, pivot=pivot, pivot_mode=mode)
            P = poses[robot.limits.within(Q)][:50]
            assert len(P) == 50
            for p in P[:20]:
                pose = Pose.from_array(p, convention=conv, pivot=tuple(pivot), pivot_mode=mode)
                qa = robot.igm(pose)[:, :2]
                r = robot.dgm(qa, convention=conv, pivot=pivot, pivot_mode=mode)
                _assert_pose(r.pose.as_array(), p)
                assert r.pose.convention == conv and r.pose.pivot_mode == mode
            Q = robot.igm_batch(P, convention=conv, pivot=pivot, pivot_mode=mode)
            b = robot.dgm_batch(Q[:, :, :2], convention=conv, pivot=pivot, pivot_mode=mode)
            _assert_pose(b.poses, P)
            assert b.pose(3).convention == conv


def test_scalar_angles_match_rotations(robot, poses):
    for p in poses[:50]:
        R = Pose.from_array(p).rotation
        for conv in ("thesis", "smaract"):
            # Same formulas in floats and in numpy: equal to rounding (a few eps).
            a = angles_of_entries(R.ravel().tolist(), conv)
            np.testing.assert_allclose(a, rot_angles(R, conv), atol=1e-15)


# -- the equations, their Jacobian and Newton ---------------------------------------------
def test_jacobian_matches_finite_differences(robot):
    dgm = solver_of(robot)
    rng = np.random.default_rng(0)
    for _ in range(10):
        b = dgm.lines(rng.uniform(-5e-3, 5e-3, 6).tolist())
        s = rng.uniform(-8e-3, 8e-3, 3)
        J = dgm.jacobian(s, b)
        h = 1e-6
        cols = [(dgm.residual(s + h * e, b) - dgm.residual(s - h * e, b)) / (2 * h) for e in np.eye(3)]
        fd = np.column_stack(cols)
        # Central differences of a quadratic are exact up to rounding: |e| ~ 1e-2 m,
        # so eps * 1e-2 / h ~ 2e-12; the Jacobian entries are O(1).
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-9)
        Jb = dgm.jacobian_batch(s[None], np.array(b).reshape(1, 3, 3))[0]
        np.testing.assert_allclose(Jb, J, atol=1e-15)


def test_newton_stops_below_tol_and_counts_iterations(robot, poses):
    dgm = solver_of(robot)
    q = robot.igm(Pose.from_array(poses[0]))
    b = dgm.lines(q[:, :2].ravel().tolist())
    x, y, z, it, err = dgm.newton(b, (0.0, 0.0, 0.0))
    assert err <= TOL and 1 <= it <= 8
    assert np.abs(dgm.residual((x, y, z), b)).max() <= TOL
    x2, y2, z2, it2, _ = dgm.newton(b, (x, y, z))  # already converged: no iteration
    assert it2 == 0 and (x2, y2, z2) == (x, y, z)


def test_residual_is_pinocchio_closure(robot, poses):
    for p in poses[:30]:
        qa = robot.igm(Pose.from_array(p))[:, :2]
        r = robot.dgm(qa)
        q_pin = robot.configuration_from(r.q, r.placement)
        closure = np.linalg.norm(robot.closure_residual(q_pin), axis=1).max()
        # The reported residual is that same norm, computed in floats instead of Pinocchio:
        # they agree to rounding (eps * 0.03 m ~ 1e-17).
        assert closure <= ROUND_TRIP and abs(closure - r.residual) <= 1e-16


def test_result_views(robot):
    r = robot.dgm(np.zeros((3, 2)))
    assert isinstance(r, DGMResult)
    np.testing.assert_allclose(r.passive, 0.0, atol=ROUND_TRIP)
    assert r.placement.isApprox(robot.home_placement, 1e-12)
    assert r.violations == () and r.folded == (False, False, False)
    assert r.q.shape == (3, 3) and r.rotation.shape == (3, 3) and r.translation.shape == (3,)
    assert "DGMResult(pose=Pose(" in repr(r)


# -- projection on the Pinocchio model ---------------------------------------------------
def test_projection_agrees_with_newton(robot, poses):
    for p in poses[:40]:
        pose = Pose.from_array(p)
        qa = robot.igm(pose)[:, :2]
        fast = robot.dgm(qa)
        for guess in (None, Pose(), fast):
            slow = robot.dgm_projection(qa, guess)
            # Both stop at 1e-15 m residuals (projection: Pinocchio's max-norm): the two
            # solutions agree to ~1e-15 m in positions; 1e-12 m is required.
            np.testing.assert_allclose(slow.q, fast.q, rtol=0, atol=ROUND_TRIP)
            np.testing.assert_allclose(slow.translation, fast.translation, rtol=0, atol=ROUND_TRIP)
            np.testing.assert_allclose(slow.rotation, fast.rotation, rtol=0, atol=ROUND_TRIP)
            _assert_pose(slow.pose.as_array(), p)
            assert slow.residual <= TOL and slow.mode == fast.mode and slow.feasible


def test_projection_jacobian_along_integrate(robot, poses):
    proj = DGMProjection(robot.assembly, robot.maps, solver_of(robot))
    q0 = robot.configuration(Pose.from_array(poses[1]))
    q0[proj.idx_pas_q] += 1e-4  # off the closure
    J = proj.jacobian(q0)
    h = 1e-7
    fd = np.empty((9, 9))
    for k, col in enumerate(proj.unknown_v):
        dv = np.zeros(robot.model.nv)
        dv[col] = h
        plus = proj.residual(pin.integrate(robot.model, q0, dv))
        minus = proj.residual(pin.integrate(robot.model, q0, -dv))
        fd[:, k] = (plus - minus) / (2 * h)
    # Central differences: truncation h^2 * |r'''| ~ 1e-14 * 1e-2 and rounding
    # eps * 3e-2 m / h ~ 7e-11; entries O(1) (m/m) and O(1e-2) (m/rad).
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-8)


def test_projection_follows_its_start(robot):
    qa = np.zeros((3, 2))
    folded = next(m for m in robot.dgm_all(qa) if m.mode == 7)
    r = robot.dgm_projection(qa, folded)
    np.testing.assert_allclose(r.q, folded.q, atol=ROUND_TRIP)
    assert r.mode == 7 and not r.feasible


# -- assembly-mode selection --------------------------------------------------------------
def test_far_guess_still_gives_the_feasible_mode(robot, poses):
    pose = Pose.from_array(poses[2])
    qa = robot.igm(pose)[:, :2]
    modes = robot.dgm_all(qa)
    for far in [m for m in modes if not m.feasible]:
        # Newton from a folded mode's pose tracks that mode...
        tracked = robot.dgm(qa, guess=far.pose)
        assert tracked.mode == far.mode and not tracked.feasible
        np.testing.assert_allclose(tracked.q, far.q, atol=ROUND_TRIP)
        # ...and asking for the feasible mode returns the robot's one.
        r = robot.dgm(qa, guess=far.pose, select="feasible")
        assert r.feasible and r.mode == 0
        _assert_pose(r.pose.as_array(), poses[2])
        near = robot.dgm(qa, guess=far, select="nearest")
        assert near.mode == far.mode
    b = robot.dgm_batch(np.broadcast_to(qa, (4, 3, 2)), guess=modes[-1].pose, select="feasible")
    assert b.feasible.all()
    _assert_pose(b.poses, np.broadcast_to(poses[2], (4, 6)))
    nb = robot.dgm_batch(np.broadcast_to(qa, (2, 3, 2)), guess=modes[-1], select="nearest")
    assert (nb.mode == modes[-1].mode).all()


def test_guess_types(robot, poses):
    pose = Pose.from_array(poses[3])
    q = robot.igm(pose)
    qa = q[:, :2]
    for g in (pose, robot.dgm(qa), q, q[:, 2]):
        _assert_pose(robot.dgm(qa, guess=g).pose.as_array(), poses[3])
    with pytest.raises(ShapeError):
        robot.dgm(qa, guess=np.zeros(4))


def test_warm_started_trajectory_stays_on_one_mode(robot):
    traj = smooth_trajectory(10_000)
    Q = robot.igm_batch(traj)[:, :, :2]
    res = robot.dgm_batch(Q, warm_start=True)
    assert (res.mode == 0).all() and res.feasible.all()
    _assert_pose(res.poses, traj)
    # Steps are a few um: the passive values move by about as much, never by the >= 29 mm
    # that separates two modes.
    assert np.abs(np.diff(res.q[:, :, 2], axis=0)).max() < 1e-4
    # The same trajectory from a folded mode stays folded (warm start follows the guess).
    folded = next(m for m in robot.dgm_all(Q[0]) if m.mode == 7)
    res7 = robot.dgm_batch(Q, guess=folded, warm_start=True)
    assert (res7.mode == 7).all() and not res7.feasible.any()
    assert res7.residual.max() <= ROUND_TRIP
    # Folded, the passive values move faster per actuator step, still far below the
    # >= 29 mm between modes (dgm_modes docstring).
    assert np.abs(np.diff(res7.q[:, :, 2], axis=0)).max() < 1e-3
    # It equals sequential Newton, each sample warm-started from the previous result.
    prev = folded
    for k in range(300):
        prev = robot.dgm(Q[k], guess=prev)
        np.testing.assert_allclose(prev.q, res7.q[k], atol=ROUND_TRIP)


# -- feasibility --------------------------------------------------------------------------
def test_feasibility_flags_and_violations(robot):
    modes = robot.dgm_all(np.zeros((3, 2)))
    assert [m.feasible for m in modes].count(True) == 1
    folded = next(m for m in modes if m.mode == 1)  # rotule A passed the centre: 41 mm of slide
    joints = {(v.leg, v.joint) for v in folded.violations}
    assert ("A", "passive") in joints and ("", "rotule_tilt") in joints
    tilt = next(v for v in folded.violations if v.joint == "rotule_tilt")
    assert math.isclose(tilt.value, math.acos(folded.rotation_from_home[2, 2]), abs_tol=1e-15)
    assert tilt.limit == robot.limits.rotule_tilt_max and tilt.unit == "rad"
    # Heights: a pure descent moves every rotule down by z (checked on the home mode).
    low = robot.dgm(robot.igm(Pose(z=-3e-3))[:, :2])
    heights = robot.rotule_points(low.pose)[:, 2]
    np.testing.assert_allclose(heights, robot.home_position[2] - 3e-3, atol=ROUND_TRIP)
    with pytest.raises(InvalidInputError):
        robot.dgm(np.zeros(6), guess="home")


def test_below_the_base_is_infeasible(robot):
    # Out of travel (check_travel=False): radial stages at -40 mm lower the robot's own
    # mode (code 0) by about 23 mm (z = -2 mm needs -3.46 mm of radial), rotules below z = 0.
    qa = np.zeros((3, 2))
    qa[:, 0] = -40e-3
    r = next(m for m in robot.dgm_all(qa, check_travel=False) if m.mode == 0)
    heights = [v for v in r.violations if v.joint == "rotule_height"]
    assert not r.feasible and len(heights) == 3
    assert all(v.value <= 0.0 and v.limit == 0.0 and v.side == "lower" for v in heights)
    b = robot.dgm_batch(qa[None], guess=r, check_travel=False)
    assert not b.feasible[0] and b.mode[0] == 0


# -- errors -------------------------------------------------------------------------------
def test_out_of_travel_raises_with_values(robot):
    qa = np.zeros((3, 2))
    qa[1, 0] = 7e-3
    qa[2, 1] = -6.5e-3
    with pytest.raises(ActuatorLimitError) as exc:
        robot.dgm(qa)
    e = exc.value
    found = {(v.leg, v.joint, v.side) for v in e.violations}
    assert found == {("B", "radial", "upper"), ("C", "tangential", "lower")}
    assert {v.value for v in e.violations} == {7e-3, -6.5e-3} and e.sample is None
    np.testing.assert_array_equal(e.q_active, qa)
    assert "7e-3" in str(e).replace("0.007", "7e-3") and "0.006 m" in str(e)
    for fn in (robot.dgm_all, robot.dgm_projection):
        with pytest.raises(ActuatorLimitError):
            fn(qa)
    Q = np.zeros((5, 3, 2))
    Q[3] = qa
    with pytest.raises(ActuatorLimitError) as exc:
        robot.dgm_batch(Q)
    assert exc.value.sample == 3
    assert robot.dgm(qa, select="nearest", check_travel=False).residual <= ROUND_TRIP


def test_nan_raises_with_index(robot):
    qa = np.zeros((3, 2))
    qa[2, 1] = np.nan
    with pytest.raises(NonFiniteInputError) as exc:
        robot.dgm(qa)
    assert exc.value.name == "q_active[2, 1]" and math.isnan(exc.value.value)
    Q = np.zeros((4, 3, 2))
    Q[1, 0, 0] = np.inf
    with pytest.raises(NonFiniteInputError) as exc:
        robot.dgm_batch(Q)
    assert exc.value.name == "Q[1, 0, 0]" and exc.value.value == np.inf
    with pytest.raises(ShapeError):
        robot.dgm(np.zeros(5))
    with pytest.raises(ShapeError):
        robot.dgm_batch(np.zeros((3, 3)))
    with pytest.raises(UnknownOptionError):
        robot.dgm(np.zeros(6), select="closest")
    with pytest.raises(UnknownOptionError):
        robot.dgm(np.zeros(6), convention="zyx")


def test_no_real_assembly_raises_with_values(robot):
    # All three tangential stages at +20 mm (out of travel): the three slide lines are
    # turned so far about z that no triangle of the platform's size spans them.
    qa = np.zeros((3, 2))
    qa[:, 1] = 20e-3
    for select in ("feasible", "track", "nearest"):
        with pytest.raises(NoAssemblyError) as exc:
            robot.dgm(qa, select=select, check_travel=False)
        np.testing.assert_array_equal(exc.value.q_active, qa)
    with pytest.raises(NoAssemblyError):
        robot.dgm_all(qa, check_travel=False)
    Q = np.zeros((3, 3, 2))
    Q[2] = qa
    with pytest.raises(NoAssemblyError) as exc:
        robot.dgm_batch(Q, check_travel=False)
    assert "sample 2" in str(exc.value)


def test_no_feasible_assembly_raises(robot):
    # Corners of the actuator box where real modes exist but every one of them exceeds
    # the passive travel (the robot's own mode needs more than 10 mm of slide).
    qa = np.array([[6e-3, 6e-3], [-6e-3, -6e-3], [6e-3, 6e-3]])
    modes = robot.dgm_all(qa)
    assert modes and not any(m.feasible for m in modes)
    with pytest.raises(NoFeasibleAssemblyError) as exc:
        robot.dgm(qa)
    assert len(exc.value.modes) == len(modes)
    np.testing.assert_array_equal(exc.value.q_active, qa)
    with pytest.raises(NoFeasibleAssemblyError):
        robot.dgm_batch(qa[None])
    assert robot.dgm(qa, select="nearest").mode == modes[0].mode


# -- trusted constructors of the hot path ---------------------------------------------------
def test_fast_constructors_equal_the_checked_ones(robot):
    r = robot.dgm(robot.igm(Pose(x=1e-3, rz=0.05))[:, :2])
    args = (r.residual, r.iterations, r.feasible, r.mode, r.joints, r.platform, r.options, r.frame)
    fast, checked = new_result(*args), DGMResult(*args)
    for f in fields(DGMResult):
        assert getattr(fast, f.name) is getattr(checked, f.name)
    rng = np.random.default_rng(4)
    for conv in ("thesis", "smaract"):
        for opts in (PoseOptions.make(conv), PoseOptions.make(conv, (1e-3, -2e-3, 0.02), "fixed")):
            for v in rng.uniform(-0.1, 0.1, (20, 6)).tolist():
                R = np.array(matrix_entries(v[3], v[4], v[5], conv)).reshape(3, 3)
                # Same float operations as rotations.matrix: bitwise equal.
                assert np.array_equal(R, rot_matrix(v[3], v[4], v[5], conv))
                p = new_pose(*v, opts, R)
                q = Pose(*v, opts.convention, opts.pivot, opts.pivot_mode)
                assert p == q and hash(p) == hash(q) and repr(p) == repr(q)
                assert np.array_equal(p.rotation, q.rotation)
    with pytest.raises(NonFiniteInputError):  # non-finite values go through the checks
        new_pose(math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, DEFAULT_POSE_OPTIONS, np.eye(3))


# -- the compiled kernel (C) against the Python path -----------------------------------------
# Both paths do the same IEEE double operations in the same order (C compiled without
# fast-math or FMA contraction: smarpod_pin.cbuild.CFLAGS; the 3x3 products of turned
# platform or home frames are written out in plain floats in both), and both call the C
# library's trigonometry. So they agree bitwise, on the nominal robot and on calibrated ones
# with turned frames: the solver may be either one unseen.
KERNEL_AGREE = 0.0


def solver_of(bot: SmarPod, kernel: bool | None = None) -> DGMSolver:
    """A DGM solver of ``bot`` built from its parts, as the facade builds its own."""
    return DGMSolver(bot.assembly, bot.maps, bot.limits, kernel)


@pytest.fixture(scope="module")
def solvers(robot):
    if not HAS_KERNEL:
        pytest.skip("no C compiler: only the Python path runs")
    return solver_of(robot, kernel=True), solver_of(robot, kernel=False)


def test_robot_uses_the_kernel_when_it_builds(robot):
    assert solver_of(robot).uses_kernel is HAS_KERNEL
    assert not solver_of(robot, kernel=False).uses_kernel
    if not HAS_KERNEL:
        with pytest.raises(ImportError):
            solver_of(robot, kernel=True)


def test_kernel_output_layout_is_the_one_read(solvers):
    from smarpod_pin.dgm import kernel_layout as kern
    from smarpod_pin.dgm.equations import kernel_constants

    # DGMSolver.track and .result read these indices of the kernel's output.
    assert (kern.OUT_JOINTS, kern.OUT_PLATFORM, kern.OUT_RESIDUAL, kern.OUT_ITER) == (0, 9, 21, 22)
    assert (kern.OUT_FEASIBLE, kern.OUT_MODE, kern.OUT_POSE, kern.OUT_POSE_R) == (23, 24, 25, 31)
    assert kern.OUT_CERT == 41 and kern.OUT_SIZE == 42
    assert kernel_constants(solvers[0]).shape == (kern.K_SIZE,)


def _everything(r: DGMResult) -> np.ndarray:
    return np.r_[r.joints, r.platform, r.residual, r.pose.as_array(), r.pose.rotation.ravel()]


def _assert_same(a: DGMResult, b: DGMResult, atol: float = KERNEL_AGREE) -> None:
    assert (a.iterations, a.mode, a.feasible) == (b.iterations, b.mode, b.feasible)
    np.testing.assert_allclose(_everything(a), _everything(b), rtol=0, atol=atol)
    for r in (a, b):  # the poses built without checks equal the checked constructor's
        pose = r.pose
        ref = Pose(*pose.as_array().tolist(), pose.convention, pose.pivot, pose.pivot_mode)
        assert pose == ref
        np.testing.assert_allclose(pose.rotation, ref.rotation, rtol=0, atol=KERNEL_AGREE)


def test_kernel_track_agrees_with_python(solvers, robot, poses):
    kern, py = solvers
    Q = robot.igm_batch(poses[:1000])
    prev = (0.0, 0.0, 0.0)
    for p, q in zip(poses[:1000], Q):
        qa = q[:, :2]
        for s0 in ((0.0, 0.0, 0.0), prev):  # cold from home, warm from the previous sample
            a, b = kern.track(qa, s0), py.track(qa, s0)
            _assert_same(a, b)
            _assert_pose(b.pose.as_array(), p)  # the Python path's round trip too
        prev = tuple(q[:, 2].tolist())
    pivot = (1e-3, -2e-3, 0.02)
    for conv in ("thesis", "smaract"):
        for mode in ("relative", "fixed"):
            opts = PoseOptions.make(conv, pivot, mode)
            for q in Q[:100]:
                _assert_same(kern.track(q[:, :2], options=opts), py.track(q[:, :2], options=opts))
    # Every mode (the kernel's result() too), and the public entry points on both paths.
    for q in Q[:20]:
        for a, b in zip(ModeSolver(kern).solve(q[:, :2]), ModeSolver(py).solve(q[:, :2])):
            assert a.mode == b.mode
            np.testing.assert_allclose(_everything(a), _everything(b), rtol=0, atol=KERNEL_AGREE)
        a = solve(kern, ModeSolver(kern), q[:, :2], Pose())
        _assert_same(a, solve(py, ModeSolver(py), q[:, :2], Pose()))


def _perturbed_robot() -> SmarPod:
    rng = np.random.default_rng(2)
    devs = tuple(
        LegDeviation.from_vector(np.concatenate([
            rng.normal(0, 50e-6, 3), rng.normal(0, 2e-3, 6), rng.normal(0, 1e-2, 2), rng.normal(0, 50e-6, 3)
        ]))
        for _ in range(3)
    )
    return SmarPod(Geometry.nominal().with_deviations(devs, name="perturbed"))


def test_kernel_agrees_on_other_geometry_and_frames(solvers, poses):
    bot = _perturbed_robot()
    kern, py = solver_of(bot, kernel=True), solver_of(bot, kernel=False)
    Q = bot.igm_batch(poses[:300])
    Q = Q[bot.limits.within(Q)]  # the perturbed travels differ a little from the nominal ones
    assert len(Q) >= 100
    for q in Q:
        _assert_same(kern.track(q[:, :2]), py.track(q[:, :2]))
    # The branches for a platform frame P off the platform joint frame and a turned home:
    # equations unchanged, only the reported placement and pose go through them.
    # Built as an assembly whose platform frame is turned and shifted on its joint, and whose
    # home placement is turned (through the public Pinocchio model and dataclasses.replace).
    other = _perturbed_robot()
    asm = other.assembly
    f = asm.model.frames[asm.platform_frame_id]
    f.placement = pin.SE3(rot_matrix(0.1, -0.2, 0.3), np.array([1e-3, 2e-3, -3e-3]))
    asm.model.frames[asm.platform_frame_id] = f
    home = pin.SE3(rot_matrix(0.0, 0.0, 0.4), asm.home_placement.translation.copy())
    asm = dataclasses.replace(asm, home_placement=home)
    kern = DGMSolver(asm, other.maps, other.limits, kernel=True)
    py = DGMSolver(asm, other.maps, other.limits, kernel=False)
    assert not kern.frame.home_identity
    opts = PoseOptions.make("smaract", (1e-3, 0.0, 0.01), "fixed")
    for q in Q[:50]:
        _assert_same(kern.track(q[:, :2], options=opts), py.track(q[:, :2], options=opts))
        a, b = kern.result(q[:, :2].ravel().tolist(), kern.lines(q[:, :2].ravel().tolist()), q[:, 2], 0), \
            py.result(q[:, :2].ravel().tolist(), py.lines(q[:, :2].ravel().tolist()), q[:, 2], 0)
        _assert_same(a, b)


def test_kernel_newton_agrees_and_fails_alike(solvers):
    kern, py = solvers
    rng = np.random.default_rng(9)
    for _ in range(200):
        b = kern.lines(rng.uniform(-6e-3, 6e-3, 6).tolist())
        s0 = tuple(rng.uniform(-0.05, 0.05, 3).tolist())  # far starts: line search at work
        try:
            ref = py.newton(b, s0)
        except ConvergenceError as exc:
            with pytest.raises(ConvergenceError) as got:
                kern.newton(b, s0)
            assert (got.value.solver, got.value.iterations) == (exc.solver, exc.iterations)
            assert abs(got.value.residual - exc.residual) <= KERNEL_AGREE
            continue
        out = kern.newton(b, s0)
        assert out[3] == ref[3]
        np.testing.assert_allclose(out[:3], ref[:3], rtol=0, atol=KERNEL_AGREE)
        assert out[4] <= TOL
    b = kern.lines([0.0] * 6)
    for s in solvers:  # the iteration cap: same error, and track reports the failure as None
        with pytest.raises(ConvergenceError) as exc:
            s.newton(b, (0.03, -0.02, 0.01), max_iter=1)
        assert exc.value.solver == "DGM Newton" and exc.value.iterations == 1
        assert s.track(np.zeros(6), (0.03, -0.02, 0.01), max_iter=1) is None


def test_kernel_input_checks_match_python(solvers, robot):
    q = robot.igm(Pose(y=1e-3, rx=0.02))
    inputs = [q[:, :2], q[:, :2].ravel().tolist(), np.ascontiguousarray(q[:, :2]).ravel(),
              np.repeat(q[:, :2].ravel(), 2)[::2], q[:, :2].astype(np.float32)]
    for s in solvers:
        ref = solve(solvers[1], ModeSolver(solvers[1]), q[:, :2], Pose())
        for x in inputs:  # layouts and dtypes: one result (float32 rounds the input)
            atol = 1e-7 if np.asarray(x).dtype == np.float32 else KERNEL_AGREE
            _assert_same(solve(s, ModeSolver(s), x, Pose()), ref, atol=atol)
        bad = q[:, :2].copy()
        bad[1, 1] = np.nan
        with pytest.raises(NonFiniteInputError) as exc:
            solve(s, ModeSolver(s), bad, Pose())
        assert exc.value.name == "q_active[1, 1]"
        bad[1, 1] = 9e-3
        with pytest.raises(ActuatorLimitError) as exc2:
            solve(s, ModeSolver(s), bad, Pose())
        assert [(v.leg, v.joint, v.side) for v in exc2.value.violations] == [("B", "tangential", "upper")]
        assert solve(s, ModeSolver(s), bad, Pose(), check_travel=False).residual <= ROUND_TRIP
        with pytest.raises(ArgumentTypeError):  # a string is no array of numbers
            solve(s, ModeSolver(s), "abc", Pose())
        for shape_bad in (np.zeros(5), np.zeros((2, 3))):
            with pytest.raises(ShapeError):
                solve(s, ModeSolver(s), shape_bad, Pose())
        with pytest.raises(ShapeError):  # a bad q_active is reported before a bad guess
            solve(s, ModeSolver(s), np.zeros(5), np.zeros(4))
        with pytest.raises(ShapeError):
            solve(s, ModeSolver(s), np.zeros(6), np.zeros(4))


def test_pose_guess_is_the_igm_passive(robot, poses):
    dgm = solver_of(robot)
    pivot = (1e-3, -2e-3, 0.02)
    for conv in ("thesis", "smaract"):
        for piv in (None, pivot):
            for mode in ("relative", "fixed"):
                for p in poses[:50]:
                    pose = Pose(*p.tolist(), conv, piv, mode)
                    # The IGM's rigid motion in floats, another order of operations than numpy's:
                    # rounding of a few eps * 0.03 m (~1e-17 m).
                    np.testing.assert_allclose(
                        dgm.passive_of_pose(pose), robot.igm(pose)[:, 2], rtol=0, atol=1e-15
                    )
