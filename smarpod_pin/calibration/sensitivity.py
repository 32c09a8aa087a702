r"""Derivatives of the legs' affine maps and of the IGM with respect to the deviations.

Leg :math:`i` is affine in its joints (:mod:`smarpod_pin.igm`): its rotule is
:math:`p_i = p_{0,i} + A_i q_i` with :math:`A_i = [a_r\ a_t\ a_p]` (in ``B``), and at a
pose :math:`(R, p)` the rotule is on the platform point :math:`R v_i + p`. The
deviations (:mod:`smarpod_pin.calibration.parameters`) enter as

.. math::

    p_{0,i} = \bar p_{0,i} + \delta_i, \qquad v_i = \bar v_i + \pi_i, \qquad
    a_k = (1 + k_k)\, \lvert\bar a_k\rvert\, t(\hat a_k, \theta_k) \ (k = r, t), \quad
    a_p = t(\hat a_p, \theta_p),

with :math:`\delta_i` the zero offset, :math:`\pi_i` the platform point shift (``P`` is
parallel to ``B`` at home), :math:`k` the actuator scales and :math:`t(\hat a, \theta)`
the tilted unit axis of :class:`~smarpod_pin.geometry.LegDeviation`:
:math:`t = \cos s\, \hat a + \mathrm{sinc}\, s\, N\theta` with :math:`s = |\theta|`,
:math:`N = [n_1\ n_2]`, whose Jacobian is

.. math::

    \frac{\partial t}{\partial \theta} = -\mathrm{sinc}(s)\, \hat a\, \theta^\top
        + \mathrm{sinc}(s)\, N + \frac{\mathrm{sinc}'(s)}{s}\, N \theta\theta^\top,
    \qquad \frac{\mathrm{sinc}'(s)}{s} = \frac{s\cos s - \sin s}{s^3} \to -\tfrac13 .

The IGM :math:`q_i = A_i^{-1} (R v_i + p - p_{0,i})` then has, at a fixed pose,

.. math:: \frac{\partial q_i}{\partial \theta} = A_i^{-1} \Big( R\,
          \frac{\partial v_i}{\partial\theta} - \frac{\partial p_{0,i}}{\partial\theta}
          - \sum_k \frac{\partial a_k}{\partial\theta}\, q_{ik} \Big),

and for a small platform twist (:math:`\delta E` [m] of the platform origin ``E``,
:math:`\delta\omega` [rad], both in ``B``; :math:`R \to \exp(\delta\omega) R`)

.. math:: \delta q_i = A_i^{-1} (\delta E + \delta\omega \times \rho_i), \qquad
          \rho_i = R v_i + p - E .

The values (:math:`p_0, v, A`) are always read from the Pinocchio model of the robot
being evaluated (:attr:`SmarPod.maps <smarpod_pin.robot.SmarPod.maps>`, or in the fit the
maps of its model copy, :class:`~.kinematics.Kinematics`); only their derivatives are
computed here, from the nominal unit axes (the nine axes of one evaluation at once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import CalibrationError
from ..geometry import Geometry
from ..leg_maps import LegAffineMaps
from .parameters import PER_LEG, deviation_vector

_UP = np.array([0.0, 0.0, 1.0])
# Column offsets of the fields in one leg's 14 deviations.
_OFFSET, _TILT, _SCALE, _POINT = 0, 3, 9, 11


def tilt_directions(a: NDArray, up: NDArray) -> NDArray:
    r"""The tilt directions :math:`N = [n_1\ n_2]` (..., 3, 2) of unit axes ``a`` about ``up`` (..., 3).

    :math:`n_1 = up \times a / |up \times a|`, :math:`n_2 = a \times n_1` (as
    :func:`smarpod_pin.assembly.tilt_basis`).

    Raises:
        CalibrationError: an ``a`` parallel to its ``up`` (the tilt basis then depends on
            the joint frame, which this module does not know).
    """
    a = np.asarray(a, dtype=float)
    n1 = np.cross(up, a)
    nn = np.linalg.norm(n1, axis=-1, keepdims=True)
    if np.any(nn < 1e-9):
        raise CalibrationError("a vertical joint axis: its tilt basis is not defined in the base frame")
    n1 = n1 / nn
    return np.stack([n1, np.cross(a, n1)], axis=-1)


def tilted_axis_and_jacobian(
    a: NDArray, up: NDArray | None, tilt: NDArray, N: NDArray | None = None
) -> tuple[NDArray, NDArray]:
    r"""Tilted unit axes :math:`t(\hat a, \theta)` (..., 3) and :math:`\partial t/\partial\theta` (..., 3, 2).

    ``a`` the unit nominal axes (..., 3), ``up`` the legs' verticals (..., 3) (both in one
    frame per axis), ``tilt`` :math:`\theta = (\theta_1, \theta_2)` (..., 2) [rad]; one axis
    or a stack of them. ``N``: :func:`tilt_directions` of ``a`` and ``up`` when already
    computed (``up`` is then not read). Same tilt as :func:`smarpod_pin.assembly.tilted_axis`.
    Below :math:`s = |\theta| = 10^{-4}` rad, sinc and :math:`\mathrm{sinc}'(s)/s` are their
    series to :math:`s^4` (truncation :math:`s^6/5040 < 2 \cdot 10^{-28}`, far below the
    rounding of 1).

    Raises:
        CalibrationError: an ``a`` parallel to its ``up`` (:func:`tilt_directions`).
    """
    a = np.asarray(a, dtype=float)
    if N is None:
        N = tilt_directions(a, up)  # type: ignore[arg-type]
    th = np.asarray(tilt, dtype=float)
    s = np.hypot(th[..., 0], th[..., 1])
    small = s < 1e-4
    s2 = s * s
    big = np.where(small, 1.0, s)  # no 0/0 where the series is taken
    # series: sinc = 1 - s^2/6 + s^4/120, sinc'/s = -1/3 + s^2/30 - s^4/840
    sinc = np.where(small, 1.0 - s2 / 6.0 + s2 * s2 / 120.0, np.sin(big) / big)
    dsinc_s = np.where(small, -1.0 / 3.0 + s2 / 30.0 - s2 * s2 / 840.0,
                       (big * np.cos(big) - np.sin(big)) / big**3)
    Nth = np.einsum("...ij,...j->...i", N, th)
    t = np.cos(s)[..., None] * a + sinc[..., None] * Nth
    J = (-sinc[..., None, None] * (a[..., :, None] * th[..., None, :]) + sinc[..., None, None] * N
         + dsinc_s[..., None, None] * (Nth[..., :, None] * th[..., None, :]))
    return t, J


@dataclass(frozen=True)
class LegSensitivity:
    """Derivatives of the legs' maps with respect to each leg's own 14 deviations.

    Attributes:
        daxes: ``daxes[i, :, k, c]`` = d(axis ``k`` of leg ``i``)/d(deviation ``c`` of leg ``i``)
            (3, 3, 3, 14) [1/rad, -]; zero for the offsets and platform points.
        axes: The axes (3, 3, 3) these formulas give (``axes[i][:, k]``), to check
            against the model's.
    """

    daxes: NDArray
    axes: NDArray


class GeometrySensitivity:
    """Analytic derivatives of the maps, for any deviations of one assembly.

    Built from the robot with the base geometry's deviations removed (its unit axes
    :math:`\\hat a` and their norms :math:`|\\bar a|`, in ``B``).

    Args:
        nominal_maps: :class:`~smarpod_pin.leg_maps.LegAffineMaps` of the undeviated robot.
    """

    def __init__(self, nominal_maps: LegAffineMaps) -> None:
        a = np.array(nominal_maps.axes, dtype=float)  # (3 legs, 3 xyz, 3 joints)
        self.norms = np.linalg.norm(a, axis=1)  # (3 legs, 3 joints)
        self.unit_axes = a / self.norms[:, None, :]
        self._unit = np.swapaxes(self.unit_axes, 1, 2).copy()  # (leg, joint, xyz)
        self._N = tilt_directions(self._unit, np.broadcast_to(_UP, self._unit.shape))  # (leg, joint, xyz, 2)

    def at(self, geometry: Geometry) -> LegSensitivity:
        """Axis derivatives at the deviations of ``geometry``."""
        return self.at_vector(deviation_vector(geometry))

    def at_vector(self, theta: NDArray) -> LegSensitivity:
        """Axis derivatives at the full deviation vector ``theta`` (42,) [m, rad, -] (nine axes at once)."""
        th = np.asarray(theta, dtype=float).reshape(3, PER_LEG)
        tilts = th[:, _TILT : _TILT + 6].reshape(3, 3, 2)  # (leg, joint, n1|n2)
        t, Jt = tilted_axis_and_jacobian(self._unit, None, tilts, self._N)
        # actuators: length |a| (1 + scale); passive slide: unit axis (as smarpod_pin.assembly builds it)
        f = np.ones((3, 3))
        f[:, :2] = self.norms[:, :2] * (1.0 + th[:, _SCALE : _SCALE + 2])
        axes = np.swapaxes(f[:, :, None] * t, 1, 2)  # (leg, xyz, joint)
        daxes = np.zeros((3, 3, 3, PER_LEG))
        for k in range(3):
            daxes[:, :, k, _TILT + 2 * k : _TILT + 2 * k + 2] = f[:, k, None, None] * Jt[:, k]
            if k < 2:
                daxes[:, :, k, _SCALE + k] = self.norms[:, k, None] * t[:, k]
        return LegSensitivity(daxes=daxes, axes=axes)


def joint_parameter_jacobian(
    maps: LegAffineMaps, sens: LegSensitivity, R: NDArray, q: NDArray
) -> NDArray:
    r"""IGM sensitivity :math:`\partial q / \partial \theta` at fixed poses, (N, 3, 3, 42).

    Args:
        maps: Maps of the robot evaluated (its :math:`A_i^{-1}`).
        sens: Axis derivatives at its deviations.
        R: Platform rotations (N, 3, 3).
        q: Joint values (N, 3, 3) [m] at those poses (the IGM).

    Returns:
        ``J[n, i, k, 14 i + c]`` = d q_ik / d deviation ``c`` of leg ``i`` (other legs' columns zero).
    """
    N = R.shape[0]
    out = np.zeros((N, 3, 3, 3 * PER_LEG))
    for i in range(3):
        D = np.zeros((N, 3, PER_LEG))  # d (R v_i + p - p0_i - A_i q_i) at fixed q, per deviation
        D[:, :, _POINT : _POINT + 3] = R
        D[:, :, _OFFSET : _OFFSET + 3] = -np.eye(3)
        D -= np.einsum("xkc,nk->nxc", sens.daxes[i], q[:, i, :])
        out[:, i, :, i * PER_LEG : (i + 1) * PER_LEG] = np.einsum("kx,nxc->nkc", maps.axes_inv[i], D)
    return out


def joint_twist_jacobian(maps: LegAffineMaps, R: NDArray, p: NDArray, E: NDArray) -> NDArray:
    r"""IGM sensitivity to a platform twist :math:`(\delta E, \delta\omega)`, (N, 3, 3, 6).

    Args:
        maps: Maps of the robot evaluated.
        R: Platform rotations (N, 3, 3); ``p`` (N, 3) [m] with ``v -> R v + p``.
        E: Platform origins (N, 3) [m] in ``B``.

    Returns:
        ``J[n, i, k, :]`` = d q_ik / d (dE_x, dE_y, dE_z, dw_x, dw_y, dw_z) [-, m/rad].
    """
    rho = np.einsum("nxy,iy->nix", R, maps.v) + (p - E)[:, None, :]  # (N, 3, 3) rotule - E
    Minv = maps.axes_inv  # (3, 3, 3): rows m_ik
    Jv = np.broadcast_to(Minv, (R.shape[0], 3, 3, 3))
    Jw = np.cross(rho[:, :, None, :], Minv[None, :, :, :])  # (rho x m_ik): d q / d w
    return np.concatenate([Jv, Jw], axis=3)
