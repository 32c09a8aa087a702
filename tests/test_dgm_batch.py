"""The batched DGM: compiled loop against its numpy twin, against the single calls, and
the nearest-root certificate against the enumeration of every mode.

Tolerances: the two batch paths do the same IEEE operations in the same order, so
everything but the pose angles is compared bitwise; the angles come from numpy's
vectorised ``arctan2``/``arcsin`` in the numpy path and from the C library in the
compiled one, which may differ by an ulp or two (angles below 1 rad: ulp <= 1.1e-16 rad),
asserted as ``ANGLE_ULPS`` = 1e-15 rad. Modes found by the enumeration are polished by
their own Newton, so their passive values agree with Newton's from the start to the
stopping rule (max |e| <= 1e-15 m, i.e. passive values within 1e-12 m for Jacobians of
norm >= 1e-3), well inside the modes' separation (``DEDUP_SAME`` = 1e-9 m).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel
from test_dgm import _perturbed_robot

from smarpod_pin import SmarPod
from smarpod_pin.dgm import HAS_KERNEL, DGMSolver, ModeSolver
from smarpod_pin.dgm.kernel_layout import OUT_CERT, OUT_FEASIBLE
from smarpod_pin.dgm.selection import DEDUP_SAME, solve, solve_batch
from smarpod_pin.exceptions import ArgumentTypeError, OutOfRangeError
from smarpod_pin.pose import PoseOptions

ANGLE_ULPS = 1e-15
FIELDS = ("q", "residual", "iterations", "feasible", "mode", "rotation", "translation")


def _solvers(bot: SmarPod) -> tuple[DGMSolver, DGMSolver]:
    if not HAS_KERNEL:
        pytest.skip("no C compiler: only the numpy path runs")
    return (
        DGMSolver(bot.assembly, bot.maps, bot.limits, kernel=True),
        DGMSolver(bot.assembly, bot.maps, bot.limits, kernel=False),
    )


def _assert_batches_equal(a, b, angles: float = 0.0) -> None:
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    np.testing.assert_array_equal(a.poses[:, :3], b.poses[:, :3])
    np.testing.assert_allclose(a.poses[:, 3:], b.poses[:, 3:], rtol=0, atol=angles)


@pytest.fixture(scope="module", params=["nominal", "perturbed"])
def bot(request, robot):
    return robot if request.param == "nominal" else _perturbed_robot()


@pytest.fixture(scope="module")
def actuators(bot):
    P = random_poses_within_travel(bot, 3000, seed=5)
    return bot.igm_batch(P)[:, :, :2].copy()


@pytest.mark.parametrize("select", [None, "nearest", "track"])
def test_compiled_and_numpy_batches_agree(bot, actuators, select):
    kern, py = _solvers(bot)
    guess = None if select != "track" else np.full(3, 1e-4)
    opts = PoseOptions.make("smaract", (1e-3, -2e-3, 0.01), "fixed")
    for options in (PoseOptions.make(), opts):
        a = solve_batch(kern, ModeSolver(kern), actuators, guess, select=select, options=options)
        b = solve_batch(py, ModeSolver(py), actuators, guess, select=select, options=options)
        _assert_batches_equal(a, b, ANGLE_ULPS)


def test_batch_is_the_single_call_bit_for_bit(bot, actuators):
    kern, py = _solvers(bot)
    for solver in (kern, py):
        modes = ModeSolver(solver)
        batch = solve_batch(solver, modes, actuators[:400])
        for n, qa in enumerate(actuators[:400]):
            one = solve(solver, modes, qa)
            assert np.array_equal(one.q, batch.q[n]) and one.mode == batch.mode[n]
            assert one.iterations == batch.iterations[n] and one.residual == batch.residual[n]
            if solver is kern:  # the same trigonometry (the C library's) in both
                assert np.array_equal(one.pose.as_array(), batch.poses[n])


def test_workers_do_not_change_results(bot, actuators):
    Q = np.concatenate([actuators] * 4)  # enough rows for two threads (MIN_ROWS_PER_WORKER)
    one = bot.dgm_batch(Q)
    two = bot.dgm_batch(Q, workers=2)
    _assert_batches_equal(one, two)
    np.testing.assert_array_equal(one.poses, two.poses)
    with pytest.raises(OutOfRangeError, match="workers"):
        bot.dgm_batch(Q[:3], workers=0)
    with pytest.raises(ArgumentTypeError, match="workers"):
        bot.dgm_batch(Q[:3], workers=1.5)


def test_certificate_picks_the_mode_the_enumeration_picks(bot, actuators):
    """Where the certificate holds, Newton's root is the enumeration's nearest (feasible) mode."""
    dgm, modes = bot._dgm, bot._dgm_modes
    Qa = dgm.actuators_batch(actuators)
    out, status = dgm.track_batch(Qa, np.zeros(3))
    assert np.all(status == 0)
    cert = out[:, OUT_CERT] != 0.0
    # Measured: every sample within travel is certified (nominal and perturbed robots).
    assert cert.mean() > 0.99, cert.mean()  # measured 1.0 on both
    for n in np.flatnonzero(cert)[:300]:
        found = modes.solve(Qa[n], check_travel=False)
        real = min(found, key=lambda m: float(np.linalg.norm(m.passive)))
        feasible = [m for m in found if m.feasible]
        assert np.abs(real.passive - out[n, [2, 5, 8]]).max() <= 1e-12
        if out[n, OUT_FEASIBLE]:
            best = min(feasible, key=lambda m: float(np.linalg.norm(m.passive)))
            assert best.mode == real.mode
        # every other mode is farther from the start by more than the dedup distance
        others = [float(np.linalg.norm(m.passive)) for m in found if m.mode != real.mode]
        assert all(d > float(np.linalg.norm(real.passive)) + DEDUP_SAME for d in others)


def test_uncertified_rows_fall_back_to_the_enumeration(robot):
    """Far from home the certificate can fail: those rows get the enumeration's choice."""
    P = random_poses_within_travel(robot, 400, seed=9, scale=1.0)
    Q = robot.igm_batch(P)[:, :, :2]
    far = np.array([5e-3, -5e-3, 4e-3])  # a start several mm from every root
    dgm, modes = robot._dgm, robot._dgm_modes
    out, _ = dgm.track_batch(dgm.actuators_batch(Q), far)
    uncertified = out[:, OUT_CERT] == 0.0
    assert uncertified.sum() >= 20, int(uncertified.sum())  # the fallback is exercised
    batch = robot.dgm_batch(Q, far, select="nearest")
    for n in np.flatnonzero(uncertified)[:40]:
        found = modes.solve(Q[n])
        nearest = min(found, key=lambda m: float(np.linalg.norm(m.passive - far)))
        assert batch.mode[n] == nearest.mode
        np.testing.assert_allclose(batch.q[n], nearest.q, rtol=0, atol=1e-12)
        single = robot.dgm(Q[n], far, select="nearest")
        assert single.mode == nearest.mode
