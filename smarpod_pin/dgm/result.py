r"""What the DGM returns: :class:`DGMResult`, :class:`DGMBatchResult`, and the constants they read.

A result holds values only, never the solver that made it: the few robot constants its
lazy views need (home rotation and ``E`` at home for the pose, limits and line data for
the violated limits) are one shared, immutable :class:`ResultFrame`. So results pickle,
deep-copy and can be handed to other threads and processes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import LimitViolation
from ..limits import LIMIT_TOL
from ..pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions
from ..rotations import angles_of_entries
from .kernel_layout import OUT_FEASIBLE, OUT_JOINTS, OUT_MODE, OUT_PLATFORM, OUT_POSE, OUT_RESIDUAL


@dataclass(frozen=True)
class ResultFrame:
    r"""Robot constants a result needs to express its pose and list its violated limits.

    Attributes:
        home_rotation: Rotation of ``P`` in ``B`` at home, 9 floats row-major.
        e_home: ``E`` at home in ``B`` [m] (3 floats).
        leg_names: Leg names, rows of ``q``.
        p0, axis_radial, axis_tangential, axis_passive: Rotule centres at home and the
            joint axes in ``B``, 9 floats each (row-major (3, 3), rows legs) [m, -].
        passive_lower, passive_upper: Passive travel (3 floats each) [m] (the true limits).
        cos_tilt: :math:`\cos(\theta_{max} + \varepsilon_\theta)`, the bound of
            feasibility :math:`R_{zz} \ge` ``cos_tilt`` (tilt limit widened by
            :data:`~smarpod_pin.limits.TILT_TOL`).
        tilt_max: Rotule tilt limit [rad] (the true limit).
        base_top: Height of the base plate's top face in ``B`` [m].
        passive_basis, tilt_basis: What the passive travel and the tilt limit rest on
            (:attr:`Limits.passive_basis <smarpod_pin.limits.Limits.passive_basis>`): their
            violations carry it.
    """

    home_rotation: tuple[float, ...]
    e_home: tuple[float, float, float]
    leg_names: tuple[str, ...]
    p0: tuple[float, ...]
    axis_radial: tuple[float, ...]
    axis_tangential: tuple[float, ...]
    axis_passive: tuple[float, ...]
    passive_lower: tuple[float, float, float]
    passive_upper: tuple[float, float, float]
    cos_tilt: float
    tilt_max: float
    base_top: float
    passive_basis: tuple[tuple[str, str], ...] = ()
    tilt_basis: tuple[tuple[str, str], ...] = ()

    def __getstate__(self) -> dict[str, object]:
        # The fields only: the cached properties below depend on which calls ran before,
        # and a result's pickle may not (results of equal calls pickle to equal bytes).
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)

    @cached_property
    def home_identity(self) -> bool:
        """``True`` when the home rotation is exactly the identity."""
        return self.home_rotation == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)

    @cached_property
    def home_matrix(self) -> NDArray:
        """Home rotation (3, 3)."""
        return np.array(self.home_rotation).reshape(3, 3)

    def pose_of(self, RP: Sequence[float], tP: Sequence[float], options: PoseOptions) -> Pose:
        """Pose (in ``options``) of the platform at rotation ``RP`` (row-major) with ``E`` at ``tP`` [m]."""
        # Rigid motion of the platform from home: R = R_P R_h^T, p = t_P - R t_h.
        if self.home_identity:
            R = RP
        else:  # R_P R_h^T in plain floats, the kernel's order (``_pose`` of csrc/dgm.c)
            h = self.home_rotation
            R = [
                RP[3 * i] * h[3 * j] + RP[3 * i + 1] * h[3 * j + 1] + RP[3 * i + 2] * h[3 * j + 2]
                for i in range(3)
                for j in range(3)
            ]
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = R
        e0, e1, e2 = self.e_home
        p0 = tP[0] - (m00 * e0 + m01 * e1 + m02 * e2)
        p1 = tP[1] - (m10 * e0 + m11 * e1 + m12 * e2)
        p2 = tP[2] - (m20 * e0 + m21 * e1 + m22 * e2)
        k0, k1, k2 = self.e_home if options.pivot is None else options.pivot
        if options.pivot_mode == "relative":  # t = p - c + R c
            x = p0 - k0 + m00 * k0 + m01 * k1 + m02 * k2
            y = p1 - k1 + m10 * k0 + m11 * k1 + m12 * k2
            z = p2 - k2 + m20 * k0 + m21 * k1 + m22 * k2
        else:  # t = R^T (p - c) + c
            d0, d1, d2 = p0 - k0, p1 - k1, p2 - k2
            x = m00 * d0 + m10 * d1 + m20 * d2 + k0
            y = m01 * d0 + m11 * d1 + m21 * d2 + k1
            z = m02 * d0 + m12 * d1 + m22 * d2 + k2
        rx, ry, rz = angles_of_entries(R, options.convention)
        return new_pose(x, y, z, rx, ry, rz, options)  # its rotation matrix made on first use

    def violations_of(self, q: NDArray, Rzz: float) -> tuple[LimitViolation, ...]:
        """Violated limits of joint values ``q`` (3, 3) [m] with motion ``R_zz`` (passive, tilt, height).

        The passive travel is violated beyond :data:`~smarpod_pin.limits.LIMIT_TOL` [m] and the
        tilt when :math:`R_{zz} <` :attr:`cos_tilt` (the DGM's feasibility, the same floats);
        each violation reports the value and the true limit.
        """
        qa = q[:, :2].ravel().tolist()
        s = q[:, 2].tolist()
        p, ar, at, u = self.p0, self.axis_radial, self.axis_tangential, self.axis_passive
        z = [
            p[3 * i + 2] + ar[3 * i + 2] * qa[2 * i] + at[3 * i + 2] * qa[2 * i + 1] + s[i] * u[3 * i + 2]
            for i in range(3)
        ]
        viol: list[LimitViolation] = []
        names, plo, phi, basis = self.leg_names, self.passive_lower, self.passive_upper, self.passive_basis
        for i in range(3):
            if s[i] < plo[i] - LIMIT_TOL:
                viol.append(LimitViolation(names[i], "passive", s[i], plo[i], "lower", "m", basis))
            elif s[i] > phi[i] + LIMIT_TOL:
                viol.append(LimitViolation(names[i], "passive", s[i], phi[i], "upper", "m", basis))
        if Rzz < self.cos_tilt:
            tilt = math.acos(max(-1.0, min(1.0, Rzz)))
            viol.append(LimitViolation("", "rotule_tilt", tilt, self.tilt_max, "upper", "rad",
                                       self.tilt_basis))
        for i in range(3):
            if z[i] <= self.base_top:
                viol.append(LimitViolation(names[i], "rotule_height", z[i], self.base_top, "lower", "m"))
        return tuple(viol)


@dataclass(frozen=True, eq=False)
class DGMResult:
    """One solution of the direct geometric model.

    The solution is stored as floats (``joints``: the 9 joint values row-major;
    ``platform``: the 9 entries of the rotation of ``P`` in ``B`` row-major, then ``E``
    in ``B`` [m]); the arrays, the :class:`Pose` and the violations are built on first
    access (then cached), so that listing every assembly mode does not pay for poses
    nobody reads.

    Attributes:
        q: Joint values (3, 3) [m]: the given actuators, the passive column solved.
        residual: Closure residual [m]: the largest distance between a rotule centre
            and its platform point at the recovered placement.
        iterations: Newton iterations done.
        feasible: ``True`` when inside every limit (passive travel, rotule tilt,
            rotules above the base).
        mode: Assembly-mode code 0..7 (bit ``i`` set: rotule ``i`` past the platform
            centre along its slide; 0 is the robot's mode at home).
        rotation: Rotation (3, 3) of the platform frame ``P`` in ``B``.
        translation: Position of ``E`` (origin of ``P``) in ``B`` [m].
        pose: Platform pose in ``options`` (convention and pivot).
        violations: The violated limits (empty when ``feasible``).
        options: Convention and pivot of ``pose``.
        frame: The robot constants the lazy views read (:class:`ResultFrame`).
    """

    residual: float
    iterations: int
    feasible: bool
    mode: int
    joints: tuple[float, ...] = field(repr=False)
    platform: tuple[float, ...] = field(repr=False)
    options: PoseOptions = field(default=DEFAULT_POSE_OPTIONS, repr=False)
    frame: ResultFrame | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return (
            f"DGMResult(pose={self.pose!r}, mode={self.mode}, feasible={self.feasible}, "
            f"residual={self.residual:.3e}, iterations={self.iterations})"
        )

    @cached_property
    def q(self) -> NDArray:
        """Joint values (3, 3) [m]."""
        return np.array(self.joints).reshape(3, 3)

    @cached_property
    def rotation(self) -> NDArray:
        """Rotation (3, 3) of ``P`` in ``B``."""
        return np.array(self.platform[:9]).reshape(3, 3)

    @cached_property
    def translation(self) -> NDArray:
        """Position (3,) of ``E`` in ``B`` [m]."""
        return np.array(self.platform[9:])

    @cached_property
    def pose(self) -> Pose:
        """Platform pose (convention and pivot of ``options``)."""
        if self.frame is None:
            from ..exceptions import InvalidInputError

            raise InvalidInputError("this DGMResult has no ResultFrame to express its pose")
        return self.frame.pose_of(self.platform[:9], self.platform[9:], self.options)

    @cached_property
    def violations(self) -> tuple[LimitViolation, ...]:
        """The violated limits (empty when ``feasible``)."""
        if self.feasible or self.frame is None:
            return ()
        return self.frame.violations_of(self.q, float(self.rotation_from_home[2, 2]))

    @property
    def rotation_from_home(self) -> NDArray:
        """Rotation (3, 3) of the platform from home (the pose's :math:`R`)."""
        hR = np.eye(3) if self.frame is None else self.frame.home_matrix
        return self.rotation @ hR.T

    @property
    def passive(self) -> NDArray:
        """Passive values (3,) [m], legs A, B, C."""
        j = self.joints
        return np.array([j[2], j[5], j[8]])

    @property
    def placement(self) -> pin.SE3:
        """SE3 of ``P`` in ``B``."""
        return pin.SE3(self.rotation.copy(), self.translation.copy())

    @property
    def folded(self) -> tuple[bool, bool, bool]:
        """Per leg: has the rotule passed the platform centre along its slide (bits of ``mode``)."""
        return (bool(self.mode & 1), bool(self.mode & 2), bool(self.mode & 4))

    @property
    def mode_name(self) -> str:
        """``"working"`` for mode 0, else the folded legs, e.g. ``"folded A+C"``."""
        legs = [n for n, f in zip("ABC", self.folded) if f]
        return "working" if not legs else "folded " + "+".join(legs)


@dataclass(frozen=True)
class DGMBatchResult:
    """Solutions of the vectorised DGM for N actuator vectors.

    Attributes:
        poses: Poses (N, 6) ``(x, y, z, rx, ry, rz)`` [m, rad] in ``options``.
        q: Joint values (N, 3, 3) [m].
        residual: Closure residuals (N,) [m].
        iterations: Newton iterations (N,).
        feasible: Inside every limit (N,).
        mode: Assembly-mode codes (N,).
        rotation: Rotations (N, 3, 3) of ``P`` in ``B``.
        translation: Positions (N, 3) of ``E`` in ``B`` [m].
        options: Convention and pivot of ``poses``.
    """

    poses: NDArray
    q: NDArray
    residual: NDArray
    iterations: NDArray
    feasible: NDArray
    mode: NDArray
    rotation: NDArray = field(repr=False)
    translation: NDArray = field(repr=False)
    options: PoseOptions = DEFAULT_POSE_OPTIONS

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def pose(self, n: int) -> Pose:
        """Pose of sample ``n`` as a :class:`Pose`."""
        o = self.options
        return Pose(*self.poses[n].tolist(), o.convention, o.pivot, o.pivot_mode)  # type: ignore[arg-type]


def batch_result(out: NDArray, iterations: NDArray, options: PoseOptions) -> DGMBatchResult:
    """The :class:`DGMBatchResult` of N rows of the kernel's output ``out`` (N, ``OUT_SIZE``).

    ``iterations`` (N,) int: Newton's, as the caller counts them.
    """
    res = empty_batch_result(out.shape[0], options)
    write_rows(res, slice(None), out, iterations)
    return res


def empty_batch_result(n: int, options: PoseOptions) -> DGMBatchResult:
    """A :class:`DGMBatchResult` of ``n`` rows to fill (:func:`write_rows`): its arrays, uninitialised."""
    return DGMBatchResult(
        poses=np.empty((n, 6)), q=np.empty((n, 3, 3)), residual=np.empty(n),
        iterations=np.empty(n, dtype=int), feasible=np.empty(n, dtype=bool), mode=np.empty(n, dtype=int),
        rotation=np.empty((n, 3, 3)), translation=np.empty((n, 3)), options=options,
    )


def write_rows(res: DGMBatchResult, rows: slice | NDArray, out: NDArray, iterations: NDArray) -> None:
    """Write the kernel's output ``out`` (M, ``OUT_SIZE``) and ``iterations`` (M,) into ``rows``
    of ``res``."""
    m = out.shape[0]
    res.poses[rows] = out[:, OUT_POSE : OUT_POSE + 6]
    res.q[rows] = out[:, OUT_JOINTS : OUT_JOINTS + 9].reshape(m, 3, 3)
    res.residual[rows] = out[:, OUT_RESIDUAL]
    res.iterations[rows] = iterations
    res.feasible[rows] = out[:, OUT_FEASIBLE] != 0.0
    res.mode[rows] = out[:, OUT_MODE]
    res.rotation[rows] = out[:, OUT_PLATFORM : OUT_PLATFORM + 9].reshape(m, 3, 3)
    res.translation[rows] = out[:, OUT_PLATFORM + 9 : OUT_PLATFORM + 12]


# -- trusted constructors of the hot path ------------------------------------------------
# The solver builds its results from floats it computed itself: the dataclass __init__
# (frozen: one object.__setattr__ per field) and Pose.__post_init__ (float, finite and range
# checks of every value, option checks) are skipped. The objects are
# the same as the checked constructors give (tests/test_dgm.py compares them, field by field).


def new_result(
    residual: float,
    iterations: int,
    feasible: bool,
    mode: int,
    joints: tuple[float, ...],
    platform: tuple[float, ...],
    options: PoseOptions,
    frame: ResultFrame,
) -> DGMResult:
    """``DGMResult(...)`` without the frozen dataclass's per-field ``__setattr__``."""
    r = object.__new__(DGMResult)
    r.__dict__.update(
        residual=residual, iterations=iterations, feasible=feasible, mode=mode, joints=joints,
        platform=platform, options=options, frame=frame,
    )
    return r


def new_pose(
    x: float, y: float, z: float, rx: float, ry: float, rz: float, options: PoseOptions,
    R: NDArray | None = None,
) -> Pose:
    """``Pose(x, ..., rz, *options)`` from floats, with its rotation ``R`` (3, 3) if known (owned by
    the pose; else the pose makes it on first use, ``Pose._R``).

    ``R`` must be :func:`smarpod_pin.rotations.matrix` of the angles (what the pose would
    compute). Falls back to the checked constructor for non-finite values (which raises).
    """
    if not math.isfinite(x + y + z + rx + ry + rz):
        return Pose(x, y, z, rx, ry, rz, options.convention, options.pivot, options.pivot_mode)
    p = object.__new__(Pose)
    p.__dict__.update(
        x=x, y=y, z=z, rx=rx, ry=ry, rz=rz, convention=options.convention, pivot=options.pivot,
        pivot_mode=options.pivot_mode,
    )
    if R is not None:
        p.__dict__["_R"] = R
    return p
