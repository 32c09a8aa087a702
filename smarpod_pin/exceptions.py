"""Exceptions of smarpod-pin.

Every error the package raises on purpose derives from :class:`SmarPodError`.
Each subclass keeps the offending values as attributes, so calibration code or
a notebook can react to them without parsing the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


class SmarPodError(Exception):
    """Root of every exception raised by smarpod-pin.

    Every subclass pickles with its message and attributes (an error raised in a worker process,
    a Dask task or a thread pool reaches the caller whole), whatever its constructor takes.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        # Exception's own reduction calls cls(*self.args): the message alone, which the
        # subclasses' constructors (taking the offending values) do not accept
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[SmarPodError], args: tuple[Any, ...], state: dict[str, Any]) -> SmarPodError:
    """An exception of ``cls`` with ``args`` and attributes ``state``, without its constructor."""
    error = cls.__new__(cls)
    Exception.__init__(error, *args)
    error.__dict__.update(state)
    return error


class InvalidInputError(SmarPodError, ValueError):
    """An argument has the wrong value, shape or type."""


class NonFiniteInputError(InvalidInputError):
    """An input holds NaN or infinity.

    Attributes:
        name: Name of the argument.
        value: The offending value (as given).
    """

    def __init__(self, name: str, value: Any) -> None:
        self.name = name
        self.value = value
        super().__init__(f"{name} must be finite, got {value!r}")


class ShapeError(InvalidInputError):
    """An array input has the wrong shape.

    Attributes:
        name: Name of the argument.
        expected: Human-readable expected shape, e.g. ``"(N, 6)"``.
        actual: The shape received.
    """

    def __init__(self, name: str, expected: str, actual: tuple[int, ...]) -> None:
        self.name = name
        self.expected = expected
        self.actual = tuple(actual)
        super().__init__(f"{name} must have shape {expected}, got shape {self.actual}")


class UnknownOptionError(InvalidInputError):
    """A string option is not one of the valid choices.

    Attributes:
        name: Name of the option.
        value: The value received.
        valid: The accepted values.
    """

    def __init__(self, name: str, value: Any, valid: Sequence[str]) -> None:
        self.name = name
        self.value = value
        self.valid = tuple(valid)
        super().__init__(f"unknown {name} {value!r}; valid: {', '.join(map(repr, self.valid))}")


