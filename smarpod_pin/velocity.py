r"""Velocity kinematics: platform twist <-> joint rates, in closed form and on the Pinocchio model.

Twist
-----
The platform twist is :math:`\nu = (v_c, \omega)` [m/s, rad/s]: :math:`v_c` the
velocity of the platform point at the **reference point** :math:`c`, then the angular
velocity :math:`\omega`, both expressed in the base frame ``B``. The reference point is
the pose's pivot where it is now: for a relative pivot :math:`c_0` (fixed to the
platform, default ``E``) it is :math:`c = c_0 + t`, for a fixed pivot it is
:math:`c = c_0` (:func:`reference_points`).

Closed form
-----------
Each leg is prismatic, :math:`p_i = p_{0,i} + M_i q_i` with constant axes
:math:`M_i` (:class:`~smarpod_pin.leg_maps.LegAffineMaps`), and the rotule
:math:`p_i` is a platform point, so

.. math::

    M_i \dot q_i = \dot p_i = v_c + \omega \times \rho_i, \qquad \rho_i = p_i - c,

    \dot q_{ik} = m_{ik}^\top v_c + (\rho_i \times m_{ik})^\top \omega,

with :math:`m_{ik}^\top` the row :math:`k` of :math:`M_i^{-1}`. Rows :math:`k = 0, 1`
(radial, tangential) of the three legs give the inverse kinematic Jacobian
:math:`J` (6, 6), :math:`\dot q_a = J \nu`, rows ordered A radial, A tangential,
B radial, ...; rows :math:`k = 2` give the passive rates :math:`\dot q_p = J_p \nu`
(3, 6). The direct Jacobian is :math:`J^{-1}` (:math:`\nu = J^{-1} \dot q_a`).

General path
------------
On the closed-chain Pinocchio model the closures read :math:`K v = 0` with
:math:`K = \partial r / \partial v` (9, 15) from :func:`pinocchio.getConstraintsJacobian`,
columns the 9 leg joints then the platform free-flyer in its **local** frame. With
:math:`R` the platform rotation and :math:`E` its origin, the free-flyer velocity of a
world-aligned twist about :math:`c` is

.. math::

    v_{ff} = T \nu, \qquad
    T = \begin{bmatrix} R^\top & -R^\top [E - c]_\times \\ 0 & R^\top \end{bmatrix},

(:math:`v_E = v_c + \omega \times (E - c)`). Splitting :math:`K = [K_a\ K_p\ K_f]`
(actuated, passive, free-flyer) gives
:math:`[K_a\ K_p]\,(\dot q_a, \dot q_p) = -K_f T \nu` (inverse; singular at a
type I singularity) and :math:`[K_p\ \ K_f T]\,(\dot q_p, \nu) = -K_a \dot q_a`
(direct; singular at a type II singularity).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array
from .assembly import Assembly
from .closure import ClosureEquations
from .compiled import for_chunks, native_rows, pose_batch, pose_codes, pose_kernels
from .exceptions import SingularPoseError
from .leg_maps import LegAffineMaps
from .pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions, poses_array, rigid_motions
from .rotations import check_convention, matrices

#: Order of the twist components (columns of the Jacobian).
TWIST_COMPONENTS: tuple[str, ...] = ("vx", "vy", "vz", "wx", "wy", "wz")

#: Smallest reciprocal condition number (1-norm, of the length-scaled matrix) taken as
#: invertible; below it the direct Jacobian is refused as numerically singular.
RCOND_MIN: float = 1e3 * np.finfo(float).eps


@dataclass(frozen=True)
class VelocityKinematics:
    """Velocity maps at one pose (or a batch: a leading axis N on every array).

    Attributes:
        inverse: Inverse Jacobian :math:`J` (6, 6): twist -> actuator rates [m/s];
            rows A radial, A tangential, B radial, B tangential, C radial, C tangential.
        direct: Direct Jacobian :math:`J^{-1}` (6, 6): actuator rates -> twist.
        passive: Passive-joint Jacobian :math:`J_p` (3, 6): twist -> passive rates
            of legs A, B, C [m/s].
        reference_point: Reference point ``c`` of the twist, in ``B`` (3,) [m].
    """

    inverse: NDArray
    direct: NDArray
    passive: NDArray
    reference_point: NDArray

    @property
    def passive_from_actuators(self) -> NDArray:
        """Passive rates per actuator rate, :math:`J_p J^{-1}` (3, 6) [-]."""
        return self.passive @ self.direct


# -- reference points and pose rates ---------------------------------------------------------
def reference_point(pose: Pose, e_home: ArrayLike) -> NDArray:
    """Reference point ``c`` (3,) [m] in ``B`` of the twist at ``pose``: its pivot where it is now.

    Relative pivot :math:`c_0`: :math:`c = c_0 + t`; fixed pivot: :math:`c = c_0`.
    """
    c0 = np.asarray(e_home, dtype=float) if pose.pivot is None else np.array(pose.pivot)
    return c0 + pose.translation if pose.pivot_mode == "relative" else c0.copy()


def reference_points(
    poses: ArrayLike, e_home: ArrayLike, options: PoseOptions = DEFAULT_POSE_OPTIONS
) -> NDArray:
    """Vectorised :func:`reference_point` over ``poses`` (N, 6) [m, rad]; returns (N, 3) [m]."""
    P = poses_array(poses)
    E0 = finite_array("e_home", e_home, (3,), "(3,) [m]")
    c0 = options.pivot_point(E0)
    if options.pivot_mode == "relative":
        return c0 + P[:, :3]
    return np.broadcast_to(c0, (P.shape[0], 3)).copy()


def euler_rate_matrices(angles: ArrayLike, convention: str = "thesis") -> NDArray:
    r"""Maps (N, 3, 3) from angle rates :math:`(\dot r_x, \dot r_y, \dot r_z)` to :math:`\omega` in ``B``.

    .. math::

        \text{thesis } (R = R_x R_y R_z):\quad
        \omega = \dot r_x e_x + \dot r_y R_x e_y + \dot r_z R_x R_y e_z

        \text{smaract } (R = R_z R_y R_x):\quad
        \omega = \dot r_z e_z + \dot r_y R_z e_y + \dot r_x R_z R_y e_x

    Args:
        angles: ``(rx, ry, rz)`` (N, 3) [rad].
        convention: ``"thesis"`` or ``"smaract"``.
    """
    check_convention(convention)
    a = finite_array("angles", angles, (None, 3), "(N, 3) [rad]")
    c, s = np.cos(a), np.sin(a)
    cx, cy, cz = c[:, 0], c[:, 1], c[:, 2]
    sx, sy, sz = s[:, 0], s[:, 1], s[:, 2]
    E = np.zeros((a.shape[0], 3, 3))
    if convention == "thesis":
        E[:, 0, 0] = 1.0
        E[:, 1, 1] = cx  # R_x e_y = (0, cx, sx)
        E[:, 2, 1] = sx
        E[:, 0, 2] = sy  # R_x R_y e_z = (sy, -sx cy, cx cy)
        E[:, 1, 2] = -sx * cy
        E[:, 2, 2] = cx * cy
    else:
        E[:, 2, 2] = 1.0
        E[:, 0, 1] = -sz  # R_z e_y = (-sz, cz, 0)
        E[:, 1, 1] = cz
        E[:, 0, 0] = cz * cy  # R_z R_y e_x = (cz cy, sz cy, -sy)
        E[:, 1, 0] = sz * cy
        E[:, 2, 0] = -sy
    return E


def pose_rate_matrices(poses: ArrayLike, options: PoseOptions = DEFAULT_POSE_OPTIONS) -> NDArray:
    r"""Maps (N, 6, 6) from pose-coordinate rates to the twist: :math:`\nu = T_{pose} \dot x`.

    :math:`\dot x = (\dot x, \dot y, \dot z, \dot r_x, \dot r_y, \dot r_z)`. The reference
    point moves with :math:`v_c = \dot t` for a relative pivot and :math:`v_c = R \dot t`
    for a fixed one (the platform point at the fixed pivot is :math:`c_0 - t` at home);
    :math:`\omega = E(r)\,\dot r` (:func:`euler_rate_matrices`). So
    :math:`\partial \dot q_a / \partial \dot x = J\, T_{pose}`, the derivative of the
    IGM with respect to the pose coordinates.
    """
    P = poses_array(poses)
    T = np.zeros((P.shape[0], 6, 6))
    T[:, 3:, 3:] = euler_rate_matrices(P[:, 3:], options.convention)
    T[:, :3, :3] = np.eye(3) if options.pivot_mode == "relative" else matrices(P[:, 3:], options.convention)
    return T


# -- closed form ---------------------------------------------------------------------------
def joint_rate_matrices(maps: LegAffineMaps, rho: NDArray) -> NDArray:
    r"""Joint rates per twist component (N, 3, 3, 6): ``[n, leg, joint, :]``.

    Args:
        maps: The legs' affine maps.
        rho: Rotule offsets :math:`\rho_i = p_i - c` (N, 3, 3) [m] in ``B``, rows legs.

    Returns:
        :math:`[m_{ik}^\top,\ (\rho_i \times m_{ik})^\top]` [-, m].
    """
    n = rho.shape[0]
    G = np.empty((n, 3, 3, 6))
    G[..., :3] = maps.axes_inv  # (3 legs, 3 joints, 3 xyz), broadcast over N
    G[..., 3:] = np.cross(rho[:, :, None, :], maps.axes_inv[None])
    return G


def rotule_offsets(maps: LegAffineMaps, R: NDArray, p: NDArray, c: NDArray) -> NDArray:
    """Offsets ``rho`` (N, 3, 3) [m] from the reference points ``c`` (N, 3) to the rotules.

    ``R`` (N, 3, 3), ``p`` (N, 3): the rigid motions ``v -> R v + p`` of the poses.
    Elementwise, :math:`\\rho_{ij} = ((R_{j0} v_{i0} + R_{j1} v_{i1}) + R_{j2} v_{i2} + p_j) - c_j`,
    the operations of the C loop (``offsets_batch`` of ``csrc/pose.c``).
    """
    n = R.shape[0]
    r = R.reshape(n, 9).T
    pt, ct = np.broadcast_to(p, (n, 3)).T, np.broadcast_to(c, (n, 3)).T
    vf = maps.v.ravel().tolist()
    out = np.empty((n, 3, 3))
    for i in range(3):
        v0, v1, v2 = vf[3 * i : 3 * i + 3]
        for j in range(3):
            out[:, i, j] = r[3 * j] * v0 + r[3 * j + 1] * v1 + r[3 * j + 2] * v2 + pt[j] - ct[j]
    return out


def offsets_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
    compiled: bool | None = None,
) -> NDArray:
    """Rotule offsets ``rho`` (N, 3, 3) [m] from each pose's reference point (its pivot where it is now).

    The C loop (``offsets_batch`` of ``csrc/pose.c``) when the pose kernels load, else
    :func:`rigid_motions`, :func:`reference_points` and :func:`rotule_offsets`: the same
    floats (``compiled``: :mod:`smarpod_pin.compiled`), a chunk of rows at a time.
    """
    E0 = np.asarray(e_home, dtype=float)

    def twin(rows: NDArray, out: NDArray) -> None:
        R, p = rigid_motions(rows, E0, options)
        out[:] = rotule_offsets(maps, R, p, reference_points(rows, E0, options))

    return pose_batch("offsets_batch", twin, maps, np.asarray(poses), E0, options, workers, (3, 3), compiled)


def closed_form_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
    compiled: bool | None = None,
) -> tuple[NDArray, NDArray]:
    """Inverse (N, 6, 6) and passive (N, 3, 6) Jacobians over ``poses`` (N, 6) [m, rad].

    One fused C loop (``jacobian_batch`` of ``csrc/pose.c``) when the pose kernels load,
    else :func:`offsets_batch` and :func:`joint_rate_matrices` vectorised: the same floats
    (``compiled``: :mod:`smarpod_pin.compiled`; ``workers``: threads), a chunk of rows at a time.
    """
    E0 = np.asarray(e_home, dtype=float)

    def twin(rows: NDArray, out: NDArray) -> None:
        out[:] = joint_rate_matrices(maps, offsets_batch(maps, rows, E0, options, compiled=False))

    G = pose_batch("jacobian_batch", twin, maps, np.asarray(poses), E0, options, workers, (3, 3, 6), compiled)
    return G[:, :, :2, :].reshape(-1, 6, 6), G[:, :, 2, :]


def each_chunk(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    options: PoseOptions,
    workers: int | None,
    fn: Callable[[NDArray, int, int], None],
    compiled: bool | None = None,
) -> None:
    """``fn(J, a, b)`` for the inverse Jacobians ``J`` (b - a, 6, 6) of the rows ``a:b`` of ``poses``.

    A chunk of :data:`~smarpod_pin.compiled.CHUNK_ROWS` rows at a time (read and converted
    one chunk at a time), on ``workers`` threads over row ranges, in order within a range:
    a quantity derived from the Jacobians (the direct Jacobians, speed limits) never holds
    all N of them. The floats of :func:`closed_form_batch`.
    """
    P = np.asarray(poses)
    E0 = np.asarray(e_home, dtype=float)
    kern = pose_kernels(compiled)
    C, codes = (None, ()) if kern is None else (kern.ptr(maps.kernel_array), pose_codes(options, E0))

    def one(s: int, e: int) -> None:
        rows = native_rows(P[s:e])
        if kern is None:
            G = joint_rate_matrices(maps, offsets_batch(maps, rows, E0, options, compiled=False))
            J = G[:, :, :2, :].reshape(-1, 6, 6)
        else:
            J = np.empty((e - s, 6, 6))
            kern.lib.inverse_jacobian_batch(C, kern.ptr(rows), e - s, *codes, kern.ptr(J))
        fn(J, s, e)

    for_chunks(P.shape[0], workers, one)


def inverse_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
    compiled: bool | None = None,
) -> NDArray:
    """The inverse Jacobians (N, 6, 6) alone (:func:`closed_form_batch`'s first; no passive rows)."""
    out = np.empty((np.shape(poses)[0], 6, 6))

    def put(J: NDArray, a: int, b: int) -> None:
        out[a:b] = J

    each_chunk(maps, poses, e_home, options, workers, put, compiled)
    return out


def direct_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    length: float,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
) -> NDArray:
    """Direct Jacobians (N, 6, 6) (:func:`invert` of each inverse one), a chunk of rows at a time.

    Raises:
        SingularPoseError: the first numerically singular pose (its index in ``poses``).
    """
    out = np.empty((np.shape(poses)[0], 6, 6))

    def put(J: NDArray, a: int, b: int) -> None:
        try:
            out[a:b] = invert(J, length)
        except SingularPoseError as exc:
            raise SingularPoseError(exc.matrix, exc.rcond, exc.limit, exc.index + a) from None

    each_chunk(maps, poses, e_home, options, workers, put)
    return out


