"""Velocity kinematics: closed form against the Pinocchio path, finite differences, kernels."""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import InvalidInputError, Pose, ShapeError, SingularPoseError
from smarpod_pin import velocity as vel
from smarpod_pin.pose import PoseOptions
from smarpod_pin.rotations import matrices

PIVOT = (1.5e-3, -2.0e-3, 20.0e-3)  # a pivot off E [m]
VARIANTS = [
    ("thesis", None, "relative"),
    ("thesis", PIVOT, "relative"),
    ("thesis", PIVOT, "fixed"),
    ("smaract", PIVOT, "relative"),
    ("smaract", None, "fixed"),
]


def _poses(robot, n, seed):
    return random_poses_within_travel(robot, n, seed=seed)


@pytest.mark.parametrize(("convention", "pivot", "mode"), VARIANTS)
def test_closed_form_matches_pinocchio_constraint_path(robot, convention, pivot, mode):
    for P in _poses(robot, 30, seed=11):
        pose = Pose.from_array(P, convention=convention, pivot=pivot, pivot_mode=mode)
        cf = robot.velocity_kinematics(pose)
        gp = robot.velocity_kinematics_pinocchio(pose)
        # both are direct linear solves with condition numbers below ~10 (length-scaled), so
        # they agree to a few hundred eps on entries of size <= 2 (and <= 0.05 m for omega)
        np.testing.assert_allclose(gp.inverse, cf.inverse, atol=1e-13)
        np.testing.assert_allclose(gp.passive, cf.passive, atol=1e-13)
        np.testing.assert_allclose(gp.direct, cf.direct, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(gp.passive_from_actuators, cf.passive_from_actuators, atol=1e-12)
        np.testing.assert_allclose(cf.reference_point, gp.reference_point, atol=0)


def test_direct_is_the_inverse_of_the_inverse_jacobian(robot):
    poses = _poses(robot, 200, seed=12)
    J = robot.jacobian_batch(poses)
    D = robot.direct_jacobian_batch(poses)
    # J D = I up to rounding: kappa(J_L) < 10, so the error is ~1e2 eps
    np.testing.assert_allclose(J @ D, np.broadcast_to(np.eye(6), J.shape), atol=1e-13)
    np.testing.assert_allclose(D @ J, np.broadcast_to(np.eye(6), J.shape), atol=1e-11)


def test_reference_point_follows_the_pivot_convention(robot):
    t = np.array([1e-3, -2e-3, 0.5e-3])
    rel = Pose(*t, 0.05, -0.02, 0.1, pivot=PIVOT, pivot_mode="relative")
    fix = Pose(*t, 0.05, -0.02, 0.1, pivot=PIVOT, pivot_mode="fixed")
    np.testing.assert_allclose(robot.twist_reference_point(rel), np.array(PIVOT) + t, atol=1e-18)
    np.testing.assert_allclose(robot.twist_reference_point(fix), PIVOT, atol=0)
    np.testing.assert_allclose(robot.twist_reference_point(Pose(*t)), robot.home_position + t, atol=1e-18)


@pytest.mark.parametrize("convention", ["thesis", "smaract"])
def test_euler_rate_matrices_match_finite_differences_of_rotations(convention):
    rng = np.random.default_rng(3)
    A = rng.uniform(-0.6, 0.6, (20, 3))
    E = vel.euler_rate_matrices(A, convention)
    h = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        Rp, Rm = matrices(A + d, convention), matrices(A - d, convention)
        R0 = matrices(A, convention)
        W = np.einsum("nij,nkj->nik", (Rp - Rm) / (2 * h), R0)  # dR/dr_k R^T = [e_k-column]x
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
        # central differences of entries of size 1: truncation h^2 ~ 1e-12, rounding eps/h ~ 1e-10
        np.testing.assert_allclose(w, E[:, :, k], atol=1e-9)
        np.testing.assert_allclose(W + W.transpose(0, 2, 1), 0, atol=1e-9)  # skew


@pytest.mark.parametrize(("convention", "pivot", "mode"), VARIANTS)
def test_jacobian_matches_finite_differences_of_the_igm_in_pose_coordinates(robot, convention, pivot, mode):
    """d q_a / d x = J T_pose, with x the pose coordinates; FD of robot.igm on perturbed poses."""
    h = 1e-7
    for P in _poses(robot, 10, seed=13):
        pose = Pose.from_array(P, convention=convention, pivot=pivot, pivot_mode=mode)
        J = robot.jacobian(pose)
        T = vel.pose_rate_matrices(P[None], PoseOptions.make(convention, None, mode))[0]
        fd = np.empty((6, 6))
        for k in range(6):
            d = np.zeros(6)
            d[k] = h
            qp = robot.igm(Pose.from_array(P + d, convention=convention, pivot=pivot, pivot_mode=mode))
            qm = robot.igm(Pose.from_array(P - d, convention=convention, pivot=pivot, pivot_mode=mode))
            fd[:, k] = ((qp - qm)[:, :2] / (2 * h)).reshape(6)
        # exact closed-form IGM: truncation h^2 |q'''| < 1e-14 (|q'''| ~ e = 0.016 m),
        # rounding eps |q| / h ~ 2e-16 * 1e-2 / 1e-7 = 2e-11
        np.testing.assert_allclose(J @ T, fd, atol=1e-9)
        # passive rates likewise
        Jp = robot.passive_jacobian(pose)
        fdp = np.empty((3, 6))
        for k in range(6):
            d = np.zeros(6)
            d[k] = h
            qp = robot.igm(Pose.from_array(P + d, convention=convention, pivot=pivot, pivot_mode=mode))
            qm = robot.igm(Pose.from_array(P - d, convention=convention, pivot=pivot, pivot_mode=mode))
            fdp[:, k] = (qp - qm)[:, 2] / (2 * h)
        np.testing.assert_allclose(Jp @ T, fdp, atol=1e-9)


def _moved(robot, pose, nu, h):
    """``pose`` moved by the twist ``h nu`` about its reference point, as a Pose (same pivot)."""
    R, p = pose.rigid_motion(robot.home_position)
    c = robot.twist_reference_point(pose)
    dR = pin.exp3(h * nu[3:])
    R2 = dR @ R
    p2 = dR @ (p - c) + c + h * nu[:3]
    M = pin.SE3(R2, R2 @ robot.home_position + p2)
    return robot.pose_from_se3(M, convention=pose.convention, pivot=pose.pivot, pivot_mode=pose.pivot_mode)


@pytest.mark.parametrize(("convention", "pivot", "mode"), VARIANTS)
def test_jacobian_matches_finite_differences_of_the_igm_along_a_twist(robot, convention, pivot, mode):
    """robot.igm on poses moved by a small screw about the reference point gives J nu."""
    rng = np.random.default_rng(14)
    h = 1e-7
    for P in _poses(robot, 8, seed=15):
        pose = Pose.from_array(P, convention=convention, pivot=pivot, pivot_mode=mode)
        J = robot.jacobian(pose)
        for _ in range(3):
            nu = rng.normal(size=6) * np.r_[np.full(3, 1.0), np.full(3, 30.0)]  # [m/s, rad/s]
            qp = robot.igm(_moved(robot, pose, nu, h))
            qm = robot.igm(_moved(robot, pose, nu, -h))
            fd = ((qp - qm)[:, :2] / (2 * h)).reshape(6)
            # same budget as above; |nu| ~ 50 scales the rounding part to ~1e-9 relative
            np.testing.assert_allclose(J @ nu, fd, rtol=1e-7, atol=1e-8)


def _closure_velocity(robot, pose, nu):
    """Full velocity (nv,) that moves the platform with twist nu and keeps the loops closed."""
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    q = robot.configuration(pose)
    vk = robot.velocity_kinematics(pose)
    T = cv.twist_to_freeflyer(q, vk.reference_point)
    v = np.zeros(robot.model.nv)
    v[cv.idx_act] = vk.inverse @ nu
    v[cv.idx_pas] = vk.passive @ nu
    v[cv.idx_ff] = T @ nu
    return q, v, T, vk


def test_constraint_jacobian_matches_finite_differences_along_pin_integrate(robot):
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    pose = Pose.from_mm_deg(x=0.7, y=-0.4, z=0.3, rx=3, ry=-2, rz=6)
    q = robot.configuration(pose)
    q[robot.assembly.legs[1].idx_q[1]] += 2e-4  # open loop B
    K = cv.constraint_jacobian(q)
    assert np.abs(cv.residual(q)).max() > 1e-5
    h = 1e-7
    fd = np.empty_like(K)
    for k in range(robot.model.nv):
        dv = np.zeros(robot.model.nv)
        dv[k] = h
        rp = cv.residual(pin.integrate(robot.model, q, dv))
        rm = cv.residual(pin.integrate(robot.model, q, -dv))
        fd[:, k] = (rp - rm) / (2 * h)
    # central differences on O(1) entries: truncation h^2 ~ 1e-14, rounding eps*|r|/h ~ 1e-13
    np.testing.assert_allclose(K, fd, atol=1e-8)


def test_general_path_velocity_keeps_the_loops_closed_along_pin_integrate(robot):
    """Moving with (J nu, J_p nu, T nu) along pin.integrate keeps the closures at O(h^2) and gives nu."""
    rng = np.random.default_rng(16)
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    h = 1e-6
    for P in _poses(robot, 10, seed=17):
        pose = Pose.from_array(P, pivot=PIVOT)
        nu = rng.normal(size=6) * np.r_[np.full(3, 1.0), np.full(3, 30.0)]
        q, v, _, vk = _closure_velocity(robot, pose, nu)
        qp, qm = pin.integrate(robot.model, q, h * v), pin.integrate(robot.model, q, -h * v)
        # closed at q, so r(+h) - r(-h) = O(h^3 |v|^3 / e^2): with |v| ~ 50, h = 1e-6: ~1e-10 m
        dr = (cv.residual(qp) - cv.residual(qm)) / (2 * h)
        assert np.abs(dr).max() < 1e-7
        # without the passive rates the loops open at first order: the test can fail
        v_bad = v.copy()
        v_bad[cv.idx_pas] = 0.0
        dr_bad = (cv.residual(pin.integrate(robot.model, q, h * v_bad))
                  - cv.residual(pin.integrate(robot.model, q, -h * v_bad))) / (2 * h)
        if np.abs(vk.passive @ nu).max() > 1e-2:
            assert np.abs(dr_bad).max() > 1e-3
        # the platform moves with twist nu about the reference point
        c = vk.reference_point
        M0, Mp, Mm = robot.platform_placement(q), robot.platform_placement(qp), robot.platform_placement(qm)
        c_local = M0.actInv(c)
        v_c = (Mp.act(c_local) - Mm.act(c_local)) / (2 * h)
        w = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
        # central differences of a smooth motion, |nu| ~ 50: truncation h^2 |nu|^3 ~ 1e-7 relative
        np.testing.assert_allclose(np.r_[v_c, w], nu, rtol=1e-6, atol=1e-8)


def test_kernel_of_the_closure_jacobian_is_the_image_of_the_velocity_maps(robot):
    """Every admissible closure velocity (K v = 0) has actuator rates J nu and passive rates J_p nu."""
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    for P in _poses(robot, 20, seed=18):
        pose = Pose.from_array(P)
        q = robot.configuration(pose)
        K = cv.constraint_jacobian(q)  # (9, 15)
        vk = robot.velocity_kinematics(pose)
        T = cv.twist_to_freeflyer(q, vk.reference_point)
        _, s, Vt = np.linalg.svd(K)
        # full row rank (closures independent): the kernel has dimension 15 - 9 = 6 = the DoF
        assert s[-1] > 1e-2
        N = Vt[9:].T  # (15, 6), orthonormal kernel basis
        np.testing.assert_allclose(K @ N, 0, atol=1e-14)
        nu = np.linalg.solve(T, N[cv.idx_ff])  # twists of the kernel vectors (6, 6)
        # J nu - qdot_a = 0: the "J v = 0" residual on admissible velocities (rounding: kappa ~ 10)
        np.testing.assert_allclose(vk.inverse @ nu, N[cv.idx_act], atol=1e-13)
        np.testing.assert_allclose(vk.passive @ nu, N[cv.idx_pas], atol=1e-13)
        # actuators locked: no admissible velocity but zero ([K_p K_f] has full column rank)
        scale = np.r_[np.ones(3), np.full(3, 1 / robot.characteristic_length)]  # (v_c, L omega)
        Kl = np.hstack([K[:, cv.idx_pas], K[:, cv.idx_ff] @ T * scale])
        assert np.linalg.svd(Kl, compute_uv=False)[-1] > 1e-2


@pytest.mark.parametrize(("convention", "pivot", "mode"), VARIANTS)
def test_batch_matches_single(robot, convention, pivot, mode):
    poses = _poses(robot, 40, seed=19)
    J = robot.jacobian_batch(poses, convention, pivot, mode)
    D = robot.direct_jacobian_batch(poses, convention, pivot, mode)
    for P, Jk, Dk in zip(poses, J, D):
        pose = Pose.from_array(P, convention=convention, pivot=pivot, pivot_mode=mode)
        np.testing.assert_allclose(Jk, robot.jacobian(pose), atol=1e-15)
        np.testing.assert_allclose(Dk, robot.direct_jacobian(pose), atol=1e-13)


def test_home_jacobian_matches_the_reference_displacements(robot):
    """Thesis reference values (the conventions page): x = +1 mm, z = -2 mm, rz = +1 deg to first order."""
    J = robot.jacobian(Pose())
    # x: A (0.8660, 0.5), B (-0.8660, 0.5), C (0, -1) per mm: exact (the IGM is linear in t)
    np.testing.assert_allclose(J[:, 0], [0.8660254, 0.5, -0.8660254, 0.5, 0.0, -1.0], atol=1e-7)
    # z = -2 mm: radial -3.4641 mm, tangential 0: radial rate cot(alpha) = sqrt(3)
    np.testing.assert_allclose(J[:, 2], [np.sqrt(3), 0, np.sqrt(3), 0, np.sqrt(3), 0], atol=1e-15)
    # rz: tangential -e per rad (-0.2785 mm per deg), radial 0 at first order
    np.testing.assert_allclose(J[:, 5], [0, -0.01596, 0, -0.01596, 0, -0.01596], atol=1e-15)


def test_typed_errors(robot):
    with pytest.raises(InvalidInputError, match="Pose"):
        robot.jacobian(np.zeros(6))
    with pytest.raises(ShapeError):
        robot.jacobian_batch(np.zeros((3, 5)))
    rz90 = Pose(rz=np.pi / 2)  # a type II singularity (test_singularity.py)
    with pytest.raises(SingularPoseError) as exc:
        robot.direct_jacobian(rz90)
    assert exc.value.rcond < exc.value.limit and "singular" in str(exc.value)
    with pytest.raises(SingularPoseError, match="type II"):
        robot.velocity_kinematics_pinocchio(rz90)
    P = np.zeros((3, 6))
    P[2, 5] = -np.pi / 2
    with pytest.raises(SingularPoseError) as exc:
        robot.direct_jacobian_batch(P)
    assert exc.value.index == 2


def test_pinocchio_data_is_reused_within_a_thread_and_not_shared_across(robot):
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    ws = cv.closure.workspace()
    a = cv.solve(robot.configuration(Pose.from_mm_deg(x=1)), robot.home_position)
    cv.solve(robot.configuration(Pose.from_mm_deg(y=1)), robot.home_position)
    assert cv.closure.workspace() is ws  # one Data per thread, reused by its calls
    other: list = []
    t = threading.Thread(target=lambda: other.append(cv.closure.workspace()))
    t.start()
    t.join()
    assert other[0] is not ws and other[0].data is not ws.data
    b = cv.solve(robot.configuration(Pose.from_mm_deg(x=1)), robot.home_position)
    np.testing.assert_array_equal(a.inverse, b.inverse)


def test_direct_jacobian_matches_finite_differences_of_the_dgm(robot):
    """FD of the DGM in the actuators gives the direct Jacobian (twist about E)."""
    dgm = pytest.importorskip("smarpod_pin.dgm")
    solver = dgm.DGMSolver(robot.assembly, robot.maps, robot.limits)
    h = 1e-7
    for P in _poses(robot, 5, seed=20):
        pose = Pose.from_array(P)
        q = robot.igm(pose)
        D = robot.direct_jacobian(pose)
        fd = np.empty((6, 6))
        for k in range(6):
            dq = np.zeros(6)
            dq[k] = h
            a = solver.solve((q[:, :2].reshape(6) + dq).reshape(3, 2), s0=tuple(q[:, 2]))
            b = solver.solve((q[:, :2].reshape(6) - dq).reshape(3, 2), s0=tuple(q[:, 2]))
            fd[:3, k] = (a.translation - b.translation) / (2 * h)
            fd[3:, k] = pin.log3(a.rotation @ b.rotation.T) / (2 * h)
        # the DGM stops at 1e-15 m of distance error: 1e-15 / (2h) = 5e-9 in the translation rows
        # and 5e-9 / e = 3e-7 in the rotation rows; truncation h^2 |D'| / e^2 is smaller
        np.testing.assert_allclose(fd[:3], D[:3], atol=1e-8)
        np.testing.assert_allclose(fd[3:], D[3:], atol=1e-6)
