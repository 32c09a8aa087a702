"""State has one owner: threads, pickling, deep copies, and no hidden nominal geometry.

Bit-identical comparisons: a result is compared through ``pickle.dumps`` (every float,
array and field exactly; results must pickle anyway), so these tests need no tolerance.
"""

from __future__ import annotations

import copy
import multiprocessing
import pickle
import random
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from operator import methodcaller

import numpy as np
import pytest
import tomllib
from conftest import random_poses_within_travel
from test_deviations import perturbed_geometry

from smarpod_pin import Geometry, Pose, SmarPod, resources
from smarpod_pin.pose import rigid_motions

N_THREADS = 8


def _calibrated() -> SmarPod:
    """A robot that differs from the nominal one everywhere: home height and leg deviations."""
    data = tomllib.loads(resources.nominal_geometry_path().read_text(encoding="utf-8"))
    data["assembly"]["home_height"]["value"] = 17.5  # mm, nominal 16.71
    base = Geometry.from_dict(data, path="<calibrated>")
    return SmarPod(base.with_deviations(perturbed_geometry(3).deviations, name="calibrated"))


@pytest.fixture(scope="module")
def calibrated() -> SmarPod:
    return _calibrated()


def _open_loops(q_pin: np.ndarray) -> np.ndarray:
    """``q_pin`` with every leg joint moved by 0.1 mm (the loops open; the platform unchanged)."""
    q = q_pin.copy()
    q[:9] += 1e-4
    return q


def _calls(robot: SmarPod) -> dict[str, list]:
    """Per public solver, a list of zero-argument calls on ``robot`` (the same inputs every time)."""
    P = random_poses_within_travel(robot, 12, seed=41)
    poses = [Pose.from_array(p) for p in P]
    Q = robot.igm_batch(P)
    qa = [q[:, :2] for q in Q]
    q_pins = [robot.configuration(p) for p in poses]
    cas = robot.dgm_casadi()
    return {
        "igm": [lambda p=p: robot.igm(p) for p in poses],
        "igm_batch": [lambda k=k: robot.igm_batch(P[k : k + 4]) for k in range(0, 12, 4)],
        "igm_projection": [lambda p=p: robot.igm_projection(p) for p in poses[:6]],
        "configuration": [lambda p=p: robot.configuration(p) for p in poses],
        "closure_residual": [lambda q=q: robot.closure_residual(_open_loops(q)) for q in q_pins],
        "dgm": [lambda a=a: robot.dgm(a) for a in qa]
        + [lambda a=a, p=p: robot.dgm(a, p) for a, p in zip(qa, poses)],
        "dgm_all": [lambda a=a: robot.dgm_all(a) for a in qa[:6]],
        "dgm_batch": [lambda k=k: robot.dgm_batch(Q[k : k + 4, :, :2]) for k in range(0, 12, 4)]
        + [lambda: robot.dgm_batch(Q[:, :, :2], warm_start=True)],
        "dgm_projection": [lambda a=a, p=p: robot.dgm_projection(a, p) for a, p in zip(qa[:6], poses)],
        "dgm_casadi": [lambda a=a: cas.solve(a) for a in qa[:4]],
        "jacobian": [lambda p=p: robot.jacobian(p) for p in poses],
        "velocity_kinematics_pinocchio": [
            lambda p=p: robot.velocity_kinematics_pinocchio(p) for p in poses[:6]
        ],
        "singularity_measures": [
            lambda k=k: robot.singularity_measures(P[k : k + 4]) for k in range(0, 12, 4)
        ],
        "reachable": [lambda p=p: robot.reachable(p) for p in poses[:6]],
        "reachable_batch": [lambda: robot.reachable_batch(P)],
        "accuracy": [lambda p=p: robot.accuracy(p) for p in poses[:6]],
    }


def test_every_solver_gives_serial_results_from_eight_threads():
    """8 threads on one fresh shared robot (its solvers built on first use, concurrently)
    against serial calls on another robot of the same geometry: bit-identical."""
    serial_robot = SmarPod.nominal()
    expected = {name: [pickle.dumps(f()) for f in fs] for name, fs in _calls(serial_robot).items()}
    shared = SmarPod.nominal()
    calls = _calls(shared)
    jobs = [(name, k) for name, fs in calls.items() for k in range(len(fs))]
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        def run(seed: int) -> list[tuple[str, int, bytes]]:
            order = jobs.copy()
            random.Random(seed).shuffle(order)  # each thread in its own order: calls interleave
            return [(name, k, pickle.dumps(calls[name][k]())) for name, k in order]

        with ThreadPoolExecutor(N_THREADS) as pool:
            outputs = list(pool.map(run, range(N_THREADS)))
    finally:
        sys.setswitchinterval(old)
    wrong = sorted({name for out in outputs for name, k, got in out if got != expected[name][k]})
    assert not wrong, f"results differ from serial calls under threads: {wrong}"
    assert sum(len(o) for o in outputs) == N_THREADS * len(jobs)


