r"""Calibration: identify the real SmarPod's geometry from measurements.

The error model is :class:`~smarpod_pin.geometry.LegDeviation` (14 deviations per leg:
zero offset, axis tilts, actuator scales, platform point), applied to the Pinocchio
model itself, so a :class:`~smarpod_pin.robot.SmarPod` built from the calibrated
geometry is the calibrated robot for every algorithm.

Pipeline (one module per step):

- :mod:`.parameters` -- the parameter vector :math:`\theta` (names ``A.zero_offset.x``...,
  sensor-model coefficients ``A.sensor.radial.poly2``..., measurement-model parameters
  ``instrument.x``, ``target.rz``, ``point.<label>.x``, ``beam.<run>.cosine_error``), which
  entries are estimated, vector :math:`\leftrightarrow` :class:`~smarpod_pin.geometry.Geometry`;
- :mod:`.measurements` -- typed containers and the JSON file of (a) poses at actuator
  readings (in the robot's frame or an instrument's), (b) interferometer stage displacements
  between commanded poses, (c) distances;
- :mod:`.registration` -- the closed-form start of an instrument's registration (:math:`AX = YB`);
- :mod:`.kinematics` -- the robot at any :math:`\theta` without a rebuild: one URDF parse and one
  assembly, the deviations written into a copy of its Pinocchio model per evaluation;
- :mod:`.sensitivity`, :mod:`.models` -- predictions :math:`h(\theta)` (IGM, DGM) and analytic
  Jacobians :math:`\partial h/\partial\theta` (implicit function theorem through the DGM);
- :mod:`.identifiability` -- rank of the whitened, scaled Jacobian (SVD), identifiable subset
  (column-pivoted QR), unidentifiable combinations named;
- :mod:`.solver`, :mod:`.identification` -- weighted Levenberg-Marquardt
  :math:`\min \tfrac12 \sum |L^{-1}(y - h(\theta))|^2` (or a robust loss, outliers flagged and
  the fit repeated without them; :mod:`.robust`: the residual scale it estimates), the gauge of the
  registrations, sensor-model selection
  (BIC, AIC, cross-validation), covariance :math:`(\tilde J^\top \tilde J)^{-1}`, residual
  report, calibrated geometry file (with its sensor model, :mod:`smarpod_pin.sensors`);
- :mod:`.design` -- D-optimal choice of poses in the workspace, measurements needed for a precision;
- :mod:`.validation`, :mod:`.synthetic`, :mod:`.plots`, :mod:`.cli` -- prediction errors on
  held-out data (:meth:`CalibrationResult.validate`), simulated campaigns, figures, the
  ``calibrate`` subcommand.

Example:
    >>> from smarpod_pin import Geometry, SmarPod
    >>> from smarpod_pin.calibration import MeasurementSet, identify, synthetic
    >>> true = SmarPod(synthetic.perturbed_geometry(Geometry.nominal(), seed=1))
    >>> poses = synthetic.random_poses(true, 60, seed=2)
    >>> data = synthetic.simulate_poses(true, poses, seed=3)
    >>> result = identify(MeasurementSet(poses=data), progress=False)  # doctest: +SKIP
    >>> result.identifiability.rank  # doctest: +SKIP
    33
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # the names, for type checkers and readers; imported on first use at run time
    from .design import (
        CandidateSet,
        Design,
        MeasurementCount,
        PositionStd,
        d_optimal,
        distance_candidates,
        interferometer_candidates,
        measurements_needed,
        parameter_std,
        pose_candidates,
    )
    from .identifiability import Combination, Identifiability, analyse
    from .identification import (
        CalibrationResult,
        Outlier,
        Problem,
        ResidualReport,
        SensorCandidate,
        SensorSelection,
        gauge_holds,
        identify,
    )
    from .measurements import (
        DistanceMeasurements,
        JointDisplacementMeasurements,
        MeasurementSet,
        PoseMeasurements,
        load_measurements,
        save_measurements,
    )
    from .parameters import Nuisance, NuisanceItem, ParameterSet, Placement, all_names
    from .robust import ResidualScale
    from .validation import (
        PredictionErrors,
        RobustValidation,
        Validation,
        ValidationBlock,
        displacement_prediction_errors,
        pose_prediction_errors,
    )

#: Public name -> the module that defines it (imported on first use: start-up).
_EXPORTS = {
    "CandidateSet": ".design",
    "Design": ".design",
    "MeasurementCount": ".design",
    "PositionStd": ".design",
    "d_optimal": ".design",
    "distance_candidates": ".design",
    "interferometer_candidates": ".design",
    "measurements_needed": ".design",
    "parameter_std": ".design",
    "pose_candidates": ".design",
    "Combination": ".identifiability",
    "Identifiability": ".identifiability",
    "analyse": ".identifiability",
    "CalibrationResult": ".identification",
    "Outlier": ".identification",
    "Problem": ".identification",
    "ResidualReport": ".identification",
    "SensorCandidate": ".identification",
    "SensorSelection": ".identification",
    "gauge_holds": ".identification",
    "identify": ".identification",
    "DistanceMeasurements": ".measurements",
    "JointDisplacementMeasurements": ".measurements",
    "MeasurementSet": ".measurements",
    "PoseMeasurements": ".measurements",
    "load_measurements": ".measurements",
    "save_measurements": ".measurements",
    "Nuisance": ".parameters",
    "NuisanceItem": ".parameters",
    "ParameterSet": ".parameters",
    "Placement": ".parameters",
    "all_names": ".parameters",
    "ResidualScale": ".robust",
    "PredictionErrors": ".validation",
    "RobustValidation": ".validation",
    "Validation": ".validation",
    "ValidationBlock": ".validation",
    "displacement_prediction_errors": ".validation",
    "pose_prediction_errors": ".validation",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "CalibrationResult",
    "CandidateSet",
    "Combination",
    "Design",
    "DistanceMeasurements",
    "Identifiability",
    "JointDisplacementMeasurements",
    "MeasurementCount",
    "MeasurementSet",
    "Nuisance",
    "NuisanceItem",
    "Outlier",
    "ParameterSet",
    "Placement",
    "PoseMeasurements",
    "PositionStd",
    "PredictionErrors",
    "Problem",
    "ResidualReport",
    "ResidualScale",
    "RobustValidation",
    "SensorCandidate",
    "SensorSelection",
    "Validation",
    "ValidationBlock",
    "all_names",
    "analyse",
    "d_optimal",
    "displacement_prediction_errors",
    "distance_candidates",
    "gauge_holds",
    "identify",
    "interferometer_candidates",
    "load_measurements",
    "measurements_needed",
    "parameter_std",
    "pose_candidates",
    "pose_prediction_errors",
    "save_measurements",
]
