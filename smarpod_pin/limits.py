r"""Joint and platform limits, and the checks that name every violated one.

- Joint travel: :math:`q_{lo} \le q \le q_{hi}` per leg and joint [m], read from the
  Pinocchio model (the URDF's ``<limit>``).
- Rotule tilt: the angle between the platform normal :math:`R\,z` and the base
  axis :math:`z`, :math:`\theta = \arccos(R_{zz})`, at most ``rotule_tilt_max``
  [rad] (geometry file): where each socket's rim meets its ball's neck (the socket is
  derived from it, :func:`smarpod_pin.dimensions.socket`). A rotation about ``z`` alone
  does not tilt the rotules.

Tolerance at the boundary
-------------------------
Every limit check of the package (:class:`Limits`, the batch reachability of
:mod:`smarpod_pin.workspace.reachability`, the workspace polytope, the DGM's input
check and feasibility, compiled kernel included) accepts a value beyond its limit by
at most one shared tolerance:

.. math:: q_{lo} - \varepsilon_q \le q \le q_{hi} + \varepsilon_q, \qquad
          \theta \le \theta_{max} + \varepsilon_\theta,

with :math:`\varepsilon_q` = :data:`LIMIT_TOL` [m] and :math:`\varepsilon_\theta` =
:data:`TILT_TOL` [rad]. The same joint values reach the checks along different float
paths (the single-pose and batched IGM, the DGM's Newton solution, the polytope's
half-spaces), which differ by a few roundings, about :math:`10^{-17}` to
:math:`10^{-16}` m for joint values of a few mm (one ulp of 5 mm is
:math:`8.7 \cdot 10^{-19}` m); without a tolerance a pose on the boundary could be
within for one check and out for the next, and a pose :meth:`Limits.check` accepts
could make the DGM find no feasible mode. :math:`10^{-12}` is four orders of magnitude
above those roundings (and three above the DGM's Newton tolerance, :math:`10^{-15}` m),
and far below any physical resolution (the actuator sensors resolve 1 nm, the platform
1 urad in rotation: geometry file), so no physically distinct pose is accepted. A
violation (:class:`~smarpod_pin.exceptions.LimitViolation`) reports the true value and
the true limit, never the widened bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .assembly import JOINTS, Assembly
from .exceptions import LimitError, LimitViolation

#: Tolerance of every joint-travel check [m]: a joint value at most this far beyond its
#: travel is within (see the module docstring: well above the ~1e-16 m rounding of the
#: IGM and DGM paths, far below the 1 nm sensor resolution).
LIMIT_TOL: float = 1e-12
#: Tolerance of every rotule-tilt check [rad]: a tilt at most this far above
#: ``rotule_tilt_max`` is within.
TILT_TOL: float = 1e-12


@dataclass(frozen=True)
class Limits:
    """Limits of a SmarPod.

    Attributes:
        lower: Lower joint limits (3, 3) [m], rows legs, columns radial, tangential, passive.
        upper: Upper joint limits (3, 3) [m].
        rotule_tilt_max: Largest rotule tilt [rad].
        leg_names: Row names.
        joint_names: Column names.
        passive_basis: The named dimensions the passive travel is, with their status
            (:attr:`Assembly.basis <smarpod_pin.assembly.Assembly.basis>`); the violations carry it.
        tilt_basis: The same for the tilt limit.
    """

    lower: NDArray
    upper: NDArray
    rotule_tilt_max: float
    leg_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    passive_basis: tuple[tuple[str, str], ...] = ()
    tilt_basis: tuple[tuple[str, str], ...] = ()

    @classmethod
    def from_model(cls, assembly: Assembly, rotule_tilt_max: float) -> Limits:
        """Joint travels read from the Pinocchio model's position limits, and the tilt limit [rad];
        what the passive travel and the tilt rest on from :attr:`Assembly.basis`."""
        lo = assembly.model.lowerPositionLimit
        hi = assembly.model.upperPositionLimit
        lower = np.array([[lo[i] for i in leg.idx_q] for leg in assembly.legs])
        upper = np.array([[hi[i] for i in leg.idx_q] for leg in assembly.legs])
        names = tuple(leg.name for leg in assembly.legs)
        return cls(lower, upper, float(rotule_tilt_max), names, JOINTS,
                   assembly.basis.get("passive", ()), assembly.basis.get("rotule_tilt", ()))

    def basis_of(self, joint: int) -> tuple[tuple[str, str], ...]:
        """What the travel of joint column ``joint`` (0, 1, 2) rests on: the passive's dimensions, or
        nothing for an actuator (its travel is the URDF's, from the datasheet)."""
        return self.passive_basis if joint == 2 else ()

    @property
    def actuator_lower(self) -> NDArray:
        """Lower limits of the six actuators (3, 2) [m]."""
        return self.lower[:, :2].copy()

    @property
    def actuator_upper(self) -> NDArray:
        """Upper limits of the six actuators (3, 2) [m]."""
        return self.upper[:, :2].copy()

    @property
    def accept_lower(self) -> NDArray:
        """Lower bounds (3, 3) [m] the checks compare with: ``lower - LIMIT_TOL``."""
        return self.lower - LIMIT_TOL

    @property
    def accept_upper(self) -> NDArray:
        """Upper bounds (3, 3) [m] the checks compare with: ``upper + LIMIT_TOL``."""
        return self.upper + LIMIT_TOL

    @property
    def accept_tilt(self) -> float:
        """Largest tilt [rad] the checks accept: ``rotule_tilt_max + TILT_TOL``."""
        return self.rotule_tilt_max + TILT_TOL

    def joint_violations(self, q: NDArray, columns: tuple[int, ...] = (0, 1, 2)) -> list[LimitViolation]:
        r"""Every joint of ``q`` (3, len(columns)) [m] outside its travel.

        Violated: :math:`q < q_{lo} - \varepsilon_q` or :math:`q > q_{hi} + \varepsilon_q`
        (:data:`LIMIT_TOL`); the violation reports the value and the true limit.
        """
        out: list[LimitViolation] = []
        alo, ahi = self.accept_lower.tolist(), self.accept_upper.tolist()
        for leg in range(3):
            for k, col in enumerate(columns):
                v = float(q[leg, k])
                who = (self.leg_names[leg], self.joint_names[col])
                if v < alo[leg][col]:
                    out.append(LimitViolation(*who, v, float(self.lower[leg, col]), "lower", "m",
                                              self.basis_of(col)))
                elif v > ahi[leg][col]:
                    out.append(LimitViolation(*who, v, float(self.upper[leg, col]), "upper", "m",
                                              self.basis_of(col)))
        return out

    def tilt_violations(self, rotation: NDArray) -> list[LimitViolation]:
        r"""The rotule tilt of platform rotation ``rotation`` (3, 3), if above its limit.

        Violated: :math:`\theta > \theta_{max} + \varepsilon_\theta` (:data:`TILT_TOL`);
        the violation reports the tilt and the true limit [rad].
        """
        tilt = rotule_tilt(rotation)
        if tilt > self.accept_tilt:
            return [LimitViolation("", "rotule_tilt", tilt, self.rotule_tilt_max, "upper", "rad",
                                   self.tilt_basis)]
        return []

    def check(
        self, q: NDArray, rotation: NDArray | None = None, strict: bool = False, context: str = ""
    ) -> list[LimitViolation]:
        """Every violated limit for joints ``q`` (3, 3) [m] and optional platform ``rotation``.

        Within the tolerances :data:`LIMIT_TOL` [m] and :data:`TILT_TOL` [rad]
        (:meth:`joint_violations`, :meth:`tilt_violations`).

        Raises:
            LimitError: if ``strict`` and any limit is violated.
        """
        out = self.joint_violations(q)
        if rotation is not None:
            out += self.tilt_violations(rotation)
        if strict and out:
            raise LimitError(out, context)
        return out

    def within(self, q: NDArray, tol: float = LIMIT_TOL) -> NDArray:
        """Vectorised: ``True`` where every joint of ``q`` (..., 3, 3) [m] is within travel (+ ``tol`` [m]).

        ``tol`` defaults to :data:`LIMIT_TOL`, the tolerance of every other check (with it,
        the same verdict as :meth:`joint_violations`); ``tol=0`` is the bare travel.
        The rotule tilt is not checked here.
        """
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=(-2, -1))


def rotule_tilt(rotation: NDArray) -> float | NDArray:
    """Tilt angle [rad] of the platform normal from ``z``: ``arccos(R[2, 2])``; accepts (..., 3, 3)."""
    r = np.asarray(rotation)
    if r.ndim == 2:
        return math.acos(max(-1.0, min(1.0, float(r[2, 2]))))
    return np.arccos(np.clip(r[..., 2, 2], -1.0, 1.0))
