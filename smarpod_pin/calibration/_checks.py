"""Argument checks of the calibration API: typed errors naming the argument, the value and what it must be.

Numbers, arrays, flags, options and paths follow :mod:`smarpod_pin._validate` (a number is a
real ``int`` or ``float``, never a bool or a string; a flag is ``True`` or ``False``). The
calibration's own kinds of argument are checked here: its objects (a
:class:`~.measurements.MeasurementSet` where measurements go: a file path is refused with the
function that reads it), sequences of names and glob patterns (a bare string, which Python would
iterate letter by letter, is refused), row selections, labels, seeds, and the numbers in (0, 1)
(tolerances and probabilities; a measurement set is checked by
:func:`.measurements.measurement_set`).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import integer, positive, real
from ..exceptions import ArgumentTypeError, OutOfRangeError, PlacementError, ShapeError

#: Largest defect of orthonormality of a rotation, ``max |R^T R - I|`` [-] (as a scene's placements).
ORTHONORMAL_TOLERANCE: float = 1e-9


def instance(name: str, value: Any, cls: type | tuple[type, ...], expected: str,
             optional: bool = False) -> Any:
    """``value`` if it is a ``cls`` (or ``None`` with ``optional``), else :class:`ArgumentTypeError`."""
    if optional and value is None:
        return None
    if isinstance(value, cls) and not isinstance(value, (bool, np.bool_)):
        return value
    raise ArgumentTypeError(name, value, expected + (" or None" if optional else ""))


def strings(name: str, value: Any, what: str = "strings", nonempty: bool = True) -> tuple[str, ...]:
    """``value`` (a list or tuple of strings, each non-empty with ``nonempty``) as a tuple.

    Raises:
        ArgumentTypeError: a bare string, a non-sequence, or a non-string entry (named by index).
    """
    expected = f"a list or tuple of {what}"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        hint = " (one: ('A.*',))" if isinstance(value, str) else ""
        raise ArgumentTypeError(name, value, expected + hint)
    out = tuple(value.tolist() if isinstance(value, np.ndarray) else value)
    for k, v in enumerate(out):
        if not isinstance(v, str) or (nonempty and not v):
            raise ArgumentTypeError(f"{name}[{k}]", v, "a non-empty string" if nonempty else "a string")
    return out


def text(name: str, value: Any, optional: bool = False) -> str | None:
    """``value`` if it is a ``str`` (or ``None`` with ``optional``)."""
    return instance(name, value, str, "a string", optional)


def seed(name: str, value: Any) -> int:
    """A random seed: an integer >= 0 (numpy's generators take any such integer)."""
    return integer(name, value, lo=0)


def fraction(name: str, value: Any) -> float:
    """A number in (0, 1) [-]: a relative tolerance, a probability."""
    return real(name, value, "(dimensionless)", lo=0.0, hi=1.0, lo_open=True, hi_open=True)


def row_index(name: str, value: Any, n: int) -> NDArray:
    """Rows of a block of ``n``: integer indices in ``[-n, n)`` (1-D, any number, repeats allowed) or a
    boolean mask of ``n``; returned as integer indices.

    Raises:
        ArgumentTypeError: neither integers nor booleans. ShapeError: not 1-D, or a mask of the
            wrong length. OutOfRangeError: an index out of range.
    """
    expected = f"row indices (integers in [-{n}, {n})) or a mask of {n} booleans"
    if isinstance(value, (str, bytes)) or value is None or isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(name, value, expected)
    if isinstance(value, numbers.Integral):
        value = [value]
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, value, "row indices (integers) or a boolean mask") from exc
    if raw.size == 0 and raw.ndim == 1:
        return np.zeros(0, dtype=int)
    integers = raw.dtype.kind in "iu" or (raw.dtype.kind == "O" and all(
        isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)) for v in raw.ravel()))
    if raw.dtype != bool and not integers:
        raise ArgumentTypeError(name, value, expected)
    if raw.ndim != 1:
        raise ShapeError(name, f"(K,) (row indices) or ({n},) (a boolean mask)", raw.shape)
    if raw.dtype == bool:
        if raw.size != n:
            raise ShapeError(name, f"({n},) (a boolean mask, one entry per row)", raw.shape)
        return np.flatnonzero(raw)
    for k, v in enumerate(raw.tolist()):  # Python integers: no overflow on a huge one
        if not -n <= v < n:
            raise OutOfRangeError(f"{name}[{k}]", v, f"[-{n}, {n}) (rows of a block of {n})")
    return raw.astype(int)


