r"""Compiled kernel (numba) of the DGM fast path: Newton in the passive values and the pose.

The same arithmetic as the plain-float Python path, operation for operation
(:meth:`~smarpod_pin.dgm.equations.DGMEquations.lines`,
:meth:`~smarpod_pin.dgm.equations.DGMEquations.coefficients`,
:func:`smarpod_pin.dgm.newton.newton`, :func:`smarpod_pin.dgm.placement.result`,
:meth:`~smarpod_pin.dgm.result.ResultFrame.pose_of` and :func:`smarpod_pin.rotations.matrix`),
compiled by numba without fast-math (IEEE operations in the written order, no FMA
contraction) and cached on disk (``cache=True``: later processes load the machine
code from ``__pycache__``). Entry points:

- :func:`track`, the whole warm DGM in one call: the checks of the six actuator
  values, the line origins :math:`b_i = p_{0,i} + a_{r,i} q_{r,i} + a_{t,i} q_{t,i}`
  [m], Newton on the distance errors

  .. math:: e_{ij}(s) = \frac{\lVert b_i + s_i u_i - b_j - s_j u_j\rVert^2 - d_{ij}^2}{2 d_{ij}}
            \quad [m],

  the placement :math:`R_J = F(P_A, P_B, P_C) F(v_A, v_B, v_C)^\top`,
  :math:`t_J = \bar P - R_J \bar v`, its closure residual [m], feasibility, mode
  code, and the pose in the requested convention and pivot with its rotation
  matrix, all written into one float vector (layout ``OUT_*``) from which the
  Python wrapper builds the result;
- :func:`newton`: Newton alone, from line origins and a start;
- :func:`result`: the placement, residual, feasibility and mode at given passive
  values (every assembly mode of :mod:`smarpod_pin.dgm.modes` goes through it).

The constants of the robot come in one vector ``K`` (layout ``K_*``, :func:`constants`),
so one compiled kernel serves every geometry (nominal or calibrated).

Why: a warm call is a few hundred float operations, tens of ns each in CPython and
about a ns here; what remains is numba's call overhead (about 0.5 us).
``benchmarks/bench_dgm.py`` prints the figures of both paths.

Importing this module requires numba (``ImportError`` otherwise);
:class:`~smarpod_pin.dgm.solver.DGMSolver` then keeps its Python path, which gives the
same results (tested to 1e-15 m).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from . import newton as _newton_module
from .equations import kernel_constants as constants  # noqa: F401 - the kernel's API
from .kernel_layout import (  # noqa: F401 - the kernel's API
    CERT_MARGIN,
    CONVENTIONS,
    K_AR,
    K_AT,
    K_CJ,
    K_COS_TILT,
    K_D2,
    K_E0,
    K_FH,
    K_FLOOR,
    K_HI,
    K_HOME_ID,
    K_HR,
    K_INV2D,
    K_JP_ID,
    K_JRP,
    K_JTP,
    K_LIP,
    K_LO,
    K_P0,
    K_PHI,
    K_PLO,
    K_SIZE,
    K_TOP,
    K_U,
    K_UIJ,
    K_UU,
    K_V,
    LINE_SEARCH,
    MAX_ITER,
    NON_FINITE,
    OK,
    OUT_CERT,
    OUT_ERR,
    OUT_FEASIBLE,
    OUT_ITER,
    OUT_JOINTS,
    OUT_MODE,
    OUT_OF_TRAVEL,
    OUT_PLATFORM,
    OUT_POSE,
    OUT_POSE_R,
    OUT_RESIDUAL,
    OUT_SIZE,
    SIGMA_ITER,
    SINGULAR,
)


@njit(cache=True, inline="always")
def _errors(g: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """The three scaled distance errors at ``(x, y, z)`` and their max-norm [m] (as the Python path).

    ``g = (c0..c8, uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA)``: the pair coefficients and constants.
    """
    c0, c1, c2, c3, c4, c5, c6, c7, c8, uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA = g
    e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
    e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
    e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
    err = abs(e0)
    if abs(e1) > err:
        err = abs(e1)
    if abs(e2) > err:
        err = abs(e2)
    return e0, e1, e2, err


@njit(cache=True, inline="always")
def _jacobian(g: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, ...]:
    """The six non-zero entries ``(a0, b0, a1, b1, a2, b2)`` of the Jacobian of the errors at ``(x, y, z)``.

    Row ``k`` of the pair ``(i, j)``: :math:`\\partial e_k/\\partial s_i = a_k`,
    :math:`\\partial e_k/\\partial s_j = b_k` (``g`` as in :func:`_errors`).
    """
    _, c1, c2, _, c4, c5, _, c7, c8, uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA = g
    a0 = 2.0 * (c1 + x * uA - y * kAB) * iAB
    b0 = 2.0 * (-c2 + y * uB - x * kAB) * iAB
    a1 = 2.0 * (c4 + y * uB - z * kBC) * iBC
    b1 = 2.0 * (-c5 + z * uC - y * kBC) * iBC
    a2 = 2.0 * (c7 + z * uC - x * kCA) * iCA
    b2 = 2.0 * (-c8 + x * uA - z * kCA) * iCA
    return a0, b0, a1, b1, a2, b2


@njit(cache=True)
def _newton(
    K: NDArray, c0: float, c1: float, c2: float, c3: float, c4: float, c5: float, c6: float, c7: float,
    c8: float, x: float, y: float, z: float, tol: float, max_iter: int,
) -> tuple[float, float, float, int, float, int]:
    """Newton of :meth:`DGMSolver.newton`: returns ``(x, y, z, iterations, max|e|, status)``."""
    uA, uB, uC = K[K_UU], K[K_UU + 1], K[K_UU + 2]
    kAB, kBC, kCA = K[K_UIJ], K[K_UIJ + 1], K[K_UIJ + 2]
    iAB, iBC, iCA = K[K_INV2D], K[K_INV2D + 1], K[K_INV2D + 2]
    floor = K[K_FLOOR]
    g = (c0, c1, c2, c3, c4, c5, c6, c7, c8, uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA)
    e0, e1, e2, err = _errors(g, x, y, z)
    it = 0
    while err > tol:
        if it >= max_iter:
            return x, y, z, it, err, MAX_ITER
        it += 1
        a0, b0, a1, b1, a2, b2 = _jacobian(g, x, y, z)
        det = a0 * a1 * a2 + b0 * b1 * b2
        if det == 0.0 or not math.isfinite(det):
            return x, y, z, it, err, SINGULAR
        r0, r1, r2 = -e0, -e1, -e2
        t = r1 * a2 - b1 * r2
        dx = (r0 * a1 * a2 - b0 * t) / det
        dy = (a0 * t + r0 * b1 * b2) / det
        dz = (a0 * a1 * r2 + b0 * b2 * r1 - r0 * a1 * b2) / det
        step = abs(dx)
        if abs(dy) > step:
            step = abs(dy)
        if abs(dz) > step:
            step = abs(dz)
        if step <= floor:
            x, y, z = x + dx, y + dy, z + dz
            e0, e1, e2, err = _errors(g, x, y, z)
            break
        merit = e0 * e0 + e1 * e1 + e2 * e2
        lam = 1.0
        found = False
        nx, ny, nz, f0, f1, f2, ferr = x, y, z, e0, e1, e2, err
        for _ in range(30):
            nx, ny, nz = x + lam * dx, y + lam * dy, z + lam * dz
            f0, f1, f2, ferr = _errors(g, nx, ny, nz)
            if f0 * f0 + f1 * f1 + f2 * f2 <= merit:
                found = True
                break
            lam *= 0.5
        if not found:
            return x, y, z, it, err, LINE_SEARCH
        x, y, z, e0, e1, e2, err = nx, ny, nz, f0, f1, f2, ferr
    return x, y, z, it, err, OK

#: :func:`smarpod_pin.dgm.newton.certificate` compiled: the Python path's test, operation for operation.
_certificate = njit(cache=True)(_newton_module.certificate)


@njit(cache=True, inline="always")
def _certified(
    K: NDArray, c0: float, c1: float, c2: float, c3: float, c4: float, c5: float, c6: float, c7: float,
    c8: float, x0: float, y0: float, z0: float, x: float, y: float, z: float,
) -> bool:
    """Whether the root ``(x, y, z)`` [m] is provably the nearest real root to the start
    (:func:`smarpod_pin.dgm.newton.certificate`, where the test is derived), with ``K``'s constants."""
    return _certificate(
        c0, c1, c2, c3, c4, c5, c6, c7, c8, K[K_UU], K[K_UU + 1], K[K_UU + 2], K[K_UIJ], K[K_UIJ + 1],
        K[K_UIJ + 2], K[K_INV2D], K[K_INV2D + 1], K[K_INV2D + 2], K[K_LIP], x0, y0, z0, x, y, z,
    )


