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

One pose and a batch give the same floats, bit for bit: both evaluate, per leg and
coordinate, :math:`w = ((R_{j0} v_0 + R_{j1} v_1) + R_{j2} v_2 + p_j) - p_{0,j}` and
:math:`q_a = (M^{-1}_{a0} w_0 + M^{-1}_{a1} w_1) + M^{-1}_{a2} w_2`, left to right:
:meth:`LegAffineMaps.joints` in plain floats, :meth:`LegAffineMaps.joints_batch`
elementwise over the poses (numpy's ``+ - *`` are correctly rounded and never fused),
and the compiled batch IGM (``csrc/pose.c``, :mod:`smarpod_pin.compiled`) in a loop. No matrix
product (BLAS sums in an order of its own, which may change with N) is involved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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
        W, G, b: The IGM as one affine map :math:`Q = \\mathrm{vec}(R) W + p G + b`, shapes
            (9, 9), (3, 9), (9,) (for analyses that want it as a matrix).
    """

    p0: NDArray
    v: NDArray
    axes: NDArray
    axes_inv: NDArray
    W: NDArray
    G: NDArray
    b: NDArray

    def __post_init__(self) -> None:
        # Built here, not lazily: the maps pickle the same bytes whenever they are pickled.
        # Plain-float copies (row-major) for the per-pose arithmetic of joints().
        object.__setattr__(self, "_vf", np.asarray(self.v, dtype=float).ravel().tolist())
        object.__setattr__(self, "_p0f", np.asarray(self.p0, dtype=float).ravel().tolist())
        object.__setattr__(self, "_mf", np.asarray(self.axes_inv, dtype=float).ravel().tolist())
        kc = np.array(self._vf + self._p0f + self._mf)
        kc.flags.writeable = False
        object.__setattr__(self, "_kc", kc)

    def __getstate__(self) -> dict[str, object]:
        # Without the C pointer a single call caches (it means nothing in another process).
        return {k: v for k, v in self.__dict__.items() if k != "_kptr"}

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
        r = R.ravel().tolist()
        p0_, p1_, p2_ = p.tolist()
        out = []
        for i in range(3):
            v0, v1, v2 = self._vf[3 * i : 3 * i + 3]
            h0, h1, h2 = self._p0f[3 * i : 3 * i + 3]
            m = self._mf[9 * i : 9 * i + 9]
            w0 = r[0] * v0 + r[1] * v1 + r[2] * v2 + p0_ - h0
            w1 = r[3] * v0 + r[4] * v1 + r[5] * v2 + p1_ - h1
            w2 = r[6] * v0 + r[7] * v1 + r[8] * v2 + p2_ - h2
            out.append((
                m[0] * w0 + m[1] * w1 + m[2] * w2,
                m[3] * w0 + m[4] * w1 + m[5] * w2,
                m[6] * w0 + m[7] * w1 + m[8] * w2,
            ))
        return np.array(out)

    def joints_batch(self, R: NDArray, p: NDArray) -> NDArray:
        """Joint values (N, 3, 3) [m] for rigid motions ``R`` (N, 3, 3), ``p`` (N, 3).

        Elementwise over the poses, one block of :data:`_BLOCK` poses at a time (its
        arrays stay in cache), with each pose's operations those of :meth:`joints`, in
        their order: the same floats for any ``N``.
        """
        n = R.shape[0]
        r = R.reshape(n, 9).T  # (9, N)
        pt = np.broadcast_to(p, (n, 3)).T  # (3, N)
        Q = np.empty((n, 9))
        for s in range(0, n, _BLOCK):
            e = min(s + _BLOCK, n)
            rb = [r[k, s:e] for k in range(9)]
            pb = [pt[k, s:e] for k in range(3)]
            for i in range(3):
                v0, v1, v2 = self._vf[3 * i : 3 * i + 3]
                h0, h1, h2 = self._p0f[3 * i : 3 * i + 3]
                m = self._mf[9 * i : 9 * i + 9]
                w0 = rb[0] * v0 + rb[1] * v1 + rb[2] * v2 + pb[0] - h0
                w1 = rb[3] * v0 + rb[4] * v1 + rb[5] * v2 + pb[1] - h1
                w2 = rb[6] * v0 + rb[7] * v1 + rb[8] * v2 + pb[2] - h2
                Q[s:e, 3 * i] = m[0] * w0 + m[1] * w1 + m[2] * w2
                Q[s:e, 3 * i + 1] = m[3] * w0 + m[4] * w1 + m[5] * w2
                Q[s:e, 3 * i + 2] = m[6] * w0 + m[7] * w1 + m[8] * w2
        return Q.reshape(n, 3, 3)

    @property
    def kernel_constants(self) -> NDArray:
        """``[v (9), p0 (9), axes_inv (27)]`` row-major, float64: what the compiled IGM reads (a copy)."""
        return self._kc.copy()

    @property
    def kernel_array(self) -> NDArray:
        """:attr:`kernel_constants` itself (read-only): the buffer the C kernels read."""
        return self._kc

    def kernel_pointer(self, kern: Any) -> Any:
        """A C pointer to :attr:`kernel_array` for ``kern`` (a :class:`smarpod_pin.compiled.Kernels`;
        made once, not pickled)."""
        ptr = self.__dict__.get("_kptr")
        if ptr is None:
            ptr = kern.ptr(self._kc)
            object.__setattr__(self, "_kptr", ptr)
        return ptr

    def rotule_points(self, q: NDArray) -> NDArray:
        """Rotule centres in ``B`` (3, 3) [m] for joint values ``q`` (3, 3): the legs' forward maps."""
        return self.p0 + np.einsum("ijk,ik->ij", self.axes, q)
