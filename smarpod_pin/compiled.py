"""The package's C kernels (:mod:`smarpod_pin.cbuild`) and how a call chooses them.

Four libraries, each built on its first use (or ahead: ``smarpod-pin kernels``)
and loaded in about a millisecond afterwards: :data:`POSE` (the IGM, the Jacobians, the
rotule offsets, the singularity measures; ``csrc/pose.c``), :data:`DGM` (Newton, the
placement and the pose of the DGM; ``csrc/dgm.c``), :data:`DGM_TRACK` (the warm single DGM as
one CPython function; ``csrc/dgm_track.c``) and :data:`COLLISION` (the exact collision tests;
``csrc/collision.c``). Each has a numpy (batch) and a Python (single call) twin that gives the
same floats.

``compiled=None`` (the default everywhere) runs the C kernel when it builds or is in the
cache, the twin otherwise; ``True`` requires it (``ImportError`` without a C compiler),
``False`` forces the twin. Single calls and batches take the same kernels, so the first
call of a process pays only their loading.

Batches read their input a chunk of :data:`CHUNK_ROWS` rows at a time
(:func:`map_rows`): a read-only, memory-mapped, strided or big-endian array is
converted (copied) one chunk at a time, never whole.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .cbuild import REGISTRY, CLibrary, register
from .cbuild import load as load_library
from .dgm import kernel_layout
from .pose import PoseOptions
from .workers import in_chunks

if TYPE_CHECKING:
    from .leg_maps import LegAffineMaps

_CSRC = Path(__file__).resolve().parent / "csrc"

#: Rows a batch converts and hands to a kernel at once (a few MB of input and output).
CHUNK_ROWS = 16384

_POSE_ARGS = "const double *C, const double *P, long n, int conv, int fixed, double c0, double c1, double c2"
_ONE_ARGS = ("const double *C, double x, double y, double z, double rx, double ry, double rz, int conv, "
             "int fixed, double c0, double c1, double c2")

#: The pose kernels (``csrc/pose.c``).
POSE = register(CLibrary(
    "pose",
    f"""
    void igm_batch({_POSE_ARGS}, double *out);
    void igm_one({_ONE_ARGS}, double *out);
    void offsets_batch({_POSE_ARGS}, double *out);
    void jacobian_batch({_POSE_ARGS}, double *out);
    void jacobian_one({_ONE_ARGS}, double *J, double *Jp);
    void inverse_jacobian_batch({_POSE_ARGS}, double *out);
    void measures_batch(const double *C, const double *NR, const double *P, long n, int conv, int fixed,
                        double c0, double c1, double c2, double inv_length, double *out);
    """,
    (_CSRC / "pose.c",),
))


def _defines(module: ModuleType) -> str:
    """``#define`` lines of the upper-case int and float constants of ``module`` (its layouts)."""
    items = vars(module).items()
    return "\n".join(f"#define {k} {v!r}" for k, v in items if k.isupper() and type(v) in (int, float))


_TRACK_ARGS = ("double tol, long max_iter, int conv, int fixed, double k0, double k1, double k2, "
               "double *out")

#: The DGM kernels (``csrc/dgm.c``; layouts from :mod:`smarpod_pin.dgm.kernel_layout`).
DGM = register(CLibrary(
    "dgm",
    f"""
    int track(const double *K, const double *qa, double x, double y, double z, double tol, long max_iter,
              int check_travel, int conv, int fixed, double k0, double k1, double k2, double *out);
    int newton(const double *K, const double *b, double x, double y, double z, double tol, long max_iter,
               double *out);
    void result(const double *K, const double *b, double sA, double sB, double sC, double *out);
    void track_batch(const double *K, const double *Q, const double *S0, long n, {_TRACK_ARGS},
                     int64_t *status);
    void result_batch(const double *K, const double *Q, const double *S, long n, int conv, int fixed,
                      double k0, double k1, double k2, double *out);
    """,
    (_CSRC / "dgm.c",),
    _defines(kernel_layout),
))


def _track_prelude() -> str:
    return "#include <Python.h>\n" + _defines(kernel_layout)


