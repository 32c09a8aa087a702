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

One pose and a batch give the same floats, bit for bit: both evaluate
:math:`Q = [\mathrm{vec}(R)\ p]\, [W; G] + b`, one (1, 12) by (12, 9) product per pose
(:meth:`LegAffineMaps.joints` on one, :meth:`LegAffineMaps.joints_batch` on a stack of
them: numpy runs the same vector-matrix kernel on each, whatever the batch size, where a
single (N, 12) by (12, 9) product would round differently with N), then the same sum.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .assembly import Assembly

#: Poses per block of :meth:`LegAffineMaps.joints_batch` (its buffers stay in cache).
_BLOCK = 8192


@dataclass(frozen=True)
class LegAffineMaps:
    """The legs' affine maps, read once from the model.

    Attributes:
        p0: Rotule centres at :math:`q = 0` in ``B`` (3, 3) [m], rows legs.
        v: The platform's rotule points in ``B`` with the platform at home (3, 3) [m].
        axes: Joint axes in ``B`` (3, 3, 3): ``axes[i][:, k]`` is joint ``k`` of leg ``i``.
        axes_inv: ``inv(axes[i])`` (3, 3, 3).
        W, G, b: Batched IGM :math:`Q = \\mathrm{vec}(R) W + p G + b`, shapes (9, 9), (3, 9), (9,).
        WG: ``[W; G]`` (12, 9), derived: :math:`Q = [\\mathrm{vec}(R)\\ p]\\, [W; G] + b` as one product.
    """

    p0: NDArray
    v: NDArray
    axes: NDArray
    axes_inv: NDArray
    W: NDArray
    G: NDArray
    b: NDArray
    WG: NDArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Built here, not lazily: the maps pickle the same bytes whenever they are pickled.
        object.__setattr__(self, "WG", np.ascontiguousarray(np.vstack([self.W, self.G])))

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
        return cls(p0=p0, v=v, axes=axes, axes_inv=axes_inv, W=W, G=G, b=b)

    def joints(self, R: NDArray, p: NDArray) -> NDArray:
        """Joint values (3, 3) [m] for one rigid motion ``v -> R v + p``.

        Bit for bit :meth:`joints_batch` of the same motion (module docstring).
        """
        x = np.empty((1, 12))
        x[0, :9] = R.reshape(9)
        x[0, 9:] = p
        Q = x @ self.WG  # (1, 12) @ (12, 9), the kernel joints_batch runs per pose
        Q += self.b
        return Q.reshape(3, 3)

    def joints_batch(self, R: NDArray, p: NDArray) -> NDArray:
        """Joint values (N, 3, 3) [m] for rigid motions ``R`` (N, 3, 3), ``p`` (N, 3).

        A stack of (1, 12) @ (12, 9) products, so each pose's joints are those of
        :meth:`joints`, bit for bit, for any ``N``.
        """
        n = R.shape[0]
        Rf = R.reshape(n, 9)
        pf = np.broadcast_to(p, (n, 3))
        WG = self.WG
        Q = np.empty((n, 1, 9))
        X = np.empty((min(n, _BLOCK), 1, 12))  # rows [vec(R), p], one block at a time
        for s in range(0, n, _BLOCK):
            e = min(s + _BLOCK, n)
            x = X[: e - s]
            x[:, 0, :9] = Rf[s:e]
            x[:, 0, 9:] = pf[s:e]
            np.matmul(x, WG, out=Q[s:e])
        Q = Q.reshape(n, 9)
        Q += self.b
        return Q.reshape(n, 3, 3)

    def rotule_points(self, q: NDArray) -> NDArray:
        """Rotule centres in ``B`` (3, 3) [m] for joint values ``q`` (3, 3): the legs' forward maps."""
        return self.p0 + np.einsum("ijk,ik->ij", self.axes, q)