def closed_form(
    maps: LegAffineMaps, pose: Pose, e_home: ArrayLike, passive: bool = True, compiled: bool | None = None
) -> tuple[NDArray, NDArray | None]:
    """Inverse (6, 6) and passive (3, 6) Jacobians at one ``pose`` (the hot single-pose path).

    The operations of :func:`closed_form_batch` for one pose: one C call (``jacobian_one``)
    when the pose kernels load, else in plain floats. ``passive=False`` skips the passive
    Jacobian (``None`` then).
    """
    kern = pose_kernels(compiled)
    if kern is not None:
        if pose.pivot is None:
            c0, c1, c2 = np.asarray(e_home, dtype=float).tolist()
        else:
            c0, c1, c2 = pose.pivot
        J = np.empty((6, 6))
        Jp = np.empty((3, 6)) if passive else None
        kern.lib.jacobian_one(
            maps.kernel_pointer(kern), pose.x, pose.y, pose.z, pose.rx, pose.ry, pose.rz,
            0 if pose.convention == "thesis" else 1, pose.pivot_mode == "fixed", c0, c1, c2, kern.ptr(J),
            kern.ptr(Jp) if passive else kern.ffi.NULL,
        )
        return J, Jp
    R, p = pose.rigid_motion(e_home)
    r = R.ravel().tolist()
    p0, p1, p2 = p.tolist()
    k0, k1, k2 = reference_point(pose, e_home).tolist()
    vf = maps.v.ravel().tolist()
    mf = maps.axes_inv.ravel().tolist()
    G = np.empty((3, 3, 6))
    for i in range(3):
        v0, v1, v2 = vf[3 * i : 3 * i + 3]
        h0 = r[0] * v0 + r[1] * v1 + r[2] * v2 + p0 - k0
        h1 = r[3] * v0 + r[4] * v1 + r[5] * v2 + p1 - k1
        h2 = r[6] * v0 + r[7] * v1 + r[8] * v2 + p2 - k2
        for k in range(3):
            m0, m1, m2 = mf[9 * i + 3 * k : 9 * i + 3 * k + 3]
            G[i, k] = (m0, m1, m2, h1 * m2 - h2 * m1, h2 * m0 - h0 * m2, h0 * m1 - h1 * m0)
    return G[:, :2, :].reshape(6, 6), G[:, 2, :].copy()


