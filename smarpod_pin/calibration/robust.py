r"""Robust residual scale: how large the residuals are, measured without the outliers' say.

A robust loss (:class:`~.solver.Loss`) weighs each whitened residual :math:`r_i` (measured minus
predicted over its stated standard deviation) by how far it is from the bulk, and the outlier
rule flags the rows far beyond it. Both need the bulk's scale. Taking it from the stated sigmas
(:math:`s = 1`) fails as soon as the model misses something every row sees: an unmodelled sensor
non-linearity of 5 µm under a 1 µm instrument puts most residuals beyond the loss's quadratic
zone (the fit then crawls like an :math:`L_1` fit) and beyond the outlier threshold (every row
flagged). So the scale is estimated from the residuals themselves, per block (one kind of
measurement, one instrument), and refreshed as the fit goes.

Estimator
---------
For the :math:`n_b` whitened residuals of block :math:`b` (all its rows' components),

.. math:: \hat s_b = c\, \operatorname{med}_i |r_i - \operatorname{med}_j r_j| \,\sqrt{m/(m - p)},
   \qquad c = 1/\Phi^{-1}(3/4) = 1.4826,

the median absolute deviation (MAD) made consistent for normal residuals (:math:`\hat s = \sigma`
for residuals of standard deviation :math:`\sigma`: in stated sigmas, 1 when they are right),
times the degrees-of-freedom factor of a fit of :math:`p` parameters to :math:`m` residuals (a
fitted residual has the variance :math:`\sigma^2(1 - h_{ii})`, mean leverage :math:`p/m`). Half
the residuals of a block can be arbitrarily wrong before :math:`\hat s_b` follows them (the MAD's
50 % breakdown point). A zero MAD (exact data) is raised to :data:`MIN_SCALE`.

Spread and range
----------------
For :math:`n` normal residuals, :math:`\hat s/\sigma` is asymptotically normal with the standard
deviation :math:`\kappa/\sqrt n`, :math:`\kappa = c \sqrt{p(1-p)}/(2\varphi(q))` at :math:`p = 1/2`,
:math:`q = \Phi^{-1}(3/4)`: :math:`\kappa` = :data:`MAD_SPREAD` = 1.1664 (the sample standard
deviation's is :math:`1/\sqrt 2`: the MAD has 37 % of its efficiency). The two-sided 99 % range of
:math:`\hat s_b` when the stated sigmas are right is :math:`1 \pm z_{0.995}\, \kappa/\sqrt{n_b}`
(:attr:`ResidualScale.range`), about 1 +- 0.1 for 900 residuals. Outside it, the data and the
stated sigmas disagree on the bulk of the rows, which outliers cannot do: the model misses
something the data see (an unmodelled sensor non-linearity, geometry the error model cannot
absorb) or the sigmas are wrong (:meth:`ResidualScale.note`).

Fit (:func:`robust_fit`)
------------------------
Alternate: with the scales :math:`\hat s` fixed, minimise :math:`\tfrac12\sum_i \hat s_{b(i)}^2\,
\rho(r_i^2/\hat s_{b(i)}^2)` (Levenberg-Marquardt, :func:`~.solver.levenberg_marquardt`, to its
Gauss-Newton stopping rule, :data:`SCALE_STEP_TOL` while the scale moves); recompute :math:`\hat s`
from the residuals there; once no block's scale moved by more than :data:`SCALE_RTOL` relative (a
fortieth of the scale's own statistical spread for 900 residuals), a last run to the fit's own
tolerance at that scale, and the scale measured again (refreshing on if it moved). The first
scales come from the residuals at the start, large on an uncalibrated geometry, so the first run
is nearly least squares and the scale shrinks onto the bulk's in a few refreshes.

Outlier rule (:func:`outlier_threshold`)
----------------------------------------
Row :math:`k` of block :math:`b` (:math:`m_b` residuals) is an outlier when its squared
whitened residual norm exceeds :math:`\hat s_b^2\, \chi^2_{m_b}(1 - \alpha/N)` (:math:`N` rows in
all): on residuals normal of scale :math:`\hat s_b`, a chance :math:`\alpha` that any row at all
is flagged. More than half a block's rows beyond it is no minority of gross errors: the fit is
refused then (:func:`check_breakdown`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import gammainccinv, ndtri

from .._validate import finite_array, integer, positive, real, real_array
from ..exceptions import CalibrationError, InvalidInputError, ResidualScaleConvergenceError, ShapeError
from ._checks import fraction
from .solver import SCALES, LMResult, Loss, levenberg_marquardt

#: Consistency factor of the MAD for normal residuals, :math:`1/\Phi^{-1}(3/4)`.
MAD_CONSISTENCY: float = float(1.0 / ndtri(0.75))
#: Asymptotic standard deviation of the consistent MAD over :math:`\sigma`, times :math:`\sqrt n`.
MAD_SPREAD: float = float(MAD_CONSISTENCY * 0.5 * math.sqrt(2.0 * math.pi)
                          / (2.0 * math.exp(-0.5 * ndtri(0.75) ** 2)))
#: Two-sided probability of :attr:`ResidualScale.range`.
SCALE_LEVEL: float = 0.99
#: Relative change of every block's scale below which the refreshes stop.
SCALE_RTOL: float = 1e-3
#: Stopping tolerance of the Levenberg-Marquardt runs between scale refreshes [standard deviations]:
#: a step of a tenth of a standard deviation moves the residuals' MAD by far less than
#: :data:`SCALE_RTOL`; the last run, at the settled scale, goes to the fit's own tolerance.
SCALE_STEP_TOL: float = 0.1
#: Most scale refreshes of :func:`robust_fit`.
MAX_REFRESHES: int = 50
#: Smallest scale [stated sigmas]: a floor for exact data (zero MAD).
MIN_SCALE: float = 1e-6


def mad_scale(r: NDArray, dof_factor: float = 1.0) -> float:
    r""":math:`c\,\operatorname{med}|r - \operatorname{med} r|` times ``dof_factor`` [units of ``r``]
    (module docstring), at least :data:`MIN_SCALE`."""
    r = finite_array("r", r, (None,), "(n,) residuals, n >= 1")
    if not r.size:
        raise ShapeError("r", "(n,) residuals, n >= 1", r.shape)
    dof_factor = real("dof_factor", dof_factor, "(dimensionless)", lo=1.0)
    return max(MIN_SCALE, MAD_CONSISTENCY * float(np.median(np.abs(r - np.median(r)))) * dof_factor)


def robust_rms(r: NDArray) -> float:
    r""":math:`c\,\operatorname{med}|r|`: the root mean square of normal errors of mean zero, which a
    minority of gross errors moves little (about zero, as a root mean square: a bias counts) [unit of r]."""
    a = real_array("r", r, "(...) errors")
    if not a.size or not np.isfinite(a).all():
        raise InvalidInputError(f"r must hold at least one error, all finite (shape {a.shape})")
    return MAD_CONSISTENCY * float(np.median(np.abs(a)))


def scale_range(size: int, level: float = SCALE_LEVEL) -> tuple[float, float]:
    r"""Two-sided ``level`` range of :math:`\hat s/\sigma` from ``size`` normal residuals:
    :math:`1 \pm z\,\kappa/\sqrt{n}` (module docstring)."""
    size = integer("size", size, lo=1)
    level = fraction("level", level)
    half = float(ndtri(0.5 + level / 2.0)) * MAD_SPREAD / math.sqrt(max(1, size))
    return max(0.0, 1.0 - half), 1.0 + half


def outlier_threshold(m: int, rows: int, alpha: float, scale: float = 1.0) -> float:
    r""":math:`s^2\,\chi^2_m(1 - \alpha/N)`: the squared whitened norm beyond which one of ``rows`` rows of
    ``m`` residuals is an outlier (module docstring) [-]."""
    m, rows = integer("m", m, lo=1), integer("rows", rows, lo=1)
    alpha = fraction("alpha", alpha)
    scale = positive("scale", scale, "stated sigmas")
    return scale**2 * float(2.0 * gammainccinv(m / 2.0, alpha / rows))


@dataclass(frozen=True)
class ResidualScale:
    """The robust scale of one block's whitened residuals.

    Attributes:
        kind: The block (``"poses"``...).
        scale: :math:`\\hat s` [stated sigmas]: 1 when the stated sigmas describe the residuals.
        size: Residuals it is computed from.
        stated: The block's stated sigmas (medians over its rows), by name with the unit
            (``"translation_um"``, ``"rotation_urad"``, ``"actuator_nm"``, ``"sigma_um"``).
    """

    kind: str
    scale: float
    size: int
    stated: dict[str, float] = field(default_factory=dict)

    @property
    def range(self) -> tuple[float, float]:
        """Its two-sided 99 % range when the stated sigmas are right [stated sigmas]."""
        return scale_range(self.size)

    @property
    def agrees(self) -> bool:
        """Whether :attr:`scale` is within :attr:`range`."""
        lo, hi = self.range
        return lo <= self.scale <= hi

    def stated_text(self) -> str:
        """The stated sigmas, e.g. ``"1 um, 20 urad, actuators 1 nm"`` (each key ends with its unit)."""
        return ", ".join(f"{'actuators ' if k == 'actuator_nm' else ''}{v:.3g} {k.rsplit('_', 1)[1]}"
                         for k, v in self.stated.items())

    def line(self) -> str:
        """``  poses  2.31 x the stated sigmas (1 um, 20 urad, actuators 1 nm), ...: 99 % range ...``."""
        lo, hi = self.range
        stated = f" ({self.stated_text()})" if self.stated else ""
        return (f"  {self.kind:<20} {self.scale:.3g} x the stated sigmas{stated}, from {self.size} "
                f"residuals; 99 % range {lo:.3g} to {hi:.3g} if they are right")

    def note(self) -> str | None:
        """What a scale outside :attr:`range` means, or ``None`` within it."""
        lo, hi = self.range
        head = (f"robust residual scale of the {self.kind}: {self.scale:.3g} stated sigmas (1.4826 MAD of "
                f"{self.size} whitened residuals)")
        if self.scale > hi:
            return (f"{head}, above its 99 % range [{lo:.3g}, {hi:.3g}] if the stated sigmas were right: the "
                    "model misses something most rows see (an unmodelled sensor non-linearity: fit a sensor "
                    "model, sensor_model='poly:3+periodic:1.0' or --sensor-model; geometry the error model "
                    "cannot absorb) or the stated sigmas are too small; outliers alone cannot move it")
        if self.scale < lo:
            return (f"{head}, below its 99 % range [{lo:.3g}, {hi:.3g}] if the stated sigmas were right: "
                    "the stated sigmas are too large")
        return None


def block_scales(r: NDArray, groups: NDArray, kinds: Sequence[str], dof_factor: float = 1.0,
                 stated: Sequence[dict[str, float]] | None = None) -> tuple[ResidualScale, ...]:
    """The :class:`ResidualScale` of each block: ``groups`` (m,) gives each residual's block in ``kinds``
    (``stated``: each block's stated sigmas, :func:`stated_sigmas`)."""
    out = []
    for b, k in enumerate(kinds):
        part = r[groups == b]
        out.append(ResidualScale(k, mad_scale(part, dof_factor), part.size,
                                 {} if stated is None else dict(stated[b])))
    return tuple(out)


def stated_sigmas(meas: Any) -> dict[str, float]:
    """A measurement block's stated sigmas (medians over its rows), display units (:class:`ResidualScale`)."""
    names = (("sigma_translation", "translation_um", 1e6), ("sigma_rotation", "rotation_urad", 1e6),
             ("sigma", "sigma_um", 1e6), ("sigma_actuator", "actuator_nm", 1e9))
    return {key: float(np.median(getattr(meas, attr))) * f for attr, key, f in names if hasattr(meas, attr)}


@dataclass(frozen=True)
class RobustSolution:
    """Result of :func:`robust_fit`.

    Attributes:
        solution: The last Levenberg-Marquardt run (its ``iterations`` and ``history`` those of every run).
        scales: The residual scales at the solution, one per block.
        refreshes: Scale refreshes after the first.
    """

    solution: LMResult
    scales: tuple[ResidualScale, ...]
    refreshes: int


def robust_fit(
    fun: Callable[[NDArray], tuple[NDArray, NDArray]],
    z0: NDArray,
    loss: Loss,
    groups: NDArray,
    kinds: Sequence[str],
    n_params: int,
    tol: float,
    max_iter: int,
    progress: bool = True,
    estimate_scale: bool = True,
    stated: Sequence[dict[str, float]] | None = None,
) -> RobustSolution:
    """Minimise the robust cost with the residual scales refreshed (module docstring).

    Args:
        fun: ``fun(z) -> (r, J)``, whitened residuals (m,) and Jacobian.
        z0: Start.
        loss: The loss (its scale in residual scales).
        groups: Block of each residual (m,), indices into ``kinds``.
        kinds: Block names.
        n_params: Parameters fitted (the degrees-of-freedom factor).
        tol: Levenberg-Marquardt's stopping tolerance [standard deviations].
        max_iter: Iteration cap of each Levenberg-Marquardt run.
        progress: Progress bars.
        estimate_scale: ``False``: the stated sigmas' scale (1) throughout, one run; the scales are
            still measured at the solution (and reported).
        stated: Each block's stated sigmas, for the report (:func:`stated_sigmas`).

    Raises:
        IdentificationConvergenceError: a run not converged.
        ResidualScaleConvergenceError: the scales still moving after :data:`MAX_REFRESHES`
            refreshes (its residual is the last relative change, its tolerance :data:`SCALE_RTOL`).
    """
    g = np.asarray(groups, dtype=int)
    m = g.size
    dof = math.sqrt(m / max(1, m - n_params))
    last: dict[bytes, tuple[NDArray, NDArray]] = {}

    def cached(z: NDArray) -> tuple[NDArray, NDArray]:
        # a run ends where the next one starts: its residuals and Jacobian there are evaluated once
        key = np.asarray(z, dtype=float).tobytes()
        if key not in last:
            last.clear()
            last[key] = fun(z)
        return last[key]

    def measure(r: NDArray) -> tuple[tuple[ResidualScale, ...], NDArray]:
        scales = block_scales(r, g, kinds, dof, stated)
        return scales, np.array([sc.scale for sc in scales])

    z = np.asarray(z0, dtype=float)
    s = measure(cached(z)[0])[1] if estimate_scale else np.ones(len(kinds))
    iterations, history = 0, []
    loose = estimate_scale and tol < SCALE_STEP_TOL  # the runs between refreshes stop at SCALE_STEP_TOL
    for refresh in range(MAX_REFRESHES + 1):
        run_tol = SCALE_STEP_TOL if loose else tol
        sol = levenberg_marquardt(cached, z, tol=run_tol, max_iter=max_iter, progress=progress, loss=loss,
                                  scale=s[g])
        iterations += sol.iterations
        history += list(sol.history)
        z = sol.z
        scales, new = measure(sol.residual)
        change = float(np.max(np.abs(new / s - 1.0)))
        if not estimate_scale or (change <= SCALE_RTOL and not loose):
            out = replace(sol, iterations=iterations, history=tuple(history))
            return RobustSolution(out, scales, refresh)
        loose = loose and change > SCALE_RTOL  # settled: the last run to ``tol`` (at the settled scale)
        s = new
    raise ResidualScaleConvergenceError(f"calibration ({loss.kind} loss, residual scale)", change, SCALE_RTOL,
                                        MAX_REFRESHES)


def check_breakdown(flagged: dict[str, int], rows: dict[str, int], scales: Sequence[ResidualScale],
                    stated: bool = False) -> None:
    """Refuse a robust fit that flags more than half the rows of a block (module docstring).

    Args:
        flagged: Rows flagged per block.
        rows: Rows per block.
        scales: The blocks' residual scales (named in the message).
        stated: Whether the rule used the stated sigmas (``robust_scale="stated"``; said in the message).

    Raises:
        CalibrationError: a block with more than half its rows flagged.
    """
    for kind, n in rows.items():
        k = flagged.get(kind, 0)
        if 2 * k > n:
            sc = next((s for s in scales if s.kind == kind), None)
            where = f" (robust residual scale {sc.scale:.3g} stated sigmas)" if sc is not None else ""
            raise CalibrationError(
                f"the robust fit flags {k} of the {n} {kind} rows as outliers{where}: more than half, which "
                "no minority of gross errors explains; the model misses something most rows see (an "
                "unmodelled "
                "sensor non-linearity: fit a sensor model, sensor_model='poly:3+periodic:1.0' or "
                "--sensor-model; geometry the error model cannot absorb) or the stated sigmas are far too "
                "small" + ("; the rule used the stated sigmas (robust_scale 'stated'): the default, 'mad', "
                           "measures the residuals' scale instead" if stated else ""))


__all__ = [
    "MAD_CONSISTENCY",
    "MAD_SPREAD",
    "SCALES",
    "ResidualScale",
    "RobustSolution",
    "block_scales",
    "check_breakdown",
    "mad_scale",
    "outlier_threshold",
    "robust_fit",
    "robust_rms",
    "scale_range",
    "stated_sigmas",
]
