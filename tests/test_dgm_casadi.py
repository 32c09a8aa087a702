"""CasADi closure equations: against Pinocchio, Newton, and finite differences.

Tolerances:
- the CasADi residual is the same arithmetic as Pinocchio's in another order: equal to
  a few ulps of the largest term (positions ~3e-2 m), i.e. ``64 * eps * 3e-2 ~ 4e-16`` m;
- the rootfinder stops at max|g| <= 1e-15 m, IPOPT at a scaled constraint violation of
  1e-14 (3e-16 m); both land on the Newton solution (TOL = 1e-15 m) to ~1e-15 m, and
  the required 1e-10 m holds with a wide margin;
- finite differences of the solution with step h: error ~ h^2 |x'''| + 2 * 1e-15 / h.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import ConvergenceError, Pose, UnknownOptionError

AGREE = 1e-10  # the required bound [m]
MACHINE = 64 * np.finfo(float).eps * 3e-2  # [m], see the module docstring


@pytest.fixture(scope="module")
def cas(robot):
    return robot.dgm_casadi()


@pytest.fixture(scope="module")
def poses(robot):
    return random_poses_within_travel(robot, 12, seed=31)


def test_accessor_is_cached(robot, cas):
    assert robot.dgm_casadi() is cas
    assert cas.layout.size == cas.theta0.size == 3 * (3 * 9 + 6) + 6


def test_closure_matches_pinocchio_to_machine_precision(robot, cas):
    rng = np.random.default_rng(2)
    model = robot.model
    for _ in range(20):
        q = pin.neutral(model)
        q[:9] = rng.uniform(-8e-3, 8e-3, 9)
        q[9:12] = rng.uniform(-4e-3, 4e-3, 3)
        q[12:] = pin.Quaternion(pin.exp3(rng.normal(size=3) * 0.4)).coeffs()
        r_pin = robot.closure_residual(q).ravel()
        r_cas = cas.residual_of_configuration(q)
        assert np.abs(r_pin).max() > 1e-3  # a configuration far from closed
        np.testing.assert_allclose(r_cas, r_pin, rtol=0, atol=MACHINE)


def test_theta_reads_the_model(robot, cas):
    lay = cas.layout
    legs = robot.assembly.legs
    placement = robot.model.jointPlacements[legs[1].joint_ids[2]]
    np.testing.assert_array_equal(cas.theta0[lay.slice("B_passive.translation")], placement.translation)
    # The passive axis read from the joint, expressed in B, is the LegAffineMaps column.
    R = robot.model.jointPlacements[legs[0].joint_ids[0]].rotation  # leg mount * radial placement
    axis_B = R @ cas.theta0[lay.slice("A_passive.axis")]
    np.testing.assert_allclose(axis_B, robot.maps.axes[0][:, 2], atol=1e-15)
    with pytest.raises(UnknownOptionError):
        lay.slice("D_radial.axis")


@pytest.mark.parametrize("method", ["rootfinder", "ipopt"])
def test_solvers_agree_with_newton(robot, cas, poses, method):
    for p in poses:
        pose = Pose.from_array(p)
        qa = robot.igm(pose)[:, :2]
        fast = robot.dgm(qa)
        sol = cas.solve(qa, method=method)
        np.testing.assert_allclose(sol.passive, fast.passive, rtol=0, atol=AGREE)
        np.testing.assert_allclose(sol.placement.translation, fast.translation, rtol=0, atol=AGREE)
        np.testing.assert_allclose(sol.placement.rotation, fast.rotation, rtol=0, atol=AGREE)
        np.testing.assert_allclose(sol.pose.as_array(), p, rtol=0, atol=AGREE)
        assert sol.residual <= 1e-14 and sol.iterations >= 1


def test_rootfinder_follows_its_start_and_ipopt_respects_bounds(robot, cas):
    qa = robot.igm(Pose.from_mm_deg(x=0.5, rz=2.0))[:, :2]
    modes = robot.dgm_all(qa)
    for m in modes[1:]:
        sol = cas.solve(qa, guess=m)  # Newton from a folded mode stays there
        np.testing.assert_allclose(sol.passive, m.passive, atol=AGREE)
    # IPOPT bounds the passive values to their travel: started from a mode with one
    # rotule folded (out of the bounds, so pushed inside), it reaches the feasible mode.
    for m in [m for m in modes if m.mode in (1, 2, 4)]:
        sol = cas.solve(qa, guess=m, method="ipopt")
        np.testing.assert_allclose(sol.passive, modes[0].passive, atol=AGREE)
        assert np.all(np.abs(sol.passive) <= robot.limits.upper[:, 2])
    # It is a local method: from the all-folded mode it stops on local infeasibility,
    # and says so with a typed error.
    with pytest.raises(ConvergenceError) as exc:
        cas.solve(qa, guess=next(m for m in modes if m.mode == 7), method="ipopt")
    assert "Infeasible" in str(exc.value)


def test_solution_derivative_wrt_geometry(robot, cas):
    qa = robot.igm(Pose.from_mm_deg(y=-1.0, rx=2.0, rz=-3.0))[:, :2].ravel()
    F = cas.solution_function()
    x0 = np.array([0.0] * 6 + [0.0, 0.0, 0.0, 1.0])
    th = ca.MX.sym("th", cas.layout.size)
    J = np.array(ca.Function("J", [th], [ca.jacobian(F(qa, th, x0), th)])(cas.theta0))
    h = 1e-6
    for name in ("A_passive.axis", "B_rotule", "C_platform_point", "platform.rotation", "A_radial.rotation"):
        for k in range(cas.layout.slice(name).start, cas.layout.slice(name).stop):
            e = np.zeros(cas.layout.size)
            e[k] = h
            fd = (np.array(F(qa, cas.theta0 + e, x0)) - np.array(F(qa, cas.theta0 - e, x0))).ravel() / (2 * h)
            # Truncation h^2 |x'''| relative to |x'|: (h / ell)^2 ~ 1e-9 (ell = 28 mm), and
            # rootfinder noise 2 * 1e-15 / h = 2e-9 absolute: rtol 1e-7 and atol 1e-8 hold.
            np.testing.assert_allclose(J[:, k], fd, rtol=1e-7, atol=1e-8)


def test_derivative_wrt_actuators_matches_fast_dgm(robot, cas):
    qa = robot.igm(Pose.from_mm_deg(x=1.0, z=-0.5, ry=2.0))[:, :2].ravel()
    F = cas.solution_function()
    x0 = np.array([0.0] * 6 + [0.0, 0.0, 0.0, 1.0])
    a = ca.MX.sym("a", 6)
    J = np.array(ca.Function("J", [a], [ca.jacobian(F(a, cas.theta0, x0), a)])(qa))[:3]  # ds/dq_active
    h = 1e-6
    cols = [(robot.dgm(qa + h * e).passive - robot.dgm(qa - h * e).passive) / (2 * h) for e in np.eye(6)]
    fd = np.column_stack(cols)
    # Central differences of the fast DGM (TOL 1e-15 m): 2e-15 / h + h^2 |s'''| ~ 1e-9.
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-8)


def test_geometry_parameter_equivalent_to_actuator(robot, cas):
    # Moving leg A's radial joint placement by d along its axis is the same as d more of radial stroke.
    qa = robot.igm(Pose.from_mm_deg(x=-0.5, rx=1.0))[:, :2]
    d = 2e-4
    th = cas.theta0.copy()
    lay = cas.layout
    # The radial placement's rotation turns its axis into the parent frame.
    R = robot.model.jointPlacements[robot.assembly.legs[0].joint_ids[0]].rotation
    axis_parent = R @ cas.theta0[lay.slice("A_radial.axis")]
    th[lay.slice("A_radial.translation")] = cas.theta0[lay.slice("A_radial.translation")] + d * axis_parent
    moved = cas.solve(qa, theta=th)
    qa2 = qa.copy()
    qa2[0, 0] += d
    ref = robot.dgm(qa2)
    np.testing.assert_allclose(moved.passive, ref.passive, atol=AGREE)
    np.testing.assert_allclose(moved.placement.translation, ref.translation, atol=AGREE)


def test_bad_inputs(robot, cas):
    with pytest.raises(UnknownOptionError):
        cas.solve(np.zeros(6), method="sqp")
    from smarpod_pin import ShapeError

    with pytest.raises(ShapeError):
        cas.solve(np.zeros(6), theta=np.zeros(3))
