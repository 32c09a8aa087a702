"""The ``calibrate`` subcommand: measurement file in, calibrated geometry TOML out, report printed."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from smarpod_pin import Geometry, InvalidInputError, SmarPod
from smarpod_pin.calibration import MeasurementSet, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.cli import add_subparser
from smarpod_pin.exceptions import MeasurementFileError


def _parser():
    parser = argparse.ArgumentParser(prog="smarpod-pin")
    parser.add_argument("--geometry", default=None)
    sub = parser.add_subparsers(dest="command", required=True)
    add_subparser(sub)
    return parser


def _run(argv):
    args = _parser().parse_args(argv)
    return args.func(args)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    true = SmarPod(syn.perturbed_geometry(Geometry.nominal(), 8))
    P = syn.random_poses(true, 50, 1)
    a = save_measurements(d / "poses.json", MeasurementSet(poses=syn.simulate_poses(true, P, seed=2)))
    m = syn.simulate_joint_displacements(true, *syn.interferometer_rows(P[:20]), seed=3)
    b = save_measurements(d / "interferometer.json", MeasurementSet(joint_displacements=m))
    return d, a, b


def test_calibrate_writes_a_geometry_that_loads_back(files, capsys):
    d, a, b = files
    out = d / "calibrated.toml"
    assert _run(["calibrate", str(a), str(b), "--output-toml", str(out), "--no-progress",
                 "--name", "bench 1"]) == 0
    text = capsys.readouterr().out
    assert "rank 36 of 42" in text and "unidentifiable (6)" in text
    assert "residuals after" in text and f"written to {out}" in text
    robot = SmarPod.from_files(out)
    assert robot.geometry.name == "bench 1"
    assert not all(dev.is_zero for dev in robot.geometry.deviations)
    assert out.read_text() == robot.geometry.to_toml()


def test_calibrate_json_and_parameter_selection(files, capsys):
    d, a, _ = files
    out = d / "scales.toml"
    _run(["calibrate", str(a), "--output-toml", str(out), "--estimate", "*.scale.*",
          "--estimate", "*.zero_offset.*",
          "--fix", "C.*", "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    names = [e["name"] for e in doc["estimates"]]
    assert all(n.split(".")[1] in ("scale", "zero_offset") and not n.startswith("C.") for n in names)
    assert doc["candidates"] == 10 and doc["rank"] == len(names) == 8  # A, B: one offset along a_p each
    assert all(e["unit"] in ("m", "-") and e["std"] > 0 for e in doc["estimates"])
    assert doc["residuals"]["poses"]["columns"][0] == "x [m]"
    g = SmarPod.from_files(out).geometry
    assert g.deviations[2].is_zero and np.any(g.deviations[0].scale)


def test_calibrate_errors(files, tmp_path):
    _d, a, _ = files
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "smarpod-pin calibration measurements", "schema": 1, "convention": "thesis",'
                   ' "poses": {"sigma_translation_um": 1, "sigma_rotation_urad": 1, "sigma_actuator_nm": 1,'
                   ' "rows": [{"q_active_mm": [0, 0, 0, 0, 0], "pose_mm_deg": [0, 0, 0, 0, 0, 0]}]}}')
    with pytest.raises(MeasurementFileError, match=r"poses.rows\[0\].q_active_mm: must be a list of 6"):
        _run(["calibrate", str(bad), "--output-toml", str(tmp_path / "x.toml")])
    with pytest.raises(InvalidInputError, match="--rank-rtol"):
        _run(["calibrate", str(a), "--output-toml", str(tmp_path / "x.toml"), "--rank-rtol", "2"])
    with pytest.raises(InvalidInputError, match="--max-iter"):
        _run(["calibrate", str(a), "--output-toml", str(tmp_path / "x.toml"), "--max-iter", "0"])
    assert not (tmp_path / "x.toml").exists()


def test_wired_into_the_main_command(files, tmp_path, capsys):
    from smarpod_pin import cli

    assert "calibrate" in cli.build_parser().format_help()  # a listed subcommand
    _d, a, _ = files
    assert cli.main(["calibrate", str(a), "--output-toml", str(tmp_path / "c.toml"), "--no-progress"]) == 0
    missing = str(tmp_path / "missing.json")
    assert cli.main(["calibrate", missing, "--output-toml", str(tmp_path / "d.toml")]) == 2
    assert "cannot read file" in capsys.readouterr().err


def test_calibrate_validate_json_on_an_instrument_campaign(tmp_path, capsys):
    """TRAIN.json and TEST.json of a tracker 25 deg and 50 mm off B, its target 8 mm off P; sensor
    errors of 2 um. The JSON gains registration, gauge, sensor_model and validation (per kind: the
    calibrated model's RMS over every coordinate of every held-out row, and the base geometry's)."""
    from smarpod_pin import cli
    from smarpod_pin.calibration.parameters import Placement
    from smarpod_pin.rotations import exp3

    true = SmarPod(syn.with_sensor_errors(syn.perturbed_geometry(Geometry.nominal(), 8), "poly:2",
                                          (2e-6, 2e-6), seed=1))
    X = Placement.of(exp3(np.radians([[0.0, 0.0, 25.0]]))[0], [0.05, 0.0, 0.0])
    Y = Placement.of(np.eye(3), [0.008, 0.0, 0.0])
    train = syn.simulate_poses(true, syn.random_poses(true, 100, 1), seed=2, instrument=X, target=Y)
    test = syn.simulate_poses(true, syn.random_poses(true, 100, 3), seed=4, instrument=X, target=Y)
    a = save_measurements(tmp_path / "train.json", MeasurementSet(poses=train))
    b = save_measurements(tmp_path / "test.json", MeasurementSet(poses=test))
    out = tmp_path / "cal.toml"
    assert cli.main(["calibrate", str(a), "--output-toml", str(out), "--no-progress", "--sensor-model",
                     "poly:2", "--sensor-selection", "none", "--validate", str(b), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    v = doc["validation"]["poses"]
    assert v["rows"] == 100 and set(v) >= {"rms_translation_um", "rms_rotation_urad", "base", "chi2",
                                           "expected_chi2"}
    assert 0.85 < v["rms_translation_um"] < 1.15 and 17 < v["rms_rotation_urad"] < 23  # the noise
    assert v["base"]["rms_translation_um"] > 10 * v["rms_translation_um"]
    assert doc["validation"]["source"] == str(b)
    reg = doc["registration"]["base_from_instrument"]
    assert abs(reg["rotation_deg"][2] - 25.0) < 0.5 and abs(reg["translation_mm"][0] - 50.0) < 0.5
    assert len(doc["gauge"]["held"]) == 13 and doc["sensor_model"]["actuators"]["A.radial"]["poly_m"]
    assert SmarPod.from_files(out).geometry.sensors == Geometry.from_file(out).sensors
    # the text report has the validation lines too
    assert cli.main(["calibrate", str(a), "--output-toml", str(out), "--no-progress", "--validate", str(b),
                     "--gauge", "auto"]) == 0
    text = capsys.readouterr().out
    assert f"validation on {b}" in text and "calibrated rms translation" in text


def test_calibrate_bench_option_errors(files, tmp_path):
    _d, a, _ = files
    from smarpod_pin.sensors import SensorModelError

    with pytest.raises(SensorModelError, match="unknown sensor term 'poly'"):
        _run(["calibrate", str(a), "--output-toml", str(tmp_path / "x.toml"), "--sensor-model", "poly"])
    with pytest.raises(InvalidInputError, match="--loss-scale-sigma"):
        _run(["calibrate", str(a), "--output-toml", str(tmp_path / "x.toml"), "--loss", "huber",
              "--loss-scale-sigma", "0"])
    with pytest.raises(InvalidInputError, match="--outlier-alpha"):
        _run(["calibrate", str(a), "--output-toml", str(tmp_path / "x.toml"), "--outlier-alpha", "1.5"])
    assert not (tmp_path / "x.toml").exists()
