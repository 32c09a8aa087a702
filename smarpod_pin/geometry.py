"""Geometry file (TOML): how three legs of the URDF make a SmarPod, and how big its parts are.

The file holds, in sections kept apart:

- ``[assembly]``: the kinematics (leg names and azimuths, rotule circumradius ``e``, home
  height ``h_E`` of the platform centre ``E``); with ``[deviations.<leg>]`` and
  ``[sensors.<leg>]``, what a calibration identifies;
- ``[dimensions]``: the **named dimensions** (:mod:`smarpod_pin.dimensions`), the sizes no
  calibration sees: every drawn and collision shape (stages, rails, carriages, rotules and
  their sockets, the platform disc, the base plate) and the two limits that are not the
  actuators' (the passive slides' travel, the rotule tilt) are derived from them;
- ``[datasheet]``: the vendor's figures.

Every quantity is a table ``{value, unit, source}``; a dimension has a fourth field, ``status``:
``"assumed"`` (a placeholder), ``"measured"`` (on the robot) or ``"datasheet"``. Values are
converted to SI here (metres, radians, seconds, kilograms) and nowhere else. A measurement
replaces a placeholder in one place::

    [dimensions]
    platform_clearance = { value = 4.62, unit = "mm", status = "measured", source = "caliper, 2025-03-14" }

The leg's own kinematic chain (joint axes, hence the slide inclination ``alpha``, and the
actuators' travels) is the URDF's: see :mod:`smarpod_pin.assembly`.

The file is checked against its schema when it is read: it must be UTF-8; only the
known top-level keys (``schema``, ``name``), sections (``[assembly]``, ``[dimensions]``,
``[datasheet]``, ``[deviations.<leg>]``, ``[sensors.<leg>]``), keys and entry fields
(``value``, ``unit``, ``source``, and ``status`` in ``[dimensions]``) may appear (an unknown
one is rejected, with the nearest valid name suggested); values must be numbers (not booleans,
not strings) of the right count, finite, in a unit of the key's dimension, and **within the
key's plausible range** (:func:`plausible_ranges`: every length and angle of the file has one,
:class:`~smarpod_pin.exceptions.GeometryRangeError` names the key, the value, the range and the
unit); nesting may not be deeper than the format's; the dimensions must agree with each other
(:func:`smarpod_pin.dimensions.problems`); and the assembly may not be degenerate (coincident
leg azimuths, an actuator scale ``1 + k <= 0``, a sensor model that is not invertible).
Every problem raises :class:`~smarpod_pin.exceptions.GeometryFileError` naming the file,
the key and what was expected.

Files of schema 1 (``[limits]`` and ``[body]`` instead of ``[dimensions]``) are read as schema 2:
``limits.rotule_tilt_max`` and ``body.platform_*`` become the dimensions of the same names,
``body.base_size`` gives ``base_thickness`` (its footprint must be the datasheet's), each with
status ``"assumed"`` (the format could not say otherwise), and the dimensions schema 1 did not
have take the packaged nominal values (status ``"assumed"``, the source saying so). Written
files are schema 2.

Sensor models (:mod:`smarpod_pin.sensors`, optional, per leg)::

    [sensors.A]
    radial_poly = { value = [1.2e-06, -4e-07], unit = "m", source = "calibration" }   # c_2, c_3
    radial_poly_length = { value = 0.006, unit = "m", source = "calibration" }        # L
    radial_periods = { value = [0.001], unit = "m", source = "calibration" }          # lambda_j
    radial_sin = { value = [1.5e-06], unit = "m", source = "calibration" }            # a_j
    radial_cos = { value = [-3e-07], unit = "m", source = "calibration" }             # b_j
    tangential_poly = ...

the true actuated value of a reading ``q_r`` is ``q = q_r + sum_k c_k (q_r/L)^k +
sum_j [a_j sin(2 pi q_r/lambda_j) + b_j (cos(2 pi q_r/lambda_j) - 1)]`` (the formula and its
direction in :mod:`smarpod_pin.sensors`); ``*_poly`` needs its ``*_poly_length``, and
``*_periods``, ``*_sin``, ``*_cos`` come together with equal counts.
Values are written in SI with ``repr`` (an exact round trip).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from decimal import Decimal
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import tomllib
from numpy.typing import NDArray

from . import dimensions as dims
from . import resources, toml_writer
from ._validate import finite_array, option, path_arg
from .bounds import MAX_ANGLE
from .exceptions import ArgumentTypeError, GeometryFileError, GeometryRangeError, InvalidInputError
from .sensors import ACTUATORS, ActuatorSensor, SensorModel, SensorModelError
from .units import DEG as _DEG
from .units import FACTORS
from .units import MM as _MM

#: Unit name -> factor to SI (:data:`smarpod_pin.units.FACTORS`).
UNITS: dict[str, float] = FACTORS

#: Dimension expected for each key: the units it may be written in, SI first (the unit written).
_LENGTH = ("m", "mm", "um", "nm")
_ANGLE = ("rad", "deg", "urad")
_SPEED = ("m/s", "mm/s")
_MASS = ("kg", "g")
#: A dimension's kind -> its units.
_KIND_UNITS = {"length": _LENGTH, "angle": _ANGLE}

# (section, key, allowed units, expected length or None for a scalar, plausible range (lo, hi) in SI
# of each value). The ranges are wide (a SmarPod-like positioner from a millimetre to a metre):
# they catch a typo or a unit mistake, not a design choice.
_SCHEMA: tuple[tuple[str, str, tuple[str, ...], int | None, tuple[float, float]], ...] = (
    ("assembly", "leg_azimuths", _ANGLE, 3, (-MAX_ANGLE, MAX_ANGLE)),
    ("assembly", "rotule_circumradius", _LENGTH, None, (1 * _MM, 100 * _MM)),
    ("assembly", "home_height", _LENGTH, None, (1 * _MM, 100 * _MM)),
    *(("dimensions", s.key, _KIND_UNITS[s.kind], s.count, s.plausible) for s in dims.SPECS),
    ("datasheet", "footprint", _LENGTH, 3, (10 * _MM, 1000 * _MM)),
    ("datasheet", "mass", _MASS, None, (1e-3, 100.0)),
    ("datasheet", "full_travel_translation", _LENGTH, 3, (1e-6, 100 * _MM)),
    ("datasheet", "full_travel_rotation", _ANGLE, 3, (1e-6, 360 * _DEG)),
    ("datasheet", "resolution_translation", _LENGTH, None, (1e-12, 1 * _MM)),
    ("datasheet", "resolution_rotation", _ANGLE, None, (1e-12, 1e-2)),
    ("datasheet", "repeatability_translation", _LENGTH, None, (1e-12, 1 * _MM)),
    ("datasheet", "repeatability_rotation", _ANGLE, None, (1e-12, 1e-2)),
    ("datasheet", "actuator_step_width", _LENGTH, 2, (1e-12, 1 * _MM)),
    ("datasheet", "actuator_sensor_resolution", _LENGTH, None, (1e-12, 1 * _MM)),
    ("datasheet", "actuator_max_speed", _SPEED, None, (1e-9, 1.0)),
)

SCHEMA_VERSION = 2

#: Sections holding ``{value, unit, source}`` entries.
_SECTIONS: tuple[str, ...] = ("assembly", "dimensions", "datasheet")
#: Every top-level key or section the file may have.
_TOP_KEYS: tuple[str, ...] = ("schema", "name", *_SECTIONS, "deviations", "sensors")
#: Fields of an entry table (a dimension's has :data:`_DIMENSION_FIELDS`).
_ENTRY_FIELDS: tuple[str, ...] = ("value", "unit", "source")
_DIMENSION_FIELDS: tuple[str, ...] = (*_ENTRY_FIELDS, "status")
#: Deepest nesting of tables and arrays the format has (the file itself counts 1):
#: file > ``[deviations]`` (or ``[sensors]``) > ``[deviations.<leg>]`` > entry table > value array.
MAX_DEPTH = 5
#: Two leg azimuths closer than this, modulo a turn, are coincident [rad].
AZIMUTH_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Quantity:
    """A value of the geometry file, in SI, with its unit as written, its source and, for a
    dimension, its status (``"assumed"``, ``"measured"``, ``"datasheet"``; ``""`` elsewhere)."""

    value: float | tuple[float, ...]
    unit: str
    source: str
    status: str = ""


#: Deviation keys of one leg: (key, allowed units, shape, plausible range of each value in SI or
#: ``None``). A calibration's deviations are micrometres and milliradians; the ranges allow a hundred
#: times more than a badly assembled robot could have.
_DEVIATION_SCHEMA: tuple[tuple[str, tuple[str, ...], tuple[int, ...], tuple[float, float] | None], ...] = (
    ("zero_offset", _LENGTH, (3,), (-10 * _MM, 10 * _MM)),
    ("axis_tilt_radial", _ANGLE, (2,), (-0.5, 0.5)),
    ("axis_tilt_tangential", _ANGLE, (2,), (-0.5, 0.5)),
    ("axis_tilt_passive", _ANGLE, (2,), (-0.5, 0.5)),
    ("scale", ("",), (2,), None),
    ("platform_point", _LENGTH, (3,), (-10 * _MM, 10 * _MM)),
)
#: Plausible ranges [m] of the sensor models' lengths, per key of ``[sensors.<leg>]``: a sensor's
#: error is at most a millimetre, its polynomial's length and its periods within a metre.
_SENSOR_RANGES: dict[str, tuple[float, float]] = {
    "poly": (-1 * _MM, 1 * _MM), "poly_length": (1e-6, 1.0), "periods": (1e-9, 1.0),
    "sin": (-1 * _MM, 1 * _MM), "cos": (-1 * _MM, 1 * _MM),
}


def plausible_ranges() -> dict[str, tuple[tuple[float, float], str]]:
    """Every length and angle key of the file -> ``(plausible range (lo, hi) in SI, SI unit)``.

    Keys as in error messages: ``section.key``, ``deviations.<leg>.key`` written
    ``deviations.*.key``, ``sensors.*.<actuator>_key``. Checked for every value when a file is
    read (:class:`~smarpod_pin.exceptions.GeometryRangeError`).
    """
    # the first unit of each key's is SI
    out = {f"{sec}.{key}": (rng, units[0]) for sec, key, units, _, rng in _SCHEMA}
    out.update({f"deviations.*.{key}": (rng, units[0]) for key, units, _, rng in _DEVIATION_SCHEMA
                if rng is not None})
    out.update({f"sensors.*.{a}_{k}": (rng, "m") for a in ACTUATORS for k, rng in _SENSOR_RANGES.items()})
    return out


@dataclass(frozen=True)
class LegDeviation:
    r"""Geometric errors of one leg, applied to the Pinocchio model (all zero: nominal).

    Attributes:
        zero_offset: Shift of the whole leg in ``B`` (3,) [m]: the rotule centre at
            :math:`q = 0` moves from its nominal place by this vector.
        axis_tilt: Tilts of the radial, tangential and passive axes (3, 2) [rad]. With
            :math:`a` a nominal axis in the leg frame, :math:`n_1 = z \times a / |z \times a|`,
            :math:`n_2 = a \times n_1` and :math:`\theta = (\theta_1, \theta_2)`, the axis becomes
            :math:`a' = \cos|\theta|\, a + \sin|\theta|\, (\theta_1 n_1 + \theta_2 n_2)/|\theta|`.
        scale: Relative scale errors of the radial and tangential actuators (2,) [-]: a
            sensor value :math:`q` is a displacement :math:`(1 + k)\, q` along the axis.
        platform_point: Shift of the rotule point on the platform, in ``P`` (3,) [m].
    """

    zero_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis_tilt: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    scale: tuple[float, float] = (0.0, 0.0)
    platform_point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def is_zero(self) -> bool:
        """True when the leg is nominal."""
        return not any(np.any(np.asarray(getattr(self, f))) for f in (
            "zero_offset", "axis_tilt", "scale", "platform_point"))

    def as_vector(self) -> NDArray:
        """The 14 deviations ``[zero_offset(3), axis_tilt(6), scale(2), platform_point(3)]`` [m, rad, -]."""
        return np.concatenate([self.zero_offset, np.ravel(self.axis_tilt), self.scale, self.platform_point])

    @classmethod
    def from_vector(cls, x: NDArray) -> LegDeviation:
        """Inverse of :meth:`as_vector`."""
        x = np.asarray(x, dtype=float)
        t = x[3:9].reshape(3, 2)
        return cls(
            zero_offset=tuple(x[0:3].tolist()),  # type: ignore[arg-type]
            axis_tilt=tuple(tuple(r) for r in t.tolist()),  # type: ignore[arg-type]
            scale=tuple(x[9:11].tolist()),  # type: ignore[arg-type]
            platform_point=tuple(x[11:14].tolist()),  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class Geometry:
    """Assembly geometry of a SmarPod, in SI units.

    Attributes:
        path: File it was read from.
        name: Free-text name of the geometry.
        leg_names: Leg names, e.g. ``("A", "B", "C")``.
        quantities: Every ``section.key`` as a :class:`Quantity` (SI value, unit written, source).
        deviations: Geometric errors of each leg (optional section ``[deviations.<leg>]``;
            absent: nominal), rows in ``leg_names`` order.
        sensors: The actuators' sensor models (optional sections ``[sensors.<leg>]``; absent:
            ideal sensors), :class:`~smarpod_pin.sensors.SensorModel`.
    """

    path: str
    name: str
    leg_names: tuple[str, ...]
    quantities: dict[str, Quantity] = field(repr=False)
    deviations: tuple[LegDeviation, LegDeviation, LegDeviation] = field(
        default=(LegDeviation(), LegDeviation(), LegDeviation()), repr=False
    )
    sensors: SensorModel = field(default_factory=SensorModel.identity, repr=False)

    # -- loading -----------------------------------------------------------------------
    @classmethod
    def nominal(cls) -> Geometry:
        """The packaged nominal SmarPod 115.25 geometry."""
        return _nominal()

    @classmethod
    def from_file(cls, path: str | Path) -> Geometry:
        """Read and check a geometry TOML file.

        Checked: the file is readable UTF-8 (else the byte offset of the first bad byte),
        valid TOML, not nested too deep to parse; then everything :meth:`from_dict` checks.

        Raises:
            GeometryFileError: missing file, not UTF-8, TOML syntax error, nesting too deep,
                or any schema error of :meth:`from_dict`.
        """
        p = path_arg("path", path)
        data = read_toml(
            p, GeometryFileError, "file",
            f"arrays or inline tables nested too deep to parse; expected at most {MAX_DEPTH} "
            "levels (file > [deviations] > [deviations.<leg>] > entry table > value array)",
        )
        return cls.from_dict(data, path=str(p))

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: str = "<dict>") -> Geometry:
        """Build from the parsed TOML mapping (see :meth:`from_file`), checked against the schema.

        Checked: nesting at most :data:`MAX_DEPTH` deep; no unknown top-level key, section,
        key or entry field (the nearest valid name is suggested); ``schema`` the integer
        :data:`SCHEMA_VERSION` (schema 1 is upgraded first: module docstring); ``name`` a string;
        ``assembly.leg_names`` three distinct non-empty strings; every quantity of the schema
        present as ``{value, unit, source}`` (and ``status``, one of
        :data:`smarpod_pin.dimensions.STATUSES`, for a dimension) with a unit of its dimension,
        a number (not a boolean or string) or a list of the right count, finite, within its
        plausible range (:func:`plausible_ranges`); the dimensions consistent
        (:func:`smarpod_pin.dimensions.problems`); the leg azimuths pairwise more than
        :data:`AZIMUTH_TOLERANCE` apart (modulo a turn); ``[deviations.<leg>]`` only for
        existing legs, each actuator scale with ``1 + k > 0``.

        Raises:
            GeometryRangeError: a value outside its plausible range (naming the key, the value,
                the range and the unit).
            GeometryFileError: naming ``path``, the key (e.g. ``deviations.A.scale``) and what
                was expected.
        """
        if not isinstance(data, dict):
            raise GeometryFileError(path, "", f"must be a table of sections, got {_kind(data)}")
        deep = nesting_too_deep(data, MAX_DEPTH)
        if deep is not None:
            raise GeometryFileError(
                path, deep, f"tables or arrays nested deeper than the format's {MAX_DEPTH} levels "
                "(file > [deviations] > [deviations.<leg>] > entry table > value array)"
            )
        if type(data.get("schema")) is int and data["schema"] == 1:
            data = _from_schema_1(data, path)
        old = [k for k in ("limits", "body") if k in data]
        if old:
            raise GeometryFileError(
                path, old[0], f"[{old[0]}] is a section of schema 1; in schema {SCHEMA_VERSION} its keys are "
                "dimensions (section [dimensions], each with a status), or write schema = 1"
            )
        _reject_unknown(path, data, "", _TOP_KEYS, "top-level keys or sections")
        for section in _SECTIONS:
            sec = data.get(section)
            if sec is not None and not isinstance(sec, dict):
                raise GeometryFileError(path, section, f"must be a section [{section}], got {_kind(sec)}")
            if sec is not None:
                _reject_unknown(path, sec, section, _section_keys(section), "keys")
        schema = data.get("schema")
        if type(schema) is not int or schema != SCHEMA_VERSION:
            raise GeometryFileError(
                path, "schema", f"expected schema = {SCHEMA_VERSION} (an integer), got {schema!r}"
            )
        name = data.get("name", "")
        if not isinstance(name, str):
            raise GeometryFileError(path, "name", f"must be a string, got {name!r} ({_kind(name)})")
        leg_entry = _entry(data, path, "assembly", "leg_names")
        if leg_entry.get("unit", "") != "":
            raise GeometryFileError(
                path, "assembly.leg_names", f'unit must be "" (names have none), got {leg_entry["unit"]!r}'
            )
        if not isinstance(leg_entry.get("source", ""), str):
            raise GeometryFileError(
                path, "assembly.leg_names", f"source must be a string, got {leg_entry['source']!r}"
            )
        names = leg_entry["value"]
        if (
            not isinstance(names, list)
            or len(names) != 3
            or not all(isinstance(n, str) and n for n in names)
            or len(set(names)) != 3
        ):
            raise GeometryFileError(
                path, "assembly.leg_names", f"must be 3 distinct non-empty strings, got {names!r}"
            )
        quantities: dict[str, Quantity] = {}
        for section, key, units, length, rng in _SCHEMA:
            quantities[f"{section}.{key}"] = _quantity(data, path, section, key, units, length, plausible=rng)
        _check_dimensions(path, quantities)
        _check_azimuths(path, names, quantities["assembly.leg_azimuths"])
        deviations = _deviations(data, path, names)
        sensors = _sensors(data, path, names)
        return cls(path=path, name=name, leg_names=tuple(names), quantities=quantities, deviations=deviations,
                   sensors=sensors)

    def input_files(self) -> tuple[Path, ...]:
        """The file it was read from, if it is one (:mod:`smarpod_pin.inputs`): a calibrated copy
        keeps the path of the geometry it started from, so a save never replaces that file."""
        from .inputs import existing_files

        return existing_files([self.path])

    def with_dimensions(
        self, values: Mapping[str, Any], status: str = "assumed", source: str = "", name: str | None = None
    ) -> Geometry:
        """A copy with other values [m, rad] of some dimensions (:mod:`smarpod_pin.dimensions`).

        Args:
            values: Dimension key -> SI value (a number, or a sequence of the key's count).
            status: Their status, one of :data:`smarpod_pin.dimensions.STATUSES`.
            source: Their source (default: ``"with_dimensions"``).
            name: The copy's name (default: this one's).

        Raises:
            UnknownOptionError: an unknown key or status.
            ShapeError, NonFiniteInputError, ArgumentTypeError: not a finite value of the key's count.
            GeometryRangeError: a value outside its plausible range.
            GeometryFileError: the dimensions that result disagree (:func:`smarpod_pin.dimensions.problems`).
        """
        option("status", status, dims.STATUSES)
        quantities = dict(self.quantities)
        for key, v in values.items():
            option("dimension", key, dims.KEYS)
            spec = dims.SPEC[key]
            arr = finite_array(f"values[{key!r}]", v, () if spec.count is None else (spec.count,),
                               "a number" if spec.count is None else f"({spec.count},)")
            full = f"dimensions.{key}"
            unit = _KIND_UNITS[spec.kind][0]
            _check_range(self.path, full, np.atleast_1d(arr), spec.plausible, unit, 1.0,
                         spec.count is not None)
            value = float(arr) if spec.count is None else tuple(arr.tolist())
            quantities[full] = Quantity(value, unit, source or "with_dimensions", status)
        _check_dimensions(self.path, quantities)
        return replace(self, quantities=quantities, name=self.name if name is None else name)

    def with_deviations(self, deviations: tuple[LegDeviation, ...], name: str | None = None) -> Geometry:
        """A copy with other leg deviations (and optionally another name)."""
        return replace(self, deviations=tuple(deviations), name=self.name if name is None else name)

    def with_sensors(self, sensors: SensorModel, name: str | None = None) -> Geometry:
        """A copy with other actuator sensor models (and optionally another name)."""
        if not isinstance(sensors, SensorModel):
            raise ArgumentTypeError("sensors", sensors, "a smarpod_pin.sensors.SensorModel")
        return replace(self, sensors=sensors, name=self.name if name is None else name)

    # -- values ------------------------------------------------------------------------
    def value(self, key: str) -> Any:
        """SI value of ``section.key`` (float or array)."""
        return self.quantities[key].value

    def source(self, key: str) -> str:
        """Source of ``section.key`` as written in the file."""
        return self.quantities[key].source

    @property
    def leg_azimuths(self) -> NDArray:
        """Leg azimuths about ``z`` from ``x`` (3,) [rad]."""
        return np.array(self.value("assembly.leg_azimuths"))

    @property
    def rotule_circumradius(self) -> float:
        """``e = EA = EB = EC`` [m]."""
        return float(self.value("assembly.rotule_circumradius"))

    @property
    def home_height(self) -> float:
        """``h_E``: height of ``E`` above ``O`` at home [m]."""
        return float(self.value("assembly.home_height"))

    @property
    def home_position(self) -> NDArray:
        """``E`` at home in ``B``: ``(0, 0, h_E)`` [m]."""
        return np.array([0.0, 0.0, self.home_height])

    @property
    def rotule_tilt_max(self) -> float:
        """Largest angle between the platform normal and ``z`` the rotules' sockets allow [rad]
        (the dimension ``rotule_tilt_max``)."""
        return float(self.value("dimensions.rotule_tilt_max"))

    @property
    def dimensions(self) -> dict[str, Any]:
        """Every named dimension (:mod:`smarpod_pin.dimensions`): key -> SI value (float or tuple)."""
        return _dimension_values(self.quantities)

    def status(self, key: str) -> str:
        """Status of the dimension ``key`` (``"assumed"``, ``"measured"`` or ``"datasheet"``)."""
        return self.quantities[f"dimensions.{key}"].status

    def basis(self, keys: Sequence[str]) -> tuple[tuple[str, str], ...]:
        """``(key, status)`` of the dimensions ``keys``: what a shape or a limit made of them rests on."""
        return tuple((k, self.status(k)) for k in keys)

    def radial_units(self) -> NDArray:
        """Radial unit vectors ``r`` of the legs (3, 3), rows A, B, C, in ``B``."""
        phi = self.leg_azimuths
        return np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)

    def rotule_points_home(self) -> NDArray:
        """Rotule centres at home in ``B`` (3, 3) [m]: ``E0 + e r``, rows A, B, C."""
        return self.home_position + self.rotule_circumradius * self.radial_units()

    def to_toml(self) -> str:
        """The geometry as TOML text that :meth:`from_file` reads back to an equal geometry.

        Every string (the name, leg names, sources) and number is written by
        :mod:`smarpod_pin.toml_writer`: any text round-trips (quotes, backslashes, newlines,
        NUL, non-ASCII), floats are written in SI as their shortest ``repr`` (exact).

        The text is read back (:meth:`from_dict`) before it is returned: a geometry built in
        memory that its file reader would refuse is refused here, before any file is written.

        Raises:
            InvalidInputError: a string holding a lone surrogate (no UTF-8 file holds one), or a
                value the file format refuses (naming the key and why).
            NonFiniteInputError: a value that is NaN or infinite.
        """
        s = toml_writer.string
        lines = [
            "# smarpod-pin geometry file",
            f"schema = {SCHEMA_VERSION}",
            f"name = {s(self.name, 'name')}",
        ]
        sections: dict[str, list[str]] = {}
        names = ", ".join(s(n, "leg name") for n in self.leg_names)
        sections.setdefault("assembly", []).append(
            f'leg_names = {{ value = [{names}], unit = "", source = "" }}'
        )
        # Values are written in SI (repr of the float), so reading them back is exact.
        for section, k, units, _, _ in _SCHEMA:
            q = self.quantities[f"{section}.{k}"]
            sections.setdefault(section, []).append(_toml_entry(k, q.value, units[0], q.source, q.status))
        for leg, dev in zip(self.leg_names, self.deviations):
            if dev.is_zero:
                continue
            entries = sections.setdefault(f"deviations.{toml_writer.key(leg)}", [])
            values = (dev.zero_offset, *dev.axis_tilt, dev.scale, dev.platform_point)
            for (k, units, _, _), v in zip(_DEVIATION_SCHEMA, values):
                entries.append(_toml_entry(k, v, units[0], "calibration"))
        for i, leg in enumerate(self.leg_names):
            for j, act in enumerate(ACTUATORS):
                a = self.sensors.actuator(i, j)
                if not a.size:
                    continue
                entries = sections.setdefault(f"sensors.{toml_writer.key(leg)}", [])
                if a.poly:
                    entries.append(_toml_entry(f"{act}_poly", a.poly, "m", "calibration"))
                    entries.append(_toml_entry(f"{act}_poly_length", a.length, "m", "calibration"))
                if a.periods:
                    for key, v in (("periods", a.periods), ("sin", a.sin), ("cos", a.cos)):
                        entries.append(_toml_entry(f"{act}_{key}", v, "m", "calibration"))
        for section, entries in sections.items():
            lines += ["", f"[{section}]", *entries]
        text = "\n".join(lines) + "\n"
        try:  # what is written must load: refuse, before writing, what the reader would refuse
            Geometry.from_dict(tomllib.loads(text), path="<geometry to write>")
        except GeometryFileError as exc:
            raise InvalidInputError(f"geometry {self.name!r} cannot be written as a file that loads: "
                                    f"[{exc.key}] {exc.reason}") from exc
        return text


def _toml_entry(key: str, value: object, unit: str, source: str, status: str = "") -> str:
    s = toml_writer.string
    extra = f", status = {s(status, f'status of {key}')}" if status else ""
    return (f"{key} = {{ value = {toml_writer.numbers(value, key)}, unit = {s(unit, 'unit')}{extra}, "
            f"source = {s(source, f'source of {key}')} }}")


def _deviations(data: dict[str, Any], path: str, names: list[str]) -> tuple[LegDeviation, ...]:
    """The ``[deviations.<leg>]`` tables: only existing legs and known keys, scales ``1 + k > 0``."""
    sec = data.get("deviations", {})
    if not isinstance(sec, dict):
        raise GeometryFileError(
            path, "deviations", f"must be a table of legs [deviations.<leg>], got {_kind(sec)}"
        )
    unknown = sorted(str(k) for k in sec if k not in names)
    if unknown:
        raise GeometryFileError(
            path, f"deviations.{unknown[0]}",
            f"unknown legs {unknown}{did_you_mean(unknown[0], names)}; legs are {names} (assembly.leg_names)",
        )
    dev_keys = tuple(k for k, _, _, _ in _DEVIATION_SCHEMA)
    out = []
    for leg in names:
        table = sec.get(leg, {})
        if not isinstance(table, dict):
            raise GeometryFileError(
                path, f"deviations.{leg}", f"must be a table [deviations.{leg}], got {_kind(table)}"
            )
        _reject_unknown(path, table, f"deviations.{leg}", dev_keys, "keys")
        vals = {}
        for key, units, shape, rng in _DEVIATION_SCHEMA:
            if key in table:
                q = _quantity(data["deviations"], path, leg, key, units, shape[0], prefix="deviations.",
                              plausible=rng)
                vals[key] = q.value
            else:
                vals[key] = (0.0,) * shape[0]
        for i, (actuator, k) in enumerate(zip(_ACTIVE_JOINTS, vals["scale"])):
            if not 1.0 + k > 0.0:
                raise GeometryFileError(
                    path, f"deviations.{leg}.scale",
                    f"value[{i}] ({actuator} actuator) gives a non-positive scale 1 + k = {1.0 + k!r}; "
                    "expected k > -1 (dimensionless)",
                )
        out.append(LegDeviation(
            zero_offset=vals["zero_offset"],
            axis_tilt=(vals["axis_tilt_radial"], vals["axis_tilt_tangential"], vals["axis_tilt_passive"]),
            scale=vals["scale"],
            platform_point=vals["platform_point"],
        ))
    return tuple(out)


#: Keys of ``[sensors.<leg>]`` per actuator (``radial_poly``...), all lengths; ``poly_length`` a scalar.
_SENSOR_KEYS: tuple[str, ...] = ("poly", "poly_length", "periods", "sin", "cos")


def _sensors(data: dict[str, Any], path: str, names: list[str]) -> SensorModel:
    """The ``[sensors.<leg>]`` tables (absent: ideal sensors): known legs and keys, lengths in a unit of
    length, ``*_poly`` with its ``*_poly_length`` (positive), ``*_periods``, ``*_sin``, ``*_cos``
    together with equal counts, every actuator invertible (:class:`~smarpod_pin.sensors.ActuatorSensor`)."""
    sec = data.get("sensors", {})
    if not isinstance(sec, dict):
        raise GeometryFileError(path, "sensors", f"must be a table of legs [sensors.<leg>], got {_kind(sec)}")
    unknown = sorted(str(k) for k in sec if k not in names)
    if unknown:
        raise GeometryFileError(
            path, f"sensors.{unknown[0]}",
            f"unknown legs {unknown}{did_you_mean(unknown[0], names)}; legs are {names} (assembly.leg_names)",
        )
    keys = tuple(f"{a}_{k}" for a in ACTUATORS for k in _SENSOR_KEYS)
    out = []
    for leg in names:
        table = sec.get(leg, {})
        if not isinstance(table, dict):
            raise GeometryFileError(path, f"sensors.{leg}",
                                    f"must be a table [sensors.{leg}], got {_kind(table)}")
        _reject_unknown(path, table, f"sensors.{leg}", keys, "keys")
        for act in ACTUATORS:
            vals: dict[str, Any] = {}
            for k in _SENSOR_KEYS:
                key = f"{act}_{k}"
                if key not in table:
                    continue
                entry = table[key]
                raw = entry.get("value") if isinstance(entry, dict) else None
                n: int | None = len(raw) if isinstance(raw, list) and raw else 0
                if k == "poly_length":
                    n = None
                if n == 0 and not (isinstance(entry, dict) and "value" in entry):
                    n = 1  # not an entry table: the standard message of _quantity
                elif n == 0:
                    raise GeometryFileError(
                        path, f"sensors.{leg}.{key}",
                        f"value must be a non-empty list of numbers (unit {'/'.join(_LENGTH)}), "
                        f"got {_show(raw)}")
                q = _quantity(sec, path, leg, key, _LENGTH, n, prefix="sensors.", plausible=_SENSOR_RANGES[k])
                vals[k] = q.value
            where = f"sensors.{leg}.{act}"
            if ("poly" in vals) != ("poly_length" in vals):
                have, miss = ("poly", "poly_length") if "poly" in vals else ("poly_length", "poly")
                raise GeometryFileError(path, f"{where}_{miss}",
                                        f"missing key: {act}_{have} needs {act}_{miss}")
            periodic = [k for k in ("periods", "sin", "cos") if k in vals]
            if periodic and len(periodic) < 3:
                miss = next(k for k in ("periods", "sin", "cos") if k not in vals)
                raise GeometryFileError(path, f"{where}_{miss}",
                                        f"missing key: {act}_periods, {act}_sin and {act}_cos come together")
            try:
                out.append(ActuatorSensor(vals.get("poly", ()), vals.get("poly_length", 0.0),
                                          vals.get("periods", ()), vals.get("sin", ()), vals.get("cos", ()),
                                          name=f"{leg}.{act}"))
            except SensorModelError as exc:
                raise GeometryFileError(path, f"sensors.{leg}", f"{act}: {exc.reason}") from exc
    return SensorModel(tuple(out))


def _entry(data: dict[str, Any], path: str, section: str, key: str, prefix: str = "") -> dict[str, Any]:
    """The entry table ``section.key``: present, a table with ``value``, no unknown field (a
    dimension's fields are :data:`_DIMENSION_FIELDS`)."""
    sec = data.get(section)
    if sec is None:
        raise GeometryFileError(path, prefix + section, f"missing section [{prefix}{section}]")
    if not isinstance(sec, dict):
        raise GeometryFileError(
            path, prefix + section, f"must be a section [{prefix}{section}], got {_kind(sec)}"
        )
    entry = sec.get(key)
    full = f"{prefix}{section}.{key}"
    if entry is None:
        raise GeometryFileError(path, full, "missing key; expected a table {value, unit, source}")
    if not isinstance(entry, dict) or "value" not in entry:
        raise GeometryFileError(
            path, full, f"must be a table {{value, unit, source}}, got {_show(entry)} ({_kind(entry)})"
        )
    fields = _DIMENSION_FIELDS if not prefix and section == "dimensions" else _ENTRY_FIELDS
    _reject_unknown(path, entry, full, fields, "fields")
    return entry


def _quantity(
    data: dict[str, Any],
    path: str,
    section: str,
    key: str,
    units: tuple[str, ...],
    length: int | None,
    prefix: str = "",
    plausible: tuple[float, float] | None = None,
) -> Quantity:
    """Entry ``section.key`` in SI: a known unit of its dimension, numbers (no bool or string) of
    the right count, finite, within ``plausible`` (SI; :class:`GeometryRangeError` otherwise);
    a dimension's ``status`` one of :data:`smarpod_pin.dimensions.STATUSES`."""
    full = f"{prefix}{section}.{key}"
    entry = _entry(data, path, section, key, prefix)
    unit_text = "dimensionless" if units == ("",) else "unit " + "/".join(units)
    if "unit" not in entry:
        raise GeometryFileError(path, full, f"missing field 'unit'; expected one of {_units_list(units)}")
    unit = entry["unit"]
    if not isinstance(unit, str) or unit not in units:
        hint = did_you_mean(unit, units) if isinstance(unit, str) else ""
        raise GeometryFileError(
            path, full, f"unit must be one of {_units_list(units)}, got {unit!r}{hint}"
        )
    source = entry.get("source", "")
    if not isinstance(source, str):
        raise GeometryFileError(path, full, f"source must be a string, got {source!r} ({_kind(source)})")
    status = ""
    if not prefix and section == "dimensions":
        if "status" not in entry:
            raise GeometryFileError(
                path, full, f"missing field 'status'; expected one of {_units_list(dims.STATUSES)} "
                "(a placeholder, a measurement on the robot, a vendor document)"
            )
        status = entry["status"]
        if not isinstance(status, str) or status not in dims.STATUSES:
            hint = did_you_mean(status, dims.STATUSES) if isinstance(status, str) else ""
            raise GeometryFileError(
                path, full, f"status must be one of {_units_list(dims.STATUSES)}, got {_show(status)}{hint}"
            )
    raw = entry["value"]
    if length is None and isinstance(raw, list):
        raise GeometryFileError(
            path, full, f"value must be a number ({unit_text}), not a list; got {_show(raw)}"
        )
    if length is not None and (not isinstance(raw, list) or len(raw) != length):
        raise GeometryFileError(
            path, full,
            f"value must be a list of {length} numbers ({unit_text}), got {_show(raw)} ({_kind(raw)})",
        )
    items = [raw] if length is None else raw
    for i, x in enumerate(items):
        if isinstance(x, bool) or not isinstance(x, int | float):
            at = "value" if length is None else f"value[{i}]"
            raise GeometryFileError(
                path, full,
                f"{at} must be numeric (an integer or a float, {unit_text}), got {_show(x)} ({_kind(x)})",
            )
    arr = np.array([_to_float(x) for x in items], dtype=float)
    if not np.isfinite(arr).all():
        raise GeometryFileError(path, full, f"value must be finite, got {_show(raw)} {unit}")
    if plausible is not None:
        _check_range(path, full, arr, plausible, unit, UNITS[unit], length is not None)
    if length is None:
        arr = arr.reshape(())
    si = arr * UNITS[unit]
    return Quantity(
        value=float(si) if si.ndim == 0 else tuple(si.tolist()), unit=unit, source=source, status=status
    )


def _check_range(path: str, key: str, values: NDArray, plausible: tuple[float, float], unit: str,
                 factor: float, listed: bool) -> None:
    """Every value (in ``unit``, ``factor`` to SI) within ``plausible`` (SI), else :class:`GeometryRangeError`
    naming ``key`` (``key[i]`` for element ``i`` of a list)."""
    lo, hi = plausible
    for i, v in enumerate(np.asarray(values, dtype=float).tolist()):
        if not lo <= v * factor <= hi:
            at = f"{key}[{i}]" if listed else key
            raise GeometryRangeError(path, at, v, lo / factor, hi / factor, unit)


def _dimension_values(quantities: Mapping[str, Quantity]) -> dict[str, Any]:
    """The dimensions of ``quantities`` (``"dimensions.<key>"`` -> :class:`Quantity`): key -> SI value."""
    return {k: quantities[f"dimensions.{k}"].value for k in dims.KEYS}


def _check_dimensions(path: str, quantities: Mapping[str, Quantity]) -> None:
    """The first of :func:`smarpod_pin.dimensions.problems` of the dimensions of ``quantities`` as a
    :class:`GeometryFileError`."""
    found = dims.problems(_dimension_values(quantities))
    if found:
        key, reason = found[0]
        raise GeometryFileError(path, f"dimensions.{key}", reason)


def _from_schema_1(data: dict[str, Any], path: str) -> dict[str, Any]:
    """A schema-1 mapping rewritten as schema 2 (module docstring): ``[limits]`` and ``[body]`` into
    ``[dimensions]``, the dimensions it lacks from the packaged nominal file."""
    out = {k: v for k, v in data.items() if k not in ("limits", "body")}
    out["schema"] = SCHEMA_VERSION
    v1 = {"limits": ("rotule_tilt_max",),
          "body": ("platform_radius", "platform_thickness", "platform_clearance", "base_size")}
    moved: dict[str, Any] = {}
    for section, keys in v1.items():
        sec = data.get(section, {})
        if not isinstance(sec, dict):
            raise GeometryFileError(path, section, f"must be a section [{section}], got {_kind(sec)}")
        _reject_unknown(path, sec, section, keys, "keys (schema 1)")
        for key in keys:
            if key in sec:
                entry = sec[key]
                if not isinstance(entry, dict) or "value" not in entry:
                    raise GeometryFileError(path, f"{section}.{key}",
                                            f"must be a table {{value, unit, source}}, got {_show(entry)}")
                moved[key] = {**entry, "status": "assumed"}
    if "base_size" in moved:
        size = moved.pop("base_size")
        sheet = data.get("datasheet")
        foot = sheet.get("footprint") if isinstance(sheet, dict) else None
        raw = size.get("value")
        if not isinstance(raw, list) or len(raw) != 3 or not all(isinstance(x, int | float) for x in raw):
            raise GeometryFileError(path, "body.base_size", f"must be a list of 3 numbers, got {_show(raw)}")
        unit = size.get("unit", "")
        if isinstance(foot, dict) and isinstance(foot.get("value"), list) and unit in UNITS and \
                foot.get("unit") in UNITS and len(foot["value"]) == 3:
            f1, f2 = UNITS[unit], UNITS[foot["unit"]]
            if any(abs(a * f1 - b * f2) > 1e-12 for a, b in zip(raw[:2], foot["value"][:2])):
                raise GeometryFileError(
                    path, "body.base_size",
                    f"footprint {raw[:2]} {unit} differs from datasheet.footprint {foot['value'][:2]} "
                    f"{foot['unit']}: schema 2 draws the base plate with the datasheet's footprint")
        moved["base_thickness"] = {**size, "value": raw[2]}
    nominal = Geometry.nominal()
    dimensions = {}
    for key in dims.KEYS:
        if key in moved:
            dimensions[key] = moved[key]
        else:
            q = nominal.quantities[f"dimensions.{key}"]
            unit = _KIND_UNITS[dims.SPEC[key].kind][0]
            value = list(q.value) if isinstance(q.value, tuple) else q.value
            source = f"not in this schema-1 file: the packaged nominal value ({q.source})"
            dimensions[key] = {"value": value, "unit": unit, "status": "assumed", "source": source}
    out["dimensions"] = dimensions
    return out


#: The two actuated joints, in the order of ``LegDeviation.scale``.
_ACTIVE_JOINTS: tuple[str, str] = ("radial", "tangential")


def did_you_mean(name: Any, valid: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` with ``x`` the valid name nearest to ``name`` (difflib), or ``""``."""
    import difflib  # start-up: only for an error message

    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def nesting_too_deep(obj: Any, max_depth: int) -> str | None:
    """Key path of the first table (dict) or array (list) nested more than ``max_depth`` deep.

    ``obj`` itself is depth 1. Iterative (a pathological depth cannot overflow the stack) and
    stops descending past ``max_depth`` (a cyclic structure ends too). ``None``: not too deep.
    """
    stack: list[tuple[Any, str, int]] = [(obj, "", 1)]
    while stack:
        node, where, depth = stack.pop()
        if not isinstance(node, dict | list):
            continue
        if depth > max_depth:
            return where or "<root>"
        if isinstance(node, dict):
            stack.extend((v, f"{where}.{k}" if where else str(k), depth + 1) for k, v in node.items())
        else:
            stack.extend((v, f"{where}[{i}]", depth + 1) for i, v in enumerate(node))
    return None


def utf8_reason(raw: bytes, exc: UnicodeDecodeError, kind: str) -> str:
    """Message for a file that is not UTF-8: the first bad byte, its offset and line."""
    line = raw.count(b"\n", 0, exc.start) + 1
    return (
        f"not UTF-8 text: invalid byte 0x{raw[exc.start]:02x} at byte offset {exc.start} (line {line}); "
        f"expected {kind} file in UTF-8"
    )


def reject_unknown(
    table: Mapping[Any, Any], valid: Sequence[str], what: str, fail: Callable[[str, str], Exception],
    where: str = "", *, listed: bool = False,
) -> None:
    """Raise ``fail(key, reason)`` if ``table`` has keys not in ``valid`` (the file readers' check).

    The first unknown key in sorted order is the one named: ``key`` is ``where.<it>`` (``<it>`` at
    the top level); the reason is ``"unknown <what> <it>"`` (with ``listed``: the list of every
    unknown key, then ``" in [<where>]"``), the nearest valid name (:func:`did_you_mean`) and the
    valid ones.
    """
    unknown = sorted(str(k) for k in table if k not in valid)
    if not unknown:
        return
    named = (f"{unknown}" + (f" in [{where}]" if where else "")) if listed else repr(unknown[0])
    raise fail(
        f"{where}.{unknown[0]}" if where else unknown[0],
        f"unknown {what} {named}{did_you_mean(unknown[0], valid)}; expected one of: {', '.join(valid)}",
    )


def _reject_unknown(path: str, table: dict[str, Any], where: str, valid: Sequence[str], what: str) -> None:
    """:func:`reject_unknown` for the geometry file (every unknown key listed)."""
    reject_unknown(table, valid, what, lambda key, reason: GeometryFileError(path, key, reason), where,
                   listed=True)


def _section_keys(section: str) -> tuple[str, ...]:
    """The keys a section may hold."""
    keys = tuple(k for s, k, _, _, _ in _SCHEMA if s == section)
    return ("leg_names", *keys) if section == "assembly" else keys


def _check_azimuths(path: str, names: Sequence[str], q: Quantity) -> None:
    """The leg azimuths must be pairwise more than :data:`AZIMUTH_TOLERANCE` apart, modulo a turn."""
    phi = np.asarray(q.value, dtype=float)
    f = UNITS[q.unit]
    for i in range(len(phi)):
        for j in range(i + 1, len(phi)):
            gap = abs(math.remainder(float(phi[i] - phi[j]), 2.0 * math.pi))
            if gap <= AZIMUTH_TOLERANCE:
                raise GeometryFileError(
                    path, "assembly.leg_azimuths",
                    f"legs {names[i]} and {names[j]} have coincident azimuths ({phi[i] / f:.12g} and "
                    f"{phi[j] / f:.12g} {q.unit}, {gap:.3g} rad apart modulo a turn); expected three "
                    f"azimuths pairwise more than {AZIMUTH_TOLERANCE:g} rad apart",
                )


def _units_list(units: Sequence[str]) -> str:
    return ", ".join(repr(u) for u in units)


def _to_float(x: int | float) -> float:
    try:
        return float(x)
    except OverflowError:  # an integer beyond the float range
        return math.inf


def read_toml(
    p: Path, error: type[GeometryFileError], what: str, too_deep: str, parse_float: Any = float
) -> dict[str, Any]:
    """The parsed TOML file ``p``; each failure as ``error(p, key, reason)``.

    ``what`` names the file in the unreadable-file message, ``too_deep`` is the reason given
    for nesting beyond the parser's depth, ``parse_float`` as :func:`tomllib.loads`.
    """
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise error(p, "", f"cannot read {what}: {exc.strerror or exc}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(p, f"byte {exc.start}", utf8_reason(raw, exc, "a TOML")) from exc
    try:
        return tomllib.loads(text, parse_float=parse_float)
    except tomllib.TOMLDecodeError as exc:
        raise error(p, "", f"not valid TOML: {exc}") from exc
    except RecursionError as exc:
        raise error(p, "", too_deep) from exc


def kind_of(v: Any) -> str:
    """TOML/JSON name of the type of ``v``, for messages (a decimal is a number)."""
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float | Decimal):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    return f"a {type(v).__name__}"


def shown(v: Any) -> str:
    """``v`` for a message (``repr``; a decimal as written), cut to 60 characters."""
    s = str(v) if isinstance(v, Decimal) else repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


_kind, _show = kind_of, shown


@lru_cache(maxsize=1)
def _nominal() -> Geometry:
    return Geometry.from_file(resources.nominal_geometry_path())
