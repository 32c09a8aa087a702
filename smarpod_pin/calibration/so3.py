r"""Vectorised SO(3) helpers for the rotation residuals: log, its Jacobian, exp.

With :math:`\varphi = \log R` (:math:`\theta = |\varphi|`), the right Jacobian inverse
(Pinocchio's ``Jlog3``: :math:`\log(R \exp\delta) \approx \log R + J_{\log}(R)\, \delta`) is

.. math:: J_{\log} = I + \tfrac12 [\varphi]_\times
          + \Big(\frac{1}{\theta^2} - \frac{1 + \cos\theta}{2\theta\sin\theta}\Big) [\varphi]_\times^2 .
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def hat(w: NDArray) -> NDArray:
    """Skew matrices (..., 3, 3) of vectors ``w`` (..., 3)."""
    z = np.zeros(w.shape[:-1])
    x, y, c = w[..., 0], w[..., 1], w[..., 2]
    return np.stack([np.stack([z, -c, y], -1), np.stack([c, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def exp3(w: NDArray) -> NDArray:
    """Rotations (N, 3, 3) of rotation vectors ``w`` (N, 3) [rad] (Rodrigues)."""
    th = np.linalg.norm(w, axis=-1)
    small = th < 1e-6
    ts = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    K = hat(w)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def log3(R: NDArray) -> NDArray:
    """Rotation vectors (N, 3) [rad] of rotations ``R`` (N, 3, 3), angle below pi."""
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(c)
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    small = th < 1e-6
    ts = np.where(small, 1.0, th)
    k = np.where(small, 0.5 + th**2 / 12.0, ts / (2.0 * np.sin(ts)))
    return k[..., None] * v


def jlog3(R: NDArray) -> NDArray:
    """Right Jacobian inverses (N, 3, 3) of ``log3`` at rotations ``R`` (N, 3, 3)."""
    w = log3(R)
    th = np.linalg.norm(w, axis=-1)
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    # 1/th^2 - (1 + cos th) / (2 th sin th) -> 1/12 + th^2/720 for small th
    big = 1.0 / ts**2 - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(ts))
    k = np.where(small, 1.0 / 12.0 + th**2 / 720.0, big)
    K = hat(w)
    return np.eye(3) + 0.5 * K + k[..., None, None] * (K @ K)
