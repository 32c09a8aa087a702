r"""Single-axis ranges: how far the platform moves along one pose coordinate from home.

For each coordinate :math:`k` of ``(x, y, z, rx, ry, rz)`` the range is the interval
:math:`[s_{lo}, s_{hi}] \ni 0` of the poses :math:`s\, e_k` (every other coordinate
zero, pivot ``E``; about one axis both orientation conventions agree) that stay
reachable, connected to home. It is found by scanning outward from home in steps
of ``step`` until the first unreachable pose, then bisecting between the last
reachable and the first unreachable one until they are at most ``tol`` apart (the
bound is within ``tol`` of the true one, unless a gap thinner than ``step`` was
stepped over).

Two ranges are given: within travel and tilt limits only, and reachable (with
collisions); beside them the datasheet's single-axis full travel, read as
:math:`\pm` half about home (thesis Table 2.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, option
from ..exceptions import InvalidInputError, UnreachablePoseError
from .reachability import COLLISION_MODES, PoseEvaluator, Reachability

AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
#: Scan steps, bisection tolerances and scan bounds per unit.
STEP = {"m": 1e-5, "rad": 1e-4}
TOL = {"m": 1e-10, "rad": 1e-9}
MAX_EXTENT = {"m": 0.03, "rad": math.pi / 2}
_BLOCK = 256


def _axis_index(axis: int | str) -> int:
    if isinstance(axis, str) and axis in AXES:
        return AXES.index(axis)
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= axis < 6:
        return int(axis)
    raise InvalidInputError(f"axis must be 0..5 or one of {AXES}, got {axis!r}")


def axis_range(
    evaluator: PoseEvaluator,
    axis: int | str,
    collisions: str = "all",
    step: float | None = None,
    tol: float | None = None,
    max_extent: float | None = None,
) -> tuple[float, float, Reachability, Reachability]:
    """Range ``(lo, hi)`` [m or rad] of coordinate ``axis`` from home, and the verdicts just beyond.

    Args:
        evaluator: The robot's pose evaluator.
        axis: ``0..5`` or ``"x"``, ..., ``"rz"``.
        collisions: ``"all"`` (reachable) or ``"none"`` (travel and tilt limits only).
        step: Scan step (default 10 um or 0.1 mrad).
        tol: Bisection tolerance (default 1e-10 m or 1e-9 rad).
        max_extent: Scan bound (default 30 mm or pi/2 rad); the bound is returned if reached.

    Raises:
        UnreachablePoseError: home itself is not reachable.
    """
    k = _axis_index(axis)
    option("collisions", collisions, COLLISION_MODES)
    unit = UNITS[k]
    h = STEP[unit] if step is None else float(step)
    eps = TOL[unit] if tol is None else float(tol)
    top = MAX_EXTENT[unit] if max_extent is None else float(max_extent)
    if not (h > 0 and eps > 0 and top > 0):
        raise InvalidInputError(f"step, tol and max_extent must be positive, got {h}, {eps}, {top} {unit}")

    def judge(s: NDArray) -> NDArray:
        P = np.zeros((len(s), 6))
        P[:, k] = s
        return evaluator.evaluate(P, collisions=collisions).ok

    def one(s: float) -> Reachability:
        P = np.zeros((1, 6))
        P[0, k] = s
        return evaluator.evaluate(P, collisions=collisions).reasons(0)

    home = one(0.0)
    if not home.ok:
        raise UnreachablePoseError("home", home.reasons, f"single-axis range of {AXES[k]}")
    bounds: list[float] = []
    beyond: list[Reachability] = []
    for sign in (-1.0, 1.0):
        last_ok, first_bad = 0.0, None
        start = 1
        while first_bad is None and last_ok * sign < top:
            s = sign * np.minimum(h * np.arange(start, start + _BLOCK), top)
            ok = judge(s)
            bad = np.flatnonzero(~ok)
            if bad.size:
                first_bad = float(s[bad[0]])
                if bad[0] > 0:
                    last_ok = float(s[bad[0] - 1])
            else:
                last_ok = float(s[-1])
            start += _BLOCK
        if first_bad is None:  # reached the scan bound
            bounds.append(last_ok)
            beyond.append(one(last_ok))
            continue
        a, b = last_ok, first_bad
        while abs(b - a) > eps:
            m = 0.5 * (a + b)
            if judge(np.array([m]))[0]:
                a = m
            else:
                b = m
        bounds.append(a)
        beyond.append(one(b))
    return bounds[0], bounds[1], beyond[0], beyond[1]


@dataclass(frozen=True)
class AxisRange:
    """Single-axis range of one pose coordinate, beside the datasheet's.

    Attributes:
        axis: ``"x"``, ..., ``"rz"``.
        unit: ``"m"`` or ``"rad"``.
        datasheet: ``(-half, +half)`` of the datasheet full travel.
        travel: Range within travel and tilt limits ``(lo, hi)``.
        reachable: Range of reachable poses (limits and collisions) ``(lo, hi)``.
        beyond_lower: Verdict just below ``reachable[0]`` (why the range ends there).
        beyond_upper: Verdict just above ``reachable[1]``.
    """

    axis: str
    unit: str
    datasheet: tuple[float, float]
    travel: tuple[float, float]
    reachable: tuple[float, float]
    beyond_lower: Reachability = field(repr=False)
    beyond_upper: Reachability = field(repr=False)

    @property
    def datasheet_within_travel(self) -> bool:
        """The datasheet travel lies within the travel-and-tilt range."""
        return self.travel[0] <= self.datasheet[0] and self.datasheet[1] <= self.travel[1]

    @property
    def datasheet_reachable(self) -> bool:
        """The datasheet travel lies within the reachable range (collisions included)."""
        return self.reachable[0] <= self.datasheet[0] and self.datasheet[1] <= self.reachable[1]


def _fmt(unit: str, v: tuple[float, float]) -> str:
    f = 1e3 if unit == "m" else 180.0 / math.pi
    return f"{v[0] * f:+8.3f} .. {v[1] * f:+8.3f}"


def _why(r: Reachability) -> str:
    if r.ok:
        return "scan bound"
    first = r.reasons[0]
    more = f" (+{len(r.reasons) - 1})" if len(r.reasons) > 1 else ""
    return f"{first}{more}"


@dataclass(frozen=True)
class SingleAxisRanges:
    """The six single-axis ranges beside the datasheet's (:func:`single_axis_ranges`)."""

    rows: tuple[AxisRange, ...]

    def __getitem__(self, axis: int | str) -> AxisRange:
        return self.rows[_axis_index(axis)]

    @property
    def all_within_travel(self) -> bool:
        """Every datasheet travel is within the travel-and-tilt ranges."""
        return all(r.datasheet_within_travel for r in self.rows)

    @property
    def all_reachable(self) -> bool:
        """Every datasheet travel is reachable (collisions included)."""
        return all(r.datasheet_reachable for r in self.rows)

    def table(self) -> str:
        """A text table in [mm] and [deg]."""
        head = (
            f"{'axis':4s} {'unit':4s} {'datasheet (+-half)':20s} {'travel + tilt':20s} "
            f"{'reachable (collisions)':22s} in?  limited by (lower | upper)"
        )
        lines = [head]
        for r in self.rows:
            u = "mm" if r.unit == "m" else "deg"
            inside = ("yes" if r.datasheet_reachable else "NO") + (
                "" if r.datasheet_within_travel else "*"
            )
            lines.append(
                f"{r.axis:4s} {u:4s} {_fmt(r.unit, r.datasheet):20s} {_fmt(r.unit, r.travel):20s} "
                f"{_fmt(r.unit, r.reachable):22s} {inside:4s} {_why(r.beyond_lower)} | {_why(r.beyond_upper)}"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()


def single_axis_ranges(
    evaluator: PoseEvaluator,
    datasheet_full_travel: ArrayLike,
    step: tuple[float, float] | None = None,
    tol: tuple[float, float] | None = None,
) -> SingleAxisRanges:
    """The model's single-axis ranges (travel + tilt, and reachable) beside the datasheet's.

    Args:
        evaluator: The robot's pose evaluator.
        datasheet_full_travel: Full travels (6,) [m, m, m, rad, rad, rad], read as +- half about home.
        step: Scan steps ``(metres, radians)``; default (1e-5 m, 1e-4 rad).
        tol: Bisection tolerances ``(metres, radians)``; default (1e-10 m, 1e-9 rad).
    """
    full = finite_array("datasheet_full_travel", datasheet_full_travel, (6,), "(6,) [m, m, m, rad, rad, rad]")
    rows = []
    for k, (name, unit) in enumerate(zip(AXES, UNITS)):
        i = 0 if unit == "m" else 1
        st = None if step is None else step[i]
        tl = None if tol is None else tol[i]
        t_lo, t_hi, _, _ = axis_range(evaluator, k, "none", st, tl)
        r_lo, r_hi, b_lo, b_hi = axis_range(evaluator, k, "all", st, tl)
        half = 0.5 * float(full[k])
        rows.append(AxisRange(name, unit, (-half, half), (t_lo, t_hi), (r_lo, r_hi), b_lo, b_hi))
    return SingleAxisRanges(tuple(rows))