@njit(cache=True)
def _coefficients(
    K: NDArray, b0: float, b1: float, b2: float, b3: float, b4: float, b5: float, b6: float, b7: float,
    b8: float,
) -> tuple[float, ...]:
    """:meth:`DGMSolver.coefficients`: per pair ``(|w|^2 - d^2, w.u_i, w.u_j)``, ``w = b_i - b_j``."""
    u = K[K_U : K_U + 9]
    # (A, B)
    w0, w1, w2 = b0 - b3, b1 - b4, b2 - b5
    c0 = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2]
    c1 = w0 * u[0] + w1 * u[1] + w2 * u[2]
    c2 = w0 * u[3] + w1 * u[4] + w2 * u[5]
    # (B, C)
    w0, w1, w2 = b3 - b6, b4 - b7, b5 - b8
    c3 = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2 + 1]
    c4 = w0 * u[3] + w1 * u[4] + w2 * u[5]
    c5 = w0 * u[6] + w1 * u[7] + w2 * u[8]
    # (C, A)
    w0, w1, w2 = b6 - b0, b7 - b1, b8 - b2
    c6 = w0 * w0 + w1 * w1 + w2 * w2 - K[K_D2 + 2]
    c7 = w0 * u[6] + w1 * u[7] + w2 * u[8]
    c8 = w0 * u[0] + w1 * u[1] + w2 * u[2]
    return c0, c1, c2, c3, c4, c5, c6, c7, c8


