r"""Calibration measurements: typed containers and their JSON file.

Three kinds, all in SI inside the library ([m], [rad]):

(a) :class:`PoseMeasurements` -- platform poses measured (vision, laser tracker) with the
    actuators at sensor readings :math:`q_a`, in one of two frames (``frame``):

    - ``"robot"`` (default): the pose is ``(x, y, z, rx, ry, rz)`` with the default pivot
      (``E``, relative), so ``(x, y, z)`` is the displacement of the platform origin ``E``
      from its nominal home :math:`E_0`, in ``B``: the instrument is taken as registered to
      ``B`` and its target as the platform frame ``P``;
    - ``"instrument"``: each row is the placement :math:`{}^I M_T` of the instrument's target
      frame ``T`` in the instrument frame ``I`` as the instrument reports it: the origin of
      ``T`` in ``I`` and the orientation angles of :math:`{}^I R_T` (the file's
      ``convention``). The fit then also estimates :math:`{}^B M_I` and :math:`{}^P M_T`
      (:mod:`.models`).
(b) :class:`JointDisplacementMeasurements` -- the thesis' interferometer protocol: the
    displacement of one stage along its own axis [m] (physical, not the sensor
    reading) between two commanded poses, which the controller reaches. With
    ``estimate_cosine_error`` each ``run`` (one beam set-up; default one per stage) gets a
    cosine error :math:`\varepsilon = 1 - \cos\alpha` (:math:`\alpha` the beam's angle to
    the stage's axis): the interferometer reads :math:`(1 - \varepsilon)` times the displacement.
(c) :class:`DistanceMeasurements` -- the distance between a platform target at one
    actuator reading and either the same or another platform target at a second
    reading (laser-tracker distance, free of any registration) or a point fixed in
    ``B`` (ball bar). With ``estimate_targets`` the targets' points in ``P`` are estimated
    too (one point per label; the given coordinates are the starting values).

File format (JSON, units in every field name)
---------------------------------------------
.. code-block:: json

    {
      "format": "smarpod-pin calibration measurements",
      "schema": 1,
      "convention": "thesis",
      "poses": {
        "frame": "robot",
        "sigma_translation_um": 1.0, "sigma_rotation_urad": 20.0, "sigma_actuator_nm": 1.0,
        "rows": [{"q_active_mm": [0.1, 0, 0, 0, 0, 0], "pose_mm_deg": [0.1, 0, 0, 0, 0, 0]}]
      },
      "joint_displacements": {
        "sigma_um": 0.1, "estimate_cosine_error": false,
        "rows": [{"from_pose_mm_deg": [0, 0, 0, 0, 0, 0], "to_pose_mm_deg": [0, 0, -1, 0, 0, 0],
                  "joint": "A.radial", "displacement_mm": -1.7320, "run": "A.radial"}]
      },
      "distances": {
        "sigma_um": 1.0, "sigma_actuator_nm": 1.0, "estimate_targets": false,
        "rows": [{"a": {"platform_point_mm": [0, 0, 5], "q_active_mm": [0, 0, 0, 0, 0, 0],
                        "target": "T1"},
                  "b": {"base_point_mm": [0, 0, 0]}, "distance_mm": 21.7}]
      }
    }

- ``q_active_mm``: six actuator readings A radial, A tangential, B radial, B tangential,
  C radial, C tangential [mm]; ``pose_mm_deg``: ``x, y, z`` [mm], ``rx, ry, rz`` [deg] in
  the file's ``convention`` (``"thesis"`` or ``"smaract"``).
- ``joint``: ``"<leg>.<radial|tangential|passive>"``.
- ``platform_point_mm``: a target in ``P`` (origin ``E``) [mm]; ``base_point_mm``: a point in ``B`` [mm].
- Optional: ``poses.frame`` (``"robot"``, the default, or ``"instrument"``: ``pose_mm_deg``
  is then the target's placement in the instrument frame, origin [mm] and angles [deg]);
  ``joint_displacements.estimate_cosine_error`` (default ``false``) and a row's ``run``
  (the beam set-up; default its ``joint``); ``distances.estimate_targets`` (default
  ``false``) and an endpoint's ``target`` label (default: its coordinates, so equal
  coordinates are one target; rows of one label must give equal coordinates).
- The ``sigma_*`` of a block are the standard deviations of its rows; a row may override
  any of them with the same key. Each block is optional, but the file needs one row.

Every problem raises :class:`~smarpod_pin.exceptions.MeasurementFileError` naming the
file, the field (``poses.rows[3].q_active_mm[2]``) or the line and column of a JSON
syntax error, and the offending value; unknown fields are rejected (a misspelt unit).
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import decimal_units as du
from .._validate import finite_array, flag, option, path_arg
from ..assembly import JOINTS
from ..atomic import write_text
from ..exceptions import ArgumentTypeError, InvalidInputError, MeasurementFileError
from ..geometry import did_you_mean, nesting_too_deep, utf8_reason
from ..rotations import CONVENTIONS, check_convention
from ..toml_writer import decimal as literal_decimal
from ..units import MM
from ._checks import booleans, indices, instance, row_index, text
from ._checks import leg_names as check_leg_names

FORMAT = "smarpod-pin calibration measurements"
SCHEMA = 1
#: Deepest nesting of objects and arrays the format has (the file itself counts 1):
#: file > ``distances`` > ``rows`` > row > ``a`` > ``q_active_mm``.
MAX_DEPTH = 6
#: Units of a pose in the file (mm, mm, mm, deg, deg, deg), as exact decimal factors to SI.
_POSE_UNITS = (du.MM, du.MM, du.MM, du.DEG, du.DEG, du.DEG)


def _sigmas(name: str, value: ArrayLike, n: int) -> NDArray:
    """Standard deviations (n,) from a scalar or (n,) [SI], all positive."""
    scalar = isinstance(value, numbers.Real) or (isinstance(value, np.ndarray) and value.ndim == 0)
    s = finite_array(name, value, () if scalar else (n,), f"({n},) or a scalar")
    s = np.broadcast_to(s, (n,))
    if not (s > 0).all():
        k = int(np.argmin(s > 0))
        raise InvalidInputError(f"{name}[{k}] must be positive, got {float(s[k])!r}")
    return np.array(s, dtype=float)


def _labels(name: str, value: Any, n: int, empty: bool = False) -> tuple[str, ...]:
    """``n`` labels (non-empty strings, or empty too with ``empty``)."""
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise ArgumentTypeError(name, value, f"a sequence of {n} strings")
    out = tuple(value)
    if len(out) != n or not all(isinstance(x, str) and (x or empty) for x in out):
        raise InvalidInputError(f"{name} must be {n} {'' if empty else 'non-empty '}strings, got {out!r}")
    return out


def target_label(point: ArrayLike) -> str:
    """The default label of a platform target: its coordinates in ``P`` in mm, e.g. ``"1,2,5mm"``
    (nine significant digits: equal coordinates, one target)."""
    x, y, z = (float(v) / MM for v in np.asarray(point, dtype=float))
    return f"{x:.9g},{y:.9g},{z:.9g}mm"


#: Frames of pose measurements: the robot's base (``B``, the platform frame ``P``) or an instrument's.
FRAMES: tuple[str, ...] = ("robot", "instrument")


@dataclass(frozen=True)
class PoseMeasurements:
    """(a) Platform poses measured with the actuators at sensor readings.

    Attributes:
        q_active: Actuator readings (N, 3, 2) [m], rows legs, columns radial, tangential.
        poses: Measured poses (N, 6) ``(x, y, z, rx, ry, rz)`` [m, rad], pivot ``E`` (relative).
        sigma_translation: Standard deviation of each coordinate of ``E`` (N,) [m].
        sigma_rotation: Standard deviation of each component of the rotation error (N,) [rad].
        sigma_actuator: Standard deviation of each actuator reading (N,) [m].
        convention: Orientation convention of ``poses``.
        frame: ``"robot"`` (``poses`` are platform poses in ``B``, pivot ``E`` relative) or
            ``"instrument"`` (``poses`` are the placements of the target frame ``T`` in the
            instrument frame ``I``: origin [m], angles [rad] in ``convention``).
    """

    q_active: NDArray
    poses: NDArray
    sigma_translation: NDArray
    sigma_rotation: NDArray
    sigma_actuator: NDArray
    convention: str = "thesis"
    frame: str = "robot"
    kind: str = field(default="poses", init=False)

    def __post_init__(self) -> None:
        qa = finite_array("q_active", self.q_active, (None, 3, 2), "(N, 3, 2) [m]")
        n = qa.shape[0]
        object.__setattr__(self, "q_active", qa)
        object.__setattr__(self, "poses", finite_array("poses", self.poses, (n, 6), f"({n}, 6) [m, rad]"))
        for name in ("sigma_translation", "sigma_rotation", "sigma_actuator"):
            object.__setattr__(self, name, _sigmas(name, getattr(self, name), n))
        check_convention(self.convention)
        option("frame", self.frame, FRAMES)

    def __len__(self) -> int:
        return int(self.q_active.shape[0])

    @property
    def residual_size(self) -> int:
        """Residuals per row (3 position, 3 rotation)."""
        return 6

    def take(self, idx: ArrayLike) -> PoseMeasurements:
        """The rows ``idx``: integer indices in ``[-N, N)`` (any number, repeats allowed; none gives an
        empty block) or a mask of ``N`` booleans.

        Raises:
            ArgumentTypeError, ShapeError, OutOfRangeError: other indices (:func:`._checks.row_index`).
        """
        i = row_index("idx", idx, len(self))
        return PoseMeasurements(self.q_active[i], self.poses[i], self.sigma_translation[i],
                                self.sigma_rotation[i], self.sigma_actuator[i], self.convention, self.frame)


@dataclass(frozen=True)
class JointDisplacementMeasurements:
    """(b) Stage displacements between two commanded (and reached) poses.

    Attributes:
        pose_from: Commanded start poses (N, 6) [m, rad].
        pose_to: Commanded end poses (N, 6) [m, rad].
        leg: Leg index of each measured stage (N,) (0, 1, 2 = rows of ``q``).
        joint: Joint index (N,) (0 radial, 1 tangential, 2 passive).
        displacement: Measured displacement along the stage's axis (N,) [m].
        sigma: Its standard deviation (N,) [m].
        convention: Orientation convention of the poses.
        run: The beam set-up of each row (N,) (default ``"<leg>.<joint>"``, the legs named
            A, B, C: one set-up per stage; the file reader uses the file's leg names).
        estimate_cosine_error: Estimate a cosine error per run (:mod:`.models`).
    """

    pose_from: NDArray
    pose_to: NDArray
    leg: NDArray
    joint: NDArray
    displacement: NDArray
    sigma: NDArray
    convention: str = "thesis"
    run: tuple[str, ...] | None = None
    estimate_cosine_error: bool = False
    kind: str = field(default="joint_displacements", init=False)

    def __post_init__(self) -> None:
        a = finite_array("pose_from", self.pose_from, (None, 6), "(N, 6) [m, rad]")
        n = a.shape[0]
        object.__setattr__(self, "pose_from", a)
        b = finite_array("pose_to", self.pose_to, (n, 6), f"({n}, 6) [m, rad]")
        object.__setattr__(self, "pose_to", b)
        for name in ("leg", "joint"):
            object.__setattr__(self, name, indices(name, getattr(self, name), n, 3))
        d = finite_array("displacement", self.displacement, (n,), f"({n},) [m]")
        object.__setattr__(self, "displacement", d)
        object.__setattr__(self, "sigma", _sigmas("sigma", self.sigma, n))
        check_convention(self.convention)
        runs = (tuple(f"{'ABC'[i]}.{JOINTS[j]}" for i, j in zip(self.leg.tolist(), self.joint.tolist()))
                if self.run is None else _labels("run", self.run, n))
        object.__setattr__(self, "run", runs)
        object.__setattr__(self, "estimate_cosine_error", flag("estimate_cosine_error",
                                                                self.estimate_cosine_error))

    def __len__(self) -> int:
        return int(self.pose_from.shape[0])

    @property
    def residual_size(self) -> int:
        """Residuals per row."""
        return 1

    def take(self, idx: ArrayLike) -> JointDisplacementMeasurements:
        """The rows ``idx`` (as :meth:`PoseMeasurements.take`)."""
        i = row_index("idx", idx, len(self))
        return JointDisplacementMeasurements(self.pose_from[i], self.pose_to[i], self.leg[i], self.joint[i],
                                             self.displacement[i], self.sigma[i], self.convention,
                                             tuple(np.asarray(self.run, dtype=object)[i].tolist()),
                                             self.estimate_cosine_error)


@dataclass(frozen=True)
class DistanceMeasurements:
    """(c) Distances between a platform target and a second platform target or a base point.

    Attributes:
        point_a: Target ``a`` in ``P`` (N, 3) [m] (relative to ``E``).
        q_active_a: Actuator readings (N, 3, 2) [m] when ``a`` is measured.
        point_b: Point ``b`` (N, 3) [m]: in ``P`` where ``b_on_platform``, else in ``B``.
        q_active_b: Actuator readings (N, 3, 2) [m] for ``b`` (ignored for base points).
        b_on_platform: Whether ``b`` is a platform target (N,).
        distance: Measured distance (N,) [m].
        sigma: Its standard deviation (N,) [m].
        sigma_actuator: Standard deviation of each actuator reading (N,) [m].
        target_a: Target label of each ``a`` (N,) (default: its coordinates, :func:`target_label`).
        target_b: Target label of each platform ``b`` (N,) (``""`` for base points).
        estimate_targets: Estimate each labelled target's point in ``P`` (:mod:`.models`).
    """

    point_a: NDArray
    q_active_a: NDArray
    point_b: NDArray
    q_active_b: NDArray
    b_on_platform: NDArray
    distance: NDArray
    sigma: NDArray
    sigma_actuator: NDArray
    target_a: tuple[str, ...] | None = None
    target_b: tuple[str, ...] | None = None
    estimate_targets: bool = False
    kind: str = field(default="distances", init=False)

    def __post_init__(self) -> None:
        a = finite_array("point_a", self.point_a, (None, 3), "(N, 3) [m]")
        n = a.shape[0]
        object.__setattr__(self, "point_a", a)
        object.__setattr__(self, "point_b", finite_array("point_b", self.point_b, (n, 3), f"({n}, 3) [m]"))
        for name in ("q_active_a", "q_active_b"):
            q = finite_array(name, getattr(self, name), (n, 3, 2), f"({n}, 3, 2) [m]")
            object.__setattr__(self, name, q)
        b = booleans("b_on_platform", self.b_on_platform, n)
        object.__setattr__(self, "b_on_platform", b)
        object.__setattr__(self, "distance", finite_array("distance", self.distance, (n,), f"({n},) [m]"))
        if (self.distance < 0).any():
            k = int(np.argmax(self.distance < 0))
            raise InvalidInputError(f"distance[{k}] must be >= 0 m, got {float(self.distance[k])!r} m")
        object.__setattr__(self, "sigma", _sigmas("sigma", self.sigma, n))
        object.__setattr__(self, "sigma_actuator", _sigmas("sigma_actuator", self.sigma_actuator, n))
        ta = (tuple(target_label(p) for p in self.point_a) if self.target_a is None
              else _labels("target_a", self.target_a, n))
        tb = (tuple(target_label(p) if on else "" for p, on in zip(self.point_b, b.tolist()))
              if self.target_b is None else _labels("target_b", self.target_b, n, empty=True))
        object.__setattr__(self, "target_a", ta)
        object.__setattr__(self, "target_b", tuple(t if on else "" for t, on in zip(tb, b.tolist())))
        object.__setattr__(self, "estimate_targets", flag("estimate_targets", self.estimate_targets))
        seen: dict[str, NDArray] = {}
        ends_b = [(t, p) for t, p, on in zip(self.target_b, self.point_b, b) if on]
        for k, (lab, pt) in enumerate([*zip(self.target_a, a), *ends_b]):
            if lab in seen and not np.array_equal(seen[lab], pt):
                raise InvalidInputError(
                    f"target {lab!r} is given at two points, {seen[lab].tolist()} and {pt.tolist()} m "
                    f"(entry {k}); one label is one target")
            seen.setdefault(lab, pt)

    def targets(self) -> dict[str, NDArray]:
        """Each target label's point in ``P`` (3,) [m], in order of first appearance (a ends, then b)."""
        out: dict[str, NDArray] = {}
        for lab, pt in zip(self.target_a, self.point_a):
            out.setdefault(lab, pt.copy())
        for lab, pt, on in zip(self.target_b, self.point_b, self.b_on_platform):
            if on:
                out.setdefault(lab, pt.copy())
        return out

    def __len__(self) -> int:
        return int(self.point_a.shape[0])

    @property
    def residual_size(self) -> int:
        """Residuals per row."""
        return 1

    def take(self, idx: ArrayLike) -> DistanceMeasurements:
        """The rows ``idx`` (as :meth:`PoseMeasurements.take`)."""
        i = row_index("idx", idx, len(self))
        return DistanceMeasurements(
            self.point_a[i], self.q_active_a[i], self.point_b[i], self.q_active_b[i],
            self.b_on_platform[i], self.distance[i], self.sigma[i], self.sigma_actuator[i],
            tuple(np.asarray(self.target_a, dtype=object)[i].tolist()),
            tuple(np.asarray(self.target_b, dtype=object)[i].tolist()), self.estimate_targets,
        )


Measurements = PoseMeasurements | JointDisplacementMeasurements | DistanceMeasurements


@dataclass(frozen=True)
class MeasurementSet:
    """Measurements of every kind (each may be ``None``).

    Attributes:
        poses: (a) pose measurements.
        joint_displacements: (b) interferometer joint displacements.
        distances: (c) point-to-point distances.
        source: Where they were read from (for reports).
    """

    poses: PoseMeasurements | None = None
    joint_displacements: JointDisplacementMeasurements | None = None
    distances: DistanceMeasurements | None = None
    source: str = ""

    def __post_init__(self) -> None:
        instance("poses", self.poses, PoseMeasurements, "a PoseMeasurements", optional=True)
        instance("joint_displacements", self.joint_displacements, JointDisplacementMeasurements,
                 "a JointDisplacementMeasurements", optional=True)
        instance("distances", self.distances, DistanceMeasurements, "a DistanceMeasurements", optional=True)
        text("source", self.source)

    def input_files(self) -> tuple[Path, ...]:
        """The files it was read from (:attr:`source`, merged sets joined by ``" + "``), if files
        (:mod:`smarpod_pin.inputs`)."""
        from ..inputs import existing_files

        return existing_files(self.source.split(" + ")) if self.source else ()

    def blocks(self) -> list[Measurements]:
        """The non-empty blocks, in the order poses, joint displacements, distances."""
        return [b for b in (self.poses, self.joint_displacements, self.distances) if b is not None and len(b)]

    def __len__(self) -> int:
        return sum(len(b) for b in self.blocks())

    def merged(self, other: MeasurementSet) -> MeasurementSet:
        """Both sets' rows together (poses must share one orientation convention).

        Raises:
            ArgumentTypeError: ``other`` not a :class:`MeasurementSet`. InvalidInputError: blocks
                of one kind that differ in their convention, frame or estimated quantities.
        """
        measurement_set("other", other)

        def cat(a: Any, b: Any) -> Any:
            if a is None or b is None:
                return a if b is None else b
            kw = {}
            for k in a.__dataclass_fields__:
                x, y = getattr(a, k), getattr(b, k)
                if k == "kind":
                    continue
                if isinstance(x, np.ndarray):
                    kw[k] = np.concatenate([x, y])
                elif isinstance(x, tuple):
                    kw[k] = x + y
                elif x != y:  # convention, frame, estimate_*: one per block
                    raise InvalidInputError(f"cannot merge {a.kind} with {k} {x!r} and {y!r}")
                else:
                    kw[k] = x
            return type(a)(**kw)

        return MeasurementSet(
            cat(self.poses, other.poses),
            cat(self.joint_displacements, other.joint_displacements),
            cat(self.distances, other.distances),
            source=" + ".join(s for s in (self.source, other.source) if s),
        )


def measurement_set(name: str, value: Any, optional: bool = False) -> MeasurementSet:
    """``value`` if it is a :class:`MeasurementSet` (or ``None`` with ``optional``).

    Raises:
        ArgumentTypeError: anything else; a file path is refused with the function that reads one
            (:func:`load_measurements`): one input type, read with explicit leg names.
    """
    if isinstance(value, (str, bytes, os.PathLike)):
        raise ArgumentTypeError(name, value, "a MeasurementSet, not a file path (read a measurement file "
                                "with smarpod_pin.calibration.load_measurements(path))")
    return instance(name, value, MeasurementSet, "a MeasurementSet", optional)


# -- file --------------------------------------------------------------------------------------
class _Reader:
    """Strict reading of the parsed JSON with field paths in every error."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, reason: str, value: Any = None) -> MeasurementFileError:
        return MeasurementFileError(self.path, where, reason, value)

    def table(self, obj: Any, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> dict:
        if not isinstance(obj, dict):
            raise self.fail(where, f"must be an object {{...}}, got {_show(obj)}", obj)
        unknown = [k for k in obj if k not in required and k not in optional]
        if unknown:
            names = [*required, *optional]
            hint = did_you_mean(unknown[0], names)
            raise self.fail(f"{where}.{unknown[0]}" if where else unknown[0],
                            f"unknown field {unknown[0]!r}{hint}; valid fields: {', '.join(names)}",
                            unknown[0])
        for k in required:
            if k not in obj:
                raise self.fail(f"{where}.{k}" if where else k, "missing field")
        return obj

    def number(self, obj: dict, key: str, where: str, positive: bool = False, factor: Decimal = du.ONE
               ) -> float:
        """Field ``key`` in SI: the number as written times ``factor``, converted exactly
        (:func:`smarpod_pin.decimal_units.to_si`)."""
        v = obj[key]
        w = f"{where}.{key}"
        if not _finite_number(v):
            raise self.fail(w, f"must be a finite number, got {_show(v)}", v)
        if positive and not v > 0:
            raise self.fail(w, f"must be positive, got {_show(v)}", v)
        return _si(v, factor, w, self)

    def numbers(self, obj: dict, key: str, where: str, n: int,
                factor: Decimal | Sequence[Decimal] = du.ONE) -> list[float]:
        """Field ``key``, a list of ``n`` numbers, in SI (``factor`` one for all, or one each)."""
        v = obj[key]
        w = f"{where}.{key}"
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(w, f"must be a list of {n} numbers, got {_show(v)}", v)
        for k, x in enumerate(v):
            if not _finite_number(x):
                raise self.fail(f"{w}[{k}]", f"must be a finite number, got {_show(x)}", x)
        return [_si(x, f, f"{w}[{k}]", self) for k, (x, f) in enumerate(zip(v, _each(factor, n)))]

    def boolean(self, obj: dict, key: str, where: str) -> bool:
        v = obj[key]
        if not isinstance(v, bool):
            raise self.fail(f"{where}.{key}", f"must be true or false, got {_show(v)}", v)
        return v

    def string(self, obj: dict, key: str, where: str, choices: Sequence[str] | None = None) -> str:
        v = obj[key]
        w = f"{where}.{key}"
        if not isinstance(v, str) or not v:
            raise self.fail(w, f"must be a non-empty string, got {_show(v)}", v)
        if choices is not None and v not in choices:
            hint = did_you_mean(v, choices)
            raise self.fail(w, f"must be one of {', '.join(choices)}, got {_show(v)}{hint}", v)
        return v

    def rows(self, block: dict, where: str) -> list:
        rows = block["rows"]
        if not isinstance(rows, list):
            raise self.fail(f"{where}.rows", f"must be a list of rows, got {_show(rows)}", rows)
        return rows


def _finite_number(v: Any) -> bool:
    """A JSON number (an int, or a decimal as the reader parses floats), not NaN or infinite (its
    SI value is checked by :func:`_si`: 1e310 mm is 1e307 m)."""
    if isinstance(v, bool) or not isinstance(v, int | float | Decimal):
        return False
    return v.is_finite() if isinstance(v, Decimal) else isinstance(v, int) or math.isfinite(v)


def _si(v: int | float | Decimal, factor: Decimal, where: str, rd: _Reader) -> float:
    """``v`` (a unit) times ``factor`` (SI per unit), exact (one rounding); finite or refused."""
    x = du.to_si(du.as_decimal(v), factor)
    if not math.isfinite(x):
        raise rd.fail(where, f"must be a finite number, got {_show(v)}", v)
    return x


def _show(v: Any) -> str:
    if isinstance(v, Decimal):
        v = float(v) if abs(v.adjusted()) < 300 else str(v)
    s = json.dumps(v) if not isinstance(v, float) or math.isfinite(v) else repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


_POSE_SIGMAS = ("sigma_translation_um", "sigma_rotation_urad", "sigma_actuator_nm")
_DISP_SIGMAS = ("sigma_um",)
_DIST_SIGMAS = ("sigma_um", "sigma_actuator_nm")
_SIGMA_UNIT = {
    "sigma_translation_um": du.UM, "sigma_rotation_urad": du.URAD, "sigma_actuator_nm": du.NM,
    "sigma_um": du.UM,
}


def _block(rd: _Reader, top: dict, where: str, sigmas: Sequence[str], optional: Sequence[str] = ()) -> dict:
    """A block ``{sigma..., rows}``, its sigmas checked even when every row overrides them."""
    block = rd.table(top[where], where, ("rows", *sigmas), optional)
    for k in sigmas:
        rd.number(block, k, where, positive=True, factor=_SIGMA_UNIT[k])
    return block


def _row_sigmas(rd: _Reader, block: dict, row: dict, keys: Sequence[str], where: str, w: str) -> list[float]:
    out = []
    for k in keys:
        src, at = (row, w) if k in row else (block, where)
        out.append(rd.number(src, k, at, positive=True, factor=_SIGMA_UNIT[k]))
    return out


def _joint(rd: _Reader, row: dict, w: str, leg_names: Sequence[str]) -> tuple[int, int]:
    v = row["joint"]
    valid = [f"{leg}.{j}" for leg in leg_names for j in JOINTS]
    if not isinstance(v, str) or v not in valid:
        hint = did_you_mean(v, valid) if isinstance(v, str) else ""
        raise rd.fail(f"{w}.joint", f"must be one of {', '.join(valid)}, got {_show(v)}{hint}", v)
    leg, joint = v.split(".")
    return list(leg_names).index(leg), JOINTS.index(joint)


def _endpoint(rd: _Reader, obj: Any, w: str) -> tuple[bool, list[float], list[float], str | None]:
    if isinstance(obj, dict) and "base_point_mm" in obj:
        e = rd.table(obj, w, ("base_point_mm",))
        return False, rd.numbers(e, "base_point_mm", w, 3, du.MM), [0.0] * 6, None
    e = rd.table(obj, w, ("platform_point_mm", "q_active_mm"), ("target",))
    return (True, rd.numbers(e, "platform_point_mm", w, 3, du.MM), rd.numbers(e, "q_active_mm", w, 6, du.MM),
            rd.string(e, "target", w) if "target" in e else None)


def load_measurements(path: str | Path, leg_names: Sequence[str] = ("A", "B", "C")) -> MeasurementSet:
    """Read a measurement file (format in this module's docstring).

    Args:
        path: The JSON file.
        leg_names: Leg names the ``joint`` fields may use.

    Checked against the schema: UTF-8 text (else the byte offset of the first bad byte),
    valid JSON without NaN/Infinity or a field given twice in one object, nesting at most
    :data:`MAX_DEPTH` deep (deeper, or too deep to parse, is rejected), the known fields only
    (the nearest valid name is suggested), ``format``, ``schema`` (the integer 1) and
    ``convention``, then every field's type (numbers are not booleans or strings), count,
    finiteness and sign. Numbers are converted to SI exactly: the decimal as written times the
    unit (mm, deg, um...), rounded once to the nearest float (:mod:`smarpod_pin.decimal_units`).

    Raises:
        MeasurementFileError: unreadable file, not UTF-8, JSON syntax error (line and column),
            nesting too deep, wrong format or schema, unknown, repeated or missing field, wrong
            type, count, non-finite or non-positive value (field path and value), no rows at all.
    """
    p = path_arg("path", path)
    leg_names = check_leg_names("leg_names", leg_names)
    rd = _Reader(str(p))
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise rd.fail("", f"cannot read file: {exc.strerror or exc}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise rd.fail(f"byte {exc.start}", utf8_reason(raw, exc, "a JSON")) from exc
    return _from_text(rd, text, leg_names)


def _from_text(rd: _Reader, text: str, leg_names: Sequence[str]) -> MeasurementSet:
    """The measurements of the JSON ``text`` of file ``rd.path`` (:func:`load_measurements`)."""
    try:
        data = json.loads(text, parse_float=Decimal, parse_constant=lambda c: _reject_constant(rd, c),
                          object_pairs_hook=lambda pairs: _unique_fields(rd, pairs))
    except json.JSONDecodeError as exc:
        raise rd.fail(f"line {exc.lineno}, column {exc.colno}", f"not valid JSON: {exc.msg}") from exc
    except RecursionError as exc:
        raise rd.fail("", f"objects or arrays nested too deep to parse; expected at most {MAX_DEPTH} levels "
                      "(file > distances > rows > row > a > q_active_mm)") from exc
    deep = nesting_too_deep(data, MAX_DEPTH)
    if deep is not None:
        raise rd.fail(deep, f"objects or arrays nested deeper than the format's {MAX_DEPTH} levels "
                      "(file > distances > rows > row > a > q_active_mm)")
    top = rd.table(data, "", ("format", "schema", "convention"),
                   ("poses", "joint_displacements", "distances"))
    if top["format"] != FORMAT:
        raise rd.fail("format", f"must be {FORMAT!r}, got {_show(top['format'])}", top["format"])
    if type(top["schema"]) is not int or top["schema"] != SCHEMA:
        raise rd.fail("schema", f"must be {SCHEMA} (an integer), got {_show(top['schema'])}", top["schema"])
    conv = top["convention"]
    if not isinstance(conv, str) or conv not in CONVENTIONS:
        hint = did_you_mean(conv, CONVENTIONS) if isinstance(conv, str) else ""
        raise rd.fail("convention", f"must be one of {', '.join(CONVENTIONS)}, got {_show(conv)}{hint}", conv)

    poses = disp = dist = None
    if "poses" in top:
        where = "poses"
        block = _block(rd, top, where, _POSE_SIGMAS, ("frame",))
        frame = rd.string(block, "frame", where, FRAMES) if "frame" in block else "robot"
        qa, ps, sig = [], [], []
        for k, row in enumerate(rd.rows(block, where)):
            w = f"{where}.rows[{k}]"
            row = rd.table(row, w, ("q_active_mm", "pose_mm_deg"), _POSE_SIGMAS)
            qa.append(np.array(rd.numbers(row, "q_active_mm", w, 6, du.MM)))
            ps.append(np.array(rd.numbers(row, "pose_mm_deg", w, 6, _POSE_UNITS)))
            sig.append(_row_sigmas(rd, block, row, _POSE_SIGMAS, where, w))
        if qa:
            s = np.array(sig)
            poses = PoseMeasurements(np.array(qa).reshape(-1, 3, 2), np.array(ps), s[:, 0], s[:, 1],
                                     s[:, 2], conv, frame)
    if "joint_displacements" in top:
        where = "joint_displacements"
        block = _block(rd, top, where, _DISP_SIGMAS, ("estimate_cosine_error",))
        cosine = "estimate_cosine_error" in block and rd.boolean(block, "estimate_cosine_error", where)
        a, b, legs, joints, d, sig, runs = [], [], [], [], [], [], []
        for k, row in enumerate(rd.rows(block, where)):
            w = f"{where}.rows[{k}]"
            row = rd.table(row, w, ("from_pose_mm_deg", "to_pose_mm_deg", "joint", "displacement_mm"),
                           (*_DISP_SIGMAS, "run"))
            a.append(np.array(rd.numbers(row, "from_pose_mm_deg", w, 6, _POSE_UNITS)))
            b.append(np.array(rd.numbers(row, "to_pose_mm_deg", w, 6, _POSE_UNITS)))
            i, j = _joint(rd, row, w, leg_names)
            legs.append(i)
            joints.append(j)
            d.append(rd.number(row, "displacement_mm", w, factor=du.MM))
            sig.append(_row_sigmas(rd, block, row, _DISP_SIGMAS, where, w)[0])
            runs.append(rd.string(row, "run", w) if "run" in row else row["joint"])
        if a:
            disp = JointDisplacementMeasurements(np.array(a), np.array(b), np.array(legs), np.array(joints),
                                                 np.array(d), np.array(sig), conv, tuple(runs), cosine)
    if "distances" in top:
        where = "distances"
        block = _block(rd, top, where, _DIST_SIGMAS, ("estimate_targets",))
        targets = "estimate_targets" in block and rd.boolean(block, "estimate_targets", where)
        cols: dict[str, list] = {k: [] for k in ("pa", "qa", "pb", "qb", "onp", "d", "s", "sa", "la", "lb")}
        for k, row in enumerate(rd.rows(block, where)):
            w = f"{where}.rows[{k}]"
            row = rd.table(row, w, ("a", "b", "distance_mm"), _DIST_SIGMAS)
            on_a, pa, qa_, la = _endpoint(rd, row["a"], f"{w}.a")
            on_b, pb, qb, lb = _endpoint(rd, row["b"], f"{w}.b")
            if not on_a and not on_b:
                raise rd.fail(w, "both ends are base points: the distance depends on no parameter")
            if not on_a:  # keep the platform target first
                on_a, pa, qa_, la, on_b, pb, qb, lb = on_b, pb, qb, lb, on_a, pa, qa_, la
            dval = rd.number(row, "distance_mm", w, positive=True, factor=du.MM)
            s = _row_sigmas(rd, block, row, _DIST_SIGMAS, where, w)
            la = target_label(pa) if la is None else la
            lb = "" if not on_b else target_label(pb) if lb is None else lb
            for key, val in zip(cols, (pa, qa_, pb, qb, on_b, dval, s[0], s[1], la, lb)):
                cols[key].append(val)
        if cols["d"]:
            try:
                dist = DistanceMeasurements(
                    np.array(cols["pa"]), np.array(cols["qa"]).reshape(-1, 3, 2), np.array(cols["pb"]),
                    np.array(cols["qb"]).reshape(-1, 3, 2), np.array(cols["onp"], dtype=bool),
                    np.array(cols["d"]), np.array(cols["s"]), np.array(cols["sa"]), tuple(cols["la"]),
                    tuple(cols["lb"]), targets,
                )
            except InvalidInputError as exc:  # a label at two points
                raise rd.fail(where, str(exc)) from exc
    out = MeasurementSet(poses, disp, dist, source=rd.path)
    if not len(out):
        raise rd.fail("", "no measurement rows (poses, joint_displacements or distances)")
    return out


def _reject_constant(rd: _Reader, c: str) -> float:
    raise rd.fail("", f"not valid JSON: {c} is not a number")


def _unique_fields(rd: _Reader, pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object, rejected when a field is given twice (JSON would keep only the last)."""
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise rd.fail(k, f"field {k!r} given twice in one object; expected it once", v)
        out[k] = v
    return out


def _f(x: float, factor: Decimal) -> Decimal:
    """SI ``x`` as the shortest decimal in the unit of ``factor`` that reads back to it exactly."""
    return du.exact(float(x), factor)


def _typical(values: NDArray) -> float:
    """A block's default sigma: the (lower) median of its rows', one of them (every row overrides it;
    an average of two could overflow or underflow to what the reader refuses)."""
    v = np.sort(np.asarray(values, dtype=float))
    return float(v[(len(v) - 1) // 2])


def _fs(values: NDArray, factor: Decimal | Sequence[Decimal]) -> list[Decimal]:
    """:func:`_f` of each of ``values`` (one factor for all, or one each)."""
    v = np.asarray(values, dtype=float).ravel().tolist()
    return [_f(x, f) for x, f in zip(v, _each(factor, len(v)))]


def _each(factor: Decimal | Sequence[Decimal], n: int) -> list[Decimal]:
    """The factors of ``n`` values: ``factor`` for all, or one each."""
    return [factor] * n if isinstance(factor, Decimal) else list(factor)


def _dumps(obj: Any, level: int = 0) -> str:
    """JSON text as ``json.dumps(obj, indent=1)`` writes it, decimals written as they are."""
    if isinstance(obj, Decimal):
        return literal_decimal(obj)
    pad, end = " " * (level + 1), " " * level
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{pad}{json.dumps(k)}: {_dumps(v, level + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(obj, list | tuple):
        if not obj:
            return "[]"
        return "[\n" + ",\n".join(pad + _dumps(v, level + 1) for v in obj) + "\n" + end + "]"
    return json.dumps(obj)


def to_json(mset: MeasurementSet, leg_names: Sequence[str] = ("A", "B", "C")) -> str:
    """The measurements as JSON text in the file format (per-row sigmas, mm, deg, um, urad, nm).

    Each SI value is written as the shortest decimal (in the field's unit) that the reader,
    converting in decimal arithmetic (:mod:`smarpod_pin.decimal_units`), reads back to it
    exactly: :func:`load_measurements` of the file gives these measurements bit for bit. The
    text is read back by the file reader before it is returned: what it would refuse (a value
    the file format does not take, e.g. a distance of 0) is refused here.

    Raises:
        ArgumentTypeError: ``mset`` not a :class:`MeasurementSet`, ``leg_names`` not three distinct names.
        InvalidInputError: the measurements hold what a measurement file may not (naming the
            field and why), or two orientation conventions.
    """
    mset = measurement_set("mset", mset)
    leg_names = check_leg_names("leg_names", leg_names)
    conventions = {b.convention for b in (mset.poses, mset.joint_displacements) if b is not None}
    if len(conventions) > 1:
        raise InvalidInputError(f"one file holds one orientation convention, got {sorted(conventions)}")
    out: dict[str, Any] = {"format": FORMAT, "schema": SCHEMA, "convention": conventions.pop() if conventions
                           else "thesis"}
    if mset.poses is not None:
        m = mset.poses
        out["poses"] = {
            **({"frame": m.frame} if m.frame != "robot" else {}),
            "sigma_translation_um": _f(_typical(m.sigma_translation), du.UM),
            "sigma_rotation_urad": _f(_typical(m.sigma_rotation), du.URAD),
            "sigma_actuator_nm": _f(_typical(m.sigma_actuator), du.NM),
            "rows": [
                {"q_active_mm": _fs(m.q_active[n], du.MM),
                 "pose_mm_deg": _fs(m.poses[n], _POSE_UNITS),
                 "sigma_translation_um": _f(m.sigma_translation[n], du.UM),
                 "sigma_rotation_urad": _f(m.sigma_rotation[n], du.URAD),
                 "sigma_actuator_nm": _f(m.sigma_actuator[n], du.NM)}
                for n in range(len(m))
            ],
        }
    if mset.joint_displacements is not None:
        m = mset.joint_displacements
        joints = [f"{leg_names[m.leg[n]]}.{JOINTS[m.joint[n]]}" for n in range(len(m))]
        out["joint_displacements"] = {
            "sigma_um": _f(_typical(m.sigma), du.UM),
            **({"estimate_cosine_error": True} if m.estimate_cosine_error else {}),
            "rows": [
                {"from_pose_mm_deg": _fs(m.pose_from[n], _POSE_UNITS),
                 "to_pose_mm_deg": _fs(m.pose_to[n], _POSE_UNITS),
                 "joint": joints[n],
                 "displacement_mm": _f(m.displacement[n], du.MM),
                 "sigma_um": _f(m.sigma[n], du.UM),
                 **({"run": m.run[n]} if m.run[n] != joints[n] else {})}  # type: ignore[index]
                for n in range(len(m))
            ],
        }
    if mset.distances is not None:
        m = mset.distances

        def label(lab: str, point: NDArray) -> dict:
            return {} if lab == target_label(point) else {"target": lab}

        def end_b(n: int) -> dict:
            if m.b_on_platform[n]:
                return {"platform_point_mm": _fs(m.point_b[n], du.MM),
                        "q_active_mm": _fs(m.q_active_b[n], du.MM),
                        **label(m.target_b[n], m.point_b[n])}  # type: ignore[index]
            return {"base_point_mm": _fs(m.point_b[n], du.MM)}

        out["distances"] = {
            "sigma_um": _f(_typical(m.sigma), du.UM),
            "sigma_actuator_nm": _f(_typical(m.sigma_actuator), du.NM),
            **({"estimate_targets": True} if m.estimate_targets else {}),
            "rows": [
                {"a": {"platform_point_mm": _fs(m.point_a[n], du.MM),
                       "q_active_mm": _fs(m.q_active_a[n], du.MM),
                       **label(m.target_a[n], m.point_a[n])},  # type: ignore[index]
                 "b": end_b(n),
                 "distance_mm": _f(m.distance[n], du.MM),
                 "sigma_um": _f(m.sigma[n], du.UM),
                 "sigma_actuator_nm": _f(m.sigma_actuator[n], du.NM)}
                for n in range(len(m))
            ],
        }
    text = _dumps(out)
    try:  # what is written must load: refuse, before writing, what the reader would refuse
        _from_text(_Reader("<measurements to write>"), text, leg_names)
    except MeasurementFileError as exc:
        raise InvalidInputError(f"these measurements cannot be written as a file that loads: {exc.field}: "
                                f"{exc.reason}") from exc
    return text


def save_measurements(
    path: str | Path, mset: MeasurementSet, leg_names: Sequence[str] = ("A", "B", "C")
) -> Path:
    """Write ``mset`` to ``path`` in the file format (UTF-8); returns the path.

    Written atomically (:func:`smarpod_pin.atomic.write_text`): the file holds either its
    old content or the whole new one, and an existing file keeps its permissions.

    Raises:
        ArgumentTypeError: ``path`` not a path, ``mset`` not a :class:`MeasurementSet`, ``leg_names``
            not three distinct names.
        OutputFileError: ``path`` is a folder, its folder does not exist, the write failed, or it
            is a file the measurements were read from (:mod:`smarpod_pin.inputs`).
        InvalidInputError: as :func:`to_json` (nothing is written).
    """
    from ..inputs import check_output

    mset = measurement_set("mset", mset)
    target = check_output(path_arg("path", path), "path", mset)
    return write_text(target, to_json(mset, leg_names) + "\n")
