r"""Every assembly mode of the DGM: an eigenvalue method on the three quadratics.

Method
------
In scaled unknowns :math:`x = s_A/\ell,\ y = s_B/\ell,\ z = s_C/\ell` (``ell`` the mean
rotule distance) the DGM (:mod:`smarpod_pin.dgm.equations`) is three quadratics
:math:`F_{AB}(x, y), F_{BC}(y, z), F_{CA}(z, x)`. Their squares enter through the
matrix :math:`\begin{pmatrix} |u_A|^2 & |u_B|^2 & 0 \\ 0 & |u_B|^2 & |u_C|^2 \\
|u_A|^2 & 0 & |u_C|^2 \end{pmatrix}`, invertible (determinant
:math:`2 |u_A|^2 |u_B|^2 |u_C|^2`), so every square reduces to lower monomials and
the multilinear monomials

.. math:: \mathcal{B} = (1,\ x,\ y,\ z,\ xy,\ yz,\ zx,\ xyz)

span the quotient ring :math:`\mathbb{C}[x, y, z]/(F)`. They are 8, the Bezout
number, and they are a basis when the constant blocks below are nonsingular (checked
on construction): then no solution lies at infinity, and eliminating to one variable
would give a degree-8 polynomial. Rather than that polynomial (the nominal robot
has 3-fold symmetry, so several modes share an :math:`s_A` and its roots cluster),
we use the equivalent eigenvalue form, which does not care about shared coordinates:

1. the Macaulay matrix of degree 4 (rows :math:`F_k \cdot m`, :math:`\deg m \le 2`:
   30 rows; columns the 35 monomials of degree :math:`\le 4`) is block triangular
   by degree, with constant diagonal blocks (the quadratic parts only depend on the
   slide axes, which the actuators translate but do not turn). Their (pseudo-)
   inverses are computed once, and each call expresses every monomial
   :math:`m \notin \mathcal{B}` of degree :math:`\le 4` on :math:`\mathcal{B}` by
   three small matrix products;
2. the multiplication matrix :math:`A_f` of the generic linear form
   :math:`f = x + \kappa_y y + \kappa_z z` on :math:`\mathcal{B}` satisfies
   :math:`A_f\, \mathcal{B}(\zeta) = f(\zeta)\, \mathcal{B}(\zeta)` at each root
   :math:`\zeta` (Stetter), so its eigenvectors, scaled to a first entry 1, read
   :math:`(1, x, y, z, \dots)` of all 8 roots at once;
3. every root whose imaginary parts are small is polished by the Newton of
   :class:`~smarpod_pin.dgm.solver.DGMSolver` on the real parts; it counts as a real mode
   only if Newton converges (stopping rule of :data:`smarpod_pin.dgm.equations.TOL`), and
   modes closer than :data:`DEDUP` are merged.

Order and selection
-------------------
:meth:`ModeSolver.solve` returns the real modes sorted with the feasible ones first,
then by increasing distance :math:`\lVert s\rVert_2` of the passive values from home.
:func:`smarpod_pin.dgm.selection.select` picks one: ``"nearest"`` the mode nearest a reference in passive
values (:math:`\lVert s - s_{ref}\rVert_2`); ``"feasible"`` the nearest among those
inside the limits (reference: the guess, or home :math:`s = 0` without one).

What the nominal geometry gives
-------------------------------
Measured with :func:`census` (``benchmarks/bench_dgm.py --census``), SmarPod 115.25:

- at home the 8 modes are all real: the robot's mode ``s = 0`` (code 0), three with
  one rotule folded over (``s`` = 41.47 mm on that leg, 0 on the others; codes 1, 2,
  4), three with two folded (-4.61, 36.86, 36.86 mm; codes 3, 5, 6) and one with all
  three (36.86 mm each; code 7). Only ``s = 0`` is inside the limits. Three modes
  share each value of :math:`s_A` there, which is why no univariate polynomial in
  :math:`s_A` is used;
- 20 000 random poses within travel (the ``tests/conftest.py`` box: +-4 mm in x, y,
  +-2 mm in z, +-8 deg, kept when the IGM is within travel; seed 7): 8 real modes in
  100 % of them, exactly one inside the limits in 100 %, always code 0; the nearest
  other mode is at least 36.3 mm away in passive values, and the feasible mode has
  :math:`\max_i (P_i - E)\cdot u_i = -11.96` mm at most, so its code cannot change
  anywhere in this set;
- 20 000 actuator vectors uniform in the travel box (+-6 mm each; seed 3): 8 real
  modes in 86.74 %, 6 in 8.40 %, 4 in 3.66 %, 2 in 1.20 % (never none); one mode
  inside the limits in 85.81 %, none in 14.19 % (the robot's mode then needs more
  than the 10 mm of passive travel, in 2 % of those also more than 30 deg of tilt),
  never two; the feasible mode is code 0 in every
  case, at least 29.1 mm from any other mode, with :math:`(P_i - E)\cdot u_i \le
  -9.67` mm.

So within the actuator travel "the mode inside the limits" is unique whenever it
exists, and ``"feasible"`` never needs its tie-break. Outside the travel this stops
being true: with the radial stages at -30 mm (``check_travel=False``) the mode inside
the limits is code 7.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ConvergenceError, InvalidInputError, NoAssemblyError
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from .equations import PAIRS, TOL
from .result import DGMResult
from .solver import DGMSolver

#: Two polished modes closer than this (max-norm of the passive values) are one [m].
DEDUP: float = 1e-9
#: Largest imaginary part (scaled units) of a root tried as a real mode; Newton decides.
IMAG_TOL: float = 1e-4
#: Iteration cap of the Newton polish of each root.
POLISH_ITER: int = 20
#: Coefficients of the generic linear form f = x + k_y y + k_z z (irrational, no symmetry).
KAPPA: tuple[float, float, float] = (1.0, (math.sqrt(5.0) - 1.0) / 2.0, math.sqrt(2.0) - 1.0)

_BASIS = ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1), (1, 1, 1))
_VARS = ((1, 0, 0), (0, 1, 0), (0, 0, 1))


@functools.cache
def _lapack_dgeev() -> Any:
    """LAPACK's dgeev (7 us less than numpy.linalg.eig on 8 x 8), or ``None`` without scipy.

    Imported on the first eigenvalue problem, not with the module (scipy.linalg: start-up).
    """
    try:
        from scipy.linalg.lapack import dgeev
    except ImportError:  # pragma: no cover - numpy fallback
        return None
    return dgeev


def eigenvectors(A: NDArray, lapack: bool = True) -> NDArray:
    """Right eigenvectors (n, n) complex of a real square ``A``: LAPACK dgeev (``lapack`` and
    scipy there), else :func:`numpy.linalg.eig` (the fallback, same vectors up to scale)."""
    _dgeev = _lapack_dgeev() if lapack else None
    if _dgeev is None:
        return np.linalg.eig(A)[1]
    _, wi, _, vr, info = _dgeev(A, compute_vl=0, compute_vr=1)
    if info != 0:
        return np.linalg.eig(A)[1]
    V = vr.astype(complex)
    # dgeev packs a conjugate pair (wi[j] > 0) as columns j (real part) and j + 1 (imaginary).
    for j in np.flatnonzero(wi > 0.0).tolist():
        V[:, j] = vr[:, j] + 1j * vr[:, j + 1]
        V[:, j + 1] = vr[:, j] - 1j * vr[:, j + 1]
    return V


def _monomials(deg: int) -> list[tuple[int, int, int]]:
    """Exponents (a, b, c) of total degree ``deg``, in a fixed order."""
    return [(a, b, deg - a - b) for a in range(deg, -1, -1) for b in range(deg - a, -1, -1)]


def _add(m: tuple[int, int, int], n: tuple[int, int, int]) -> tuple[int, int, int]:
    return (m[0] + n[0], m[1] + n[1], m[2] + n[2])


class ModeSolver:
    """All real assembly modes of a :class:`~smarpod_pin.dgm.solver.DGMSolver`'s equations.

    Immutable after construction (every call allocates its own work arrays), so one
    instance serves any number of threads.

    Args:
        dgm: The closure equations (lines, distances, limits) of a robot.

    Raises:
        InvalidInputError: the constant blocks are singular (the geometry has modes at infinity).
    """

    def __init__(self, dgm: DGMSolver) -> None:
        self.dgm = dgm
        self.scale = dgm.scale
        mons2 = [m for d in (2, 1, 0) for m in _monomials(d)]  # the 10 monomials of an F_k
        self._slot = {m: t for t, m in enumerate(mons2)}
        n2m, n3m, n4m = ([m for m in _monomials(d) if m not in _BASIS] for d in (2, 3, 4))
        # Columns [N4 (15), N2 (3), N3 (9), basis (8)]; rows F_k * m by degree of m: 3, 9, 18.
        cols = [*n4m, *n2m, *n3m, *_BASIS]
        col = {mono: c for c, mono in enumerate(cols)}
        self._n4, n2, n3 = len(n4m), len(n2m), len(n3m)
        self._c2, self._c3 = self._n4 + n2, self._n4 + n2 + n3  # column offsets
        self._ncols = len(cols)
        mult = [m for d in (0, 1, 2) for m in _monomials(d)]
        rows = [(k, mm) for mm in mult for k in range(3)]
        ri, ci, si = [], [], []
        for r, (k, mm) in enumerate(rows):
            for t, mono in enumerate(mons2):
                ri.append(r)
                ci.append(col[_add(mono, mm)])
                si.append(10 * k + t)
        self._ri, self._ci, self._si = np.array(ri), np.array(ci), np.array(si)
        self._nrows = len(rows)
        self._r2, self._r3 = 3, 12  # row blocks [0, 3), [3, 12), [12, 30)
        # Constant coefficients (the quadratic parts) and the constant diagonal blocks.
        self._c_const = np.zeros((3, 10))
        self._fill_quadratic(self._c_const)
        self._M_const = self._macaulay(self._c_const)
        M, n4, c2, c3 = self._M_const, self._n4, self._c2, self._c3
        D22 = M[:3, n4:c2]
        D33 = M[3:12, c2:c3]
        D44 = M[12:, :n4]
        for name, D in (("D22", D22), ("D33", D33), ("D44", D44)):
            sv = np.linalg.svd(D, compute_uv=False)
            if sv[-1] <= 1e-10 * sv[0]:
                raise InvalidInputError(
                    f"DGM eigen method: constant block {name} is singular (modes at infinity)"
                )
        self._nD22i = -np.linalg.inv(D22)
        self._nD33i = -np.linalg.inv(D33)
        # Only the quartics v * xyz are needed: those rows of pinv(D44) (D44 has full column rank).
        need4 = [n4m.index(_add(v, (1, 1, 1))) for v in _VARS]
        self._nP4 = -np.linalg.pinv(D44)[need4]
        # W = [X2; X3; I8] (20, 8): every monomial of N2, N3 and the basis on the basis
        # (a template: each call fills a copy).
        self._W = np.zeros((n2 + n3 + 8, 8))
        self._W[n2 + n3 :] = np.eye(8)
        wrow = {mono: r for r, mono in enumerate([*n2m, *n3m, *_BASIS])}
        # A = GW W + G4 X4: row b of A is f * b = sum_v kappa_v (v * b) on the basis.
        self._GW = np.zeros((8, n2 + n3 + 8))
        self._G4 = np.zeros((8, 3))
        for kv, v in zip(KAPPA, _VARS):
            for r, bm in enumerate(_BASIS):
                mono = _add(v, bm)
                if mono in wrow:
                    self._GW[r, wrow[mono]] += kv
                else:
                    self._G4[r, [_add(w, (1, 1, 1)) for w in _VARS].index(mono)] += kv
        # The 9 varying coefficients per call (per pair: constant, x_i, x_j) and where they land.
        var_slots = []
        for k, (i, j) in enumerate(PAIRS):
            var_slots += [10 * k + 9, 10 * k + self._slot[_VARS[i]], 10 * k + self._slot[_VARS[j]]]
        self._var_slots = np.array(var_slots)
        pos = [(r, c, s) for r, c, s in zip(ri, ci, si) if s in set(var_slots)]
        self._var_ri = np.array([p[0] for p in pos])
        self._var_ci = np.array([p[1] for p in pos])
        self._var_which = np.array([var_slots.index(p[2]) for p in pos])

    # -- coefficients ---------------------------------------------------------------------
    def _fill_quadratic(self, c: NDArray) -> None:
        uu, uij = self.dgm._uu, self.dgm._uij
        for k, (i, j) in enumerate(PAIRS):
            c[..., k, self._slot[_add(_VARS[i], _VARS[i])]] = uu[i]
            c[..., k, self._slot[_add(_VARS[j], _VARS[j])]] = uu[j]
            c[..., k, self._slot[_add(_VARS[i], _VARS[j])]] = -2.0 * uij[k]

    def varying(self, cf: Sequence[float]) -> NDArray:
        """The 9 varying scaled coefficients from :meth:`DGMSolver.coefficients` ``cf``."""
        L = self.scale
        L2 = L * L
        return np.array([
            cf[0] / L2, 2.0 * cf[1] / L, -2.0 * cf[2] / L,
            cf[3] / L2, 2.0 * cf[4] / L, -2.0 * cf[5] / L,
            cf[6] / L2, 2.0 * cf[7] / L, -2.0 * cf[8] / L,
        ])

    def coefficients(self, b: Sequence[float]) -> NDArray:
        """Coefficients (3, 10) of the scaled :math:`F_k / \\ell^2` on the monomials of degree <= 2."""
        c = self._c_const.copy()
        c.flat[self._var_slots] = self.varying(self.dgm.coefficients(b))
        return c

    def coefficients_batch(self, Bl: NDArray) -> NDArray:
        """Vectorised :meth:`coefficients` for lines (N, 3, 3): (N, 3, 10)."""
        L = self.scale
        u = self.dgm.u
        c = np.zeros((Bl.shape[0], 3, 10))
        self._fill_quadratic(c)
        for k, (i, j) in enumerate(PAIRS):
            w = Bl[:, i] - Bl[:, j]
            c[:, k, 9] = (np.einsum("nk,nk->n", w, w) - self.dgm._d2[k]) / (L * L)
            c[:, k, self._slot[_VARS[i]]] = 2.0 * (w @ u[i]) / L
            c[:, k, self._slot[_VARS[j]]] = -2.0 * (w @ u[j]) / L
        return c

    def _macaulay(self, c: NDArray) -> NDArray:
        """Macaulay matrix (..., 30, 35) of coefficients (..., 3, 10), columns N4, N2, N3, basis."""
        M = np.zeros((*c.shape[:-2], self._nrows, self._ncols))
        M[..., self._ri, self._ci] = c.reshape(*c.shape[:-2], 30)[..., self._si]
        return M

    # -- eigenvalue method ----------------------------------------------------------------
    def multiplication_matrix(self, c: NDArray) -> NDArray:
        """Multiplication matrix (..., 8, 8) of :math:`f` on the basis, from coefficients (..., 3, 10).

        Block back-substitution by degree: :math:`X_2 = -D_{22}^{-1} M_{2B}`,
        :math:`X_3 = -D_{33}^{-1}(M_{3B} + M_{32} X_2)`,
        :math:`X_4 = -D_{44}^{+}(M_{4B} + M_{42} X_2 + M_{43} X_3)` (needed rows), then
        :math:`A_f` from the products :math:`v \\cdot b`.
        """
        M = self._macaulay(c)
        n4, c2, c3 = self._n4, self._c2, self._c3
        X2 = self._nD22i @ M[..., :3, c3:]
        X3 = self._nD33i @ (M[..., 3:12, c3:] + M[..., 3:12, n4:c2] @ X2)
        W = np.concatenate([X2, X3, np.broadcast_to(np.eye(8), (*c.shape[:-2], 8, 8))], axis=-2)
        X4 = self._nP4 @ (M[..., 12:, n4:] @ W)
        return self._GW @ W + self._G4 @ X4

    def _reduce_one(self, M: NDArray) -> NDArray:
        """:meth:`multiplication_matrix` for one Macaulay matrix, in a work array of this call."""
        n4, c2, c3 = self._n4, self._c2, self._c3
        W = self._W.copy()  # (20, 8): rows X2, X3, then the identity (the template's)
        X2 = W[0:3]
        np.matmul(self._nD22i, M[:3, c3:], out=X2)
        np.matmul(self._nD33i, M[3:12, c3:] + M[3:12, n4:c2] @ X2, out=W[3:12])
        return self._GW @ W + self._G4 @ (self._nP4 @ (M[12:, n4:] @ W))

    def _roots_from_varying(self, var: NDArray) -> NDArray:
        M = self._M_const.copy()
        M[self._var_ri, self._var_ci] = var[self._var_which]
        V = eigenvectors(self._reduce_one(M))
        return (V[1:4] / V[0]).T * self.scale

    def roots(self, b: Sequence[float]) -> NDArray:
        """All 8 complex roots (8, 3) [m] of the equations for line origins ``b`` (9 floats)."""
        return self._roots_from_varying(self.varying(self.dgm.coefficients(b)))

    def roots_batch(self, Bl: NDArray) -> NDArray:
        """All complex roots (N, 8, 3) [m] for lines (N, 3, 3)."""
        A = self.multiplication_matrix(self.coefficients_batch(Bl))
        _, V = np.linalg.eig(A)
        return np.swapaxes(V[:, 1:4, :] / V[:, :1, :], 1, 2) * self.scale

    # -- real modes -----------------------------------------------------------------------
    def real_passive(self, b: Sequence[float], tol: float = TOL) -> list[tuple[float, float, float, int]]:
        """Polished real roots ``(s_A, s_B, s_C, iterations)`` [m] for line origins ``b``."""
        dgm = self.dgm
        cf = dgm.coefficients(b)
        Z = self._roots_from_varying(self.varying(cf))
        L = self.scale
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = cf
        uA, uB, uC = dgm._uu
        kAB, kBC, kCA = dgm._uij
        iAB, iBC, iCA = dgm._inv2d
        out: list[tuple[float, float, float, int]] = []
        for za, zb, zc in Z.tolist():
            x, y, w = za.real, zb.real, zc.real
            if max(abs(za.imag), abs(zb.imag), abs(zc.imag)) > IMAG_TOL * max(L, abs(x), abs(y), abs(w)):
                continue
            # The eigenvectors are usually exact to the stopping rule already: check first.
            eAB = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
            eBC = (c3 + 2.0 * (y * c4 - w * c5) + y * y * uB + w * w * uC - 2.0 * y * w * kBC) * iBC
            eCA = (c6 + 2.0 * (w * c7 - x * c8) + w * w * uC + x * x * uA - 2.0 * w * x * kCA) * iCA
            if max(abs(eAB), abs(eBC), abs(eCA)) > tol:
                try:
                    x, y, w, it, _ = dgm.newton(b, (x, y, w), tol, POLISH_ITER, cf)
                except ConvergenceError:
                    continue
            else:
                it = 0
            for o in out:
                if max(abs(x - o[0]), abs(y - o[1]), abs(w - o[2])) <= DEDUP:
                    break
            else:
                out.append((x, y, w, it))
        return out

    def solve(
        self,
        q_active: ArrayLike,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        tol: float = TOL,
        check_travel: bool = True,
    ) -> list[DGMResult]:
        """Every real assembly mode, feasible ones first, then by :math:`\\lVert s\\rVert_2`.

        Raises:
            NoAssemblyError: no real mode.
        """
        dgm = self.dgm
        qa = dgm.actuators(q_active, check_travel)
        b = dgm.lines(qa)
        modes = [dgm.result(qa, b, (x, y, z), it, options) for x, y, z, it in self.real_passive(b, tol)]
        if not modes:
            raise NoAssemblyError(
                np.array(qa).reshape(3, 2), "the 8 complex roots of the closure equations are all non-real"
            )
        modes.sort(key=_order)
        return modes

    def solve_batch(self, Bl: NDArray, tol: float = TOL) -> tuple[NDArray, NDArray, NDArray]:
        """Real modes of N line sets (N, 3, 3), vectorised.

        Returns:
            ``(S, iterations, valid)``: passive values (N, 8, 3) [m] (NaN where not a real
            mode), polish iterations (N, 8), and the mask (N, 8) of distinct real modes.
        """
        n = Bl.shape[0]
        Z = self.roots_batch(Bl)
        im = np.abs(Z.imag).max(axis=2) / self.scale
        cand = im <= IMAG_TOL * np.maximum(1.0, np.abs(Z.real).max(axis=2) / self.scale)
        S = np.full((n, 8, 3), np.nan)
        iters = np.zeros((n, 8), dtype=int)
        idx = np.argwhere(cand)
        if idx.size:
            Sc, it, ok = self.dgm.newton_batch(Bl[idx[:, 0]], Z.real[idx[:, 0], idx[:, 1]], tol, POLISH_ITER)
            S[idx[ok, 0], idx[ok, 1]] = Sc[ok]
            iters[idx[:, 0], idx[:, 1]] = it
        valid = np.isfinite(S[:, :, 0])
        # Merge duplicates: a mode is dropped if an earlier column holds the same one.
        D = np.abs(S[:, :, None, :] - S[:, None, :, :]).max(axis=3)
        dup = np.tril(np.nan_to_num(D, nan=np.inf) <= DEDUP, k=-1).any(axis=2)
        valid &= ~dup
        S[~valid] = np.nan
        return S, iters, valid


def _order(m: DGMResult) -> tuple[bool, float]:
    j = m.joints
    return (not m.feasible, j[2] * j[2] + j[5] * j[5] + j[8] * j[8])


@dataclass(frozen=True)
class Census:
    """Statistics of the assembly modes over N actuator vectors (:func:`census`).

    Attributes:
        n: Number of actuator vectors.
        real_counts: Histogram: ``real_counts[k]`` vectors with ``k`` real modes (9,).
        feasible_counts: Histogram of the number of modes inside the limits (9,).
        feasible_codes: Histogram of the mode codes of feasible modes (8,).
        min_separation: Smallest distance [m] (2-norm of passive values) from a feasible
            mode to any other real mode.
        min_fold_margin: Largest :math:`\\max_i (P_i - E)\\cdot u_i` [m] over feasible
            modes (negative: every rotule short of the centre, code 0 with margin).
    """

    n: int
    real_counts: NDArray
    feasible_counts: NDArray
    feasible_codes: NDArray
    min_separation: float
    min_fold_margin: float

    def summary(self) -> str:
        """Human-readable lines with percentages."""
        pct = 100.0 / max(self.n, 1)
        real = ", ".join(f"{k}: {c * pct:.2f}%" for k, c in enumerate(self.real_counts) if c)
        feas = ", ".join(f"{k}: {c * pct:.2f}%" for k, c in enumerate(self.feasible_counts) if c)
        codes = ", ".join(f"{k}: {c}" for k, c in enumerate(self.feasible_codes) if c)
        return (
            f"{self.n} actuator vectors\n  real modes: {real}\n  feasible modes: {feas}\n"
            f"  codes of feasible modes: {codes}\n"
            f"  min distance feasible -> other mode: {self.min_separation * 1e3:.3f} mm\n"
            f"  max (P_i - E).u_i over feasible modes: {self.min_fold_margin * 1e3:.3f} mm"
        )


def census(ms: ModeSolver, Q: ArrayLike, chunk: int = 2000, progress: bool = True) -> Census:
    """Count real and feasible modes over actuator vectors ``Q`` (N, 3, 2) [m].

    Vectorised per chunk (:meth:`ModeSolver.solve_batch`), with a tqdm bar.
    """
    from ..progress import tqdm  # start-up: the progress bar loads with the first census

    dgm = ms.dgm
    Qa = dgm.actuators_batch(Q, check_travel=False)
    n = Qa.shape[0]
    real_counts = np.zeros(9, dtype=int)
    feas_counts = np.zeros(9, dtype=int)
    codes = np.zeros(8, dtype=int)
    sep, margin = math.inf, -math.inf
    for start in tqdm(range(0, n, chunk), disable=not progress, desc="DGM census"):
        Qc = Qa[start : start + chunk]
        Bl = dgm.lines_batch(Qc)
        S, it, valid = ms.solve_batch(Bl)
        m = Qc.shape[0]
        rows, cols = np.nonzero(valid)
        res = dgm.result_batch(Qc[rows], S[rows, cols], it[rows, cols], DEFAULT_POSE_OPTIONS)
        feas = np.zeros((m, 8), dtype=bool)
        feas[rows, cols] = res.feasible
        real_counts += np.bincount(valid.sum(axis=1), minlength=9)
        feas_counts += np.bincount(feas.sum(axis=1), minlength=9)
        codes += np.bincount(res.mode[res.feasible], minlength=8)
        if res.feasible.any():
            fr = np.flatnonzero(res.feasible)
            P = Bl[rows[fr]] + S[rows[fr], cols[fr]][:, :, None] * dgm.u
            side = np.einsum("nik,ik->ni", P - res.translation[fr, None, :], dgm.u).max(axis=1)
            margin = max(margin, float(side.max()))
            Sf = S[rows[fr], cols[fr]]
            Dn = np.linalg.norm(S[rows[fr]] - Sf[:, None, :], axis=2)
            Dn[np.arange(fr.size), cols[fr]] = np.inf
            Dn = np.nan_to_num(Dn, nan=np.inf)
            sep = min(sep, float(Dn.min()))
    return Census(n, real_counts, feas_counts, codes, sep, margin)


__all__ = ["DEDUP", "KAPPA", "Census", "ModeSolver", "census"]
