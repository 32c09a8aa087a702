"""Every batch path takes read-only, memory-mapped, strided and big-endian arrays, on both paths.

A memory-mapped sweep (``np.load(path, mmap_mode="r")``) is read-only; a column slice is
strided; a file written on another machine may be big-endian. Each batch path gives, for
each kind, the floats it gives for a plain contiguous copy of the same values (bitwise:
the same operations run on the same values), with the compiled kernels and with the numpy
paths (kernels disabled), and with chunks of a few rows so that the chunked reading is
exercised. The inputs are never written (they are read-only), and a big input is converted a
chunk at a time: the extra memory of a big-endian input stays far below its size (traced).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import SmarPod, compiled

KINDS = ("readonly", "memmap", "strided", "bigendian")


def _kind(a: np.ndarray, kind: str, tmp_path) -> np.ndarray:
    if kind == "readonly":
        b = a.copy()
        b.flags.writeable = False
        return b
    if kind == "memmap":
        np.save(tmp_path / "a.npy", a)
        return np.load(tmp_path / "a.npy", mmap_mode="r")
    if kind == "strided":
        wide = np.zeros((a.shape[0], 2 * a.shape[1]))
        wide[:, ::2] = a
        return wide[:, ::2]
    return a.astype(a.dtype.newbyteorder(">"))


def _paths(robot: SmarPod):
    return {
        "igm_batch": lambda P: robot.igm_batch(P),
        "jacobian_batch": lambda P: robot.jacobian_batch(P),
        "direct_jacobian_batch": lambda P: robot.direct_jacobian_batch(P),
        "velocity_limits_batch": lambda P: np.c_[
            (v := robot.velocity_limits_batch(P)).axes, v.limiting, v.linear_isotropic, v.angular_isotropic],
        "singularity_measures": lambda P: np.c_[(m := robot.singularity_measures(P)).parallel, m.condition],
        "dgm_batch": None,  # takes actuator values: below
        "reachable_batch": lambda P: np.c_[(r := robot.reachable_batch(P)).q.reshape(-1, 9), r.ok, r.tilt],
        "clearance_batch": lambda P: robot.clearance_batch(P),
        "sweep": lambda P: robot.pose_evaluator.evaluate(P, collisions="feasible").ok,  # the sweeps' engine
    }


PATHS = list(_paths(None))  # type: ignore[arg-type]  # the names only


@pytest.fixture(scope="module")
def poses(robot):
    P = random_poses_within_travel(robot, 300, seed=21)
    P[:100, 3:] *= 6.0  # some out of limits and colliding
    return P


@pytest.fixture(params=["compiled", "numpy"])
def setting(request, monkeypatch):
    """A fresh robot with the compiled kernels or without them (numpy and Python paths); chunks of 64 rows."""
    monkeypatch.setattr(compiled, "CHUNK_ROWS", 64)
    if request.param == "numpy":
        monkeypatch.setattr(compiled, "_KERNELS", dict.fromkeys(("pose", "dgm", "collision")))
    elif compiled.pose_kernels() is None:
        pytest.skip("no C compiler: only the numpy path runs")
    return SmarPod.nominal()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("path", PATHS)
def test_batch_paths_take_every_kind_of_array(setting, poses, path, kind, tmp_path):
    robot = setting
    within = poses[100:]
    Q = robot.igm_batch(within)[:, :, :2].reshape(-1, 6)
    P = within if path == "dgm_batch" else poses
    fn = _paths(robot)[path]
    if path == "dgm_batch":  # the actuator values are the input of this one
        plain = robot.dgm_batch(Q)
        odd = robot.dgm_batch(_kind(Q, kind, tmp_path))
        np.testing.assert_array_equal(odd.poses, plain.poses)
        np.testing.assert_array_equal(odd.q, plain.q)
        np.testing.assert_array_equal(odd.residual, plain.residual)
        return
    if path == "direct_jacobian_batch":
        P = within  # no singular pose
    expected = fn(np.ascontiguousarray(P))
    got = fn(_kind(P, kind, tmp_path))
    np.testing.assert_array_equal(got, expected)


def test_a_big_endian_sweep_is_converted_a_chunk_at_a_time(robot):
    P = random_poses_within_travel(robot, 200_000, seed=22).astype(">f8")
    out_bytes = 200_000 * 9 * 8
    robot.igm_batch(P[:10])
    tracemalloc.start()
    robot.igm_batch(P)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # The output (14.4 MB) and the checks' temporaries (a third of a float column, booleans);
    # a whole converted copy of the input (9.6 MB) would take it past output + input.
    assert peak < out_bytes + P.nbytes * 0.75
