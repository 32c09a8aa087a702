r"""Compiled loops (numba) of the batch IGM and inverse Jacobian over N poses.

One fused loop per pose: the rotation from the angles (:func:`smarpod_pin.rotations.matrix`),
the rigid motion (:func:`smarpod_pin.pose.motion_translations`), the rotule points
:math:`R v_i + p`, and then either the joints
:math:`q_i = M_i^{-1}(R v_i + p - p_{0,i})` (:meth:`~smarpod_pin.leg_maps.LegAffineMaps.joints`)
or the joint-rate rows :math:`[m_{ik}^\top, (\rho_i \times m_{ik})^\top]` with
:math:`\rho_i = R v_i + p - c` (:func:`smarpod_pin.velocity.joint_rate_matrices`). Each
float operation is the numpy path's, in its order (numba compiles without fast-math and
fuses no products into FMAs; the trigonometry is the C library's, which numpy's
``sin``/``cos`` equal on the machines tested), so both paths give the same floats; the
tests compare them bitwise.

Reading the poses and writing the joints is most of the cost: a pose is about 150 float
operations. The loops hold no Python object and release the GIL (``nogil``), so
threads over disjoint row ranges (``workers=``) run in parallel. Compiled once and
cached on disk (``cache=True``). Importing this module requires numba.

The robot's constants come in one vector ``C`` (:attr:`LegAffineMaps.kernel_constants`):
``v`` (9) [m], ``p0`` (9) [m], ``axes_inv`` (27), row-major.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

_C_V = 0
_C_P0 = 9
_C_M = 18


@njit(cache=True, inline="always")
def _rotation(rx: float, ry: float, rz: float, conv: int, r: NDArray) -> None:
    """:func:`smarpod_pin.rotations.matrix_entries` into ``r`` (9,)."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    if conv == 0:
        r[0], r[1], r[2] = cy * cz, -(cy * sz), sy
        r[3], r[4], r[5] = cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -(sx * cy)
        r[6], r[7], r[8] = sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy
    else:
        r[0], r[1], r[2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
        r[3], r[4], r[5] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
        r[6], r[7], r[8] = -sy, cy * sx, cy * cx


@njit(cache=True, inline="always")
def _motion(
    P: NDArray, n: int, conv: int, fixed: bool, c0: float, c1: float, c2: float, r: NDArray, p: NDArray
) -> None:
    """Rotation ``r`` (9,) and translation ``p`` (3,) of pose ``n``, as :func:`.pose.rigid_motions`."""
    _rotation(P[n, 3], P[n, 4], P[n, 5], conv, r)
    x, y, z = P[n, 0], P[n, 1], P[n, 2]
    if not fixed:
        p[0] = (c0 + x) - (r[0] * c0 + r[1] * c1 + r[2] * c2)
        p[1] = (c1 + y) - (r[3] * c0 + r[4] * c1 + r[5] * c2)
        p[2] = (c2 + z) - (r[6] * c0 + r[7] * c1 + r[8] * c2)
    else:
        u0, u1, u2 = x - c0, y - c1, z - c2
        p[0] = r[0] * u0 + r[1] * u1 + r[2] * u2 + c0
        p[1] = r[3] * u0 + r[4] * u1 + r[5] * u2 + c1
        p[2] = r[6] * u0 + r[7] * u1 + r[8] * u2 + c2


@njit(
    "void(float64[::1], float64[:, ::1], int64, boolean, float64, float64, float64, float64[:, ::1])",
    cache=True,
    nogil=True,
)
def igm_batch(
    C: NDArray, P: NDArray, conv: int, fixed: bool, c0: float, c1: float, c2: float, out: NDArray
) -> None:
    """Joint values ``out`` (N, 9) [m] of poses ``P`` (N, 6) [m, rad] (convention code ``conv``:
    0 thesis, 1 smaract; pivot ``c`` [m] at home, ``fixed`` or relative)."""
    r = np.empty(9)
    p = np.empty(3)
    for n in range(P.shape[0]):
        _motion(P, n, conv, fixed, c0, c1, c2, r, p)
        for i in range(3):
            v0, v1, v2 = C[_C_V + 3 * i], C[_C_V + 3 * i + 1], C[_C_V + 3 * i + 2]
            w0 = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - C[_C_P0 + 3 * i]
            w1 = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - C[_C_P0 + 3 * i + 1]
            w2 = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - C[_C_P0 + 3 * i + 2]
            m = _C_M + 9 * i
            out[n, 3 * i] = C[m] * w0 + C[m + 1] * w1 + C[m + 2] * w2
            out[n, 3 * i + 1] = C[m + 3] * w0 + C[m + 4] * w1 + C[m + 5] * w2
            out[n, 3 * i + 2] = C[m + 6] * w0 + C[m + 7] * w1 + C[m + 8] * w2


@njit(
    "void(float64[::1], float64[:, ::1], int64, boolean, float64, float64, float64, float64[:, ::1])",
    cache=True,
    nogil=True,
)
def rotule_offsets_batch(
    C: NDArray, P: NDArray, conv: int, fixed: bool, c0: float, c1: float, c2: float, out: NDArray
) -> None:
    """Offsets ``rho`` ``out`` (N, 9) [m], legs row-major, from each pose's reference point
    (its pivot where it is now: ``c + t`` relative, ``c`` fixed) to the rotules
    (:func:`smarpod_pin.velocity.rotule_offsets`)."""
    r = np.empty(9)
    p = np.empty(3)
    for n in range(P.shape[0]):
        _motion(P, n, conv, fixed, c0, c1, c2, r, p)
        if fixed:
            k0, k1, k2 = c0, c1, c2
        else:
            k0, k1, k2 = c0 + P[n, 0], c1 + P[n, 1], c2 + P[n, 2]
        for i in range(3):
            v0, v1, v2 = C[_C_V + 3 * i], C[_C_V + 3 * i + 1], C[_C_V + 3 * i + 2]
            out[n, 3 * i] = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - k0
            out[n, 3 * i + 1] = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - k1
            out[n, 3 * i + 2] = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - k2


@njit(
    "void(float64[::1], float64[:, ::1], int64, boolean, float64, float64, float64, float64[:, :, :, ::1])",
    cache=True,
    nogil=True,
)
def jacobian_batch(
    C: NDArray, P: NDArray, conv: int, fixed: bool, c0: float, c1: float, c2: float, out: NDArray
) -> None:
    """Joint-rate rows ``out`` (N, 3, 3, 6) of poses ``P`` (N, 6)
    (:func:`smarpod_pin.velocity.joint_rate_matrices` of the rotule offsets)."""
    r = np.empty(9)
    p = np.empty(3)
    for n in range(P.shape[0]):
        _motion(P, n, conv, fixed, c0, c1, c2, r, p)
        if fixed:
            k0, k1, k2 = c0, c1, c2
        else:
            k0, k1, k2 = c0 + P[n, 0], c1 + P[n, 1], c2 + P[n, 2]
        for i in range(3):
            v0, v1, v2 = C[_C_V + 3 * i], C[_C_V + 3 * i + 1], C[_C_V + 3 * i + 2]
            h0 = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - k0
            h1 = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - k1
            h2 = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - k2
            for k in range(3):
                m = _C_M + 9 * i + 3 * k
                m0, m1, m2 = C[m], C[m + 1], C[m + 2]
                g = out[n, i, k]
                g[0], g[1], g[2] = m0, m1, m2
                g[3] = h1 * m2 - h2 * m1
                g[4] = h2 * m0 - h0 * m2
                g[5] = h0 * m1 - h1 * m0
