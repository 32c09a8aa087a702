r"""Tilt ranges: how far the platform turns about an axis through a pivot, every pose reachable.

An SEM user tilting a sample for a tilt series, or turning it about a eucentric point,
needs the interval of angles :math:`\theta` about a unit axis :math:`a` through a pivot
:math:`c` (a point given in ``B`` at home, as a :class:`~smarpod_pin.pose.Pose`'s pivot) over
which every pose is reachable (limits, collisions, the clearance asked for) and no type II
singularity is met.

The rotation
------------
From a base pose of rigid motion :math:`v \mapsto R_b v + p_b` (default home), the tilted
pose is the base pose followed by the rotation :math:`Q(\theta) = \exp(\theta [a]_\times)`
about :math:`c`:

.. math:: v \mapsto Q (R_b v + p_b - c) + c, \qquad R(\theta) = Q(\theta) R_b, \quad
          p(\theta) = Q(\theta) (p_b - c) + c.

As a pose with the fixed pivot :math:`c` (``pivot_mode="fixed"``: :math:`p = R (t - c) + c`),
its translation is :math:`t = R^\top (p - c) + c = R_b^\top (p_b - c) + c`, the same for
every :math:`\theta`, and its angles are those of :math:`Q(\theta) R_b` in the base pose's
convention (:func:`smarpod_pin.rotations.angles`). So the range is a range of the pose's
angles at a constant translation: what the controller's fixed-pivot mode moves through.

The search
----------
Each side (:math:`\theta > 0`, :math:`\theta < 0`) is a continuous path of rigid motions,
:math:`\theta = s\, \theta_{max}`, checked by the path checker of
:mod:`smarpod_pin.workspace.paths` (conservative advancement: every pose between the
checked ones is certified by the gaps and their rate bounds, a platform point at
distance :math:`\rho` from :math:`c` moving by :math:`\rho\, |\Delta \theta|` exactly), and
its first violation is bracketed until the last safe and the first unsafe angle are at
most ``tolerance`` [rad] apart (default 1e-6 rad) and no body moves more than
:data:`~smarpod_pin.workspace.paths.DEFAULT_TOLERANCE` [m] between them. The bound
reported is the last safe angle: exact to ``tolerance``, found by bisection on the
continuous path, not by sampling a grid; :attr:`TiltRange.limited_by` gives the reasons
at the first unsafe angle of each side. A side that reaches ``max_angle`` unrefused ends
there, with no reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import angle_array, direction, length_array, option, positive
from ..exceptions import ArgumentTypeError, UnreachablePoseError
from ..pose import MAX_ANGLE, Pose, PoseOptions
from ..rotations import angles, check_convention, exp3
from .paths import (
    DEFAULT_TOLERANCE,
    PATH_COLLISION_MODES,
    PathCheck,
    PathChecker,
    PathReason,
    check_margin,
)

#: Default resolution of a tilt range [rad].
TILT_TOLERANCE: float = 1e-6
#: Largest resolution accepted [rad].
MAX_TILT_TOLERANCE: float = 1e-3
#: Default scan bound of each side [rad]: half a turn.
DEFAULT_MAX_ANGLE: float = math.pi


@dataclass(frozen=True, eq=False)
class AxisRotation:
    r"""The path :math:`\theta = s\, \mathrm{angle}` about ``axis`` through ``pivot`` from a base motion.

    Args:
        axis: Unit axis (3,) in ``B``.
        pivot: The pivot :math:`c` (3,) [m] in ``B`` at home.
        angle: Signed angle at :math:`s = 1` [rad].
        R0, p0: The base pose's rigid motion (3, 3), (3,) [m].
        convention: How the poses' angles are reported.
    """

    axis: NDArray
    pivot: NDArray
    angle: float
    R0: NDArray
    p0: NDArray
    convention: str

    @property
    def options(self) -> PoseOptions:
        """Fixed pivot at ``pivot``, the base's convention."""
        return PoseOptions(self.convention, tuple(self.pivot.tolist()), "fixed")

    @property
    def translation(self) -> NDArray:
        """The poses' translation (3,) [m]: :math:`R_b^\\top (p_b - c) + c` (module docstring)."""
        return self.R0.T @ (self.p0 - self.pivot) + self.pivot

    @property
    def omega(self) -> float:
        """:math:`|\\omega| = |\\mathrm{angle}|` per unit s [rad]."""
        return abs(self.angle)

    def rotations(self, s: NDArray) -> NDArray:
        """:math:`Q(s\\, \\mathrm{angle})` (K, 3, 3)."""
        return exp3(np.asarray(s, dtype=float)[:, None] * (self.angle * self.axis))

    def motions(self, s: NDArray) -> tuple[NDArray, NDArray]:
        Q = self.rotations(s)
        return Q @ self.R0, Q @ (self.p0 - self.pivot) + self.pivot

    def poses(self, s: NDArray) -> NDArray:
        R = self.rotations(s) @ self.R0
        t = np.broadcast_to(self.translation, (R.shape[0], 3))
        return np.concatenate([t, angles(R, self.convention)], axis=1)

    def speeds(self, centres: NDArray, radii: NDArray) -> NDArray:
        """Speed bounds :math:`|\\mathrm{angle}| (|R_b v + p_b - c| + r)` [m per unit s]: a point turns
        about :math:`c` at its distance."""
        x = centres @ self.R0.T + self.p0 - self.pivot
        return abs(self.angle) * (np.linalg.norm(x, axis=1) + radii)

    def pose(self, theta: float) -> Pose:
        """The pose at angle ``theta`` [rad] (fixed pivot)."""
        R = exp3(np.array([theta * self.axis]))[0] @ self.R0
        o = self.options
        return Pose(*self.translation.tolist(), *angles(R, self.convention).tolist(), convention=o.convention,
                    pivot=o.pivot, pivot_mode="fixed")


