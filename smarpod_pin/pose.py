r"""Platform pose: the displacement of the platform from home, as the controller gives it.

A pose is ``(x, y, z, rx, ry, rz)`` [m, rad] with an orientation convention
(:mod:`smarpod_pin.rotations`) and a pivot. With rotation :math:`R`,
translation :math:`t = (x, y, z)` and pivot :math:`c` (a point given in the base
frame ``B`` at home), a platform point :math:`v` (in ``B`` at home) goes to

- relative pivot (fixed to the platform, the default):
  :math:`v \mapsto R (v - c) + c + t`
- fixed pivot (fixed in ``B``): :math:`v \mapsto R (v - c + t) + c`

so both are the rigid motion :math:`v \mapsto R v + p` with
:math:`p = c + t - R c` (relative) or :math:`p = R (t - c) + c` (fixed).
The default pivot (``pivot=None``) is the platform centre ``E`` at home.

The pose converts to and from :class:`pinocchio.SE3` of the platform frame ``P``
in ``B``: rotation :math:`R`, translation :math:`R\,E_0 + p` where :math:`E_0`
is ``E`` at home.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import rotations
from ._validate import CHECK_ROWS, finite_array, length_array, option, real, within
from .bounds import MAX_ANGLE, MAX_LENGTH
from .exceptions import OutOfRangeError
from .units import DEG, MM

PIVOT_MODES: tuple[str, ...] = ("relative", "fixed")
#: Largest pose translation accepted [m]: ten times the robot's size (a larger one is a unit slip);
#: narrower than :data:`~smarpod_pin.bounds.MAX_LENGTH`, the bound of a pivot.
MAX_TRANSLATION: float = 1.0
# MAX_ANGLE (two turns) is smarpod_pin.bounds.MAX_ANGLE, re-exported here for the pose's angles.


@dataclass(frozen=True)
class PoseOptions:
    """How a pose is read or reported: orientation convention and pivot (see :class:`Pose`).

    Every function below the :class:`~smarpod_pin.robot.SmarPod` facade that reads or
    writes poses takes one of these; the facade builds it once per call from its
    ``convention``, ``pivot``, ``pivot_mode`` keyword arguments (:meth:`make`).

    Attributes:
        convention: ``"thesis"`` (R = Rx Ry Rz) or ``"smaract"`` (R = Rz Ry Rx).
        pivot: Centre of rotation [m], a point given in ``B`` at home, each coordinate within
            +-:data:`~smarpod_pin.bounds.MAX_LENGTH`; ``None`` is the platform centre ``E`` of
            the robot at hand.
        pivot_mode: ``"relative"`` (pivot moves with the platform) or ``"fixed"``.
    """

    convention: str = "thesis"
    pivot: tuple[float, float, float] | None = None
    pivot_mode: str = "relative"

    def __post_init__(self) -> None:
        rotations.check_convention(self.convention)
        option("pivot_mode", self.pivot_mode, PIVOT_MODES)
        if self.pivot is not None:
            c = length_array("pivot", self.pivot, (3,), "(3,) [m]")
            object.__setattr__(self, "pivot", (float(c[0]), float(c[1]), float(c[2])))

    @classmethod
    def make(
        cls, convention: str = "thesis", pivot: ArrayLike | None = None, pivot_mode: str = "relative"
    ) -> PoseOptions:
        """Checked options (typed errors for an unknown convention, pivot mode or bad pivot).

        The default arguments return the shared :data:`DEFAULT_POSE_OPTIONS`.
        """
        if pivot is None and isinstance(convention, str) and isinstance(pivot_mode, str) and (
            convention == "thesis" and pivot_mode == "relative"
        ):
            return DEFAULT_POSE_OPTIONS
        return cls(convention, pivot, pivot_mode)  # type: ignore[arg-type]

    def pivot_point(self, e_home: NDArray) -> NDArray:
        """The pivot (3,) [m] in ``B`` at home: :attr:`pivot`, or ``e_home`` when it is ``None``."""
        return np.array(e_home, dtype=float) if self.pivot is None else np.array(self.pivot)


#: The default options: thesis convention, relative pivot at ``E``.
DEFAULT_POSE_OPTIONS = PoseOptions()


def _home(e_home: ArrayLike) -> NDArray:
    return length_array("e_home", e_home, (3,), "(3,) [m]: the robot's home_position")


class _Rotation:
    """``Pose._R``: the rotation matrix (3, 3) of the pose's angles (:func:`~smarpod_pin.rotations.matrix`),
    made on first use and kept: a pose that is only read, printed, compared or pickled never pays
    for it.

    Stored with ``object.__setattr__`` as an ordinary attribute, which then shadows this
    (non-data) descriptor. Not ``functools.cached_property``, whose ``__dict__`` write, nor
    ``__getattr__``, whose hook, would slow every later attribute read of the pose.
    """

    def __get__(self, pose: Pose | None, owner: type | None = None) -> Any:
        if pose is None:
            return self
        R = rotations.matrix(pose.rx, pose.ry, pose.rz, pose.convention)
        object.__setattr__(pose, "_R", R)
        return R


@dataclass(frozen=True)
class Pose:
    """Platform displacement from home.

    Attributes:
        x, y, z: Translation [m], in the base frame ``B``, within +-:data:`MAX_TRANSLATION`.
        rx, ry, rz: Rotation angles [rad] in ``convention``, within +-:data:`MAX_ANGLE`.
        convention: ``"thesis"`` (R = Rx Ry Rz) or ``"smaract"`` (R = Rz Ry Rx).
        pivot: Centre of rotation [m], a point given in ``B`` at home; ``None`` is
            the platform centre ``E``.
        pivot_mode: ``"relative"`` (pivot moves with the platform) or ``"fixed"``
            (pivot fixed in ``B``).

    Example:
        >>> Pose.from_mm_deg(z=-2.0).z
        -0.002
    """

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    rx: float = 0.0
    ry: float = 0.0
    rz: float = 0.0
    convention: str = "thesis"
    pivot: tuple[float, float, float] | None = None
    pivot_mode: str = "relative"

    def __post_init__(self) -> None:
        t, a = MAX_TRANSLATION, MAX_ANGLE
        for name in ("x", "y", "z"):
            object.__setattr__(self, name, real(name, getattr(self, name), "m", lo=-t, hi=t))
        for name in ("rx", "ry", "rz"):
            object.__setattr__(self, name, real(name, getattr(self, name), "rad", lo=-a, hi=a))
        # Convention, pivot mode and pivot: checked (and the pivot normalised) as PoseOptions does.
        object.__setattr__(self, "pivot", PoseOptions(self.convention, self.pivot, self.pivot_mode).pivot)

    _R = _Rotation()

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_mm_deg(
        cls,
        x: float = 0.0,
        y: float = 0.0,
        z: float = 0.0,
        rx: float = 0.0,
        ry: float = 0.0,
        rz: float = 0.0,
        convention: str = "thesis",
        pivot_mm: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> Pose:
        """Pose from the controller's units: translations [mm], angles [deg], pivot [mm]."""
        pivot = None
        if pivot_mm is not None:
            mm = finite_array("pivot_mm", pivot_mm, (3,), "(3,) [mm]")
            pivot = tuple(within("pivot_mm", mm, MAX_LENGTH / MM, "mm") * MM)
        lim = MAX_TRANSLATION / MM
        t = [real(n, v, "mm", lo=-lim, hi=lim) * MM for n, v in (("x", x), ("y", y), ("z", z))]
        a = [real(n, v, "deg") * DEG for n, v in (("rx", rx), ("ry", ry), ("rz", rz))]
        return cls(*t, *a, convention, pivot, pivot_mode)  # type: ignore[arg-type]

    @classmethod
    def from_array(cls, values: ArrayLike, **kwargs: object) -> Pose:
        """Pose from ``(x, y, z, rx, ry, rz)`` [m, rad]; keyword arguments as the constructor."""
        v = finite_array("pose", values, (6,), "(6,) [m, m, m, rad, rad, rad]")
        return cls(*v.tolist(), **kwargs)  # type: ignore[arg-type]

    @classmethod
    def from_se3(
        cls,
        placement: pin.SE3,
        e_home: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> Pose:
        """Pose whose platform frame ``P`` is at ``placement`` in ``B``.

        Args:
            placement: SE3 of ``P`` in ``B`` [m].
            e_home: ``E`` at home in ``B`` [m] of the robot at hand (its
                ``home_position``); :meth:`SmarPod.pose_from_se3` passes it.
            convention, pivot, pivot_mode: as the constructor.
        """
        E0 = _home(e_home)
        R = np.asarray(placement.rotation)
        p = np.asarray(placement.translation) - R @ E0
        c = E0 if pivot is None else length_array("pivot", pivot, (3,), "(3,) [m]")
        option("pivot_mode", pivot_mode, PIVOT_MODES)
        t = p - c + R @ c if pivot_mode == "relative" else R.T @ (p - c) + c
        ang = rotations.angles(R, convention)
        piv = None if pivot is None else tuple(c.tolist())
        return cls(*t.tolist(), *ang.tolist(), convention, piv, pivot_mode)  # type: ignore[arg-type]

    # -- views -------------------------------------------------------------------------
    @property
    def translation(self) -> NDArray:
        """``(x, y, z)`` [m]."""
        return np.array([self.x, self.y, self.z])

    @property
    def angles(self) -> NDArray:
        """``(rx, ry, rz)`` [rad]."""
        return np.array([self.rx, self.ry, self.rz])

    @property
    def rotation(self) -> NDArray:
        """Rotation matrix (3, 3) of the platform, from ``B`` at home to ``B``."""
        return self._R.copy()

    def as_array(self) -> NDArray:
        """``(x, y, z, rx, ry, rz)`` [m, rad]."""
        return np.array([self.x, self.y, self.z, self.rx, self.ry, self.rz])

    def to_mm_deg(self) -> NDArray:
        """``(x, y, z, rx, ry, rz)`` [mm, deg]."""
        return self.as_array() / np.array([MM, MM, MM, DEG, DEG, DEG])

    @property
    def options(self) -> PoseOptions:
        """Convention and pivot of this pose."""
        return PoseOptions(self.convention, self.pivot, self.pivot_mode)

    def rigid_motion(self, e_home: ArrayLike) -> tuple[NDArray, NDArray]:
        """``(R, p)`` such that a platform point ``v`` (in ``B`` at home) goes to ``R v + p`` [m].

        ``e_home`` is ``E`` at home in ``B`` [m] of the robot at hand (its ``home_position``):
        the default pivot, so it is needed whenever ``pivot`` is ``None``.
        """
        return self._motion(_home(e_home))

    def _motion(self, E0: NDArray) -> tuple[NDArray, NDArray]:
        """:meth:`rigid_motion` for a checked ``E0`` (3,) [m] (the hot path of the IGM).

        In plain floats, the operations of :func:`motion_translations` in their order.
        """
        c0, c1, c2 = E0.tolist() if self.pivot is None else self.pivot
        R = self._R
        r = R.ravel().tolist()
        x, y, z = self.x, self.y, self.z
        if self.pivot_mode == "relative":  # p = (c + t) - R c
            p = [
                (c0 + x) - (r[0] * c0 + r[1] * c1 + r[2] * c2),
                (c1 + y) - (r[3] * c0 + r[4] * c1 + r[5] * c2),
                (c2 + z) - (r[6] * c0 + r[7] * c1 + r[8] * c2),
            ]
        else:  # p = R (t - c) + c
            u0, u1, u2 = x - c0, y - c1, z - c2
            p = [
                r[0] * u0 + r[1] * u1 + r[2] * u2 + c0,
                r[3] * u0 + r[4] * u1 + r[5] * u2 + c1,
                r[6] * u0 + r[7] * u1 + r[8] * u2 + c2,
            ]
        return R, np.array(p)

    def to_se3(self, e_home: ArrayLike) -> pin.SE3:
        """SE3 of the platform frame ``P`` in ``B``; ``e_home`` as in :meth:`from_se3`.

        :meth:`SmarPod.pose_to_se3 <smarpod_pin.robot.SmarPod.pose_to_se3>` passes the
        robot's own ``E`` at home: use it on a calibrated robot.
        """
        E0 = _home(e_home)
        R, p = self.rigid_motion(E0)
        return pin.SE3(R.copy(), R @ E0 + p)


def poses_array(poses: ArrayLike, name: str = "poses", rows: int | None = None) -> NDArray:
    """Check a batch of poses ``(N, 6)`` [m, rad] (``rows`` of them, if given) and return it as
    float64 (finite, real)."""
    n = "N" if rows is None else str(rows)
    return finite_array(name, poses, (rows, 6), f"({n}, 6) [x, y, z in m; rx, ry, rz in rad]")


def poses_in_range(poses: ArrayLike, name: str = "poses", rows: int | None = None) -> NDArray:
    """:func:`poses_array` with the ranges of :class:`Pose`: translations within
    +-:data:`MAX_TRANSLATION` [m], angles within +-:data:`~smarpod_pin.bounds.MAX_ANGLE` [rad].

    The :class:`~smarpod_pin.robot.SmarPod` batch methods check their poses with it; the
    functions below the facade are unit-agnostic and only need :func:`poses_array`.
    """
    P = poses_array(poses, name, rows)
    for s in range(0, P.shape[0], CHECK_ROWS):  # a block of rows at a time: small temporaries
        block = P[s : s + CHECK_ROWS]
        for cols, lim, unit in ((slice(0, 3), MAX_TRANSLATION, "m"), (slice(3, 6), MAX_ANGLE, "rad")):
            big = np.abs(block[:, cols]) > lim
            if big.any():
                n, j = np.argwhere(big)[0]
                n, k = int(n) + s, int(j) + cols.start
                raise OutOfRangeError(f"{name}[{n}, {k}]", float(P[n, k]), f"[{-lim:g}, {lim:g}] {unit}")
    return P


def rigid_motions(
    poses: ArrayLike, e_home: ArrayLike, options: PoseOptions = DEFAULT_POSE_OPTIONS
) -> tuple[NDArray, NDArray]:
    """Vectorised :meth:`Pose.rigid_motion` over ``poses`` (N, 6) [m, rad] read in ``options``.

    Returns:
        ``R`` (N, 3, 3) and ``p`` (N, 3) [m] with ``v -> R v + p``.
    """
    P = poses_array(poses)
    E0 = _home(e_home)
    c = options.pivot_point(E0)
    R = rotations.matrices(P[:, 3:], options.convention)
    return R, motion_translations(R, P[:, :3], c, options.pivot_mode)


def motion_translations(R: NDArray, t: NDArray, c: NDArray, pivot_mode: str) -> NDArray:
    r"""Translations ``p`` (N, 3) [m] of the rigid motions of poses with rotations ``R`` (N, 3, 3).

    ``t`` (N, 3) [m]: the poses' translations; ``c`` (3,) [m]: their pivot at home.
    ``"relative"``: :math:`p = (c + t) - R c`; ``"fixed"``: :math:`p = R (t - c) + c`.
    Each entry is summed left to right (:math:`(R c)_j = (R_{j0} c_0 + R_{j1} c_1) +
    R_{j2} c_2`), elementwise over the poses: the operations, in their order, of the
    single pose (:meth:`Pose.rigid_motion`) and of the compiled batch IGM
    (:mod:`smarpod_pin.batch_kernel`), so all three give the same floats.
    """
    n = t.shape[0]
    r = R.reshape(n, 9).T  # (9, N): rows contiguous when R comes from rotations.matrices
    c0, c1, c2 = (float(v) for v in c)
    p = np.empty((n, 3))
    if pivot_mode == "relative":
        for j, cj in enumerate((c0, c1, c2)):
            p[:, j] = (cj + t[:, j]) - (r[3 * j] * c0 + r[3 * j + 1] * c1 + r[3 * j + 2] * c2)
    else:
        u0, u1, u2 = t[:, 0] - c0, t[:, 1] - c1, t[:, 2] - c2
        for j, cj in enumerate((c0, c1, c2)):
            p[:, j] = r[3 * j] * u0 + r[3 * j + 1] * u1 + r[3 * j + 2] * u2 + cj
    return p
