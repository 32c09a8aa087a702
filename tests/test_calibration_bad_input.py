"""Bad input to the calibration API: every public function, class and method answers with a typed error
(a ``SmarPodError`` subclass) that names the argument, as the kinematics do.

``CALLS`` lists, for every public name of ``smarpod_pin.calibration`` (its ``__all__``), of the
``synthetic`` module and of their public methods, the callable and a valid value of **every**
argument (checked against the signature). Three tests use it:

- each argument in turn gets a value wrong for every argument (an ``object()``): the error must be
  a ``SmarPodError`` and name that argument (its ``name`` attribute, or its message);
- a property test (hypothesis) draws any argument and a generated bad value (``None``, bools,
  complex, strings, NaN, infinities, huge integers, ragged lists, wrong shapes...): only
  ``SmarPodError`` subclasses may come out (a value that happens to be valid is accepted);
- the cases found by hand, each with the error it must give.

The records the library builds and returns (results, reports) are listed in ``RECORDS``: no
function of the package takes one from a user but through the methods tested here.
"""

from __future__ import annotations

import inspect
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_bad_input import BAD_VALUES as KINEMATICS_BAD_VALUES

import smarpod_pin.calibration as cal
from smarpod_pin import (
    ArgumentTypeError,
    CalibrationWarning,
    Geometry,
    NonFiniteInputError,
    OutOfRangeError,
    SmarPod,
    SmarPodError,
    UnknownOptionError,
)
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.parameters import Nuisance, NuisanceItem, Placement

#: Public names of smarpod_pin.calibration that are records the library builds (results, reports).
RECORDS = {
    "CalibrationResult", "CandidateSet", "Combination", "Design", "Identifiability", "MeasurementCount",
    "Outlier", "PredictionErrors", "ResidualReport", "ResidualScale", "RobustValidation", "SensorCandidate",
    "SensorSelection", "Validation", "ValidationBlock",
}


