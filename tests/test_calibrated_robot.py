"""Every path reads the calibrated geometry from the Pinocchio model: checks on a perturbed robot."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel
from test_deviations import perturbed_geometry

from smarpod_pin import Pose, SmarPod
from smarpod_pin.dgm import DGMSolver


@pytest.fixture(scope="module")
def perturbed() -> SmarPod:
    return SmarPod(perturbed_geometry(7))


def test_dgm_inverts_igm(perturbed):
    for P in random_poses_within_travel(perturbed, 100, seed=8):
        pose = Pose.from_array(P)
        res = perturbed.dgm(perturbed.igm(pose)[:, :2])
        # Newton stops at a closure residual <= 1e-15 m; pose error ~ |J^-1| x that
        np.testing.assert_allclose(res.pose.as_array(), P, atol=1e-12)
        assert res.residual < 1e-12


def test_dgm_projection_agrees(perturbed):
    P = random_poses_within_travel(perturbed, 20, seed=9)
    for p in P:
        qa = perturbed.igm(Pose.from_array(p))[:, :2]
        a, b = perturbed.dgm(qa), perturbed.dgm_projection(qa)
        np.testing.assert_allclose(a.q, b.q, atol=1e-12)


def test_velocity_closed_form_matches_pinocchio_path(perturbed):
    for p in random_poses_within_travel(perturbed, 20, seed=10):
        pose = Pose.from_array(p)
        a = perturbed.velocity_kinematics(pose)
        b = perturbed.velocity_kinematics_pinocchio(pose)
        np.testing.assert_allclose(a.inverse, b.inverse, atol=1e-10)


def test_jacobian_matches_finite_differences_of_the_igm(perturbed):
    pose = Pose.from_mm_deg(x=0.4, y=-0.3, z=0.2, rx=1.0, ry=-2.0, rz=3.0)
    J = perturbed.jacobian(pose)
    h = 1e-7
    # translation columns: d q_act / d t, the pivot moving with t (relative pivot = E)
    for k in range(3):
        d = np.zeros(6)
        d[k] = h
        qp = perturbed.igm(Pose.from_array(pose.as_array() + d))[:, :2].ravel()
        qm = perturbed.igm(Pose.from_array(pose.as_array() - d))[:, :2].ravel()
        # central differences of an affine map in t: exact up to rounding eps |q| / h ~ 1e-9
        np.testing.assert_allclose(J[:, k], (qp - qm) / (2 * h), atol=1e-8)


def test_polytope_slack_is_the_igm_margin(perturbed):
    ws = perturbed.constant_orientation_workspace(0.01, -0.02, 0.05)
    pts = np.random.default_rng(0).uniform(-3e-3, 3e-3, (200, 3))
    inside = ws.contains(pts)
    P = np.hstack([pts, np.tile([0.01, -0.02, 0.05], (200, 1))])
    within = perturbed.limits.within(perturbed.igm_batch(P))
    np.testing.assert_array_equal(inside, within)


def test_preview_fits_the_platform_from_joint_values(perturbed):
    from smarpod_pin.preview import placement_from_joints

    pose = Pose.from_mm_deg(x=0.3, z=-0.4, rx=2.0, rz=-3.0)
    M = placement_from_joints(perturbed.maps, perturbed.home_position, perturbed.igm(pose), tol=1e-12)
    np.testing.assert_allclose(M.homogeneous, perturbed.pose_to_se3(pose).homogeneous, atol=1e-13)


def test_singularity_measure_reads_the_platform_points(perturbed):
    """The type II matrix at a pose equals the one built from the Pinocchio Jacobian path."""
    pose = Pose.from_mm_deg(rx=3.0, ry=-2.0, rz=8.0)
    m = perturbed.singularity_measures(pose.as_array()[None, :])
    # kinematic Jacobian from the Pinocchio path at the same pose: its conditioning matches
    J = perturbed.velocity_kinematics_pinocchio(pose).inverse
    L = perturbed.characteristic_length
    JL = J @ np.diag([1, 1, 1, 1 / L, 1 / L, 1 / L])
    s = np.linalg.svd(JL, compute_uv=False)
    assert m.condition[0] == pytest.approx(s[0] / s[-1], rel=1e-9)


def test_pose_guess_is_the_igm_on_a_calibrated_robot(perturbed):
    pose = Pose.from_mm_deg(x=0.5, y=-0.2, z=-0.7, rx=2.0, ry=1.0, rz=-4.0)
    s = DGMSolver(perturbed.assembly, perturbed.maps, perturbed.limits).passive_of_pose(pose)
    # the guess is the IGM's passive column (same affine map, another evaluation order)
    np.testing.assert_allclose(s, perturbed.igm(pose)[:, 2], atol=1e-16)
