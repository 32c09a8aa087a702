"""Instrument-frame calibration: registration B <- I and P <- T, its closed-form start, its gauge, and the
Jacobians of every parameter the bench adds (registrations, sensor terms, target points, cosine errors).

The campaign breaks the old assumption that the instrument is the robot's base frame: the
instrument frame is rotated 25 deg (about an oblique axis) and offset 50 mm from B, and its
target is 8 mm (and 10 deg) off the platform frame P. Noise: sensors 1 nm, vision 1 um per
coordinate, 20 urad per rotation component.

Noise floors (how they are computed, what is asserted):

- training: the variance factor chi2/(m - r) within its two-sided 99 % range (chi2_nu quantiles
  0.005 and 0.995 over nu = m - r): the residuals are the noise of the stated sigmas;
- held-out rows: their whitened chi2 has the expectation m + tr(J C J^T) (m residuals of unit
  variance plus the calibrated parameters' covariance C carried by the held-out Jacobian J),
  asserted within the 0.001 and 0.999 quantiles of chi2_m scaled by expectation / m; then the
  RMS per coordinate is the noise's sigma (1 um, 20 urad) to within that chi2 spread;
- against the truth: the estimate within 3 sigma (+ 2 TOL, the solver's stopping step) of the
  truth's representative (the same parameters fitted to exact data, whose own misfit, a
  second-order effect of the held parameters, is asserted below 0.01 in chi2: a bias below
  0.1 sigma), and its Mahalanobis distance below the chi2_r 0.999 quantile.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.stats import chi2

from smarpod_pin import CalibrationError, CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, ParameterSet, Problem, identify
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.measurements import load_measurements, save_measurements
from smarpod_pin.calibration.models import forward
from smarpod_pin.calibration.parameters import Placement
from smarpod_pin.calibration.registration import hand_eye
from smarpod_pin.calibration.solver import TOL
from smarpod_pin.rotations import exp3
from smarpod_pin.sensors import SensorSpec

SIGMA_T, SIGMA_R, SIGMA_A = 1e-6, 20e-6, 1e-9


def _rot(deg: float, axis) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return exp3((np.radians(deg) * a / np.linalg.norm(a))[None])[0]


#: The instrument 25 deg and 50 mm off B; its target 8 mm and 10 deg off P.
X = Placement.of(_rot(25.0, [1.0, -2.0, 3.0]), 50e-3 * np.array([0.6, -0.64, 0.48]))
Y = Placement.of(_rot(10.0, [3.0, -5.0, 10.0]), 8e-3 * np.array([0.48, 0.6, -0.64]))


@pytest.fixture(scope="module")
def campaign():
    g = Geometry.nominal()
    true = SmarPod(syn.perturbed_geometry(g, seed=1))
    P = syn.random_poses(true, 120, 11)

    def data(X, Y, noise=True, seed=12, poses=P):
        return MeasurementSet(poses=syn.simulate_poses(true, poses, SIGMA_T, SIGMA_R, SIGMA_A, seed=seed,
                                                       noise=noise, instrument=X, target=Y))

    return g, true, data


def _floor(v, q=(0.001, 0.999)):
    lo, hi = chi2.ppf(q, v.size) / v.size * v.expected_chi2
    assert lo <= v.chi2 <= hi, (v.chi2, lo, hi)


def test_the_closed_form_is_exact_on_exact_data_and_refuses_one_rotation_axis():
    robot = SmarPod.nominal()
    P = syn.random_poses(robot, 20, 3)
    m = syn.simulate_poses(robot, P, noise=False, instrument=X, target=Y)
    from smarpod_pin.rotations import matrices

    f = forward(robot, m.q_active)
    Xe, Ye = hand_eye(matrices(m.poses[:, 3:]), m.poses[:, :3], f.R, f.E)
    # the DGM stops at 1e-15 m on the rotule distances: 1e-13 in angles, 1e-12 m over 50 mm
    np.testing.assert_allclose(Xe.R, X.R, atol=1e-12)
    np.testing.assert_allclose(Xe.t, X.t, atol=1e-12)
    np.testing.assert_allclose(Ye.R, Y.R, atol=1e-12)
    np.testing.assert_allclose(Ye.t, Y.t, atol=1e-12)
    flat = P.copy()
    flat[:, 3:5] = 0.0  # rotations about z only
    m1 = syn.simulate_poses(robot, flat, noise=False, instrument=X, target=Y)
    with pytest.raises(CalibrationError, match="rotations about two independent axes"):
        identify(MeasurementSet(poses=m1), progress=False)


@pytest.mark.filterwarnings("ignore:variance factor .* below:smarpod_pin.exceptions.CalibrationWarning")
def test_instrument_frame_campaign_reaches_the_noise_floor(campaign):
    g, true, data = campaign
    noisy, exact = data(X, Y), data(X, Y, noise=False)
    res = identify(noisy, g, progress=False)
    # the gauge: 7 base and 6 platform parameters held, named with their reason
    assert res.gauge == ("A.zero_offset.x", "A.zero_offset.y", "A.zero_offset.z", "C.zero_offset.x",
                         "A.axis_tilt.passive.n1", "A.axis_tilt.passive.n2", "B.axis_tilt.passive.n2",
                         "A.platform_point.x", "A.platform_point.y", "A.platform_point.z",
                         "B.platform_point.y", "B.platform_point.z", "C.platform_point.z")
    assert len(res.gauge_reasons) == 2 and "gauge held (13)" in res.report()
    # the analysis includes the 12 registration parameters; what it holds is the geometry's own
    # passive-slide invariances (8: leg A's offset along its slide is a gauge parameter)
    ident = res.identifiability
    assert len(res.parameters) == 42 + 12 - 13 and ident.rank == 33
    assert all(n.startswith(("instrument.", "target.")) is False for c in ident.combinations for n in c.names)
    assert {f"{k}.{c}" for k in ("instrument", "target") for c in ("x", "y", "z", "rx", "ry", "rz")} <= set(
        res.estimated.names)
    assert res.solver.step_sigma <= TOL
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi
    # against the truth's representative (exact data, the same parameters and references)
    rep = identify(exact, parameters=res.estimated, progress=False)
    assert rep.after.chi2 < 0.01
    e = res.theta - rep.theta
    assert np.abs(e / res.std).max() <= 3.0 + 2 * TOL
    assert e @ np.linalg.solve(res.covariance, e) <= chi2.ppf(0.999, len(e))
    # held-out rows of the same set-up: at the noise floor; the base geometry 20 x above it
    v = res.validate(data(X, Y, seed=22, poses=syn.random_poses(true, 200, 21)))
    _floor(v["poses"])
    b = v["poses"]
    assert 0.9 < b.figures["rms_translation_um"] < 1.1 and 18 < b.figures["rms_rotation_urad"] < 22
    assert b.base["rms_translation_um"] > 20 * b.figures["rms_translation_um"]
    assert b.base["rms_rotation_urad"] > 20 * b.figures["rms_rotation_urad"]
    assert v.to_dict()["poses"]["rows"] == 200 and "base" in v.to_dict()["poses"]
    # without the gauge the same fit, 12 more parameters all found unidentifiable (21 in all)
    free = identify(noisy, g, progress=False, gauge="none")
    assert free.identifiability.rank == 33 and len(free.identifiability.unidentifiable) == 21
    assert free.after.chi2 == pytest.approx(res.after.chi2, rel=1e-6)


def test_any_misalignment_converges(campaign):
    """170 deg and 0.4 m off, target 8 mm and 60 deg off: the closed-form start is as good, and the
    geometry found is the one of the 25 deg set-up (the instrument's placement is not the robot's):
    the two estimates' difference within the chi2_r 0.999 quantile of their summed covariances."""
    g, _, data = campaign
    X2 = Placement.of(_rot(170.0, [-1.0, 0.2, 0.4]), np.array([0.3, -0.2, 0.16]))
    Y2 = Placement.of(_rot(60.0, [0.0, 1.0, 1.0]), 8e-3 * np.array([-0.6, 0.0, 0.8]))
    res = identify(data(X2, Y2), g, progress=False)
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi and res.solver.iterations <= 10
    ref = identify(data(X, Y, seed=13), g, progress=False)
    geo = [k for k, n in enumerate(res.estimated.names) if "." in n and n.split(".")[0] in g.leg_names]
    assert [res.estimated.names[k] for k in geo] == [ref.estimated.names[k] for k in geo]
    e = res.theta[geo] - ref.theta[geo]
    C = res.covariance[np.ix_(geo, geo)] + ref.covariance[np.ix_(geo, geo)]
    assert e @ np.linalg.solve(C, e) <= chi2.ppf(0.999, len(geo))


