r"""Inverse geometric model: platform pose -> the nine joint values.

Closed form
-----------
Each leg's rotule centre is affine in its three joint values
(:class:`~smarpod_pin.leg_maps.LegAffineMaps`), so the IGM is exact and explicit:

.. math:: q_i = M_i^{-1} \big( R\, v_i + p - p_{0,i} \big)

for the rigid motion :math:`v \mapsto R v + p` of the pose (:mod:`smarpod_pin.pose`),
valid for any geometry the model holds (calibrated axes included):
:func:`closed_form` for one pose, :func:`closed_form_batch` for N (one fused C loop,
:mod:`smarpod_pin.compiled`; elementwise numpy and plain Python floats without a C compiler;
the same floats on every path).

Projection
----------
The general path: Gauss-Newton on the full Pinocchio configuration, with the three
loop closures and one :class:`pinocchio.FrameAnchorConstraintModel` holding the
platform frame at the target placement: :math:`r(q) = 0` (15 equations, nv = 15),
:math:`\delta v = -J^{+} r`, :math:`q \leftarrow q \oplus \delta v`, with
:math:`J = \partial r/\partial v` from :func:`pinocchio.getConstraintsJacobian`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .assembly import Assembly
from .closure import ClosureEquations, ClosureWorkspace
from .compiled import pose_batch, pose_kernels
from .exceptions import ConvergenceError
from .leg_maps import LegAffineMaps
from .pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions, rigid_motions


def closed_form(
    maps: LegAffineMaps, pose: Pose, e_home: NDArray, compiled: bool | None = None
) -> tuple[NDArray, NDArray]:
    """Joint values (3, 3) [m] at ``pose`` and its rotation (3, 3) (the pose's own, not a copy).

    ``e_home``: ``E`` at home in ``B`` [m], a finite (3,) array (the robot's, checked once).
    One C call (``igm_one``) when the pose kernels load, else plain floats
    (:meth:`Pose._motion`, :meth:`LegAffineMaps.joints`): the same operations.
    """
    return closed_form_joints(maps, pose, e_home, compiled), pose._R


def closed_form_joints(
    maps: LegAffineMaps, pose: Pose, e_home: NDArray, compiled: bool | None = None
) -> NDArray:
    """The joint values (3, 3) [m] of :func:`closed_form` alone: the compiled path does not make the
    pose's rotation matrix (``Pose._R``, made on first use) when the caller does not need it."""
    kern = pose_kernels(compiled)
    if kern is None:
        R, p = pose._motion(e_home)
        return maps.joints(R, p)
    if pose.pivot is None:
        c0, c1, c2 = e_home.tolist()
    else:
        c0, c1, c2 = pose.pivot
    out = np.empty((3, 3))
    kern.lib.igm_one(
        maps.kernel_pointer(kern), pose.x, pose.y, pose.z, pose.rx, pose.ry, pose.rz,
        0 if pose.convention == "thesis" else 1, pose.pivot_mode == "fixed", c0, c1, c2, kern.ptr(out),
    )
    return out


def closed_form_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: NDArray,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
    compiled: bool | None = None,
) -> NDArray:
    """Joint values (N, 3, 3) [m] at ``poses`` (N, 6) [m, rad] read in ``options``.

    One fused C loop (``igm_batch``, :mod:`smarpod_pin.compiled`) when the pose kernels
    load, else :func:`~smarpod_pin.pose.rigid_motions` and
    :meth:`~smarpod_pin.leg_maps.LegAffineMaps.joints_batch` vectorised: the same
    floats, those of :func:`closed_form` per pose (``compiled``: :mod:`smarpod_pin.compiled`).
    Both read ``poses`` a chunk of rows at a time (:func:`smarpod_pin.compiled.map_rows`).
    ``workers``: threads over row ranges (:mod:`smarpod_pin.workers`).
    """

    def twin(rows: NDArray, out: NDArray) -> None:
        R, p = rigid_motions(rows, e_home, options)
        out[:] = maps.joints_batch(R, p)

    return pose_batch("igm_batch", twin, maps, np.asarray(poses), e_home, options, workers, (3, 3), compiled)


@dataclass(frozen=True)
class ProjectionResult:
    """Result of :meth:`ProjectionSolver.solve`.

    Attributes:
        q: Joint values (3, 3) [m].
        q_pin: Full Pinocchio configuration (nq,).
        residual: Final max-norm of the constraint residual (closures [m], pose [m, rad]).
        iterations: Gauss-Newton iterations done.
    """

    q: NDArray
    q_pin: NDArray
    residual: float
    iterations: int


class ProjectionSolver:
    """Projection of a configuration onto the closures plus a platform-pose constraint.

    Safe to share between threads: each thread solves in its own Pinocchio ``Data`` and
    constraint copies (:class:`~smarpod_pin.closure.ClosureWorkspace`), so repeated calls
    allocate nothing in Pinocchio and concurrent calls share nothing mutable.
    """

    def __init__(self, asm: Assembly) -> None:
        self.asm = asm
        anchor = pin.FrameAnchorConstraintModel(
            asm.model, asm.platform_joint_id, pin.SE3.Identity(), 0, asm.home_placement
        )
        anchor.name = "platform_pose"
        self.closure = ClosureEquations(asm, extra=[pin.ConstraintModel(anchor)])
        self.model = self.closure.model
        self._anchor_index = len(self.closure.constraints) - 1

    def residual(self, q_pin: NDArray, target: pin.SE3 | None = None) -> NDArray:
        """Stacked residual (15,): closures A, B, C [m], then the pose error (log6) [m, rad].

        ``target``: platform placement of the pose rows (default: home).
        """
        return self._workspace(target).residual(q_pin)

    def jacobian(self, q_pin: NDArray, target: pin.SE3 | None = None) -> NDArray:
        """``d residual / dv`` (15, 15) at ``q_pin`` (tangent space of ``pin.integrate``)."""
        return self._workspace(target).residual_and_jacobian(q_pin)[1]

    def _workspace(self, target: pin.SE3 | None) -> ClosureWorkspace:
        """This thread's workspace with the pose anchor at ``target`` (home when ``None``)."""
        ws = self.closure.workspace()
        # The std::vector holds a copy: set the target through the element it holds.
        anchor = ws.cms[self._anchor_index].extract()
        anchor.joint2_placement = self.asm.home_placement if target is None else target
        return ws

    def solve(
        self,
        target: pin.SE3,
        q0: NDArray | None = None,
        tol: float = 1e-14,
        max_iter: int = 30,
        damping: float = 1e-12,
    ) -> ProjectionResult:
        """Gauss-Newton (damped least squares) from ``q0`` (default home) to the target pose.

        Stops when the max-norm of the residual is at most ``tol`` (metres for the
        closures and the pose translation, radians for the pose rotation).

        Raises:
            ConvergenceError: ``tol`` not reached in ``max_iter`` iterations.
        """
        ws = self._workspace(target)
        q = pin.neutral(self.model) if q0 is None else np.array(q0, dtype=float)
        nv = self.model.nv
        for it in range(max_iter + 1):
            r, J = ws.residual_and_jacobian(q)
            err = float(np.max(np.abs(r)))
            if err <= tol:
                legs = np.array([q[list(leg.idx_q)] for leg in self.asm.legs])
                return ProjectionResult(q=legs, q_pin=q, residual=err, iterations=it)
            if it == max_iter:
                break
            dv = -np.linalg.solve(J.T @ J + damping * np.eye(nv), J.T @ r)
            q = pin.integrate(self.model, q, dv)
        raise ConvergenceError("IGM projection", err, tol, max_iter)
