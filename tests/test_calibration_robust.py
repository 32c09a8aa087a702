"""Robust estimation: 2 % of the rows made gross errors of 0.5 mm; the robust fit names them, and the fit
repeated without them reaches the noise floor of the clean rows.

Outlier rule: a row is flagged when its squared whitened residual norm at the robust solution
exceeds the residual scale squared (estimated, about 1 here: the stated sigmas are right) times
the chi2_m quantile 1 - alpha / N (alpha = 0.01, N rows): a 0.5 mm error is 500 sigma of a 1 um
sensor, far above (the quantile is about 29 for a pose row of m = 6, 17 for one residual), and
on clean data the rule flags no row with probability 0.99. (The scale itself:
test_calibration_robust_scale.)

Noise floor: the repeated fit's variance factor chi2 / (m - r) within its two-sided 99 % range
(the chi2_nu quantiles over nu = m - r), its estimate within the solver's stopping tolerance of
the least squares on the clean rows alone (the same optimum: 2 TOL standard deviations).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from smarpod_pin import CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, identify, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.solver import TOL, Loss


@pytest.fixture(scope="module")
def true():
    return SmarPod(syn.perturbed_geometry(Geometry.nominal(), seed=1))


def _in_range(res):
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi, (res.variance_factor, lo, hi)


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_pose_outliers_are_named_and_left_out(true, loss):
    clean = syn.simulate_poses(true, syn.random_poses(true, 150, 11), seed=12)
    bad, rows = syn.with_outliers(clean, 0.02, 0.5e-3, seed=5)
    assert len(rows) == 3
    with pytest.warns(CalibrationWarning, match="above its 99 % range"):  # least squares: pulled off
        plain = identify(MeasurementSet(poses=bad), progress=False)
    assert plain.variance_factor > 100
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)  # the final fit is at the floor: no warning
        res = identify(MeasurementSet(poses=bad), progress=False, loss=loss)
    assert [o.row for o in res.outliers] == rows.tolist() and {o.kind for o in res.outliers} == {"poses"}
    assert all(o.chi2 > o.threshold for o in res.outliers)
    assert all(np.linalg.norm(o.residual[:3]) > 0.4e-3 for o in res.outliers)
    assert res.after.size == 6 * (150 - 3) and res.loss == loss and res.robust is not None
    _in_range(res)
    # the same optimum as least squares on the clean rows alone (both stop within TOL sigma of it)
    keep = np.setdiff1d(np.arange(150), rows)
    ref = identify(MeasurementSet(poses=clean.take(keep)), progress=False)
    assert ref.estimated.names == res.estimated.names
    assert np.abs((res.theta - ref.theta) / ref.std).max() <= 2 * TOL
    text = res.report()
    assert f"robust fit ({loss}" in text and "3 outlier row(s)" in text
    for r in rows:
        assert f"poses row {r}: chi2" in text


def test_interferometer_outliers_and_clean_data(true):
    P = syn.random_poses(true, 60, 3)
    clean = syn.simulate_joint_displacements(true, *syn.interferometer_rows(P), seed=4)
    bad, rows = syn.with_outliers(clean, 0.02, 0.5e-3, seed=6)
    res = identify(MeasurementSet(joint_displacements=bad), progress=False, loss="huber")
    assert [o.row for o in res.outliers] == rows.tolist() and len(rows) == 6
    _in_range(res)
    # clean data: nothing flagged, and the result is the least squares one
    res0 = identify(MeasurementSet(joint_displacements=clean), progress=False, loss="huber")
    ref = identify(MeasurementSet(joint_displacements=clean), progress=False)
    assert res0.outliers == () and np.abs((res0.theta - ref.theta) / ref.std).max() <= 2 * TOL


def test_losses():
    s = np.array([0.0, 1.0, 1.345**2, 4.0, 1e6])
    h = Loss.make("huber")
    np.testing.assert_allclose(h.rho(s)[:3], s[:3])
    assert h.rho(s)[4] == pytest.approx(2 * 1.345 * 1e3 - 1.345**2)
    np.testing.assert_allclose(h.weight(s), [1, 1, 1, 1.345 / 2, 1.345 / 1e3])
    c = Loss.make("cauchy", 2.0)
    np.testing.assert_allclose(c.rho(s), 4 * np.log1p(s / 4))
    np.testing.assert_allclose(c.weight(s), 1 / (1 + s / 4))
    # rho' is the derivative of rho (central differences, h = 1e-6: error < 1e-9)
    for loss in (h, c):
        x = np.array([0.5, 3.0, 50.0])
        fd = (loss.rho(x + 1e-6) - loss.rho(x - 1e-6)) / 2e-6
        np.testing.assert_allclose(fd, loss.weight(x), atol=1e-9)
    from smarpod_pin.exceptions import OutOfRangeError, UnknownOptionError

    with pytest.raises(UnknownOptionError):
        Loss.make("tukey")
    with pytest.raises(OutOfRangeError):
        Loss.make("huber", -1.0)


def test_cli_lists_outliers_by_file_and_row(true, tmp_path, capsys):
    from smarpod_pin import cli

    a = syn.simulate_poses(true, syn.random_poses(true, 60, 1), seed=2)
    b, rows = syn.with_outliers(syn.simulate_poses(true, syn.random_poses(true, 90, 3), seed=4), 0.02, 0.5e-3,
                                seed=7)
    fa = save_measurements(tmp_path / "a.json", MeasurementSet(poses=a))
    fb = save_measurements(tmp_path / "b.json", MeasurementSet(poses=b))
    assert cli.main(["calibrate", str(fa), str(fb), "--output-toml", str(tmp_path / "c.toml"),
                     "--no-progress", "--loss", "huber", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["robust"]["loss"] == "huber" and doc["robust"]["scale_sigma"] == 1.345
    out = doc["robust"]["outliers"]
    assert [o["file_row"] for o in out] == rows.tolist() and {o["file"] for o in out} == {str(fb)}
    assert [o["row"] for o in out] == (rows + 60).tolist()
