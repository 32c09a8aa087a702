"""The warm DGM as one CPython function (``csrc/dgm_track.c``, :data:`smarpod_pin.compiled.DGM_TRACK`).

Three paths give a warm DGM: the CPython extension (``track_one`` / ``warm_one``), the cffi
kernel (``csrc/dgm.c``, the same C source) and the Python path. All three do the same IEEE
operations in the same order (C compiled without fast-math or FMA contraction), so their
results agree bitwise (tolerance 0), on the nominal robot, on a perturbed one and in every pose
convention and pivot; ``robot.dgm``'s fast path (every argument at its default, a previous
result as the guess) returns what its checked path returns. What the extension does not serve
(other inputs, bad values, a Newton failure) goes to the checked path, with its typed errors.
"""

from __future__ import annotations

import pickle
import sys
import threading
from dataclasses import fields

import numpy as np
import pytest
from conftest import random_poses_within_travel
from test_dgm import _perturbed_robot

from smarpod_pin import ActuatorLimitError, NonFiniteInputError, Pose, SmarPod
from smarpod_pin.compiled import DGM_TRACK, kernels
from smarpod_pin.dgm import DGMResult, DGMSolver, solve
from smarpod_pin.dgm.equations import TOL
from smarpod_pin.pose import DEFAULT_POSE_OPTIONS, PoseOptions

BITWISE = 0.0  # the paths do the same float operations (see the module docstring)


@pytest.fixture(scope="module")
def extension():
    ext = kernels(DGM_TRACK)
    if ext is None:
        pytest.skip("the CPython extension does not build here (no C compiler or no Python headers)")
    return ext.lib


def _solvers(bot: SmarPod) -> tuple[DGMSolver, DGMSolver, DGMSolver]:
    """(extension, cffi kernel, Python path) solvers of ``bot``."""
    ext = DGMSolver(bot.assembly, bot.maps, bot.limits)
    cffi = DGMSolver(bot.assembly, bot.maps, bot.limits)
    cffi.__dict__["_track_fn"] = None  # as where the extension does not load: the cffi kernel runs
    py = DGMSolver(bot.assembly, bot.maps, bot.limits, kernel=False)
    assert ext._track_one() is not None and cffi._kernels() is not None and py._track_one() is None
    return ext, cffi, py


def _state(r: DGMResult) -> tuple:
    """What a result holds when it is returned: its fields and its pose (the pose's rotation
    included), but no view computed later (``q``, ``rotation``...: ``functools.cached_property``)."""
    d = {f.name: getattr(r, f.name) for f in fields(DGMResult)}
    assert "pose" in vars(r)  # built by the solver, not on first access
    p = dict(vars(r.pose))
    p.pop("_R", None)  # the cffi path gives it (its kernel computes it anyway); the extension and
    R = r.pose.rotation  # the Python path leave it to the pose, which makes it on first use: the same floats
    return d, p, R.tolist(), R.dtype, R.shape, R.flags.c_contiguous


def _assert_same(a: DGMResult | None, b: DGMResult | None) -> None:
    assert (a is None) == (b is None)
    if a is not None:
        assert _state(a) == _state(b)


@pytest.mark.parametrize("which", ["nominal", "perturbed"])
def test_three_paths_agree_bitwise(extension, robot, which):
    bot = robot if which == "nominal" else _perturbed_robot()
    ext, cffi, py = _solvers(bot)
    P = random_poses_within_travel(bot, 400, seed=21)
    Q = bot.igm_batch(P)
    Q = Q[bot.limits.within(Q)]
    assert len(Q) >= 200
    pivot = (1e-3, -2e-3, 0.02)
    options = [DEFAULT_POSE_OPTIONS] + [
        PoseOptions.make(c, pivot, m) for c in ("thesis", "smaract") for m in ("relative", "fixed")
    ]
    prev = (0.0, 0.0, 0.0)
    for k, q in enumerate(Q):
        qa = np.ascontiguousarray(q[:, :2])
        opts = options[k % len(options)]
        for s0 in ((0.0, 0.0, 0.0), prev):
            for cert in (False, True):  # with a certificate asked, None where it is not given
                a = ext.track(qa, s0, options=opts, require_certificate=cert)
                _assert_same(a, cffi.track(qa, s0, options=opts, require_certificate=cert))
                _assert_same(a, py.track(qa, s0, options=opts, require_certificate=cert))
        a = ext.track(qa, prev, options=opts)
        assert a.options is opts and a.frame is ext.frame  # the shared objects, as the other paths
        prev = tuple(q[:, 2].tolist())
    # a Newton failure (the iteration cap) is None on every path
    for s in (ext, cffi, py):
        assert s.track(np.zeros(6), (0.03, -0.02, 0.01), max_iter=1) is None


def test_robot_dgm_fast_path_returns_the_checked_result(extension, robot):
    P = random_poses_within_travel(robot, 300, seed=22)
    Q = robot.igm_batch(P)[:, :, :2].copy()
    prev = robot.dgm(Q[0])
    tol = float("1e-15")  # equal to the default, another object: the checked path
    assert tol == TOL and tol is not TOL
    thesis = "".join(["the", "sis"])
    for q in Q[1:]:
        fast = robot._dgm.warm(q, prev)
        assert fast is not None  # the extension served it
        checked = robot.dgm(q, guess=prev, tol=tol)
        _assert_same(fast, checked)
        _assert_same(robot.dgm(q, guess=prev), checked)
        _assert_same(robot.dgm(q, guess=prev, convention=thesis), checked)
        # the general solve on the same solver (select="track")
        _assert_same(solve(robot._dgm, robot._modes, q, prev), checked)
        prev = checked


