"""The fit's robot without rebuilds: the evaluator's model copy against robots rebuilt from the geometry.

:class:`~smarpod_pin.calibration.kinematics.KinematicsEvaluator` writes the deviations into
a copy of one assembly's Pinocchio model with the same floats and the same operations as
:func:`~smarpod_pin.assembly.build_assembly`, so the criterion is equality bit for bit:
of the model (joints, placements, frames, inertias, geometries, closure anchors), of the
maps (hence well inside the 1e-15 m of rounding), of the DGM on it, and of a whole
identification against the old code path (a robot rebuilt at every evaluation). Against
the public DGM (``SmarPod.dgm_batch``, another solver) the bound follows from the Newton
tolerance (see :func:`test_forward_matches_the_public_dgm`).
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import CalibrationError, CalibrationWarning, Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, ParameterSet, Problem, identify
from smarpod_pin.calibration import kinematics as kin_mod
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.kinematics import Kinematics, KinematicsEvaluator
from smarpod_pin.calibration.models import ModelState, forward
from smarpod_pin.calibration.parameters import (
    PER_LEG,
    TYPICAL,
    all_units,
    deviation_vector,
    with_deviation_vector,
)
from smarpod_pin.dgm import DGMSolver
from smarpod_pin.leg_maps import LegAffineMaps

NOMINAL = Geometry.nominal()


def _random_theta(seed: int, scale: float = 1.0) -> np.ndarray:
    """Deviations drawn at ``scale`` times their typical magnitudes [m, rad, -]."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 1.0, 3 * PER_LEG) * np.array([TYPICAL[u] for u in all_units()]) * scale


def _thetas() -> dict[str, np.ndarray]:
    one_leg_nominal = _random_theta(3)
    one_leg_nominal[PER_LEG : 2 * PER_LEG] = 0.0
    tilt_only = np.zeros(3 * PER_LEG)
    tilt_only[3:9] = 1e-5  # below the series threshold of the sensitivity's sinc
    return {
        "perturbed": deviation_vector(syn.perturbed_geometry(NOMINAL, 7)),
        "random": _random_theta(1),
        "ten_typical": _random_theta(2, 10.0),
        "one_leg_nominal": one_leg_nominal,
        "tilt_only": tilt_only,
        "zero": np.zeros(3 * PER_LEG),
    }


@pytest.fixture(scope="module")
def evaluators():
    return {"nominal base": KinematicsEvaluator(NOMINAL),
            "perturbed base": KinematicsEvaluator(syn.perturbed_geometry(NOMINAL, 1))}


def _assert_same_maps(a: LegAffineMaps, b: LegAffineMaps) -> None:
    """Every field of the maps, bit for bit (so within the 1e-15 m of rounding)."""
    for f in dataclasses.fields(a):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


def _same_se3(a: pin.SE3, b: pin.SE3) -> bool:
    return np.array_equal(a.homogeneous, b.homogeneous)


def _assert_same_model(kin: Kinematics, robot: SmarPod) -> None:
    a, b = kin.assembly, robot.assembly
    ma, mb = a.model, b.model
    assert ma == mb  # Pinocchio's own comparison of every field
    for j in range(ma.njoints):
        assert ma.joints[j] == mb.joints[j], j  # kind, axis and indices
        assert _same_se3(ma.jointPlacements[j], mb.jointPlacements[j]), j
        assert np.array_equal(ma.inertias[j].toDynamicParameters(), mb.inertias[j].toDynamicParameters()), j
    for i in range(ma.nframes):
        assert _same_se3(ma.frames[i].placement, mb.frames[i].placement), ma.frames[i].name
    for ga, gb in ((a.collision_model, b.collision_model), (a.visual_model, b.visual_model)):
        assert [o.name for o in ga.geometryObjects] == [o.name for o in gb.geometryObjects]
        for oa, ob in zip(ga.geometryObjects, gb.geometryObjects):
            assert _same_se3(oa.placement, ob.placement), oa.name
    for ca, cb in zip(a.constraint_models, b.constraint_models):
        xa, xb = ca.extract(), cb.extract()
        assert (xa.name, xa.joint1_id, xa.joint2_id) == (xb.name, xb.joint1_id, xb.joint2_id)
        assert _same_se3(xa.joint1_placement, xb.joint1_placement)
        assert _same_se3(xa.joint2_placement, xb.joint2_placement)


