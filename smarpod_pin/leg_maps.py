r"""The legs' affine maps: each rotule centre is affine in its leg's three joint values.

Each leg is three prismatic joints in series, so its rotule centre is affine in its
joints: with :math:`p_{0,i}` the rotule at :math:`q = 0` and :math:`M_i = [a_r\ a_t\ a_p]`
the joint axes in ``B`` (both read from the Pinocchio model at :math:`q = 0`),

.. math:: p_i(q_i) = p_{0,i} + M_i\, q_i .

A pose moves the platform's rotule point :math:`v_i` (in ``B`` at home, read from the
model) to :math:`R v_i + p` (:mod:`smarpod_pin.pose`), hence the exact IGM

.. math:: q_i = M_i^{-1} \big( R\, v_i + p - p_{0,i} \big),

and, batched with :math:`R` flattened row-major to :math:`\mathrm{vec}(R)` (N, 9),
:math:`Q = \mathrm{vec}(R)\, W + p\, G + b`. The IGM, the velocity kinematics, the
singularity measures, the workspace polytopes and the DGM all read these maps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .assembly import Assembly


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
