"""Input checks shared by the public functions (typed errors, never ``assert``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import NonFiniteInputError, ShapeError, UnknownOptionError


def finite_array(name: str, value: ArrayLike, shape: Sequence[int | None], expected: str) -> NDArray:
    """Return ``value`` as a float64 array of ``shape`` (``None`` = any size), all finite.

    Raises:
        ShapeError: wrong number of dimensions or size.
        NonFiniteInputError: NaN or infinity anywhere.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(name, expected, np.shape(value) if _has_shape(value) else ()) from exc
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise ShapeError(name, expected, arr.shape)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = "" if arr.ndim == 0 else f"[{', '.join(map(str, bad))}]"
        raise NonFiniteInputError(f"{name}{where}", arr[tuple(bad)].item() if arr.ndim else arr.item())
    return arr


def _has_shape(value: object) -> bool:
    try:
        np.shape(value)
    except Exception:
        return False
    return True


def option(name: str, value: str, valid: Sequence[str]) -> str:
    """Check that ``value`` is one of ``valid``."""
    if value not in valid:
        raise UnknownOptionError(name, value, valid)
    return value
