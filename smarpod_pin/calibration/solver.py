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

Robust losses (:class:`Loss`): the cost becomes :math:`\tfrac12 \sum_i \rho(r_i^2)` over the
whitened residuals, with the scale :math:`c` in standard deviations,

- Huber: :math:`\rho(s) = s` for :math:`s \le c^2`, :math:`2c\sqrt s - c^2` beyond (quadratic
  near zero, linear in :math:`|r|` beyond :math:`c`; default :math:`c = 1.345`, 95 % efficiency
  on normal residuals);
- Cauchy: :math:`\rho(s) = c^2 \ln(1 + s/c^2)` (default :math:`c = 2.385`, 95 % efficiency).

Each iteration solves the same equations with the reweighted residuals and Jacobian
:math:`\sqrt{\rho'(r_i^2)}\, r_i` and :math:`\sqrt{\rho'(r_i^2)}\, J_i` (iteratively reweighted
least squares: the gradient of the robust cost is exactly :math:`J^\top \rho'\, r`; the Hessian
drops the :math:`\rho''` term), accepts a step if it lowers the robust cost, and stops by the
same rule on the reweighted system: at :math:`\ell = 0` the robust cost is stationary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validate import option, positive
from ..exceptions import IdentificationConvergenceError
from ..progress import tqdm

#: Default stopping tolerance: Mahalanobis length of the Gauss-Newton step [standard deviations].
TOL: float = 1e-3

#: How a robust fit scales the residuals: ``"mad"`` (estimated from them,
#: :mod:`smarpod_pin.calibration.robust`) or ``"stated"`` (the stated sigmas).
SCALES: tuple[str, ...] = ("mad", "stated")

#: Robust losses and their default scales [standard deviations] (95 % efficiency on normal residuals).
LOSSES: dict[str, float] = {"huber": 1.345, "cauchy": 2.385}


@dataclass(frozen=True)
class Loss:
    r"""A robust loss :math:`\rho` of the squared whitened residuals (module docstring).

    Attributes:
        kind: ``"huber"`` or ``"cauchy"``.
        scale: :math:`c` [standard deviations], positive.
    """

    kind: str
    scale: float

    @classmethod
    def make(cls, kind: str, scale: float | None = None) -> Loss:
        """``kind`` with ``scale`` [standard deviations] (default :data:`LOSSES`).

        Raises:
            UnknownOptionError: an unknown ``kind``. OutOfRangeError: a scale not positive.
        """
        option("loss", kind, tuple(LOSSES))
        c = LOSSES[kind] if scale is None else positive("scale", scale, "standard deviations")
        return cls(kind, float(c))

    def rho(self, s: NDArray) -> NDArray:
        r""":math:`\rho(s)` of squared residuals ``s``."""
        c2 = self.scale**2
        if self.kind == "huber":
            return np.where(s <= c2, s, 2.0 * self.scale * np.sqrt(s) - c2)
        return c2 * np.log1p(s / c2)

    def weight(self, s: NDArray) -> NDArray:
        r""":math:`\rho'(s)` of squared residuals ``s`` (1 at zero, decreasing)."""
        c2 = self.scale**2
        if self.kind == "huber":
            return np.where(s <= c2, 1.0, self.scale / np.sqrt(np.maximum(s, c2)))
        return 1.0 / (1.0 + s / c2)


