"""Magnitudes: every length and angle is checked for a physically meaningful size first.

A property test (hypothesis) calls the public entry points with valid arguments, one numeric
argument made huge (one entry or all of it: 1e155, whose square overflows, 1e300, just
beyond :data:`~smarpod_pin.bounds.MAX_LENGTH` or :data:`~smarpod_pin.bounds.MAX_ANGLE`) or tiny
(1e-300, subnormals). Whatever it does:

- only :class:`~smarpod_pin.exceptions.SmarPodError` subclasses come out (no ``LinAlgError``,
  ``OverflowError``, ``ZeroDivisionError``), with warnings turned into errors (no numpy
  ``RuntimeWarning`` of an overflow), and nothing is printed on stderr (LAPACK's
  ``On entry to DGEBAL parameter number 3 had an illegal value``);
- a length or an angle beyond its bound is refused, with
  :class:`~smarpod_pin.exceptions.OutOfRangeError` naming the value and the unit (never a
  ``feasible=True`` answer 1e284 m away, never a tilt "about axis [0, 0, 0]").

The cases the issue found are asserted one by one below.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smarpod_pin import OutOfRangeError, Pose, SmarPod, SmarPodError
from smarpod_pin.bounds import MAX_ANGLE, MAX_LENGTH
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.scene import Box, Cone, Cylinder, Scene, Sphere

HUGE = (1e155, -1e155, 1e300, -1e300, MAX_LENGTH * (1 + 1e-15) + 1e-9, 4 * MAX_ANGLE, 1e20)
TINY = (1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-155)


@pytest.fixture(scope="module")
def entries(robot: SmarPod) -> dict:
    """Per entry point: (callable, valid keyword arguments, the arguments that are lengths or angles)."""
    r = robot
    P = Pose.from_mm_deg(x=0.5, z=-1.0, rx=2.0, rz=5.0)
    q = r.igm(P)
    poses = np.array([P.as_array(), Pose.from_mm_deg(y=0.3).as_array()])
    piv = np.array([0.0, 0.001, 0.02])
    q_pin = r.configuration(P)
    scene = Scene().add_obstacle("pole", Cylinder(5e-3, 5e-3), pin.SE3(np.eye(3), np.array([0, 0, 0.05])))
    rs = r.with_scene(scene)
    pv = r.preview(P)
    e = {
        "Pose": (Pose, {"x": 1e-3, "y": 0.0, "z": -1e-3, "rx": 0.01, "ry": 0.0, "rz": 0.02, "pivot": piv},
                 ("x", "y", "z", "rx", "ry", "rz", "pivot")),
        "Pose.from_mm_deg": (Pose.from_mm_deg, {"x": 0.1, "z": -1.0, "rz": 2.0, "pivot_mm": [0.0, 1.0, 20.0]},
                             ("x", "z", "rz", "pivot_mm")),
        "Pose.from_array": (Pose.from_array, {"values": P.as_array()}, ("values",)),
        "pose_from_se3": (r.pose_from_se3, {"placement": r.pose_to_se3(P), "pivot": piv}, ("pivot",)),
        "rigid_motions": (r.rigid_motions, {"poses": poses, "pivot": piv}, ("poses", "pivot")),
        "igm_batch": (r.igm_batch, {"poses": poses, "pivot": piv}, ("poses", "pivot")),
        "igm_projection": (r.igm_projection, {"pose": P, "q0": q_pin}, ()),
        "configuration_from": (r.configuration_from, {"q": q, "placement": r.pose_to_se3(P)}, ("q",)),
        "joints_of": (r.joints_of, {"q_pin": q_pin}, ("q_pin",)),
        "platform_placement": (r.platform_placement, {"q_pin": q_pin}, ("q_pin",)),
        "closure_residual": (r.closure_residual, {"q_pin": q_pin}, ("q_pin",)),
        "check_limits": (r.check_limits, {"q": q}, ("q",)),
        "dgm": (r.dgm, {"q_active": q[:, :2], "guess": q, "check_travel": False}, ("q_active", "guess")),
        "dgm no guess": (r.dgm, {"q_active": q[:, :2], "check_travel": False}, ("q_active",)),
        "dgm_projection": (r.dgm_projection, {"q_active": q[:, :2], "check_travel": False}, ("q_active",)),
        "dgm_all": (r.dgm_all, {"q_active": q[:, :2], "check_travel": False}, ("q_active",)),
        "dgm_batch": (r.dgm_batch, {"Q": np.stack([q[:, :2]] * 2), "check_travel": False}, ("Q",)),
        "jacobian_batch": (r.jacobian_batch, {"poses": poses, "pivot": piv}, ("poses", "pivot")),
        "direct_jacobian_batch": (r.direct_jacobian_batch, {"poses": poses}, ("poses",)),
        "singularity_measures": (r.singularity_measures, {"poses": poses, "length": 0.02},
                                 ("poses", "length")),
        "classify_singularity": (r.classify_singularity, {"pose": P, "length": 0.02}, ("length",)),
        "error_sources": (r.error_sources, {"encoder_accuracy": 1e-6}, ("encoder_accuracy",)),
        "accuracy_map": (r.accuracy_map, {"poses": poses, "encoder_accuracy": 1e-6},
                         ("poses", "encoder_accuracy")),
        "velocity_limits": (r.velocity_limits, {"pose": P, "vmax": 1e-3}, ()),
        "velocity_limits_batch": (r.velocity_limits_batch, {"poses": poses, "vmax": 1e-3}, ("poses",)),
        "max_speeds": (r.max_speeds, {"pose": P, "directions": np.eye(6), "vmax": 1e-3}, ()),
        "constant_orientation_workspace": (
            r.constant_orientation_workspace,
            {"rx": 0.0, "ry": 0.01, "rz": 0.1, "pivot": piv, "box": [[-1e-2, 1e-2]] * 3},
            ("rx", "ry", "rz", "pivot", "box")),
        "reachable": (r.reachable, {"pose": P, "min_clearance": 1e-4}, ("min_clearance",)),
        "reachable_batch": (rs.reachable_batch, {"poses": poses, "pivot": piv, "min_clearance": 1e-4},
                            ("poses", "pivot", "min_clearance")),
        "clearance_batch": (rs.clearance_batch, {"poses": poses, "pivot": piv}, ("poses", "pivot")),
        "orientation_workspace": (r.orientation_workspace, {"position": [0.0, 0.0, -1e-3], "n": 8,
                                                            "progress": False}, ("position",)),
        "check_path": (rs.check_path, {"start": Pose(), "end": P, "min_clearance": 1e-4, "tolerance": 1e-5},
                       ("min_clearance", "tolerance")),
        "tilt_range": (r.tilt_range, {"axis": [1.0, 0.0, 0.0], "pivot": piv, "tolerance": 1e-3,
                                      "max_angle": 0.3, "collisions": "none"},
                       ("pivot", "tolerance", "max_angle")),
        "tilt_map": (r.tilt_map, {"pivot": piv, "azimuths": [0.0, 1.0], "tolerance": 1e-3, "max_angle": 0.2,
                                  "collisions": "none"}, ("pivot", "azimuths", "max_angle")),
        "preview target": (r.preview, {"target": q}, ("target",)),
        "preview_trajectory": (r.preview_trajectory, {"trajectory": poses, "pivot": piv},
                               ("trajectory", "pivot")),
        "Preview.add_path": (pv.add_path, {"points": [[0, 0, 0.01], [0, 0.01, 0.02]]}, ("points",)),
        "Preview.add_points": (pv.add_points, {"points": [[0, 0, 0.01], [0, 0.01, 0.02]]}, ("points",)),
        "Preview.look_at": (pv.look_at, {"target": [0, 0, 0.01], "position": [0.1, 0.1, 0.1]},
                            ("target", "position")),
        "simulate_poses": (lambda **kw: syn.simulate_poses(r, **kw, seed=1), {"poses": poses}, ("poses",)),
        "simulate_distances": (lambda **kw: syn.simulate_distances(r, **kw, seed=1),
                               {"poses_a": poses, "points_a": [[0, 0, 0.005]] * 2,
                                "points_b": [[0, 0, 0]] * 2}, ("poses_a", "points_a", "points_b")),
        "interferometer_rows": (syn.interferometer_rows, {"poses": poses, "reference": np.zeros(6)},
                                ("poses", "reference")),
        "Box": (Box, {"size": [0.01, 0.02, 0.03]}, ("size",)),
        "Cylinder": (Cylinder, {"radius": 0.01, "length": 0.02}, ("radius", "length")),
        "Cone": (Cone, {"radius": 0.01, "length": 0.02}, ("radius", "length")),
        "Sphere": (Sphere, {"radius": 0.01}, ("radius",)),
    }
    return e


def _mutate(value, extreme: float, everywhere: bool, k: int):
    """``value`` with one entry (the ``k``-th, modulo its size) or every entry set to ``extreme``."""
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, float)):
        return extreme
    arr = np.array(value, dtype=float)
    if everywhere:
        return np.full_like(arr, extreme)
    flat = arr.ravel()
    flat[k % flat.size] = extreme
    return flat.reshape(arr.shape)


@settings(max_examples=800, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_huge_and_tiny_values_give_typed_errors_and_print_nothing(entries, data, capfd):
    name = data.draw(st.sampled_from(sorted(entries)), label="entry")
    fn, kwargs, kinds = entries[name]
    skip = (bool, str, Pose, pin.SE3)
    numeric = [a for a, v in kwargs.items() if v is not None and not isinstance(v, skip)]
    arg = data.draw(st.sampled_from(sorted(numeric)), label="argument")
    huge = data.draw(st.booleans(), label="huge")
    extreme = data.draw(st.sampled_from(HUGE if huge else TINY), label="value")
    everywhere = data.draw(st.booleans(), label="every entry")
    k = data.draw(st.integers(0, 60), label="entry index")
    args = {**kwargs, arg: _mutate(kwargs[arg], extreme, everywhere, k)}
    refused = None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning is a defect too
        try:
            fn(**args)
        except SmarPodError as exc:
            refused = exc
        except Exception as exc:
            pytest.fail(f"{name}({arg}={extreme!r}, every entry: {everywhere}) raised "
                        f"{type(exc).__name__}: {exc}")
    err = capfd.readouterr().err
    assert not err, f"{name}({arg}={extreme!r}) printed on stderr: {err!r}"
    bound = 1e5 if name == "Pose.from_mm_deg" else max(MAX_LENGTH, MAX_ANGLE)  # mm, deg there
    if huge and arg in kinds and abs(extreme) > bound:  # beyond either bound
        assert refused is not None, f"{name}({arg}={extreme!r}, every entry: {everywhere}) was accepted"


# -- the cases found, each with its error --------------------------------------------------------------
def test_tilt_axis_is_normalised_without_overflow(robot):
    tr = robot.tilt_range([1e200, 1e200, 1e200], None, collisions="none", max_angle=0.2, tolerance=1e-3)
    np.testing.assert_allclose(tr.axis, np.full(3, 1 / math.sqrt(3)), rtol=1e-15)
    tiny = robot.tilt_range([1e-300, 0.0, 0.0], None, collisions="none", max_angle=0.2, tolerance=1e-3)
    assert tiny.axis.tolist() == [1.0, 0.0, 0.0]
    with pytest.raises(OutOfRangeError, match="norm of axis"):
        robot.tilt_range([0.0, 0.0, 0.0], None)


def test_cli_tilt_axis_of_huge_components_is_the_diagonal():
    from smarpod_pin.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["tilt-range", "--axis", "1e200", "1e200", "1e200", "--no-collisions"])
    assert status == 0 and "about (0.5774, 0.5774, 0.5774)" in out.getvalue(), out.getvalue()


def test_far_pivots_are_refused(robot):
    with pytest.raises(OutOfRangeError) as info:
        Pose(pivot=(0, 1e300, 0))
    assert info.value.name == "pivot[1]" and info.value.value == 1e300 and "m" in info.value.valid
    with pytest.raises(OutOfRangeError):
        robot.dgm(robot.igm(Pose())[:, :2], pivot=(0, 1e300, 0))


@pytest.mark.parametrize("call", ["dgm", "dgm_all", "dgm_batch"])
def test_huge_actuator_values_are_refused_out_of_travel_unchecked(robot, call, capfd):
    q = np.full((3, 2), 1e300)
    fn = {"dgm": lambda: robot.dgm(q, check_travel=False),
          "dgm_all": lambda: robot.dgm_all(q, check_travel=False),
          "dgm_batch": lambda: robot.dgm_batch(q[None], check_travel=False)}[call]
    with pytest.raises(OutOfRangeError) as info:
        fn()
    assert info.value.value == 1e300 and f"{MAX_LENGTH:g}] m" in info.value.valid
    assert capfd.readouterr().err == ""


def test_bounds_are_the_documented_constants():
    from smarpod_pin import pose, scene

    assert scene.MAX_LENGTH == MAX_LENGTH and pose.MAX_ANGLE == MAX_ANGLE
    assert pose.MAX_TRANSLATION <= MAX_LENGTH


#: Each subcommand with its numeric flags (one value each; --q-mm, --axis, --pivot-mm take several).
CLI_FLAGS = {
    "igm": ["--x-mm", "--z-mm", "--rx-deg", "--pivot-mm"],
    "reachable": ["--y-mm", "--rz-deg", "--pivot-mm"],
    "dgm": ["--q-mm"],
    "path": ["--to-x-mm", "--to-rz-deg", "--pivot-mm", "--tolerance-um"],
    "tilt-range": ["--axis", "--pivot-mm"],
    "workspace": ["--rx-deg", "--rz-deg"],
}
NARGS = {"--q-mm": 6, "--axis": 3, "--pivot-mm": 3}


@settings(max_examples=60, deadline=None)
@given(command=st.sampled_from(sorted(CLI_FLAGS)), data=st.data(),
       value=st.sampled_from(["1e300", "-1e300", "1e155", "1e-300", "5e-324", "1e20", "-1e20"]))
def test_command_line_huge_and_tiny_values_exit_cleanly(command, data, value):
    """A huge value is refused (exit 2, one line); a tiny one answers (exit 0 or 1) or is refused."""
    from smarpod_pin.cli import main

    flag = data.draw(st.sampled_from(CLI_FLAGS[command]))
    n = NARGS.get(flag, 1)
    values = [value] + ["0"] * (n - 1) if flag != "--axis" else [value, "0", "0"]
    argv = [command, flag, *values]
    if command == "dgm":
        argv.append("--allow-out-of-travel")
    if command in ("path", "tilt-range"):
        argv.append("--no-collisions")
    if command == "tilt-range" and flag != "--axis":
        argv += ["--axis", "1", "0", "0"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("error")
        status = main(argv)
    text = err.getvalue()
    assert "Traceback" not in text and "RuntimeWarning" not in text, text
    if status == 2:
        assert text.count("\n") == 1 and text.startswith(f"smarpod-pin {command}: error: "), text
        assert "OverflowError" not in text and "LinAlgError" not in text, text
    big = abs(float(value)) > 1e5
    if big and flag != "--axis":
        assert status == 2, (argv, status, out.getvalue(), text)
    else:
        assert status in (0, 1, 2), (argv, status, text)