@dataclass(frozen=True, eq=False)
class TiltRange:
    """The range of rotation about one axis through a pivot (:func:`tilt_range`); a plain record.

    Attributes:
        axis: The unit axis (3,) in ``B``.
        pivot: The pivot (3,) [m] in ``B`` at home.
        lower: The lower bound [rad] (at most 0): the last safe angle of the negative side.
        upper: The upper bound [rad] (at least 0).
        limited_by: ``(reasons at the lower end, reasons at the upper end)``: every reason at the
            first unsafe angle beyond each bound (as :meth:`~smarpod_pin.robot.SmarPod.reachable`,
            and :class:`~smarpod_pin.workspace.paths.SingularityCrossing`); empty where the side
            reached ``max_angle``.
        base: The base pose (expressed with the fixed pivot).
        tolerance: The resolution [rad]: the first unsafe angle is within it of the bound.
        max_angle: The scan bound of each side [rad].
        checks: The path checks of the negative and the positive side.
    """

    axis: NDArray
    pivot: NDArray
    lower: float
    upper: float
    limited_by: tuple[tuple[PathReason, ...], tuple[PathReason, ...]]
    base: Pose
    tolerance: float
    max_angle: float
    checks: tuple[PathCheck, PathCheck] = field(repr=False)
    _path: AxisRotation = field(repr=False)

    @property
    def span(self) -> float:
        """``upper - lower`` [rad]."""
        return self.upper - self.lower

    def pose(self, theta: float) -> Pose:
        """The pose turned by ``theta`` [rad] from the base (fixed pivot at :attr:`pivot`)."""
        return self._path.pose(float(theta))

    @property
    def lower_pose(self) -> Pose:
        """The pose at :attr:`lower`."""
        return self.pose(self.lower)

    @property
    def upper_pose(self) -> Pose:
        """The pose at :attr:`upper`."""
        return self.pose(self.upper)

    def __str__(self) -> str:
        d = 180.0 / math.pi

        def why(r: tuple[PathReason, ...]) -> str:
            return "; ".join(str(x) for x in r) if r else "scan bound"

        return (f"tilt about {np.round(self.axis, 6).tolist()} through {np.round(self.pivot, 6).tolist()} m: "
                f"[{self.lower * d:.6f}, {self.upper * d:.6f}] deg; lower end: {why(self.limited_by[0])}; "
                f"upper end: {why(self.limited_by[1])}")


@dataclass(frozen=True, eq=False)
class TiltMap:
    """Tilt ranges about horizontal axes (:func:`tilt_map`): the axis at azimuth ``a`` is
    :math:`(\\cos a, \\sin a, 0)`.

    Attributes:
        azimuths: The azimuths (M,) [rad].
        lower, upper: The ranges' bounds (M,) [rad].
        ranges: The :class:`TiltRange` of each azimuth.
        pivot: The pivot (3,) [m] in ``B`` at home.
    """

    azimuths: NDArray
    lower: NDArray
    upper: NDArray
    ranges: tuple[TiltRange, ...] = field(repr=False)
    pivot: NDArray = field(repr=False)

    def __len__(self) -> int:
        return len(self.ranges)

    @property
    def span(self) -> NDArray:
        """``upper - lower`` (M,) [rad]."""
        return self.upper - self.lower