def test_instrument_frame_file_round_trip(campaign, tmp_path):
    _, _, data = campaign
    m = data(X, Y)
    p = save_measurements(tmp_path / "tracker.json", m)
    doc = json.loads(p.read_text())
    assert doc["poses"]["frame"] == "instrument"
    back = load_measurements(p)
    assert back.poses.frame == "instrument"
    np.testing.assert_allclose(back.poses.poses, m.poses.poses, rtol=4.5e-16, atol=1e-300)


def _mixed_campaign():
    """Instrument poses, labelled ball-bar targets, interferometer runs, from a robot with sensor errors."""
    g = Geometry.nominal()
    true = SmarPod(syn.with_sensor_errors(syn.perturbed_geometry(g, seed=1), "poly:3+periodic:1.0", seed=2))
    rng = np.random.default_rng(0)
    P = syn.random_poses(true, 12, 4)
    poses = syn.simulate_poses(true, P, seed=5, instrument=X, target=Y)
    nom = np.array([[0.0, 0.0, 5e-3], [12e-3, 0.0, 4e-3], [-6e-3, 10e-3, 6e-3]])
    lab = np.arange(12) % 3
    d = syn.simulate_distances(true, P, nom[lab] + 30e-6, rng.uniform(-0.04, 0.04, (12, 3)), seed=6)
    d = dataclasses.replace(d, point_a=nom[lab], target_a=tuple(f"T{k}" for k in lab), estimate_targets=True)
    rows = syn.interferometer_rows(P[:4], ((0, 0), (0, 1), (1, 1), (2, 0)), reference=P[5])
    jd = syn.simulate_joint_displacements(true, *rows, seed=7, cosine_error={"A.tangential": 2e-5})
    return g, MeasurementSet(poses=poses, distances=d, joint_displacements=jd)


