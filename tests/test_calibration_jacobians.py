"""Calibration Jacobians against central finite differences on rebuilt robots; SO(3) helpers; DGM inverse.

The analytic Jacobians are taken on the fit's path (the evaluator's model copy at the
deviations, :class:`~smarpod_pin.calibration.kinematics.KinematicsEvaluator`), the finite
differences on robots rebuilt from the geometry (``SmarPod``): an independent check of both.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.identification import nominal_sensitivity
from smarpod_pin.calibration.kinematics import KinematicsEvaluator
from smarpod_pin.calibration.models import (
    DistanceModel,
    JointDisplacementModel,
    ModelState,
    PoseModel,
    forward,
)
from smarpod_pin.calibration.parameters import deviation_vector, with_deviation_vector
from smarpod_pin.calibration.sensitivity import tilted_axis_and_jacobian
from smarpod_pin.rotations import exp3, jlog3, log3

H = 1e-7  # FD step on every deviation [m, rad, -]


@pytest.fixture(scope="module")
def setup():
    nomg = Geometry.nominal()
    nom = SmarPod(nomg)
    true = SmarPod(syn.perturbed_geometry(nomg, 1))
    g = syn.perturbed_geometry(nomg, 5)  # the model at which the Jacobians are checked (not nominal)
    return nom, true, g, nominal_sensitivity(nomg)


def _state(g, sens):
    """The fit's state at ``g``: the nominal assembly's model copy with ``g``'s deviations (no rebuild)."""
    return ModelState.of(KinematicsEvaluator(Geometry.nominal()).of(g), sens)


def _fd(model, g, sens):
    th = deviation_vector(g)
    cols = []
    for c in range(th.size):
        tp, tm = th.copy(), th.copy()
        tp[c] += H
        tm[c] -= H
        rp = model.evaluate(ModelState.of(SmarPod(with_deviation_vector(g, tp)), sens), False).whitened
        rm = model.evaluate(ModelState.of(SmarPod(with_deviation_vector(g, tm)), sens), False).whitened
        cols.append((rp - rm) / (2 * H))
    return np.stack(cols, axis=1)


def _check(J, fd, sigma_min):
    # Central differences: truncation ~ (H / L)^2 |J| with L ~ 1e-2 m the legs' length scale
    # (1e-10 relative); the DGM stops at 1e-15 m on the rotule distances, so each predicted
    # residual carries up to ~1e-15 m / sigma of noise: /(2H) -> 1e-15 / sigma_min / 2e-7.
    atol = 2e-15 / sigma_min / (2 * H) + 1e-9 * np.abs(J).max()
    np.testing.assert_allclose(J, fd, rtol=0, atol=atol)


def test_tilted_axis_jacobian_matches_fd():
    rng = np.random.default_rng(0)
    a = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    for tilt in (np.zeros(2), rng.normal(0, 2e-3, 2), np.array([1e-5, -3e-6]), np.array([0.3, -0.2])):
        t, J = tilted_axis_and_jacobian(a, np.array([0.0, 0.0, 1.0]), tilt)
        h = 1e-6
        fd = np.stack([(tilted_axis_and_jacobian(a, np.array([0, 0, 1.0]), tilt + h * e)[0]
                        - tilted_axis_and_jacobian(a, np.array([0, 0, 1.0]), tilt - h * e)[0]) / (2 * h)
                       for e in np.eye(2)], axis=1)
        # truncation h^2/6 |t'''| <= 2e-13, rounding eps/h = 2e-10
        np.testing.assert_allclose(J, fd, atol=5e-10)
        assert np.linalg.norm(t) == pytest.approx(1.0, abs=1e-15)


