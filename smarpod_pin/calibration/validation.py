r"""Validation: how well a model predicts measurements it was not fitted to.

For pose measurements (a) the prediction is the model's DGM at the actuator readings;
the errors are the distance between measured and predicted platform origins ``E``
[m] and the angle of :math:`R_m R^\top` [rad]. With exact synthetic measurements
(``noise=False`` in :mod:`.synthetic`) these are the model's true errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..robot import SmarPod
from ..rotations import log3
from .measurements import JointDisplacementMeasurements, PoseMeasurements
from .models import JointDisplacementModel, PoseModel, forward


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
    """Errors of ``robot``'s DGM against the measured poses at the readings of ``meas``."""
    model = PoseModel(meas)
    Rm, Em = model.measured(robot)
    q = robot.maps.joints_batch(Rm, Em - Rm @ robot.home_position)
    f = forward(robot, meas.q_active, q[:, :, 2])
    rot = np.linalg.norm(log3(Rm @ np.swapaxes(f.R, 1, 2)), axis=1)
    return PredictionErrors(position=np.linalg.norm(Em - f.E, axis=1), rotation=rot)


def displacement_prediction_errors(robot: SmarPod, meas: JointDisplacementMeasurements) -> NDArray:
    """Measured minus predicted stage displacements (N,) [m] on ``robot``."""
    return meas.displacement - JointDisplacementModel(meas).predict(robot)
