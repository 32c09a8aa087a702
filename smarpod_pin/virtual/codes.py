"""The vendor's enumerations and constants (their documented numeric values), and the error.

Every enumeration is an :class:`enum.IntEnum` named as in the vendor's Python package (the C
header's names without the ``SMARPOD_`` prefix), so a value read from one compares equal to
the plain integer the controller gives. :class:`Property` also holds the virtual controller's
own properties (``SIM_...``), numbered far outside the vendor's range (1000 to 1100).
"""

from __future__ import annotations

from enum import IntEnum

from ..exceptions import SmarPodError

#: Version ``(major, minor, update)`` of the vendor's programming interface this module mirrors.
API_VERSION: tuple[int, int, int] = (1, 11, 0)

#: Pass for a property or method to get the controller's default (``0``).
DEFAULT: int = 0
#: Boolean true of the interface (``1``), e.g. ``SetSpeed(h, TRUE, speed)``.
TRUE: int = 1
#: Boolean false of the interface (``0``).
FALSE: int = 0
#: Hold time [ms] meaning "hold the pose until the next command" (``60000``).
HOLDTIME_INFINITE: int = 60000


class ErrorCode(IntEnum):
    """Error codes (the ``.code`` of an :class:`Error`)."""

    OK = 0
    OTHER = 1
    SYSTEM_NOT_INITIALIZED = 2
    NO_SYSTEMS_FOUND = 3
    INVALID_PARAMETER = 4
    COMMUNICATION = 5
    UNKNOWN_PROPERTY = 6
    RESOURCE_TOO_OLD = 7
    FEATURE_UNAVAILABLE = 8
    INVALID_SYSTEM_LOCATOR = 9
    QUERYBUFFER_SIZE = 10
    COMMUNICATION_TIMEOUT = 11
    DRIVER = 12
    STATUS_CODE_UNKNOWN = 500
    INVALID_ID = 501
    INITIALIZED = 502
    HARDWARE_MODEL_UNKNOWN = 503
    WRONG_COMM_MODE = 504
    NOT_INITIALIZED = 505
    INVALID_SYSTEM_ID = 506
    NOT_ENOUGH_CHANNELS = 507
    INVALID_CHANNEL = 508
    CHANNEL_USED = 509
    SENSORS_DISABLED = 510
    WRONG_SENSOR_TYPE = 511
    SYSTEM_CONFIGURATION = 512
    SENSOR_NOT_FOUND = 513
    STOPPED = 514
    BUSY = 515
    NOT_REFERENCED = 550
    POSE_UNREACHABLE = 551
    COMMAND_OVERRIDDEN = 552
    ENDSTOP_REACHED = 553
    NOT_STOPPED = 554
    COULD_NOT_REFERENCE = 555
    COULD_NOT_CALIBRATE = 556


class Property(IntEnum):
    """Properties for ``Set_ui``/``Get_ui`` (``_i``, ``_d``): the vendor's, then the virtual ones.

    Attributes:
        SIM_CHECK_PATH: Virtual only (``90001``, integer, default ``1``): with it on, ``Move``
            also refuses (``POSE_UNREACHABLE``) a move whose straight path leaves the
            reachable set; off, only the end pose is checked.
        SIM_MIN_CLEARANCE: Virtual only (``90002``, double [m], default ``0.0``): the smallest
            clearance to the scene a pose (and, with ``SIM_CHECK_PATH``, a path) must keep to
            be reachable (``IsPoseReachable`` and ``Move``).
    """

    FREF_METHOD = 1000
    FREF_ZDIRECTION = 1002
    FREF_XDIRECTION = 1003
    FREF_YDIRECTION = 1004
    PIVOT_MODE = 1010
    FREF_AND_CAL_FREQUENCY = 1020
    POSITIONERS_MIN_SPEED = 1100
    SIM_CHECK_PATH = 90001
    SIM_MIN_CLEARANCE = 90002


class PivotMode(IntEnum):
    """``RELATIVE``: the pivot moves with the platform; ``FIXED``: it stays fixed in the base."""

    RELATIVE = 0
    FIXED = 1


class FrefMethod(IntEnum):
    """Referencing methods (``Property.FREF_METHOD``)."""

    SEQUENTIAL = 1
    ZSAFE = 2
    XYSAFE = 3


class Direction(IntEnum):
    """Referencing directions (``Property.FREF_?DIRECTION``); ``REVERSE`` is a flag to combine."""

    POSITIVE = 0x0100
    NEGATIVE = 0x0200
    REVERSE = 0x1000


