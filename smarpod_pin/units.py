"""Unit constants: the library works in SI (m, rad); these convert the controller's units.

Multiply a value in the named unit by its constant to get SI, divide an SI value by it
to get the named unit::

    x_m = x_mm * MM          x_mm = x_m / MM
    a_rad = a_deg * DEG      a_deg = a_rad / DEG
"""

from __future__ import annotations

import math

#: One millimetre [m].
MM: float = 1e-3
#: One micrometre [m].
UM: float = 1e-6
#: One nanometre [m].
NM: float = 1e-9
#: One degree [rad].
DEG: float = math.pi / 180.0
#: One microradian [rad].
URAD: float = 1e-6

#: Unit name (as written in the geometry and measurement files) -> factor to SI.
FACTORS: dict[str, float] = {
    "": 1.0,
    "m": 1.0,
    "mm": MM,
    "um": UM,
    "nm": NM,
    "rad": 1.0,
    "deg": DEG,
    "urad": URAD,
    "m/s": 1.0,
    "mm/s": MM,
    "kg": 1.0,
    "g": 1e-3,
}

__all__ = ["DEG", "FACTORS", "MM", "NM", "UM", "URAD"]