def test_calibrated_robot_pickles_and_deep_copies(calibrated):
    P = random_poses_within_travel(calibrated, 20, seed=42)
    for clone in (pickle.loads(pickle.dumps(calibrated)), copy.deepcopy(calibrated)):
        assert clone is not calibrated and clone.geometry == calibrated.geometry
        np.testing.assert_array_equal(clone.home_position, calibrated.home_position)
        np.testing.assert_array_equal(clone.igm_batch(P), calibrated.igm_batch(P))
        Q = calibrated.igm_batch(P)[:, :, :2]
        assert pickle.dumps(clone.dgm_batch(Q)) == pickle.dumps(calibrated.dgm_batch(Q))
        assert pickle.dumps(clone.reachable_batch(P)) == pickle.dumps(calibrated.reachable_batch(P))


def test_a_robot_with_another_urdf_file_pickles_with_its_text(tmp_path):
    urdf = tmp_path / "leg.urdf"
    urdf.write_text(resources.leg_urdf_path().read_text(encoding="utf-8"), encoding="utf-8")
    robot = SmarPod(Geometry.nominal(), urdf)
    blob = pickle.dumps(robot)
    urdf.unlink()  # the receiving side does not have the file: rebuilt from the text
    clone = pickle.loads(blob)
    np.testing.assert_array_equal(clone.igm(Pose(z=-1e-3)), robot.igm(Pose(z=-1e-3)))


def test_results_and_workspace_objects_pickle_and_deep_copy(calibrated):
    robot = calibrated
    pose = Pose.from_mm_deg(x=0.5, z=-1.0, rx=2.0, rz=5.0)
    qa = robot.igm(pose)[:, :2]
    P = random_poses_within_travel(robot, 8, seed=43)
    objects = {
        "DGMResult": robot.dgm(qa),
        "DGMResult modes": robot.dgm_all(qa),
        "DGMBatchResult": robot.dgm_batch(robot.igm_batch(P)[:, :, :2]),
        "ProjectionResult": robot.igm_projection(pose),
        "CasadiSolution": robot.dgm_casadi().solve(qa),
        "VelocityKinematics": robot.velocity_kinematics(pose),
        "SingularityMeasure": robot.singularity_measures(P),
        "AccuracyReport": robot.accuracy(pose),
        "VelocityLimits": robot.velocity_limits(pose),
        "Reachability": robot.reachable(Pose.from_mm_deg(x=7)),
        "BatchReachability": robot.reachable_batch(P),
        "ConstantOrientationWorkspace": robot.constant_orientation_workspace(0.0, 0.0, 0.05),
        "WorkspaceSample": robot.orientation_workspace(n=64, progress=False),
        "Preview": robot.preview(pose),
        "PoseEvaluator": robot.pose_evaluator,
    }
    def canon(x: object) -> bytes:  # pickled after one round trip (Pinocchio's SE3 pickles anew)
        return pickle.dumps(pickle.loads(pickle.dumps(x)))

    for name, obj in objects.items():
        for clone in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj)):
            assert canon(clone) == canon(obj), name
    res = pickle.loads(pickle.dumps(robot.dgm(qa)))
    assert res.pose == robot.dgm(qa).pose and not hasattr(res, "solver")
    ws = pickle.loads(pickle.dumps(objects["ConstantOrientationWorkspace"]))
    assert ws.volume == objects["ConstantOrientationWorkspace"].volume
    assert ws.check(np.zeros((1, 3))).ok[0]


def test_calibrated_robot_in_a_spawned_process_pool(calibrated):
    """A calibrated robot sent to worker processes (spawn: a fresh interpreter) stays calibrated."""
    P = random_poses_within_travel(calibrated, 50, seed=44)
    Q = calibrated.igm_batch(P)[:, :, :2]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=ctx) as pool:
        igm = pool.submit(methodcaller("igm_batch", P), calibrated)
        dgm = pool.submit(methodcaller("dgm_batch", Q), calibrated)
        home = pool.submit(methodcaller("pose_to_se3", Pose()), calibrated)
        np.testing.assert_array_equal(igm.result(), calibrated.igm_batch(P))
        np.testing.assert_array_equal(dgm.result().poses, calibrated.dgm_batch(Q).poses)
        assert home.result().isApprox(calibrated.home_placement, 0.0)


