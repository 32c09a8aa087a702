"""Geometry file (TOML): how three legs of the URDF make a SmarPod.

The file holds the assembly (leg azimuths, rotule circumradius ``e``, home height
``h_E`` of the platform centre ``E``), the limits the URDF cannot say (rotule
tilt), the shapes of the platform and base, and the datasheet figures. Every
quantity is a table ``{value, unit, source}``; values are converted to SI here
(metres, radians, seconds, kilograms) and nowhere else.

The leg's own geometry (joint axes, hence the slide inclination ``alpha``, and the
travels) is the URDF's: see :mod:`smarpod_pin.assembly`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import tomllib
from numpy.typing import NDArray

from . import resources
from .exceptions import GeometryFileError
from .units import FACTORS

#: Unit name -> factor to SI (:data:`smarpod_pin.units.FACTORS`).
UNITS: dict[str, float] = FACTORS

#: Dimension expected for each key: the units it may be written in.
_LENGTH = ("m", "mm", "um", "nm")
_ANGLE = ("rad", "deg", "urad")
_SPEED = ("m/s", "mm/s")
_MASS = ("kg", "g")

# (section, key, allowed units, expected length or None for a scalar)
_SCHEMA: tuple[tuple[str, str, tuple[str, ...], int | None], ...] = (
    ("assembly", "leg_azimuths", _ANGLE, 3),
    ("assembly", "rotule_circumradius", _LENGTH, None),
    ("assembly", "home_height", _LENGTH, None),
    ("limits", "rotule_tilt_max", _ANGLE, None),
    ("body", "platform_radius", _LENGTH, None),
    ("body", "platform_thickness", _LENGTH, None),
    ("body", "platform_clearance", _LENGTH, None),
    ("body", "base_size", _LENGTH, 3),
    ("datasheet", "footprint", _LENGTH, 3),
    ("datasheet", "mass", _MASS, None),
    ("datasheet", "full_travel_translation", _LENGTH, 3),
    ("datasheet", "full_travel_rotation", _ANGLE, 3),
    ("datasheet", "resolution_translation", _LENGTH, None),
    ("datasheet", "resolution_rotation", _ANGLE, None),
    ("datasheet", "repeatability_translation", _LENGTH, None),
    ("datasheet", "repeatability_rotation", _ANGLE, None),
    ("datasheet", "actuator_step_width", _LENGTH, 2),
    ("datasheet", "actuator_sensor_resolution", _LENGTH, None),
    ("datasheet", "actuator_max_speed", _SPEED, None),
)

_POSITIVE = {
    "rotule_circumradius",
    "home_height",
    "rotule_tilt_max",
    "platform_radius",
    "platform_thickness",
    "base_size",
}

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Quantity:
    """A value of the geometry file, in SI, with its unit as written and its source."""

    value: float | tuple[float, ...]
    unit: str
    source: str


#: Deviation keys of one leg: (key, allowed units, shape).
_DEVIATION_SCHEMA: tuple[tuple[str, tuple[str, ...], tuple[int, ...]], ...] = (
    ("zero_offset", _LENGTH, (3,)),
    ("axis_tilt_radial", _ANGLE, (2,)),
    ("axis_tilt_tangential", _ANGLE, (2,)),
    ("axis_tilt_passive", _ANGLE, (2,)),
    ("scale", ("",), (2,)),
    ("platform_point", _LENGTH, (3,)),
)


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
    """

    path: str
    name: str
    leg_names: tuple[str, ...]
    quantities: dict[str, Quantity] = field(repr=False)
    deviations: tuple[LegDeviation, LegDeviation, LegDeviation] = field(
        default=(LegDeviation(), LegDeviation(), LegDeviation()), repr=False
    )

    # -- loading -----------------------------------------------------------------------
    @classmethod
    def nominal(cls) -> Geometry:
        """The packaged nominal SmarPod 115.25 geometry."""
        return _nominal()

    @classmethod
    def from_file(cls, path: str | Path) -> Geometry:
        """Read and check a geometry TOML file.

        Raises:
            GeometryFileError: missing file, TOML syntax error, missing key, unknown or
                wrong-dimension unit, wrong length, non-finite or non-positive value.
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise GeometryFileError(p, "", f"cannot read file: {exc.strerror or exc}") from exc
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise GeometryFileError(p, "", f"not valid TOML: {exc}") from exc
        return cls.from_dict(data, path=str(p))

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: str = "<dict>") -> Geometry:
        """Build from the parsed TOML mapping (see :meth:`from_file`)."""
        schema = data.get("schema")
        if schema != SCHEMA_VERSION:
            raise GeometryFileError(path, "schema", f"expected schema = {SCHEMA_VERSION}, got {schema!r}")
        name = data.get("name", "")
        if not isinstance(name, str):
            raise GeometryFileError(path, "name", f"must be a string, got {name!r}")
        names = _entry(data, path, "assembly", "leg_names")["value"]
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
        for section, key, units, length in _SCHEMA:
            quantities[f"{section}.{key}"] = _quantity(data, path, section, key, units, length)
        deviations = _deviations(data, path, names)
        return cls(path=path, name=name, leg_names=tuple(names), quantities=quantities, deviations=deviations)

    def with_deviations(self, deviations: tuple[LegDeviation, ...], name: str | None = None) -> Geometry:
        """A copy with other leg deviations (and optionally another name)."""
        return replace(self, deviations=tuple(deviations), name=self.name if name is None else name)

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
        """Largest angle between the platform normal and ``z`` the rotules allow [rad]."""
        return float(self.value("limits.rotule_tilt_max"))

    def radial_units(self) -> NDArray:
        """Radial unit vectors ``r`` of the legs (3, 3), rows A, B, C, in ``B``."""
        phi = self.leg_azimuths
        return np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)

    def rotule_points_home(self) -> NDArray:
        """Rotule centres at home in ``B`` (3, 3) [m]: ``E0 + e r``, rows A, B, C."""
        return self.home_position + self.rotule_circumradius * self.radial_units()

    def to_toml(self) -> str:
        """The geometry as TOML text that :meth:`from_file` reads back to an equal geometry."""
        lines = [
            "# smarpod-pin geometry file",
            f"schema = {SCHEMA_VERSION}",
            f"name = {_toml_str(self.name)}",
        ]
        sections: dict[str, list[str]] = {}
        names = ", ".join(_toml_str(n) for n in self.leg_names)
        sections.setdefault("assembly", []).append(
            f'leg_names = {{ value = [{names}], unit = "", source = "" }}'
        )
        # Values are written in SI (repr of the float), so reading them back is exact.
        for (section, k, units, _), q in zip(_SCHEMA, self.quantities.values()):
            sections.setdefault(section, []).append(_toml_entry(k, q.value, units[0], q.source))
        for leg, dev in zip(self.leg_names, self.deviations):
            if dev.is_zero:
                continue
            entries = sections.setdefault(f"deviations.{leg}", [])
            values = (dev.zero_offset, *dev.axis_tilt, dev.scale, dev.platform_point)
            for (k, units, _), v in zip(_DEVIATION_SCHEMA, values):
                entries.append(_toml_entry(k, v, units[0], "calibration"))
        for section, entries in sections.items():
            lines += ["", f"[{section}]", *entries]
        return "\n".join(lines) + "\n"


def _toml_entry(key: str, value: object, unit: str, source: str) -> str:
    v = np.asarray(value, dtype=float)
    val = repr(float(v)) if v.ndim == 0 else "[" + ", ".join(repr(float(x)) for x in v) + "]"
    return f"{key} = {{ value = {val}, unit = {_toml_str(unit)}, source = {_toml_str(source)} }}"


def _deviations(data: dict[str, Any], path: str, names: list[str]) -> tuple[LegDeviation, ...]:
    sec = data.get("deviations", {})
    if not isinstance(sec, dict):
        raise GeometryFileError(path, "deviations", "must be a table of legs")
    unknown = set(sec) - set(names)
    if unknown:
        raise GeometryFileError(path, "deviations", f"unknown legs {sorted(unknown)}; legs are {names}")
    out = []
    for leg in names:
        table = sec.get(leg, {})
        extra = set(table) - {k for k, _, _ in _DEVIATION_SCHEMA}
        if extra:
            raise GeometryFileError(path, f"deviations.{leg}", f"unknown keys {sorted(extra)}")
        vals = {}
        for key, units, shape in _DEVIATION_SCHEMA:
            if key in table:
                q = _quantity(data["deviations"], path, leg, key, units, shape[0], prefix="deviations.")
                vals[key] = q.value
            else:
                vals[key] = (0.0,) * shape[0]
        out.append(LegDeviation(
            zero_offset=vals["zero_offset"],
            axis_tilt=(vals["axis_tilt_radial"], vals["axis_tilt_tangential"], vals["axis_tilt_passive"]),
            scale=vals["scale"],
            platform_point=vals["platform_point"],
        ))
    return tuple(out)


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _entry(data: dict[str, Any], path: str, section: str, key: str, prefix: str = "") -> dict[str, Any]:
    sec = data.get(section)
    if not isinstance(sec, dict):
        raise GeometryFileError(path, prefix + section, "missing section")
    entry = sec.get(key)
    if entry is None:
        raise GeometryFileError(path, f"{prefix}{section}.{key}", "missing key")
    if not isinstance(entry, dict) or "value" not in entry:
        raise GeometryFileError(
            path, f"{prefix}{section}.{key}", f"must be a table {{value, unit, source}}, got {entry!r}"
        )
    return entry


def _quantity(
    data: dict[str, Any],
    path: str,
    section: str,
    key: str,
    units: tuple[str, ...],
    length: int | None,
    prefix: str = "",
) -> Quantity:
    full = f"{prefix}{section}.{key}"
    entry = _entry(data, path, section, key, prefix)
    unit = entry.get("unit")
    if unit not in units:
        raise GeometryFileError(path, full, f"unit must be one of {', '.join(units)}, got {unit!r}")
    source = entry.get("source", "")
    if not isinstance(source, str):
        raise GeometryFileError(path, full, f"source must be a string, got {source!r}")
    raw = entry["value"]
    try:
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryFileError(path, full, f"value must be numeric, got {raw!r}") from exc
    if length is None and arr.ndim != 0:
        raise GeometryFileError(path, full, f"value must be a number, got {raw!r}")
    if length is not None and arr.shape != (length,):
        raise GeometryFileError(path, full, f"value must be a list of {length} numbers, got {raw!r}")
    if not np.isfinite(arr).all():
        raise GeometryFileError(path, full, f"value must be finite, got {raw!r} {unit}")
    if not prefix and key in _POSITIVE and not (arr > 0).all():
        raise GeometryFileError(path, full, f"value must be positive, got {raw!r} {unit}")
    si = arr * UNITS[unit]
    return Quantity(
        value=float(si) if si.ndim == 0 else tuple(si.tolist()), unit=unit, source=source
    )


@lru_cache(maxsize=1)
def _nominal() -> Geometry:
    return Geometry.from_file(resources.nominal_geometry_path())
