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
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from .pose import PoseOptions

#: Convention codes of the compiled loops.
CONVENTION_CODES: dict[str, int] = {"thesis": 0, "smaract": 1}


@functools.cache
def _batch_kernel() -> ModuleType | None:
    try:
        from . import batch_kernel
    except ImportError:
        return None
    return batch_kernel


def batch_kernel(compiled: bool | None = None) -> ModuleType | None:
    """The compiled batch module for the choice ``compiled`` (``None``: numpy's form)."""
    if compiled is False:
        return None
    kern = _batch_kernel()
    if compiled and kern is None:
        raise ImportError("compiled batch loops need numba (pip install 'smarpod-pin[fast]')")
    return kern


def pose_codes(options: PoseOptions, e_home: NDArray) -> tuple[int, bool, float, float, float]:
    """``(convention code, fixed pivot, c0, c1, c2)`` of ``options``: the pivot ``c`` at home [m]."""
    c = options.pivot_point(np.asarray(e_home, dtype=float))
    fixed = options.pivot_mode == "fixed"
    return CONVENTION_CODES[options.convention], fixed, float(c[0]), float(c[1]), float(c[2])