@pytest.fixture(scope="module")
def calls(tmp_path_factory) -> dict:
    """Per public callable: the callable and valid values of every argument."""
    nominal = SmarPod.nominal()
    g = Geometry.nominal()
    true = SmarPod(syn.perturbed_geometry(g, seed=1))
    P = syn.random_poses(true, 20, seed=2)
    poses = syn.simulate_poses(true, P, seed=3)
    disp = syn.simulate_joint_displacements(true, *syn.interferometer_rows(P[:4]), seed=4)
    tgt, base_pt = np.tile([0.0, 0.0, 5e-3], (5, 1)), np.zeros((5, 3))
    dist = syn.simulate_distances(true, P[:5], tgt, base_pt, seed=5)
    mset = cal.MeasurementSet(poses=poses)
    params = cal.ParameterSet.make(g)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        res = cal.identify(mset, progress=False)
    prob = cal.Problem(mset, params)
    J = prob.evaluate(params.values())[1]
    cands = cal.pose_candidates(params, P, robot=nominal)
    design = cal.d_optimal(cands, 10, progress=False)
    C = design.covariance()
    metric = cal.parameter_std(design)
    out = tmp_path_factory.mktemp("calibration_bad_input")
    saved = cal.save_measurements(out / "m.json", mset)
    item = NuisanceItem("point", "T1", (0.0, 0.0, 5e-3))
    nuis = Nuisance((item,))
    theta = params.values()
    return {
        # identification
        "identify": (cal.identify, {
            "measurements": mset, "base": g, "estimate": ("*",), "fix": (), "parameters": None, "rtol": 1e-8,
            "tol": 1e-3, "max_iter": 50, "progress": False, "name": "x", "urdf": None,
            "analyse_at": "nominal",
            "auto_fix": True, "blas_threads": 1, "sensor_model": None, "sensor_selection": "bic",
            "loss": "none", "loss_scale": None, "outlier_alpha": 0.01, "gauge": "auto", "cv_folds": 5,
            "seed": 0, "robust_scale": "mad"}),
        "CalibrationResult.save": (res.save, {"path": out / "c.toml"}),
        "CalibrationResult.validate": (res.validate, {"measurements": mset, "robust": False,
                                                      "outlier_alpha": None}),
        "CalibrationResult.value": (res.value, {"name": res.estimated.names[0]}),
        "Problem": (cal.Problem, {"measurements": mset, "parameters": params, "urdf": None,
                                  "kinematics": prob.kinematics}),
        "Problem.evaluate": (prob.evaluate, {"theta": theta, "params": None, "jacobian": False}),
        "Problem.state": (prob.state, {"theta": theta, "params": None}),
        "Problem.nominal_parameters": (prob.nominal_parameters, {"params": None}),
        "Problem.identifiability": (prob.identifiability, {"rtol": 1e-8, "at": "nominal", "params": None}),
        "Problem.nuisance_at": (prob.nuisance_at, {"theta": theta, "params": None}),
        "Problem.use_rows": (prob.use_rows, {"masks": None}),
        "gauge_holds": (cal.gauge_holds, {"measurements": mset, "geometry": g, "axes": nominal.maps.axes}),
        "analyse": (cal.analyse, {"jacobian": J, "params": params, "rtol": 1e-8}),
        # design
        "pose_candidates": (cal.pose_candidates, {"params": params, "poses": P[:3], "sigma_translation": 1e-6,
                                                  "sigma_rotation": 2e-5, "sigma_actuator": 1e-9,
                                                  "robot": nominal}),
        "interferometer_candidates": (cal.interferometer_candidates, {
            "params": params, "poses": P[:3], "sigma": 1e-7, "joints": ((0, 0),), "reference": None,
            "robot": nominal}),
        "distance_candidates": (cal.distance_candidates, {
            "params": params, "poses": P[:3], "target": [0.0, 0.0, 5e-3], "base_point": [0.0, 0.0, 0.0],
            "sigma": 1e-6, "sigma_actuator": 1e-9, "robot": nominal}),
        "d_optimal": (cal.d_optimal, {"candidates": cands, "n": 5, "rtol": 1e-8, "distinct": True,
                                      "progress": False, "identifiable": None}),
        "Design.poses": (design.poses, {"n": None}),
        "Design.information": (design.information, {"n": None}),
        "Design.covariance": (design.covariance, {"n": None}),
        "PositionStd": (cal.PositionStd, {"design": design, "poses": P[:4]}),
        "PositionStd.covariances": (cal.PositionStd(design, P[:4]).covariances, {"cov": C}),
        "PositionStd.__call__": (cal.PositionStd(design, P[:4]), {"cov": C}),
        "PositionStd.rotation": (cal.PositionStd(design, P[:4]).rotation, {"cov": C}),
        "parameter_std": (cal.parameter_std, {"design": design}),
        "parameter_std(design)": (metric, {"cov": C}),
        "measurements_needed": (cal.measurements_needed, {"design": design, "target": 1e-6,
                                                          "metric": metric}),
        # measurements
        "PoseMeasurements": (cal.PoseMeasurements, {
            "q_active": poses.q_active, "poses": poses.poses, "sigma_translation": 1e-6,
            "sigma_rotation": 2e-5,
            "sigma_actuator": 1e-9, "convention": "thesis", "frame": "robot"}),
        "PoseMeasurements.take": (poses.take, {"idx": [0, 1]}),
        "JointDisplacementMeasurements": (cal.JointDisplacementMeasurements, {
            "pose_from": disp.pose_from, "pose_to": disp.pose_to, "leg": disp.leg, "joint": disp.joint,
            "displacement": disp.displacement, "sigma": 1e-7, "convention": "thesis", "run": None,
            "estimate_cosine_error": False}),
        "JointDisplacementMeasurements.take": (disp.take, {"idx": [0, 1]}),
        "DistanceMeasurements": (cal.DistanceMeasurements, {
            "point_a": dist.point_a, "q_active_a": dist.q_active_a, "point_b": dist.point_b,
            "q_active_b": dist.q_active_b, "b_on_platform": dist.b_on_platform, "distance": dist.distance,
            "sigma": 1e-6, "sigma_actuator": 1e-9, "target_a": None, "target_b": None,
            "estimate_targets": False}),
        "DistanceMeasurements.take": (dist.take, {"idx": [0, 1]}),
        "MeasurementSet": (cal.MeasurementSet, {"poses": poses, "joint_displacements": disp,
                                                "distances": dist, "source": ""}),
        "MeasurementSet.merged": (mset.merged, {"other": cal.MeasurementSet(joint_displacements=disp)}),
        "load_measurements": (cal.load_measurements, {"path": saved, "leg_names": ("A", "B", "C")}),
        "save_measurements": (cal.save_measurements, {"path": out / "s.json", "mset": mset,
                                                      "leg_names": ("A", "B", "C")}),
        # parameters
        "all_names": (cal.all_names, {"leg_names": ("A", "B", "C")}),
        "ParameterSet": (cal.ParameterSet, {"base": g, "names": params.names, "index": params.index,
                                            "units": params.units, "typical": params.typical,
                                            "sensors": params.sensors, "nuisance": params.nuisance}),
        "ParameterSet.make": (cal.ParameterSet.make, {"base": g, "estimate": ("*",), "fix": (),
                                                      "typical": None,
                                                      "sensors": None, "nuisance": None}),
        "ParameterSet.from_names": (cal.ParameterSet.from_names, {"base": g, "names": ("A.scale.radial",),
                                                                  "typical": None, "sensors": None,
                                                                  "nuisance": None}),
        "ParameterSet.subset": (params.subset, {"names": ("A.scale.radial",)}),
        "ParameterSet.with_base": (params.with_base, {"base": g, "sensors": None}),
        "ParameterSet.base_full_vector": (params.base_full_vector, {"geometry": None}),
        "ParameterSet.values": (params.values, {"geometry": None}),
        "ParameterSet.full_vector": (params.full_vector, {"theta": theta}),
        "ParameterSet.geometry": (params.geometry, {"theta": theta, "name": "x"}),
        "ParameterSet.geometry_of_full": (params.geometry_of_full, {"full": params.full_vector(theta),
                                                                    "name": "x"}),
        "ParameterSet.corrections": (params.corrections, {"theta": theta}),
        "ParameterSet.nuisance_at": (params.nuisance_at, {"theta": theta}),
        "Placement": (Placement, {"rotation": tuple(np.eye(3).ravel()), "translation": (0.0, 0.0, 0.0)}),
        "Placement.of": (Placement.of, {"R": np.eye(3), "t": np.zeros(3)}),
        "Placement.corrected": (Placement().corrected, {"c": np.zeros(6)}),
        "NuisanceItem": (NuisanceItem, {"kind": "point", "label": "T1", "reference": (0.0, 0.0, 5e-3)}),
        "NuisanceItem.corrected": (item.corrected, {"c": np.zeros(3)}),
        "Nuisance": (Nuisance, {"items": (item,)}),
        "Nuisance.get": (nuis.get, {"kind": "point", "label": "T1"}),
        "Nuisance.with_items": (nuis.with_items, {"items": (item,)}),
        "Nuisance.corrected": (nuis.corrected, {"c": np.zeros(3)}),
        # validation
        "Validation.__getitem__": (res.validate(mset).__getitem__, {"kind": "poses"}),
        "pose_prediction_errors": (cal.pose_prediction_errors, {"robot": true, "meas": poses}),
        "displacement_prediction_errors": (cal.displacement_prediction_errors, {"robot": true, "meas": disp}),
        # synthetic campaigns
        "synthetic.perturbed_geometry": (syn.perturbed_geometry, {
            "base": g, "seed": 0, "offset": 5e-5, "tilt": 2e-3, "scale": 1e-2, "point": 5e-5, "name": "p"}),
        "synthetic.with_sensor_errors": (syn.with_sensor_errors, {
            "geometry": g, "spec": "poly:2", "amplitude": (1e-6, 3e-6), "seed": 0, "length": 6e-3}),
        "synthetic.true_joints": (syn.true_joints, {"robot": true, "poses": P[:2], "convention": "thesis"}),
        "synthetic.readings": (syn.readings, {"robot": true, "q": syn.true_joints(true, P[:2])}),
        "synthetic.random_poses": (syn.random_poses, {"robot": true, "n": 2, "seed": 0,
                                                      "half_ranges": syn.DEFAULT_HALF_RANGES,
                                                      "convention": "thesis"}),
        "synthetic.simulate_poses": (syn.simulate_poses, {
            "robot": true, "poses": P[:2], "sigma_translation": 1e-6, "sigma_rotation": 2e-5,
            "sigma_actuator": 1e-9, "seed": 0, "convention": "thesis", "noise": True, "instrument": None,
            "target": None}),
        "synthetic.interferometer_rows": (syn.interferometer_rows, {"poses": P[:2], "joints": ((0, 0),),
                                                                    "reference": None}),
        "synthetic.simulate_joint_displacements": (syn.simulate_joint_displacements, {
            "robot": true, "pose_from": disp.pose_from[:2], "pose_to": disp.pose_to[:2], "leg": disp.leg[:2],
            "joint": disp.joint[:2], "sigma": 1e-7, "seed": 0, "convention": "thesis", "noise": True,
            "cosine_error": None}),
        "synthetic.simulate_distances": (syn.simulate_distances, {
            "robot": true, "poses_a": P[:2], "points_a": tgt[:2], "points_b": base_pt[:2], "poses_b": None,
            "sigma": 1e-6, "sigma_actuator": 1e-9, "seed": 0, "convention": "thesis", "noise": True}),
        "synthetic.with_outliers": (syn.with_outliers, {"meas": poses, "fraction": 0.1, "size": 5e-5,
                                                        "seed": 0}),
    }


