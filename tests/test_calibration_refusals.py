"""Calibration refuses what it cannot support, and says what a suspicious variance factor means."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from smarpod_pin import CalibrationError, CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, identify, synthetic


@pytest.fixture(scope="module")
def true_robot() -> SmarPod:
    return SmarPod(synthetic.perturbed_geometry(Geometry.nominal(), seed=1))


def test_no_redundancy_is_refused(true_robot):
    """Three pose rows (18 residuals) for the ~18 parameters they can see: an exact fit, refused."""
    poses = synthetic.random_poses(true_robot, 3, seed=2)
    data = synthetic.simulate_poses(true_robot, poses, seed=3)
    pattern = r"18 residuals for \d+ identifiable parameters: no redundancy"
    with pytest.raises(CalibrationError, match=pattern):
        identify(MeasurementSet(poses=data), progress=False)


def test_unidentifiable_candidates_are_refused_without_automatic_fixing(true_robot):
    poses = synthetic.random_poses(true_robot, 60, seed=2)
    data = synthetic.simulate_poses(true_robot, poses, seed=3)
    with pytest.raises(CalibrationError, match="not identifiable") as exc:
        identify(MeasurementSet(poses=data), progress=False, auto_fix=False)
    assert "--fix" in str(exc.value)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)  # right sigmas: no warning
        res = identify(MeasurementSet(poses=data), progress=False)  # held automatically: fine
    lo, hi = res.variance_factor_range
    assert lo < res.variance_factor < hi and res.variance_factor_note() is None


def test_wrong_sigmas_give_a_variance_factor_warning_with_its_meaning(true_robot):
    poses = synthetic.random_poses(true_robot, 60, seed=4)
    data = synthetic.simulate_poses(true_robot, poses, sigma_translation=5e-6, seed=5)
    stated_small = dataclasses.replace(data, sigma_translation=np.full(len(poses), 1e-6))
    with pytest.warns(CalibrationWarning, match="above its 99 % range.*model mismatch"):
        res = identify(MeasurementSet(poses=stated_small), progress=False)
    assert res.variance_factor > res.variance_factor_range[1]
    assert "warning: variance factor" in res.report()
    stated_large = dataclasses.replace(data, sigma_translation=np.full(len(poses), 50e-6),
                                       sigma_rotation=np.full(len(poses), 1e-3))
    with pytest.warns(CalibrationWarning, match="below its 99 % range.*too large"):
        identify(MeasurementSet(poses=stated_large), progress=False)
