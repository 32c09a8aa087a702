"""Input checks shared by the public functions (typed errors, never ``assert``).

The rules, the same for every public function:

- a **number** is a real ``int`` or ``float`` (numpy's included); ``bool``, ``complex``,
  strings and ``None`` are refused with :class:`~smarpod_pin.exceptions.ArgumentTypeError`,
  NaN and infinities with :class:`~smarpod_pin.exceptions.NonFiniteInputError`, values out
  of the argument's range with :class:`~smarpod_pin.exceptions.OutOfRangeError`;
- an **array** holds real numbers (no complex, boolean, string or ragged input) of the
  documented shape (:class:`~smarpod_pin.exceptions.ShapeError`), all finite;
- a **pose** is a :class:`~smarpod_pin.pose.Pose` where one pose is taken; batches of poses
  are (N, 6) arrays. A tuple or array where a ``Pose`` is required is refused (build one
  with ``Pose(*values)`` or ``Pose.from_array(values)``);
- a **length** or an **angle** is at most :data:`~smarpod_pin.bounds.MAX_LENGTH` [m] or
  :data:`~smarpod_pin.bounds.MAX_ANGLE` [rad] in magnitude (:func:`length`,
  :func:`length_array`, :func:`angle_array`), checked before any arithmetic that could
  overflow; a **direction** is a finite non-zero vector, normalised without overflow
  (:func:`direction`).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bounds import MAX_ANGLE, MAX_LENGTH
from .exceptions import (
    ArgumentTypeError,
    NonFiniteInputError,
    OutOfRangeError,
    ShapeError,
    UnknownOptionError,
)


def _safe_shape(value: object) -> tuple[int, ...]:
    try:
        return tuple(np.shape(value))
    except Exception:  # ragged nested sequences: numpy refuses to give a shape
        return ()


def finite_array(name: str, value: ArrayLike, shape: Sequence[int | None], expected: str) -> NDArray:
    """Return ``value`` as a float64 array of ``shape`` (``None`` = any size), all finite.

    Raises:
        ArgumentTypeError: complex, boolean, string or other non-numeric entries.
        ShapeError: ragged input, wrong number of dimensions or size.
        NonFiniteInputError: NaN or infinity anywhere.
    """
    arr = real_array(name, value, expected)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise ShapeError(name, expected, arr.shape)
    if not all_finite(arr):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = "" if arr.ndim == 0 else f"[{', '.join(map(str, bad))}]"
        raise NonFiniteInputError(f"{name}{where}", arr[tuple(bad)].item() if arr.ndim else arr.item())
    return arr


#: Rows per block of the checks of a large array (their temporaries stay a few MB).
CHECK_ROWS = 65536


def all_finite(arr: NDArray) -> bool:
    """Whether every entry of ``arr`` is finite, checked a block of rows at a time."""
    if arr.ndim == 0 or arr.shape[0] <= CHECK_ROWS:
        return bool(np.isfinite(arr).all())
    return all(bool(np.isfinite(arr[s : s + CHECK_ROWS]).all()) for s in range(0, arr.shape[0], CHECK_ROWS))


def real_array(name: str, value: ArrayLike, expected: str) -> NDArray:
    """``value`` as a float64 array of any shape, refusing what :func:`finite_array` refuses.

    Finiteness and shape are left to the caller (which reports them in its own terms).
    """
    if isinstance(value, (str, bytes)) or value is None:
        raise ArgumentTypeError(name, value, f"an array of real numbers of shape {expected}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged
        raise ShapeError(name, expected, _safe_shape(value)) from exc
    kind = raw.dtype.kind
    if kind == "f" and raw.dtype.itemsize == 8:
        return raw  # float64 of either byte order, as it is: the batches convert a chunk at a time
    if kind in "iuf" or (kind == "O" and all(_is_real(v) for v in raw.ravel().tolist())):
        return np.asarray(raw, dtype=float)
    what = {"c": "real numbers (not complex)", "b": "numbers (not booleans)"}.get(kind, "real numbers")
    raise ArgumentTypeError(name, value, f"an array of {what} of shape {expected}")


def _is_real(value: object) -> bool:
    if type(value) is float or type(value) is int:  # the common cases, without the ABC check
        return True
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real(
    name: str,
    value: Any,
    unit: str = "",
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """``value`` as a finite float within ``[lo, hi]`` (open ends with ``lo_open``/``hi_open``).

    Raises:
        ArgumentTypeError: not a real number (bool, complex, str, None...).
        NonFiniteInputError: NaN or infinity.
        OutOfRangeError: outside the range (the message gives it with ``unit``).
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if not _is_real(value):
        raise ArgumentTypeError(name, value, f"a real number{f' [{unit}]' if unit else ''}")
    x = float(value)
    if not math.isfinite(x):
        raise NonFiniteInputError(name, value)
    below = lo is not None and (x <= lo if lo_open else x < lo)
    above = hi is not None and (x >= hi if hi_open else x > hi)
    if below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise OutOfRangeError(name, value, f"{left}{lo_s}, {hi_s}{right}{f' {unit}' if unit else ''}")
    return x


