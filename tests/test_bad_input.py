"""Bad input: every public function answers with a typed error (a ``SmarPodError`` subclass).

A property-based test (hypothesis) calls every public method of ``SmarPod`` and the ``Pose``
constructors with valid arguments, one of which is replaced by a generated bad value
(``None``, bools, complex numbers, strings, bytes, NaN, infinities, huge integers, ragged
lists, wrong shapes, arbitrary objects, ...). Whatever it does, only ``SmarPodError``
subclasses may come out (a value that happens to be valid may also be accepted). The
cases the issue listed are asserted one by one below, with the error they must give.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smarpod_pin import (
    ArgumentTypeError,
    Geometry,
    InvalidInputError,
    NonFiniteInputError,
    OutOfRangeError,
    Pose,
    ShapeError,
    SmarPod,
    SmarPodError,
    resources,
)
from smarpod_pin.accuracy import ErrorSource
from smarpod_pin.calibration import load_measurements


@pytest.fixture(scope="module")
def calls(robot: SmarPod) -> dict:
    """Per public function: the callable and valid keyword arguments."""
    P = Pose.from_mm_deg(x=0.5, z=-1.0, rx=2.0, rz=5.0)
    q = robot.igm(P)
    poses = np.array([P.as_array(), Pose.from_mm_deg(y=0.3).as_array()])
    opts = {"convention": "thesis", "pivot": None, "pivot_mode": "relative"}
    r = robot
    geo = resources.nominal_geometry_path()
    data = tomllib.loads(geo.read_text(encoding="utf-8"))
    return {
        "SmarPod.from_files": (SmarPod.from_files, {"geometry_toml": geo, "urdf": None}),
        "Geometry.from_file": (Geometry.from_file, {"path": geo}),
        "Geometry.from_dict": (Geometry.from_dict, {"data": data, "path": "<dict>"}),
        "load_measurements": (load_measurements, {"path": geo, "leg_names": ("A", "B", "C")}),
        "Pose": (Pose, {"x": 0.0, "y": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0, "rz": 0.0, **opts}),
        "Pose.from_mm_deg": (Pose.from_mm_deg, {"x": 0.1, "z": -1.0, "rz": 2.0, "convention": "thesis",
                                                "pivot_mm": None, "pivot_mode": "relative"}),
        "Pose.from_array": (Pose.from_array, {"values": np.zeros(6)}),
        "pose_to_se3": (r.pose_to_se3, {"pose": P}),
        "pose_from_se3": (r.pose_from_se3, {"placement": r.home_placement, **opts}),
        "rotule_points": (r.rotule_points, {"pose": P}),
        "rigid_motions": (r.rigid_motions, {"poses": poses, **opts}),
        "igm": (r.igm, {"pose": P, "strict": False}),
        "igm_batch": (r.igm_batch, {"poses": poses, **opts}),
        "igm_projection": (r.igm_projection, {"pose": P, "q0": None, "tol": 1e-14}),
        "configuration": (r.configuration, {"pose": P}),
        "configuration_from": (r.configuration_from, {"q": q, "placement": r.pose_to_se3(P)}),
        "joints_of": (r.joints_of, {"q_pin": r.configuration(P)}),
        "platform_placement": (r.platform_placement, {"q_pin": r.configuration(P)}),
        "closure_residual": (r.closure_residual, {"q_pin": r.configuration(P)}),
        "check_limits": (r.check_limits, {"q": q, "pose": P, "strict": False}),
        "dgm": (r.dgm, {"q_active": q[:, :2], "guess": None, "select": None, **opts, "tol": 1e-15,
                        "check_travel": True}),
        "dgm_projection": (r.dgm_projection, {"q_active": q[:, :2], "guess": None, **opts, "tol": 1e-15,
                                              "max_iter": 50, "check_travel": True}),
        "dgm_all": (r.dgm_all, {"q_active": q[:, :2], **opts, "tol": 1e-15, "check_travel": True}),
        "dgm_batch": (r.dgm_batch, {"Q": q[None, :, :2], "guess": None, "warm_start": False, "select": None,
                                    **opts, "tol": 1e-15, "check_travel": True}),
        "twist_reference_point": (r.twist_reference_point, {"pose": P}),
        "velocity_kinematics": (r.velocity_kinematics, {"pose": P}),
        "velocity_kinematics_pinocchio": (r.velocity_kinematics_pinocchio, {"pose": P}),
        "jacobian": (r.jacobian, {"pose": P}),
        "jacobian_batch": (r.jacobian_batch, {"poses": poses, **opts}),
        "direct_jacobian": (r.direct_jacobian, {"pose": P}),
        "direct_jacobian_batch": (r.direct_jacobian_batch, {"poses": poses, **opts}),
        "passive_jacobian": (r.passive_jacobian, {"pose": P}),
        "singularity_measures": (r.singularity_measures, {"poses": poses, **opts, "length": None}),
        "classify_singularity": (r.classify_singularity, {"pose": P, "tol": 1e-9, "length": None}),
        "find_singularities": (r.find_singularities, {"convention": "thesis", "n_rays": 20, "s_max": 12.0,
                                                      "n_steps": 40, "xtol": 1e-6, "refine_rounds": 1,
                                                      "seed": 0, "check_travel": False, "progress": False}),
        "error_sources": (r.error_sources, {"encoder_accuracy": 1e-6}),
        "accuracy": (r.accuracy, {"pose": P, "encoder_accuracy": 1e-6, "sources": None}),
        "accuracy_map": (r.accuracy_map, {"poses": poses, "encoder_accuracy": 1e-6, "sources": None, **opts}),
        "velocity_limits": (r.velocity_limits, {"pose": P, "vmax": None}),
        "velocity_limits_batch": (r.velocity_limits_batch, {"poses": poses, "vmax": None, **opts}),
        "max_speeds": (r.max_speeds, {"pose": P, "directions": np.eye(6), "vmax": None}),
        "constant_orientation_workspace": (r.constant_orientation_workspace, {"rx": 0.0, "ry": 0.0, "rz": 0.1,
                                                                              **opts, "box": None}),
        "reachable": (r.reachable, {"pose": P, "collisions": "all"}),
        "reachable_batch": (r.reachable_batch, {"poses": poses, **opts, "collisions": "all"}),
        "orientation_workspace": (r.orientation_workspace, {
            "position": (0.0, 0.0, 0.0), "n": 16, "method": "random", "seed": 0, "progress": False,
        }),
        "preview": (r.preview, {"target": P, "opacity": 1.0, "collisions": False, "tol": 1e-6}),
        "preview_trajectory": (r.preview_trajectory, {"trajectory": poses, "fps": 30.0, "loop": True,
                                                      "trace": True, "opacity": 1.0, "collisions": False,
                                                      **opts, "tol": 1e-6}),
    }


#: Values that are wrong for nearly every argument (a few may be valid for some: then accepted).
BAD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.complex_numbers(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.binary(max_size=4),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([-(10**12), -1, 0, 10**12, 10**40]),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7),
    st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=4),  # ragged
    st.sampled_from([
        object(), {"x": 1}, {1, 2}, (0.0,) * 6, np.zeros(5), np.zeros((3, 2)) + 1j, np.full((3, 2), np.nan),
        np.ones((3, 3), dtype=bool), np.zeros((0, 6)), np.zeros((2, 0)), np.array(["a", "b"]),
        np.zeros(16), np.full(6, np.inf), [[0, 0], [0, 0], [0]], pin.SE3.Identity(), Pose(),
        ErrorSource("sensor", 1e-9), np.float64("nan"), np.int64(-5), math.pi, -1.0, 1e300,
    ]),
)


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_only_typed_errors_come_out(calls, data):
    name = data.draw(st.sampled_from(sorted(calls)), label="function")
    fn, kwargs = calls[name]
    arg = data.draw(st.sampled_from(sorted(kwargs)), label="argument")
    bad = data.draw(BAD_VALUES, label="value")
    args = {**kwargs, arg: bad}
    try:
        fn(**args)
    except SmarPodError:
        pass
    except Exception as exc:  # anything else is a defect: a traceback a user cannot act on
        pytest.fail(f"{name}({arg}={bad!r}) raised {type(exc).__name__}: {exc}")


# -- the cases found by hand, each with its error -----------------------------------------
def test_listed_cases_give_their_typed_errors(robot):
    P = Pose.from_mm_deg(z=-1.0)
    cases = [
        (lambda: Pose(x=True), ArgumentTypeError),
        (lambda: Pose(x="1"), ArgumentTypeError),
        (lambda: Pose(x=1 + 0j), ArgumentTypeError),
        (lambda: Pose.from_mm_deg(x=None), ArgumentTypeError),
        (lambda: robot.pose_to_se3((0,) * 6), ArgumentTypeError),
        (lambda: robot.igm_projection((0,) * 6), ArgumentTypeError),
        (lambda: robot.rotule_points((0,) * 6), ArgumentTypeError),
        (lambda: robot.check_limits(np.zeros((3, 3)), pose=(0,) * 6), ArgumentTypeError),
        (lambda: robot.dgm([[0, 0], [0, 0], [0]]), ShapeError),
        (lambda: robot.dgm_batch([[[0, 0], [0, 0], [0]]]), ShapeError),
        (lambda: robot.dgm(np.zeros((3, 2)) + 1e-4j), ArgumentTypeError),  # imaginary part not dropped
        (lambda: robot.dgm(np.zeros(6), tol="x"), ArgumentTypeError),
        (lambda: robot.dgm_projection(np.zeros(6), tol=1.0), OutOfRangeError),  # 1 m: returned home
        (lambda: robot.velocity_limits(P, vmax="fast"), ArgumentTypeError),
        (lambda: robot.find_singularities(seed="x"), ArgumentTypeError),
        (lambda: robot.find_singularities(s_max=math.inf), NonFiniteInputError),  # reported no singularity
        (lambda: robot.orientation_workspace(seed="x", progress=False), InvalidInputError),
        (lambda: robot.configuration_from(np.zeros((3, 3)), None), InvalidInputError),
        (lambda: robot.platform_placement(np.zeros(16)), OutOfRangeError),  # zero quaternion
        (lambda: robot.closure_residual(np.zeros(16)), OutOfRangeError),
        (lambda: robot.preview(P, opacity=True), ArgumentTypeError),
        (lambda: robot.igm(P, strict="yes"), ArgumentTypeError),
    ]
    for k, (call, error) in enumerate(cases):
        with pytest.raises(error):
            call()
        assert issubclass(error, SmarPodError), k


def test_errors_name_the_argument_the_value_and_what_was_expected(robot):
    with pytest.raises(OutOfRangeError) as exc:
        robot.dgm_projection(np.zeros(6), tol=1.0)
    assert exc.value.name == "tol" and exc.value.value == 1.0 and "m" in exc.value.valid
    with pytest.raises(ArgumentTypeError) as exc2:
        Pose(rx=None)
    assert exc2.value.name == "rx" and exc2.value.value is None and "[rad]" in str(exc2.value)
    with pytest.raises(ArgumentTypeError) as exc3:
        robot.dgm(np.zeros((3, 2)) + 1j)
    assert exc3.value.name == "q_active" and "complex" in str(exc3.value)
