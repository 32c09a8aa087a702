"""The compiled batch loops (:mod:`smarpod_pin.batch_kernel`) and how a batch chooses them.

A batch API runs its compiled loop when numba imports (the ``fast`` extra) and its
vectorised numpy form otherwise; both give the same floats (each module says how).
``compiled=None`` (the default everywhere) means that choice; ``True`` requires the
compiled loop (``ImportError`` without numba), ``False`` forces numpy. numba is
imported on the first compiled batch only (about 0.3 s once per process, then the
machine code comes from numba's on-disk cache): ``import smarpod_pin`` and the single
calls never pay it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .pose import PoseOptions, poses_array
from .workers import in_chunks

if TYPE_CHECKING:
    from .leg_maps import LegAffineMaps

#: A compiled pose loop: ``loop(C, P, conv, fixed, c0, c1, c2, out)`` over the rows of ``P``.
PoseLoop = Callable[..., None]

#: Convention codes of the compiled loops.
CONVENTION_CODES: dict[str, int] = {"thesis": 0, "smaract": 1}


#: The compiled modules imported so far in this process, by name.
_LOADED: dict[str, ModuleType] = {}


@functools.cache
def load(name: str) -> ModuleType | None:
    """The compiled module ``name`` (imported on the first call), or ``None`` when numba is missing."""
    import importlib

    try:
        module = importlib.import_module(name)
    except ImportError:
        return None
    _LOADED[name] = module
    return module


def loaded(name: str) -> ModuleType | None:
    """The compiled module ``name`` if :func:`load` imported it already, else ``None`` (imports nothing)."""
    return _LOADED.get(name)


def batch_kernel(compiled: bool | None = None) -> ModuleType | None:
    """The compiled batch module for the choice ``compiled`` (``None``: numpy's form)."""
    if compiled is False:
        return None
    kern = load("smarpod_pin.batch_kernel")
    if compiled and kern is None:
        raise ImportError("compiled batch loops need numba (pip install 'smarpod-pin[fast]')")
    return kern


def pose_codes(options: PoseOptions, e_home: NDArray) -> tuple[int, bool, float, float, float]:
    """``(convention code, fixed pivot, c0, c1, c2)`` of ``options``: the pivot ``c`` at home [m]."""
    c = options.pivot_point(np.asarray(e_home, dtype=float))
    fixed = options.pivot_mode == "fixed"
    return CONVENTION_CODES[options.convention], fixed, float(c[0]), float(c[1]), float(c[2])


def run_pose_loop(
    loop: PoseLoop,
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: NDArray,
    options: PoseOptions,
    workers: int | None,
    row_shape: tuple[int, ...],
) -> NDArray:
    """Output (N, *row_shape) of a compiled pose ``loop`` over ``poses`` (N, 6) [m, rad] read in
    ``options``: the robot's constants (:attr:`LegAffineMaps.kernel_constants`), the pose codes
    (:func:`pose_codes`), ``workers`` threads over row ranges (:func:`smarpod_pin.workers.in_chunks`)."""
    P = np.ascontiguousarray(poses_array(poses))
    n = P.shape[0]
    out = np.empty((n, *row_shape))
    C = maps.kernel_constants
    codes = pose_codes(options, np.asarray(e_home, dtype=float))

    def run(a: int, b: int) -> None:
        loop(C, P[a:b], *codes, out[a:b])

    in_chunks(n, workers, run)
    return out
