"""Sensor errors: every actuator's sensor reads with a quadratic and a periodic (1 mm) error of 1 to 3 um;
the calibration's sensor model absorbs them, is selected by an information criterion or by
cross-validation, is stored in the geometry file, and the calibrated model reaches the noise floor.

Noise: sensors 1 nm, vision 1 um per coordinate, 20 urad per rotation component. Floors:

- training: the variance factor chi2/(m - r) within its two-sided 99 % range (chi2_nu
  quantiles 0.005, 0.995 over nu = m - r); without a sensor model it is far above (the
  sensor errors are 1 to 3 sigma of the vision);
- held-out rows: whitened chi2 within the 0.001 and 0.999 quantiles of chi2_m scaled by its
  expectation m + tr(J C J^T) / m (see test_calibration_registration);
- truth: the estimate (geometry and sensor coefficients) within 3 sigma (+ 2 TOL) of the
  truth's representative (exact data, same parameters: its own misfit below 0.01 in chi2),
  Mahalanobis distance below the chi2_r 0.999 quantile; the representative's sensor
  coefficients are the truth's to a thousandth of the noisy fit's sigma (the sensor terms
  are in no invariance: second-order effects of the held parameters only).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.stats import chi2

from smarpod_pin import CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, identify, pose_prediction_errors
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.solver import TOL

SIGMA_T, SIGMA_R, SIGMA_A = 1e-6, 20e-6, 1e-9
TRUE_TERMS = "poly:2+periodic:1"


@pytest.fixture(scope="module")
def campaign():
    g = Geometry.nominal()
    gt = syn.with_sensor_errors(syn.perturbed_geometry(g, seed=1), "poly:2+periodic:1.0", (1e-6, 3e-6),
                                seed=3)
    true = SmarPod(gt)
    P = syn.random_poses(true, 150, 11)

    def data(noise=True, poses=P, seed=12):
        return MeasurementSet(poses=syn.simulate_poses(true, poses, SIGMA_T, SIGMA_R, SIGMA_A, seed=seed,
                                                       noise=noise))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        res = identify(data(), g, progress=False, sensor_model=["poly:3", "periodic:1.0"])
    return g, gt, true, data, res


def test_the_sensor_errors_are_1_to_3_um(campaign):
    _, gt, _, _, _ = campaign
    for a in gt.sensors.actuators:
        amp = [abs(a.poly[0]), np.hypot(a.sin[0], a.cos[0])]
        assert all(1e-6 <= x <= 3e-6 for x in amp)


def test_bic_selects_the_true_terms_and_reaches_the_noise_floor(campaign):
    _, gt, true, data, res = campaign
    sel = res.sensor_selection
    assert sel.criterion == "bic" and sel.selected == TRUE_TERMS
    assert [c.model for c in sel.candidates] == ["none", "poly:2", "periodic:1", "poly:3",
                                                 "poly:2+periodic:1", "poly:3+periodic:1"]
    assert all(c.residuals == 900 for c in sel.candidates)
    assert f"sensor model selected by BIC: {TRUE_TERMS}" in res.report()
    assert sum(".sensor." in n for n in res.estimated.names) == 6 * 3
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi and res.solver.step_sigma <= TOL
    # the old model (no sensor terms) cannot reach the floor
    none = next(c for c in sel.candidates if c.model == "none")
    assert none.chi2 / (none.residuals - none.parameters) > 3 * hi
    # against the truth's representative
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        rep = identify(data(noise=False), parameters=res.estimated, progress=False)
    assert rep.after.chi2 < 0.01
    e = res.theta - rep.theta
    assert np.abs(e / res.std).max() <= 3.0 + 2 * TOL
    assert e @ np.linalg.solve(res.covariance, e) <= chi2.ppf(0.999, len(e))
    sens = [k for k, n in enumerate(rep.estimated.names) if ".sensor." in n]
    np.testing.assert_allclose(rep.theta[sens], gt.sensors.coefficients, rtol=0,
                               atol=1e-3 * res.std[sens].min())
    # held-out poses: at the noise floor
    v = res.validate(data(poses=syn.random_poses(true, 200, 21), seed=22))["poses"]
    lo, hi = chi2.ppf([0.001, 0.999], v.size) / v.size * v.expected_chi2
    assert lo <= v.chi2 <= hi
    assert v.base["rms_rotation_urad"] > 20 * v.figures["rms_rotation_urad"]


def test_the_calibrated_sensor_model_is_stored_and_used(campaign, tmp_path):
    """The geometry file holds the sensor model (exact round trip); its robot's predictions go through it."""
    _, _, true, _, res = campaign
    path = res.save(tmp_path / "calibrated.toml")
    loaded = SmarPod.from_files(path)
    assert loaded.geometry.sensors == res.geometry.sensors and not loaded.geometry.sensors.is_identity
    assert path.read_text() == loaded.geometry.to_toml()
    # exact readings of fresh poses: the calibrated model's errors are its estimation errors (below the
    # noise, ~ sigma * sqrt(r / m)), the model without the sensor terms' are the sensor errors (um)
    V = syn.random_poses(true, 100, 31)
    exact = syn.simulate_poses(true, V, noise=False)
    e_cal = pose_prediction_errors(loaded, exact)
    no_sensor = SmarPod(loaded.geometry.with_sensors(loaded.geometry.sensors.zeroed()))
    e_old = pose_prediction_errors(no_sensor, exact)
    assert e_cal.position_rms < 0.5 * SIGMA_T < e_old.position_rms


@pytest.mark.parametrize("criterion", ["aic", "cv"])
def test_aic_and_cross_validation_agree(campaign, criterion):
    g, _, _, data, _ = campaign
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        res = identify(data(), g, progress=False, sensor_model=TRUE_TERMS, sensor_selection=criterion)
    sel = res.sensor_selection
    assert sel.selected == TRUE_TERMS and len(sel.candidates) == 4
    if criterion == "cv":  # every row held out once: the cross-validated chi2 is over all 900 residuals
        assert all(c.residuals == 900 for c in sel.candidates)
        best = min(sel.candidates, key=lambda c: c.score)
        assert best.chi2 / best.residuals < 1.2 < min(c.chi2 / c.residuals for c in sel.candidates
                                                       if c is not best)