def test_every_public_name_and_every_argument_is_listed(calls):
    covered = {k.split(".")[0].split("(")[0] for k in calls}
    missing = set(cal.__all__) - covered - RECORDS
    assert not missing, sorted(missing)
    public_syn = {n for n, f in vars(syn).items() if inspect.isfunction(f) and not n.startswith("_")
                  and f.__module__ == syn.__name__}
    no_args = {"synthetic.thesis_protocol_rows"}
    assert {f"synthetic.{n}" for n in public_syn} - set(calls) == no_args
    for name, (fn, kwargs) in calls.items():
        params = [p for p in inspect.signature(fn).parameters.values() if p.kind is not p.VAR_KEYWORD]
        assert set(kwargs) == {p.name for p in params}, name
        fn(**kwargs)  # the valid call works


def _cases(calls):
    return [(name, arg) for name, (_, kwargs) in calls.items() for arg in kwargs]


def test_a_wrong_value_is_refused_naming_its_argument(calls):
    bad = object()  # wrong for every argument
    misses = []
    for name, arg in _cases(calls):
        fn, kwargs = calls[name]
        try:
            fn(**{**kwargs, arg: bad})
        except SmarPodError as exc:
            named = str(getattr(exc, "name", str(exc))).split("[")[0].split(" ")[0]  # the attribute, or the
            if named != arg:  # message's first word (e.g. "leg must be 3 integers")
                misses.append(f"{name}({arg}=object()): {type(exc).__name__} does not name it: {exc}")
        except Exception as exc:
            misses.append(f"{name}({arg}=object()) raised {type(exc).__name__}: {exc}")
        else:
            misses.append(f"{name}({arg}=object()) was accepted")
    assert not misses, "\n".join(misses)


