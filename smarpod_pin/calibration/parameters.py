r"""The calibration parameter vector: which leg deviations are estimated, by name.

Every leg carries the 14 deviations of :class:`~smarpod_pin.geometry.LegDeviation`
(:meth:`~smarpod_pin.geometry.LegDeviation.as_vector` order); with three legs that is
the full vector :math:`\theta \in \mathbb{R}^{42}`, leg-major. Each entry has a name
``<leg>.<field>.<component>``:

===============================  =====  ===================================================
name                             unit   meaning
===============================  =====  ===================================================
``A.zero_offset.x|y|z``          m      rotule at :math:`q = 0` shifted, in ``B``
``A.axis_tilt.radial.n1|n2``     rad    radial axis tilted along :math:`n_1, n_2`
``A.axis_tilt.tangential.*``     rad    tangential axis tilts
``A.axis_tilt.passive.*``        rad    passive slide axis tilts
``A.scale.radial|tangential``    \-     actuator scale error :math:`k` (:math:`(1+k)\,q`)
``A.platform_point.x|y|z``       m      rotule point on the platform, in ``P``
===============================  =====  ===================================================

(:math:`n_1 = z \times a / |z \times a|`, :math:`n_2 = a \times n_1` for the nominal
axis :math:`a`: see :class:`~smarpod_pin.geometry.LegDeviation`.)

Beyond the 42 deviations, the full vector of a :class:`ParameterSet` holds, in this order:

- the **sensor-model coefficients** of its :attr:`~ParameterSet.sensors` (the base
  geometry's terms and those asked for, :mod:`smarpod_pin.sensors`):
  ``A.sensor.radial.poly2`` [m] (of :math:`(q_r/L)^2`), ``A.sensor.radial.periodic1.sin``,
  ``...periodic1.cos`` [m];
- the **measurement-model parameters** of its :attr:`~ParameterSet.nuisance` (:class:`Nuisance`),
  each a *correction* to a reference value the data's closed form gives:

  ============================  ======  ===================================================
  ``instrument.x|y|z``          m       :math:`{}^B M_I`: translation added to the reference's
  ``instrument.rx|ry|rz``       rad     :math:`{}^B M_I`: rotation :math:`\exp([\phi]_\times) R_0` (in ``B``)
  ``target.x|y|z``, ``.rx..``   m, rad  :math:`{}^P M_T` likewise (in ``P``)
  ``point.<label>.x|y|z``       m       a distance target's point in ``P``, added to the given one
  ``beam.<run>.cosine_error``   \-      interferometer run reads :math:`(1 - \varepsilon)` times
  ============================  ======  ===================================================

A :class:`ParameterSet` picks a subset of these names (glob patterns such as
``"*.scale.*"``) to estimate; the others stay at the values of its base geometry (and the
corrections at zero). Its vector holds the **absolute** deviation and coefficient values of
the chosen entries [m, rad, -] and the corrections of the nuisance ones, and
:meth:`ParameterSet.geometry` writes the first into a copy of the base geometry, so a
:class:`~smarpod_pin.robot.SmarPod` built from it is the calibrated robot;
:meth:`ParameterSet.nuisance_at` applies the corrections to the reference.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, option
from ..exceptions import ArgumentTypeError, CalibrationError, InvalidInputError
from ..geometry import Geometry, LegDeviation
from ..rotations import exp3
from ..sensors import SensorModel
from ._checks import indices, instance, proper_rotation, strings, text
from ._checks import leg_names as check_leg_names
from ._checks import typical as check_typical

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
    """The 42 parameter names, leg-major, in :meth:`LegDeviation.as_vector` order.

    Raises:
        ArgumentTypeError: ``leg_names`` not three distinct names.
    """
    leg_names = check_leg_names("leg_names", leg_names)
    return tuple(f"{leg}.{c}" for leg in leg_names for c, _ in LEG_COMPONENTS)


def all_units(leg_names: Sequence[str] = ("A", "B", "C")) -> tuple[str, ...]:
    """Units of :func:`all_names` (``"m"``, ``"rad"`` or ``"-"``)."""
    return tuple(u for _ in leg_names for _, u in LEG_COMPONENTS)


def deviation_vector(geometry: Geometry) -> NDArray:
    """The full deviation vector (42,) [m, rad, -] of a geometry."""
    return np.concatenate([d.as_vector() for d in geometry.deviations])


def with_deviation_vector(geometry: Geometry, theta: ArrayLike, name: str | None = None) -> Geometry:
    """A copy of ``geometry`` whose deviations are the full vector ``theta`` (42,)."""
    instance("geometry", geometry, Geometry, "a Geometry")
    text("name", name, optional=True)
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
class Placement:
    """A rigid placement ``x -> R x + t`` (rotation row-major, translation [m]), hashable.

    Attributes:
        rotation: The 9 entries of ``R``, row-major.
        translation: ``t`` (3 floats) [m].
    """

    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        R = finite_array("rotation", self.rotation, (9,), "(9,) (R row-major) [-]")
        t = finite_array("translation", self.translation, (3,), "(3,) [m]")
        proper_rotation("rotation", R.reshape(3, 3))
        object.__setattr__(self, "rotation", tuple(R.tolist()))
        object.__setattr__(self, "translation", tuple(t.tolist()))

    @classmethod
    def of(cls, R: ArrayLike, t: ArrayLike) -> Placement:
        """From ``R`` (3, 3) and ``t`` (3,) [m].

        Raises:
            ArgumentTypeError, ShapeError, NonFiniteInputError: not a finite (3, 3) and (3,).
            PlacementError: ``R`` not a rotation (:data:`ORTHONORMAL_TOLERANCE`, ``det R > 0``).
        """
        R = finite_array("R", R, (3, 3), "(3, 3) [-]")
        t = finite_array("t", t, (3,), "(3,) [m]")
        return cls(tuple(R.ravel().tolist()), tuple(t.tolist()))  # type: ignore[arg-type]

    @property
    def R(self) -> NDArray:
        """Rotation (3, 3)."""
        return np.array(self.rotation).reshape(3, 3)

    @property
    def t(self) -> NDArray:
        """Translation (3,) [m]."""
        return np.array(self.translation)

    def corrected(self, c: ArrayLike) -> Placement:
        """``(exp([phi]_x) R, t + tau)`` for the correction ``c = (tau, phi)`` (6,) [m, rad]."""
        c = finite_array("c", c, (6,), "(6,) [m, m, m, rad, rad, rad]")
        if not c.any():
            return self
        return Placement.of(exp3(c[None, 3:])[0] @ self.R, self.t + c[:3])


#: Kinds of measurement-model parameters: their component names and units.
NUISANCE_KINDS: dict[str, tuple[tuple[str, str], ...]] = {
    "instrument": (("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad")),
    "target": (("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad")),
    "point": (("x", "m"), ("y", "m"), ("z", "m")),
    "beam": (("cosine_error", "-"),),
}


@dataclass(frozen=True)
class NuisanceItem:
    """One measurement-model quantity and its reference value.

    Attributes:
        kind: ``"instrument"`` (:math:`{}^B M_I`), ``"target"`` (:math:`{}^P M_T`), ``"point"``
            (a distance target in ``P``) or ``"beam"`` (an interferometer run's cosine error).
        label: The point's or run's label (``""`` for the registrations).
        reference: A :class:`Placement`, a point (3 floats) [m] or a cosine error (1 float) [-].
    """

    kind: str
    label: str
    reference: Placement | tuple[float, ...]

    def __post_init__(self) -> None:
        option("kind", self.kind, tuple(NUISANCE_KINDS))
        text("label", self.label)
        if self.kind in ("instrument", "target"):
            instance("reference", self.reference, Placement, f"a Placement (the {self.kind}'s)")
        else:
            n = len(NUISANCE_KINDS[self.kind])
            unit = "[m]" if self.kind == "point" else "[-]"
            ref = finite_array("reference", self.reference, (n,), f"({n},) {unit}")
            object.__setattr__(self, "reference", tuple(ref.tolist()))

    @property
    def key(self) -> tuple[str, str]:
        """``(kind, label)``."""
        return self.kind, self.label

    @property
    def size(self) -> int:
        """Number of parameters (corrections)."""
        return len(NUISANCE_KINDS[self.kind])

    @property
    def names(self) -> tuple[str, ...]:
        """``instrument.x``, ``point.<label>.x``, ``beam.<run>.cosine_error``..."""
        head = self.kind if not self.label else f"{self.kind}.{self.label}"
        return tuple(f"{head}.{c}" for c, _ in NUISANCE_KINDS[self.kind])

    @property
    def units(self) -> tuple[str, ...]:
        """Units of :attr:`names`."""
        return tuple(u for _, u in NUISANCE_KINDS[self.kind])

    def corrected(self, c: ArrayLike) -> NuisanceItem:
        """The item with the correction ``c`` (size,) applied to its reference."""
        c = finite_array("c", c, (self.size,), f"({self.size},) [{', '.join(self.units)}]")
        if isinstance(self.reference, Placement):
            return NuisanceItem(self.kind, self.label, self.reference.corrected(c))
        return NuisanceItem(self.kind, self.label, tuple((np.array(self.reference) + c).tolist()))


@dataclass(frozen=True)
class Nuisance:
    """The measurement models' parameters beyond the geometry, as references (corrections 0).

    Attributes:
        items: The quantities, in parameter order (each its :attr:`NuisanceItem.size` entries).
    """

    items: tuple[NuisanceItem, ...] = ()

    def __post_init__(self) -> None:
        items = _items("items", self.items)
        keys = [i.key for i in items]
        dup = next((k for k in keys if keys.count(k) > 1), None)
        if dup is not None:
            raise InvalidInputError(f"items must have distinct (kind, label), got {dup!r} twice")
        object.__setattr__(self, "items", items)

    @property
    def size(self) -> int:
        """Number of parameters."""
        return sum(i.size for i in self.items)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in order."""
        return tuple(n for i in self.items for n in i.names)

    @property
    def units(self) -> tuple[str, ...]:
        """Their units."""
        return tuple(u for i in self.items for u in i.units)

    def slices(self) -> dict[tuple[str, str], slice]:
        """Each item's ``(kind, label)`` -> its slice of the corrections."""
        out, k = {}, 0
        for i in self.items:
            out[i.key] = slice(k, k + i.size)
            k += i.size
        return out

    def get(self, kind: str, label: str = "") -> NuisanceItem | None:
        """The item ``(kind, label)``, or ``None``."""
        text("kind", kind)
        text("label", label)
        return next((i for i in self.items if i.key == (kind, label)), None)

    def with_items(self, items: Iterable[NuisanceItem]) -> Nuisance:
        """These items with ``items`` appended where their key is new (existing ones kept)."""
        have = {i.key for i in self.items}
        new = [i for i in _items("items", items) if i.key not in have]
        return Nuisance((*self.items, *new))

    def corrected(self, c: ArrayLike) -> Nuisance:
        """Every item with its part of the corrections ``c`` (size,) applied."""
        c = finite_array("c", c, (self.size,), f"({self.size},) [{', '.join(self.units)}]")
        return Nuisance(tuple(i.corrected(c[s]) for i, s in zip(self.items, self.slices().values())))


@dataclass(frozen=True)
class ParameterSet:
    """Estimated parameters (a subset of the full vector) on top of a base geometry.

    Attributes:
        base: Geometry the others are held at (and the starting point).
        names: Names of the estimated entries (``A.zero_offset.x``...), in full-vector order.
        index: Their indices in the full vector (``42 + sensors.size + nuisance.size``,).
        units: Their units (``"m"``, ``"rad"``, ``"-"``).
        typical: Their typical magnitudes [m, rad, -] (Jacobian column scales).
        sensors: The sensor-model terms of the full vector, coefficients at their starting
            values (default: the base geometry's model).
        nuisance: The measurement-model parameters of the full vector, at their references.
    """

    base: Geometry
    names: tuple[str, ...]
    index: NDArray
    units: tuple[str, ...]
    typical: NDArray
    sensors: SensorModel = field(default_factory=SensorModel.identity)
    nuisance: Nuisance = field(default_factory=Nuisance)

    def __post_init__(self) -> None:
        instance("base", self.base, Geometry, "a Geometry")
        names = strings("names", self.names, "parameter names")
        instance("sensors", self.sensors, SensorModel, "a SensorModel")
        instance("nuisance", self.nuisance, Nuisance, "a Nuisance")
        n = len(names)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "units", strings("units", self.units, "units"))
        typ = finite_array("typical", self.typical, (n,), f"({n},) [m, rad, -]")
        object.__setattr__(self, "typical", typ)
        idx = indices("index", self.index, n, self.full_size)
        full, units = self.all_names, full_units(self.base.leg_names, self.sensors, self.nuisance)
        if tuple(full[k] for k in idx) != names or tuple(units[k] for k in idx) != self.units:
            raise InvalidInputError("names, index and units must agree with the full vector's (names "
                                    f"{', '.join(full)}); build a ParameterSet with ParameterSet.make or "
                                    "ParameterSet.from_names")
        object.__setattr__(self, "index", idx)

    @classmethod
    def make(
        cls,
        base: Geometry,
        estimate: Iterable[str] = ("*",),
        fix: Iterable[str] = (),
        typical: dict[str, float] | None = None,
        sensors: SensorModel | None = None,
        nuisance: Nuisance | None = None,
    ) -> ParameterSet:
        """Parameters named by the glob patterns ``estimate``, minus those of ``fix``.

        Args:
            base: Base geometry (its deviations are the starting values).
            estimate: Glob patterns of the estimated names (default: all).
            fix: Glob patterns of names held at the base values.
            typical: Typical magnitude per unit (default :data:`TYPICAL`).
            sensors: Sensor-model terms (default: the base geometry's; their coefficients are the
                starting values).
            nuisance: Measurement-model parameters (default none).

        Raises:
            ArgumentTypeError: an argument of the wrong type (patterns: lists or tuples of strings).
            CalibrationError: a pattern matching nothing, or nothing left to estimate.
        """
        base = instance("base", base, Geometry, "a Geometry")
        estimate = strings("estimate", estimate, "glob patterns of parameter names")
        fix = strings("fix", fix, "glob patterns of parameter names")
        instance("sensors", sensors, SensorModel, "a SensorModel", optional=True)
        instance("nuisance", nuisance, Nuisance, "a Nuisance", optional=True)
        sens = base.sensors if sensors is None else sensors
        nuis = Nuisance() if nuisance is None else nuisance
        full = full_names(base.leg_names, sens, nuis)
        chosen = set(select(estimate, full))
        fix = list(fix)
        if fix:
            chosen -= set(select(fix, full))
        names = tuple(n for n in full if n in chosen)
        if not names:
            raise CalibrationError("no parameter left to estimate")
        return cls.from_names(base, names, typical, sens, nuis)

    @classmethod
    def from_names(
        cls, base: Geometry, names: Sequence[str], typical: dict[str, float] | None = None,
        sensors: SensorModel | None = None, nuisance: Nuisance | None = None,
    ) -> ParameterSet:
        """Parameters with these exact names (any order; stored in full-vector order).

        Raises:
            ArgumentTypeError: an argument of the wrong type.
            CalibrationError: an unknown or repeated name.
        """
        base = instance("base", base, Geometry, "a Geometry")
        names = strings("names", names, "parameter names")
        typical = check_typical("typical", typical)
        instance("sensors", sensors, SensorModel, "a SensorModel", optional=True)
        instance("nuisance", nuisance, Nuisance, "a Nuisance", optional=True)
        sens = base.sensors if sensors is None else sensors
        nuis = Nuisance() if nuisance is None else nuisance
        full = full_names(base.leg_names, sens, nuis)
        units_full = full_units(base.leg_names, sens, nuis)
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
            sensors=sens,
            nuisance=nuis,
        )

    def __len__(self) -> int:
        return len(self.names)

    @property
    def full_size(self) -> int:
        """Length of the full vector: 42 deviations, the sensor coefficients, the nuisance corrections."""
        return 3 * PER_LEG + self.sensors.size + self.nuisance.size

    @property
    def all_names(self) -> tuple[str, ...]:
        """Names of the full vector."""
        return full_names(self.base.leg_names, self.sensors, self.nuisance)

    def _typical(self) -> dict[str, float]:
        return dict(zip(self.units, self.typical.tolist()))

    def subset(self, names: Sequence[str]) -> ParameterSet:
        """The same base with only ``names`` (a subset of :attr:`names`) estimated."""
        names = strings("names", names, "parameter names")
        bad = [n for n in names if n not in self.names]
        if bad:
            raise CalibrationError(f"{bad} are not parameters of this set; names are {', '.join(self.names)}")
        return ParameterSet.from_names(self.base, names, self._typical(), self.sensors, self.nuisance)

    def with_base(self, base: Geometry, sensors: SensorModel | None = None) -> ParameterSet:
        """The same names, sensor terms and nuisance on another base geometry (and sensor coefficients);
        the arguments checked by :meth:`from_names`."""
        return ParameterSet.from_names(base, self.names, self._typical(),
                                       self.sensors if sensors is None else sensors, self.nuisance)

    def base_full_vector(self, geometry: Geometry | None = None) -> NDArray:
        """The full vector of ``geometry`` (default: the base): its deviations, its sensor coefficients
        (in :attr:`sensors`' terms; those of :attr:`sensors` when it has none of them), corrections 0."""
        g = self.base if geometry is None else instance("geometry", geometry, Geometry, "a Geometry")
        sens = g.sensors if g.sensors.structure == self.sensors.structure else self.sensors
        return np.concatenate([deviation_vector(g), sens.coefficients, np.zeros(self.nuisance.size)])

    def values(self, geometry: Geometry | None = None) -> NDArray:
        """The estimated entries (n,) [m, rad, -] of ``geometry`` (default: the base; corrections 0)."""
        return self.base_full_vector(geometry)[self.index]

    def full_vector(self, theta: ArrayLike) -> NDArray:
        """The full vector: the base's, with the estimated entries set to ``theta``."""
        t = finite_array("theta", theta, (len(self),), f"({len(self)},) [m, rad, -]")
        full = self.base_full_vector()
        full[self.index] = t
        return full

    def geometry_of_full(self, full: NDArray, name: str | None = None) -> Geometry:
        """The base geometry with the deviations and sensor coefficients of the full vector ``full``."""
        full = finite_array("full", full, (self.full_size,), f"({self.full_size},) [m, rad, -]")
        text("name", name, optional=True)
        g = with_deviation_vector(self.base, full[: 3 * PER_LEG], name=name)
        if self.sensors.size:
            n0 = 3 * PER_LEG
            g = g.with_sensors(self.sensors.with_coefficients(full[n0 : n0 + self.sensors.size]))
        return g

    def geometry(self, theta: ArrayLike, name: str | None = None) -> Geometry:
        """The base geometry with the estimated deviations and sensor coefficients set to ``theta`` (n,)
        (``name`` checked by :meth:`geometry_of_full`)."""
        return self.geometry_of_full(self.full_vector(theta), name=name)

    def corrections(self, theta: ArrayLike) -> NDArray:
        """The nuisance corrections (nuisance.size,) of ``theta`` (zeros where not estimated)."""
        return self.full_vector(theta)[3 * PER_LEG + self.sensors.size :]

    def nuisance_at(self, theta: ArrayLike) -> Nuisance:
        """The measurement-model quantities at ``theta``: the references with their corrections."""
        return self.nuisance.corrected(self.corrections(theta))


def full_names(leg_names: Sequence[str], sensors: SensorModel, nuisance: Nuisance) -> tuple[str, ...]:
    """Names of the full vector: deviations, sensor coefficients, nuisance corrections."""
    return (*all_names(leg_names), *sensors.names(leg_names), *nuisance.names)


def full_units(leg_names: Sequence[str], sensors: SensorModel, nuisance: Nuisance) -> tuple[str, ...]:
    """Units of :func:`full_names`."""
    return (*all_units(leg_names), *("m",) * sensors.size, *nuisance.units)


def _items(name: str, value: Any) -> tuple[NuisanceItem, ...]:
    """A list or tuple of :class:`NuisanceItem` (named by index when one is not)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, Iterable)):
        raise ArgumentTypeError(name, value, "a list or tuple of NuisanceItem")
    out = tuple(value)
    for k, v in enumerate(out):
        instance(f"{name}[{k}]", v, NuisanceItem, "a NuisanceItem")
    return out