@dataclass(frozen=True)
class LMResult:
    r"""Result of :func:`levenberg_marquardt`.

    Attributes:
        z: Solution (n,).
        residual: Whitened residuals there (m,) (not reweighted).
        jacobian: Their Jacobian (m, n) (not reweighted).
        cost: :math:`\tfrac12 |r|^2` (with a loss: :math:`\tfrac12 \sum \rho(r_i^2)`).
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
    loss: Loss | None = None,
    scale: NDArray | None = None,
) -> LMResult:
    r"""Minimise :math:`\tfrac12|r(z)|^2` (with a ``loss``: :math:`\tfrac12\sum\rho(r_i^2)`) from ``z0``;
    ``fun(z)`` returns ``(r, J)``.

    With a ``loss`` and ``scale`` (m,) (each residual's scale [standard deviations], e.g. the robust
    scale of :mod:`smarpod_pin.calibration.robust`), the cost is
    :math:`\tfrac12\sum_i s_i^2 \rho(r_i^2/s_i^2)`: the loss's scale :math:`c` counts in :math:`s_i`, and the
    cost is still :math:`\tfrac12 |r|^2` where every residual is in the quadratic zone.

    Raises:
        IdentificationConvergenceError: ``tol`` not reached within ``max_iter`` Jacobian evaluations,
            or no step lowers the cost (:math:`\lambda > 10^{12}`); its residual is the
            last step's Mahalanobis length [standard deviations].
    """
    if loss is None:

        def system(z: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray, float]:
            r, J = fun(z)
            return r, J, r, J, 0.5 * float(r @ r)

        return _lm(system, z0, tol, max_iter, lam0, progress, desc, "", gn_at_zero=True)

    s2 = 1.0 if scale is None else np.asarray(scale, dtype=float) ** 2

    def weighted(z: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray, float]:
        # the robust cost, iteratively reweighted (module docstring)
        r, J = fun(z)
        u = r * r / s2
        w = np.sqrt(loss.weight(u))
        return r, J, w * r, w[:, None] * J, 0.5 * float(np.sum(s2 * loss.rho(u)))

    what, label = f"{loss.kind} loss, ", f"{desc} ({loss.kind})"
    return _lm(weighted, z0, tol, max_iter, lam0, progress, desc, what, label)


def _lm(
    system: Callable[[NDArray], tuple[NDArray, NDArray, NDArray, NDArray, float]],
    z0: NDArray,
    tol: float,
    max_iter: int,
    lam0: float,
    progress: bool,
    desc: str,
    what: str,
    bar_desc: str | None = None,
    gn_at_zero: bool = False,
) -> LMResult:
    """The Levenberg-Marquardt loop of :func:`levenberg_marquardt`.

    ``system(z)`` gives ``(r, J, r_s, J_s, cost)``: the residuals and Jacobian reported, those
    of the system solved (the same for least squares, reweighted with a loss) and the cost.
    ``what`` prefixes the method in the error messages, ``bar_desc`` labels the progress bar
    (default ``desc``); ``gn_at_zero``: with ``lambda = 0`` take the Gauss-Newton step itself.
    """
    z = np.array(z0, dtype=float)
    r, J, rs, Js, cost = system(z)
    history = [cost]
    lam = lam0
    ell = np.inf
    bar = tqdm(total=max_iter, desc=desc if bar_desc is None else bar_desc, disable=not progress, unit="it",
               leave=False)
    try:
        for it in range(max_iter + 1):
            step_gn = np.linalg.lstsq(Js, -rs, rcond=None)[0]
            ell = float(np.linalg.norm(Js @ step_gn))
            bar.set_postfix(cost=f"{cost:.6g}", step_sigma=f"{ell:.2e}")
            if ell <= tol:
                return LMResult(z, r, J, cost, ell, it, tuple(history))
            if it == max_iter:
                break
            JTJ = Js.T @ Js
            g = Js.T @ rs
            D = np.diag(np.diag(JTJ))
            while True:
                step = step_gn if gn_at_zero and not lam > 0 else np.linalg.solve(JTJ + lam * D, -g)
                new = system(z + step)
                if new[4] < cost:
                    z = z + step
                    r, J, rs, Js, cost = new
                    lam = max(lam / 10.0, 1e-12)
                    history.append(cost)
                    break
                lam *= 10.0
                if lam > 1e12:
                    raise IdentificationConvergenceError(
                        f"{desc} ({what}Levenberg-Marquardt: no descent step)", ell, tol, it)
            bar.update(1)
    finally:
        bar.close()
    raise IdentificationConvergenceError(f"{desc} ({what}Levenberg-Marquardt)", ell, tol, max_iter)