#: The warm single DGM as one CPython function (``csrc/dgm_track.c`` after ``csrc/dgm.c``): a
#: CPython extension of its own that returns the finished result objects, so that
#: ``robot.dgm(q, guess=previous)`` costs about the kernel's own time (a cffi call and the result
#: built in Python cost several times the solve). Where it cannot be built (no Python headers),
#: the cffi kernel serves, with the same floats.
DGM_TRACK = register(CLibrary(
    "dgm_track", "", (_CSRC / "dgm.c", _CSRC / "dgm_track.c"), _track_prelude, extension=True,
))


def _collision_codes() -> str:
    from .workspace import collision_shapes  # start-up: imported when the collision kernels are

    return _defines(collision_shapes)


#: The exact collision tests (``csrc/collision.c``; codes from
#: :mod:`smarpod_pin.workspace.collision_shapes`).
COLLISION = register(CLibrary(
    "collision",
    """
    int pair_states(const double *Q, long N, long nq, const uint8_t *mask, int stop_at_first,
                    double ill_conditioned, const double *edge_start, const double *edge_end,
                    const int64_t *face_edges, long J, const int64_t *joint_parent, const int64_t *joint_type,
                    const double *joint_axis, const int64_t *joint_idx_q, const double *joint_rotation,
                    const double *joint_translation, long G, const int64_t *geom_joint,
                    const double *geom_rotation, const double *geom_translation, const int64_t *geom_kind,
                    const double *geom_size, const double *geom_radius, const double *geom_centre, long P,
                    const int64_t *pair_first, const int64_t *pair_second, const int64_t *pair_kind,
                    const double *pair_band, int8_t *out);
    """,
    (_CSRC / "collision.c",),
    _collision_codes,
))


class Kernels:
    """A loaded C library: its ``ffi`` and ``lib`` (cffi), and pointers to arrays. For a CPython
    extension (:attr:`CLibrary.extension <smarpod_pin.cbuild.CLibrary.extension>`, e.g.
    :data:`DGM_TRACK`), ``ffi`` is ``None`` and ``lib`` the extension module itself.

    Not pickled (a pointer means nothing in another process): the objects that hold
    one drop it when they pickle and look it up again.
    """

    __slots__ = ("ffi", "lib", "name")

    def __init__(self, name: str, ffi: Any, lib: Any) -> None:
        self.name, self.ffi, self.lib = name, ffi, lib

    def ptr(self, arr: NDArray, ctype: str = "double[]") -> Any:
        """A C pointer to ``arr``'s buffer (C-contiguous, native byte order; kept alive by the caller)."""
        return self.ffi.from_buffer(ctype, arr)

    def __reduce__(self) -> tuple[Any, ...]:
        return _kernels_named, (self.name,)


_KERNELS: dict[str, Kernels | None] = {}


def _kernels_named(name: str) -> Kernels | None:
    return kernels(REGISTRY[name])


def kernels(library: CLibrary, compiled: bool | None = None) -> Kernels | None:
    """The loaded ``library`` for the choice ``compiled`` (``None``: the twin runs).

    Raises:
        ImportError: ``compiled=True`` and the library cannot be built (no C compiler).
    """
    if compiled is False:
        return None
    name = library.name
    if name not in _KERNELS:
        got = load_library(library)
        _KERNELS[name] = None if got is None else Kernels(name, *got)
    kern = _KERNELS[name]
    if compiled and kern is None:
        raise ImportError(
            f"the compiled '{name}' kernels need a C compiler (cc, gcc or clang; see `smarpod-pin "
            "kernels --status`)"
        )
    return kern


def load_all() -> dict[str, bool]:
    """Load (building first if needed) every library of the package (:data:`smarpod_pin.cbuild.REGISTRY`):
    ``{name: loaded}``."""
    return {name: kernels(lib) is not None for name, lib in REGISTRY.items()}


def pose_kernels(compiled: bool | None = None) -> Kernels | None:
    """:data:`POSE`, loaded (see :func:`kernels`)."""
    k = _KERNELS.get("pose", False)
    if k is not False and compiled is None:
        return k  # type: ignore[return-value]
    return kernels(POSE, compiled)


