r"""Levenberg-Marquardt on whitened residuals, stopped by the Gauss-Newton decrement.

Minimises :math:`f(z) = \tfrac12 |r(z)|^2` (``r`` whitened, so unit variance). Steps
solve :math:`(J^\top J + \lambda\, \mathrm{diag}\, J^\top J)\, \delta = -J^\top r`
(Marquardt's scaling); a step is kept if it lowers :math:`f`, then
:math:`\lambda \leftarrow \lambda/10`, else :math:`\lambda \leftarrow 10 \lambda`.

Stopping rule: the Gauss-Newton step :math:`\delta_{GN} = -J^+ r` has the
Mahalanobis length :math:`\ell = |J \delta_{GN}|` (its size in standard deviations of
the estimate, whose covariance is :math:`(J^\top J)^{-1}`), and no parameter is off
its optimum by more than :math:`\ell` standard deviations. The solver stops when
:math:`\ell \le` ``tol`` (default 1e-3: the remaining error is a thousandth of the
statistical one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import IdentificationConvergenceError
from ..progress import tqdm

#: Default stopping tolerance: Mahalanobis length of the Gauss-Newton step [standard deviations].
TOL: float = 1e-3


@dataclass(frozen=True)
class LMResult:
    """Result of :func:`levenberg_marquardt`.

    Attributes:
        z: Solution (n,).
        residual: Whitened residuals there (m,).
        jacobian: Their Jacobian (m, n).
        cost: :math:`\\tfrac12 |r|^2`.
        step_sigma: Mahalanobis length of the last Gauss-Newton step [standard deviations].
        iterations: Jacobian evaluations after the first.
        history: Cost after each accepted step (first: the start).
    """

    z: NDArray
    residual: NDArray
    jacobian: NDArray
    cost: float
    step_sigma: float
    iterations: int
    history: tuple[float, ...]


def levenberg_marquardt(
    fun: Callable[[NDArray], tuple[NDArray, NDArray]],
    z0: NDArray,
    tol: float = TOL,
    max_iter: int = 50,
    lam0: float = 1e-4,
    progress: bool = True,
    desc: str = "calibration",
) -> LMResult:
    """Minimise :math:`\\tfrac12|r(z)|^2` from ``z0``; ``fun(z)`` returns ``(r, J)``.

    Raises:
        IdentificationConvergenceError: ``tol`` not reached within ``max_iter`` Jacobian evaluations,
            or no step lowers the cost (:math:`\\lambda > 10^{12}`); its residual is the
            last step's Mahalanobis length [standard deviations].
    """
    z = np.array(z0, dtype=float)
    r, J = fun(z)
    cost = 0.5 * float(r @ r)
    history = [cost]
    lam = lam0
    ell = np.inf
    bar = tqdm(total=max_iter, desc=desc, disable=not progress, unit="it", leave=False)
    try:
        for it in range(max_iter + 1):
            step_gn = np.linalg.lstsq(J, -r, rcond=None)[0]
            ell = float(np.linalg.norm(J @ step_gn))
            bar.set_postfix(cost=f"{cost:.6g}", step_sigma=f"{ell:.2e}")
            if ell <= tol:
                return LMResult(z, r, J, cost, ell, it, tuple(history))
            if it == max_iter:
                break
            JTJ = J.T @ J
            g = J.T @ r
            D = np.diag(np.diag(JTJ))
            while True:
                step = np.linalg.solve(JTJ + lam * D, -g) if lam > 0 else step_gn
                r_new, J_new = fun(z + step)
                cost_new = 0.5 * float(r_new @ r_new)
                if cost_new < cost:
                    z, r, J, cost = z + step, r_new, J_new, cost_new
                    lam = max(lam / 10.0, 1e-12)
                    history.append(cost)
                    break
                lam *= 10.0
                if lam > 1e12:
                    raise IdentificationConvergenceError(
                        f"{desc} (Levenberg-Marquardt: no descent step)", ell, tol, it)
            bar.update(1)
    finally:
        bar.close()
    raise IdentificationConvergenceError(f"{desc} (Levenberg-Marquardt)", ell, tol, max_iter)
