r"""Compiled loops (numba) of the batch IGM, Jacobians and singularity measures over N poses.

One fused loop per pose: the rotation from the angles (:func:`smarpod_pin.rotations.matrix`),
the rigid motion (:func:`smarpod_pin.pose.motion_translations`), the rotule points
:math:`R v_i + p`, and then either the joints
:math:`q_i = M_i^{-1}(R v_i + p - p_{0,i})` (:meth:`~smarpod_pin.leg_maps.LegAffineMaps.joints`)
or the joint-rate rows :math:`[m_{ik}^\top, (\rho_i \times m_{ik})^\top]` with
:math:`\rho_i = R v_i + p - c` (:func:`smarpod_pin.velocity.joint_rate_matrices`). Each
float operation is the numpy path's, in its order (numba compiles without fast-math and
fuses no products into FMAs; the trigonometry is the C library's, which numpy's
``sin``/``cos`` equal on the machines tested), so both paths give the same floats; the
tests compare them bitwise. The exception: the singular values of the singularity
measures, by one-sided Jacobi here and by LAPACK in the numpy path (equal to rounding).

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

#: One-sided Jacobi (:func:`_singular_values`): a pair of columns counts as orthogonal when
#: :math:`|a_i\cdot a_j| \le` SKIP :math:`\lVert a_i\rVert \lVert a_j\rVert` (about 4.5 ulp).
JACOBI_SKIP = 1e-15
#: Sweep cap (6 x 6 matrices converge in 5 to 6 sweeps; measured).
JACOBI_MAX_SWEEPS = 30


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


@njit(cache=True, inline="always")
def _offsets(
    C: NDArray, P: NDArray, n: int, fixed: bool, c0: float, c1: float, c2: float, r: NDArray, p: NDArray,
    h: NDArray,
) -> None:
    """Rotule offsets ``h`` (9,) [m] of pose ``n`` from its reference point (``c + t`` relative, ``c``
    fixed): :math:`\\rho_i = R v_i + p - c_{ref}` (:func:`smarpod_pin.velocity.rotule_offsets`)."""
    if fixed:
        k0, k1, k2 = c0, c1, c2
    else:
        k0, k1, k2 = c0 + P[n, 0], c1 + P[n, 1], c2 + P[n, 2]
    for i in range(3):
        v0, v1, v2 = C[_C_V + 3 * i], C[_C_V + 3 * i + 1], C[_C_V + 3 * i + 2]
        h[3 * i] = r[0] * v0 + r[1] * v1 + r[2] * v2 + p[0] - k0
        h[3 * i + 1] = r[3] * v0 + r[4] * v1 + r[5] * v2 + p[1] - k1
        h[3 * i + 2] = r[6] * v0 + r[7] * v1 + r[8] * v2 + p[2] - k2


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
        _offsets(C, P, n, fixed, c0, c1, c2, r, p, out[n])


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
    h = np.empty(9)
    for n in range(P.shape[0]):
        _motion(P, n, conv, fixed, c0, c1, c2, r, p)
        _offsets(C, P, n, fixed, c0, c1, c2, r, p, h)
        for i in range(3):
            h0, h1, h2 = h[3 * i], h[3 * i + 1], h[3 * i + 2]
            for k in range(3):
                m = _C_M + 9 * i + 3 * k
                m0, m1, m2 = C[m], C[m + 1], C[m + 2]
                g = out[n, i, k]
                g[0], g[1], g[2] = m0, m1, m2
                g[3] = h1 * m2 - h2 * m1
                g[4] = h2 * m0 - h0 * m2
                g[5] = h0 * m1 - h1 * m0


@njit(cache=True)
def _singular_values(A: NDArray, sv: NDArray) -> None:
    r"""Singular values of one square ``A`` (rotated in place) into ``sv``, by one-sided Jacobi.

    Hestenes' method: for each pair of columns :math:`i < j`, with :math:`\alpha = a_i\cdot a_i`,
    :math:`\beta = a_j\cdot a_j`, :math:`\gamma = a_i\cdot a_j`, unless they are
    orthogonal (:data:`JACOBI_SKIP`), rotate them by :math:`\zeta = (\beta - \alpha)/(2\gamma)`,
    :math:`t = \mathrm{sign}(\zeta)/(|\zeta| + \sqrt{1 + \zeta^2})`, :math:`c = 1/\sqrt{1 + t^2}`,
    :math:`s = c t`: :math:`(a_i, a_j) \leftarrow (c a_i - s a_j, s a_i + c a_j)`; sweep until
    none rotates; the singular values are the column norms. High relative accuracy, also
    for the smallest one near a singularity (no :math:`A^\top A` is formed).
    """
    n = A.shape[0]
    skip = JACOBI_SKIP
    for _ in range(JACOBI_MAX_SWEEPS):
        rotated = False
        for i in range(n - 1):
            for j in range(i + 1, n):
                a = A[0, i] * A[0, i]
                b = A[0, j] * A[0, j]
                g = A[0, i] * A[0, j]
                for k in range(1, n):
                    a = a + A[k, i] * A[k, i]
                    b = b + A[k, j] * A[k, j]
                    g = g + A[k, i] * A[k, j]
                if abs(g) <= skip * math.sqrt(a * b) or g == 0.0:
                    continue
                rotated = True
                z = (b - a) / (2.0 * g)
                t = (1.0 if z >= 0.0 else -1.0) / (abs(z) + math.sqrt(1.0 + z * z))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for k in range(n):
                    x, y = A[k, i], A[k, j]
                    A[k, i] = c * x - s * y
                    A[k, j] = s * x + c * y
        if not rotated:
            break
    for i in range(n):
        q = A[0, i] * A[0, i]
        for k in range(1, n):
            q = q + A[k, i] * A[k, i]
        sv[i] = math.sqrt(q)


@njit(
    "void(float64[::1], float64[::1], float64[:, ::1], int64, boolean, float64, float64, float64, float64,"
    " float64[:, ::1])",
    cache=True,
    nogil=True,
)
def measures_batch(
    C: NDArray, NR: NDArray, P: NDArray, conv: int, fixed: bool, c0: float, c1: float, c2: float,
    inv_length: float, out: NDArray,
) -> None:
    r"""Singularity measures of poses ``P`` (N, 6) into ``out`` (N, 3): :math:`\sigma_{min}(A_L)`,
    :math:`\sigma_{max}(J_L)`, :math:`\sigma_{min}(J_L)`.

    ``NR`` (18,): the slide normals :math:`N_{ik}` (3 legs x 2 x 3, row-major,
    :func:`smarpod_pin.singularity.slide_normals`); ``inv_length``: :math:`1/L` [1/m].
    Rows of :math:`A_L`: :math:`[N_{ik},\ (\rho_i \times N_{ik})/L]`; of :math:`J_L`:
    :math:`[m_{ik},\ (\rho_i \times m_{ik})/L]` for the two actuators (as
    :func:`smarpod_pin.singularity.gosselin_angeles`, :func:`smarpod_pin.velocity.joint_rate_matrices`
    and :func:`smarpod_pin.velocity.length_scaled`), singular values by one-sided Jacobi
    (:func:`_singular_values`).
    """
    r = np.empty(9)
    p = np.empty(3)
    A = np.empty((6, 6))
    J = np.empty((6, 6))
    sv = np.empty(6)
    h = np.empty(9)
    for n in range(P.shape[0]):
        _motion(P, n, conv, fixed, c0, c1, c2, r, p)
        _offsets(C, P, n, fixed, c0, c1, c2, r, p, h)
        for i in range(3):
            h0, h1, h2 = h[3 * i], h[3 * i + 1], h[3 * i + 2]
            for k in range(2):
                row = 2 * i + k
                e = 6 * i + 3 * k
                m0, m1, m2 = NR[e], NR[e + 1], NR[e + 2]
                A[row, 0], A[row, 1], A[row, 2] = m0 * 1.0, m1 * 1.0, m2 * 1.0
                A[row, 3] = (h1 * m2 - h2 * m1) * inv_length
                A[row, 4] = (h2 * m0 - h0 * m2) * inv_length
                A[row, 5] = (h0 * m1 - h1 * m0) * inv_length
                e = _C_M + 9 * i + 3 * k
                m0, m1, m2 = C[e], C[e + 1], C[e + 2]
                J[row, 0], J[row, 1], J[row, 2] = m0 * 1.0, m1 * 1.0, m2 * 1.0
                J[row, 3] = (h1 * m2 - h2 * m1) * inv_length
                J[row, 4] = (h2 * m0 - h0 * m2) * inv_length
                J[row, 5] = (h0 * m1 - h1 * m0) * inv_length
        _singular_values(A, sv)
        lo = sv[0]
        for i in range(1, 6):
            if sv[i] < lo:
                lo = sv[i]
        out[n, 0] = lo
        _singular_values(J, sv)
        lo, hi = sv[0], sv[0]
        for i in range(1, 6):
            if sv[i] < lo:
                lo = sv[i]
            if sv[i] > hi:
                hi = sv[i]
        out[n, 1] = hi
        out[n, 2] = lo
