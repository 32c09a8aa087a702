r"""Validation: how well a model predicts measurements it was not fitted to.

:meth:`CalibrationResult.validate <.identification.CalibrationResult.validate>` (with
:func:`validation_of`) takes held-out measurements of any kind and returns, per kind, the
prediction errors of the calibrated model and of the base geometry, in the measurements' own
frame: the residuals *measured - predicted* of :mod:`.models` (instrument-frame poses through the calibrated
registration :math:`{}^B M_I`, :math:`{}^P M_T`, the base geometry through the closed-form one
it started from; distance targets and interferometer runs of the fit through their
calibrated points and cosine errors, new ones at their given values), as root mean squares
**over every coordinate of every row**:

.. math:: \mathrm{rms}_t = \Big(\frac{1}{3N} \sum_{k=1}^N \sum_{j=1}^3 r_{kj}^2\Big)^{1/2},

so that noise alone gives its sigma (a pose's position, per coordinate; its rotation error
:math:`\log(R_m R^\top)`, per component; a displacement's or a distance's value). With the
figures come the whitened :math:`\chi^2` of the held-out rows and its expectation
:math:`m + \mathrm{tr}(\tilde J C \tilde J^\top)` when the model is right (:math:`m` residuals
of unit variance, plus the calibrated parameters' own uncertainty :math:`C` carried by the
held-out rows' whitened Jacobian :math:`\tilde J`): the noise floor of the held-out data.

The older helpers :func:`pose_prediction_errors` and :func:`displacement_prediction_errors`
compare a robot with robot-frame measurements (with exact synthetic measurements,
``noise=False`` in :mod:`.synthetic`, these are the model's true errors).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import option
from ..exceptions import CalibrationError
from ..robot import SmarPod
from ..rotations import log3
from ._checks import instance
from .measurements import JointDisplacementMeasurements, PoseMeasurements
from .models import JointDisplacementModel, PoseModel, forward
from .robust import ResidualScale, mad_scale, outlier_threshold, robust_rms


@dataclass(frozen=True)
class PredictionErrors:
    """Pose prediction errors over validation measurements.

    Attributes:
        position: Distance between measured and predicted ``E`` (N,) [m].
        rotation: Angle of the rotation error (N,) [rad].
    """

    position: NDArray
    rotation: NDArray

    @property
    def position_rms(self) -> float:
        """RMS of :attr:`position` [m]."""
        return float(np.sqrt(np.mean(self.position**2)))

    @property
    def rotation_rms(self) -> float:
        """RMS of :attr:`rotation` [rad]."""
        return float(np.sqrt(np.mean(self.rotation**2)))

    def summary(self) -> str:
        """RMS and max in um and urad."""
        return (f"position rms {self.position_rms * 1e6:.4g} um, max {self.position.max() * 1e6:.4g} um; "
                f"rotation rms {self.rotation_rms * 1e6:.4g} urad, max {self.rotation.max() * 1e6:.4g} urad")


def pose_prediction_errors(robot: SmarPod, meas: PoseMeasurements) -> PredictionErrors:
    """Errors of ``robot``'s DGM (through its sensor model) against the measured poses at the readings of
    ``meas`` (robot-frame poses; instrument-frame ones need a registration: :func:`validate`).

    Raises:
        ArgumentTypeError: ``robot`` not a :class:`~smarpod_pin.robot.SmarPod`, ``meas`` not
            :class:`~.measurements.PoseMeasurements`.
        CalibrationError: instrument-frame measurements.
    """
    instance("robot", robot, SmarPod, "a SmarPod")
    instance("meas", meas, PoseMeasurements, "a PoseMeasurements")
    if meas.frame != "robot":
        raise CalibrationError("pose_prediction_errors compares robot-frame poses; instrument-frame ones "
                               "need the calibrated registration: use CalibrationResult.validate")
    model = PoseModel(meas)
    Rm, Em = model.measured(robot)
    q = robot.maps.joints_batch(Rm, Em - Rm @ robot.home_position)
    f = forward(robot, meas.q_active, q[:, :, 2])
    rot = np.linalg.norm(log3(Rm @ np.swapaxes(f.R, 1, 2)), axis=1)
    return PredictionErrors(position=np.linalg.norm(Em - f.E, axis=1), rotation=rot)


def displacement_prediction_errors(robot: SmarPod, meas: JointDisplacementMeasurements) -> NDArray:
    """Measured minus predicted stage displacements (N,) [m] on ``robot`` (no cosine error).

    Raises:
        ArgumentTypeError: ``robot`` not a :class:`~smarpod_pin.robot.SmarPod`, ``meas`` not
            :class:`~.measurements.JointDisplacementMeasurements`.
    """
    instance("robot", robot, SmarPod, "a SmarPod")
    instance("meas", meas, JointDisplacementMeasurements, "a JointDisplacementMeasurements")
    return meas.displacement - JointDisplacementModel(meas).predict(robot)


#: The figures of each kind: (name, residual columns, factor from SI).
FIGURES: dict[str, tuple[tuple[str, slice, float], ...]] = {
    "poses": (("rms_translation_um", slice(0, 3), 1e6), ("rms_rotation_urad", slice(3, 6), 1e6)),
    "joint_displacements": (("rms_um", slice(0, 1), 1e6),),
    "distances": (("rms_um", slice(0, 1), 1e6),),
}


def _figures(kind: str, values: NDArray) -> dict[str, float]:
    return {name: float(np.sqrt(np.mean(values[:, cols] ** 2)) * f) for name, cols, f in FIGURES[kind]}


def _robust_figures(kind: str, values: NDArray) -> dict[str, float]:
    return {name: robust_rms(values[:, cols]) * f for name, cols, f in FIGURES[kind]}


def _text(figures: dict[str, float]) -> str:
    """``"translation 1.2 um, rotation 20 urad"`` from keys ``rms_<what>_<unit>``, ``"3.1 um"`` from
    ``rms_<unit>``."""
    return ", ".join(
        " ".join([*k.split("_")[1:-1], f"{v:.4g}", k.rsplit("_", 1)[1]]) for k, v in figures.items()
    )


@dataclass(frozen=True)
class RobustValidation:
    r"""Robust figures of one kind's held-out rows: what a minority of gross errors does not move.

    Attributes:
        figures: Robust RMS figures (the keys of :data:`FIGURES`): :math:`1.4826\,\operatorname{med}|r|`
            over the same coordinates as the RMS (:func:`~.robust.robust_rms`: the RMS of normal
            errors, about zero, so a bias counts as in the RMS).
        scale: The robust scale of the whitened residuals (:class:`~.robust.ResidualScale`, no
            degrees of freedom taken: held-out rows) [stated sigmas].
        outliers: The rows flagged (indices into the block): squared whitened norm above
            :attr:`threshold`.
        threshold: ``scale**2`` times the :math:`\chi^2_m` quantile :math:`1 - \alpha/N` (:math:`N`
            held-out rows of every kind: :func:`~.robust.outlier_threshold`) [-].
        clean: The RMS figures of the rows not flagged.
    """

    figures: dict[str, float]
    scale: ResidualScale
    outliers: tuple[int, ...]
    threshold: float
    clean: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """``{figures..., "residual_scale_sigma", "residual_scale_range", "outlier_rows", "threshold",
        "without_outliers": {figures...}}``."""
        return {**self.figures, "residual_scale_sigma": self.scale.scale,
                "residual_scale_range": list(self.scale.range), "outlier_rows": list(self.outliers),
                "threshold": self.threshold, "without_outliers": dict(self.clean)}

    def line(self) -> str:
        """The robust figures, the scale and the flagged rows, on one line."""
        rows = ", ".join(map(str, self.outliers))
        flagged = f"{len(self.outliers)} row(s) flagged" + (f": {rows}" if self.outliers else "")
        return (f"    robust rms {_text(self.figures)}; residual scale {self.scale.scale:.3g} x the stated "
                f"sigmas; {flagged} (rms without them {_text(self.clean)})")


@dataclass(frozen=True)
class ValidationBlock:
    """Prediction errors on the held-out rows of one kind.

    Attributes:
        kind: ``"poses"``, ``"joint_displacements"`` or ``"distances"``.
        rows: Held-out rows.
        figures: The calibrated model's RMS figures (:data:`FIGURES`: ``rms_translation_um``,
            ``rms_rotation_urad``; or ``rms_um``).
        base: The same figures for the base geometry.
        chi2: Whitened sum of squares of the calibrated model's residuals [-].
        base_chi2: The base geometry's.
        size: Residuals.
        expected_chi2: :math:`m + \\mathrm{tr}(\\tilde J C \\tilde J^\\top)`, the calibrated model's
            :math:`\\chi^2` expectation on these rows if the model is right [-].
        residuals: The calibrated model's residuals (rows, m) [SI].
        robust: The robust figures and flagged rows (:class:`RobustValidation`; ``None`` unless asked for).
    """

    kind: str
    rows: int
    figures: dict[str, float]
    base: dict[str, float]
    chi2: float
    base_chi2: float
    size: int
    expected_chi2: float
    residuals: NDArray = field(repr=False)
    robust: RobustValidation | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: ``{figures..., "rows", "chi2", "expected_chi2", "base": {figures..., "chi2"}}``,
        and ``"robust"`` (:meth:`RobustValidation.to_dict`) when computed."""
        out = {**self.figures, "rows": self.rows, "chi2": self.chi2, "expected_chi2": self.expected_chi2,
               "size": self.size, "base": {**self.base, "chi2": self.base_chi2}}
        if self.robust is not None:
            out["robust"] = self.robust.to_dict()
        return out

    def line(self) -> str:
        """One line: calibrated and base figures (and a second one with the robust figures)."""
        base = ", ".join(f"{v:.4g}" for v in self.base.values())
        head = (f"  {self.kind:<20} {self.rows:>5} rows  calibrated rms {_text(self.figures)}  (base "
                f"geometry {base}); chi2 {self.chi2:.5g} for an expected {self.expected_chi2:.5g}")
        return head if self.robust is None else f"{head}\n{self.robust.line()}"


