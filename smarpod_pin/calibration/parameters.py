r"""The calibration parameter vector: which leg deviations are estimated, by name.

Every leg carries the 14 deviations of :class:`~smarpod_pin.geometry.LegDeviation`
(:meth:`~smarpod_pin.geometry.LegDeviation.as_vector` order); with three legs that is
the full vector :math:`\theta \in \mathbb{R}^{42}`, leg-major. Each entry has a name
``<leg>.<field>.<component>``:

===========================  =====  ==========================================
name                         unit   meaning
===========================  =====  ==========================================
``A.zero_offset.x|y|z``      m      rotule at :math:`q = 0` shifted, in ``B``
``A.axis_tilt.radial.n1|n2`` rad    radial axis tilted along :math:`n_1, n_2`
``A.axis_tilt.tangential.*`` rad    tangential axis tilts
``A.axis_tilt.passive.*``    rad    passive slide axis tilts
``A.scale.radial|tangential``  \-   actuator scale error :math:`k` (:math:`(1+k)\,q`)
``A.platform_point.x|y|z``   m      rotule point on the platform, in ``P``
===========================  =====  ==========================================

(:math:`n_1 = z \times a / |z \times a|`, :math:`n_2 = a \times n_1` for the nominal
axis :math:`a`: see :class:`~smarpod_pin.geometry.LegDeviation`.)

A :class:`ParameterSet` picks a subset of these names (glob patterns such as
``"*.scale.*"``) to estimate; the others stay at the values of its base geometry. Its
vector holds the **absolute** deviation values of the chosen entries [m, rad, -],
and :meth:`ParameterSet.geometry` writes them into a copy of the base geometry, so a
:class:`~smarpod_pin.robot.SmarPod` built from it is the calibrated robot.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array
from ..exceptions import CalibrationError
from ..geometry import Geometry, LegDeviation

#: Components of one leg, in :meth:`LegDeviation.as_vector` order: (name, unit).
LEG_COMPONENTS: tuple[tuple[str, str], ...] = (
    ("zero_offset.x", "m"),
    ("zero_offset.y", "m"),
    ("zero_offset.z", "m"),
    ("axis_tilt.radial.n1", "rad"),
    ("axis_tilt.radial.n2", "rad"),
    ("axis_tilt.tangential.n1", "rad"),
    ("axis_tilt.tangential.n2", "rad"),
    ("axis_tilt.passive.n1", "rad"),
    ("axis_tilt.passive.n2", "rad"),
    ("scale.radial", "-"),
    ("scale.tangential", "-"),
    ("platform_point.x", "m"),
    ("platform_point.y", "m"),
    ("platform_point.z", "m"),
)
#: Deviations per leg.
PER_LEG: int = len(LEG_COMPONENTS)

#: Typical magnitude of each kind of deviation, by unit [m, rad, -]: the scale of the
#: columns of the identification Jacobian (a machined part's tolerance, an assembly's
#: tilt, a stick-slip sensor's scale error).
TYPICAL: dict[str, float] = {"m": 50e-6, "rad": 2e-3, "-": 1e-2}


def all_names(leg_names: Sequence[str] = ("A", "B", "C")) -> tuple[str, ...]:
    """The 42 parameter names, leg-major, in :meth:`LegDeviation.as_vector` order."""
    return tuple(f"{leg}.{c}" for leg in leg_names for c, _ in LEG_COMPONENTS)


def all_units(leg_names: Sequence[str] = ("A", "B", "C")) -> tuple[str, ...]:
    """Units of :func:`all_names` (``"m"``, ``"rad"`` or ``"-"``)."""
    return tuple(u for _ in leg_names for _, u in LEG_COMPONENTS)


def deviation_vector(geometry: Geometry) -> NDArray:
    """The full deviation vector (42,) [m, rad, -] of a geometry."""
    return np.concatenate([d.as_vector() for d in geometry.deviations])


def with_deviation_vector(geometry: Geometry, theta: ArrayLike, name: str | None = None) -> Geometry:
    """A copy of ``geometry`` whose deviations are the full vector ``theta`` (42,)."""
    t = finite_array("theta", theta, (3 * PER_LEG,), f"({3 * PER_LEG},) [m, rad, -]")
    devs = tuple(LegDeviation.from_vector(t[i * PER_LEG : (i + 1) * PER_LEG]) for i in range(3))
    return geometry.with_deviations(devs, name=name)


def select(patterns: Iterable[str], names: Sequence[str]) -> tuple[str, ...]:
    """Names matching any of the glob ``patterns`` (``"A.*"``, ``"*.scale.*"``), in ``names`` order.

    Raises:
        CalibrationError: a pattern that matches no name (the valid names are listed).
    """
    pats = list(patterns)
    chosen = set()
    for p in pats:
        hit = fnmatch.filter(names, p)
        if not hit:
            raise CalibrationError(
                f"parameter pattern {p!r} matches no parameter; names are {', '.join(names)}"
            )
        chosen.update(hit)
    return tuple(n for n in names if n in chosen)


@dataclass(frozen=True)
class ParameterSet:
    """Estimated deviations (a subset of the 42) on top of a base geometry.

    Attributes:
        base: Geometry the others are held at (and the starting point).
        names: Names of the estimated entries (``A.zero_offset.x``...), in full-vector order.
        index: Their indices in the full vector (42,).
        units: Their units (``"m"``, ``"rad"``, ``"-"``).
        typical: Their typical magnitudes [m, rad, -] (Jacobian column scales).
    """

    base: Geometry
    names: tuple[str, ...]
    index: NDArray
    units: tuple[str, ...]
    typical: NDArray

    @classmethod
    def make(
        cls,
        base: Geometry,
        estimate: Iterable[str] = ("*",),
        fix: Iterable[str] = (),
        typical: dict[str, float] | None = None,
    ) -> ParameterSet:
        """Parameters named by the glob patterns ``estimate``, minus those of ``fix``.

        Args:
            base: Base geometry (its deviations are the starting values).
            estimate: Glob patterns of the estimated names (default: all 42).
            fix: Glob patterns of names held at the base values.
            typical: Typical magnitude per unit (default :data:`TYPICAL`).

        Raises:
            CalibrationError: a pattern matching nothing, or nothing left to estimate.
        """
        full = all_names(base.leg_names)
        chosen = set(select(estimate, full))
        fix = list(fix)
        if fix:
            chosen -= set(select(fix, full))
        names = tuple(n for n in full if n in chosen)
        if not names:
            raise CalibrationError("no parameter left to estimate")
        return cls.from_names(base, names, typical)

    @classmethod
    def from_names(
        cls, base: Geometry, names: Sequence[str], typical: dict[str, float] | None = None
    ) -> ParameterSet:
        """Parameters with these exact names (any order; stored in full-vector order).

        Raises:
            CalibrationError: an unknown or repeated name.
        """
        full = all_names(base.leg_names)
        units_full = all_units(base.leg_names)
        pos = {n: k for k, n in enumerate(full)}
        bad = [n for n in names if n not in pos]
        if bad:
            raise CalibrationError(f"unknown parameters {bad}; names are {', '.join(full)}")
        if len(set(names)) != len(names):
            raise CalibrationError(f"repeated parameter names in {list(names)}")
        idx = np.array(sorted(pos[n] for n in names), dtype=int)
        scale = dict(TYPICAL if typical is None else typical)
        units = tuple(units_full[k] for k in idx)
        missing = sorted({u for u in units if u not in scale})
        if missing:
            raise CalibrationError(f"typical magnitudes lack the units {missing}")
        if not all(scale[u] > 0 for u in units):
            raise CalibrationError(f"typical magnitudes must be positive, got {scale}")
        return cls(
            base=base,
            names=tuple(full[k] for k in idx),
            index=idx,
            units=units,
            typical=np.array([scale[u] for u in units]),
        )

    def __len__(self) -> int:
        return len(self.names)

    def subset(self, names: Sequence[str]) -> ParameterSet:
        """The same base with only ``names`` (a subset of :attr:`names`) estimated."""
        bad = [n for n in names if n not in self.names]
        if bad:
            raise CalibrationError(f"{bad} are not parameters of this set; names are {', '.join(self.names)}")
        typical = dict(zip(self.units, self.typical.tolist()))
        return ParameterSet.from_names(self.base, names, typical)

    def values(self, geometry: Geometry | None = None) -> NDArray:
        """The estimated entries (n,) [m, rad, -] of ``geometry`` (default: the base)."""
        g = self.base if geometry is None else geometry
        return deviation_vector(g)[self.index]

    def full_vector(self, theta: ArrayLike) -> NDArray:
        """The full deviation vector (42,): the base's, with the estimated entries set to ``theta``."""
        t = finite_array("theta", theta, (len(self),), f"({len(self)},) [m, rad, -]")
        full = deviation_vector(self.base)
        full[self.index] = t
        return full

    def geometry(self, theta: ArrayLike, name: str | None = None) -> Geometry:
        """The base geometry with the estimated deviations set to ``theta`` (n,) [m, rad, -]."""
        return with_deviation_vector(self.base, self.full_vector(theta), name=name)
