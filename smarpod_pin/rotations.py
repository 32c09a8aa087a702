r"""Orientation conventions of a SmarPod pose.

Two conventions map the angles ``(rx, ry, rz)`` [rad] to a rotation matrix:

- ``"thesis"`` (default): XYZ Euler angles about the current (moving) axes,

  .. math:: R = R_x(r_x)\, R_y(r_y)\, R_z(r_z)

- ``"smaract"``: rotations about the fixed axes x, then y, then z,

  .. math:: R = R_z(r_z)\, R_y(r_y)\, R_x(r_x)

  This is what open SmarPod controller simulators attribute to the vendor's
  programmer's guide; it is **not confirmed** against the guide itself.

The two agree for a rotation about a single axis. Inverse maps take the branch
:math:`r_y \in [-\pi/2, \pi/2]`, the others in :math:`(-\pi, \pi]`.

Every rotation helper of the package lives here:

- conventions: :func:`matrix`, :func:`matrices`, :func:`angles`, and their plain-float
  forms on row-major entries :func:`matrix_entries`, :func:`angles_of_entries` (the DGM's
  hot path, the same operations);
- :func:`rot_z`; the orthonormal frame of a triangle, :func:`triangle_frame` and
  :func:`triangle_frames`;
- :math:`SO(3)`: :func:`hat`, :func:`exp3`, :func:`log3`, :func:`jlog3` (vectorised), and
  the Cayley map :func:`cayley` of a rotation perturbation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import option

CONVENTIONS: tuple[str, ...] = ("thesis", "smaract")


def check_convention(convention: str) -> str:
    """Return ``convention`` if known, else raise :class:`~smarpod_pin.exceptions.UnknownOptionError`."""
    return option("convention", convention, CONVENTIONS)


def matrix(rx: float, ry: float, rz: float, convention: str = "thesis") -> NDArray:
    """Rotation matrix (3, 3) of one orientation, angles in [rad]."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    if convention == "thesis":
        return np.array(
            [
                [cy * cz, -cy * sz, sy],
                [cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy],
                [sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy],
            ]
        )
    if convention == "smaract":
        return np.array(
            [
                [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
                [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
                [-sy, cy * sx, cy * cx],
            ]
        )
    check_convention(convention)
    raise AssertionError("unreachable")


def matrices(angles: NDArray, convention: str = "thesis") -> NDArray:
    """Rotation matrices (N, 3, 3) of N orientations given as ``angles`` (N, 3) [rad], vectorised.

    The entries are computed into a (9, N) buffer (contiguous writes) and returned as a
    strided (N, 3, 3) view of it; ``R.reshape(N, 9)`` is then a view too.
    """
    check_convention(convention)
    A = np.ascontiguousarray(np.asarray(angles, dtype=float).T)  # (3, N)
    c = np.cos(A)
    s = np.sin(A)
    cx, cy, cz = c
    sx, sy, sz = s
    out = np.empty((9, A.shape[1]))
    if convention == "thesis":
        sxsy = sx * sy
        cxsy = cx * sy
        np.multiply(cy, cz, out=out[0])
        np.multiply(cy, sz, out=out[1])
        np.negative(out[1], out=out[1])
        out[2] = sy
        out[3] = cx * sz + sxsy * cz
        out[4] = cx * cz - sxsy * sz
        np.multiply(sx, cy, out=out[5])
        np.negative(out[5], out=out[5])
        out[6] = sx * sz - cxsy * cz
        out[7] = sx * cz + cxsy * sz
        np.multiply(cx, cy, out=out[8])
    else:
        czsy = cz * sy
        szsy = sz * sy
        np.multiply(cz, cy, out=out[0])
        out[1] = czsy * sx - sz * cx
        out[2] = czsy * cx + sz * sx
        np.multiply(sz, cy, out=out[3])
        out[4] = szsy * sx + cz * cx
        out[5] = szsy * cx - cz * sx
        np.negative(sy, out=out[6])
        np.multiply(cy, sx, out=out[7])
        np.multiply(cy, cx, out=out[8])
    return out.T.reshape(-1, 3, 3)


def angles(R: NDArray, convention: str = "thesis") -> NDArray:
    """Angles ``(rx, ry, rz)`` [rad] of rotation matrices ``R`` (..., 3, 3); inverse of :func:`matrix`.

    Returns an array of shape (..., 3).
    """
    check_convention(convention)
    R = np.asarray(R, dtype=float)
    if convention == "thesis":
        ry = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
        rx = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
        rz = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    else:
        ry = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
        rx = np.arctan2(R[..., 2, 1], R[..., 2, 2])
        rz = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([rx, ry, rz], axis=-1)


def matrix_entries(rx: float, ry: float, rz: float, convention: str) -> list[float]:
    """:func:`matrix` in plain floats, row-major (the same operations, no array)."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    if convention == "thesis":
        return [
            cy * cz, -cy * sz, sy,
            cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy,
            sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy,
        ]
    return [
        cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
        sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
        -sy, cy * sx, cy * cx,
    ]


def angles_of_entries(R: Sequence[float], convention: str) -> tuple[float, float, float]:
    """:func:`angles` of one rotation given as 9 row-major floats, in plain floats."""
    if convention == "thesis":
        return (
            math.atan2(-R[5], R[8]),
            math.asin(max(-1.0, min(1.0, R[2]))),
            math.atan2(-R[1], R[0]),
        )
    return (
        math.atan2(R[7], R[8]),
        math.asin(max(-1.0, min(1.0, -R[6]))),
        math.atan2(R[3], R[0]),
    )


def rot_z(phi: float) -> NDArray:
    """Rotation (3, 3) by ``phi`` [rad] about z."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def triangle_frame(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> list[float]:
    r"""Orthonormal frame :math:`[e_1\ e_2\ n]` of triangle ``abc``, row-major 3 x 3 floats.

    :math:`e_1 = (b - a)/|b - a|`, :math:`n \propto e_1 \times (c - a)`, :math:`e_2 = n \times e_1`
    (the columns).
    """
    x0, x1, x2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    y0, y1, y2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    k = 1.0 / math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * k, x1 * k, x2 * k
    n0, n1, n2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    k = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 * k, n1 * k, n2 * k
    m0, m1, m2 = n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0
    return [x0, m0, n0, x1, m1, n1, x2, m2, n2]


def triangle_frames(a: NDArray, b: NDArray, c: NDArray) -> NDArray:
    """Vectorised :func:`triangle_frame`: (N, 3) points -> (N, 3, 3) frames (columns e1, e2, n)."""
    x = b - a
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    n = np.cross(x, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.stack([x, np.cross(n, x), n], axis=2)


def cayley(delta: ArrayLike) -> NDArray:
    r"""Cayley rotation (3, 3) of a perturbation ``delta`` (3,) [rad].

    :math:`\mathrm{Cay}(\delta) = I + \frac{2}{1 + |w|^2}(K + K^2)`, :math:`K = [w]_\times`,
    :math:`w = \delta/2`: a rotation for any ``delta``, equal to
    :math:`\exp([\delta]_\times)` to first order.
    """
    w = np.asarray(delta, dtype=float) / 2
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + 2.0 / (1.0 + w @ w) * (K + K @ K)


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


def quaternions(R: NDArray) -> NDArray:
    r"""Unit quaternions ``(x, y, z, w)`` (N, 4) of rotation matrices ``R`` (N, 3, 3), ``w >= 0``.

    Shepperd's method, vectorised: per matrix, the largest of :math:`1 + \mathrm{tr} R`,
    :math:`1 + 2 R_{kk} - \mathrm{tr} R` gives the component computed from a square root
    (never below 1/2 in magnitude, so no cancellation), the others from the off-diagonal
    sums and differences; then normalised. Pinocchio's free-flyer order ``(x, y, z, w)``.
    """
    R = np.asarray(R, dtype=float)
    m00, m01, m02 = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2]
    m10, m11, m12 = R[:, 1, 0], R[:, 1, 1], R[:, 1, 2]
    m20, m21, m22 = R[:, 2, 0], R[:, 2, 1], R[:, 2, 2]
    tr = m00 + m11 + m22
    k = np.argmax(np.stack([tr, m00, m11, m22]), axis=0)
    q = np.empty((R.shape[0], 4))
    for case, big in enumerate((1.0 + tr, 1.0 + 2.0 * m00 - tr, 1.0 + 2.0 * m11 - tr, 1.0 + 2.0 * m22 - tr)):
        sel = k == case
        if not sel.any():
            continue
        s = 2.0 * np.sqrt(big[sel])  # 4 times the largest component
        a01, a10, a02, a20, a12, a21 = m01[sel], m10[sel], m02[sel], m20[sel], m12[sel], m21[sel]
        if case == 0:  # w largest
            q[sel] = np.stack([(a21 - a12) / s, (a02 - a20) / s, (a10 - a01) / s, s / 4.0], axis=1)
        elif case == 1:  # x
            q[sel] = np.stack([s / 4.0, (a01 + a10) / s, (a02 + a20) / s, (a21 - a12) / s], axis=1)
        elif case == 2:  # y
            q[sel] = np.stack([(a01 + a10) / s, s / 4.0, (a12 + a21) / s, (a02 - a20) / s], axis=1)
        else:  # z
            q[sel] = np.stack([(a02 + a20) / s, (a12 + a21) / s, s / 4.0, (a10 - a01) / s], axis=1)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    q /= np.sqrt(((x * x + y * y) + z * z) + w * w)[:, None]  # elementwise: quaternion_entries' floats
    q[q[:, 3] < 0.0] *= -1.0
    return q


def quaternion_entries(m: Sequence[float]) -> tuple[float, float, float, float]:
    """:func:`quaternions` of one rotation given as 9 row-major floats, in plain floats (the same
    operations: bitwise the batch's row)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    tr = m00 + m11 + m22
    bigs = (1.0 + tr, 1.0 + 2.0 * m00 - tr, 1.0 + 2.0 * m11 - tr, 1.0 + 2.0 * m22 - tr)
    case = 0
    for c, v in enumerate((m00, m11, m22), start=1):  # np.argmax: the first of the largest
        if v > (tr, m00, m11, m22)[case]:
            case = c
    s = 2.0 * math.sqrt(bigs[case])
    if case == 0:
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4.0)
    elif case == 1:
        q = (s / 4.0, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif case == 2:
        q = ((m01 + m10) / s, s / 4.0, (m12 + m21) / s, (m02 - m20) / s)
    else:
        q = ((m02 + m20) / s, (m12 + m21) / s, s / 4.0, (m10 - m01) / s)
    x, y, z, w = q
    norm = math.sqrt(((x * x + y * y) + z * z) + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    if w < 0.0:
        return -x, -y, -z, -w
    return x, y, z, w