@pytest.mark.parametrize("which", ["nominal base", "perturbed base"])
@pytest.mark.parametrize("name", list(_thetas()))
def test_the_model_copy_is_the_rebuilt_model(evaluators, which, name):
    ev = evaluators[which]
    theta = _thetas()[name]
    kin = ev.at(theta)
    robot = SmarPod(with_deviation_vector(ev.base, theta))
    _assert_same_model(kin, robot)
    _assert_same_maps(kin.maps, robot.maps)
    np.testing.assert_array_equal(kin.home_position, robot.home_position)
    assert pickle.dumps(kin.limits) == pickle.dumps(robot.limits)
    assert ev.template.model == SmarPod(ev.base).model  # the template is never written


def test_of_a_geometry_and_its_refusal(evaluators):
    ev = evaluators["nominal base"]
    g = syn.perturbed_geometry(NOMINAL, 9)
    kin = ev.of(g)
    assert kin.geometry is g
    _assert_same_maps(kin.maps, SmarPod(g).maps)
    other = dataclasses.replace(NOMINAL, quantities={**NOMINAL.quantities, "assembly.rotule_circumradius":
                                                     dataclasses.replace(
                                                         NOMINAL.quantities["assembly.rotule_circumradius"],
                                                         value=0.02)})
    with pytest.raises(CalibrationError, match="not the assembly"):
        ev.of(other)
    prob = Problem(MeasurementSet(poses=syn.simulate_poses(SmarPod(g), syn.random_poses(SmarPod(g), 5, 1))),
                   ParameterSet.make(NOMINAL))
    with pytest.raises(CalibrationError, match="not the problem's assembly"):
        prob.state(np.zeros(42), ParameterSet.make(other))


