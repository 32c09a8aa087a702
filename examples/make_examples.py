"""Regenerate the example files of this folder from a simulated robot (seeded: same files each run).

Run from the repository root: ``python examples/make_examples.py [FOLDER]`` (default: this folder;
``tests/test_examples.py`` regenerates them elsewhere and compares).

- ``pose_measurements.json``: 40 platform poses measured by vision (1 um, 20 urad) with the
  actuator readings (1 nm), on a simulated robot whose geometry is off by what a real one
  could be (zero offsets and platform points ~50 um, axis tilts ~2 mrad, actuator scales ~1 %);
- ``interferometer.json``: the same robot's radial and tangential stages of legs A and B and the
  radial stage of leg C (the thesis' q1, q2, q4, q5, q7) measured by a laser interferometer
  (0.1 um) from home to 12 poses;
- ``calibrated_geometry.toml``: the calibration of both files, as the command line makes it::

      smarpod-pin calibrate examples/pose_measurements.json examples/interferometer.json \\
          --output-toml examples/calibrated_geometry.toml --name "simulated bench robot, calibrated" \\
          --no-progress

The simulated robot is ``smarpod_pin.calibration.synthetic.perturbed_geometry`` of the nominal
geometry with seed 1; the data are :func:`~smarpod_pin.calibration.synthetic.simulate_poses`
and :func:`~smarpod_pin.calibration.synthetic.simulate_joint_displacements` of it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.cli import main

HERE = Path(__file__).resolve().parent


def make(folder: Path) -> int:
    """Write the three files into ``folder``; the exit status of the calibration (0)."""
    folder = Path(folder)
    nominal = SmarPod.nominal()
    true = SmarPod(syn.perturbed_geometry(Geometry.nominal(), seed=1, name="simulated bench robot"))
    poses = syn.simulate_poses(true, syn.random_poses(nominal, 40, seed=2), 1e-6, 20e-6, 1e-9, seed=3)
    save_measurements(folder / "pose_measurements.json", MeasurementSet(poses=poses))
    rows = syn.interferometer_rows(syn.random_poses(nominal, 12, seed=4))
    steps = syn.simulate_joint_displacements(true, *rows, sigma=0.1e-6, seed=5)
    save_measurements(folder / "interferometer.json", MeasurementSet(joint_displacements=steps))
    return main([
        "calibrate", str(folder / "pose_measurements.json"), str(folder / "interferometer.json"),
        "--output-toml", str(folder / "calibrated_geometry.toml"),
        "--name", "simulated bench robot, calibrated", "--no-progress",
    ])


if __name__ == "__main__":
    raise SystemExit(make(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE))
