r"""Joint and platform limits, and the checks that name every violated one.

- Joint travel: :math:`q_{lo} \le q \le q_{hi}` per leg and joint [m], read from the
  Pinocchio model (the URDF's ``<limit>``).
- Rotule tilt: the angle between the platform normal :math:`R\,z` and the base
  axis :math:`z`, :math:`\theta = \arccos(R_{zz})`, at most ``rotule_tilt_max``
  [rad] (geometry file). A rotation about ``z`` alone does not tilt the rotules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .assembly import JOINTS, Assembly
from .exceptions import LimitError, LimitViolation


@dataclass(frozen=True)
class Limits:
    """Limits of a SmarPod.

    Attributes:
        lower: Lower joint limits (3, 3) [m], rows legs, columns radial, tangential, passive.
        upper: Upper joint limits (3, 3) [m].
        rotule_tilt_max: Largest rotule tilt [rad].
        leg_names: Row names.
        joint_names: Column names.
    """

    lower: NDArray
    upper: NDArray
    rotule_tilt_max: float
    leg_names: tuple[str, ...]
    joint_names: tuple[str, ...]

    @classmethod
    def from_model(cls, assembly: Assembly, rotule_tilt_max: float) -> Limits:
        """Joint travels read from the Pinocchio model's position limits, and the tilt limit [rad]."""
        lo = assembly.model.lowerPositionLimit
        hi = assembly.model.upperPositionLimit
        lower = np.array([[lo[i] for i in leg.idx_q] for leg in assembly.legs])
        upper = np.array([[hi[i] for i in leg.idx_q] for leg in assembly.legs])
        names = tuple(leg.name for leg in assembly.legs)
        return cls(lower, upper, float(rotule_tilt_max), names, JOINTS)

    @property
    def actuator_lower(self) -> NDArray:
        """Lower limits of the six actuators (3, 2) [m]."""
        return self.lower[:, :2].copy()

    @property
    def actuator_upper(self) -> NDArray:
        """Upper limits of the six actuators (3, 2) [m]."""
        return self.upper[:, :2].copy()

    def joint_violations(self, q: NDArray, columns: tuple[int, ...] = (0, 1, 2)) -> list[LimitViolation]:
        """Every joint of ``q`` (3, len(columns)) [m] outside its travel."""
        out: list[LimitViolation] = []
        for leg in range(3):
            for k, col in enumerate(columns):
                v = float(q[leg, k])
                lo, hi = float(self.lower[leg, col]), float(self.upper[leg, col])
                who = (self.leg_names[leg], self.joint_names[col])
                if v < lo:
                    out.append(LimitViolation(*who, v, lo, "lower", "m"))
                elif v > hi:
                    out.append(LimitViolation(*who, v, hi, "upper", "m"))
        return out

    def tilt_violations(self, rotation: NDArray) -> list[LimitViolation]:
        """The rotule tilt of platform rotation ``rotation`` (3, 3), if above its limit."""
        tilt = rotule_tilt(rotation)
        if tilt > self.rotule_tilt_max:
            return [LimitViolation("", "rotule_tilt", tilt, self.rotule_tilt_max, "upper", "rad")]
        return []

    def check(
        self, q: NDArray, rotation: NDArray | None = None, strict: bool = False, context: str = ""
    ) -> list[LimitViolation]:
        """Every violated limit for joints ``q`` (3, 3) [m] and optional platform ``rotation``.

        Raises:
            LimitError: if ``strict`` and any limit is violated.
        """
        out = self.joint_violations(q)
        if rotation is not None:
            out += self.tilt_violations(rotation)
        if strict and out:
            raise LimitError(out, context)
        return out

    def within(self, q: NDArray, tol: float = 0.0) -> NDArray:
        """Vectorised: ``True`` where every joint of ``q`` (..., 3, 3) [m] is within travel (+ ``tol``)."""
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=(-2, -1))


def rotule_tilt(rotation: NDArray) -> float | NDArray:
    """Tilt angle [rad] of the platform normal from ``z``: ``arccos(R[2, 2])``; accepts (..., 3, 3)."""
    r = np.asarray(rotation)
    if r.ndim == 2:
        return math.acos(max(-1.0, min(1.0, float(r[2, 2]))))
    return np.arccos(np.clip(r[..., 2, 2], -1.0, 1.0))