@njit(
    "Tuple((float64, float64, float64, int64, float64, int64))(float64[::1], float64, float64, float64,"
    " float64, float64, float64, float64, float64, float64, float64, float64, float64, float64, int64)",
    cache=True,
)
def newton(
    K: NDArray, b0: float, b1: float, b2: float, b3: float, b4: float, b5: float, b6: float, b7: float,
    b8: float, x: float, y: float, z: float, tol: float, max_iter: int,
) -> tuple[float, float, float, int, float, int]:
    """Newton from passive values ``(x, y, z)`` [m] for line origins ``b`` (9 floats) [m].

    Returns:
        ``(s_A, s_B, s_C, iterations, max |e|, status)`` (status :data:`OK` or a failure code).
    """
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = _coefficients(K, b0, b1, b2, b3, b4, b5, b6, b7, b8)
    return _newton(K, c0, c1, c2, c3, c4, c5, c6, c7, c8, x, y, z, tol, max_iter)


@njit(cache=True)
def _frame(
    a0: float, a1: float, a2: float, b0: float, b1: float, b2: float, c0: float, c1: float, c2: float
) -> tuple[float, ...]:
    """:func:`smarpod_pin.rotations.triangle_frame`: columns e1, e2, n of triangle abc, row-major."""
    x0, x1, x2 = b0 - a0, b1 - a1, b2 - a2
    y0, y1, y2 = c0 - a0, c1 - a1, c2 - a2
    k = 1.0 / math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * k, x1 * k, x2 * k
    n0, n1, n2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    k = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 * k, n1 * k, n2 * k
    m0, m1, m2 = n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0
    return x0, m0, n0, x1, m1, n1, x2, m2, n2