class ArgumentTypeError(InvalidInputError, TypeError):
    """An argument has the wrong type (a bool, complex, string or ``None`` where a real number goes...).

    Attributes:
        name: Name of the argument.
        value: The value received.
        expected: What was expected, with the unit.
    """

    def __init__(self, name: str, value: Any, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        InvalidInputError.__init__(
            self, f"{name} must be {expected}, got {type(value).__name__} {_short(value)}"
        )


class OutOfRangeError(InvalidInputError):
    """A number is outside the range its argument accepts.

    Attributes:
        name: Name of the argument.
        value: The value received.
        valid: The accepted range, e.g. ``"(0, 1e-6] m"``.
    """

    def __init__(self, name: str, value: Any, valid: str) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        super().__init__(f"{name} must be in {valid}, got {value!r}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class OutputFileError(SmarPodError, OSError):
    """A file the package was asked to write cannot be written, or would overwrite an input.

    Attributes:
        path: The output path.
        reason: Why (a missing folder, a folder, one of the inputs, a failed write).
    """

    def __init__(self, path: Any, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        SmarPodError.__init__(self, f"cannot write {self.path!r}: {reason}")

    def __str__(self) -> str:
        return f"cannot write {self.path!r}: {self.reason}"


class GeometryFileError(SmarPodError):
    """A geometry (TOML) or URDF file is missing, malformed or inconsistent.

    Attributes:
        path: The file concerned.
        key: The key or element at fault (may be empty).
        reason: What is wrong.
    """

    def __init__(self, path: Any, key: str, reason: str) -> None:
        self.path = str(path)
        self.key = key
        self.reason = reason
        where = f" [{key}]" if key else ""
        super().__init__(f"{self.path}{where}: {reason}")


class GeometryRangeError(GeometryFileError):
    """A value of a geometry file is finite but outside its key's plausible range.

    Every length and angle of the file has one (:mod:`smarpod_pin.geometry`, the key's entry):
    a value beyond it is a typo or a unit mistake, and would give a robot no solver can handle
    (a rotule circumradius of 1e300 mm divides by zero in the DGM).

    Attributes:
        path: The file.
        key: The key, e.g. ``"assembly.rotule_circumradius"`` (``"...[i]"`` for one element).
        value: The value as written, in ``unit``.
        low, high: The plausible range, in ``unit``.
        unit: The unit the value was written in.
        reason: The message.
    """

    def __init__(self, path: Any, key: str, value: float, low: float, high: float, unit: str) -> None:
        self.value = float(value)
        self.low = float(low)
        self.high = float(high)
        self.unit = unit
        u = f" {unit}" if unit else ""
        super().__init__(
            path, key, f"value {self.value!r}{u} is outside its plausible range "
            f"[{self.low:.6g}, {self.high:.6g}]{u}"
        )


def basis_note(basis: Sequence[tuple[str, str]]) -> str:
    """``" (assumed: a, b; measured: c)"`` for ``(dimension, status)`` pairs; ``""`` when every one is a
    datasheet value (or there is none)."""
    groups: dict[str, list[str]] = {}
    for key, status in basis:
        if status != "datasheet" and key not in groups.setdefault(status, []):
            groups[status].append(key)
    text = "; ".join(f"{s}: {', '.join(keys)}" for s, keys in groups.items() if keys)
    return f" ({text})" if text else ""


@dataclass(frozen=True)
class LimitViolation:
    """One violated limit.

    Attributes:
        leg: Leg name (``"A"``, ``"B"``, ``"C"``), or ``""`` for a platform limit.
        joint: Joint (``"radial"``, ``"tangential"``, ``"passive"``, ``"rotule_tilt"``...).
        value: The value that violates the limit, in ``unit``.
        limit: The limit it crosses, in ``unit``.
        side: ``"lower"`` or ``"upper"``.
        unit: Unit of ``value`` and ``limit`` (``"m"`` or ``"rad"``).
        basis: The named dimensions the limit is, with their status (``(("passive_travel",
            "assumed"),)``; :mod:`smarpod_pin.dimensions`); empty for the actuators' travels (the
            URDF's, from the datasheet).
    """

    leg: str
    joint: str
    value: float
    limit: float
    side: str
    unit: str
    basis: tuple[tuple[str, str], ...] = ()

    def __str__(self) -> str:
        who = f"leg {self.leg} {self.joint}" if self.leg else self.joint
        rel = "below" if self.side == "lower" else "above"
        u = self.unit
        return (f"{who} = {self.value:.9g} {u} is {rel} its {self.side} limit {self.limit:.9g} {u}"
                f"{basis_note(self.basis)}")


class LimitError(SmarPodError):
    """Joint values or a pose violate the robot's limits.

    Attributes:
        violations: Every violated limit.
    """

    def __init__(self, violations: Sequence[LimitViolation], context: str = "") -> None:
        self.violations = tuple(violations)
        head = f"{context}: " if context else ""
        body = "; ".join(str(v) for v in self.violations)
        super().__init__(f"{head}{len(self.violations)} limit(s) violated: {body}")


class ConvergenceError(SmarPodError):
    """An iterative solver stopped before reaching its tolerance.

    Attributes:
        solver: Name of the solver.
        residual: Final residual norm [m].
        tolerance: The tolerance it had to reach [m].
        iterations: Iterations done.
    """

    def __init__(self, solver: str, residual: float, tolerance: float, iterations: int) -> None:
        self.solver = solver
        self.residual = float(residual)
        self.tolerance = float(tolerance)
        self.iterations = int(iterations)
        super().__init__(
            f"{solver} did not converge: residual {self.residual:.3e} m > tolerance "
            f"{self.tolerance:.1e} m after {self.iterations} iterations"
        )


class NoAssemblyError(SmarPodError):
    """The actuator values admit no real assembly of the platform.

    Attributes:
        q_active: The actuator values (3, 2) [m].
        reason: Why no assembly exists.
    """

    def __init__(self, q_active: Any, reason: str) -> None:
        self.q_active = q_active
        self.reason = reason
        try:
            values = "[" + ", ".join(f"{float(v):.6g}" for v in np.ravel(q_active)) + "]"
        except (TypeError, ValueError):
            values = repr(q_active)
        super().__init__(f"no real assembly for actuator values {values} [m] (A radial, A tangential, ...): "
                         f"{reason}")


# -- direct geometric model ------------------------------------------------------
class ActuatorLimitError(LimitError):
    """Actuator values given to the DGM are out of travel.

    Attributes:
        violations: Every actuator out of travel (value, limit, side, unit ``"m"``).
        q_active: The actuator values (3, 2) [m].
        sample: Index of the offending sample in a batch (``None`` for a single call).
    """

    def __init__(
        self, violations: Sequence[LimitViolation], q_active: Any, sample: int | None = None
    ) -> None:
        self.q_active = q_active
        self.sample = sample
        where = "" if sample is None else f" (sample {sample})"
        super().__init__(violations, f"DGM actuator values{where}")


class NoFeasibleAssemblyError(NoAssemblyError):
    """Real assembly modes exist, but none is inside the limits.

    Attributes:
        q_active: The actuator values (3, 2) [m].
        reason: The violated limits of each mode.
        modes: The real modes found (``DGMResult``), none feasible.
    """

    def __init__(self, q_active: Any, modes: Sequence[Any]) -> None:
        self.modes = tuple(modes)
        parts = [
            f"mode {m.mode}: " + ", ".join(str(v) for v in m.violations) for m in self.modes
        ]
        head = f"{len(self.modes)} real mode(s), none inside the limits"
        super().__init__(q_active, f"{head} ({'; '.join(parts)})")


# -- previews ------------------------------------------------------------------
class ClosureError(InvalidInputError):
    """Joint values that do not close the three loops (no platform placement fits them).

    Attributes:
        q: The joint values (3, 3) [m].
        residual: Largest distance from a rotule to the best-fitting platform's rotule point [m].
        tolerance: The largest residual accepted [m].
    """

    def __init__(self, q: Any, residual: float, tolerance: float) -> None:
        self.q = q
        self.residual = float(residual)
        self.tolerance = float(tolerance)
        super().__init__(
            f"joint values {q!r} [m] do not close the loops: rotule residual {self.residual:.3e} m "
            f"> tolerance {self.tolerance:.1e} m"
        )


class PreviewError(SmarPodError):
    """The meshcat server behind the previews could not be started or did not answer."""


class SingularPoseError(SmarPodError):
    """A velocity map is asked for at a (numerically) singular pose.

    Attributes:
        matrix: Which matrix is singular (and which singularity type that means).
        rcond: Its reciprocal condition number (1-norm, length-scaled) [-].
        limit: The smallest accepted reciprocal condition number [-].
        index: Index of the first singular pose in a batch (0 for a single pose).
    """

    def __init__(self, matrix: str, rcond: float, limit: float, index: int = 0) -> None:
        self.matrix = matrix
        self.rcond = float(rcond)
        self.limit = float(limit)
        self.index = int(index)
        super().__init__(
            f"{matrix} is singular at pose {self.index}: reciprocal condition number "
            f"{self.rcond:.3e} (dimensionless) < limit {self.limit:.1e}"
        )


class EmptyWorkspaceError(SmarPodError):
    """A workspace query needs a non-empty set, and this one is empty.

    Attributes:
        angles: Orientation ``(rx, ry, rz)`` [rad] of the workspace, or ``None``.
        reason: What is empty.
    """

    def __init__(self, angles: Any, reason: str) -> None:
        self.angles = None if angles is None else tuple(float(a) for a in angles)
        self.reason = reason
        at = "" if self.angles is None else f" at (rx, ry, rz) = {self.angles} rad"
        super().__init__(f"empty workspace{at}: {reason}")


class UnreachablePoseError(SmarPodError):
    """A pose that must be reachable is not.

    Attributes:
        pose: The pose (as given).
        reasons: Every violated limit and colliding pair.
    """

    def __init__(self, pose: Any, reasons: Sequence[Any], context: str = "") -> None:
        self.pose = pose
        self.reasons = tuple(reasons)
        head = f"{context}: " if context else ""
        body = "; ".join(str(r) for r in self.reasons)
        super().__init__(f"{head}pose {pose} is not reachable: {body}")


# -- calibration ---------------------------------------------------------------
class MeasurementFileError(SmarPodError):
    """A calibration measurement file is missing, malformed or inconsistent.

    Attributes:
        path: The file concerned.
        field: Where in the file (e.g. ``"poses.rows[3].q_active_mm[2]"`` or ``"line 12, column 5"``).
        value: The offending value (``None`` when there is none).
        reason: What is wrong.
    """

    def __init__(self, path: Any, field: str, reason: str, value: Any = None) -> None:
        self.path = str(path)
        self.field = field
        self.reason = reason
        self.value = value
        where = f": {field}" if field else ""
        super().__init__(f"{self.path}{where}: {reason}")


class CalibrationError(SmarPodError):
    """Calibration cannot proceed: no or too few measurements, nothing identifiable, a bad parameter name.

    Attributes:
        reason: What is wrong.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class CalibrationWarning(UserWarning):
    """A calibration finished, but something in its result needs a look (e.g. the variance factor)."""


class IdentificationConvergenceError(ConvergenceError):
    """The calibration's least squares stopped before its tolerance.

    Attributes (as :class:`ConvergenceError`): ``residual`` is the last Gauss-Newton step's
    Mahalanobis length and ``tolerance`` the one required, both in standard deviations [-].
    """

    def __init__(self, solver: str, residual: float, tolerance: float, iterations: int) -> None:
        self.solver = solver
        self.residual = float(residual)
        self.tolerance = float(tolerance)
        self.iterations = int(iterations)
        SmarPodError.__init__(self, f"{solver} did not converge: {self._what()}")

    def _what(self) -> str:
        return (f"Gauss-Newton step {self.residual:.3e} standard deviations > tolerance {self.tolerance:.1e} "
                f"after {self.iterations} iterations")


class ResidualScaleConvergenceError(IdentificationConvergenceError):
    """A robust calibration's residual scale still moved after the most refreshes
    (:func:`smarpod_pin.calibration.robust.robust_fit`).

    Attributes (as :class:`IdentificationConvergenceError`): ``residual`` is the last relative change
    of a block's scale and ``tolerance`` the one required [-]; ``iterations`` the refreshes done.
    """

    def _what(self) -> str:
        return (f"the residual scale still moved by {self.residual:.3e} (relative) > tolerance "
                f"{self.tolerance:.1e} after {self.iterations} refreshes")


# -- scenes (samples on the platform, obstacles in the chamber) -------------------
class SceneNameError(InvalidInputError):
    """A scene body's name is refused: not a valid name, already taken in the scene, one of the
    robot's geometry names or prefixes, or (on a look-up) no body of the scene.

    Attributes:
        name: The name received.
        reason: Why it is refused.
    """

    def __init__(self, name: Any, reason: str) -> None:
        self.name = name
        self.reason = reason
        super().__init__(f"scene body name {_short(name)}: {reason}")


class PlacementError(InvalidInputError):
    """A placement is not a rigid transformation: its rotation is not orthonormal, or is a reflection.

    Attributes:
        name: Which placement (e.g. ``"placement of body 'stub'"``).
        reason: What is wrong.
        deviation: The measured defect (``max |R^T R - I|``, or ``det R``) [-], ``None`` if none.
        tolerance: The largest defect accepted [-], ``None`` if none.
    """

    def __init__(
        self, name: str, reason: str, deviation: float | None = None, tolerance: float | None = None
    ) -> None:
        self.name = name
        self.reason = reason
        self.deviation = None if deviation is None else float(deviation)
        self.tolerance = None if tolerance is None else float(tolerance)
        super().__init__(f"{name}: {reason}")


class MeshFileError(GeometryFileError):
    """A mesh file (STL, OBJ) is missing, unreadable, empty or not a mesh coal can load.

    Attributes:
        path: The mesh file.
        key: ``""``.
        reason: What is wrong.
    """

    def __init__(self, path: Any, reason: str) -> None:
        super().__init__(path, "", reason)


class SceneFileError(GeometryFileError):
    """A scene (TOML) file is missing, malformed or inconsistent.

    A subclass of :class:`GeometryFileError`: a scene file describes geometry (of the
    chamber and the samples), fails the same way (a path, a key, a reason), and whoever
    already reports geometry file errors reports this one too.

    Attributes:
        path: The scene file.
        key: The key at fault, e.g. ``"body[2].radius_mm"`` (may be empty).
        reason: What is wrong.
        body: Name of the body concerned (``""`` when none, or not yet known).
    """

    def __init__(self, path: Any, key: str, reason: str, body: str = "") -> None:
        super().__init__(path, key, reason)
        self.body = body
        if body:
            where = f" [{key}]" if key else ""
            self.args = (f"{self.path}{where} (body {body!r}): {reason}",)


class ConfigFileError(GeometryFileError):
    """The virtual controller's configuration file (TOML) is missing, malformed or inconsistent.

    A subclass of :class:`GeometryFileError`: the file names robots (geometry files) and
    scenes, fails the same way (a path, a key, a reason), and a bad geometry or scene file it
    names is reported as its own error at the key that names it.

    Attributes:
        path: The configuration file.
        key: The key at fault, e.g. ``'locators."usb:ix:0".time_scale'`` (may be empty; a TOML
            syntax error gives the line in ``reason``).
        reason: What is wrong.
    """


class MismatchedPosesError(InvalidInputError):
    """Two poses of one path are read differently (convention, pivot or pivot mode).

    Attributes:
        name: Which property differs (``"convention"``, ``"pivot"``, ``"pivot_mode"``).
        first: Its value at the path's start (or the earlier pose).
        second: Its value at the end (or the later pose).
        where: Which poses (e.g. ``"start and end"``, ``"poses[2] and poses[3]"``).
    """

    def __init__(self, name: str, first: Any, second: Any, where: str = "start and end") -> None:
        self.name = name
        self.first = first
        self.second = second
        self.where = where
        unit = " [m, in B at home]" if name == "pivot" else ""
        super().__init__(
            f"{where} of a path must share the {name}{unit}: got {first!r} and {second!r} "
            "(the controller interpolates the six coordinates of one convention and pivot)"
        )


class SensorModelError(InvalidInputError):
    """A sensor model that is not a valid one (a non-monotone map, a bad period or length).

    Attributes:
        actuator: Which actuator (``"A.radial"``), ``""`` when none.
        reason: What is wrong.
        value: The offending value (``None`` when there is none).
    """

    def __init__(self, actuator: str, reason: str, value: object = None) -> None:
        self.actuator = actuator
        self.reason = reason
        self.value = value
        super().__init__(f"sensor model{f' of {actuator}' if actuator else ''}: {reason}")


class SensorInversionError(ConvergenceError):
    """Newton's inversion of a sensor model stopped before :data:`smarpod_pin.sensors.INVERSE_TOL`.

    Attributes (as :class:`~smarpod_pin.exceptions.ConvergenceError`): ``residual`` the last
    step [m], ``tolerance`` :data:`smarpod_pin.sensors.INVERSE_TOL` [m]; ``value`` the true
    coordinate [m] inverted.
    """

    def __init__(self, residual: float, tolerance: float, iterations: int, value: float) -> None:
        self.value = float(value)
        super().__init__(f"sensor model inversion at q = {value!r} m", residual, tolerance, iterations)
