"""The example files of ``examples/`` are valid for the package's readers and stay what their script makes.

- each measurement JSON loads, and ``smarpod-pin calibrate examples/<file>.json --output-toml ...``
  calibrates from it alone (exit 0) into a geometry that ``SmarPod.from_files`` reads;
- ``examples/calibrated_geometry.toml`` loads with ``SmarPod.from_files``, is the calibration of
  both files (the command ``examples/make_examples.py`` runs, to rounding), and predicts the
  measured poses better than the nominal geometry;
- ``examples/make_examples.py`` regenerates the measurement files (to rounding).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import load_module

from smarpod_pin import SmarPod
from smarpod_pin.calibration import load_measurements, pose_prediction_errors

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
MEASUREMENTS = {"pose_measurements.json": ("poses", 40), "interferometer.json": ("joint_displacements", 60)}


def smarpod_pin_command() -> list[str]:
    """The installed ``smarpod-pin`` script beside this interpreter, else ``python -m smarpod_pin``."""
    script = shutil.which("smarpod-pin", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "smarpod_pin"]


def calibrate(files: list[str], out: Path, *extra: str) -> subprocess.CompletedProcess:
    args = [*smarpod_pin_command(), "calibrate", *[str(EXAMPLES / f) for f in files],
            "--output-toml", str(out), "--no-progress", *extra]
    return subprocess.run(args, capture_output=True, text=True, timeout=300)


def deviations(robot: SmarPod) -> np.ndarray:
    return np.concatenate([d.as_vector() for d in robot.geometry.deviations])


@pytest.mark.parametrize("name", sorted(MEASUREMENTS))
def test_measurement_file_loads(name):
    kind, rows = MEASUREMENTS[name]
    data = load_measurements(EXAMPLES / name)
    assert [b.kind for b in data.blocks()] == [kind]
    assert len(data) == rows


@pytest.mark.parametrize("name", sorted(MEASUREMENTS))
def test_calibrate_command_on_each_example(name, tmp_path):
    out = tmp_path / "calibrated.toml"
    done = calibrate([name], out)
    assert done.returncode == 0, done.stderr
    assert "calibrated geometry written to" in done.stdout
    robot = SmarPod.from_files(out)
    assert np.abs(deviations(robot)).max() > 1e-6  # something was estimated
    assert not robot.geometry.deviations[0].is_zero


def test_calibrated_geometry_example_is_the_calibration_of_both_files(tmp_path):
    example = SmarPod.from_files(EXAMPLES / "calibrated_geometry.toml")
    out = tmp_path / "both.toml"
    done = calibrate(sorted(MEASUREMENTS, reverse=True), out, "--name", "simulated bench robot, calibrated")
    assert done.returncode == 0, done.stderr
    again = SmarPod.from_files(out)
    assert again.geometry.name == example.geometry.name == "simulated bench robot, calibrated"
    # the same fit to rounding: estimates agree far below their standard deviations (0.1 um, 10 urad)
    np.testing.assert_allclose(deviations(again), deviations(example), rtol=1e-6, atol=1e-12)
    for key, q in example.geometry.quantities.items():
        assert again.geometry.quantities[key] == q, key


def test_calibrated_geometry_example_predicts_the_measured_poses():
    data = load_measurements(EXAMPLES / "pose_measurements.json")
    nominal = pose_prediction_errors(SmarPod.nominal(), data.poses)
    calibrated = pose_prediction_errors(SmarPod.from_files(EXAMPLES / "calibrated_geometry.toml"), data.poses)
    assert calibrated.position_rms < nominal.position_rms / 20
    assert calibrated.position_rms < 3e-6  # the vision noise is 1 um per coordinate


def test_make_examples_regenerates_the_measurement_files(tmp_path):
    module = load_module("make_examples", EXAMPLES / "make_examples.py")
    assert module.make(tmp_path) == 0
    for name in MEASUREMENTS:
        new, old = load_measurements(tmp_path / name), load_measurements(EXAMPLES / name)
        for a, b in zip(new.blocks(), old.blocks()):
            for field in a.__dataclass_fields__:
                x, y = getattr(a, field), getattr(b, field)
                if isinstance(x, np.ndarray):
                    np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-18, err_msg=f"{name}: {field}")
                else:
                    assert x == y, (name, field)
    again = SmarPod.from_files(tmp_path / "calibrated_geometry.toml")
    np.testing.assert_allclose(deviations(again),
                               deviations(SmarPod.from_files(EXAMPLES / "calibrated_geometry.toml")),
                               rtol=1e-6, atol=1e-12)