def test_what_the_extension_does_not_serve_takes_the_checked_path(extension, robot):
    q = robot.igm(Pose(y=1e-3, rx=0.02))[:, :2].copy()
    prev = robot.dgm(q)
    warm = robot._dgm.warm
    view = robot.igm(Pose(y=1e-3, rx=0.02))[:, :2]  # a view of the (3, 3) joints: not C-contiguous
    assert warm(q, prev) is not None and warm(view, prev) is None
    ref = robot.dgm(q, guess=prev, tol=float("1e-15"))
    # other inputs: None from the extension, the same result from robot.dgm
    for x in (q.tolist(), q.astype(np.float32), np.asfortranarray(q), q.astype(">f8"), view, q.ravel()):
        got = robot.dgm(x, guess=prev)
        if np.asarray(x).dtype == np.float32:
            assert np.abs(got.q - ref.q).max() <= 1e-7  # float32 rounds the actuators
        else:
            _assert_same(got, ref)
    assert warm(q.tolist(), prev) is None and warm(q.astype(np.float32), prev) is None
    assert warm(np.asfortranarray(q), prev) is None and warm(q.astype(">f8"), prev) is None
    assert warm(q, prev.pose) is None and warm(q, prev.q) is None  # guesses other than a result
    _assert_same(robot.dgm(q, guess=prev.pose), robot.dgm(q, guess=prev.pose, tol=float("1e-15")))
    # bad values: None from the extension, the typed errors from robot.dgm
    bad = q.copy()
    bad[1, 1] = np.nan
    assert warm(bad, prev) is None
    with pytest.raises(NonFiniteInputError) as exc:
        robot.dgm(bad, guess=prev)
    assert exc.value.name == "q_active[1, 1]"
    bad[1, 1] = 9e-3
    assert warm(bad, prev) is None
    with pytest.raises(ActuatorLimitError) as exc2:
        robot.dgm(bad, guess=prev)
    assert [(v.leg, v.joint, v.side) for v in exc2.value.violations] == [("B", "tangential", "upper")]
    # the extension's own entry points: NotImplemented for what it does not read, the kernel's
    # status for refused values (the caller raises), None for a failed Newton
    ext, ctx, opts = robot._dgm._track_one()
    assert ext.track_one(ctx, q.tolist(), 0.0, 0.0, 0.0, TOL, 50, True, False, opts) is NotImplemented
    assert ext.track_one(ctx, bad, 0.0, 0.0, 0.0, TOL, 50, True, False, opts) == 2  # OUT_OF_TRAVEL
    assert ext.track_one(ctx, np.zeros(6), 0.03, -0.02, 0.01, TOL, 1, True, False, opts) is None
    with pytest.raises(TypeError, match="track_one"):
        ext.track_one(ctx, q)
    with pytest.raises(TypeError, match="kernel constants"):
        ext.track_one((np.zeros(3),) + ctx[1:], q, 0.0, 0.0, 0.0, TOL, 50, True, False, opts)


def test_solver_and_robot_pickle_after_the_fast_path(extension, robot):
    bot = SmarPod.nominal()
    q = bot.igm(Pose(x=1e-4))[:, :2]
    prev = bot.dgm(q)
    first = bot.dgm(q, guess=prev)
    assert "warm" in vars(bot._dgm)  # bound to the extension on the first call
    for obj in (bot._dgm, bot):
        again = pickle.loads(pickle.dumps(obj))
        assert "warm" not in vars(again._dgm if obj is bot else again)
    other = pickle.loads(pickle.dumps(bot))
    _assert_same(other.dgm(q, guess=prev), first)
    r = pickle.loads(pickle.dumps(first))  # a result holds no solver nor extension
    assert r.pose == first.pose and r.joints == first.joints


def test_threads_share_one_solver(extension, robot):
    P = random_poses_within_travel(robot, 200, seed=23)
    Q = robot.igm_batch(P)[:, :, :2].copy()
    start = robot.dgm(Q[0])
    serial = [robot.dgm(q, guess=start) for q in Q]
    got: dict[int, list] = {}

    def run(k: int) -> None:
        got[k] = [robot.dgm(q, guess=start) for _ in range(5) for q in Q][-len(Q):]

    threads = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        for a, b in zip(got[k], serial):
            _assert_same(a, b)


def test_no_reference_is_leaked(extension, robot):
    q = robot.igm(Pose(z=-1e-4))[:, :2].copy()
    prev = robot.dgm(q)
    ext, ctx, opts = robot._dgm._track_one()
    watched = [q, prev, DGMResult, Pose, DEFAULT_POSE_OPTIONS, robot._dgm.frame, ctx, opts, prev.joints]
    robot.dgm(q, guess=prev)  # warm: the partial bound
    before = [sys.getrefcount(o) for o in watched]
    for _ in range(2000):
        robot.dgm(q, guess=prev)
        ext.track_one(ctx, q.tolist(), 0.0, 0.0, 0.0, TOL, 50, True, False, opts)
        ext.track_one(ctx, np.zeros(6), 0.03, -0.02, 0.01, TOL, 1, True, False, opts)
        robot._dgm.warm(q, prev.pose)
    assert [sys.getrefcount(o) for o in watched] == before
