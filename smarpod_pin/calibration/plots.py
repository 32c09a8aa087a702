"""Calibration figures (matplotlib), each returned as a :class:`matplotlib.figure.Figure`.

- :func:`singular_values`: spectra of the scaled identification Jacobians and the rank threshold.
- :func:`residual_rms`: RMS residual per component before and after calibration.
- :func:`parameter_errors`: normalised estimation errors against a known truth, with the 3-sigma band.
- :func:`prediction_errors`: cumulative distributions of validation pose errors.
- :func:`design_curves`: a precision metric against the number of measurements.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .identifiability import Identifiability
from .identification import DISPLAY, CalibrationResult
from .validation import PredictionErrors

#: Below this ratio :math:`s_k / s_1` a singular value is rounding, not data: LAPACK computes the
#: singular values of a float64 matrix with an absolute error of about
#: :math:`\varepsilon\,s_1 \sqrt{m n}`, below :math:`10^{-13} s_1` for the campaigns here (up to
#: :math:`10^4` rows, 42 columns). :func:`singular_values` draws such values on this floor, so that a
#: figure shows the same thing on every CPU.
ROUNDING_FLOOR: float = 1e-12


def singular_values(spectra: Mapping[str, Identifiability]) -> Figure:
    """Normalised singular values :math:`s_k / s_1` of each labelled analysis, log scale.

    Ratios below :data:`ROUNDING_FLOOR` (rounding of the SVD, which differs between CPUs) are
    drawn on the floor, in the shaded band.
    """
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    rtol = None
    for label, ident in spectra.items():
        s = ident.singular_values
        s = np.maximum(s / s[0], ROUNDING_FLOOR)
        ax.semilogy(np.arange(1, len(s) + 1), s, "o-", ms=3, label=f"{label} (rank {ident.rank})")
        rtol = ident.rtol
    if rtol is not None:
        ax.axhline(rtol, color="k", ls="--", lw=0.8, label=f"rank threshold {rtol:.0e}")
    ax.set_ylim(ROUNDING_FLOOR / 10, 10)
    ax.axhspan(ROUNDING_FLOOR / 10, ROUNDING_FLOOR, color="0.88", lw=0,
               label=f"rounding (below {ROUNDING_FLOOR:.0e})")
    ax.set_xlabel("singular value index")
    ax.set_ylabel("s_k / s_1 (typical units)")
    ax.set_title("Identification Jacobian spectra")
    ax.legend(fontsize=8)
    return fig


def residual_rms(result: CalibrationResult) -> Figure:
    """RMS residual per measured component, base geometry against calibrated, log scale (um, urad)."""
    blocks = list(zip(result.before.blocks, result.after.blocks))
    fig = Figure(figsize=(3.2 * len(blocks) + 1.0, 3.4), layout="constrained")
    for k, (b0, b1) in enumerate(blocks):
        ax = fig.add_subplot(1, len(blocks), k + 1)
        names = [n for n, _ in b0.columns]
        f = np.array([DISPLAY[u][1] for _, u in b0.columns])
        x = np.arange(len(names))
        ax.bar(x - 0.2, b0.rms * f, 0.4, label="base")
        ax.bar(x + 0.2, b1.rms * f, 0.4, label="calibrated")
        ax.set_yscale("log")
        ax.set_xticks(x, names)
        units = sorted({DISPLAY[u][0] for _, u in b0.columns})
        ax.set_ylabel(f"RMS residual [{', '.join(units)}]")
        ax.set_title(f"{b0.kind} ({b0.rows} rows)")
        ax.legend(fontsize=8)
    return fig


def parameter_errors(result: CalibrationResult, truth: ArrayLike) -> Figure:
    """``(estimate - truth) / std`` of each estimated parameter, with the +-3 band.

    ``truth`` (len(result.estimated),) is the true value of each estimated parameter (for
    a synthetic robot: its representative with the unidentifiable ones held, see the tests).
    """
    t = np.asarray(truth, dtype=float)
    z = (result.theta - t) / result.std
    fig = Figure(figsize=(max(6.4, 0.22 * len(z) + 1.5), 3.6), layout="constrained")
    ax = fig.add_subplot()
    ax.axhspan(-3, 3, color="0.9", label="3 sigma")
    ax.plot(np.arange(len(z)), z, "o", ms=4)
    ax.set_xticks(np.arange(len(z)), result.estimated.names, rotation=90, fontsize=7)
    ax.set_ylabel("(estimate - truth) / std")
    ax.set_title(f"Estimation errors, max |z| = {np.abs(z).max():.2f}")
    ax.legend(fontsize=8)
    return fig


def prediction_errors(errors: Mapping[str, PredictionErrors]) -> Figure:
    """Cumulative distributions of the position [um] and rotation [urad] errors of each model."""
    fig = Figure(figsize=(8.0, 3.4), layout="constrained")
    axes = [fig.add_subplot(1, 2, k + 1) for k in range(2)]
    for label, e in errors.items():
        for ax, v, f in ((axes[0], e.position, 1e6), (axes[1], e.rotation, 1e6)):
            x = np.sort(v * f)
            ax.semilogx(x, np.arange(1, len(x) + 1) / len(x), label=label)
    axes[0].set_xlabel("position error of E [um]")
    axes[1].set_xlabel("rotation error [urad]")
    for ax in axes:
        ax.set_ylabel("fraction of validation poses")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    return fig


def design_curves(curves: Mapping[str, Sequence[float]], target: float | None = None,
                  ylabel: str = "predicted position std [um]", scale: float = 1e6) -> Figure:
    """Precision metric (times ``scale``) against the number of measurements, log-log."""
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    for label, c in curves.items():
        y = np.asarray(c, dtype=float) * scale
        n = np.arange(1, len(y) + 1)
        ok = np.isfinite(y)
        ax.loglog(n[ok], y[ok], label=label)
    if target is not None:
        ax.axhline(target * scale, color="k", ls="--", lw=0.8, label="target")
    ax.set_xlabel("number of measurements")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return fig
