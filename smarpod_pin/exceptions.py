"""Exceptions of smarpod-pin.

Every error the package raises on purpose derives from :class:`SmarPodError`.
Each subclass keeps the offending values as attributes, so calibration code or
a notebook can react to them without parsing the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


class SmarPodError(Exception):
    """Root of every exception raised by smarpod-pin."""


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
    """

    leg: str
    joint: str
    value: float
    limit: float
    side: str
    unit: str

    def __str__(self) -> str:
        who = f"leg {self.leg} {self.joint}" if self.leg else self.joint
        rel = "below" if self.side == "lower" else "above"
        u = self.unit
        return f"{who} = {self.value:.9g} {u} is {rel} its {self.side} limit {self.limit:.9g} {u}"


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
        super().__init__(f"no real assembly for actuator values {q_active!r} [m]: {reason}")
