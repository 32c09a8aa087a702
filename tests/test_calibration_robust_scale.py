"""Robust calibration that finds its own scale: a campaign whose sensors read with a 5 um non-linearity
nobody modelled, and 2 % of the rows made gross errors of 50 um.

Before, the robust fit weighed and flagged the rows with the stated sigmas (1 um, 20 urad): most
residuals were beyond the loss's quadratic zone (no convergence in 50 iterations) and beyond the
outlier threshold (146 of 150 rows flagged, then "no redundancy" or "rank 0"). Now the residual
scale is estimated (1.4826 MAD of the whitened residuals, per block, refreshed as the fit goes:
smarpod_pin.calibration.robust), used by the weights and the outlier rule, and reported beside the
stated sigmas.

Tolerances:

- the residual scale's 99 % range, 1 +- z_0.995 * 1.1664 / sqrt(n) (the MAD's asymptotic spread
  on n normal residuals), is checked first by simulation: over 4000 samples its coverage is
  0.99 within 4 binomial standard deviations (sqrt(0.99 * 0.01 / 4000) = 0.0016);
- "the scale estimates the true noise": the estimate over the true noise (in stated sigmas: 1, or 2
  when the noise is twice the stated) within that range;
- the final fit at the noise floor: its variance factor within its two-sided 99 % chi2 range;
- validation's robust rms: 1.4826 med|r| of the held-out coordinates when a fraction eps of them are
  far off is the quantile 0.5 / (1 - eps) of the clean |r|, i.e. sigma_eff * 1.4826 *
  Phi^-1((1 + 0.5 / (1 - eps)) / 2); sigma_eff = sigma * sqrt(1 + the held-out rows' mean inflation
  by the calibrated parameters' covariance, (expected_chi2 - m) / m); within that value's 99 % range
  (the MAD's spread over the clean coordinates).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from scipy.special import ndtri

from smarpod_pin import CalibrationError, CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, identify, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.robust import MAD_SPREAD, mad_scale, scale_range
from smarpod_pin.calibration.solver import TOL

SENSOR_ERRORS = "poly:2+periodic:1.0"  # each term 5 um on every actuator
N_POSES = 150


@pytest.fixture(scope="module")
def campaign():
    """The true robot (sensor errors of 5 um), 150 pose rows (2 % gross errors of 50 um), the bad rows."""
    g = syn.with_sensor_errors(syn.perturbed_geometry(Geometry.nominal(), seed=1), SENSOR_ERRORS,
                               (5e-6, 5e-6), seed=3)
    true = SmarPod(g)
    clean = syn.simulate_poses(true, syn.random_poses(true, N_POSES, 11), seed=12)
    bad, rows = syn.with_outliers(clean, 0.02, 50e-6, seed=5)
    assert len(rows) == 3
    return true, MeasurementSet(poses=bad), rows


def _quiet(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        return identify(progress=False, **kw)


@pytest.mark.parametrize("n", [60, 900])
def test_the_scale_range_holds_its_probability(n):
    rng = np.random.default_rng(n)
    lo, hi = scale_range(n)
    s = np.array([mad_scale(rng.normal(size=n)) for _ in range(4000)])
    assert abs(np.mean((s >= lo) & (s <= hi)) - 0.99) <= 4 * np.sqrt(0.99 * 0.01 / 4000)
    assert hi - 1.0 == pytest.approx(ndtri(0.995) * MAD_SPREAD / np.sqrt(n))
    assert pytest.approx(1.1664, abs=1e-4) == MAD_SPREAD


def test_unmodelled_nonlinearity_the_robust_fit_converges_and_says_what_is_missing(campaign):
    _, data, rows = campaign
    with pytest.warns(CalibrationWarning) as got:
        res = identify(data, progress=False, loss="huber")
    notes = [str(w.message) for w in got]
    (sc,) = res.residual_scales
    assert sc.kind == "poses" and sc.size == 6 * N_POSES and sc.scale > sc.range[1]  # the model misses
    assert any("misses something" in n and "sensor model" in n for n in notes)
    assert res.robust.step_sigma <= TOL and res.solver.step_sigma <= TOL and res.scale_refreshes >= 1
    flagged = [o.row for o in res.outliers]
    # what is expected with the non-linearity unmodelled: every injected row flagged, and above every
    # clean row (the gross errors stand out of the systematic misfit); any other row flagged is in the
    # non-linearity's tail: none of them is flagged once the sensor model is fitted (next test)
    assert set(rows) <= set(flagged) and len(flagged) < N_POSES // 10
    first = {o.row: o.chi2 for o in res.outliers}
    assert min(first[r] for r in rows) > max([c for r, c in first.items() if r not in rows], default=0.0)
    with_model = _quiet(measurements=data, loss="huber", sensor_model=SENSOR_ERRORS, sensor_selection="none")
    assert {o.row for o in with_model.outliers} == set(rows)
    text = res.report()
    assert "x the stated sigmas (1 um, 20 urad, actuators 1 nm), from 900 residuals" in text
    assert "misses something most rows see" in text and "identif" not in text.split("robust fit")[1]


def test_with_the_sensor_model_the_outliers_are_the_injected_rows_and_the_scale_the_noise(campaign):
    _, data, rows = campaign
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)  # at the noise floor: no warning at all
        res = identify(data, progress=False, loss="huber", sensor_model=SENSOR_ERRORS,
                       sensor_selection="none")
    assert [o.row for o in res.outliers] == rows.tolist()
    (sc,) = res.residual_scales
    assert sc.agrees and sc.note() is None  # the true noise is the stated one: scale 1 within its range
    lo, hi = res.variance_factor_range
    assert lo <= res.variance_factor <= hi
    assert res.robust.step_sigma <= TOL


def test_noise_twice_the_stated_the_scale_finds_it():
    exact = SmarPod(syn.perturbed_geometry(Geometry.nominal(), seed=1))  # ideal sensors
    clean = syn.simulate_poses(exact, syn.random_poses(exact, N_POSES, 11), sigma_translation=2e-6,
                               sigma_rotation=40e-6, seed=12)
    bad, rows = syn.with_outliers(clean, 0.02, 50e-6, seed=5)
    stated = MeasurementSet(poses=bad.__class__(bad.q_active, bad.poses, np.full(N_POSES, 1e-6),
                                                np.full(N_POSES, 20e-6), bad.sigma_actuator))
    with pytest.warns(CalibrationWarning, match="stated sigmas are too small"):
        res = identify(stated, progress=False, loss="huber")
    (sc,) = res.residual_scales
    lo, hi = sc.range
    assert 2 * lo <= sc.scale <= 2 * hi  # the true noise, 2 stated sigmas, within the estimate's spread
    assert [o.row for o in res.outliers] == rows.tolist()


def test_the_stated_scale_is_refused_with_the_model_named_not_identifiability(campaign):
    _, data, _ = campaign
    pattern = r"flags \d+ of the 150 poses rows.*misses something.*sensor"
    with pytest.raises(CalibrationError, match=pattern) as e:
        _quiet(measurements=data, loss="huber", robust_scale="stated", max_iter=300)
    assert "rank" not in str(e.value) and "redundancy" not in str(e.value)


def test_clean_data_flag_nothing_and_the_scale_agrees():
    true = SmarPod(syn.perturbed_geometry(Geometry.nominal(), seed=1))
    data = MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, 100, 31), seed=32))
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)
        res = identify(data, progress=False, loss="cauchy")
        ref = identify(data, progress=False)
    assert res.outliers == () and res.residual_scales[0].agrees
    assert np.abs((res.theta - ref.theta) / ref.std).max() <= 2 * TOL  # the least squares' optimum


def test_cli_reports_the_scale_and_exits_0(campaign, tmp_path, capsys):
    from smarpod_pin import cli

    _, data, rows = campaign
    f = save_measurements(tmp_path / "train.json", data)
    out = tmp_path / "c.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        assert cli.main(["calibrate", str(f), "--output-toml", str(out), "--no-progress", "--loss", "huber",
                         "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rs = doc["robust"]["residual_scale"]["poses"]
    assert rs["scale_sigma"] > rs["range"][1] and not rs["agrees"] and "--sensor-model" in rs["note"]
    assert rs["stated"] == {"translation_um": 1.0, "rotation_urad": pytest.approx(20.0), "actuator_nm": 1.0}
    assert doc["robust"]["robust_scale"] == "mad"
    assert set(rows) <= {o["row"] for o in doc["robust"]["outliers"]}
    # the stated scale: refused, exit 2, one line naming the model
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        code = cli.main(["calibrate", str(f), "--output-toml", str(out), "--no-progress", "--loss", "huber",
                         "--robust-scale", "stated", "--max-iter", "300"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "misses something" in err


def test_validation_robust_rms_and_flagged_rows(tmp_path, capsys):
    sigma = 1e-6
    true = SmarPod(syn.perturbed_geometry(Geometry.nominal(), seed=1))
    train = MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, 150, 11), seed=12))
    held, rows = syn.with_outliers(syn.simulate_poses(true, syn.random_poses(true, 60, 21), seed=22), 0.05,
                                   50e-6, seed=6)
    res = identify(train, progress=False)
    v = res.validate(MeasurementSet(poses=held), robust=True)["poses"]
    assert v.figures["rms_translation_um"] > 5.0  # the plain rms, moved by 3 rows of 50 um
    rob = v.robust
    assert list(rob.outliers) == rows.tolist()
    eps = 3 * len(rows) / (3 * 60)  # position coordinates far off
    inflation = (v.expected_chi2 - v.size) / v.size
    sigma_eff = sigma * np.sqrt(1 + inflation) * 1e6  # [um]
    expected = sigma_eff * float(ndtri((1 + 0.5 / (1 - eps)) / 2)) / float(ndtri(0.75))
    lo, hi = scale_range(3 * (60 - len(rows)))
    assert expected * lo <= rob.figures["rms_translation_um"] <= expected * hi
    assert sigma_eff * lo <= rob.clean["rms_translation_um"] <= sigma_eff * hi
    assert res.validate(MeasurementSet(poses=held)).blocks[0].robust is None  # only when asked for
    # the command line: --robust-validation, in the report and the JSON
    from smarpod_pin import cli

    a = save_measurements(tmp_path / "train.json", train)
    b = save_measurements(tmp_path / "test.json", MeasurementSet(poses=held))
    args = ["calibrate", str(a), "--output-toml", str(tmp_path / "c.toml"), "--no-progress",
            "--validate", str(b), "--robust-validation"]
    assert cli.main([*args, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["validation"]["poses"]
    assert doc["robust"]["outlier_rows"] == rows.tolist() and doc["rms_translation_um"] > 5.0
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert f"3 row(s) flagged: {', '.join(map(str, rows))}" in text and "robust rms translation" in text


def test_a_scale_still_moving_is_a_convergence_error(campaign, monkeypatch):
    from smarpod_pin.calibration import robust
    from smarpod_pin.exceptions import IdentificationConvergenceError, ResidualScaleConvergenceError

    _, data, _ = campaign
    monkeypatch.setattr(robust, "MAX_REFRESHES", 1)  # the campaign needs 4
    with pytest.raises(ResidualScaleConvergenceError, match="residual scale still moved by") as e:
        _quiet(measurements=data, loss="huber")
    assert isinstance(e.value, IdentificationConvergenceError) and e.value.residual > e.value.tolerance


def test_figures_are_named_by_their_keys():
    """The robust line's figures: ``rms_<what>_<unit>`` reads ``<what> <value> <unit>``; a kind with one
    figure (``rms_<unit>``: joint displacements, distances) reads ``<value> <unit>`` (it read
    ``um 3.1 um``)."""
    from smarpod_pin.calibration.validation import FIGURES, _text

    pose = _text({"rms_translation_um": 1.2, "rms_rotation_urad": 20.0})
    assert pose == "translation 1.2 um, rotation 20 urad"
    assert _text({"rms_um": 3.1}) == "3.1 um"
    assert {name for kind in FIGURES.values() for name, _, _ in kind} == {
        "rms_translation_um", "rms_rotation_urad", "rms_um"}