def pose_codes(
    options: PoseOptions, e_home: NDArray | Sequence[float]
) -> tuple[int, int, float, float, float]:
    """``(convention code, fixed pivot, c0, c1, c2)`` of ``options``: the pivot ``c`` at home [m]."""
    if options.pivot is None:
        c0, c1, c2 = (float(v) for v in e_home)
    else:
        c0, c1, c2 = options.pivot
    return kernel_layout.CONVENTIONS[options.convention], int(options.pivot_mode == "fixed"), c0, c1, c2


def chunk_ranges(a: int, b: int, rows: int | None = None) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` of the chunks of at most ``rows`` (default :data:`CHUNK_ROWS`) rows of ``[a, b)``."""
    step = CHUNK_ROWS if rows is None else min(rows, CHUNK_ROWS)
    for s in range(a, b, step):
        yield s, min(s + step, b)


def native_rows(a: NDArray) -> NDArray:
    """``a`` as a C-contiguous float64 array in the machine's byte order (a copy only if it is not)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def for_chunks(n: int, workers: int | None, fn: Callable[[int, int], None], rows: int | None = None) -> None:
    """``fn(start, stop)`` over the chunks of at most ``rows`` (default :data:`CHUNK_ROWS`) rows of
    ``[0, n)``: ``workers`` threads over row ranges (:func:`smarpod_pin.workers.in_chunks`), the
    chunks of a range in order (:func:`chunk_ranges`)."""

    def run(a: int, b: int) -> None:
        for s, e in chunk_ranges(a, b, rows):
            fn(s, e)

    in_chunks(n, workers, run)


def map_rows(
    inputs: NDArray,
    row_shape: tuple[int, ...],
    workers: int | None,
    chunk: Callable[..., None],
    dtype: Any = np.float64,
    with_start: bool = False,
) -> NDArray:
    """Output ``(N, *row_shape)`` of ``chunk(rows, out_rows)`` over the rows of ``inputs`` (N, ...).

    ``rows`` is a chunk of at most :data:`CHUNK_ROWS` rows, C-contiguous float64 in the
    machine's byte order (:func:`native_rows`: a strided, big-endian or memory-mapped
    input is converted one chunk at a time); ``out_rows`` the matching rows of the output
    (``with_start``: ``chunk(rows, out_rows, start)``, ``start`` the chunk's first row).
    ``workers`` threads over row ranges (:func:`for_chunks`).
    """
    n = inputs.shape[0]
    out = np.empty((n, *row_shape), dtype=dtype)

    def one(s: int, e: int) -> None:
        if with_start:
            chunk(native_rows(inputs[s:e]), out[s:e], s)
        else:
            chunk(native_rows(inputs[s:e]), out[s:e])

    for_chunks(n, workers, one)
    return out


def pose_batch(
    name: str,
    twin: Callable[[NDArray, NDArray], None],
    maps: LegAffineMaps,
    poses: NDArray,
    e_home: NDArray,
    options: PoseOptions,
    workers: int | None,
    row_shape: tuple[int, ...],
    compiled: bool | None = None,
) -> NDArray:
    """Output ``(N, *row_shape)`` over ``poses`` (N, 6) [m, rad] read in ``options``: the C pose
    kernel ``name`` when the pose kernels load (:func:`pose_kernels` of ``compiled``), else its
    numpy twin ``twin(rows, out_rows)``; either a chunk of rows at a time (:func:`map_rows`) on
    ``workers`` threads. The kernel reads the robot's constants
    (:attr:`LegAffineMaps.kernel_constants`) and the pose codes (:func:`pose_codes`)."""
    kern = pose_kernels(compiled)
    if kern is None:
        return map_rows(poses, row_shape, workers, twin)
    fn = getattr(kern.lib, name)
    C = kern.ptr(maps.kernel_array)
    codes = pose_codes(options, e_home)

    def chunk(P: NDArray, out: NDArray) -> None:
        fn(C, kern.ptr(P), P.shape[0], *codes, kern.ptr(out))

    return map_rows(poses, row_shape, workers, chunk)
