"""Experiment design: D-optimal poses in the workspace, and how many measurements a precision needs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import (
    MeasurementSet,
    ParameterSet,
    PositionStd,
    d_optimal,
    identify,
    interferometer_candidates,
    measurements_needed,
    parameter_std,
    pose_candidates,
    pose_prediction_errors,
)
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.design import logdet_information
from smarpod_pin.exceptions import CalibrationError, InvalidInputError, OutOfRangeError
from smarpod_pin.limits import rotule_tilt
from smarpod_pin.pose import rigid_motions

N_PICK = 40


@pytest.fixture(scope="module")
def design():
    g = Geometry.nominal()
    robot = SmarPod(g)
    cands = pose_candidates(ParameterSet.make(g), syn.random_poses(robot, 500, 7))
    return robot, cands, d_optimal(cands, N_PICK, progress=False)


def test_candidates_are_in_the_workspace(design):
    robot, cands, _ = design
    Q = robot.igm_batch(cands.poses)
    assert robot.limits.within(Q).all()
    R, _ = rigid_motions(cands.poses, robot.home_position)
    assert (rotule_tilt(R) <= robot.limits.rotule_tilt_max).all()
    assert cands.blocks.shape == (500, 6, 42)


def test_d_optimal_beats_random_designs(design):
    _, cands, d = design
    assert d.identifiability.rank == 33 and len(set(d.order.tolist())) == N_PICK
    assert np.all(np.diff(d.logdet) > 0)
    # the greedy log-determinant is the design's own, up to the ridge eps (1e-9 of one pick's
    # mean information, so below r * 1e-9 * lambda_mean / lambda_min in total)
    exact = logdet_information(cands, d.order, d.columns)
    assert abs(d.logdet[-1] - exact) < 1e-3
    rng = np.random.default_rng(0)
    random = [logdet_information(cands, rng.choice(len(cands), N_PICK, replace=False), d.columns)
              for _ in range(20)]
    assert exact > max(random)
    # and so is the predicted precision of the poses
    V = syn.random_poses(cands.robot, 100, 8)
    metric = PositionStd(d, V)
    s = cands.parameters.typical[d.columns]
    for idx in [rng.choice(len(cands), N_PICK, replace=False) for _ in range(5)]:
        B = cands.blocks[idx][:, :, d.columns]
        cov = np.linalg.inv(np.einsum("kmi,kmj->ij", B, B)) * np.outer(s, s)
        assert metric(d.covariance()) < metric(cov)


def test_measurements_needed(design):
    robot, _, d = design
    metric = PositionStd(d, syn.random_poses(robot, 100, 9))
    curve = measurements_needed(d, 1.0, metric).curve
    assert np.isinf(curve[:5]).all()  # 5 poses x 6 rows < 33 parameters
    target = float(curve[20])  # what 21 picks achieve
    count = measurements_needed(d, target, metric)
    assert not count.extrapolated and count.curve[count.n - 1] <= target < count.curve[count.n - 2]
    # beyond the picks: the design repeated, the std falling as 1/sqrt(repetitions)
    far = measurements_needed(d, curve[-1] / 3.0, metric)
    assert far.extrapolated and abs(far.n - 9 * N_PICK) <= 1  # ceil of 9 N_PICK up to rounding
    # every parameter to a tenth of its typical magnitude (tilts to 200 urad...) within the picks
    assert not measurements_needed(d, 0.1, parameter_std(d)).extrapolated
    with pytest.raises(InvalidInputError):
        measurements_needed(d, 0.0, metric)
    # the smallest normal float as a target: the repeats overflow a float (was OverflowError)
    with pytest.raises(OutOfRangeError, match=r"target must be in \[[0-9.e-]+, inf\)") as exc:
        measurements_needed(d, 2.2250738585072014e-308, metric)
    smallest = float(exc.value.valid[1:].split(",")[0])  # printed to 6 digits: just above the limit
    assert measurements_needed(d, smallest * (1 + 1e-5), metric).n > 1e300
    with pytest.raises(CalibrationError, match="still inf after all"):
        measurements_needed(d, 1.0, lambda cov: math.inf)  # never determined: nothing to extrapolate
    with pytest.raises(InvalidInputError):
        d_optimal(d.candidates, 501)


def test_predicted_precision_matches_calibrations(design):
    """The design's predicted position std against the errors of actual calibrations.

    The mean squared validation error of one calibration is e' A e with e ~ N(0, C): its
    expectation is the predicted metric^2 and its relative std about sqrt(2 / 33) = 0.25;
    the mean of 3 independent calibrations, 0.14: a ratio of RMS in [0.7, 1.4] is 2.5 of them.
    """
    robot, _cands, d = design
    g = robot.geometry
    true = SmarPod(syn.perturbed_geometry(g, 6))
    V = syn.random_poses(robot, 150, 10)
    predicted = PositionStd(d, V)(d.covariance())
    val = syn.simulate_poses(true, V, noise=False)
    ms = []
    for seed in range(3):
        data = syn.simulate_poses(true, d.poses(), 1e-6, 20e-6, 1e-9, seed=20 + seed)
        res = identify(MeasurementSet(poses=data), g, progress=False)
        ms.append(pose_prediction_errors(res.robot(), val).position_rms ** 2)
    ratio = np.sqrt(np.mean(ms)) / predicted
    assert 0.7 <= ratio <= 1.4


def test_interferometer_design(design):
    robot, _, _ = design
    c = interferometer_candidates(ParameterSet.make(robot.geometry), syn.random_poses(robot, 200, 11))
    d = d_optimal(c, 10, progress=False)
    assert d.identifiability.rank == 22
    assert c.blocks.shape == (200, 5, 42)
    assert parameter_std(d)(d.covariance()) < parameter_std(d)(d.covariance(6))


def test_design_for_a_given_subset(design):
    _, cands, d = design
    sub = d.estimated.names[:20]
    d2 = d_optimal(cands, 10, progress=False, identifiable=sub)
    assert d2.estimated.names == sub and len(d2.columns) == 20
    with pytest.raises(CalibrationError, match="not candidate parameters"):
        d_optimal(cands, 10, progress=False, identifiable=("A.wobble",))