@njit(cache=True)
def _result(K: NDArray, b: NDArray, sA: float, sB: float, sC: float, out: NDArray) -> None:
    """:meth:`DGMSolver.result` into ``out``: placement, residual, feasibility, mode."""
    u = K[K_U : K_U + 9]
    a0, a1, a2 = b[0] + sA * u[0], b[1] + sA * u[1], b[2] + sA * u[2]
    q0, q1, q2 = b[3] + sB * u[3], b[4] + sB * u[4], b[5] + sB * u[5]
    p0, p1, p2 = b[6] + sC * u[6], b[7] + sC * u[7], b[8] + sC * u[8]
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = _frame(a0, a1, a2, q0, q1, q2, p0, p1, p2)
    h = K[K_FH : K_FH + 9]
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]
    r00 = f00 * h00 + f01 * h01 + f02 * h02
    r01 = f00 * h10 + f01 * h11 + f02 * h12
    r02 = f00 * h20 + f01 * h21 + f02 * h22
    r10 = f10 * h00 + f11 * h01 + f12 * h02
    r11 = f10 * h10 + f11 * h11 + f12 * h12
    r12 = f10 * h20 + f11 * h21 + f12 * h22
    r20 = f20 * h00 + f21 * h01 + f22 * h02
    r21 = f20 * h10 + f21 * h11 + f22 * h12
    r22 = f20 * h20 + f21 * h21 + f22 * h22
    g0, g1, g2 = K[K_CJ], K[K_CJ + 1], K[K_CJ + 2]
    t0 = (a0 + q0 + p0) / 3.0 - (r00 * g0 + r01 * g1 + r02 * g2)
    t1 = (a1 + q1 + p1) / 3.0 - (r10 * g0 + r11 * g1 + r12 * g2)
    t2 = (a2 + q2 + p2) / 3.0 - (r20 * g0 + r21 * g1 + r22 * g2)
    res = 0.0
    for i in range(3):
        x, y, z = K[K_V + 3 * i], K[K_V + 3 * i + 1], K[K_V + 3 * i + 2]
        if i == 0:
            P0, P1, P2 = a0, a1, a2
        elif i == 1:
            P0, P1, P2 = q0, q1, q2
        else:
            P0, P1, P2 = p0, p1, p2
        e0 = r00 * x + r01 * y + r02 * z + t0 - P0
        e1 = r10 * x + r11 * y + r12 * z + t1 - P1
        e2 = r20 * x + r21 * y + r22 * z + t2 - P2
        sq = e0 * e0 + e1 * e1 + e2 * e2
        if sq > res:
            res = sq
    out[OUT_RESIDUAL] = math.sqrt(res)
    # Platform frame P in B: oMP = oMj * jMP.
    R = out[OUT_PLATFORM : OUT_PLATFORM + 9]
    tP = out[OUT_PLATFORM + 9 : OUT_PLATFORM + 12]
    RJ = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    if K[K_JP_ID] == 1.0:
        for k in range(9):
            R[k] = RJ[k]
        tP[0], tP[1], tP[2] = t0, t1, t2
    else:
        jR = K[K_JRP : K_JRP + 9]
        jt = K[K_JTP : K_JTP + 3]
        tJ = (t0, t1, t2)
        for i in range(3):
            for j in range(3):
                R[3 * i + j] = RJ[3 * i] * jR[j] + RJ[3 * i + 1] * jR[3 + j] + RJ[3 * i + 2] * jR[6 + j]
            tP[i] = RJ[3 * i] * jt[0] + RJ[3 * i + 1] * jt[1] + RJ[3 * i + 2] * jt[2] + tJ[i]
    hR = K[K_HR : K_HR + 9]
    Rzz = R[6] * hR[6] + R[7] * hR[7] + R[8] * hR[8]
    top = K[K_TOP]
    feasible = (
        K[K_PLO] <= sA <= K[K_PHI] and K[K_PLO + 1] <= sB <= K[K_PHI + 1]
        and K[K_PLO + 2] <= sC <= K[K_PHI + 2]
        and Rzz >= K[K_COS_TILT] and a2 > top and q2 > top and p2 > top
    )
    out[OUT_FEASIBLE] = 1.0 if feasible else 0.0
    e0, e1, e2 = tP[0], tP[1], tP[2]
    mode = 0
    if (a0 - e0) * u[0] + (a1 - e1) * u[1] + (a2 - e2) * u[2] > 0.0:
        mode += 1
    if (q0 - e0) * u[3] + (q1 - e1) * u[4] + (q2 - e2) * u[5] > 0.0:
        mode += 2
    if (p0 - e0) * u[6] + (p1 - e1) * u[7] + (p2 - e2) * u[8] > 0.0:
        mode += 4
    out[OUT_MODE] = mode


@njit(
    "void(float64[::1], float64, float64, float64, float64, float64, float64, float64, float64, float64,"
    " float64, float64, float64, float64[::1])",
    cache=True,
)
def result(
    K: NDArray, b0: float, b1: float, b2: float, b3: float, b4: float, b5: float, b6: float, b7: float,
    b8: float, sA: float, sB: float, sC: float, out: NDArray,
) -> None:
    """:meth:`DGMSolver.result` at passive values ``s`` [m] for line origins ``b`` [m], into ``out``.

    Writes ``OUT_PLATFORM``, ``OUT_RESIDUAL``, ``OUT_FEASIBLE`` and ``OUT_MODE``.
    """
    b = np.empty(9)
    b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8] = b0, b1, b2, b3, b4, b5, b6, b7, b8
    _result(K, b, sA, sB, sC, out)


