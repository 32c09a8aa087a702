"""Identification on synthetic data from a perturbed robot with realistic noise.

Noise: actuator sensors 1 nm, interferometer 0.1 um, vision 1 um (and 20 urad on the
measured rotation), ball bar 1 um. The truth is compared on the identifiable subset
through its *representative*: the fit of the same estimated parameters to exact
(noise-free) data of the true robot, which lands on the truth moved along the
unidentifiable directions (those parameters held at zero). Tolerances:

- the solver stops when its Gauss-Newton step is at most 1e-3 standard deviations
  (:data:`smarpod_pin.calibration.solver.TOL`), so both fits are within 1e-3 sigma of
  their optima, negligible against 3 sigma;
- the representative's own misfit (chi2 on exact data, a second-order effect of the
  held parameters) bounds its bias in standard deviations by sqrt(chi2): asserted small;
- the Mahalanobis distance of the estimate is chi2(r)-distributed: below its 0.999 quantile.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import (
    MeasurementSet,
    displacement_prediction_errors,
    identify,
    pose_prediction_errors,
)
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.parameters import all_names, deviation_vector, with_deviation_vector
from smarpod_pin.calibration.solver import TOL

SIGMA_T, SIGMA_R, SIGMA_A, SIGMA_I, SIGMA_D = 1e-6, 20e-6, 1e-9, 0.1e-6, 1e-6


@pytest.fixture(scope="module")
def robots():
    g = Geometry.nominal()
    return g, SmarPod(g), SmarPod(syn.perturbed_geometry(g, seed=1))


def _ball_bar(true, n, seed, noise=True):
    rng = np.random.default_rng(seed)
    P = syn.random_poses(true, n, seed)
    T = rng.uniform(-10e-3, 10e-3, (n, 3))
    B = rng.uniform(-40e-3, 40e-3, (n, 3)) + np.array([0.0, 0.0, -20e-3])
    return syn.simulate_distances(true, P, T, B, sigma=SIGMA_D, sigma_actuator=SIGMA_A, seed=seed + 1,
                                  noise=noise)


def _datasets(true, noise):
    """The three kinds of data from the true robot (same poses with or without noise)."""
    P = syn.random_poses(true, 60, 11)
    poses = syn.simulate_poses(true, P, SIGMA_T, SIGMA_R, SIGMA_A, seed=12, noise=noise)
    Pi = syn.random_poses(true, 40, 13)
    disp = syn.simulate_joint_displacements(true, *syn.interferometer_rows(Pi), sigma=SIGMA_I, seed=14,
                                            noise=noise)
    return {"poses": MeasurementSet(poses=poses), "interferometer": MeasurementSet(joint_displacements=disp),
            "ball_bar": MeasurementSet(distances=_ball_bar(true, 200, 15, noise))}


@pytest.fixture(scope="module")
def data(robots):
    _, _, true = robots
    return _datasets(true, True), _datasets(true, False)


def _within_3_sigma(res, truth):
    z = (res.theta - truth) / res.std
    assert np.abs(z).max() <= 3.0 + 2 * TOL
    e = res.theta - truth
    assert e @ np.linalg.solve(res.covariance, e) <= chi2.ppf(0.999, len(e))


def _check_against_truth(res, exact, true):
    """The estimate against the truth's representative (any truth)."""
    rep = identify(exact, parameters=res.estimated, progress=False)
    # bias of the representative, in standard deviations, at most sqrt(chi2) of its exact-data misfit
    assert rep.after.chi2 < 0.01
    _within_3_sigma(res, rep.theta)
    # goodness of fit: chi2 of the noisy fit within its 0.001 and 0.999 quantiles
    assert chi2.ppf(0.001, res.dof) <= res.after.chi2 <= chi2.ppf(0.999, res.dof)
    return rep


def _truth_in_the_slice(g, res):
    """The perturbed robot with its unidentifiable parameters at zero: its own representative."""
    full = deviation_vector(syn.perturbed_geometry(g, seed=1))
    for name in res.identifiability.unidentifiable:
        full[all_names().index(name)] = 0.0
    return SmarPod(with_deviation_vector(g, full, name="truth in the slice")), full[res.estimated.index]


def _check_directly(g, res, make_data):
    """Data from a truth whose unidentifiable parameters are zero: the estimate against the truth itself."""
    true0, theta0 = _truth_in_the_slice(g, res)
    noisy, exact = make_data(true0, True), make_data(true0, False)
    res0 = identify(noisy, g, progress=False)
    assert res0.estimated.names == res.estimated.names
    _within_3_sigma(res0, theta0)
    # exact data: the truth recovered to the solver's tolerance (a thousandth of a std)
    rep0 = identify(exact, parameters=res.estimated, progress=False)
    assert np.abs((rep0.theta - theta0) / rep0.std).max() <= 2 * TOL


