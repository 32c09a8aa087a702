r"""The DGM kernel's arithmetic over N rows in numpy: the batch path without a C compiler.

:func:`track_rows` and :func:`result_rows` are ``track_batch`` of ``csrc/dgm.c``
and ``result_batch`` of ``csrc/dgm.c`` written with numpy arrays of N rows: the
same constants vector ``K`` (``constants`` of ``csrc/dgm.c``), the same
output layout (``OUT_*``), and every expression the kernel's, term for term and in the
same order, so each IEEE operation of a row is the kernel's (numpy's elementwise
``+ - * /`` and ``sqrt`` are correctly rounded, the C kernels are compiled without fast-math, neither
contracts products into FMAs). Newton's iterations, line search and stopping rule run
per row on the rows still active, so a row's iterates do not depend on the others.

The one difference is the trigonometry of the pose's angles: the kernel calls the C
library's ``atan2``, ``asin``, ``cos`` and ``sin``, numpy its own vectorised versions
(SIMD on AVX-512 machines), which may differ from the C library by an ulp. Everything
else (joints, placement, residual, feasibility, mode, iterations, certificate) is
bitwise the kernel's; the pose angles agree to rounding (tests/test_dgm_batch.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kernel_layout as lay


def _lines(K: NDArray, Q: NDArray) -> list[NDArray]:
    """Line origins ``b_k`` (9 arrays of N) [m] for actuators ``Q`` (N, 6)."""
    b = []
    for i in range(3):
        qr, qt = Q[:, 2 * i], Q[:, 2 * i + 1]
        for c in range(3):
            k = 3 * i + c
            b.append(K[lay.K_P0 + k] + K[lay.K_AR + k] * qr + K[lay.K_AT + k] * qt)
    return b


def _coefficients(K: NDArray, b: list[NDArray]) -> list[NDArray]:
    """The kernel's ``_coefficients`` over rows."""
    u = K[lay.K_U : lay.K_U + 9]
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    w0, w1, w2 = b0 - b3, b1 - b4, b2 - b5
    c0 = w0 * w0 + w1 * w1 + w2 * w2 - K[lay.K_D2]
    c1 = w0 * u[0] + w1 * u[1] + w2 * u[2]
    c2 = w0 * u[3] + w1 * u[4] + w2 * u[5]
    w0, w1, w2 = b3 - b6, b4 - b7, b5 - b8
    c3 = w0 * w0 + w1 * w1 + w2 * w2 - K[lay.K_D2 + 1]
    c4 = w0 * u[3] + w1 * u[4] + w2 * u[5]
    c5 = w0 * u[6] + w1 * u[7] + w2 * u[8]
    w0, w1, w2 = b6 - b0, b7 - b1, b8 - b2
    c6 = w0 * w0 + w1 * w1 + w2 * w2 - K[lay.K_D2 + 2]
    c7 = w0 * u[6] + w1 * u[7] + w2 * u[8]
    c8 = w0 * u[0] + w1 * u[1] + w2 * u[2]
    return [c0, c1, c2, c3, c4, c5, c6, c7, c8]


def _consts(K: NDArray) -> tuple[float, ...]:
    return (
        K[lay.K_UU], K[lay.K_UU + 1], K[lay.K_UU + 2], K[lay.K_UIJ], K[lay.K_UIJ + 1], K[lay.K_UIJ + 2],
        K[lay.K_INV2D], K[lay.K_INV2D + 1], K[lay.K_INV2D + 2],
    )


def _maxabs(e0: NDArray, e1: NDArray, e2: NDArray) -> NDArray:
    """``max(|e0|, |e1|, |e2|)`` with the kernel's comparisons (a NaN never replaces the running max)."""
    err = np.abs(e0)
    a = np.abs(e1)
    err = np.where(a > err, a, err)
    a = np.abs(e2)
    return np.where(a > err, a, err)


def _errors(K: NDArray, c: list[NDArray], x: NDArray, y: NDArray, z: NDArray) -> tuple[NDArray, ...]:
    """The kernel's ``_errors`` over rows: ``(e0, e1, e2, max|e|)``."""
    uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA = _consts(K)
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = c
    e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
    e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
    e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
    return e0, e1, e2, _maxabs(e0, e1, e2)