def length_scaled(J: NDArray, length: float) -> NDArray:
    r"""Dimensionless inverse Jacobian :math:`J\,\mathrm{diag}(I, I/L)` (..., 6, 6) for length ``L`` [m].

    It maps the normalised twist :math:`(v_c, L\,\omega)` [m/s] to actuator rates [m/s].
    """
    S = np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
    return J * S


def invert(J: NDArray, length: float, what: str = "inverse Jacobian") -> NDArray:
    r"""Direct Jacobian :math:`J^{-1}` (..., 6, 6), refusing numerically singular ``J``.

    Checks the reciprocal 1-norm condition number of the length-scaled matrix
    :math:`J_L = J\,\mathrm{diag}(I, I/L)` against :data:`RCOND_MIN`, and inverts
    :math:`J^{-1} = \mathrm{diag}(I, I/L)\, J_L^{-1}`.

    Raises:
        SingularPoseError: some ``J`` is numerically singular (type II singularity);
            its ``index`` is the first such pose in the batch.
    """
    JL = length_scaled(J, length)
    try:
        JLinv = np.linalg.inv(JL)
    except np.linalg.LinAlgError:
        JLinv = None
    if JLinv is None or not np.isfinite(JLinv).all():
        # some matrix is exactly singular: find which from the singular values (2-norm reciprocal
        # condition, a lower bound up to a factor 6 of the 1-norm one) and refuse it
        sv = np.linalg.svd(JL, compute_uv=False)
        rc = np.where(sv[..., 0] > 0, sv[..., -1] / np.where(sv[..., 0] > 0, sv[..., 0], 1.0), 0.0)
        rc = np.where(rc >= RCOND_MIN, rc, 0.0)
    else:
        rc = 1.0 / (np.abs(JL).sum(axis=-2).max(axis=-1) * np.abs(JLinv).sum(axis=-2).max(axis=-1))
    bad = ~(rc >= RCOND_MIN)
    if np.any(bad):
        idx = int(np.argwhere(np.atleast_1d(bad))[0][0]) if np.ndim(bad) else 0
        raise SingularPoseError(what, float(np.atleast_1d(rc)[idx]), RCOND_MIN, index=idx)
    S = np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
    return JLinv * S[:, None]


