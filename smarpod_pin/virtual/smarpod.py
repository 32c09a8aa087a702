"""A virtual SmarPod controller with the interface of the vendor's Python package ``smaract.smarpod``.

Replace ``import smaract.smarpod as smarpod`` by ``import smarpod_pin.virtual.smarpod as
smarpod`` and a script runs unchanged against the model: the same module-level functions,
argument order and units (m, deg, ms, m/s, Hz), the same enumerations with the vendor's
documented numeric values, ``Pose`` and ``Error``. The answers come from
:class:`smarpod_pin.SmarPod`: joint travels, passive slides, rotule tilt, collisions with the
scene (``IsPoseReachable`` is ``robot.reachable``), the straight path of every move
(``robot.check_path``), the time each move takes, on a virtual clock.

Example::

    import smarpod_pin.virtual.smarpod as smarpod
    from smarpod_pin.virtual.smarpod import Pose

    # the clock runs at real time (referencing takes 5 s); to wait for nothing, first:
    # smarpod_pin.virtual.configure("sim:", time_scale=0)
    h = smarpod.Open(10001, "sim:")              # any model code; "sim:" is the nominal robot
    try:
        smarpod.FindReferenceMarks(h)
        smarpod.Set_ui(h, smarpod.Property.PIVOT_MODE, smarpod.PivotMode.RELATIVE)
        smarpod.SetSpeed(h, smarpod.TRUE, 2e-3)  # [m/s]
        target = Pose(1e-3, 0, -0.5e-3, 0, 0, 5)  # [m], [deg]
        if smarpod.IsPoseReachable(h, target):
            smarpod.Move(h, target, 0, True)      # hold 0 ms, wait for completion
        print(smarpod.GetPose(h).positionX)
    except smarpod.Error as e:
        print(e.func, smarpod.ErrorCode(e.code).name)
    finally:
        smarpod.Close(h)

Devices, locators and the clock are set up with :mod:`smarpod_pin.virtual`
(``configure``, ``device``, ``clock``); what the virtual controller chooses where the
vendor's behaviour is not public (the coordinate system, the axes orientation, override,
hold and timing) is set out in :mod:`smarpod_pin.virtual` and repeated in each
function below. Rotations are read as :math:`R = R_z(r_z) R_y(r_y) R_x(r_x)` (the model's
``"smaract"`` convention), an order open simulators attribute to the vendor's programmer's
guide: **not confirmed** against the vendor's controller.

Errors: every refusal raises :class:`Error` with ``.func`` (this function's name), ``.code``
(an :class:`ErrorCode`) and ``.message``. A handle that is not open (unknown, or closed)
gives ``INVALID_ID``; an unknown property ``UNKNOWN_PROPERTY``; a bad value
``INVALID_PARAMETER``; a move before referencing ``NOT_REFERENCED``, with the sensors off
``SENSORS_DISABLED``, to an unreachable pose (or along a path that leaves the reachable set,
with ``Property.SIM_CHECK_PATH`` on) ``POSE_UNREACHABLE`` with every reason in the message.
A number no double holds (``10**400``) is an ``INVALID_PARAMETER`` like any bad value. A call
with the wrong number of arguments raises :class:`TypeError`, as Python does.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..exceptions import InvalidInputError, SmarPodError
from . import registry
from .codes import (
    API_VERSION,
    DEFAULT,
    FALSE,
    HOLDTIME_INFINITE,
    STATUS_INFO,
    TRUE,
    Axis,
    Direction,
    Error,
    ErrorCode,
    FrefMethod,
    MoveStatus,
    PivotMode,
    Property,
    Refusal,
    SensorPowerMode,
)
from .config import MAX_LOCATOR_LENGTH

#: The interface version ``(major, minor, update)`` (the vendor's API 1.11 this module mirrors).
api_version: tuple[int, int, int] = API_VERSION

F = TypeVar("F", bound=Callable[..., Any])


class Pose:
    """A platform pose: ``Pose(x, y, z, rx, ry, rz)``, positions [m] and rotations [deg].

    Read and set by the fields ``positionX``, ``positionY``, ``positionZ`` [m] and
    ``rotationX``, ``rotationY``, ``rotationZ`` [deg] (rotation order
    :math:`R = R_z R_y R_x`, unconfirmed: see the module docstring). Values are checked
    when the pose is used (a non-finite one gives ``INVALID_PARAMETER``).

    Example:
        >>> p = Pose(1e-3, 0, 0, 0, 0, 5)
        >>> p.positionX, p.rotationZ
        (0.001, 5)
    """

    __slots__ = ("positionX", "positionY", "positionZ", "rotationX", "rotationY", "rotationZ")

    def __init__(
        self, positionX: float = 0.0, positionY: float = 0.0, positionZ: float = 0.0,
        rotationX: float = 0.0, rotationY: float = 0.0, rotationZ: float = 0.0,
    ) -> None:
        self.positionX = positionX
        self.positionY = positionY
        self.positionZ = positionZ
        self.rotationX = rotationX
        self.rotationY = rotationY
        self.rotationZ = rotationZ

    def _values(self) -> tuple[Any, ...]:
        return tuple(getattr(self, n) for n in self.__slots__)

    def __repr__(self) -> str:
        return "Pose(" + ", ".join(f"{n}={v!r}" for n, v in zip(self.__slots__, self._values())) + ")"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return self._values() == other._values()

    __hash__ = None  # type: ignore[assignment]  # mutable


# -- argument checks (refusals: INVALID_PARAMETER) ---------------------------------------------
def _bad(message: str) -> Refusal:
    return Refusal(ErrorCode.INVALID_PARAMETER, message)


def _int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise _bad(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise _bad(f"{name} must be in [{lo}, {hi}], got {_short(v)}")
    return v


def _short(value: Any) -> str:
    """``repr(value)``, shortened to 60 characters (a 400-digit integer in a message)."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:28]}...{text[-28:]} ({len(text)} characters)"


