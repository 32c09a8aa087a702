r"""Newton on the DGM's distance errors: one solve in plain floats, and N solves vectorised.

Newton on :math:`e_{ij}(s)` (:mod:`smarpod_pin.dgm.equations`); the 3 x 3 step is solved
by Cramer's rule in plain floats (no array per call). It stops when
:math:`\max |e_{ij}| \le` ``tol`` (default :data:`~smarpod_pin.dgm.equations.TOL` = 1e-15 m,
about 500 times the rounding floor :math:`\epsilon\,\lVert v\rVert^2 / (2d) \approx 2\cdot
10^{-18}` m of the nominal robot) or when the step is below the rounding level
:math:`8 \epsilon \ell` (``ell`` the mean :math:`d_{ij}`); a backtracking halving keeps
the merit :math:`\sum e^2` decreasing from far guesses. The compiled kernel
(``csrc/dgm.c``) runs the same operations in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConvergenceError
from .equations import MAX_ITER, TOL, DGMEquations
from .kernel_layout import CERT_MARGIN, SIGMA_ITER


def newton(
    eq: DGMEquations,
    b: Sequence[float],
    s: Sequence[float],
    tol: float = TOL,
    max_iter: int = MAX_ITER,
    cf: Sequence[float] | None = None,
) -> tuple[float, float, float, int, float]:
    """Newton on the distance errors from passive values ``s`` [m].

    ``cf`` may pass :meth:`DGMEquations.coefficients` of ``b`` when already computed.

    Returns:
        ``(s_A, s_B, s_C, iterations, max |e|)``.

    Raises:
        ConvergenceError: ``tol`` not reached (nor the rounding floor) in ``max_iter``
            iterations, or a singular Jacobian.
    """
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = eq.coefficients(b) if cf is None else cf
    uA, uB, uC = eq._uu
    kAB, kBC, kCA = eq._uij
    iAB, iBC, iCA = eq._inv2d
    floor = eq._step_floor
    x, y, z = float(s[0]), float(s[1]), float(s[2])
    # The errors e_k (inlined: a local function call per evaluation costs as much).
    e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
    e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
    e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
    err = max(abs(e0), abs(e1), abs(e2))
    it = 0
    while err > tol:
        if it >= max_iter:
            raise ConvergenceError("DGM Newton", err, tol, it)
        it += 1
        # Row k: de_k/ds_i = a_k, de_k/ds_j = b_k for the pair (i, j) = PAIRS[k].
        a0 = 2.0 * (c1 + x * uA - y * kAB) * iAB
        b0 = 2.0 * (-c2 + y * uB - x * kAB) * iAB
        a1 = 2.0 * (c4 + y * uB - z * kBC) * iBC
        b1 = 2.0 * (-c5 + z * uC - y * kBC) * iBC
        a2 = 2.0 * (c7 + z * uC - x * kCA) * iCA
        b2 = 2.0 * (-c8 + x * uA - z * kCA) * iCA
        det = a0 * a1 * a2 + b0 * b1 * b2
        if det == 0.0 or not math.isfinite(det):
            raise ConvergenceError("DGM Newton (singular Jacobian)", err, tol, it)
        r0, r1, r2 = -e0, -e1, -e2
        t = r1 * a2 - b1 * r2
        dx = (r0 * a1 * a2 - b0 * t) / det
        dy = (a0 * t + r0 * b1 * b2) / det
        dz = (a0 * a1 * r2 + b0 * b2 * r1 - r0 * a1 * b2) / det
        if max(abs(dx), abs(dy), abs(dz)) <= floor:
            # The step is at the rounding level: converged as far as floats go.
            x, y, z = x + dx, y + dy, z + dz
            e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
            e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
            e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
            err = max(abs(e0), abs(e1), abs(e2))
            break
        merit = e0 * e0 + e1 * e1 + e2 * e2
        lam = 1.0
        for _ in range(30):
            X, Y, Z = x + lam * dx, y + lam * dy, z + lam * dz
            f0 = (c0 + 2.0 * (X * c1 - Y * c2) + X * X * uA + Y * Y * uB - 2.0 * X * Y * kAB) * iAB
            f1 = (c3 + 2.0 * (Y * c4 - Z * c5) + Y * Y * uB + Z * Z * uC - 2.0 * Y * Z * kBC) * iBC
            f2 = (c6 + 2.0 * (Z * c7 - X * c8) + Z * Z * uC + X * X * uA - 2.0 * Z * X * kCA) * iCA
            if f0 * f0 + f1 * f1 + f2 * f2 <= merit:
                break
            lam *= 0.5
        else:
            raise ConvergenceError("DGM Newton (line search)", err, tol, it)
        x, y, z, e0, e1, e2 = X, Y, Z, f0, f1, f2
        err = max(abs(e0), abs(e1), abs(e2))
    return x, y, z, it, err


def certificate(
    c0: float, c1: float, c2: float, c3: float, c4: float, c5: float, c6: float, c7: float, c8: float,
    uA: float, uB: float, uC: float, kAB: float, kBC: float, kCA: float, iAB: float, iBC: float,
    iCA: float, lip: float, x0: float, y0: float, z0: float, x: float, y: float, z: float,
) -> bool:
    r"""Whether the root ``s = (x, y, z)`` [m] is provably the nearest real root to the start ``s0``.

    Kantorovich's theorem applied at ``s`` itself: with
    :math:`\beta \ge \lVert J(s)^{-1}\rVert_2 = 1/\sigma_{min}(J)` (a lower bound of
    :math:`\sigma_{min}^2` by :data:`SIGMA_ITER` monotone Newton steps on the
    characteristic polynomial of :math:`J^\top J`),
    :math:`\eta = \lVert J(s)^{-1} e(s)\rVert_2` (the rounding-level Newton step left
    at ``s``) and :math:`L` = ``lip`` a Lipschitz constant of :math:`J` (each
    :math:`e_{ij}` is quadratic: its Hessian in :math:`(s_i, s_j)` is
    :math:`\frac{1}{d_{ij}} \begin{pmatrix} u_i\cdot u_i & -u_i\cdot u_j \\
    -u_i\cdot u_j & u_j\cdot u_j \end{pmatrix}`, of norm its largest eigenvalue
    :math:`\lambda_{ij}`; :math:`L = (\sum \lambda_{ij}^2)^{1/2}`), if
    :math:`h = \beta L \eta \le 1/2` exactly one root lies within
    :math:`r_- = (1 - \sqrt{1 - 2h})/(\beta L)` of ``s`` (the true root ``s`` rounds)
    and no other within :math:`r_+ = (1 + \sqrt{1 - 2h})/(\beta L)`. Any other real
    root :math:`s'` is then at least :math:`r_+ - \lVert s - s_0\rVert` from
    :math:`s_0`, and the true root at most :math:`\lVert s - s_0\rVert + r_-`: it is
    the nearest when :math:`2 \lVert s - s_0\rVert + r_- < r_+`. Both inequalities
    are tested with the relative margin :data:`CERT_MARGIN`. This is the ``"nearest"``
    mode without enumerating the eight (about 10 float operations per pose more than
    Newton).
    """
    e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
    e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
    e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
    a0 = 2.0 * (c1 + x * uA - y * kAB) * iAB
    b0 = 2.0 * (-c2 + y * uB - x * kAB) * iAB
    a1 = 2.0 * (c4 + y * uB - z * kBC) * iBC
    b1 = 2.0 * (-c5 + z * uC - y * kBC) * iBC
    a2 = 2.0 * (c7 + z * uC - x * kCA) * iCA
    b2 = 2.0 * (-c8 + x * uA - z * kCA) * iCA
    det = a0 * a1 * a2 + b0 * b1 * b2
    if det == 0.0 or not math.isfinite(det):
        return False
    # adj(J): J^-1 = adj / det for J = [[a0, b0, 0], [0, a1, b1], [b2, 0, a2]]
    m00, m01, m02 = a1 * a2, -b0 * a2, b0 * b1
    m10, m11, m12 = b1 * b2, a0 * a2, -a0 * b1
    m20, m21, m22 = -a1 * b2, b0 * b2, a0 * a1
    # sigma_min(J)^2 >= lam: Newton from 0 on the characteristic polynomial of J^T J
    # (p(l) = l^3 - t l^2 + m l - det^2: t = |J|_F^2, m = |adj J|_F^2, all roots real and
    # positive, p concave below its smallest root, so every iterate stays below it; the
    # first is det^2 / m, the Frobenius bound).
    t = a0 * a0 + b0 * b0 + a1 * a1 + b1 * b1 + a2 * a2 + b2 * b2
    m = (
        m00 * m00 + m01 * m01 + m02 * m02 + m10 * m10 + m11 * m11 + m12 * m12
        + m20 * m20 + m21 * m21 + m22 * m22
    )
    d2 = det * det
    lam = 0.0
    for _ in range(SIGMA_ITER):
        dp = (3.0 * lam - 2.0 * t) * lam + m
        if not dp > 0.0:
            break
        lam = lam - (((lam - t) * lam + m) * lam - d2) / dp
    if not lam > 0.0:
        return False
    beta = 1.0 / math.sqrt(lam * (1.0 - CERT_MARGIN))
    n0 = (m00 * e0 + m01 * e1 + m02 * e2) / det
    n1 = (m10 * e0 + m11 * e1 + m12 * e2) / det
    n2 = (m20 * e0 + m21 * e1 + m22 * e2) / det
    eta = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    bl = beta * lip
    h = bl * eta
    if not h <= 0.5 * (1.0 - CERT_MARGIN):
        return False
    root = math.sqrt(1.0 - 2.0 * h)
    dx, dy, dz = x - x0, y - y0, z - z0
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    return 2.0 * dist + (1.0 - root) / bl < (1.0 + root) / bl * (1.0 - CERT_MARGIN)


def certified(
    eq: DGMEquations, cf: Sequence[float], s0: Sequence[float], s: Sequence[float]
) -> bool:
    """:func:`certificate` with ``eq``'s constants: is the root ``s`` [m] the nearest real root to
    ``s0`` [m]? ``cf``: :meth:`DGMEquations.coefficients`. The compiled kernel compiles
    :func:`certificate` itself, so both paths run the same operations.
    """
    return certificate(
        *cf, *eq._uu, *eq._uij, *eq._inv2d, eq._lipschitz, float(s0[0]), float(s0[1]), float(s0[2]),
        float(s[0]), float(s[1]), float(s[2]),
    )


def newton_batch(
    eq: DGMEquations, Bl: NDArray, S0: NDArray, tol: float = TOL, max_iter: int = MAX_ITER
) -> tuple[NDArray, NDArray, NDArray]:
    """Vectorised Newton from ``S0`` (N, 3) [m]: returns ``(S, iterations, converged)``.

    Same stopping rule and backtracking as :func:`newton`, per sample.
    """
    S = np.array(S0, dtype=float, copy=True)
    n = S.shape[0]
    it = np.zeros(n, dtype=int)
    e = eq.errors_batch(S, Bl)
    err = np.abs(e).max(axis=1)
    active = err > tol
    done = ~active
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        Sa, Ba, ea = S[idx], Bl[idx], e[idx]
        J = eq.jacobian_batch(Sa, Ba)
        det = np.linalg.det(J)
        ok = np.isfinite(det) & (det != 0.0)
        J[~ok] = np.eye(3)
        dS = -np.linalg.solve(J, ea[:, :, None])[:, :, 0]
        merit = np.einsum("nk,nk->n", ea, ea)
        lam = np.ones(idx.size)
        trial = Sa + dS
        et = eq.errors_batch(trial, Ba)
        for _ in range(30):
            worse = np.einsum("nk,nk->n", et, et) > merit
            if not worse.any():
                break
            lam[worse] *= 0.5
            trial[worse] = Sa[worse] + lam[worse, None] * dS[worse]
            et[worse] = eq.errors_batch(trial[worse], Ba[worse])
        bad = ~ok | (np.einsum("nk,nk->n", et, et) > merit)
        S[idx] = np.where(bad[:, None], Sa, trial)
        e[idx] = np.where(bad[:, None], ea, et)
        it[idx] += 1
        err_a = np.abs(e[idx]).max(axis=1)
        fin = (err_a <= tol) | ((lam == 1.0) & (np.abs(dS).max(axis=1) <= eq._step_floor))
        done[idx] = fin & ~bad
        active[idx] = ~fin & ~bad
    return S, it, done
