"""smarpod-pin: kinematic model of the SmarAct SmarPod 6-DoF parallel micropositioner on Pinocchio.

Example:
    >>> from smarpod_pin import SmarPod, Pose
    >>> robot = SmarPod.nominal()
    >>> q = robot.igm(Pose.from_mm_deg(z=-2.0))   # (3, 3) [m]: legs A, B, C x radial, tangential, passive
"""

from ._version import __version__
from .exceptions import (
    ActuatorLimitError,
    ArgumentTypeError,
    CalibrationError,
    CalibrationWarning,
    ClosureError,
    ConfigFileError,
    ConvergenceError,
    EmptyWorkspaceError,
    GeometryFileError,
    GeometryRangeError,
    InvalidInputError,
    LimitError,
    LimitViolation,
    MeasurementFileError,
    MeshFileError,
    MismatchedPosesError,
    NoAssemblyError,
    NoFeasibleAssemblyError,
    NonFiniteInputError,
    OutOfRangeError,
    OutputFileError,
    PlacementError,
    PreviewError,
    SceneFileError,
    SceneNameError,
    SensorInversionError,
    SensorModelError,
    ShapeError,
    SingularPoseError,
    SmarPodError,
    UnknownOptionError,
    UnreachablePoseError,
)
from .geometry import Geometry
from .pose import Pose
from .robot import SmarPod

# Start-up: the scene's names load on first use (PEP 562), with smarpod_pin.scene.
_SCENE_NAMES = ("Box", "Cone", "Cylinder", "Mesh", "Scene", "Sphere")


def __getattr__(name: str) -> object:
    if name in _SCENE_NAMES:
        from . import scene

        value = getattr(scene, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'smarpod_pin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SCENE_NAMES))



__all__ = [
    "ActuatorLimitError",
    "ArgumentTypeError",
    "Box",
    "CalibrationError",
    "CalibrationWarning",
    "ClosureError",
    "Cone",
    "ConfigFileError",
    "ConvergenceError",
    "Cylinder",
    "EmptyWorkspaceError",
    "Geometry",
    "GeometryFileError",
    "GeometryRangeError",
    "InvalidInputError",
    "LimitError",
    "LimitViolation",
    "MeasurementFileError",
    "Mesh",
    "MeshFileError",
    "MismatchedPosesError",
    "NoAssemblyError",
    "NoFeasibleAssemblyError",
    "NonFiniteInputError",
    "OutOfRangeError",
    "OutputFileError",
    "PlacementError",
    "Pose",
    "PreviewError",
    "Scene",
    "SceneFileError",
    "SceneNameError",
    "SensorInversionError",
    "SensorModelError",
    "ShapeError",
    "SingularPoseError",
    "SmarPod",
    "SmarPodError",
    "Sphere",
    "UnknownOptionError",
    "UnreachablePoseError",
    "__version__",
]