def test_axis_derivatives_match_rebuilt_robots(setup):
    _nom, _, g, sens = setup
    ls = sens.at(g)
    robot = SmarPod(g)
    np.testing.assert_allclose(ls.axes, robot.maps.axes, atol=1e-15)  # the formula is the model's
    th = deviation_vector(g)
    for c in range(th.size):
        tp, tm = th.copy(), th.copy()
        tp[c] += H
        tm[c] -= H
        ap = SmarPod(with_deviation_vector(g, tp)).maps.axes
        am = SmarPod(with_deviation_vector(g, tm)).maps.axes
        fd = (ap - am) / (2 * H)
        an = np.zeros((3, 3, 3))
        an[c // 14] = ls.daxes[c // 14][:, :, c % 14]
        # truncation H^2/6 ~ 2e-15; rounding eps/H ~ 1e-9
        np.testing.assert_allclose(an, fd, atol=3e-9)


def test_so3_helpers():
    rng = np.random.default_rng(1)
    for s in (1e-8, 1e-5, 1e-3, 0.3, 2.5):
        w = rng.normal(size=(6, 3))
        w *= s / np.linalg.norm(w, axis=1, keepdims=True)
        R = exp3(w)
        for k in range(6):
            np.testing.assert_allclose(R[k], pin.exp3(w[k]), atol=1e-15)
        np.testing.assert_allclose(log3(R), w, atol=1e-15 + 1e-15 * s)
        # Jlog3 against central differences of log3 along R exp(d) (h = 1e-6: error ~ 1e-10)
        J = jlog3(R)
        h = 1e-6
        for k in range(6):
            cols = []
            for e in np.eye(3):
                up = log3((R[k] @ pin.exp3(h * e))[None])[0]
                down = log3((R[k] @ pin.exp3(-h * e))[None])[0]
                cols.append((up - down) / (2 * h))
            fd = np.stack(cols, axis=1)
            np.testing.assert_allclose(J[k], fd, atol=1e-9)
        if s >= 0.3:  # Pinocchio's Jlog3 loses accuracy at small angles (cancellation), not here
            for k in range(6):
                np.testing.assert_allclose(J[k], pin.Jlog3(R[k]), atol=1e-14)


def test_dgm_forward_inverts_the_igm(setup):
    _, true, _, _ = setup
    P = syn.random_poses(true, 50, 3)
    Q = true.igm_batch(P)
    f = forward(true, Q[:, :, :2])
    # the forward model's placements give back the actuators (DGM Newton stops at 1e-15 m)
    q = true.maps.joints_batch(f.R, f.p)
    np.testing.assert_allclose(q, Q, atol=1e-13)
    np.testing.assert_allclose(f.passive, Q[:, :, 2], atol=1e-13)


def test_dgm_forward_falls_back_per_sample(setup, monkeypatch):
    """Samples where the batched Newton fails go through robot.dgm (the nearest real mode)."""
    from smarpod_pin import dgm

    _, true, _, _ = setup
    P = syn.random_poses(true, 5, 4)
    Q = true.igm_batch(P)
    newton = dgm.DGMSolver.newton_batch

    def failing(self, Bl, S0, *args):
        S, it, ok = newton(self, Bl, S0, *args)
        ok[[1, 3]] = False
        S[[1, 3]] = 0.0
        return S, it, ok

    monkeypatch.setattr(dgm.DGMSolver, "newton_batch", failing)
    f = forward(true, Q[:, :, :2], Q[:, :, 2] + 1e-6)
    np.testing.assert_allclose(true.maps.joints_batch(f.R, f.p), Q, atol=1e-13)


def test_pose_model_jacobian(setup):
    nom, true, g, sens = setup
    P = syn.random_poses(nom, 12, 1)
    model = PoseModel(syn.simulate_poses(true, P, 1e-6, 20e-6, 1e-9, seed=3))
    J = model.evaluate(_state(g, sens)).jacobian
    _check(J, _fd(model, g, sens), 1e-6)


def test_joint_displacement_model_jacobian(setup):
    nom, true, g, sens = setup
    P = syn.random_poses(nom, 6, 2)
    rows = syn.interferometer_rows(P, ((0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1), (1, 2)),
                                   reference=P[0])
    model = JointDisplacementModel(syn.simulate_joint_displacements(true, *rows, seed=4))
    J = model.evaluate(_state(g, sens)).jacobian
    _check(J, _fd(model, g, sens), 1e-7)


@pytest.mark.parametrize("to_platform", [False, True], ids=["ball_bar", "tracker"])
def test_distance_model_jacobian(setup, to_platform):
    nom, true, g, sens = setup
    P = syn.random_poses(nom, 10, 3)
    ta = np.tile([1e-3, 2e-3, 5e-3], (10, 1))
    tb = np.tile([3e-3, -1e-3, 4e-3], (10, 1)) if to_platform else np.tile([0.0, 0.0, -20e-3], (10, 1))
    m = syn.simulate_distances(true, P, ta, tb, poses_b=P[::-1] if to_platform else None, seed=5)
    model = DistanceModel(m)
    J = model.evaluate(_state(g, sens)).jacobian
    _check(J, _fd(model, g, sens), 1e-6)
