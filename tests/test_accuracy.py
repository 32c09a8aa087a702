"""Accuracy propagation against Monte Carlo on the nonlinear model, and speed limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import InvalidInputError, Pose
from smarpod_pin import accuracy as acc
from smarpod_pin import velocity as vel
from smarpod_pin.rotations import matrices

NEWTON_TOL = 1e-15  # [m]: max actuator residual at which the test's forward solve stops


def _forward(robot, x0, qa_target):
    """Nonlinear DGM by Newton on the pose coordinates, from ``x0`` (6,), batched over targets (N, 6).

    Each step solves (J T_pose) dx = -(IGM(x) - q_target); stops at max residual <= NEWTON_TOL.
    """
    X = np.tile(x0, (qa_target.shape[0], 1))
    for _ in range(10):
        r = robot.igm_batch(X)[:, :, :2].reshape(-1, 6) - qa_target
        if np.abs(r).max() <= NEWTON_TOL:
            return X
        Jx = robot.jacobian_batch(X) @ vel.pose_rate_matrices(X)
        X = X - np.linalg.solve(Jx, r[..., None])[..., 0]
    raise AssertionError(f"Newton did not converge: {np.abs(r).max():.3e} m")


def _twist_error(x0, X):
    """Small twist (N, 6) from pose x0 to poses X: pivot (E) displacement [m], rotation vector [rad]."""
    R0 = matrices(x0[None, 3:])[0]
    R = matrices(X[:, 3:])
    dR = R @ R0.T
    w = np.array([pin.log3(M) for M in dR])
    return np.hstack([X[:, :3] - x0[:3], w])


def _mc(robot, pose_arr, sources, n, seed):
    rng = np.random.default_rng(seed)
    dq = sum(rng.uniform(-s.half_width, s.half_width, (n, 6)) for s in sources)
    qa = robot.igm_batch(pose_arr[None])[0, :, :2].reshape(6)
    X = _forward(robot, pose_arr, qa + dq)
    return dq, _twist_error(pose_arr, X)


def test_default_sources_come_from_the_geometry_file(robot):
    src = {s.name: s for s in robot.error_sources()}
    assert src["sensor_resolution"].half_width == pytest.approx(0.5e-9, rel=1e-12)
    assert src["step_width"].half_width == pytest.approx(25e-9, rel=1e-12)
    assert src["encoder_accuracy"].half_width == 1e-6
    assert {s.name: s for s in robot.error_sources(2e-6)}["encoder_accuracy"].half_width == 2e-6
    assert src["step_width"].variance == pytest.approx((25e-9) ** 2 / 3, rel=1e-12)


@pytest.mark.parametrize(
    "pose_mm_deg", [dict(), dict(x=2.0, y=-1.5, z=-1.0, rx=4.0, ry=-6.0, rz=12.0)]
)
def test_worst_case_bounds_every_monte_carlo_sample_and_is_attained(robot, pose_mm_deg):
    pose = Pose.from_mm_deg(**pose_mm_deg)
    P = pose.as_array()
    rep = robot.accuracy(pose)
    sources = rep.sources
    wc = rep.total.worst_case
    dq, dnu = _mc(robot, P, sources, 4000, seed=41)
    # the nonlinear error departs from J^-1 dq by a second-order term ~ |dq| / e relative to the
    # first-order one: |dq| <= 1.03e-6 m, e = 16 mm, so ~1e-4 (3e-5 measured); 1e-3 leaves 10x.
    # Newton stops at 1e-15 m of actuator residual, i.e. < 1e-14 in the pose error
    assert (np.abs(dnu) <= wc * (1 + 1e-3) + 1e-14).all()
    # linear part: every sample strictly inside the interval bound (up to rounding)
    lin = dq @ robot.direct_jacobian(pose).T
    assert (np.abs(lin) <= wc * (1 + 1e-12)).all()
    # the bound is tight: the vertex dq_j = b sign(Jdir_kj) reaches it on the nonlinear model
    D = robot.direct_jacobian(pose)
    b = sum(s.half_width for s in sources)
    qa = robot.igm(pose)[:, :2].reshape(6)
    vert = b * np.sign(D)  # row k: the vertex for component k
    X = _forward(robot, P, qa + vert)
    reach = np.abs(np.diagonal(_twist_error(P, X)))
    np.testing.assert_allclose(reach, wc, rtol=1e-3)
    # random samples stay below it: the corners of the 6-cube are not sampled
    assert (np.abs(dnu).max(axis=0) < wc).all()


@pytest.mark.parametrize("which", ["sensor_resolution", "encoder_accuracy", None])
def test_covariance_matches_monte_carlo_within_sampling_error(robot, which):
    pose = Pose.from_mm_deg(x=-1.0, y=2.0, z=0.5, rx=-3.0, ry=5.0, rz=-8.0)
    P = pose.as_array()
    rep = robot.accuracy(pose)
    err = rep.total if which is None else rep.per_source[which]
    sources = rep.sources if which is None else tuple(s for s in rep.sources if s.name == which)
    n = 20000
    _, dnu = _mc(robot, P, sources, n, seed=42)
    S = dnu.T @ dnu / n  # zero-mean errors: second moments
    # standard error of each second moment, from the samples themselves; 5 sigma leaves a
    # 1e-6 chance per entry; the linearisation bias (~1e-4 relative) is far below it
    prod = dnu[:, :, None] * dnu[:, None, :]
    se = prod.std(axis=0) / np.sqrt(n)
    assert (np.abs(S - err.covariance) <= 5 * se).all()
    # and the mean is zero within its standard error
    assert (np.abs(dnu.mean(axis=0)) <= 5 * dnu.std(axis=0) / np.sqrt(n)).all()
    # a wrong model would be caught: the covariance of a twice larger bound is outside
    assert (np.abs(S - 4 * err.covariance) > 5 * se).any()


def test_map_over_poses_matches_single_poses(robot):
    poses = random_poses_within_travel(robot, 300, seed=43)
    rep = robot.accuracy_map(poses)
    assert rep.total.worst_case.shape == (300, 6) and rep.total.covariance.shape == (300, 6, 6)
    for k in (0, 17, 299):
        one = robot.accuracy(Pose.from_array(poses[k]))
        np.testing.assert_allclose(rep.total.worst_case[k], one.total.worst_case, rtol=1e-13)
        np.testing.assert_allclose(rep.total.covariance[k], one.total.covariance, rtol=1e-12, atol=1e-30)
        for name in one.per_source:
            np.testing.assert_allclose(rep.per_source[name].std[k], one.per_source[name].std, rtol=1e-12)
    # totals add the sources: bounds and covariances
    np.testing.assert_allclose(
        rep.total.covariance, sum(e.covariance for e in rep.per_source.values()), rtol=1e-15
    )


def test_datasheet_comparison_uses_the_stated_sources(robot):
    poses = random_poses_within_travel(robot, 500, seed=44)
    rep = robot.accuracy_map(poses)
    cmp = {c.quantity: c for c in robot.compare_with_datasheet(rep)}
    assert set(cmp) == {
        "resolution_translation", "resolution_rotation", "repeatability_translation", "repeatability_rotation"
    }
    res = rep.per_source["sensor_resolution"]
    assert cmp["resolution_translation"].model == float(res.worst_translation.max())
    assert cmp["resolution_rotation"].model == float(res.worst_rotation.max())
    rpt = rep.combined(("sensor_resolution", "step_width"))
    assert cmp["repeatability_translation"].model == float(rpt.worst_translation.max())
    assert cmp["repeatability_translation"].datasheet == pytest.approx(200e-9, rel=1e-12)
    assert cmp["resolution_rotation"].datasheet == pytest.approx(1e-6, rel=1e-12)
    c = cmp["resolution_translation"]
    assert c.ratio == c.model / c.datasheet and c.within == (c.model <= c.datasheet)
    with pytest.raises(InvalidInputError, match="unknown error sources"):
        rep.combined(("nope",))


def test_home_accuracy_in_closed_form(robot):
    """At home the direct Jacobian is explicit; check the worst case of one source by hand.

    x: the x row of J^-1 at home; qdot_C tangential = -x_dot, and the others close the rest.
    Instead of hand algebra, check the sum |J^-1| b against the exact vertex error on the IGM:
    IGM(home + worst-case twist) must move the actuators by at most b each.
    """
    rep = robot.accuracy(Pose())
    b = 0.5e-9
    D = robot.direct_jacobian(Pose())
    wc = rep.per_source["sensor_resolution"].worst_case
    np.testing.assert_allclose(wc, np.abs(D).sum(axis=1) * b, rtol=1e-14)
    for k in range(6):
        dq = b * np.sign(D[k])
        nu = D @ dq
        assert abs(nu[k]) == pytest.approx(wc[k], rel=1e-14)
        np.testing.assert_allclose(robot.jacobian(Pose()) @ nu, dq, atol=1e-22)


# -- speed limits ---------------------------------------------------------------------------
def test_axis_speeds_at_home_match_the_leg_geometry(robot):
    vl = robot.velocity_limits(Pose())
    vmax = 13e-3
    alpha = float(robot.slide_inclination[0])
    e = robot.characteristic_length
    assert vl.vmax == pytest.approx(vmax, rel=1e-12)
    # x: leg C tangential moves 1:1; z: every radial stage moves cot(alpha) per unit of z;
    # rz: every tangential stage moves e per radian
    assert vl.axes[0] == pytest.approx(vmax, rel=1e-12)
    assert vl.axes[2] == pytest.approx(vmax * np.tan(alpha), rel=1e-12)
    assert vl.axes[5] == pytest.approx(vmax / e, rel=1e-12)
    assert vl.limiting[0] == 5 and vl.limiting[2] in (0, 2, 4)


def test_speed_limits_are_tight_per_direction(robot):
    rng = np.random.default_rng(45)
    for P in random_poses_within_travel(robot, 5, seed=46):
        pose = Pose.from_array(P)
        J = robot.jacobian(pose)
        D = rng.normal(size=(500, 6)) * np.r_[np.ones(3), np.full(3, 30.0)]
        s = robot.max_speeds(pose, D)
        rates = np.abs((s[:, None] * D) @ J.T)
        vmax = robot.actuator_max_speed
        # at s: the limiting actuator runs at vmax, none faster (rounding 1e-15 relative)
        np.testing.assert_allclose(rates.max(axis=1), vmax, rtol=1e-13)
        assert (np.abs(((1 + 1e-9) * s[:, None] * D) @ J.T).max(axis=1) > vmax).all()


def test_isotropic_speeds_are_the_minimum_over_directions(robot):
    for P in random_poses_within_travel(robot, 5, seed=47):
        pose = Pose.from_array(P)
        vl = robot.velocity_limits(pose)
        rng = np.random.default_rng(48)
        u = rng.normal(size=(20000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        lin = robot.max_speeds(pose, np.hstack([u, np.zeros_like(u)]))
        ang = robot.max_speeds(pose, np.hstack([np.zeros_like(u), u]))
        assert lin.min() >= vl.linear_isotropic * (1 - 1e-12)
        assert ang.min() >= vl.angular_isotropic * (1 - 1e-12)
        # attained along the row of the limiting actuator
        J = robot.jacobian(pose)
        j = np.argmax(np.linalg.norm(J[:, :3], axis=1))
        d = J[j, :3] / np.linalg.norm(J[j, :3])
        s = robot.max_speeds(pose, np.r_[d, 0, 0, 0][None])[0]
        assert s == pytest.approx(vl.linear_isotropic, rel=1e-13)


def test_speed_limits_batch_matches_single(robot):
    poses = random_poses_within_travel(robot, 50, seed=49)
    vb = robot.velocity_limits_batch(poses)
    for k in (0, 25, 49):
        v1 = robot.velocity_limits(Pose.from_array(poses[k]))
        np.testing.assert_allclose(vb.axes[k], v1.axes, rtol=1e-14)
        assert vb.linear_isotropic[k] == pytest.approx(float(v1.linear_isotropic), rel=1e-14)


def test_bad_inputs(robot):
    with pytest.raises(InvalidInputError, match="half_width"):
        acc.ErrorSource("x", -1.0)
    with pytest.raises(InvalidInputError, match="non-zero"):
        robot.max_speeds(Pose(), np.zeros((1, 6)))
    with pytest.raises(InvalidInputError, match="speed limit"):
        robot.velocity_limits(Pose(), vmax=0.0)
    with pytest.raises(InvalidInputError, match="distinct"):
        robot.accuracy(Pose(), sources=(acc.ErrorSource("a", 1e-9), acc.ErrorSource("a", 2e-9)))
    with pytest.raises(InvalidInputError, match="at least one"):
        robot.accuracy(Pose(), sources=())
