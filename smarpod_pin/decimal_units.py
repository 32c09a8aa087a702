"""Exact unit conversions for the files written in mm, deg, um...: what is written reads back bit for bit.

A file in millimetres holds decimals; the library holds SI floats. Converting in binary
(``x_mm * 1e-3``) rounds twice (the decimal to a float, then the product), and a few percent
of the floats are then not the conversion of any float in mm: no text would read back to
them. So the readers of the scene TOML (:mod:`smarpod_pin.scene`) and of the measurement
JSON (:mod:`smarpod_pin.calibration.measurements`) convert in decimal arithmetic
(:func:`to_si`: the decimal as written, :func:`as_decimal`, times the unit's factor, exactly,
rounded once to the nearest float), and their writers write, for each SI float, the shortest decimal that
:func:`to_si` reads back to it exactly (:func:`exact_text`): a round trip is the identity.

The factors are decimals: :data:`MM`, :data:`UM`, :data:`NM`, :data:`ONE` exactly, and
:data:`DEG` and :data:`URAD` from :math:`\\pi` to 100 digits (the product is then within
1e-98 relative of the true one, far inside half an ulp, so the rounding is the true one's
but for values within 1e-98 of a rounding boundary).
"""

from __future__ import annotations

from decimal import Context, Decimal

from .toml_writer import decimal as literal

#: Decimal arithmetic wide enough for exact unit conversions of any float written in full.
CONTEXT = Context(prec=80)
#: Pi to 100 digits.
PI = Decimal("3.14159265358979323846264338327950288419716939937510"
             "58209749445923078164062862089986280348253421170679")
#: Factors to SI of the units of the files.
ONE = Decimal(1)
MM = Decimal("0.001")
UM = Decimal("0.000001")
NM = Decimal("0.000000001")
DEG = CONTEXT.divide(PI, 180)
URAD = Decimal("0.000001")


def as_decimal(v: int | float | Decimal) -> Decimal:
    """A number of a parsed file as the decimal written: a decimal or an int as it is, a float (a
    reader that parsed it as one) as its shortest ``repr``, the decimal that reads back to it."""
    if isinstance(v, Decimal):
        return v
    return Decimal(repr(v)) if isinstance(v, float) else Decimal(v)


def to_si(d: Decimal, factor: Decimal) -> float:
    """``d`` (in a unit) times ``factor`` (SI per unit), rounded once to the nearest float."""
    return float(CONTEXT.multiply(d, factor))


def exact(x: float, factor: Decimal) -> Decimal:
    """The shortest decimal (in the unit of ``factor``) that :func:`to_si` reads back to ``x``."""
    whole = Decimal(x)
    for digits in range(1, 41):
        d = Context(prec=digits).divide(whole, factor)
        if to_si(d, factor) == x:
            return d
    return CONTEXT.divide(whole, factor)  # pragma: no cover - 40 digits always suffice


def exact_text(x: float, factor: Decimal) -> str:
    """:func:`exact` as a float literal, valid TOML and JSON (``-0.0``, ``1.5e-7``, ``12.0``)."""
    return literal(exact(x, factor))


__all__ = ["CONTEXT", "DEG", "MM", "NM", "ONE", "PI", "UM", "URAD", "as_decimal", "exact", "exact_text",
           "to_si"]