class Axis(IntEnum):
    """Axes, as bit flags."""

    X = 0x1
    Y = 0x2
    Z = 0x4


class SensorPowerMode(IntEnum):
    """Sensor power modes (``SetSensorMode``)."""

    DISABLED = 0
    ENABLED = 1
    POWERSAVE = 2


class MoveStatus(IntEnum):
    """What the positioner is doing (``GetMoveStatus``)."""

    STOPPED = 0
    HOLDING = 1
    MOVING = 2
    CALIBRATING = 3
    REFERENCING = 4
    STANDBY = 5


#: ``GetStatusInfo`` texts (the virtual controller's own wording).
STATUS_INFO: dict[ErrorCode, str] = {
    ErrorCode.OK: "no error",
    ErrorCode.OTHER: "an error not covered by another code",
    ErrorCode.SYSTEM_NOT_INITIALIZED: "the system is not initialized",
    ErrorCode.NO_SYSTEMS_FOUND: "no system found",
    ErrorCode.INVALID_PARAMETER: "a parameter is invalid",
    ErrorCode.COMMUNICATION: "communication with the controller failed",
    ErrorCode.UNKNOWN_PROPERTY: "the property is unknown",
    ErrorCode.RESOURCE_TOO_OLD: "a resource is too old",
    ErrorCode.FEATURE_UNAVAILABLE: "the feature is not available",
    ErrorCode.INVALID_SYSTEM_LOCATOR: "the system locator is invalid",
    ErrorCode.QUERYBUFFER_SIZE: "the query buffer is too small",
    ErrorCode.COMMUNICATION_TIMEOUT: "communication timed out",
    ErrorCode.DRIVER: "driver error",
    ErrorCode.STATUS_CODE_UNKNOWN: "the status code is unknown",
    ErrorCode.INVALID_ID: "the handle is invalid (unknown or closed)",
    ErrorCode.INITIALIZED: "already initialized",
    ErrorCode.HARDWARE_MODEL_UNKNOWN: "the hardware model is unknown",
    ErrorCode.WRONG_COMM_MODE: "wrong communication mode",
    ErrorCode.NOT_INITIALIZED: "not initialized",
    ErrorCode.INVALID_SYSTEM_ID: "the system id is invalid",
    ErrorCode.NOT_ENOUGH_CHANNELS: "not enough channels",
    ErrorCode.INVALID_CHANNEL: "the channel is invalid",
    ErrorCode.CHANNEL_USED: "the channel is in use",
    ErrorCode.SENSORS_DISABLED: "the sensors are disabled",
    ErrorCode.WRONG_SENSOR_TYPE: "wrong sensor type",
    ErrorCode.SYSTEM_CONFIGURATION: "the controller's configuration does not match the model",
    ErrorCode.SENSOR_NOT_FOUND: "sensor not found",
    ErrorCode.STOPPED: "the command was stopped",
    ErrorCode.BUSY: "the controller is busy (referencing or calibrating)",
    ErrorCode.NOT_REFERENCED: "the positioners are not referenced",
    ErrorCode.POSE_UNREACHABLE: "the pose (or the move to it) is not reachable",
    ErrorCode.COMMAND_OVERRIDDEN: "the command was overridden by another one",
    ErrorCode.ENDSTOP_REACHED: "an end stop was reached",
    ErrorCode.NOT_STOPPED: "the positioner is not stopped",
    ErrorCode.COULD_NOT_REFERENCE: "referencing failed",
    ErrorCode.COULD_NOT_CALIBRATE: "calibration failed",
}


class Error(SmarPodError):
    """A refused or failed call of the controller interface.

    Attributes:
        func: Name of the function that failed (``"Move"``, ``"Set_ui"``...).
        code: The :class:`ErrorCode` value (an ``int``).
        message: What went wrong, in words (for a refused move: every reason, with values
            and units); ``""`` when the code says it all.
    """

    def __init__(self, func: str, code: int, message: str = "") -> None:
        self.func = func
        self.code = int(code)
        self.message = message
        super().__init__(func, self.code, message)

    def __str__(self) -> str:
        try:
            name = ErrorCode(self.code).name
        except ValueError:
            name = "UNKNOWN"
        text = f"{self.func}: {name} ({self.code})"
        return f"{text}: {self.message}" if self.message else text


class Refusal(Exception):  # noqa: N818 - an internal signal, turned into Error
    """Raised inside the virtual controller; the interface turns it into :class:`Error`."""

    def __init__(self, code: ErrorCode, message: str = "") -> None:
        self.code = code
        self.message = message
        super().__init__(code, message)
