r"""Inverse geometric model: platform pose -> the nine joint values.

Closed form
-----------
Each leg is three prismatic joints in series, so its rotule centre is affine in
its joints: with :math:`p_{0,i}` the rotule at :math:`q = 0` and
:math:`M_i = [a_r\ a_t\ a_p]` the joint axes in ``B`` (both read from the Pinocchio
model at :math:`q = 0`),

.. math:: p_i(q_i) = p_{0,i} + M_i\, q_i .

A pose moves the platform's rotule point :math:`v_i` (in ``B`` at home, read from the
model; :math:`v_i = p_{0,i}` for the nominal geometry) to :math:`R v_i + p`
(:mod:`smarpod_pin.pose`), hence the exact IGM

.. math:: q_i = M_i^{-1} \big( R\, v_i + p - p_{0,i} \big),

valid for any geometry the model holds (calibrated axes included). Batched, with
:math:`R` flattened row-major to :math:`\mathrm{vec}(R)` (N, 9), the whole map is
two matrix products: :math:`Q = \mathrm{vec}(R)\, W + p\, G + b`.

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
from numpy.typing import NDArray

from .assembly import Assembly
from .closure import ClosureEquations
from .exceptions import ConvergenceError


@dataclass(frozen=True)
class LegAffineMaps:
    """The legs' affine maps, read once from the model.

    Attributes:
        p0: Rotule centres at :math:`q = 0` in ``B`` (3, 3) [m], rows legs.
        v: The platform's rotule points in ``B`` with the platform at home (3, 3) [m].
        axes: Joint axes in ``B`` (3, 3, 3): ``axes[i][:, k]`` is joint ``k`` of leg ``i``.
        axes_inv: ``inv(axes[i])`` (3, 3, 3).
        block_inv: Block-diagonal (9, 9) of ``axes_inv`` (single-pose IGM).
        W, G, b: Batched IGM :math:`Q = \\mathrm{vec}(R) W + p G + b`, shapes (9, 9), (3, 9), (9,).
    """

    p0: NDArray
    v: NDArray
    axes: NDArray
    axes_inv: NDArray
    W: NDArray
    G: NDArray
    b: NDArray
    block_inv: NDArray

    @classmethod
    def from_assembly(cls, asm: Assembly) -> LegAffineMaps:
        """Read rotule home points and joint axes from the model at ``q = 0``."""
        model = asm.model
        data = model.createData()
        q = pin.neutral(model)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        p0 = np.empty((3, 3))
        v = np.empty((3, 3))
        axes = np.empty((3, 3, 3))
        for i, leg in enumerate(asm.legs):
            p0[i] = data.oMf[leg.rotule_frame_id].translation
            v[i] = data.oMf[leg.platform_point_frame_id].translation
            J = pin.getFrameJacobian(model, data, leg.rotule_frame_id, pin.LOCAL_WORLD_ALIGNED)
            axes[i] = J[:3, list(leg.idx_v)]
        axes_inv = np.linalg.inv(axes)
        # Q[n, 3i + a] = sum_{jk} R[n, j, k] Minv[i, a, j] v[i, k] + sum_j Minv[i, a, j] (p[n, j] - p0[i, j])
        W = np.einsum("iaj,ik->jkia", axes_inv, v).reshape(9, 9)
        G = np.einsum("iaj->jia", axes_inv).reshape(3, 9)
        b = -np.einsum("iaj,ij->ia", axes_inv, p0).reshape(9)
        block_inv = np.zeros((9, 9))
        for i in range(3):
            block_inv[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = axes_inv[i]
        return cls(p0=p0, v=v, axes=axes, axes_inv=axes_inv, W=W, G=G, b=b, block_inv=block_inv)

    def joints(self, R: NDArray, p: NDArray) -> NDArray:
        """Joint values (3, 3) [m] for one rigid motion ``v -> R v + p``."""
        D = self.v @ R.T  # (3 legs, 3 xyz): R v_i
        D += p - self.p0  # rotule displacements from q = 0
        return (self.block_inv @ D.reshape(9)).reshape(3, 3)

    def joints_batch(self, R: NDArray, p: NDArray) -> NDArray:
        """Joint values (N, 3, 3) [m] for rigid motions ``R`` (N, 3, 3), ``p`` (N, 3)."""
        Q = R.reshape(-1, 9) @ self.W
        Q += p @ self.G
        Q += self.b
        return Q.reshape(-1, 3, 3)

    def rotule_points(self, q: NDArray) -> NDArray:
        """Rotule centres in ``B`` (3, 3) [m] for joint values ``q`` (3, 3): the legs' forward maps."""
        return self.p0 + np.einsum("ijk,ik->ij", self.axes, q)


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

    Owns its Pinocchio ``Data`` and constraint datas, so repeated calls allocate
    nothing in Pinocchio.
    """

    def __init__(self, asm: Assembly) -> None:
        self.asm = asm
        anchor = pin.FrameAnchorConstraintModel(
            asm.model, asm.platform_joint_id, pin.SE3.Identity(), 0, asm.home_placement
        )
        anchor.name = "platform_pose"
        self.closure = ClosureEquations(asm, extra=[pin.ConstraintModel(anchor)])
        self.model = self.closure.model
        self.data = self.closure.data
        # The std::vector holds a copy: set the target through the element it holds.
        self._anchor = self.closure.cms[len(self.closure.cms) - 1].extract()

    def residual(self, q_pin: NDArray) -> NDArray:
        """Stacked residual (15,): closures A, B, C [m], then the pose error (log6) [m, rad]."""
        return self.closure.residual(q_pin)

    def jacobian(self, q_pin: NDArray) -> NDArray:
        """``d residual / dv`` (15, 15) at ``q_pin`` (tangent space of ``pin.integrate``)."""
        return self.closure.jacobian(q_pin)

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
        self._anchor.joint2_placement = target
        q = pin.neutral(self.model) if q0 is None else np.array(q0, dtype=float)
        nv = self.model.nv
        for it in range(max_iter + 1):
            r, J = self.closure.residual_and_jacobian(q)
            err = float(np.max(np.abs(r)))
            if err <= tol:
                legs = np.array([q[list(leg.idx_q)] for leg in self.asm.legs])
                return ProjectionResult(q=legs, q_pin=q, residual=err, iterations=it)
            if it == max_iter:
                break
            dv = -np.linalg.solve(J.T @ J + damping * np.eye(nv), J.T @ r)
            q = pin.integrate(self.model, q, dv)
        raise ConvergenceError("IGM projection", err, tol, max_iter)