# -- general path on the Pinocchio model --------------------------------------------------
class ClosureVelocity:
    """The general path: velocity maps from the Pinocchio closure Jacobians.

    Safe to share between threads: each solve computes in the calling thread's Pinocchio
    ``Data`` (:class:`~smarpod_pin.closure.ClosureWorkspace`), reused by its later calls.

    Args:
        asm: The assembled model.
        length: Characteristic length ``L`` [m] for the singularity checks of the solves.
    """

    def __init__(self, asm: Assembly, length: float) -> None:
        self.asm = asm
        self.closure = ClosureEquations(asm)
        self.model = self.closure.model
        self.length = float(length)
        self.idx_act = [leg.idx_v[k] for leg in asm.legs for k in (0, 1)]
        self.idx_pas = [leg.idx_v[2] for leg in asm.legs]
        self.idx_ff = list(range(asm.platform_idx_v, asm.platform_idx_v + 6))

    def residual(self, q_pin: NDArray) -> NDArray:
        """Closure residuals (9,) [m] (rows A, B, C; each in its rotule frame)."""
        return self.closure.residual(q_pin)

    def constraint_jacobian(self, q_pin: NDArray) -> NDArray:
        """:math:`K = \\partial r / \\partial v` (9, nv) at ``q_pin``, tangent space of ``pin.integrate``."""
        return self.closure.jacobian(q_pin)

    def twist_to_freeflyer(self, q_pin: NDArray, c: NDArray) -> NDArray:
        """:math:`T` (6, 6): free-flyer local velocity of the world-aligned twist about ``c`` [m].

        The platform joint hangs from the base: its placement is its joint placement times
        the free-flyer's, read from ``q_pin``.
        """
        jp = self.asm.platform_joint_id
        k = self.asm.platform_idx_q
        M = self.model.jointPlacements[jp] * pin.XYZQUATToSE3(q_pin[k : k + 7])
        return self._twist_to_freeflyer(M, c)

    @staticmethod
    def _twist_to_freeflyer(M: pin.SE3, c: NDArray) -> NDArray:
        """:meth:`twist_to_freeflyer` for the platform joint placement ``M`` in ``B``."""
        Rt = M.rotation.T
        T = np.zeros((6, 6))
        T[:3, :3] = Rt
        T[:3, 3:] = -Rt @ pin.skew(M.translation - c)
        T[3:, 3:] = Rt
        return T

    def solve(self, q_pin: NDArray, c: NDArray) -> VelocityKinematics:
        """Inverse, direct and passive Jacobians at a closed configuration ``q_pin``, twist about ``c``.

        Raises:
            SingularPoseError: at a type I (legs) or type II (platform) singularity.
        """
        ws = self.closure.workspace()
        K = ws.residual_and_jacobian(q_pin)[1]  # (9, nv)
        T = self._twist_to_freeflyer(ws.data.oMi[self.asm.platform_joint_id], c)  # (6, 6)
        Ka = K[:, self.idx_act]  # (9, 6)
        Kp = K[:, self.idx_pas]  # (9, 3)
        Kf = K[:, self.idx_ff] @ T  # (9, 6) per twist component
        legs = _solve_checked(np.hstack([Ka, Kp]), -Kf, "leg Jacobians [K_a K_p] (type I)")
        # Unknowns (q_p [m/s], v_c [m/s], omega [rad/s]): scale the omega columns by 1/L so the
        # conditioning check is unit-consistent, A diag(s) y_s = B, then y = diag(s) y_s.
        s = np.r_[np.ones(6), np.full(3, 1.0 / self.length)]
        plat = _solve_checked(np.hstack([Kp, Kf]) * s, -Ka, "platform Jacobian [K_p K_f T] (type II)")
        plat *= s[:, None]
        return VelocityKinematics(
            inverse=legs[:6], direct=plat[3:], passive=legs[6:], reference_point=np.array(c, dtype=float)
        )


def _solve_checked(A: NDArray, B: NDArray, what: str) -> NDArray:
    """:math:`A^{-1} B` for a square ``A``, refusing a reciprocal 1-norm condition below :data:`RCOND_MIN`."""
    try:
        Ainv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        raise SingularPoseError(what, 0.0, RCOND_MIN) from None
    rc = 1.0 / (np.abs(A).sum(axis=0).max() * np.abs(Ainv).sum(axis=0).max())
    if not rc >= RCOND_MIN:
        raise SingularPoseError(what, float(rc), RCOND_MIN)
    return Ainv @ B