def test_jacobians_of_every_new_parameter(campaign):
    """Analytic Jacobian columns of the registrations, sensor terms, target points and cosine errors against
    central differences at a point away from the references (h = 1e-7 in SI units).

    Tolerance (as test_calibration_jacobians): truncation (h / L)^2 ~ 1e-10 relative; the DGM stops at
    1e-15 m, so each whitened residual carries up to 1e-15 m / sigma_min of noise, / (2 h).
    """
    g, mset = _mixed_campaign()
    probe = Problem(mset, ParameterSet.make(g))
    tpl = SensorSpec.parse("poly:3+periodic:1.0").template(np.full((3, 2), 6e-3))
    ps = ParameterSet.make(g, sensors=tpl, nuisance=probe.nuisance)
    assert {n.split(".")[0] for n in ps.names[42:]} >= {"instrument", "target", "point", "beam"}
    assert sum(".sensor." in n for n in ps.names) == 24
    prob = Problem(mset, ps)
    rng = np.random.default_rng(3)
    theta = ps.values() + rng.normal(0.0, 0.3, len(ps)) * ps.typical * np.where(
        np.array([".sensor." in n for n in ps.names]), 0.05, 1.0)  # sensor terms: a few um
    _, J, _ = prob.evaluate(theta, ps)
    h = 1e-7
    fd = np.empty_like(J)
    for k in range(len(ps)):
        tp, tm = theta.copy(), theta.copy()
        tp[k] += h
        tm[k] -= h
        rp, rm = prob.evaluate(tp, ps, jacobian=False)[0], prob.evaluate(tm, ps, jacobian=False)[0]
        fd[:, k] = (rp - rm) / (2 * h)
    sigma_min = 0.1e-6  # the interferometer's
    atol = 2e-15 / sigma_min / (2 * h) + 1e-9 * np.abs(J).max()
    np.testing.assert_allclose(J, fd, rtol=0, atol=atol)


def test_distance_targets_are_estimated(campaign):
    """Ball-bar distances to three labelled targets whose given points are 0.1 mm off: with the targets
    estimated the fit reaches the noise floor (P's gauge held: 6 platform points), without them not."""
    g, true, _ = campaign
    rng = np.random.default_rng(0)
    nom = np.array([[0.0, 0.0, 5e-3], [12e-3, 0.0, 4e-3], [-6e-3, 10e-3, 6e-3]])
    lab = rng.integers(0, 3, 300)
    P = syn.random_poses(true, 300, 3)
    bases = rng.uniform(-40e-3, 40e-3, (300, 3)) + [0.0, 0.0, -20e-3]
    d = syn.simulate_distances(true, P, nom[lab] + rng.normal(0, 100e-6, (3, 3))[lab], bases, seed=4)
    d = dataclasses.replace(d, point_a=nom[lab], target_a=tuple(f"T{k}" for k in lab), estimate_targets=True)
    res = identify(MeasurementSet(distances=d), g, progress=False)
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi
    assert res.gauge == ("A.platform_point.x", "A.platform_point.y", "A.platform_point.z",
                         "B.platform_point.y", "B.platform_point.z", "C.platform_point.z")
    assert {f"point.T{k}.{c}" for k in range(3) for c in "xyz"} <= set(res.estimated.names)
    assert all(not n.startswith("point.") for c in res.identifiability.combinations for n in c.names)
    with pytest.warns(CalibrationWarning, match="above its 99 % range"):
        identify(MeasurementSet(distances=dataclasses.replace(d, estimate_targets=False)), g, progress=False)


def test_interferometer_cosine_errors(campaign):
    """A beam's cosine error scales its readings: estimated per run for the tangential stages; a radial
    stage's is what its vertical tilt does to the displacements, so the analysis names the pair and holds
    the cosine error (the tilt absorbs it). The tangential estimates within 3 sigma of the truth."""
    g, true, _ = campaign
    rows = syn.interferometer_rows(syn.random_poses(true, 60, 5),
                                   joints=((0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)))
    truth = {"A.radial": 2e-5, "A.tangential": 5e-5, "B.radial": 1e-5, "B.tangential": 3e-5,
             "C.radial": 8e-6, "C.tangential": 1.5e-5}
    jd = syn.simulate_joint_displacements(true, *rows, seed=7, cosine_error=truth)
    res = identify(MeasurementSet(joint_displacements=jd), g, progress=False)
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi
    held = {c.parameter for c in res.identifiability.combinations}
    assert {f"beam.{leg}.radial.cosine_error" for leg in "ABC"} <= held
    for leg in "ABC":
        v, s = res.value(f"beam.{leg}.tangential.cosine_error")
        assert abs(v - truth[f"{leg}.tangential"]) <= 3 * s
    assert "beam A.tangential: cosine error" in res.report()