def test_no_pose_conversion_falls_back_to_the_nominal_home(calibrated):
    """Every pose conversion path uses the robot's own E at home (17.5 mm here, nominal 16.71 mm)."""
    robot = calibrated
    nominal = SmarPod.nominal()
    E0 = robot.home_position
    assert abs(E0[2] - nominal.home_position[2]) > 5e-4
    with pytest.raises(TypeError):
        Pose().to_se3()  # type: ignore[call-arg]  # the home position is required
    with pytest.raises(TypeError):
        Pose().rigid_motion()  # type: ignore[call-arg]
    pose = Pose.from_mm_deg(x=0.4, y=-0.3, z=-0.8, rx=1.5, ry=-2.0, rz=6.0)
    M = robot.pose_to_se3(pose)
    assert M.isApprox(pose.to_se3(E0), 0.0)
    np.testing.assert_allclose(M.translation - M.rotation @ E0, pose.rigid_motion(E0)[1], atol=1e-17)
    # home is home: the identity pose is the robot's own home placement
    assert robot.pose_to_se3(Pose()).isApprox(robot.home_placement, 0.0)
    assert robot.pose_from_se3(robot.home_placement) == Pose()
    back = robot.pose_from_se3(M)
    np.testing.assert_allclose(back.as_array(), pose.as_array(), atol=1e-15)
    # batch rigid motions, the configuration and its platform placement
    R, p = rigid_motions(pose.as_array()[None], E0)
    np.testing.assert_allclose(R[0] @ E0 + p[0], M.translation, atol=1e-17)
    _, p2 = robot.rigid_motions(pose.as_array()[None])
    np.testing.assert_array_equal(p2, p)
    assert robot.platform_placement(robot.configuration(pose)).isApprox(M, 1e-14)
    # The DGM, its projection, CasADi and the preview report this pose on this robot. The
    # solvers stop at 1e-15 m on the closures; over the rotule circumradius e ~ 0.03 m that
    # is ~1e-13 in the angles and translation: 1e-12 bounds it (a wrong E0 is 8e-4 m off).
    qa = robot.igm(pose)[:, :2]
    for res in (robot.dgm(qa), robot.dgm_projection(qa, pose), robot.dgm_batch(qa[None])):
        got = res.pose.as_array() if hasattr(res, "mode") and not hasattr(res, "poses") else res.poses[0]
        np.testing.assert_allclose(got, pose.as_array(), atol=1e-12)
    cas = robot.dgm_casadi().solve(qa, pose)
    np.testing.assert_allclose(cas.pose.as_array(), pose.as_array(), atol=1e-12)
    shown = robot.preview(pose).configurations[0]
    assert robot.platform_placement(shown).isApprox(M, 1e-14)
    # the nominal robot puts the same pose elsewhere: the conversions did depend on E0
    assert not nominal.pose_to_se3(pose).isApprox(M, 1e-6)


def test_calibration_objects_pickle_and_deep_copy():
    from smarpod_pin.calibration import (
        MeasurementSet,
        d_optimal,
        identify,
        pose_candidates,
        pose_prediction_errors,
        synthetic,
    )

    true = SmarPod(synthetic.perturbed_geometry(Geometry.nominal(), seed=1))
    poses = synthetic.random_poses(true, 40, seed=2)
    data = synthetic.simulate_poses(true, poses, seed=3)
    mset = MeasurementSet(poses=data)
    result = identify(mset, progress=False)
    cands = pose_candidates(result.parameters, synthetic.random_poses(true, 60, seed=4))
    objects = {
        "MeasurementSet": mset,
        "CalibrationResult": result,
        "ResidualReport": result.after,
        "Identifiability": result.identifiability,
        "CandidateSet": cands,
        "Design": d_optimal(cands, 10, progress=False),
        "PredictionErrors": pose_prediction_errors(result.robot(), data),
    }
    for name, obj in objects.items():
        for clone in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj)):
            assert type(clone) is type(obj), name
    clone = pickle.loads(pickle.dumps(result))
    np.testing.assert_array_equal(clone.robot().igm_batch(poses), result.robot().igm_batch(poses))