#: Values wrong for nearly every argument (a few may be valid for some: then accepted): the kinematics'
#: bad-input test's, and a path where an object goes, a tuple of strings, booleans, a 4x4 placement.
BAD_VALUES = st.one_of(KINEMATICS_BAD_VALUES, st.sampled_from(["x.json", ("x",), [True, False], np.eye(4)]))


@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_only_typed_errors_come_out(calls, data, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a generated file name that is valid is written here
    name = data.draw(st.sampled_from(sorted(calls)), label="function")
    fn, kwargs = calls[name]
    arg = data.draw(st.sampled_from(sorted(kwargs)), label="argument")
    bad = data.draw(BAD_VALUES, label="value")
    # ... and never outside it (an absolute path, the home folder, a parent)
    assume(not (arg == "path" and isinstance(bad, str) and (bad[:1] in ("/", "~", "\\") or ".." in bad)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CalibrationWarning)
            fn(**{**kwargs, arg: bad})
    except SmarPodError:
        pass
    except Exception as exc:  # anything else is a defect: a traceback a user cannot act on
        pytest.fail(f"{name}({arg}={bad!r}) raised {type(exc).__name__}: {exc}")


def test_the_cases_found_give_their_typed_errors(calls):
    identify, kw = calls["identify"]
    cases = [
        (dict(measurements="x.json"), ArgumentTypeError, "load_measurements"),  # was AttributeError
        (dict(auto_fix="no"), ArgumentTypeError, "auto_fix"),  # acted as True
        (dict(progress=1), ArgumentTypeError, "progress"),
        (dict(rtol=-1), OutOfRangeError, "rtol"),  # accepted
        (dict(tol=math.inf), NonFiniteInputError, "tol"),  # accepted
        (dict(tol=math.nan), NonFiniteInputError, "tol"),  # failed later with "tolerance nan"
        (dict(seed="x"), ArgumentTypeError, "seed"),  # accepted
        (dict(name=123), ArgumentTypeError, "name"),  # save() raised AttributeError
        (dict(estimate="A.*"), ArgumentTypeError, "estimate"),  # iterated letter by letter: '*' chose all
        (dict(max_iter=0), OutOfRangeError, "max_iter"),
        (dict(robust_scale="sigma"), UnknownOptionError, "robust_scale"),
    ]
    for change, error, named in cases:
        with pytest.raises(error) as exc:
            identify(**{**kw, **change})
        assert named in str(exc.value), change
    poses = calls["PoseMeasurements.take"][0].__self__
    assert len(poses.take([])) == 0  # was IndexError: no rows, an empty block
    with pytest.raises(OutOfRangeError, match=r"idx\[1\] must be in \[-20, 20\)"):
        poses.take([0, 20])
    with pytest.raises(ArgumentTypeError, match="poses must be a PoseMeasurements"):
        cal.MeasurementSet(poses="x")  # was accepted
    with pytest.raises(ArgumentTypeError, match="name must be a string"):
        calls["ParameterSet.geometry"][0](calls["ParameterSet.full_vector"][1]["theta"], name=123)
    from smarpod_pin.exceptions import PlacementError

    with pytest.raises(PlacementError, match="not a rotation"):
        Placement.of(2 * np.eye(3), np.zeros(3))
    with pytest.raises(PlacementError, match="reflection"):
        Placement.of(-np.eye(3), np.zeros(3))


def test_calibrate_cli_refuses_bad_numbers_in_one_line(calls, tmp_path, capsys):
    from smarpod_pin import cli

    path = str(calls["load_measurements"][1]["path"])
    base = ["calibrate", path, "--output-toml", str(tmp_path / "c.toml"), "--no-progress"]
    for flag, value in [("--step-tol-sigma", "inf"), ("--step-tol-sigma", "nan"), ("--step-tol-sigma", "-1"),
                        ("--rank-rtol", "nan"), ("--rank-rtol", "1"), ("--loss-scale-sigma", "inf"),
                        ("--outlier-alpha", "0"), ("--max-iter", "0"), ("--cv-folds", "1"),
                        ("--robust-scale", "sigma")]:
        try:
            code = cli.main([*base, flag, value])
        except SystemExit as exc:  # argparse's own refusals (a choice): the same exit status and one line
            code = exc.code
        assert code == 2, (flag, value)
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and flag in err, (flag, value, err)
        assert not (tmp_path / "c.toml").exists()