def _poses_and_readings(robot: SmarPod, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    P = syn.random_poses(robot, n, seed)
    return P, robot.igm_batch(P)


def test_forward_is_the_rebuilt_robots(evaluators):
    """The DGM on the model copy is the DGM on the rebuilt robot (the old path), bit for bit."""
    ev = evaluators["perturbed base"]
    for seed in (1, 2):
        theta = _random_theta(seed)
        robot = SmarPod(with_deviation_vector(ev.base, theta))
        _, Q = _poses_and_readings(robot, 40, seed)
        guess = Q[:, :, 2] + 1e-6
        new, old = forward(ev.at(theta), Q[:, :, :2], guess), forward(robot, Q[:, :, :2], guess)
        for f in ("R", "E", "p", "passive"):
            np.testing.assert_array_equal(getattr(new, f), getattr(old, f), err_msg=f)


def test_forward_matches_the_public_dgm(evaluators):
    """Against ``SmarPod(geometry).dgm_batch`` (another solver): both solve the closure to their residuals.

    Each solves the distance errors e(s) = 0 in the passive values s (Newton, stopped at
    |e_k| <= TOL = 1e-15 m, :data:`smarpod_pin.dgm.TOL`, or the rounding floor 8 eps d of the
    equations, d their length scale). Two solutions differ to first order by
    J^-1 (e_1 - e_2) (J = de/ds there), so |s_1 - s_2| <= |J^-1| (|e_1| + |e_2| + 2 * 8 eps d),
    with the residuals and the 2-norm of J^-1 evaluated here. A placement puts its platform's
    rotule points on the leg rotules b + s u (|u| = 1) to within its own residual, which adds
    |e_1| + |e_2| + 2 * 8 eps d [m] to that bound for the rotule centres.
    """
    ev = evaluators["perturbed base"]
    theta = _random_theta(4)
    robot = SmarPod(with_deviation_vector(ev.base, theta))
    _, Q = _poses_and_readings(robot, 200, 5)
    kin = ev.at(theta)
    f = forward(kin, Q[:, :, :2])
    ref = robot.dgm_batch(Q[:, :, :2], check_travel=False)
    dgm = kin.dgm
    Bl = dgm.lines_batch(Q[:, :, :2])
    floor = 8 * np.finfo(float).eps * dgm.scale
    e1 = np.linalg.norm(dgm.errors_batch(f.passive, Bl), axis=1)
    e2 = np.linalg.norm(dgm.errors_batch(ref.q[:, :, 2], Bl), axis=1)
    jinv = np.linalg.norm(np.linalg.inv(dgm.jacobian_batch(f.passive, Bl)), ord=2, axis=(1, 2))
    np.testing.assert_allclose(np.linalg.norm(dgm.u, axis=1), 1.0, rtol=0, atol=4e-16)
    bound_s = jinv * (e1 + e2 + 2 * floor)  # (N,) [m]
    assert np.all(np.linalg.norm(f.passive - ref.q[:, :, 2], axis=1) <= bound_s)
    rot_new = np.einsum("nij,kj->nki", f.R, kin.maps.v) + f.p[:, None, :]
    R, E = ref.rotation, ref.translation
    rot_ref = np.einsum("nij,kj->nki", R, kin.maps.v) + (E - R @ kin.home_position)[:, None, :]
    bound_r = bound_s + e1 + e2 + 2 * floor
    assert np.all(np.linalg.norm(rot_new - rot_ref, axis=2).max(axis=1) <= bound_r)


SIGMA_T, SIGMA_R, SIGMA_A, SIGMA_I, SIGMA_D = 1e-6, 20e-6, 1e-9, 0.1e-6, 1e-6


def _campaigns(true: SmarPod) -> dict[str, MeasurementSet]:
    """The synthetic campaigns of ``test_calibration_identification`` (poses, interferometer, ball bar)."""
    P = syn.random_poses(true, 60, 11)
    poses = syn.simulate_poses(true, P, SIGMA_T, SIGMA_R, SIGMA_A, seed=12)
    Pi = syn.random_poses(true, 40, 13)
    disp = syn.simulate_joint_displacements(true, *syn.interferometer_rows(Pi), sigma=SIGMA_I, seed=14)
    rng = np.random.default_rng(15)
    Pb = syn.random_poses(true, 200, 15)
    T = rng.uniform(-10e-3, 10e-3, (200, 3))
    B = rng.uniform(-40e-3, 40e-3, (200, 3)) + np.array([0.0, 0.0, -20e-3])
    dist = syn.simulate_distances(true, Pb, T, B, sigma=SIGMA_D, sigma_actuator=SIGMA_A, seed=16)
    out = {"poses": MeasurementSet(poses=poses), "interferometer": MeasurementSet(joint_displacements=disp),
           "ball_bar": MeasurementSet(distances=dist)}
    out["all"] = out["poses"].merged(out["interferometer"]).merged(out["ball_bar"])
    return out


def _old_state(self: Problem, theta: np.ndarray, params: ParameterSet | None = None) -> ModelState:
    """The old code path: a robot rebuilt from the geometry at every evaluation."""
    ps = self.parameters if params is None else params
    return ModelState.of(SmarPod(ps.geometry(theta), self.urdf), self.sensitivity)


def _fields(res) -> dict[str, bytes]:
    """Every float of a result that the fit computed (compared through pickle: bit for bit)."""
    return {
        "theta": pickle.dumps(res.theta), "covariance": pickle.dumps(res.covariance),
        "names": pickle.dumps(res.estimated.names), "rank": pickle.dumps(res.rank_at_solution),
        "identifiability": pickle.dumps(res.identifiability), "before": pickle.dumps(res.before),
        "after": pickle.dumps(res.after), "solver": pickle.dumps(res.solver),
        "geometry": pickle.dumps(res.geometry.deviations),
    }


@pytest.mark.parametrize("campaign", ["poses", "interferometer", "ball_bar", "all"])
def test_identify_is_unchanged(campaign, monkeypatch):
    """identify on the existing synthetic campaigns: the new path gives the old path's result, bit for bit."""
    true = SmarPod(syn.perturbed_geometry(NOMINAL, seed=1))
    data = _campaigns(true)[campaign]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        new = identify(data, NOMINAL, progress=False)
        with monkeypatch.context() as mp:
            mp.setattr(Problem, "state", _old_state)
            old = identify(data, NOMINAL, progress=False)
    assert _fields(new) == _fields(old)


def test_identify_parses_the_urdf_once_and_builds_one_assembly(monkeypatch):
    """However many evaluations the fit takes: one URDF parse, one assembly, no SmarPod."""
    counts = {"load_leg": 0, "build_assembly": 0, "SmarPod": 0}

    def counted(name, fn):
        def wrapper(*args, **kwargs):
            counts[name] += 1
            return fn(*args, **kwargs)
        return wrapper

    true = SmarPod(syn.perturbed_geometry(NOMINAL, seed=1))
    data = MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, 60, 2), seed=3))
    monkeypatch.setattr(kin_mod, "load_leg", counted("load_leg", kin_mod.load_leg))
    monkeypatch.setattr(kin_mod, "build_assembly", counted("build_assembly", kin_mod.build_assembly))
    monkeypatch.setattr(SmarPod, "__init__", counted("SmarPod", SmarPod.__init__))
    evaluations = []
    state = Problem.state
    monkeypatch.setattr(Problem, "state", lambda self, *a, **k: evaluations.append(1) or state(self, *a, **k))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        identify(data, NOMINAL, progress=False)
    assert len(evaluations) >= 6  # before, identifiability, the LM steps, after
    assert counts == {"load_leg": 1, "build_assembly": 1, "SmarPod": 0}