def _tilt_tolerance(tolerance: Any) -> float:
    return positive("tolerance", tolerance, "rad", hi=MAX_TILT_TOLERANCE)


def tilt_range(
    checker: PathChecker,
    axis: ArrayLike,
    pivot: ArrayLike | None,
    *,
    base: Pose | None = None,
    min_clearance: float = 0.0,
    tolerance: float = TILT_TOLERANCE,
    max_angle: float = DEFAULT_MAX_ANGLE,
    collisions: str = "all",
) -> TiltRange:
    """The range of rotation about ``axis`` through ``pivot`` from ``base`` (module docstring).

    Args:
        checker: The robot's :class:`~smarpod_pin.workspace.paths.PathChecker`.
        axis: Direction (3,) in ``B`` (normalised).
        pivot: The pivot (3,) [m] in ``B`` at home; ``None``: the platform centre ``E`` at home.
        base: The pose turned from (default home, thesis convention); its convention is the
            result's.
        min_clearance: Clearance [m] to the scene required all along.
        tolerance: Resolution of the bounds [rad], in (0, 1e-3].
        max_angle: Scan bound of each side [rad], in (0, 4 pi].
        collisions: ``"all"`` or ``"none"``.

    Raises:
        UnreachablePoseError: the base pose itself is not reachable (with the clearance).
    """
    a = direction("axis", axis)
    E0 = checker.E0
    c = E0.copy() if pivot is None else length_array("pivot", pivot, (3,), "(3,) [m], in B at home")
    if base is None:
        base = Pose()
    elif not isinstance(base, Pose):
        raise ArgumentTypeError("base", base, "a smarpod_pin.Pose or None (home)")
    margin = check_margin(min_clearance)
    tol = _tilt_tolerance(tolerance)
    top = positive("max_angle", max_angle, "rad", hi=MAX_ANGLE)
    option("collisions", collisions, PATH_COLLISION_MODES)
    check_convention(base.convention)
    R0, p0 = base.rigid_motion(E0)
    checks: list[PathCheck] = []
    bounds: list[float] = []
    reasons: list[tuple[PathReason, ...]] = []
    for sign in (-1.0, 1.0):
        path = AxisRotation(a, c, sign * top, R0, p0, base.convention)
        check = checker.check(path, path.pose(0.0), path.pose(sign * top), margin, DEFAULT_TOLERANCE,
                              collisions, resolution=tol / top)
        v = check.first_violation
        if v is not None and v.last_safe is None:
            raise UnreachablePoseError(base, v.reasons, "base pose of a tilt range")
        checks.append(check)
        bounds.append(sign * top * (1.0 if v is None else float(v.last_safe)))
        reasons.append(() if v is None else v.reasons)
    path = AxisRotation(a, c, top, R0, p0, base.convention)
    return TiltRange(
        axis=a, pivot=c, lower=bounds[0], upper=bounds[1], limited_by=(reasons[0], reasons[1]),
        base=path.pose(0.0), tolerance=tol, max_angle=top, checks=(checks[0], checks[1]), _path=path,
    )


def tilt_map(
    checker: PathChecker,
    pivot: ArrayLike | None,
    azimuths: ArrayLike,
    *,
    base: Pose | None = None,
    min_clearance: float = 0.0,
    tolerance: float = TILT_TOLERANCE,
    max_angle: float = DEFAULT_MAX_ANGLE,
    collisions: str = "all",
) -> TiltMap:
    """Tilt ranges (:func:`tilt_range`) about the horizontal axes :math:`(\\cos a, \\sin a, 0)`.

    Args:
        checker: The robot's path checker.
        pivot: The pivot (3,) [m] in ``B`` at home (``None``: ``E`` at home).
        azimuths: The azimuths ``a`` (M,) [rad] of the axes, from ``x`` towards ``y``.
        base, min_clearance, tolerance, max_angle, collisions: as :func:`tilt_range`.
    """
    az = angle_array("azimuths", azimuths, (None,), "(M,) [rad]")
    ranges = tuple(
        tilt_range(checker, (math.cos(x), math.sin(x), 0.0), pivot, base=base, min_clearance=min_clearance,
                   tolerance=tolerance, max_angle=max_angle, collisions=collisions)
        for x in az.tolist()
    )
    c = checker.E0.copy() if pivot is None else length_array("pivot", pivot, (3,), "(3,) [m], in B at home")
    return TiltMap(
        azimuths=az.copy(), lower=np.array([r.lower for r in ranges]),
        upper=np.array([r.upper for r in ranges]), ranges=ranges, pivot=c,
    )