def _jacobian(K: NDArray, c: list[NDArray], x: NDArray, y: NDArray, z: NDArray) -> tuple[NDArray, ...]:
    """The six non-zero Jacobian entries ``(a0, b0, a1, b1, a2, b2)`` of the kernel's Newton."""
    uA, uB, uC, kAB, kBC, kCA, iAB, iBC, iCA = _consts(K)
    _, c1, c2, _, c4, c5, _, c7, c8 = c
    a0 = 2.0 * (c1 + x * uA - y * kAB) * iAB
    b0 = 2.0 * (-c2 + y * uB - x * kAB) * iAB
    a1 = 2.0 * (c4 + y * uB - z * kBC) * iBC
    b1 = 2.0 * (-c5 + z * uC - y * kBC) * iBC
    a2 = 2.0 * (c7 + z * uC - x * kCA) * iCA
    b2 = 2.0 * (-c8 + x * uA - z * kCA) * iCA
    return a0, b0, a1, b1, a2, b2


def _newton(
    K: NDArray, c: list[NDArray], x: NDArray, y: NDArray, z: NDArray, tol: float, max_iter: int
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """The kernel's ``_newton`` per row: ``(x, y, z, iterations, max|e|, status)``."""
    x, y, z = x.copy(), y.copy(), z.copy()
    n = x.shape[0]
    e0, e1, e2, err = _errors(K, c, x, y, z)
    it = np.zeros(n, dtype=np.int64)
    status = np.full(n, lay.OK, dtype=np.int64)
    active = err > tol
    floor = K[lay.K_FLOOR]
    while True:
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        out_of_iter = it[idx] >= max_iter
        if out_of_iter.any():
            status[idx[out_of_iter]] = lay.MAX_ITER
            active[idx[out_of_iter]] = False
            idx = idx[~out_of_iter]
            if idx.size == 0:
                break
        it[idx] += 1
        ci = [v[idx] for v in c]
        X, Y, Z = x[idx], y[idx], z[idx]
        a0, b0, a1, b1, a2, b2 = _jacobian(K, ci, X, Y, Z)
        det = a0 * a1 * a2 + b0 * b1 * b2
        singular = (det == 0.0) | ~np.isfinite(det)
        status[idx[singular]] = lay.SINGULAR
        active[idx[singular]] = False
        keep = ~singular
        idx, ci = idx[keep], [v[keep] for v in ci]
        X, Y, Z, det = X[keep], Y[keep], Z[keep], det[keep]
        a0, b0, a1, b1, a2, b2 = a0[keep], b0[keep], a1[keep], b1[keep], a2[keep], b2[keep]
        r0, r1, r2 = -e0[idx], -e1[idx], -e2[idx]
        t = r1 * a2 - b1 * r2
        dx = (r0 * a1 * a2 - b0 * t) / det
        dy = (a0 * t + r0 * b1 * b2) / det
        dz = (a0 * a1 * r2 + b0 * b2 * r1 - r0 * a1 * b2) / det
        step = _maxabs(dx, dy, dz)
        # A step at the rounding floor: take it and stop (converged at the floor).
        small = step <= floor
        if small.any():
            k = idx[small]
            x[k], y[k], z[k] = X[small] + dx[small], Y[small] + dy[small], Z[small] + dz[small]
            f = _errors(K, [v[small] for v in ci], x[k], y[k], z[k])
            e0[k], e1[k], e2[k], err[k] = f
            active[k] = False
        big = ~small
        idx, ci = idx[big], [v[big] for v in ci]
        X, Y, Z, dx, dy, dz = X[big], Y[big], Z[big], dx[big], dy[big], dz[big]
        merit = e0[idx] * e0[idx] + e1[idx] * e1[idx] + e2[idx] * e2[idx]
        lam = np.ones(idx.size)
        found = np.zeros(idx.size, dtype=bool)
        nx, ny, nz = X.copy(), Y.copy(), Z.copy()
        f0, f1, f2, ferr = e0[idx].copy(), e1[idx].copy(), e2[idx].copy(), err[idx].copy()
        for _ in range(30):
            s = np.flatnonzero(~found)
            if s.size == 0:
                break
            tx, ty, tz = X[s] + lam[s] * dx[s], Y[s] + lam[s] * dy[s], Z[s] + lam[s] * dz[s]
            g0, g1, g2, gerr = _errors(K, [v[s] for v in ci], tx, ty, tz)
            nx[s], ny[s], nz[s], f0[s], f1[s], f2[s], ferr[s] = tx, ty, tz, g0, g1, g2, gerr
            ok = g0 * g0 + g1 * g1 + g2 * g2 <= merit[s]
            found[s[ok]] = True
            lam[s[~ok]] *= 0.5
        failed = ~found
        status[idx[failed]] = lay.LINE_SEARCH
        active[idx[failed]] = False
        k, w = idx[found], found
        x[k], y[k], z[k] = nx[w], ny[w], nz[w]
        e0[k], e1[k], e2[k], err[k] = f0[w], f1[w], f2[w], ferr[w]
        active[k] = ferr[w] > tol
    return x, y, z, it, err, status


def _certified(
    K: NDArray, c: list[NDArray], x0: NDArray, y0: NDArray, z0: NDArray, x: NDArray, y: NDArray, z: NDArray
) -> NDArray:
    """The kernel's ``_certified`` over rows (the root is the nearest to the start), (N,) bool."""
    e0, e1, e2, _ = _errors(K, c, x, y, z)
    a0, b0, a1, b1, a2, b2 = _jacobian(K, c, x, y, z)
    det = a0 * a1 * a2 + b0 * b1 * b2
    good = (det != 0.0) & np.isfinite(det)
    det = np.where(good, det, 1.0)
    m00, m01, m02 = a1 * a2, -b0 * a2, b0 * b1
    m10, m11, m12 = b1 * b2, a0 * a2, -a0 * b1
    m20, m21, m22 = -a1 * b2, b0 * b2, a0 * a1
    t = a0 * a0 + b0 * b0 + a1 * a1 + b1 * b1 + a2 * a2 + b2 * b2
    m = (
        m00 * m00 + m01 * m01 + m02 * m02 + m10 * m10 + m11 * m11 + m12 * m12
        + m20 * m20 + m21 * m21 + m22 * m22
    )
    d2 = det * det
    lam = np.zeros_like(t)
    going = np.ones(t.shape, dtype=bool)
    for _ in range(lay.SIGMA_ITER):
        dp = (3.0 * lam - 2.0 * t) * lam + m
        going &= dp > 0.0
        step = (((lam - t) * lam + m) * lam - d2) / np.where(going, dp, 1.0)
        lam = np.where(going, lam - step, lam)
    good &= lam > 0.0
    beta = 1.0 / np.sqrt(np.where(good, lam, 1.0) * (1.0 - lay.CERT_MARGIN))
    n0 = (m00 * e0 + m01 * e1 + m02 * e2) / det
    n1 = (m10 * e0 + m11 * e1 + m12 * e2) / det
    n2 = (m20 * e0 + m21 * e1 + m22 * e2) / det
    eta = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    bl = beta * K[lay.K_LIP]
    h = bl * eta
    small = h <= 0.5 * (1.0 - lay.CERT_MARGIN)
    root = np.sqrt(np.where(small, 1.0 - 2.0 * h, 0.0))
    dx, dy, dz = x - x0, y - y0, z - z0
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    return good & small & (2.0 * dist + (1.0 - root) / bl < (1.0 + root) / bl * (1.0 - lay.CERT_MARGIN))


def _frame(a: list[NDArray], b: list[NDArray], c: list[NDArray]) -> list[NDArray]:
    """The kernel's ``_frame`` (the triangle frame, row-major) over rows."""
    x0, x1, x2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    y0, y1, y2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    k = 1.0 / np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * k, x1 * k, x2 * k
    n0, n1, n2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    k = 1.0 / np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 * k, n1 * k, n2 * k
    m0, m1, m2 = n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0
    return [x0, m0, n0, x1, m1, n1, x2, m2, n2]


def _result(K: NDArray, b: list[NDArray], sA: NDArray, sB: NDArray, sC: NDArray, out: NDArray) -> None:
    """The kernel's ``_result`` over rows into ``out`` (N, OUT_SIZE)."""
    u = K[lay.K_U : lay.K_U + 9]
    a0, a1, a2 = b[0] + sA * u[0], b[1] + sA * u[1], b[2] + sA * u[2]
    q0, q1, q2 = b[3] + sB * u[3], b[4] + sB * u[4], b[5] + sB * u[5]
    p0, p1, p2 = b[6] + sC * u[6], b[7] + sC * u[7], b[8] + sC * u[8]
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = _frame([a0, a1, a2], [q0, q1, q2], [p0, p1, p2])
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = K[lay.K_FH : lay.K_FH + 9]
    r00 = f00 * h00 + f01 * h01 + f02 * h02
    r01 = f00 * h10 + f01 * h11 + f02 * h12
    r02 = f00 * h20 + f01 * h21 + f02 * h22
    r10 = f10 * h00 + f11 * h01 + f12 * h02
    r11 = f10 * h10 + f11 * h11 + f12 * h12
    r12 = f10 * h20 + f11 * h21 + f12 * h22
    r20 = f20 * h00 + f21 * h01 + f22 * h02
    r21 = f20 * h10 + f21 * h11 + f22 * h12
    r22 = f20 * h20 + f21 * h21 + f22 * h22
    g0, g1, g2 = K[lay.K_CJ], K[lay.K_CJ + 1], K[lay.K_CJ + 2]
    t0 = (a0 + q0 + p0) / 3.0 - (r00 * g0 + r01 * g1 + r02 * g2)
    t1 = (a1 + q1 + p1) / 3.0 - (r10 * g0 + r11 * g1 + r12 * g2)
    t2 = (a2 + q2 + p2) / 3.0 - (r20 * g0 + r21 * g1 + r22 * g2)
    res = np.zeros_like(sA)
    for i, (P0, P1, P2) in enumerate(((a0, a1, a2), (q0, q1, q2), (p0, p1, p2))):
        x, y, z = K[lay.K_V + 3 * i], K[lay.K_V + 3 * i + 1], K[lay.K_V + 3 * i + 2]
        e0 = r00 * x + r01 * y + r02 * z + t0 - P0
        e1 = r10 * x + r11 * y + r12 * z + t1 - P1
        e2 = r20 * x + r21 * y + r22 * z + t2 - P2
        sq = e0 * e0 + e1 * e1 + e2 * e2
        res = np.where(sq > res, sq, res)
    out[:, lay.OUT_RESIDUAL] = np.sqrt(res)
    RJ = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    R = [None] * 9
    if K[lay.K_JP_ID] == 1.0:
        R = list(RJ)
        tP = [t0, t1, t2]
    else:
        jR = K[lay.K_JRP : lay.K_JRP + 9]
        jt = K[lay.K_JTP : lay.K_JTP + 3]
        tJ = (t0, t1, t2)
        tP = [None, None, None]
        for i in range(3):
            for j in range(3):
                R[3 * i + j] = RJ[3 * i] * jR[j] + RJ[3 * i + 1] * jR[3 + j] + RJ[3 * i + 2] * jR[6 + j]
            tP[i] = RJ[3 * i] * jt[0] + RJ[3 * i + 1] * jt[1] + RJ[3 * i + 2] * jt[2] + tJ[i]
    for k in range(9):
        out[:, lay.OUT_PLATFORM + k] = R[k]
    for k in range(3):
        out[:, lay.OUT_PLATFORM + 9 + k] = tP[k]
    hR = K[lay.K_HR : lay.K_HR + 9]
    Rzz = R[6] * hR[6] + R[7] * hR[7] + R[8] * hR[8]
    top = K[lay.K_TOP]
    feasible = (
        (K[lay.K_PLO] <= sA) & (sA <= K[lay.K_PHI]) & (K[lay.K_PLO + 1] <= sB) & (sB <= K[lay.K_PHI + 1])
        & (K[lay.K_PLO + 2] <= sC) & (sC <= K[lay.K_PHI + 2])
        & (Rzz >= K[lay.K_COS_TILT]) & (a2 > top) & (q2 > top) & (p2 > top)
    )
    out[:, lay.OUT_FEASIBLE] = np.where(feasible, 1.0, 0.0)
    e0, e1, e2 = tP
    mode = np.zeros(sA.shape[0])
    mode += np.where((a0 - e0) * u[0] + (a1 - e1) * u[1] + (a2 - e2) * u[2] > 0.0, 1.0, 0.0)
    mode += np.where((q0 - e0) * u[3] + (q1 - e1) * u[4] + (q2 - e2) * u[5] > 0.0, 2.0, 0.0)
    mode += np.where((p0 - e0) * u[6] + (p1 - e1) * u[7] + (p2 - e2) * u[8] > 0.0, 4.0, 0.0)
    out[:, lay.OUT_MODE] = mode


def _pose(K: NDArray, out: NDArray, conv: int, fixed: bool, k0: float, k1: float, k2: float) -> None:
    """The kernel's ``_pose`` over rows (pose and its rotation matrix) into ``out``."""
    RP = [out[:, lay.OUT_PLATFORM + k] for k in range(9)]
    tP = [out[:, lay.OUT_PLATFORM + 9 + k] for k in range(3)]
    if K[lay.K_HOME_ID] == 1.0:
        M = RP
    else:
        hR = K[lay.K_HR : lay.K_HR + 9]
        M = [
            RP[3 * i] * hR[3 * j] + RP[3 * i + 1] * hR[3 * j + 1] + RP[3 * i + 2] * hR[3 * j + 2]
            for i in range(3)
            for j in range(3)
        ]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = M
    e0, e1, e2 = K[lay.K_E0], K[lay.K_E0 + 1], K[lay.K_E0 + 2]
    p0 = tP[0] - (m00 * e0 + m01 * e1 + m02 * e2)
    p1 = tP[1] - (m10 * e0 + m11 * e1 + m12 * e2)
    p2 = tP[2] - (m20 * e0 + m21 * e1 + m22 * e2)
    if not fixed:
        x = p0 - k0 + m00 * k0 + m01 * k1 + m02 * k2
        y = p1 - k1 + m10 * k0 + m11 * k1 + m12 * k2
        z = p2 - k2 + m20 * k0 + m21 * k1 + m22 * k2
    else:
        d0, d1, d2 = p0 - k0, p1 - k1, p2 - k2
        x = m00 * d0 + m10 * d1 + m20 * d2 + k0
        y = m01 * d0 + m11 * d1 + m21 * d2 + k1
        z = m02 * d0 + m12 * d1 + m22 * d2 + k2
    if conv == 0:
        v, rx = M[2], np.arctan2(-M[5], M[8])
    else:
        v, rx = -M[6], np.arctan2(M[7], M[8])
    v = np.where(v < 1.0, v, 1.0)
    v = np.where(v > -1.0, v, -1.0)
    ry = np.arcsin(v)
    rz = np.arctan2(-M[1], M[0]) if conv == 0 else np.arctan2(M[3], M[0])
    o = lay.OUT_POSE
    out[:, o], out[:, o + 1], out[:, o + 2], out[:, o + 3], out[:, o + 4], out[:, o + 5] = x, y, z, rx, ry, rz
    cx, sx = np.cos(rx), np.sin(rx)
    cy, sy = np.cos(ry), np.sin(ry)
    cz, sz = np.cos(rz), np.sin(rz)
    if conv == 0:
        R = (
            cy * cz, -cy * sz, sy,
            cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy,
            sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy,
        )
    else:
        R = (
            cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
            sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
            -sy, cy * sx, cy * cx,
        )
    for k in range(9):
        out[:, lay.OUT_POSE_R + k] = R[k]


def _joints(Q: NDArray, sA: NDArray, sB: NDArray, sC: NDArray, out: NDArray) -> None:
    j = lay.OUT_JOINTS
    for i, s in enumerate((sA, sB, sC)):
        out[:, j + 3 * i] = Q[:, 2 * i]
        out[:, j + 3 * i + 1] = Q[:, 2 * i + 1]
        out[:, j + 3 * i + 2] = s


def track_rows(
    K: NDArray, Q: NDArray, S0: NDArray, tol: float, max_iter: int, conv: int, fixed: bool,
    k0: float, k1: float, k2: float, out: NDArray, status: NDArray,
) -> None:
    """``track_batch`` of ``csrc/dgm.c`` in numpy (same arguments, same outputs)."""
    b = _lines(K, Q)
    c = _coefficients(K, b)
    x0, y0, z0 = S0[:, 0], S0[:, 1], S0[:, 2]
    x, y, z, it, err, st = _newton(K, c, x0, y0, z0, tol, max_iter)
    out[:, lay.OUT_ITER] = it
    out[:, lay.OUT_ERR] = err
    status[:] = st
    ok = np.flatnonzero(st == lay.OK)
    if ok.size == 0:
        return
    if ok.size < Q.shape[0]:
        b, c = [v[ok] for v in b], [v[ok] for v in c]
        x, y, z, x0, y0, z0 = x[ok], y[ok], z[ok], x0[ok], y0[ok], z0[ok]
    rows = np.empty((ok.size, out.shape[1]))
    rows[:, lay.OUT_ITER] = it[ok]
    rows[:, lay.OUT_ERR] = err[ok]
    rows[:, lay.OUT_CERT] = np.where(_certified(K, c, x0, y0, z0, x, y, z), 1.0, 0.0)
    _joints(Q[ok], x, y, z, rows)
    _result(K, b, x, y, z, rows)
    _pose(K, rows, conv, fixed, k0, k1, k2)
    out[ok] = rows


def result_rows(
    K: NDArray, Q: NDArray, S: NDArray, conv: int, fixed: bool, k0: float, k1: float, k2: float, out: NDArray
) -> None:
    """``result_batch`` of ``csrc/dgm.c`` in numpy (same arguments, same outputs)."""
    b = _lines(K, Q)
    x, y, z = S[:, 0], S[:, 1], S[:, 2]
    _joints(Q, x, y, z, out)
    _result(K, b, x, y, z, out)
    _pose(K, out, conv, fixed, k0, k1, k2)
