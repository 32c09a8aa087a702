r"""TOML text for the package's writers: every string, key and number they write, formatted once.

The geometry file (:meth:`smarpod_pin.geometry.Geometry.to_toml`, which calibration results
save) and the scene file (:meth:`smarpod_pin.scene.Scene.to_toml`) are written with these
functions only, so that what is written reads back (:mod:`tomllib`) to what was written:

- :func:`string`: a TOML basic string. ``"`` and ``\`` are escaped, the control characters
  (U+0000 to U+001F and U+007F; TOML allows none of them raw but the tab) as ``\b \t \n \f
  \r`` or ``\uXXXX``; every other character is written as itself (UTF-8). Any Python string
  round-trips, NUL and newlines included, except one holding a lone surrogate (U+D800 to
  U+DFFF, which no UTF-8 file can hold): refused with
  :class:`~smarpod_pin.exceptions.InvalidInputError` before anything is written.
- :func:`key`: a key as itself when it is a TOML bare key (ASCII letters, digits, ``_``,
  ``-``), else quoted as :func:`string` (a leg named ``"leg 1"`` or ``"A.1"`` is one key, not
  a dotted path).
- :func:`number`: a finite float as its shortest ``repr`` (``1e-300``, ``5e-324``, ``-0.0``:
  :mod:`tomllib` reads it back bit for bit); NaN and infinities are refused
  (:class:`~smarpod_pin.exceptions.NonFiniteInputError`): the package's readers take finite
  values only.
- :func:`decimal`: a :class:`decimal.Decimal` as a TOML float literal (the scene file's exact
  decimal conversions).
"""

from __future__ import annotations

import math
import re
from decimal import Context, Decimal

from .exceptions import InvalidInputError, NonFiniteInputError

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\"}
_CTX = Context(prec=80)


def string(text: str, name: str = "text") -> str:
    """``text`` as a TOML basic string (module docstring); ``name`` names it in the error.

    Raises:
        InvalidInputError: ``text`` is not a ``str``, or holds a lone surrogate.
    """
    if not isinstance(text, str):
        raise InvalidInputError(f"{name} must be a string to be written to TOML, got {type(text).__name__}")
    out = []
    for k, ch in enumerate(text):
        code = ord(ch)
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04X}")
        elif 0xD800 <= code <= 0xDFFF:
            raise InvalidInputError(
                f"{name} holds a lone surrogate U+{code:04X} at character {k}: no UTF-8 file can hold it; "
                "expected text of Unicode characters")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def key(name: str) -> str:
    """A TOML key: bare when it may be (``A``, ``leg_1``), else a quoted :func:`string`."""
    return name if isinstance(name, str) and _BARE_KEY.fullmatch(name) else string(name, "key")


def number(value: float, name: str = "value") -> str:
    """A finite float as TOML (its shortest ``repr``, exact); ``name`` names it in the error.

    Raises:
        NonFiniteInputError: NaN or infinity.
    """
    x = float(value)
    if not math.isfinite(x):
        raise NonFiniteInputError(name, value)
    return repr(x)


def numbers(values: object, name: str = "value") -> str:
    """A float or a 1-D sequence of floats as TOML (a number or an array of :func:`number`)."""
    import numpy as np  # the caller has it loaded

    v = np.asarray(values, dtype=float)
    if v.ndim == 0:
        return number(float(v), name)
    return "[" + ", ".join(number(float(x), f"{name}[{k}]") for k, x in enumerate(v.ravel())) + "]"


def decimal(d: Decimal) -> str:
    """A finite decimal as a TOML float literal (a point or an exponent always present)."""
    if d.is_zero():
        return "-0.0" if d.is_signed() else "0.0"
    d = d.normalize(_CTX)
    sign, digits, _ = d.as_tuple()
    adjusted = d.adjusted()
    if -6 <= adjusted < 16:
        text = format(d, "f")
        return text if "." in text else text + ".0"
    mantissa = "".join(map(str, digits))
    head = mantissa[0] + "." + (mantissa[1:] or "0")
    return f"{'-' if sign else ''}{head}e{adjusted}"


__all__ = ["decimal", "key", "number", "numbers", "string"]