@njit(cache=True)
def _pose(K: NDArray, out: NDArray, conv: int, fixed: bool, k0: float, k1: float, k2: float) -> None:
    """:meth:`DGMSolver.pose_of` and :func:`smarpod_pin.rotations.matrix` into ``out``."""
    RP = out[OUT_PLATFORM : OUT_PLATFORM + 9]
    tP = out[OUT_PLATFORM + 9 : OUT_PLATFORM + 12]
    M = np.empty(9)
    if K[K_HOME_ID] == 1.0:
        for k in range(9):
            M[k] = RP[k]
    else:  # R = R_P R_h^T
        hR = K[K_HR : K_HR + 9]
        for i in range(3):
            for j in range(3):
                M[3 * i + j] = (
                    RP[3 * i] * hR[3 * j] + RP[3 * i + 1] * hR[3 * j + 1] + RP[3 * i + 2] * hR[3 * j + 2]
                )
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8]
    e0, e1, e2 = K[K_E0], K[K_E0 + 1], K[K_E0 + 2]
    p0 = tP[0] - (m00 * e0 + m01 * e1 + m02 * e2)
    p1 = tP[1] - (m10 * e0 + m11 * e1 + m12 * e2)
    p2 = tP[2] - (m20 * e0 + m21 * e1 + m22 * e2)
    if not fixed:  # t = p - c + R c
        x = p0 - k0 + m00 * k0 + m01 * k1 + m02 * k2
        y = p1 - k1 + m10 * k0 + m11 * k1 + m12 * k2
        z = p2 - k2 + m20 * k0 + m21 * k1 + m22 * k2
    else:  # t = R^T (p - c) + c
        d0, d1, d2 = p0 - k0, p1 - k1, p2 - k2
        x = m00 * d0 + m10 * d1 + m20 * d2 + k0
        y = m01 * d0 + m11 * d1 + m21 * d2 + k1
        z = m02 * d0 + m12 * d1 + m22 * d2 + k2
    if conv == 0:
        v = M[2]
        rx = math.atan2(-M[5], M[8])
    else:
        v = -M[6]
        rx = math.atan2(M[7], M[8])
    v = v if v < 1.0 else 1.0  # max(-1, min(1, v)) with Python's NaN semantics
    v = v if v > -1.0 else -1.0
    ry = math.asin(v)
    rz = math.atan2(-M[1], M[0]) if conv == 0 else math.atan2(M[3], M[0])
    o = OUT_POSE
    out[o], out[o + 1], out[o + 2], out[o + 3], out[o + 4], out[o + 5] = x, y, z, rx, ry, rz
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    R = out[OUT_POSE_R : OUT_POSE_R + 9]
    if conv == 0:
        R[0], R[1], R[2] = cy * cz, -cy * sz, sy
        R[3], R[4], R[5] = cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy
        R[6], R[7], R[8] = sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy
    else:
        R[0], R[1], R[2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
        R[3], R[4], R[5] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
        R[6], R[7], R[8] = -sy, cy * sx, cy * cx


@njit(cache=True)
def _track(
    K: NDArray, qa: NDArray, x: float, y: float, z: float, tol: float, max_iter: int, check_travel: bool,
    conv: int, fixed: bool, k0: float, k1: float, k2: float, out: NDArray,
) -> int:
    """:func:`track` (the body, shared with :func:`track_batch`)."""
    for k in range(6):
        if not math.isfinite(qa[k]):
            return NON_FINITE
    if check_travel:
        for k in range(6):
            if qa[k] < K[K_LO + k] or qa[k] > K[K_HI + k]:
                return OUT_OF_TRAVEL
    b = np.empty(9)
    for i in range(3):
        qr, qt = qa[2 * i], qa[2 * i + 1]
        for c in range(3):
            k = 3 * i + c
            b[k] = K[K_P0 + k] + K[K_AR + k] * qr + K[K_AT + k] * qt
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = _coefficients(
        K, b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8]
    )
    sA, sB, sC, it, err, status = _newton(K, c0, c1, c2, c3, c4, c5, c6, c7, c8, x, y, z, tol, max_iter)
    out[OUT_ITER] = it
    out[OUT_ERR] = err
    if status != OK:
        return status
    cert = _certified(K, c0, c1, c2, c3, c4, c5, c6, c7, c8, x, y, z, sA, sB, sC)
    out[OUT_CERT] = 1.0 if cert else 0.0
    j = OUT_JOINTS
    out[j], out[j + 1], out[j + 2] = qa[0], qa[1], sA
    out[j + 3], out[j + 4], out[j + 5] = qa[2], qa[3], sB
    out[j + 6], out[j + 7], out[j + 8] = qa[4], qa[5], sC
    _result(K, b, sA, sB, sC, out)
    _pose(K, out, conv, fixed, k0, k1, k2)
    return OK