def positive(name: str, value: Any, unit: str = "", hi: float | None = None) -> float:
    """A finite float in ``(0, hi]``."""
    if type(value) is float and 0.0 < value < math.inf and (hi is None or value <= hi):
        return value  # the common case, checked in full (NaN fails every comparison)
    return real(name, value, unit, lo=0.0, lo_open=True, hi=hi)


def integer(name: str, value: Any, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int (Python or numpy integer, not bool or float) within ``[lo, hi]``.

    Raises:
        ArgumentTypeError: not an integer. OutOfRangeError: outside the range.
    """
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(name, value, "an integer")
    n = int(value)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise OutOfRangeError(name, value, f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
    return n


def flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool (Python or numpy), else :class:`ArgumentTypeError`."""
    if value is True or value is False:  # the common case first
        return value
    if not isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(name, value, "True or False")
    return bool(value)


def option(name: str, value: str, valid: Sequence[str]) -> str:
    """Check that ``value`` is one of ``valid``."""
    if not isinstance(value, str) or value not in valid:
        raise UnknownOptionError(name, value, valid)
    return value


def path_arg(name: str, value: Any) -> Path:
    """``value`` (a ``str`` or ``os.PathLike``) as a :class:`~pathlib.Path`.

    Raises:
        ArgumentTypeError: anything else, an empty string, or one with a NUL character (no
            file system takes it).
    """
    if isinstance(value, (str, os.PathLike)) and str(value) != "" and "\x00" not in str(value):
        return Path(value)
    raise ArgumentTypeError(name, value, "a file path (str or pathlib.Path, without NUL characters)")


def length(name: str, value: Any, *, positive: bool = False) -> float:
    """A length [m]: a finite real within +-:data:`~smarpod_pin.bounds.MAX_LENGTH`, or in
    ``(0, MAX_LENGTH]`` with ``positive``.

    Raises:
        ArgumentTypeError, NonFiniteInputError, OutOfRangeError: as :func:`real`.
    """
    if positive:
        return real(name, value, "m", lo=0.0, lo_open=True, hi=MAX_LENGTH)
    return real(name, value, "m", lo=-MAX_LENGTH, hi=MAX_LENGTH)


def within(name: str, arr: NDArray, bound: float, unit: str) -> NDArray:
    """``arr`` (finite floats, any shape) if every entry is at most ``bound`` in magnitude.

    Raises:
        OutOfRangeError: naming the first entry beyond it (its index), its value and the range.
    """
    big = np.abs(arr) > bound
    if big.any():
        bad = tuple(int(i) for i in np.argwhere(big)[0])
        where = f"[{', '.join(map(str, bad))}]" if bad else ""
        raise OutOfRangeError(f"{name}{where}", float(arr[bad]), f"[{-bound:g}, {bound:g}] {unit}")
    return arr


def length_array(name: str, value: ArrayLike, shape: Sequence[int | None], expected: str) -> NDArray:
    """:func:`finite_array` of lengths [m], each within +-:data:`~smarpod_pin.bounds.MAX_LENGTH`."""
    return within(name, finite_array(name, value, shape, expected), MAX_LENGTH, "m")


def angle_array(name: str, value: ArrayLike, shape: Sequence[int | None], expected: str) -> NDArray:
    """:func:`finite_array` of angles [rad], each within +-:data:`~smarpod_pin.bounds.MAX_ANGLE`."""
    return within(name, finite_array(name, value, shape, expected), MAX_ANGLE, "rad")


def direction(name: str, value: ArrayLike) -> NDArray:
    """A unit vector (3,) along ``value``: finite, not zero, normalised without overflow or
    underflow (scaled by its largest entry first), so ``(1e200, 1e200, 1e200)`` and
    ``(1e-300, 0, 0)`` are directions like any other.

    Raises:
        ArgumentTypeError, ShapeError, NonFiniteInputError: as :func:`finite_array`.
        OutOfRangeError: the zero vector (no direction).
    """
    a = finite_array(name, value, (3,), "(3,) [-], a direction")
    top = float(np.abs(a).max())
    if top == 0.0:
        raise OutOfRangeError(f"norm of {name}", 0.0, "(0, inf) (a direction: a non-zero vector)")
    u = a / top
    return u / float(np.sqrt(u @ u))