def _uint(name: str, value: Any) -> int:
    return _int(name, value, 0, 0xFFFF_FFFF)


def _float(name: str, value: Any, unit: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise _bad(f"{name} must be a real number [{unit}], got {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an int or Fraction beyond the doubles (10**400)
        raise _bad(f"{name} must be a finite real number [{unit}], got {_short(value)} "
                   "(beyond the largest double)") from None
    if not math.isfinite(v):
        raise _bad(f"{name} must be finite [{unit}], got {value!r}")
    return v


#: The longest locator ``Open`` and ``ConfigureController`` take [characters] (the C interface's
#: locator buffer of 1024 bytes, less its terminating ``NUL``).
MAX_LOCATOR: int = MAX_LOCATOR_LENGTH


def _switch(name: str, value: Any) -> int:
    """An on/off argument: ``True``/``False`` or ``1``/``0`` (``TRUE``/``FALSE``)."""
    if isinstance(value, (bool, np.bool_)):
        return int(bool(value))
    return _int(name, value, 0, 1)


_FIELDS = ("positionX", "positionY", "positionZ", "rotationX", "rotationY", "rotationZ")


def _pose(name: str, pose: Any) -> tuple[float, ...]:
    """The six values of a pose [m, m, m, deg, deg, deg] (any object with the six fields)."""
    try:
        raw = [getattr(pose, f) for f in _FIELDS]
    except AttributeError:
        raise _bad(f"{name} must be a Pose (positionX ... rotationZ), got {pose!r}") from None
    units = ("m", "m", "m", "deg", "deg", "deg")
    return tuple(_float(f"{name}.{f}", v, u) for f, v, u in zip(_FIELDS, raw, units))


def _api(fn: F) -> F:
    """Run ``fn``; a refusal or a model error becomes :class:`Error` named after ``fn``."""
    name = fn.__name__

    @functools.wraps(fn)
    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except Error:
            raise
        except Refusal as r:
            raise Error(name, r.code, r.message) from None
        except InvalidInputError as exc:
            raise Error(name, ErrorCode.INVALID_PARAMETER, str(exc)) from None
        except OverflowError as exc:  # a number beyond what a computation takes: a bad argument
            raise Error(name, ErrorCode.INVALID_PARAMETER, f"a number is too large: {exc}") from None
        except SmarPodError as exc:
            raise Error(name, ErrorCode.OTHER, f"{type(exc).__name__}: {exc}") from None

    return call  # type: ignore[return-value]


# -- library, systems, models ------------------------------------------------------------------
@_api
def GetDLLVersion() -> tuple[int, int, int]:
    """The library version ``(major, minor, update)``: :data:`api_version` (this module is the library)."""
    return api_version


@_api
def FindSystems(options: str = "") -> str:
    """The locators of the virtual systems, one per line: ``"sim:"`` (or the configuration file's
    locators) then every one given to :func:`smarpod_pin.virtual.configure`.

    Args:
        options: Search options (accepted and ignored).
    """
    if not isinstance(options, str):
        raise _bad(f"options must be a string, got {options!r}")
    return "\n".join(registry.locators())


@_api
def GetModels() -> list[int]:
    """The supported model codes: :data:`~smarpod_pin.virtual.VIRTUAL_MODEL` and every code given
    to ``configure(..., model=)`` or :func:`ConfigureController`."""
    return registry.models()


@_api
def GetModelName(model: int) -> str:
    """The name of a model code: every code ``Open`` accepts has one.

    Without a configuration, or for a locator configured without a model code, ``Open`` takes
    any code (e.g. the vendor's 10001 of an existing script), and every code is named as the
    robot it opens; a configuration that fixes every locator's code names those only
    (``HARDWARE_MODEL_UNKNOWN`` for another). ``INVALID_PARAMETER`` for a value that is not an
    unsigned 32-bit integer.
    """
    code = _uint("model", model)
    name = registry.model_name(code)
    if name is None:
        raise Refusal(ErrorCode.HARDWARE_MODEL_UNKNOWN, f"model code {code} is not among {GetModels()}, "
                      "the codes the configuration lets Open take")
    return name


@_api
def GetStatusInfo(code: int) -> str:
    """A text for an error code; ``INVALID_PARAMETER`` for a code that is none (as the header says)."""
    try:
        c = ErrorCode(_int("code", code))
    except ValueError:
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"no status code {_short(code)}") from None
    return STATUS_INFO[c]


@_api
def ConfigureController(model: int, locator: str) -> None:
    """Write the configuration of ``model`` into the controller at ``locator``.

    From then on ``Open`` of ``locator`` requires that model code (``SYSTEM_CONFIGURATION``
    otherwise). On the real controller this follows a firmware update or a replaced robot,
    and a calibration should follow; here it only records the code.
    """
    code = _uint("model", model)
    registry.set_model(code, locator)  # the registry checks the locator


@_api
def Open(model: int, locator: str) -> int:
    """Open a virtual device; its handle (an ``int``).

    Each ``Open`` is a new device, independent of every other (even of the same locator):
    at home, unreferenced, sensors enabled, default settings, its own virtual clock
    (the locator's ``time_scale``, :func:`smarpod_pin.virtual.configure`). The first ``Open``
    of a robot in a process warms it up (a reachability check, a path check, an IGM: about a
    second), so that the calls a client times afterwards (a non-blocking ``Move``) do not.

    Args:
        model: Model code (unsigned); any, unless the locator was configured with one.
        locator: Any well-formed locator (``"sim:"``, ``"usb:ix:0"``...: the packaged nominal
            robot unless configured, :mod:`smarpod_pin.virtual.config`).

    Raises:
        Error: ``INVALID_SYSTEM_LOCATOR`` (not a locator: 1 to :data:`MAX_LOCATOR` printable
            ASCII characters, ``scheme:rest``), ``NO_SYSTEMS_FOUND`` (the configuration file lists
            other locators), ``SYSTEM_CONFIGURATION`` (not the configured model code, or a bad
            configuration file), ``INVALID_PARAMETER``.
    """
    code = _uint("model", model)
    return registry.open_device(code, locator)  # the registry checks the locator


@_api
def ConfigureSystem(h: int) -> None:
    """Configure the opened controller for its model (recorded; refused while moving: ``NOT_STOPPED``)."""
    registry.lookup(h).configure_system()


@_api
def GetSystemLocator(h: int) -> str:
    """The locator the handle was opened with."""
    return registry.lookup(h).locator


@_api
def Close(h: int) -> None:
    """End the session: stop what is under way (a waiting ``Move`` raises ``STOPPED``); the handle
    is invalid afterwards (``INVALID_ID``)."""
    registry.close_device(h)


# -- properties -------------------------------------------------------------------------------
@_api
def Set_ui(h: int, property: int, value: int) -> None:
    """Set an integer property (unsigned value).

    Properties and values: ``FREF_METHOD`` (``DEFAULT`` or a :class:`FrefMethod`),
    ``FREF_XDIRECTION``/``YDIRECTION``/``ZDIRECTION`` (``DEFAULT``, ``Direction.POSITIVE`` or
    ``NEGATIVE``, optionally ``| Direction.REVERSE``), ``PIVOT_MODE`` (a :class:`PivotMode`;
    refused while moving, the platform stays where it is), ``FREF_AND_CAL_FREQUENCY``
    [Hz] (1 to 18500), ``SIM_CHECK_PATH`` (0 or 1). The referencing settings and frequencies
    are stored, not modelled. ``POSITIONERS_MIN_SPEED`` and ``SIM_MIN_CLEARANCE`` are doubles
    (:func:`Set_d`): ``INVALID_PARAMETER`` here; an unknown property ``UNKNOWN_PROPERTY``.
    """
    device = registry.lookup(h)
    device.set_property(_uint("property", property), _uint("value", value), "i")


@_api
def Get_ui(h: int, property: int) -> int:
    """An integer property (see :func:`Set_ui`)."""
    return int(registry.lookup(h).get_property(_uint("property", property), "i"))


@_api
def Set_i(h: int, property: int, value: int) -> None:
    """Set an integer property (signed value; the same properties as :func:`Set_ui`)."""
    device = registry.lookup(h)
    device.set_property(_uint("property", property), _int("value", value, -(2**31), 2**31 - 1), "i")


@_api
def Get_i(h: int, property: int) -> int:
    """An integer property (see :func:`Set_ui`)."""
    return int(registry.lookup(h).get_property(_uint("property", property), "i"))


@_api
def Set_d(h: int, property: int, value: float) -> None:
    """Set a double property: ``POSITIONERS_MIN_SPEED`` [m/s] (0 to 1, stored, not modelled) or
    ``SIM_MIN_CLEARANCE`` [m] (0 to 1: the clearance to the scene a reachable pose keeps)."""
    device = registry.lookup(h)
    device.set_property(_uint("property", property), _float("value", value, "m/s or m"), "d")


@_api
def Get_d(h: int, property: int) -> float:
    """A double property (see :func:`Set_d`)."""
    return float(registry.lookup(h).get_property(_uint("property", property), "d"))


# -- sensors, frequency, speed, acceleration ---------------------------------------------------
@_api
def SetSensorMode(h: int, mode: int) -> None:
    """Set the sensor power mode (:class:`SensorPowerMode`; default ``ENABLED``).

    With ``DISABLED``, moves, referencing, calibration and ``GetPose`` are refused with
    ``SENSORS_DISABLED``; disabling is refused while moving (``NOT_STOPPED``).
    """
    registry.lookup(h).set_sensor_mode(_uint("mode", mode))


@_api
def GetSensorMode(h: int) -> int:
    """The sensor power mode (:class:`SensorPowerMode` value)."""
    return registry.lookup(h).get_sensor_mode()


@_api
def SetMaxFrequency(h: int, hz: int) -> None:
    """Set the largest closed-loop frequency [Hz] (1 to 18500; stored, not modelled)."""
    registry.lookup(h).set_max_frequency(_uint("hz", hz))


@_api
def GetMaxFrequency(h: int) -> int:
    """The largest closed-loop frequency [Hz] (default 18500)."""
    return registry.lookup(h).get_max_frequency()


@_api
def SetSpeed(h: int, speed_control: int, speed: float) -> None:
    """Set speed control on (``TRUE``) or off (``FALSE``) and the speed [m/s]: on (0, 1], off [0, 1].

    On, the actuators move at most at ``speed`` (clipped to the robot's
    ``actuator_max_speed``); off (the default), at ``actuator_max_speed``. A move takes the
    time its slowest actuator needs (see :func:`Move`). A move under way keeps its timing.
    """
    registry.lookup(h).set_speed(_switch("speed_control", speed_control), _float("speed", speed, "m/s"))


@_api
def GetSpeed(h: int) -> tuple[int, float]:
    """``(speed_control, speed)``: on (1) / off (0), and the speed set [m/s]."""
    return registry.lookup(h).get_speed()


@_api
def SetAcceleration(h: int, acceleration_control: int, acceleration: float) -> None:
    """Set acceleration control on/off and the acceleration [m/s^2]: on (0, 1000], off [0, 1000].

    On, the limiting actuator follows a trapezoidal speed profile (accelerate, cruise,
    brake); off (the default), moves start and stop at full speed.
    """
    registry.lookup(h).set_acceleration(
        _switch("acceleration_control", acceleration_control), _float("acceleration", acceleration, "m/s^2"))


@_api
def GetAcceleration(h: int) -> tuple[int, float]:
    """``(acceleration_control, acceleration)``: on (1) / off (0), and [m/s^2] (default 1)."""
    return registry.lookup(h).get_acceleration()


# -- referencing, calibration ------------------------------------------------------------------
@_api
def FindReferenceMarks(h: int) -> None:
    """Reference the positioners; afterwards :func:`IsReferenced` is true and the platform is at home.

    Blocks for :data:`~smarpod_pin.virtual.REFERENCING_TIME` virtual seconds (status
    ``REFERENCING``; the referencing motion itself is not modelled). It drops the old
    reference when it starts: a ``Stop`` from another thread aborts it (``STOPPED``) and
    leaves the device unreferenced, even if it was referenced before. Refused with the sensors
    disabled (``SENSORS_DISABLED``) or while moving (``NOT_STOPPED``).
    """
    registry.lookup(h).find_reference_marks()


@_api
def IsReferenced(h: int) -> bool:
    """Whether the positioners are referenced (a new device is not)."""
    return registry.lookup(h).is_referenced()


@_api
def Calibrate(h: int) -> None:
    """Calibrate the positioner sensors: blocks for :data:`~smarpod_pin.virtual.CALIBRATION_TIME`
    virtual seconds (status ``CALIBRATING``); the platform and the referencing are unchanged."""
    registry.lookup(h).calibrate()


# -- pivot, coordinate system, axes orientation ------------------------------------------------
@_api
def SetPivot(h: int, pivot: Any) -> None:
    """Set the pivot ``[x, y, z]`` [m]: from the platform centre at home, along the base's axes.

    (Along the turned axes when an axes orientation is set.) ``[0, 0, 0]``, the default, is
    the platform centre ``E``. With ``PIVOT_MODE`` ``RELATIVE`` the pivot moves with the
    platform, with ``FIXED`` it stays fixed in the base. The platform does not move; its pose
    reads differently. Refused while moving (``NOT_STOPPED``).
    """
    try:
        values = list(pivot)
    except TypeError:
        raise _bad(f"pivot must be [x, y, z] [m], got {pivot!r}") from None
    if len(values) != 3:
        raise _bad(f"pivot must be [x, y, z] [m], got {pivot!r}")
    p = tuple(_float(f"pivot[{k}]", v, "m") for k, v in enumerate(values))
    registry.lookup(h).set_pivot(p)  # type: ignore[arg-type]


@_api
def GetPivot(h: int) -> list[float]:
    """The pivot ``[x, y, z]`` [m] (see :func:`SetPivot`)."""
    return registry.lookup(h).get_pivot()


@_api
def SetCoordinateSystem(h: int, pose: Pose) -> None:
    """Set the user coordinate system, a pose [m, deg]: a zero offset (the virtual semantics).

    The pose sent to the model is the pose given plus ``pose``, coordinate by coordinate
    (``x + x_C``, ..., ``rz + rz_C``): for translations and a rotation about one axis a
    rigid change of the zero; with two or more angles an offset of the angles. Moves stay
    straight in the user's coordinates. As the vendor's header says, only with a zero axes
    orientation (else ``INVALID_PARAMETER``); ``Pose(0, 0, 0, 0, 0, 0)`` resets it. Refused
    while moving (``NOT_STOPPED``).
    """
    values = _pose("pose", pose)
    registry.lookup(h).set_coordinate_system(values)


@_api
def GetCoordinateSystem(h: int) -> Pose:
    """The user coordinate system (a :class:`Pose` [m, deg]; zero by default)."""
    return Pose(*registry.lookup(h).get_coordinate_system())


@_api
def SetCurrentPoseAsZero(h: int) -> None:
    """Make the current pose the coordinate system's zero: ``GetPose`` reads zero afterwards.

    Sets the coordinate system (:func:`SetCoordinateSystem`) to the current pose without the
    offset; the platform does not move. Needs referencing and a zero axes orientation.
    """
    registry.lookup(h).set_current_pose_as_zero()


@_api
def SetAxesOrientation(h: int, rx: float, ry: float, rz: float) -> None:
    """Turn the user's axes by ``(rx, ry, rz)`` [deg] (:math:`A = R_z R_y R_x`) from the base's.

    Poses are then the same motions seen in the turned axes, about the platform centre at
    home: translation ``A t``, rotation ``A R A^T``, pivot ``A p`` in the base. As the vendor's
    header says, only with a zero coordinate system (else ``INVALID_PARAMETER``). Refused
    while moving (``NOT_STOPPED``).
    """
    a = (_float("rx", rx, "deg"), _float("ry", ry, "deg"), _float("rz", rz, "deg"))
    registry.lookup(h).set_axes_orientation(a)


@_api
def GetAxesOrientation(h: int) -> tuple[float, float, float]:
    """The axes orientation ``(rx, ry, rz)`` [deg] (zero by default)."""
    return registry.lookup(h).get_axes_orientation()


# -- poses and moves ---------------------------------------------------------------------------
@_api
def IsPoseReachable(h: int, pose: Pose) -> bool:
    """Whether ``pose`` [m, deg] is reachable: ``robot.reachable`` of its model pose.

    Every joint travel (actuators and passive slides), the rotule tilt and every collision
    with the device's scene, with the clearance ``Property.SIM_MIN_CLEARANCE``; the pose is
    read with the device's pivot, pivot mode, coordinate system and axes orientation. Only
    the end pose is judged (the path to it: :func:`Move`). Needs no referencing. A pose
    beyond the model's range (1 m, two turns) is not reachable; a non-finite one is an
    ``INVALID_PARAMETER``.
    """
    values = _pose("pose", pose)
    return registry.lookup(h).is_pose_reachable(values)


@_api
def GetPose(h: int) -> Pose:
    """The current pose [m, deg], interpolated during a move.

    Read with the device's pivot, pivot mode, coordinate system and axes orientation.
    ``NOT_REFERENCED`` before referencing, ``SENSORS_DISABLED`` with the sensors off.
    """
    return Pose(*registry.lookup(h).get_pose())


@_api
def GetMoveStatus(h: int) -> int:
    """What the positioner does now (a :class:`MoveStatus` value).

    ``MOVING`` until a move's end, then ``HOLDING`` for its hold time, then ``STOPPED``;
    ``REFERENCING``/``CALIBRATING`` during those; ``STANDBY`` after :func:`Standby`.
    """
    return registry.lookup(h).get_move_status()


@_api
def Move(h: int, pose: Pose, hold_time: int, wait_for_completion: bool) -> None:
    """Move to ``pose`` [m, deg], then hold it ``hold_time`` [ms] (``HOLDTIME_INFINITE``: indefinitely).

    The move is a straight line in the model's pose coordinates from where the platform is
    (see :mod:`smarpod_pin.virtual`). It is refused, and the platform does not move,
    with ``POSE_UNREACHABLE`` when the end pose is not reachable (:func:`IsPoseReachable`)
    or, with ``Property.SIM_CHECK_PATH`` on (the default), when the path leaves the
    reachable set (``robot.check_path``: limits, tilt, collisions, type II singularities):
    the message names the first violation, its fraction of the path and its pose.

    Its duration is the time its slowest actuator needs at the speed (:func:`SetSpeed`), on
    the device's virtual clock. With ``wait_for_completion`` true the call returns at the
    arrival; false, at once: :func:`GetMoveStatus` reads ``MOVING`` and :func:`GetPose`
    interpolates until the end. A ``Move`` during a move overrides it: the new move starts
    where the platform is, and a call still waiting for the first one raises
    ``COMMAND_OVERRIDDEN``. A refused ``Move`` leaves a move under way going.

    Args:
        h: Handle.
        pose: Target :class:`Pose` [m, deg].
        hold_time: Hold time [ms], 0 to ``HOLDTIME_INFINITE`` (60000, infinite).
        wait_for_completion: ``True``/``False`` (or 1/0).

    Raises:
        Error: ``NOT_REFERENCED``, ``SENSORS_DISABLED``, ``BUSY`` (referencing or calibrating),
            ``POSE_UNREACHABLE``, ``INVALID_PARAMETER``; while waiting, ``COMMAND_OVERRIDDEN``
            (another ``Move``) or ``STOPPED`` (``Stop``, ``StopAndHold``, ``Standby``,
            ``Close`` from another thread).
    """
    values = _pose("pose", pose)
    hold = _int("hold_time", hold_time, 0, HOLDTIME_INFINITE)
    wait = _switch("wait_for_completion", wait_for_completion)
    registry.lookup(h).move(values, hold, bool(wait))


@_api
def Stop(h: int) -> None:
    """Stop where the platform is (status ``STOPPED``); aborts referencing or calibration too."""
    registry.lookup(h).stop(None)


@_api
def StopAndHold(h: int, hold_time: int) -> None:
    """Stop where the platform is and hold there ``hold_time`` [ms] (``HOLDTIME_INFINITE``: until
    the next command): status ``HOLDING``, then ``STOPPED``."""
    hold = _int("hold_time", hold_time, 0, HOLDTIME_INFINITE)
    registry.lookup(h).stop(hold)


@_api
def Standby(h: int) -> None:
    """Stop where the platform is and enter ``STANDBY`` until the next move."""
    registry.lookup(h).stop(None, standby=True)


__all__ = [
    "DEFAULT",
    "FALSE",
    "HOLDTIME_INFINITE",
    "MAX_LOCATOR",
    "TRUE",
    "Axis",
    "Calibrate",
    "Close",
    "ConfigureController",
    "ConfigureSystem",
    "Direction",
    "Error",
    "ErrorCode",
    "FindReferenceMarks",
    "FindSystems",
    "FrefMethod",
    "GetAcceleration",
    "GetAxesOrientation",
    "GetCoordinateSystem",
    "GetDLLVersion",
    "GetMaxFrequency",
    "GetModelName",
    "GetModels",
    "GetMoveStatus",
    "GetPivot",
    "GetPose",
    "GetSensorMode",
    "GetSpeed",
    "GetStatusInfo",
    "GetSystemLocator",
    "Get_d",
    "Get_i",
    "Get_ui",
    "IsPoseReachable",
    "IsReferenced",
    "Move",
    "MoveStatus",
    "Open",
    "PivotMode",
    "Pose",
    "Property",
    "SensorPowerMode",
    "SetAcceleration",
    "SetAxesOrientation",
    "SetCoordinateSystem",
    "SetCurrentPoseAsZero",
    "SetMaxFrequency",
    "SetPivot",
    "SetSensorMode",
    "SetSpeed",
    "Set_d",
    "Set_i",
    "Set_ui",
    "Standby",
    "Stop",
    "StopAndHold",
    "api_version",
]