def leg_names(name: str, value: Any) -> tuple[str, ...]:
    """Three distinct non-empty leg names."""
    out = strings(name, value, "three leg names")
    if len(out) != 3 or len(set(out)) != 3:
        raise ArgumentTypeError(name, value, "three distinct leg names, e.g. ('A', 'B', 'C')")
    return out


def function(name: str, value: Any, expected: str) -> Any:
    """``value`` if it is callable."""
    if not callable(value):
        raise ArgumentTypeError(name, value, expected)
    return value


def proper_rotation(name: str, R: NDArray) -> NDArray:
    """``R`` (3, 3, finite) if it is a rotation: ``max |R^T R - I| <=`` :data:`ORTHONORMAL_TOLERANCE` and
    ``det R > 0``.

    Raises:
        PlacementError: not orthonormal, or a reflection.
    """
    defect = float(np.abs(R.T @ R - np.eye(3)).max())
    if defect > ORTHONORMAL_TOLERANCE:
        raise PlacementError(name, f"not a rotation: max |R^T R - I| = {defect:.3g} > "
                             f"{ORTHONORMAL_TOLERANCE:g} (dimensionless)", defect, ORTHONORMAL_TOLERANCE)
    det = float(np.linalg.det(R))
    if det <= 0.0:
        raise PlacementError(name, f"a reflection, not a rotation: det R = {det:.6g}; expected +1", det, None)
    return R


def typical(name: str, value: Any) -> dict[str, float] | None:
    """Typical magnitudes per unit: ``None`` or a dict of unit (``"m"``, ``"rad"``, ``"-"``) -> a positive
    finite number."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ArgumentTypeError(name, value, "a dict of unit -> typical magnitude, e.g. {'m': 5e-05}")
    out = {}
    for k, v in value.items():
        text(f"{name} key", k)
        out[k] = positive(f"{name}[{k!r}]", v, k)
    return out


def _array(name: str, value: Any, expected: str) -> NDArray:
    """``np.asarray(value)``, refusing strings, ``None`` and ragged sequences (:class:`ArgumentTypeError`)."""
    if isinstance(value, (str, bytes)) or value is None:
        raise ArgumentTypeError(name, value, expected)
    try:
        return np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged
        raise ArgumentTypeError(name, value, expected) from exc


def indices(name: str, value: Any, n: int, hi: int) -> NDArray:
    """``n`` integer indices in ``[0, hi)`` (a 1-D sequence) as an int array.

    Raises:
        ArgumentTypeError: not integers (bools and floats included). ShapeError: not ``(n,)``.
        OutOfRangeError: an index out of range.
    """
    expected = f"{n} integers in [0, {hi})"
    raw = _array(name, value, expected)
    if raw.dtype.kind not in "iu" and not (raw.size == 0 and raw.dtype.kind == "f"):
        raise ArgumentTypeError(name, value, expected)
    if raw.shape != (n,):
        raise ShapeError(name, f"({n},)", raw.shape)
    for k, v in enumerate(raw.tolist()):
        if not 0 <= v < hi:
            raise OutOfRangeError(f"{name}[{k}]", v, f"[0, {hi})")
    return raw.astype(int)


def booleans(name: str, value: Any, n: int) -> NDArray:
    """``n`` booleans (a 1-D sequence) as a bool array.

    Raises:
        ArgumentTypeError: not booleans. ShapeError: not ``(n,)``.
    """
    raw = _array(name, value, f"{n} booleans")
    if raw.dtype != bool and not (raw.size == 0 and raw.dtype.kind == "f"):
        raise ArgumentTypeError(name, value, f"{n} booleans")
    if raw.shape != (n,):
        raise ShapeError(name, f"({n},)", raw.shape)
    return raw.astype(bool)