@dataclass(frozen=True)
class Validation:
    """The calibrated and base models on held-out measurements (:meth:`CalibrationResult.validate
    <.identification.CalibrationResult.validate>`).

    Attributes:
        blocks: One :class:`ValidationBlock` per kind present.
        source: Where the measurements were read from.
    """

    blocks: tuple[ValidationBlock, ...]
    source: str = ""

    def __getitem__(self, kind: str) -> ValidationBlock:
        """The block of ``kind``.

        Raises:
            UnknownOptionError: no block of that kind (the kinds present are listed).
        """
        kinds = [b.kind for b in self.blocks]
        return self.blocks[kinds.index(option("kind", kind, kinds))]

    def to_dict(self) -> dict[str, Any]:
        """``{"poses": {...}, "joint_displacements": {...}, "distances": {...}, "source"}``, kinds present."""
        out: dict[str, Any] = {b.kind: b.to_dict() for b in self.blocks}
        if self.source:
            out["source"] = self.source
        return out

    def lines(self) -> list[str]:
        """The report's lines."""
        return [f"validation on {self.source or 'held-out measurements'}:", *[b.line() for b in self.blocks]]


def robust_validation(block: Any, rows: int, alpha: float, stated: dict[str, float] | None = None
                      ) -> RobustValidation:
    """The :class:`RobustValidation` of one kind's held-out residuals (a :class:`BlockResiduals
    <.identification.BlockResiduals>`), ``rows`` held-out rows of every kind, false-alarm ``alpha``."""
    scale = ResidualScale(block.kind, mad_scale(block.whitened), block.size, dict(stated or {}))
    thr = outlier_threshold(block.size // block.rows, rows, alpha, scale.scale)
    bad = block.row_chi2() > thr
    keep = block.values[~bad]
    return RobustValidation(
        figures=_robust_figures(block.kind, block.values), scale=scale,
        outliers=tuple(int(k) for k in block.row_index[bad]), threshold=thr,
        clean=(_figures(block.kind, keep) if len(keep)
               else {k: float("nan") for k, _, _ in FIGURES[block.kind]}),
    )


def validation_of(cal: Any, base: Any, inflation: NDArray, source: str = "", robust: bool = False,
                  alpha: float = 0.01, stated: Any = None) -> Validation:
    r"""The :class:`Validation` of two residual reports of the same held-out rows.

    Args:
        cal: The calibrated model's :class:`~.identification.ResidualReport`.
        base: The base geometry's.
        inflation: :math:`\mathrm{diag}(\tilde J C \tilde J^\top)` per stacked residual of ``cal``.
        source: Where the rows were read from.
        robust: Add each kind's :class:`RobustValidation`, its outlier rule at ``alpha``.
        alpha: The rule's family-wise false-alarm probability.
        stated: Per kind, the stated sigmas (:func:`~.robust.stated_sigmas`), for the report.
    """
    blocks = []
    offset = 0
    rows = sum(b.rows for b in cal.blocks)
    for bc, bb in zip(cal.blocks, base.blocks):
        part = inflation[offset : offset + bc.size]
        offset += bc.size
        blocks.append(ValidationBlock(
            kind=bc.kind, rows=bc.rows, figures=_figures(bc.kind, bc.values),
            base=_figures(bb.kind, bb.values),
            chi2=bc.chi2, base_chi2=bb.chi2, size=bc.size, expected_chi2=float(bc.size + part.sum()),
            residuals=bc.values,
            robust=robust_validation(bc, rows, alpha, (stated or {}).get(bc.kind)) if robust else None,
        ))
    return Validation(tuple(blocks), source)