def test_pose_measurements(robots, data):
    g, nominal, true = robots
    noisy, exact = data
    res = identify(noisy["poses"], g, progress=False)
    assert res.identifiability.rank == 33 and res.rank_at_solution == 33
    assert res.solver.step_sigma <= TOL
    _check_against_truth(res, exact["poses"], true)
    _check_directly(g, res, lambda t, noise: _datasets(t, noise)["poses"])
    # pose prediction on fresh poses, exact readings: at least 100 x better than nominal
    V = syn.random_poses(true, 200, 99)
    val = syn.simulate_poses(true, V, SIGMA_T, SIGMA_R, SIGMA_A, noise=False)
    e_nom = pose_prediction_errors(nominal, val)
    e_cal = pose_prediction_errors(res.robot(), val)
    assert e_nom.position_rms / e_cal.position_rms >= 100
    assert e_nom.rotation_rms / e_cal.rotation_rms >= 100


def test_interferometer_measurements(robots, data):
    g, nominal, true = robots
    noisy, exact = data
    res = identify(noisy["interferometer"], g, progress=False)
    assert res.identifiability.rank == 22
    _check_against_truth(res, exact["interferometer"], true)
    _check_directly(g, res, lambda t, noise: _datasets(t, noise)["interferometer"])
    # stage displacements on fresh poses: at least 100 x better than nominal
    V = syn.random_poses(true, 100, 98)
    val = syn.simulate_joint_displacements(true, *syn.interferometer_rows(V), noise=False)
    e_nom = displacement_prediction_errors(nominal, val)
    e_cal = displacement_prediction_errors(res.robot(), val)
    assert np.sqrt(np.mean(e_nom**2)) / np.sqrt(np.mean(e_cal**2)) >= 100


def test_ball_bar_measurements(robots, data):
    g, nominal, true = robots
    noisy, exact = data
    res = identify(noisy["ball_bar"], g, progress=False)
    assert res.identifiability.rank == 33
    _check_against_truth(res, exact["ball_bar"], true)
    _check_directly(g, res, lambda t, noise: _datasets(t, noise)["ball_bar"])
    # the calibrated model predicts fresh ball-bar lengths 100 x better
    val = _ball_bar(true, 100, 40, noise=False)
    from smarpod_pin.calibration.models import DistanceModel

    d_nom = val.distance - DistanceModel(val).predict(nominal)
    d_cal = val.distance - DistanceModel(val).predict(res.robot())
    assert np.sqrt(np.mean(d_nom**2)) / np.sqrt(np.mean(d_cal**2)) >= 100


def test_all_kinds_together_and_the_file_round_trip(robots, data, tmp_path):
    g, _nominal, true = robots
    noisy, exact = data
    both = noisy["poses"].merged(noisy["interferometer"]).merged(noisy["ball_bar"])
    res = identify(both, g, progress=False)
    # the interferometer measures the radial stages' physical length per reading, which pose
    # data cannot tell from a radial axis shifted along the passive slide: 3 more than 33
    assert res.identifiability.rank == 36
    assert {b.kind for b in res.after.blocks} == {"poses", "joint_displacements", "distances"}
    _check_against_truth(res, exact["poses"].merged(exact["interferometer"]).merged(exact["ball_bar"]), true)
    # the calibrated geometry file loads back exactly, and its robot is the calibrated one
    path = res.save(tmp_path / "calibrated.toml")
    loaded = SmarPod.from_files(path)
    assert loaded.geometry.deviations == res.geometry.deviations
    # every quantity's SI value and source (the file writes SI units)
    assert {k: (q.value, q.source) for k, q in loaded.geometry.quantities.items()} == {
        k: (q.value, q.source) for k, q in res.geometry.quantities.items()}
    r1 = res.robot()
    np.testing.assert_array_equal(loaded.maps.axes, r1.maps.axes)
    np.testing.assert_array_equal(loaded.maps.p0, r1.maps.p0)
    np.testing.assert_array_equal(loaded.maps.v, r1.maps.v)
    assert path.read_text() == loaded.geometry.to_toml()
    # each block's residuals shrank to its noise (chi2 per residual near 1)
    for b0, b1 in zip(res.before.blocks, res.after.blocks):
        assert b1.chi2 / b1.size < 1.5 < b0.chi2 / b0.size
    assert "residuals after" in res.report()
