r"""Which assembly mode the DGM returns: the selection rules, single and batch.

The rules (``select``; default ``"track"`` with a guess, ``"feasible"`` without):

- ``"track"``: Newton from the guess's passive values (home ``s = 0`` without a guess):
  the mode the robot continues into from a nearby previous pose, the fast path;
- ``"nearest"``: every real mode (:class:`~smarpod_pin.dgm.modes.ModeSolver`), the one
  nearest the guess in passive values (2-norm);
- ``"feasible"``: the nearest among the modes inside the limits.

Within the actuator travel the mode inside the limits is unique whenever it exists
(:mod:`smarpod_pin.dgm.modes` gives the census), so ``"feasible"`` is the robot's own mode.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import option
from ..exceptions import ConvergenceError, NoAssemblyError, NoFeasibleAssemblyError, SmarPodError
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from .equations import MAX_ITER, TOL
from .kernel_layout import OK, OUT_CERT, OUT_FEASIBLE, OUT_ITER
from .modes import ModeSolver
from .result import DGMBatchResult, DGMResult, empty_batch_result, write_rows
from .solver import DGMSolver

#: Selection rules of :func:`select` (among all modes).
SELECT_RULES: tuple[str, ...] = ("nearest", "feasible")


def _distance2(m: DGMResult, ref: Sequence[float]) -> float:
    j = m.joints
    return (j[2] - ref[0]) ** 2 + (j[5] - ref[1]) ** 2 + (j[8] - ref[2]) ** 2


def select(
    modes: Sequence[DGMResult], rule: str, reference: Sequence[float] | None = None
) -> DGMResult:
    """Pick one mode: ``"nearest"`` to ``reference`` (passive values [m], default home),
    or ``"feasible"``: the nearest to it among those inside the limits.

    Raises:
        NoFeasibleAssemblyError: ``"feasible"`` and no mode is inside the limits.
        UnknownOptionError: unknown ``rule``.
    """
    option("select", rule, SELECT_RULES)
    ref = (0.0, 0.0, 0.0) if reference is None else tuple(float(r) for r in reference)
    pool = [m for m in modes if m.feasible] if rule == "feasible" else list(modes)
    if not pool:
        raise NoFeasibleAssemblyError(modes[0].q[:, :2].copy() if modes else None, modes)
    return min(pool, key=lambda m: _distance2(m, ref))


# ``solve`` and ``solve_batch`` take an argument named ``select``: they call it by this name.
_pick = select


#: Two solutions closer than this (passive values) are the same mode [m] (as :data:`.modes.DEDUP`).
DEDUP_SAME: float = 1e-9
#: Rules for choosing the assembly mode (see :func:`solve`).
SELECT: tuple[str, ...] = ("track", "nearest", "feasible")


def _rule(select: str | None, guess: object) -> str:
    if select is None:
        return "track" if guess is not None else "feasible"
    return option("select", select, SELECT)


def solve(
    dgm: DGMSolver,
    modes: ModeSolver | Callable[[], ModeSolver],
    q_active: ArrayLike,
    guess: object = None,
    select: str | None = None,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    tol: float = TOL,
    check_travel: bool = True,
) -> DGMResult:
    """The DGM with a mode-selection rule.

    Rules (``select``; default ``"track"`` with a guess, ``"feasible"`` without):

    - ``"track"``: Newton from the guess's passive values (home ``s = 0`` without a
      guess): the mode the robot continues into from a nearby previous pose, the fast
      path. If Newton fails, falls back to ``"nearest"``.
    - ``"nearest"``: every real mode (:class:`~smarpod_pin.dgm.modes.ModeSolver`), the
      one nearest the guess in passive values (2-norm), home without a guess.
    - ``"feasible"``: every real mode, the nearest to the guess (or home) among those
      inside the limits.

    ``modes``: the mode solver, or a function returning it (called only when the modes are
    enumerated: a certified or tracked root needs none).

    Raises:
        NoAssemblyError: no real mode. NoFeasibleAssemblyError: ``"feasible"`` and no
        mode inside the limits. ActuatorLimitError, NonFiniteInputError, ShapeError:
        bad actuator values. UnknownOptionError: unknown rule.
    """
    rule = _rule(select, guess)
    if rule == "track":
        try:
            s0 = (0.0, 0.0, 0.0) if guess is None else dgm.guess_passive(guess)
        except SmarPodError:
            dgm.actuators(q_active, check_travel)  # a bad q_active is reported first
            raise
        res = dgm.track(q_active, s0, tol, MAX_ITER, options, check_travel)
        if res is not None:
            return res
        rule = "nearest"  # Newton failed: the real mode nearest the guess
    qa = dgm.actuators(q_active, check_travel)
    s0 = (0.0, 0.0, 0.0) if guess is None else dgm.guess_passive(guess)
    if rule != "track":
        # Newton from s0; its root is the one chosen when certified the nearest real root
        # to s0 (and feasible, for "feasible"): no enumeration of the eight.
        res = dgm.track(qa, s0, tol, MAX_ITER, options, False, require_certificate=True)
        if res is not None and (rule == "nearest" or res.feasible):
            return res
    if not isinstance(modes, ModeSolver):
        modes = modes()  # built when first needed
    found = modes.solve(qa, options, tol, check_travel=False)
    return _pick(found, rule, s0)


def solve_batch(
    dgm: DGMSolver,
    modes: ModeSolver,
    Q: ArrayLike,
    guess: object = None,
    warm_start: bool = False,
    select: str | None = None,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    tol: float = TOL,
    check_travel: bool = True,
    workers: int | None = None,
) -> DGMBatchResult:
    """Vectorised DGM over actuator values ``Q`` (N, 3, 2) or (N, 6) [m].

    - ``warm_start=False``: each sample as :func:`solve` with the same ``guess`` and
      ``select``, in one fused loop over the batch (the compiled kernel, or its numpy
      twin without a C compiler; ``workers`` threads over row ranges): Newton from the guess;
      ``"track"`` keeps its root (fallback to the nearest mode where it fails);
      ``"nearest"`` and ``"feasible"`` keep it where it is certified the nearest real
      root to the guess (Kantorovich, :func:`smarpod_pin.dgm.newton.certified`; and
      feasible, for ``"feasible"``), and enumerate the modes of the other samples at
      once (batched eigenvalue method).
    - ``warm_start=True`` (trajectories): sample 0 as :func:`solve`; then each sample
      takes the real mode nearest (passive values, 2-norm) to its predecessor's. All
      modes of all samples are enumerated at once and the chain of nearest-mode maps
      :math:`c_k = M_k(c_{k-1})` is composed by a parallel prefix scan (log2 N
      vectorised steps), so there is no Python loop over samples.

    Raises:
        NoAssemblyError: a sample with no real mode (its actuator values in the error).
        InvalidInputError: the input errors of :func:`solve` (the first offending sample in
            the message).
    """
    rule = _rule(select, guess)
    Qa = dgm.actuators_batch(Q, check_travel)
    n = Qa.shape[0]
    s0 = np.zeros(3) if guess is None else np.array(dgm.guess_passive(guess))
    if n == 0:
        return dgm.result_batch(Qa, np.zeros((0, 3)), np.zeros(0, dtype=int), options)
    if warm_start:
        Bl = dgm.lines_batch(Qa)
        first = solve(dgm, modes, Qa[0], guess, rule, options, tol, check_travel=False)
        S_all, it_all, valid = modes.solve_batch(Bl, tol)
        _require_real(valid, Qa)
        ref = first.passive
        d0 = np.linalg.norm(np.nan_to_num(S_all[0] - ref, nan=np.inf), axis=1)
        c0 = int(np.argmin(d0))
        if not d0[c0] <= 1e3 * DEDUP_SAME:
            raise ConvergenceError(
                "DGM warm-start batch (sample 0 not among the modes)", float(d0[c0]), DEDUP_SAME, 0
            )
        # Nearest-mode maps M_k[j] = argmin_j' |S_k[j'] - S_{k-1}[j]|, composed by a scan.
        D = np.linalg.norm(S_all[1:, None, :, :] - S_all[:-1, :, None, :], axis=3)  # (N-1, 8, 8)
        T = np.empty((n, 8), dtype=int)
        T[0] = np.arange(8)
        T[1:] = np.argmin(np.nan_to_num(D, nan=np.inf), axis=2)
        step = 1
        while step < n:
            T[step:] = np.take_along_axis(T[step:], T[:-step], axis=1)
            step *= 2
        chosen = T[:, c0]
        rows = np.arange(n)
        S, it = S_all[rows, chosen], it_all[rows, chosen]
        S[0] = ref  # the exact solution of sample 0 (same mode, equal to DEDUP)
        return dgm.result_batch(Qa, S, it, options, workers)
    # Every rule: one fused Newton from s0 over the batch. "track" keeps each converged
    # root; "nearest" and "feasible" keep the roots certified the nearest real root to s0
    # (and feasible); the other rows enumerate their modes (batched eigenvalue method).
    # Chunk by chunk into the result's arrays: the kernel's (N, OUT_SIZE) rows are never all held.
    res = empty_batch_result(n, options)
    keep = np.empty(n, dtype=bool)

    def sink(out: NDArray, status: NDArray, a: int, b: int) -> None:
        k = status == OK
        if rule != "track":
            k &= out[:, OUT_CERT] != 0.0
            if rule == "feasible":
                k &= out[:, OUT_FEASIBLE] != 0.0
        keep[a:b] = k
        write_rows(res, slice(a, b), out, out[:, OUT_ITER].astype(int))

    dgm.track_chunks(Qa, s0, sink, tol, MAX_ITER, options, workers)
    bad = np.flatnonzero(~keep)
    if bad.size:
        Qb = Qa[bad]
        fallback = "nearest" if rule == "track" else rule
        Sb, itb = _select_batch(dgm, modes, Qb, dgm.lines_batch(Qb), fallback, s0, tol, bad)
        write_rows(res, bad, dgm.result_rows(Qb, Sb, options, workers), itb)
    return res


def _require_real(valid: NDArray, Qa: NDArray, index: NDArray | None = None) -> None:
    """Raise for the first row without a real mode (``index``: the rows' sample numbers)."""
    none = ~valid.any(axis=1)
    if none.any():
        k = int(np.argmax(none))
        sample = k if index is None else int(index[k])
        raise NoAssemblyError(Qa[k].copy(), f"sample {sample}: the 8 complex roots are all non-real")


def _select_batch(
    dgm: DGMSolver,
    modes: ModeSolver,
    Qa: NDArray,
    Bl: NDArray,
    rule: str,
    s0: NDArray,
    tol: float,
    index: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """Per sample, the mode nearest ``s0`` (among the feasible ones for ``"feasible"``).

    ``index``: the sample numbers of the rows, for the errors (default ``0..N-1``).
    """
    n = Qa.shape[0]
    S_all, it_all, valid = modes.solve_batch(Bl, tol)
    _require_real(valid, Qa, index)
    dist = np.linalg.norm(np.nan_to_num(S_all - s0, nan=np.inf), axis=2)
    dist[~valid] = np.inf
    if rule == "feasible":
        rows, cols = np.nonzero(valid)
        res = dgm.result_batch(Qa[rows], S_all[rows, cols], it_all[rows, cols], DEFAULT_POSE_OPTIONS)
        feas = np.zeros((n, 8), dtype=bool)
        feas[rows, cols] = res.feasible
        dist[~feas] = np.inf
        none = ~feas.any(axis=1)
        if none.any():
            k = int(np.argmax(none))
            found = modes.solve(Qa[k], tol=tol, check_travel=False)
            raise NoFeasibleAssemblyError(Qa[k].copy(), found)
    chosen = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return S_all[rows, chosen], it_all[rows, chosen]
