"""Closed-form IGM against the general Pinocchio path (projection onto the constraints)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from conftest import random_poses_within_travel

from smarpod_pin import Pose
from smarpod_pin.igm import ProjectionSolver


def test_closed_form_matches_projection_on_1000_poses(robot):
    poses = random_poses_within_travel(robot, 1000, seed=1)
    Q = robot.igm_batch(poses)
    worst = 0.0
    for P, q in zip(poses, Q):
        res = robot.igm_projection(Pose.from_array(P))
        # Projection stops at residual max-norm <= 1e-14 (m, rad); the joint error is at most
        # |J^-1| times that, |J^-1| ~ 1/sin(alpha) = 2 here, so 1e-12 m leaves a wide margin.
        assert res.residual <= 1e-14
        worst = max(worst, float(np.abs(res.q - q).max()))
    assert worst < 1e-12


def test_projection_reports_its_iterations(robot):
    res = robot.igm_projection(Pose.from_mm_deg(x=1.0, rx=2.0, rz=-3.0))
    assert 1 <= res.iterations <= 10
    assert res.q_pin.shape == (robot.model.nq,)


def test_configuration_closes_every_loop(robot):
    poses = random_poses_within_travel(robot, 300, seed=2)
    for P in poses:
        pose = Pose.from_array(P)
        q_pin = robot.configuration(pose)
        assert np.abs(robot.closure_residual(q_pin)).max() < 1e-12
        # and its platform is where the pose says
        M = robot.platform_placement(q_pin)
        assert np.allclose(M.homogeneous, robot.pose_to_se3(pose).homogeneous, atol=1e-15)


def test_configuration_at_home_is_neutral(robot):
    # exact up to the two forward-kinematics paths' rounding (see test_home_is_zero)
    np.testing.assert_allclose(robot.configuration(Pose()), pin.neutral(robot.model), atol=1e-17)


def _fd_jacobian(robot, solver, q, target, h=1e-7):
    J = np.empty((15, robot.model.nv))
    for k in range(robot.model.nv):
        dv = np.zeros(robot.model.nv)
        dv[k] = h
        J[:, k] = (solver.residual(pin.integrate(robot.model, q, dv), target)
                   - solver.residual(pin.integrate(robot.model, q, -dv), target)) / (2 * h)
    return J


def test_constraint_jacobian_matches_finite_differences(robot):
    """The Jacobian the projection uses is +d(residual)/dv along pin.integrate.

    Closure rows: exact everywhere. Pose rows (FrameAnchor, a log6 residual): Pinocchio's
    Jacobian is the constraint-velocity map, equal to d(log6)/dv where the pose residual
    is zero, so they are checked there.
    """
    solver = ProjectionSolver(robot.assembly)
    pose = Pose.from_mm_deg(x=0.5, y=-0.3, z=0.2, rx=2, ry=-1, rz=4)
    target = robot.pose_to_se3(pose)
    q = robot.configuration(pose)
    q[robot.assembly.legs[0].idx_q[0]] += 1e-4  # open loop A: non-zero closure residual
    J = solver.jacobian(q, target)
    assert np.abs(solver.residual(q, target)[:3]).max() > 1e-5
    # central differences: truncation O(h^2) and rounding O(eps/h) ~ 1e-9 on O(1) entries
    np.testing.assert_allclose(J, _fd_jacobian(robot, solver, q, target), atol=1e-8)


def test_batch_matches_single(robot):
    poses = random_poses_within_travel(robot, 200, seed=4)
    for conv in ("thesis", "smaract"):
        for mode in ("relative", "fixed"):
            pivot = np.array([1e-3, -2e-3, 20e-3])
            Q = robot.igm_batch(poses, convention=conv, pivot=pivot, pivot_mode=mode)
            for P, q in zip(poses[:50], Q[:50]):
                pose = Pose(*P, convention=conv, pivot=tuple(pivot), pivot_mode=mode)
                # two evaluation orders of ~10 flops on terms up to |v| ~ 2.3e-2 m: 10 eps |v| ~ 5e-17 m
                np.testing.assert_allclose(robot.igm(pose), q, atol=1e-16, rtol=0)