@njit(
    "int64(float64[::1], float64[:], float64, float64, float64, float64, int64, boolean, int64, boolean,"
    " float64, float64, float64, float64[::1])",
    cache=True,
)
def track(
    K: NDArray, qa: NDArray, x: float, y: float, z: float, tol: float, max_iter: int, check_travel: bool,
    conv: int, fixed: bool, k0: float, k1: float, k2: float, out: NDArray,
) -> int:
    """The warm DGM for actuators ``qa`` (6,) [m] from passive values ``(x, y, z)`` [m].

    Args:
        K: Constants (layout ``K_*``, :func:`constants`).
        qa: Actuator values (6,) [m], A radial, A tangential, B ..., C ...
        x, y, z: Start of Newton (passive values) [m].
        tol, max_iter: Stopping rule of Newton.
        check_travel: Check the actuator travel.
        conv: Convention code (:data:`CONVENTIONS`).
        fixed: ``True`` for the ``"fixed"`` pivot mode, ``False`` for ``"relative"``.
        k0, k1, k2: The pivot [m] (``E`` at home when the pose has none).
        out: Output (:data:`OUT_SIZE`,), layout ``OUT_*``.

    Returns:
        Status: :data:`OK`, an input failure (:data:`NON_FINITE`, :data:`OUT_OF_TRAVEL`:
        nothing else written) or a Newton failure (``out[OUT_ITER]``, ``out[OUT_ERR]`` set).
        ``out[OUT_CERT]`` says whether the root is certified the nearest to the start.
    """
    return _track(K, qa, x, y, z, tol, max_iter, check_travel, conv, fixed, k0, k1, k2, out)


@njit(
    "void(float64[::1], float64[:, ::1], float64[:, ::1], float64, int64, int64, boolean,"
    " float64, float64, float64, float64[:, ::1], int64[::1])",
    cache=True,
    nogil=True,
)
def track_batch(
    K: NDArray, Q: NDArray, S0: NDArray, tol: float, max_iter: int, conv: int, fixed: bool,
    k0: float, k1: float, k2: float, out: NDArray, status: NDArray,
) -> None:
    """:func:`track` over N rows: actuators ``Q`` (N, 6) [m] (checked by the caller), starts
    ``S0`` (N, 3) [m], into ``out`` (N, :data:`OUT_SIZE`) and ``status`` (N,).

    One fused loop, without the GIL (``nogil``): threads may run disjoint row ranges.
    """
    for n in range(Q.shape[0]):
        status[n] = _track(
            K, Q[n], S0[n, 0], S0[n, 1], S0[n, 2], tol, max_iter, False, conv, fixed, k0, k1, k2, out[n]
        )


@njit(
    "void(float64[::1], float64[:, ::1], float64[:, ::1], int64, boolean, float64, float64, float64,"
    " float64[:, ::1])",
    cache=True,
    nogil=True,
)
def result_batch(
    K: NDArray, Q: NDArray, S: NDArray, conv: int, fixed: bool, k0: float, k1: float, k2: float,
    out: NDArray,
) -> None:
    """:func:`result` and the pose over N rows: actuators ``Q`` (N, 6), passive values ``S``
    (N, 3) [m], into ``out`` (N, :data:`OUT_SIZE`) (joints, placement, residual,
    feasibility, mode, pose)."""
    b = np.empty(9)
    for n in range(Q.shape[0]):
        qa, o = Q[n], out[n]
        for i in range(3):
            qr, qt = qa[2 * i], qa[2 * i + 1]
            for c in range(3):
                k = 3 * i + c
                b[k] = K[K_P0 + k] + K[K_AR + k] * qr + K[K_AT + k] * qt
        sA, sB, sC = S[n, 0], S[n, 1], S[n, 2]
        j = OUT_JOINTS
        o[j], o[j + 1], o[j + 2] = qa[0], qa[1], sA
        o[j + 3], o[j + 4], o[j + 5] = qa[2], qa[3], sB
        o[j + 6], o[j + 7], o[j + 8] = qa[4], qa[5], sC
        _result(K, b, sA, sB, sC, o)
        _pose(K, o, conv, fixed, k0, k1, k2)