def test_threads_each_own_their_copy(evaluators):
    ev = evaluators["perturbed base"]
    thetas = [_random_theta(s) for s in range(24)]
    serial = [pickle.dumps(ev.at(t).maps) for t in thetas]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda t: pickle.dumps(ev.at(t).maps), thetas))
    assert threaded == serial
    assert ev.at(thetas[0]).assembly.model is not ev.at(thetas[0]).assembly.model


def test_everything_pickles_and_results_hold_no_solver(evaluators):
    ev = evaluators["perturbed base"]
    theta = _random_theta(6)
    kin = ev.at(theta)
    kin.dgm  # noqa: B018 - a cached solver is not pickled (rebuilt on first use)
    for obj in (ev, kin):
        for clone in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj)):
            assert type(clone) is type(obj)
    clone = pickle.loads(pickle.dumps(kin))
    _assert_same_maps(clone.maps, kin.maps)
    _assert_same_maps(LegAffineMaps.from_assembly(clone.assembly), kin.maps)
    _assert_same_maps(pickle.loads(pickle.dumps(ev)).at(theta).maps, kin.maps)
    true = SmarPod(syn.perturbed_geometry(NOMINAL, seed=1))
    data = MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, 30, 2), seed=3))
    prob = Problem(data, ParameterSet.make(NOMINAL))
    r0, _, _ = prob.evaluate(prob.parameters.values())
    r1, _, _ = pickle.loads(pickle.dumps(prob)).evaluate(prob.parameters.values())
    np.testing.assert_array_equal(r0, r1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CalibrationWarning)
        res = identify(data, NOMINAL, progress=False)

    def walk(x, depth=0):
        assert not isinstance(x, (KinematicsEvaluator, Kinematics, DGMSolver, Problem)), type(x)
        if dataclasses.is_dataclass(x) and depth < 6:
            for fld in dataclasses.fields(x):
                walk(getattr(x, fld.name), depth + 1)
        elif isinstance(x, (tuple, list)) and depth < 6:
            for y in x:
                walk(y, depth + 1)

    walk(res)
