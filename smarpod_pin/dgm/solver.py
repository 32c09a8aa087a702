r"""The DGM solver of one robot: its equations, Newton, the placement, and the compiled kernel.

:class:`DGMSolver` is :class:`~smarpod_pin.dgm.equations.DGMEquations` (the constants,
immutable) plus the solves: :meth:`DGMSolver.newton` and :meth:`DGMSolver.result` run the
compiled kernel (``csrc/dgm.c``) when it loads (a C compiler), else the plain-float
Python path (:func:`smarpod_pin.dgm.newton.newton`, :func:`smarpod_pin.dgm.placement.result`);
:meth:`DGMSolver.track` is the whole warm DGM in one kernel call. Both paths give the same
results (tested to 1e-15 m; bitwise equal on the nominal robot; ``kernel=False`` forces
the Python path).

Speed
-----
The warm call (:meth:`DGMSolver.track`: checks, lines, Newton, placement, residual,
feasibility, mode and pose) is a few hundred float operations, about 0.4 us in C. Results and
poses of the hot path are built without re-validating what the solver computed itself
(:func:`~smarpod_pin.dgm.result.new_result`); where the CPython extension
:data:`~smarpod_pin.compiled.DGM_TRACK` loads (``csrc/dgm_track.c``), one C call reads the
actuator array, solves and builds the result objects (:meth:`DGMSolver.track`, and
:meth:`DGMSolver.warm`, the default warm call ``SmarPod.dgm`` takes), several times faster than
the cffi kernel with its result built in Python. ``benchmarks/bench_dgm.py`` prints the figures
of every path.

State: nothing is written after construction but the lazily looked-up kernels (the same for
every thread), and every call allocates its own output buffer, so one solver serves any number
of threads; it pickles (the kernels, the extension's bound function and the C pointers are
dropped, and looked up again in the other process).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, NoReturn

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..assembly import Assembly
from ..compiled import DGM, DGM_TRACK, Kernels, for_chunks, kernels, native_rows, pose_codes
from ..exceptions import ConvergenceError, InvalidInputError
from ..leg_maps import LegAffineMaps
from ..limits import Limits
from ..pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions
from . import newton as _newton
from . import placement, rows
from .equations import MAX_ITER, TOL, DGMEquations
from .equations import kernel_constants as constants
from .kernel_layout import (
    LINE_SEARCH,
    NON_FINITE,
    OK,
    OUT_CERT,
    OUT_OF_TRAVEL,
    OUT_SIZE,
    SINGULAR,
)
from .kernel_layout import MAX_ITER as MAX_ITER_CODE
from .result import DGMBatchResult, DGMResult, batch_result, new_pose, new_result


def kernel_module() -> Kernels | None:
    """The compiled DGM kernels (:data:`smarpod_pin.compiled.DGM`), or ``None`` without a C compiler."""
    return kernels(DGM)


def __getattr__(name: str) -> object:
    # HAS_KERNEL (``True`` when the compiled DGM kernels load) is read on demand: importing
    # this module loads no library (start-up); the first solve does.
    if name == "HAS_KERNEL":
        return kernel_module() is not None
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: ConvergenceError names of the kernel's Newton failure codes.
_KERNEL_FAILURES = {
    MAX_ITER_CODE: "DGM Newton", SINGULAR: "DGM Newton (singular Jacobian)",
    LINE_SEARCH: "DGM Newton (line search)",
}
_F8 = np.dtype(np.float64)  # native float64 (a big-endian array is converted first)
_SCRATCH = threading.local()  # each thread's buffers of DGMSolver.newton (its own: thread-safe)


def _newton_buffers(kern: Kernels) -> tuple[Any, Any]:
    """This thread's C buffers of :meth:`DGMSolver.newton` and :meth:`DGMSolver.result`: the nine
    line coefficients and Newton's five outputs, made once per thread (allocating them per call
    cost more than the solve)."""
    bufs = getattr(_SCRATCH, "newton", None)
    if bufs is None or bufs[0] is not kern.ffi:
        bufs = _SCRATCH.newton = (kern.ffi, kern.ffi.new("double[9]"), kern.ffi.new("double[5]"))
    return bufs[1], bufs[2]


def _no_warm(q_active: ArrayLike, guess: object) -> None:
    """:meth:`DGMSolver.warm` where the compiled function does not load: always the general path."""
    return None


class DGMSolver(DGMEquations):
    """The DGM of one robot: Newton in the passive values and the pose recovery.

    Args:
        assembly, maps, limits: The robot's parts (as :class:`DGMEquations`).
        kernel: Use the compiled C kernels (:data:`smarpod_pin.compiled.DGM`): ``None``
            (default) when they build or are in the cache, ``True`` always (``ImportError``
            without a C compiler), ``False`` never (the Python and numpy paths).

    Single calls and batches use the same kernels, loaded on the first call (about a
    millisecond from the cache). The compiled and Python paths do the same IEEE
    operations in the same order (bitwise equal, tested on nominal and calibrated
    robots): which one ran cannot be seen in the results.

    Attributes:
        uses_kernel: ``True`` when the compiled kernel is (or will be) used.
    """

    def __init__(
        self, assembly: Assembly, maps: LegAffineMaps, limits: Limits, kernel: bool | None = None
    ) -> None:
        super().__init__(assembly, maps, limits)
        if kernel is True:
            kernels(DGM, True)  # ImportError without a C compiler
        self._kernel_choice = kernel
        # The constants packed for the kernel and its numpy twin (smarpod_pin.dgm.rows).
        self._K = constants(self)
        self._K.flags.writeable = False
        self._default_codes = pose_codes(DEFAULT_POSE_OPTIONS, self._e0f)

    def __getstate__(self) -> dict[str, Any]:
        # Without the C pointer of the constants and the loaded extension's function (they mean
        # nothing in another process; looked up again there on the first call).
        return {k: v for k, v in self.__dict__.items() if k not in ("_Kp", "_track_fn", "warm")}

    @property
    def uses_kernel(self) -> bool:
        """``True`` when the compiled kernels are used (``kernel=None``: whenever they load)."""
        return self._kernel_choice is not False and kernel_module() is not None

    def _kernels(self) -> tuple[Kernels, Any] | None:
        """The kernels and the pointer to the constants, or ``None`` for the Python and numpy paths."""
        got = self.__dict__.get("_Kp")
        if got is not None:
            return got
        if self._kernel_choice is False:
            return None
        kern = kernels(DGM, self._kernel_choice)
        if kern is None:
            return None
        got = self.__dict__["_Kp"] = (kern, kern.ptr(self._K))
        return got

    def _track_one(self) -> tuple[Any, tuple[Any, ...], tuple[Any, ...]] | None:
        """``(module, ctx, default options)`` of the compiled warm DGM
        (:data:`smarpod_pin.compiled.DGM_TRACK`, ``csrc/dgm_track.c``), or ``None`` where it does
        not load (then the cffi kernel or the Python path runs): looked up once per solver."""
        got = self.__dict__.get("_track_fn", False)
        if got is not False:
            return got
        ext = None if self._kernel_choice is False else kernels(DGM_TRACK)
        got = None
        if ext is not None:
            ctx = (self._K, DGMResult, Pose, self.frame)
            got = (ext.lib, ctx, self._track_options(DEFAULT_POSE_OPTIONS))
        self.__dict__["_track_fn"] = got
        return got

    def warm(self, q_active: ArrayLike, guess: object) -> DGMResult | None:
        """The default warm DGM from a previous result, when the compiled function serves it.

        What :func:`smarpod_pin.dgm.selection.solve` returns for ``guess`` a :class:`DGMResult`
        and every other argument at its default (``select="track"``, :data:`TOL`,
        :data:`MAX_ITER`, the default pose options, travel checked): Newton from the guess's
        passive values, in one call of ``warm_one`` (``csrc/dgm_track.c``). ``None`` in every
        other case (no compiled function, another guess, Newton failed, bad actuator values:
        the caller's general path then runs, and falls back or raises the typed error).

        The first call binds ``warm_one`` to this solver's constants as the instance's own
        ``warm`` (a :func:`functools.partial`, dropped when the solver pickles), so that later
        calls go straight to C.
        """
        one = self._track_one()
        if one is None:
            self.__dict__["warm"] = _no_warm
            return None
        ext, ctx, default = one
        fn = self.__dict__["warm"] = partial(ext.warm_one, ctx, TOL, MAX_ITER, default)
        return fn(q_active, guess)

    def _track_options(self, options: PoseOptions) -> tuple[Any, ...]:
        """``opts`` of ``track_one``: ``options``, its kernel codes and its three fields."""
        return (options, *self._pose_codes(options), options.convention, options.pivot, options.pivot_mode)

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
        got = self._kernels()
        if got is not None:
            kern, Kp = got
            lines, out = _newton_buffers(kern)
            lines[0:9] = b  # cffi converts each entry to a C double (a TypeError for a non-number)
            status = kern.lib.newton(Kp, lines, float(s[0]), float(s[1]), float(s[2]), float(tol),
                                     int(max_iter), out)
            x, y, z, it, err = out
            if status:
                raise ConvergenceError(_KERNEL_FAILURES[status], err, tol, int(it))
            return x, y, z, int(it), err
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
        got = self._kernels()
        if got is not None:
            kern, Kp = got
            sA, sB, sC = s
            out = np.empty(OUT_SIZE)
            lines, _ = _newton_buffers(kern)
            lines[0:9] = b  # cffi converts each entry to a C double (a TypeError for a non-number)
            kern.lib.result(Kp, lines, float(sA), float(sB), float(sC), kern.ptr(out))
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
        the compiled kernel (``result_batch`` of ``csrc/dgm.c``) or its numpy
        twin (:func:`smarpod_pin.dgm.rows.result_rows`).
        """
        S = np.array(s_pass, dtype=float, order="C").reshape(-1, 3)  # a copy: writable and contiguous
        got = self._kernels()
        fn = rows.result_rows if got is None else _c_rows(got, "result_batch")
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
            (``track_batch`` of ``csrc/dgm.c``) or its numpy twin
            (:func:`smarpod_pin.dgm.rows.track_rows`), bitwise equal but for the pose
            angles' trigonometry (:mod:`smarpod_pin.dgm.rows`).
        """
        got = self._kernels()
        fn = rows.track_rows if got is None else _c_rows(got, "track_batch")
        S = np.asarray(S0, dtype=float)
        out, status = self._run_rows(fn, Qa, S, (float(tol), int(max_iter)), options, workers, status=True)
        return out, status  # type: ignore[return-value]

    def track_chunks(
        self,
        Qa: NDArray,
        S0: NDArray,
        sink: Callable[[NDArray, NDArray, int, int], None],
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        workers: int | None = None,
    ) -> None:
        """:meth:`track_batch` handing each chunk's ``(out, status)`` of rows ``a:b`` to
        ``sink(out, status, a, b)`` (the rows are not kept: the caller keeps what it needs)."""
        got = self._kernels()
        fn = rows.track_rows if got is None else _c_rows(got, "track_batch")
        S = np.asarray(S0, dtype=float)
        self._run_rows(fn, Qa, S, (float(tol), int(max_iter)), options, workers, True, sink)  # type: ignore[arg-type]

    def _run_rows(
        self,
        fn: Callable[..., None],
        Qa: NDArray,
        S: NDArray,
        before: tuple[float | int, ...],
        options: PoseOptions,
        workers: int | None,
        status: bool = False,
        sink: Callable[[NDArray, NDArray | None, int, int], None] | None = None,
    ) -> tuple[NDArray | None, NDArray | None]:
        """Run a row loop ``fn(K, Q, S, *before, conv, fixed, k0, k1, k2, out[, status])`` over
        ``workers`` row ranges, a chunk of :data:`~smarpod_pin.compiled.CHUNK_ROWS` rows at a time
        (each converted to contiguous native floats on its own); returns ``(out, status)``
        (``status`` ``None`` unless asked). With ``sink``, each chunk's ``(out, status, a, b)``
        goes to ``sink(out, status, a, b)`` instead, and ``(None, None)`` is returned: the
        (N, ``OUT_SIZE``) rows are never held at once. ``S``: (N, 3), or (3,) for every row."""
        n = Qa.shape[0]
        Q = Qa.reshape(n, 6)  # a view of the checked actuators (converted chunk by chunk)
        keep = sink is None
        out = np.zeros((n, OUT_SIZE)) if keep else None
        st = np.zeros(n, dtype=np.int64) if status and keep else None
        codes = self._pose_codes(options)
        K = self._K
        S_all = np.broadcast_to(S, (n, 3))

        def one(c: int, e: int) -> None:
            oc = out[c:e] if out is not None else np.zeros((e - c, OUT_SIZE))
            sc = (st[c:e] if st is not None else np.zeros(e - c, dtype=np.int64)) if status else None
            tail = (oc,) if sc is None else (oc, sc)
            Qc, Sc = native_rows(Q[c:e]), native_rows(S_all[c:e])
            fn(K, Qc, Sc, *before, *codes, *tail)
            if sink is not None:
                sink(oc, sc, c, e)

        for_chunks(n, workers, one)
        return out, st

    def _pose_codes(self, options: PoseOptions) -> tuple[int, int, float, float, float]:
        """The kernel's convention code, fixed-pivot flag and pivot [m] for ``options``
        (:func:`smarpod_pin.compiled.pose_codes`; the default options' made once)."""
        return self._default_codes if options is DEFAULT_POSE_OPTIONS else pose_codes(options, self._e0f)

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

        One call of ``track_one`` (the CPython extension, ``csrc/dgm_track.c``) where it loads
        and ``q_active`` is a native float64 array (3, 2) or (6,); else one call of the cffi
        kernel (``track`` of ``csrc/dgm.c``, ``q_active`` converted first); else, without the
        kernels, :meth:`actuators`, :meth:`lines`, Newton (:func:`.newton.newton`), the
        placement (:func:`.placement.result`) and the pose (:meth:`ResultFrame.pose_of
        <smarpod_pin.dgm.result.ResultFrame.pose_of>`) in Python: the same floats.
        ``require_certificate``: also ``None`` unless the root is certified the nearest real
        root to ``s0`` (:func:`.newton.certified`).

        Raises:
            ShapeError, NonFiniteInputError, ActuatorLimitError: bad actuator values
                (as :meth:`actuators`).
        """
        one = self._track_one()
        if one is not None:
            ext, ctx, default = one
            opts = default if options is DEFAULT_POSE_OPTIONS else self._track_options(options)
            res = ext.track_one(
                ctx, q_active, s0[0], s0[1], s0[2], tol, max_iter, check_travel, require_certificate, opts
            )
            if res is None or type(res) is DGMResult:
                return res
            if res is not NotImplemented:  # NON_FINITE or OUT_OF_TRAVEL
                self._refused(q_active, check_travel, res)
            # NotImplemented: q_active is not a native float array (3, 2) or (6,), or the pose is
            # not finite: the cffi kernel's path converts it, or raises the typed error
        got = self._kernels()
        if got is None:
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
        kern, Kp = got
        arr = q_active
        if not (
            type(arr) is np.ndarray and arr.dtype is _F8 and (arr.shape == (3, 2) or arr.shape == (6,))
            and arr.flags.c_contiguous
        ):  # anything but a native float array (3, 2) or (6,): converted, or refused with a typed error
            try:
                raw = np.asarray(q_active)
            except (TypeError, ValueError):  # ragged
                raw = None
            if raw is None or raw.dtype.kind not in "iuf" or (raw.shape != (3, 2) and raw.shape != (6,)):
                # Raises the typed error; an object array of real numbers is accepted, as floats.
                raw = np.asarray(self.actuators(q_active, check_travel))
            arr = np.ascontiguousarray(raw, dtype=np.float64)
        codes = self._pose_codes(options)
        out = np.empty(OUT_SIZE)  # per call (thread safety); indices below: OUT_*
        status = kern.lib.track(
            Kp, kern.ptr(arr), float(s0[0]), float(s0[1]), float(s0[2]), tol, max_iter, check_travel, *codes,
            kern.ptr(out),
        )
        if status != OK:
            if status in (NON_FINITE, OUT_OF_TRAVEL):
                self._refused(q_active, check_travel, status)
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


    def _refused(self, q_active: ArrayLike, check_travel: bool, status: int) -> NoReturn:
        """Raise the typed error of actuator values a kernel refused (``NON_FINITE``,
        ``OUT_OF_TRAVEL``): :meth:`actuators` makes the same checks and names the values."""
        self.actuators(q_active, check_travel)
        raise InvalidInputError(f"DGM kernel rejected q_active (status {status})")  # unreachable


def _c_rows(got: tuple[Kernels, Any], name: str) -> Callable[..., None]:
    """The C row loop ``name`` (``track_batch`` or ``result_batch``) with the numpy rows' signature
    ``fn(K, Q, S, *before, conv, fixed, k0, k1, k2, out[, status])`` (contiguous float64 arrays)."""
    kern, Kp = got
    fn, ptr = getattr(kern.lib, name), kern.ptr

    def run(K: NDArray, Q: NDArray, S: NDArray, *args: Any) -> None:
        if name == "track_batch":
            *codes, out, status = args
            fn(Kp, ptr(Q), ptr(S), Q.shape[0], *codes, ptr(out), ptr(status, "int64_t[]"))
        else:
            *codes, out = args
            fn(Kp, ptr(Q), ptr(S), Q.shape[0], *codes, ptr(out))

    return run
