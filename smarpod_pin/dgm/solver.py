r"""The DGM solver of one robot: its equations, Newton, the placement, and the compiled kernel.

:class:`DGMSolver` is :class:`~smarpod_pin.dgm.equations.DGMEquations` (the constants,
immutable) plus the solves: :meth:`DGMSolver.newton` and :meth:`DGMSolver.result` run the
compiled kernel (:mod:`smarpod_pin.dgm.kernel`) when numba imports, else the plain-float
Python path (:func:`smarpod_pin.dgm.newton.newton`, :func:`smarpod_pin.dgm.placement.result`);
:meth:`DGMSolver.track` is the whole warm DGM in one kernel call. Both paths give the same
results (tested to 1e-15 m; bitwise equal on the nominal robot; ``kernel=False`` forces
the Python path).

Speed
-----
The warm call (:meth:`DGMSolver.track`: checks, lines, Newton, placement, residual,
feasibility, mode and pose) is a few hundred float operations. Results and poses of the
hot path are built without re-validating what the solver computed itself
(:func:`~smarpod_pin.dgm.result.new_result`). ``benchmarks/bench_dgm.py`` prints the
figures of both paths.

State: nothing is written after construction, and every call allocates its own output
buffer, so one solver serves any number of threads; it pickles (the kernel is a module
global, not an attribute).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import ModuleType

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..assembly import Assembly
from ..compiled import load, loaded
from ..exceptions import ConvergenceError, InvalidInputError
from ..leg_maps import LegAffineMaps
from ..limits import Limits
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from ..workers import in_chunks
from . import newton as _newton
from . import placement, rows
from .equations import MAX_ITER, TOL, DGMEquations
from .equations import kernel_constants as constants
from .kernel_layout import CONVENTIONS, OUT_CERT, OUT_SIZE
from .result import DGMBatchResult, DGMResult, batch_result, new_pose, new_result

_KERNEL = "smarpod_pin.dgm.kernel"


def kernel_module() -> ModuleType | None:
    """The compiled kernel module, or ``None`` when numba is missing (imports it on the first call)."""
    return load(_KERNEL)


def __getattr__(name: str) -> object:
    # HAS_KERNEL (``True`` when numba imports and the compiled kernel is available) is read
    # on demand: importing this module does not import numba (start-up); the first solver does.
    if name == "HAS_KERNEL":
        return kernel_module() is not None
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: ConvergenceError names of the kernel's Newton failure codes.
_KERNEL_FAILURES = {3: "DGM Newton", 4: "DGM Newton (singular Jacobian)", 5: "DGM Newton (line search)"}


class DGMSolver(DGMEquations):
    """The DGM of one robot: Newton in the passive values and the pose recovery.

    Args:
        assembly, maps, limits: The robot's parts (as :class:`DGMEquations`).
        kernel: Use the compiled kernel (numba): ``None`` (default) when numba imports,
            ``True`` always (``ImportError`` without numba, loaded now), ``False`` never.

    With ``kernel=None`` the batches (:meth:`track_batch`, :meth:`result_batch`) load
    the compiled kernel on their first call (numba's import and the cached machine
    code, about 0.5 s once per process); the single calls (:meth:`track`,
    :meth:`newton`, :meth:`result`) use it once it is loaded and the Python path
    before, so the first DGM of a process has no set-up. The two paths do the same
    IEEE operations in the same order (bitwise equal, tested on nominal and
    calibrated robots): which one ran cannot be seen in the results.

    Attributes:
        uses_kernel: ``True`` when the compiled kernel is (or will be) used.
    """

    def __init__(
        self, assembly: Assembly, maps: LegAffineMaps, limits: Limits, kernel: bool | None = None
    ) -> None:
        super().__init__(assembly, maps, limits)
        if kernel is True and kernel_module() is None:
            raise ImportError("the compiled DGM kernel needs numba (pip install 'smarpod-pin[fast]')")
        self._kernel_choice = kernel
        # The constants packed for the kernel and its numpy twin (smarpod_pin.dgm.rows).
        self._K = constants(self)

    @property
    def uses_kernel(self) -> bool:
        """``True`` when the compiled kernel is used (``kernel=None``: whenever numba imports)."""
        return self._kernel_choice is not False and kernel_module() is not None

    def _single_kernel(self) -> ModuleType | None:
        """The kernel for a single call: loaded already (or ``kernel=True``), else ``None``."""
        if self._kernel_choice is None:
            return loaded(_KERNEL)
        return kernel_module() if self._kernel_choice else None

    def _batch_kernel(self) -> ModuleType | None:
        """The kernel for a batch (loads it with ``kernel=None``), ``None`` for the numpy rows."""
        return None if self._kernel_choice is False else kernel_module()

    # -- Newton and the result, compiled or in Python --------------------------------------
    def newton(
        self,
        b: Sequence[float],
        s: Sequence[float],
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        cf: Sequence[float] | None = None,
    ) -> tuple[float, float, float, int, float]:
        """Newton on the distance errors from passive values ``s`` [m] (:func:`.newton.newton`).

        ``cf`` may pass :meth:`coefficients` of ``b`` when already computed (the
        compiled kernel recomputes them from ``b``, the same values).

        Returns:
            ``(s_A, s_B, s_C, iterations, max |e|)``.

        Raises:
            ConvergenceError: ``tol`` not reached (nor the rounding floor) in ``max_iter``
                iterations, or a singular Jacobian.
        """
        kern = self._single_kernel()
        if kern is not None:
            knewton = kern.newton
            try:  # numba converts ints and numpy scalars itself
                x, y, z, it, err, status = knewton(self._K, *b, s[0], s[1], s[2], tol, max_iter)
            except TypeError:  # anything else float() takes (0-d arrays, ...)
                x, y, z, it, err, status = knewton(
                    self._K, *[float(v) for v in b], float(s[0]), float(s[1]), float(s[2]), float(tol),
                    int(max_iter),
                )
            if status:
                raise ConvergenceError(_KERNEL_FAILURES[status], err, tol, it)
            return x, y, z, it, err
        return _newton.newton(self, b, s, tol, max_iter, cf)

    def newton_batch(
        self, Bl: NDArray, S0: NDArray, tol: float = TOL, max_iter: int = MAX_ITER
    ) -> tuple[NDArray, NDArray, NDArray]:
        """Vectorised Newton (:func:`smarpod_pin.dgm.newton.newton_batch`)."""
        return _newton.newton_batch(self, Bl, S0, tol, max_iter)

    def result(
        self,
        qa: Sequence[float],
        b: Sequence[float],
        s: Sequence[float],
        iterations: int,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
    ) -> DGMResult:
        """DGM result at passive values ``s``: pose from the three rotules, feasibility, mode."""
        _kernel = self._single_kernel()
        if _kernel is not None:
            sA, sB, sC = s
            out = np.empty(OUT_SIZE)
            _kernel.result(self._K, *b, float(sA), float(sB), float(sC), out)
            o = out.tolist()
            return new_result(
                o[21], iterations, o[23] != 0.0, int(o[24]),
                (qa[0], qa[1], sA, qa[2], qa[3], sB, qa[4], qa[5], sC), tuple(o[9:21]), options, self.frame,
            )
        return placement.result(self, qa, b, s, iterations, options)

    def result_from_placement(
        self,
        qa: Sequence[float],
        s: Sequence[float],
        oMj: pin.SE3,
        residual: float,
        iterations: int,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
    ) -> DGMResult:
        """DGM result from a platform-joint placement found elsewhere (the projection path)."""
        return placement.result_from_placement(self, qa, s, oMj, residual, iterations, options)

    def result_rows(
        self, Qa: NDArray, s_pass: NDArray, options: PoseOptions, workers: int | None = None
    ) -> NDArray:
        """:meth:`result` over N rows into the kernel's layout: (N, ``OUT_SIZE``).

        Actuators ``Qa`` (N, 3, 2) [m] (checked), passive values ``s_pass`` (N, 3) [m];
        the compiled kernel (:func:`smarpod_pin.dgm.kernel.result_batch`) or its numpy
        twin (:func:`smarpod_pin.dgm.rows.result_rows`).
        """
        S = np.array(s_pass, dtype=float, order="C").reshape(-1, 3)  # a copy: writable and contiguous
        fn = rows.result_rows if (kern := self._batch_kernel()) is None else kern.result_batch
        return self._run_rows(fn, Qa, S, (), options, workers)[0]

    def result_batch(
        self,
        Qa: NDArray,
        s_pass: NDArray,
        iterations: NDArray,
        options: PoseOptions,
        workers: int | None = None,
    ) -> DGMBatchResult:
        """:meth:`result_rows` as a :class:`DGMBatchResult`, with Newton's ``iterations`` (N,)."""
        out = self.result_rows(Qa, s_pass, options, workers)
        return batch_result(out, np.asarray(iterations, dtype=int).copy(), options)

    def track_batch(
        self,
        Qa: NDArray,
        S0: NDArray,
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        workers: int | None = None,
    ) -> tuple[NDArray, NDArray]:
        """:meth:`track` over N rows, as one fused loop: ``(out, status)``.

        Args:
            Qa: Actuator values (N, 3, 2) [m], already checked (:meth:`actuators_batch`).
            S0: Newton starts (N, 3) or (3,) [m].
            tol, max_iter, options: As :meth:`track`.
            workers: Threads over disjoint row ranges (``None``: one); the compiled loop
                releases the GIL.

        Returns:
            ``out`` (N, ``OUT_SIZE``) in the kernel's layout
            (:mod:`smarpod_pin.dgm.kernel_layout`: joints, placement, residual,
            iterations, feasibility, mode, pose, certificate) and ``status`` (N,) (``OK``
            or a Newton failure code). The compiled kernel
            (:func:`smarpod_pin.dgm.kernel.track_batch`) or its numpy twin
            (:func:`smarpod_pin.dgm.rows.track_rows`), bitwise equal but for the pose
            angles' trigonometry (:mod:`smarpod_pin.dgm.rows`).
        """
        S = np.empty((Qa.shape[0], 3))  # writable and contiguous, as the compiled signature wants
        S[:] = S0
        fn = rows.track_rows if (kern := self._batch_kernel()) is None else kern.track_batch
        out, status = self._run_rows(fn, Qa, S, (float(tol), int(max_iter)), options, workers, status=True)
        return out, status

    def _run_rows(
        self,
        fn: Callable[..., None],
        Qa: NDArray,
        S: NDArray,
        before: tuple[float | int, ...],
        options: PoseOptions,
        workers: int | None,
        status: bool = False,
    ) -> tuple[NDArray, NDArray | None]:
        """Run a row loop ``fn(K, Q, S, *before, conv, fixed, k0, k1, k2, out[, status])`` over
        ``workers`` row ranges; returns ``(out, status)`` (``status`` ``None`` unless asked)."""
        n = Qa.shape[0]
        Q = np.array(Qa, dtype=float, order="C").reshape(n, 6)  # a copy: writable and contiguous
        out = np.zeros((n, OUT_SIZE))
        st = np.zeros(n, dtype=np.int64) if status else None
        conv, fixed, k = self._pose_codes(options)
        K = self._K

        def run(a: int, b: int) -> None:
            tail = (out[a:b],) if st is None else (out[a:b], st[a:b])
            fn(K, Q[a:b], S[a:b], *before, conv, fixed, k[0], k[1], k[2], *tail)

        in_chunks(n, workers, run)
        return out, st

    def _pose_codes(self, options: PoseOptions) -> tuple[int, bool, tuple[float, float, float]]:
        """The kernel's convention code, fixed-pivot flag and pivot [m] for ``options``."""
        k = self._e0f if options.pivot is None else options.pivot
        pivot = (float(k[0]), float(k[1]), float(k[2]))
        return CONVENTIONS[options.convention], options.pivot_mode == "fixed", pivot

    def solve(
        self,
        q_active: ArrayLike,
        s0: Sequence[float] = (0.0, 0.0, 0.0),
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        check_travel: bool = True,
    ) -> DGMResult:
        """Newton from passive values ``s0`` [m] and the pose of the mode it reaches."""
        qa = self.actuators(q_active, check_travel)
        b = self.lines(qa)
        x, y, z, it, _ = self.newton(b, s0, tol, max_iter)
        return self.result(qa, b, (x, y, z), it, options)

    def track(
        self,
        q_active: ArrayLike,
        s0: Sequence[float] = (0.0, 0.0, 0.0),
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        check_travel: bool = True,
        require_certificate: bool = False,
    ) -> DGMResult | None:
        """The warm DGM: :meth:`solve` with its pose built, ``None`` when Newton fails.

        One call of the compiled kernel (:func:`smarpod_pin.dgm.kernel.track`) once
        loaded, else :meth:`actuators`, :meth:`lines`, :meth:`newton`, :meth:`result`
        and :meth:`pose_of` in Python. ``require_certificate``: also ``None`` unless the
        root is certified the nearest real root to ``s0`` (:func:`.newton.certified`).

        Raises:
            ShapeError, NonFiniteInputError, ActuatorLimitError: bad actuator values
                (as :meth:`actuators`).
        """
        kern = self._single_kernel()
        if kern is None:
            qa = self.actuators(q_active, check_travel)
            b = self.lines(qa)
            cf = self.coefficients(b)
            try:
                x, y, z, it, _ = _newton.newton(self, b, s0, tol, max_iter, cf)
            except ConvergenceError:
                return None
            if require_certificate and not _newton.certified(self, cf, s0, (x, y, z)):
                return None
            res = placement.result(self, qa, b, (x, y, z), it, options)
            # One result the caller will read: build its pose now (cached_property slot).
            res.__dict__["pose"] = self.frame.pose_of(res.platform[:9], res.platform[9:], options)
            return res
        try:
            raw = np.asarray(q_active)
        except (TypeError, ValueError):  # ragged
            raw = None
        if raw is None or raw.dtype.kind not in "iuf" or (raw.shape != (3, 2) and raw.shape != (6,)):
            # Raises the typed error; an object array of real numbers is accepted, as floats.
            raw = np.asarray(self.actuators(q_active, check_travel))
        arr = raw.astype(float)
        conv, fixed, k = self._pose_codes(options)
        out = np.empty(OUT_SIZE)  # per call (thread safety); indices below: OUT_*
        status = kern.track(
            self._K, arr.reshape(6), float(s0[0]), float(s0[1]), float(s0[2]), tol, max_iter, check_travel,
            conv, fixed, k[0], k[1], k[2], out,
        )
        if status != kern.OK:
            if status == kern.NON_FINITE or status == kern.OUT_OF_TRAVEL:
                # The same checks as actuators(), which raises the typed error with the values.
                self.actuators(q_active, check_travel)
                raise InvalidInputError(f"DGM kernel rejected q_active (status {status})")  # unreachable
            return None
        if require_certificate and out[OUT_CERT] == 0.0:
            return None
        o = out.tolist()
        res = new_result(
            o[21], int(o[22]), o[23] != 0.0, int(o[24]), tuple(o[0:9]), tuple(o[9:21]), options, self.frame
        )
        # The pose's rotation is a view of this call's own buffer (never written again).
        R = out[31:40].reshape(3, 3)
        res.__dict__["pose"] = new_pose(o[25], o[26], o[27], o[28], o[29], o[30], options, R)
        return res
