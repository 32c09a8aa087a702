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
