"""The virtual controller's interface: the vendor's names, numbers, argument order and error codes.

The numeric values are the vendor's documented ones (the C header ``SmarPod.h`` of API 1.11 and
the Python package ``smaract.smarpod`` that wraps it); a script of the vendor's usual shape runs
unchanged against ``smarpod_pin.virtual.smarpod``.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import sys
import types
from enum import IntEnum

import pytest
from conftest import virtual_devices

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import SmarPod, SmarPodError
from smarpod_pin.virtual.smarpod import Error, ErrorCode, Pose, Property


@pytest.fixture(autouse=True)
def _clean():
    """Every test starts with no configured locator and leaves none (nor an open handle)."""
    yield from virtual_devices()


def _code(excinfo) -> ErrorCode:
    return ErrorCode(excinfo.value.code)


# -- names and numbers ----------------------------------------------------------------------------
#: The vendor's documented numeric values, enumeration by enumeration.
VENDOR_VALUES = {
    "ErrorCode": dict(
        OK=0, OTHER=1, SYSTEM_NOT_INITIALIZED=2, NO_SYSTEMS_FOUND=3, INVALID_PARAMETER=4, COMMUNICATION=5,
        UNKNOWN_PROPERTY=6, RESOURCE_TOO_OLD=7, FEATURE_UNAVAILABLE=8, INVALID_SYSTEM_LOCATOR=9,
        QUERYBUFFER_SIZE=10, COMMUNICATION_TIMEOUT=11, DRIVER=12, STATUS_CODE_UNKNOWN=500, INVALID_ID=501,
        INITIALIZED=502, HARDWARE_MODEL_UNKNOWN=503, WRONG_COMM_MODE=504, NOT_INITIALIZED=505,
        INVALID_SYSTEM_ID=506, NOT_ENOUGH_CHANNELS=507, INVALID_CHANNEL=508, CHANNEL_USED=509,
        SENSORS_DISABLED=510, WRONG_SENSOR_TYPE=511, SYSTEM_CONFIGURATION=512, SENSOR_NOT_FOUND=513,
        STOPPED=514, BUSY=515, NOT_REFERENCED=550, POSE_UNREACHABLE=551, COMMAND_OVERRIDDEN=552,
        ENDSTOP_REACHED=553, NOT_STOPPED=554, COULD_NOT_REFERENCE=555, COULD_NOT_CALIBRATE=556,
    ),
    "Property": dict(
        FREF_METHOD=1000, FREF_ZDIRECTION=1002, FREF_XDIRECTION=1003, FREF_YDIRECTION=1004, PIVOT_MODE=1010,
        FREF_AND_CAL_FREQUENCY=1020, POSITIONERS_MIN_SPEED=1100,
    ),
    "PivotMode": dict(RELATIVE=0, FIXED=1),
    "FrefMethod": dict(SEQUENTIAL=1, ZSAFE=2, XYSAFE=3),
    "Direction": dict(POSITIVE=0x0100, NEGATIVE=0x0200, REVERSE=0x1000),
    "Axis": dict(X=0x1, Y=0x2, Z=0x4),
    "SensorPowerMode": dict(DISABLED=0, ENABLED=1, POWERSAVE=2),
    "MoveStatus": dict(STOPPED=0, HOLDING=1, MOVING=2, CALIBRATING=3, REFERENCING=4, STANDBY=5),
}


@pytest.mark.parametrize("enum", sorted(VENDOR_VALUES))
def test_enumerations_have_the_vendors_values(enum):
    cls = getattr(smarpod, enum)
    assert issubclass(cls, IntEnum)
    values = {m.name: int(m) for m in cls}
    if enum == "Property":  # and the virtual ones, outside the vendor's range
        sim = {n: v for n, v in values.items() if n.startswith("SIM_")}
        assert set(sim) == {"SIM_CHECK_PATH", "SIM_MIN_CLEARANCE"}
        assert all(not 1000 <= v <= 1100 for v in sim.values())
        values = {n: v for n, v in values.items() if n not in sim}
    assert values == VENDOR_VALUES[enum]


def test_constants():
    assert (smarpod.DEFAULT, smarpod.TRUE, smarpod.FALSE, smarpod.HOLDTIME_INFINITE) == (0, 1, 0, 60000)
    assert smarpod.api_version[:2] == (1, 11) and smarpod.GetDLLVersion() == smarpod.api_version


#: Every function of the vendor's interface, with its parameters in the vendor's order.
SIGNATURES = {
    "GetDLLVersion": [], "FindSystems": ["options"], "GetModels": [], "GetModelName": ["model"],
    "GetStatusInfo": ["code"], "ConfigureController": ["model", "locator"], "Open": ["model", "locator"],
    "ConfigureSystem": ["h"], "GetSystemLocator": ["h"], "Close": ["h"],
    "Set_ui": ["h", "property", "value"], "Get_ui": ["h", "property"],
    "Set_i": ["h", "property", "value"], "Get_i": ["h", "property"],
    "Set_d": ["h", "property", "value"], "Get_d": ["h", "property"],
    "SetSensorMode": ["h", "mode"], "GetSensorMode": ["h"], "SetMaxFrequency": ["h", "hz"],
    "GetMaxFrequency": ["h"], "SetSpeed": ["h", "speed_control", "speed"], "GetSpeed": ["h"],
    "SetAcceleration": ["h", "acceleration_control", "acceleration"], "GetAcceleration": ["h"],
    "FindReferenceMarks": ["h"], "IsReferenced": ["h"], "Calibrate": ["h"],
    "SetPivot": ["h", "pivot"], "GetPivot": ["h"], "IsPoseReachable": ["h", "pose"], "GetPose": ["h"],
    "GetMoveStatus": ["h"], "Move": ["h", "pose", "hold_time", "wait_for_completion"], "Stop": ["h"],
    "StopAndHold": ["h", "hold_time"], "Standby": ["h"], "SetCoordinateSystem": ["h", "pose"],
    "GetCoordinateSystem": ["h"], "SetCurrentPoseAsZero": ["h"],
    "SetAxesOrientation": ["h", "rx", "ry", "rz"], "GetAxesOrientation": ["h"],
}


@pytest.mark.parametrize("name", sorted(SIGNATURES))
def test_every_function_exists_with_the_vendors_argument_order(name):
    fn = getattr(smarpod, name)
    assert callable(fn) and name in smarpod.__all__
    assert list(inspect.signature(fn).parameters) == SIGNATURES[name]
    assert fn.__doc__


def test_pose_and_error():
    p = Pose(1e-3, 2e-3, 3e-3, 4.0, 5.0, 6.0)
    assert (p.positionX, p.positionY, p.positionZ, p.rotationX, p.rotationY, p.rotationZ) == (
        1e-3, 2e-3, 3e-3, 4.0, 5.0, 6.0)
    p.positionX = 0.5e-3
    assert p == Pose(0.5e-3, 2e-3, 3e-3, 4, 5, 6) and p != Pose()
    assert Pose() == Pose(0, 0, 0, 0, 0, 0)
    e = Error("Move", ErrorCode.POSE_UNREACHABLE, "why")
    assert (e.func, e.code, e.message) == ("Move", 551, "why")
    assert "Move" in str(e) and "POSE_UNREACHABLE" in str(e) and "551" in str(e)
    assert isinstance(e, SmarPodError) and isinstance(e, Exception)


def test_status_info_systems_models():
    for code in ErrorCode:
        assert isinstance(smarpod.GetStatusInfo(code), str) and smarpod.GetStatusInfo(int(code))
    for bad in (12345, 13, 499, -1, 2**32):  # the header: INVALID_PARAMETER for an unknown code
        with pytest.raises(Error) as ei:
            smarpod.GetStatusInfo(bad)
        assert _code(ei) == ErrorCode.INVALID_PARAMETER and ei.value.func == "GetStatusInfo"
    assert smarpod.FindSystems().splitlines() == ["sim:"]
    virtual.configure("usb:ix:0", time_scale=0)
    virtual.configure("sim:chamber", time_scale=0, model=4242)
    assert smarpod.FindSystems().splitlines() == ["sim:", "usb:ix:0", "sim:chamber"]
    assert smarpod.GetModels() == sorted([virtual.VIRTUAL_MODEL, 4242])
    assert "115.25" in smarpod.GetModelName(virtual.VIRTUAL_MODEL)
    assert "sim:chamber" in smarpod.GetModelName(4242)
    # every code Open accepts has a name (Open takes any code on a locator configured without one)
    for code in (7, 10001, 0, 2**32 - 1):
        h = smarpod.Open(code, "sim:")
        assert "115.25" in smarpod.GetModelName(code)
        smarpod.Close(h)
    for bad in (-1, 2**32, 1.5, "10001"):
        with pytest.raises(Error) as ei:
            smarpod.GetModelName(bad)
        assert _code(ei) == ErrorCode.INVALID_PARAMETER


def test_open_locators_and_models():
    h = smarpod.Open(10001, "sim:")  # any model code, unless configured
    assert smarpod.GetSystemLocator(h) == "sim:"
    h2 = smarpod.Open(10001, "sim:anything")  # an unconfigured "sim:NAME": the nominal robot
    assert virtual.device(h2).robot.geometry.name == SmarPod.nominal().geometry.name
    assert h2 != h
    h3 = smarpod.Open(10001, "usb:ix:0")  # not bound: any well-formed locator opens the nominal robot
    assert virtual.device(h3).robot is virtual.device(h2).robot and virtual.clock(h3).time_scale == 1.0
    longest = smarpod.MAX_LOCATOR  # the C interface's locator buffer, less its NUL
    for bad in ("usb", "usb ix:0", ":ix", "usb:ix:é", "sim:" + "x" * (longest - 3), 7):
        with pytest.raises(Error) as ei:
            smarpod.Open(10001, bad)
        assert _code(ei) == ErrorCode.INVALID_SYSTEM_LOCATOR and ei.value.func == "Open"
    smarpod.Open(10001, "sim:" + "x" * (longest - 4))  # the longest locator
    virtual.configure("usb:ix:0", time_scale=0, model=10001)
    smarpod.Open(10001, "usb:ix:0")
    with pytest.raises(Error) as ei:
        smarpod.Open(10002, "usb:ix:0")
    assert _code(ei) == ErrorCode.SYSTEM_CONFIGURATION
    smarpod.ConfigureController(10002, "usb:ix:0")
    smarpod.Open(10002, "usb:ix:0")
    for bad in (-1, 2**32, 1.5, "10001"):
        with pytest.raises(Error) as ei:
            smarpod.Open(bad, "sim:")
        assert _code(ei) == ErrorCode.INVALID_PARAMETER
    with pytest.raises(Error) as ei:
        smarpod.Open(1, "")
    assert _code(ei) == ErrorCode.INVALID_SYSTEM_LOCATOR


def test_configure_binds_a_robot_and_a_scene(robot):
    import numpy as np
    import pinocchio as pin

    from smarpod_pin import Scene, Sphere

    scene = Scene().add_obstacle("ball", Sphere(1e-3), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])))
    virtual.configure("sim:calibrated", robot=robot)
    virtual.configure("sim:chamber", robot=robot, scene=scene)
    a, b = smarpod.Open(1, "sim:calibrated"), smarpod.Open(1, "sim:chamber")
    assert virtual.device(a).robot is robot and len(virtual.device(a).scene) == 0
    assert virtual.device(b).scene == scene and virtual.device(b).robot.geometry is robot.geometry
    assert virtual.clock(a).time_scale == 1.0  # the default: real time
    virtual.unconfigure("sim:chamber")
    assert smarpod.FindSystems().splitlines() == ["sim:", "sim:calibrated"]
    assert virtual.device(b).scene == scene  # an open device keeps what it was opened with
    assert sorted(virtual.handles())[-2:] == [a, b]


def test_configure_checks_its_arguments():
    from smarpod_pin.exceptions import ArgumentTypeError, OutOfRangeError

    with pytest.raises(ArgumentTypeError):
        virtual.configure("", time_scale=0)
    with pytest.raises(ArgumentTypeError):
        virtual.configure("sim:", robot="nominal")
    with pytest.raises(ArgumentTypeError):
        virtual.configure("sim:", scene=[])
    with pytest.raises(OutOfRangeError):
        virtual.configure("sim:", time_scale=-1)
    with pytest.raises(OutOfRangeError):
        virtual.configure("sim:", model=-5)


def test_bad_and_closed_handles_give_invalid_id():
    h = smarpod.Open(1, "sim:")
    smarpod.Close(h)
    for bad in (h, 99999, -1, "0", None, True):
        for fn, args in ((smarpod.GetPose, ()), (smarpod.GetMoveStatus, ()), (smarpod.Stop, ()),
                         (smarpod.Move, (Pose(), 0, True)), (smarpod.Set_ui, (Property.PIVOT_MODE, 0)),
                         (smarpod.Close, ()), (smarpod.IsReferenced, ())):
            with pytest.raises(Error) as ei:
                fn(bad, *args)
            assert _code(ei) == ErrorCode.INVALID_ID and ei.value.func == fn.__name__
    with pytest.raises(Error) as ei:
        virtual.device(h)
    assert _code(ei) == ErrorCode.INVALID_ID
    with pytest.raises(Error):
        virtual.clock(h)


def test_properties_defaults_round_trips_and_refusals():
    h = smarpod.Open(1, "sim:")
    assert smarpod.Get_ui(h, Property.PIVOT_MODE) == smarpod.PivotMode.RELATIVE
    assert smarpod.Get_ui(h, Property.SIM_CHECK_PATH) == 1
    assert smarpod.Get_d(h, Property.SIM_MIN_CLEARANCE) == 0.0
    for prop, value in ((Property.FREF_METHOD, smarpod.FrefMethod.ZSAFE),
                        (Property.FREF_ZDIRECTION, smarpod.Direction.NEGATIVE),
                        (Property.FREF_XDIRECTION, smarpod.Direction.POSITIVE | smarpod.Direction.REVERSE),
                        (Property.FREF_YDIRECTION, smarpod.DEFAULT),
                        (Property.FREF_AND_CAL_FREQUENCY, 8000),
                        (Property.PIVOT_MODE, smarpod.PivotMode.FIXED), (Property.SIM_CHECK_PATH, 0)):
        smarpod.Set_ui(h, prop, value)
        assert smarpod.Get_ui(h, prop) == value == smarpod.Get_i(h, prop)
    smarpod.Set_i(h, Property.FREF_METHOD, smarpod.DEFAULT)
    assert smarpod.Get_ui(h, Property.FREF_METHOD) == 0
    smarpod.Set_d(h, Property.POSITIONERS_MIN_SPEED, 1e-6)
    assert smarpod.Get_d(h, Property.POSITIONERS_MIN_SPEED) == 1e-6
    cases = [
        (smarpod.Set_ui, (1001, 0), ErrorCode.UNKNOWN_PROPERTY),
        (smarpod.Get_ui, (4242,), ErrorCode.UNKNOWN_PROPERTY),
        (smarpod.Get_d, (99,), ErrorCode.UNKNOWN_PROPERTY),
        (smarpod.Set_ui, (Property.PIVOT_MODE, 2), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.PIVOT_MODE, -1), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_i, (Property.FREF_METHOD, -1), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.FREF_METHOD, 7), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.FREF_ZDIRECTION, 3), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.FREF_AND_CAL_FREQUENCY, 0), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.SIM_CHECK_PATH, 2), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.POSITIONERS_MIN_SPEED, 1), ErrorCode.INVALID_PARAMETER),  # a double
        (smarpod.Get_ui, (Property.SIM_MIN_CLEARANCE,), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_d, (Property.PIVOT_MODE, 1.0), ErrorCode.INVALID_PARAMETER),  # an integer
        (smarpod.Set_d, (Property.SIM_MIN_CLEARANCE, -1e-3), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_d, (Property.SIM_MIN_CLEARANCE, float("nan")), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, (Property.PIVOT_MODE, 0.5), ErrorCode.INVALID_PARAMETER),
        (smarpod.Set_ui, ("PIVOT_MODE", 0), ErrorCode.INVALID_PARAMETER),
    ]
    for fn, args, code in cases:
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert _code(ei) == code, (fn.__name__, args, str(ei.value))
        assert ei.value.func == fn.__name__


def test_settings_round_trips_and_refusals():
    h = smarpod.Open(1, "sim:")
    assert smarpod.GetSensorMode(h) == smarpod.SensorPowerMode.ENABLED
    smarpod.SetSensorMode(h, smarpod.SensorPowerMode.POWERSAVE)
    assert smarpod.GetSensorMode(h) == 2
    smarpod.SetMaxFrequency(h, 18500)
    assert smarpod.GetMaxFrequency(h) == 18500
    assert smarpod.GetSpeed(h) == (0, SmarPod.nominal().actuator_max_speed)
    smarpod.SetSpeed(h, smarpod.TRUE, 3e-3)
    assert smarpod.GetSpeed(h) == (1, 3e-3)
    smarpod.SetSpeed(h, False, 2e-3)
    assert smarpod.GetSpeed(h) == (0, 2e-3)
    smarpod.SetAcceleration(h, 1, 0.5)
    assert smarpod.GetAcceleration(h) == (1, 0.5)
    smarpod.SetPivot(h, [0.0, 0.0, 10e-3])
    assert smarpod.GetPivot(h) == [0.0, 0.0, 10e-3]
    smarpod.SetCoordinateSystem(h, Pose(1e-3, 0, 0, 0, 0, 2))
    assert smarpod.GetCoordinateSystem(h) == Pose(1e-3, 0.0, 0.0, 0.0, 0.0, 2.0)
    with pytest.raises(Error) as ei:  # "only with zero coordinate system"
        smarpod.SetAxesOrientation(h, 0, 0, 30)
    assert _code(ei) == ErrorCode.INVALID_PARAMETER
    smarpod.SetCoordinateSystem(h, Pose(0, 0, 0, 0, 0, 0))
    smarpod.SetAxesOrientation(h, 0, 0, 30)
    assert smarpod.GetAxesOrientation(h) == (0.0, 0.0, 30.0)
    with pytest.raises(Error) as ei:  # "only with zero axes orientation"
        smarpod.SetCoordinateSystem(h, Pose(1e-3, 0, 0, 0, 0, 0))
    assert _code(ei) == ErrorCode.INVALID_PARAMETER
    cases = [
        (smarpod.SetSensorMode, (3,)), (smarpod.SetSensorMode, (-1,)), (smarpod.SetMaxFrequency, (0,)),
        (smarpod.SetMaxFrequency, (10**6,)), (smarpod.SetSpeed, (2, 1e-3)), (smarpod.SetSpeed, (1, 0.0)),
        (smarpod.SetSpeed, (1, -1e-3)), (smarpod.SetSpeed, (1, float("inf"))),
        (smarpod.SetSpeed, (1, "fast")),
        (smarpod.SetAcceleration, (1, 0.0)), (smarpod.SetPivot, ([0, 0],)), (smarpod.SetPivot, (5,)),
        (smarpod.SetPivot, ([0, 0, float("nan")],)), (smarpod.SetPivot, ([2.0, 0, 0],)),
        (smarpod.SetAxesOrientation, (0, float("nan"), 0)), (smarpod.SetCoordinateSystem, ((0, 0, 0),)),
        (smarpod.IsPoseReachable, ("pose",)), (smarpod.IsPoseReachable, (Pose(float("nan")),)),
        (smarpod.Move, (Pose(), -1, True)), (smarpod.Move, (Pose(), 60001, True)),
        (smarpod.Move, (Pose(), 0, 2)), (smarpod.Move, (Pose(), 0.5, True)), (smarpod.Move, (None, 0, True)),
        (smarpod.StopAndHold, (-5,)),
    ]
    for fn, args in cases:
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert _code(ei) == ErrorCode.INVALID_PARAMETER, (fn.__name__, args, str(ei.value))
        assert ei.value.func == fn.__name__
    with pytest.raises(TypeError):  # a wrong argument count is Python's TypeError, as for any function
        smarpod.Move(h, Pose())


def test_a_new_device_is_unreferenced_and_sensors_disabled_refuse_moves():
    h = smarpod.Open(1, "sim:")
    assert not smarpod.IsReferenced(h)
    assert smarpod.GetMoveStatus(h) == smarpod.MoveStatus.STOPPED
    assert smarpod.IsPoseReachable(h, Pose(1e-3, 0, 0, 0, 0, 0))  # a computation: no referencing needed
    for fn, args in ((smarpod.Move, (Pose(1e-3, 0, 0, 0, 0, 0), 0, True)), (smarpod.GetPose, ()),
                     (smarpod.SetCurrentPoseAsZero, ())):
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert _code(ei) == ErrorCode.NOT_REFERENCED, fn.__name__
    smarpod.SetSensorMode(h, smarpod.SensorPowerMode.DISABLED)
    for fn in (smarpod.FindReferenceMarks, smarpod.Calibrate):
        with pytest.raises(Error) as ei:
            fn(h)
        assert _code(ei) == ErrorCode.SENSORS_DISABLED
    smarpod.SetSensorMode(h, smarpod.SensorPowerMode.ENABLED)
    smarpod.FindReferenceMarks(h)
    assert smarpod.IsReferenced(h)
    assert virtual.clock(h).now() == virtual.REFERENCING_TIME
    smarpod.SetSensorMode(h, smarpod.SensorPowerMode.DISABLED)
    for fn, args in ((smarpod.Move, (Pose(1e-3, 0, 0, 0, 0, 0), 0, True)), (smarpod.GetPose, ())):
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert _code(ei) == ErrorCode.SENSORS_DISABLED
    smarpod.SetSensorMode(h, smarpod.SensorPowerMode.POWERSAVE)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, True)
    assert smarpod.GetPose(h).positionX == pytest.approx(1e-3, abs=1e-15)
    smarpod.Calibrate(h)
    assert smarpod.IsReferenced(h) and smarpod.GetPose(h).positionX == pytest.approx(1e-3, abs=1e-15)
    smarpod.ConfigureSystem(h)


# -- a script of the vendor's usual shape, unchanged ---------------------------------------------
SCRIPT = '''
import smaract.smarpod as smarpod
from smaract.smarpod import Pose


def check_lib_compatibility():
    if smarpod.api_version[0] != smarpod.GetDLLVersion()[0]:
        raise RuntimeError("incompatible python api and library version")


def pose_to_str(pose):
    return "%s,%s,%s,%s,%s,%s" % (pose.positionX, pose.positionY, pose.positionZ,
                                  pose.rotationX, pose.rotationY, pose.rotationZ)


def check_pose_list(h, poses):
    for pose in poses:
        if not smarpod.IsPoseReachable(h, pose):
            return False
    return True


def move_sequence(h, seq):
    for pose in seq:
        print("moving to %s" % pose_to_str(pose))
        smarpod.Move(h, pose, 0, True)


def run(sequence):
    check_lib_compatibility()
    for locator in smarpod.FindSystems().splitlines():
        print("controller found: %s" % locator)
    h = None
    try:
        h = smarpod.Open(10001, "usb:ix:0")
        smarpod.Set_ui(h, smarpod.Property.FREF_AND_CAL_FREQUENCY, 8000)
        if not smarpod.IsReferenced(h):
            smarpod.Set_ui(h, smarpod.Property.FREF_METHOD, smarpod.DEFAULT)
            print("referencing...")
            smarpod.FindReferenceMarks(h)
        smarpod.SetSensorMode(h, smarpod.SensorPowerMode.ENABLED)
        mstat = smarpod.GetMoveStatus(h)
        print("movement status = %s (%s)" % (smarpod.MoveStatus(mstat).name, mstat))
        smarpod.Stop(h)
        smarpod.SetSpeed(h, 1, 3e-3)
        smarpod.SetMaxFrequency(h, 18500)
        smarpod.Set_ui(h, smarpod.Property.PIVOT_MODE, smarpod.PivotMode.RELATIVE)
        smarpod.SetPivot(h, [0, 0, 0])
        smarpod.SetCoordinateSystem(h, Pose(0, 0, 0, 0, 0, 0))
        if not check_pose_list(h, sequence):
            print("some poses are not reachable")
        move_sequence(h, sequence)
        pose = smarpod.GetPose(h)
        print("final pose: %s" % pose_to_str(pose))
        return pose
    except smarpod.Error as e:
        print("SmarPod error in %s: %s (%s)" % (e.func, smarpod.ErrorCode(e.code).name, e.code))
        return e
    finally:
        if h is not None:
            smarpod.Close(h)
'''


def _load_script(monkeypatch, import_line: str):
    """The vendor-shaped script as a module, importing the virtual controller by ``import_line``."""
    if import_line.startswith("import smaract"):  # the vendor's own import, resolved to ours
        package = types.ModuleType("smaract")
        package.smarpod = smarpod
        monkeypatch.setitem(sys.modules, "smaract", package)
        monkeypatch.setitem(sys.modules, "smaract.smarpod", smarpod)
        source = SCRIPT
    else:
        source = SCRIPT.replace("import smaract.smarpod as smarpod", import_line).replace(
            "from smaract.smarpod import Pose", "from smarpod_pin.virtual.smarpod import Pose")
    module = types.ModuleType("vendor_script")
    exec(compile(source, "vendor_script.py", "exec"), module.__dict__)
    return module


@pytest.mark.parametrize("import_line", ["import smaract.smarpod as smarpod",
                                         "import smarpod_pin.virtual.smarpod as smarpod"])
def test_a_vendor_script_runs_unchanged(monkeypatch, import_line):
    virtual.configure("usb:ix:0", time_scale=0)
    script = _load_script(monkeypatch, import_line)
    sequence = [Pose(0, 0, 0, 0, 0, 0), Pose(0, 0, 0.002, 0, 0, 0), Pose(0, 0, -0.002, 0, 0, 0),
                Pose(-0.002, 0, 0, 0, 0, 0), Pose(0.002, 0, 0, 0, 0, 0), Pose(0, 0.002, 0, 0, 0, 0),
                Pose(0, 0, 0, 5, 0, 0), Pose(0, 0, 0, 0, 5, 0), Pose(0, 0, 0, 0, 0, 10),
                Pose(0.001, -0.001, 0.0005, 1.5, -2, 3)]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        final = script.run(sequence)
    text = out.getvalue()
    assert "controller found: usb:ix:0" in text and "referencing..." in text
    assert "movement status = STOPPED (0)" in text
    assert "some poses are not reachable" not in text and "SmarPod error" not in text
    assert text.count("moving to") == len(sequence)
    last = sequence[-1]
    for name in ("positionX", "positionY", "positionZ", "rotationX", "rotationY", "rotationZ"):
        assert getattr(final, name) == pytest.approx(getattr(last, name), abs=1e-12)
    assert not virtual.handles()  # the script closed its handle


@pytest.mark.parametrize("import_line", ["import smaract.smarpod as smarpod"])
def test_a_vendor_script_meets_the_error_path(monkeypatch, import_line):
    virtual.configure("usb:ix:0", time_scale=0)
    script = _load_script(monkeypatch, import_line)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        err = script.run([Pose(0.001, 0, 0, 0, 0, 0), Pose(0.05, 0, 0, 0, 0, 0), Pose()])
    text = out.getvalue()
    assert "some poses are not reachable" in text
    assert "SmarPod error in Move: POSE_UNREACHABLE (551)" in text
    assert isinstance(err, smarpod.Error) and err.code == ErrorCode.POSE_UNREACHABLE
    assert "leg A radial" in err.message  # the model's reasons, with values and units
    assert not virtual.handles()


def test_turning_speed_and_acceleration_control_off_accepts_any_value():
    """``SetSpeed(h, 0, 0.0)`` (Odemis turns speed control off so) is accepted, and the same for
    the acceleration; with control on the value must still be positive."""
    h = smarpod.Open(1, "sim:")
    smarpod.SetSpeed(h, smarpod.TRUE, 3e-3)
    smarpod.SetSpeed(h, smarpod.FALSE, 0.0)
    assert smarpod.GetSpeed(h) == (0, 0.0)
    smarpod.SetAcceleration(h, 1, 0.5)
    smarpod.SetAcceleration(h, 0, 0.0)
    assert smarpod.GetAcceleration(h) == (0, 0.0)
    for fn, args in [(smarpod.SetSpeed, (0, -1e-3)), (smarpod.SetSpeed, (0, 2.0)),
                     (smarpod.SetSpeed, (1, 0.0)), (smarpod.SetSpeed, (0, float("nan"))),
                     (smarpod.SetAcceleration, (0, -1.0)),
                     (smarpod.SetAcceleration, (1, 0.0)), (smarpod.SetAcceleration, (0, 2e3))]:
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert _code(ei) == ErrorCode.INVALID_PARAMETER, (fn.__name__, args)
    # the refusals changed nothing
    assert smarpod.GetSpeed(h) == (0, 0.0) and smarpod.GetAcceleration(h) == (0, 0.0)
    # a move with speed control off runs at the actuators' speed, whatever speed was given with it
    smarpod.FindReferenceMarks(h)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, True)
    move = virtual.device(h).moves[-1]
    assert move.profile.speed == virtual.device(h).robot.actuator_max_speed
    assert move.profile.acceleration is None


def _numeric_arguments():
    """(function, arguments) for each numeric argument of the interface but the handle: ``"N"`` is
    the argument, ``"H"`` an open handle, ``"POSEk"`` a pose whose field ``k`` is the argument."""
    return [
        (smarpod.GetModelName, ["N"]), (smarpod.GetStatusInfo, ["N"]), (smarpod.Open, ["N", "sim:"]),
        (smarpod.ConfigureController, ["N", "sim:x"]),
        (smarpod.Set_ui, ["H", "N", 0]), (smarpod.Set_ui, ["H", Property.PIVOT_MODE, "N"]),
        (smarpod.Get_ui, ["H", "N"]), (smarpod.Set_i, ["H", Property.PIVOT_MODE, "N"]),
        (smarpod.Get_i, ["H", "N"]), (smarpod.Set_d, ["H", Property.POSITIONERS_MIN_SPEED, "N"]),
        (smarpod.Set_d, ["H", "N", 0.0]), (smarpod.Get_d, ["H", "N"]),
        (smarpod.SetSensorMode, ["H", "N"]), (smarpod.SetMaxFrequency, ["H", "N"]),
        (smarpod.SetSpeed, ["H", "N", 1e-3]), (smarpod.SetSpeed, ["H", 1, "N"]),
        (smarpod.SetAcceleration, ["H", "N", 1.0]), (smarpod.SetAcceleration, ["H", 1, "N"]),
        (smarpod.SetPivot, ["H", ["N", 0, 0]]), (smarpod.SetPivot, ["H", [0, 0, "N"]]),
        (smarpod.SetAxesOrientation, ["H", "N", 0, 0]), (smarpod.SetAxesOrientation, ["H", 0, 0, "N"]),
        (smarpod.StopAndHold, ["H", "N"]), (smarpod.Move, ["H", Pose(), "N", False]),
        (smarpod.Move, ["H", Pose(), 0, "N"]),
        *[(smarpod.Move, ["H", f"POSE{k}", 0, False]) for k in range(6)],
        *[(fn, ["H", f"POSE{k}"]) for fn in (smarpod.IsPoseReachable, smarpod.SetCoordinateSystem)
          for k in range(6)],
    ]


def _filled(args: list, h: int, huge: object) -> list:
    """``args`` of :func:`_numeric_arguments` with the handle and the number put in."""
    out: list = []
    for a in args:
        if a == "H":
            out.append(h)
        elif a == "N":
            out.append(huge)
        elif isinstance(a, str) and a.startswith("POSE"):
            values: list = [0.0] * 6
            values[int(a[4:])] = huge
            out.append(Pose(*values))
        elif isinstance(a, list):
            out.append([huge if v == "N" else v for v in a])
        else:
            out.append(a)
    return out


@pytest.mark.parametrize("huge", [10**400, -(10**400), 10**309, __import__("fractions").Fraction(10**400, 3)],
                         ids=["1e400", "-1e400", "1e309", "fraction"])
def test_a_number_beyond_the_doubles_is_an_invalid_parameter_for_every_numeric_argument(huge):
    """No OverflowError (nor any other Python exception) escapes: every numeric argument of every
    function, given a number no double holds, answers ``INVALID_PARAMETER``, and nothing changes."""
    h = smarpod.Open(1, "sim:")
    smarpod.FindReferenceMarks(h)
    before = len(virtual.device(h).events)
    for fn, args in _numeric_arguments():
        with pytest.raises(Error) as ei:
            fn(*_filled(args, h, huge))
        assert _code(ei) == ErrorCode.INVALID_PARAMETER, (fn.__name__, args, str(ei.value))
        assert len(str(ei.value)) < 1000  # the number is shortened in the message
    assert virtual.device(h).events[before:] == ()  # refused before reaching the device
    assert smarpod.GetPose(h) == Pose(0, 0, 0, 0, 0, 0)
    assert smarpod.GetSpeed(h) == (0, virtual.device(h).robot.actuator_max_speed)
    with pytest.raises(Error) as ei:  # a huge handle is no open handle
        smarpod.GetPose(huge)
    assert _code(ei) == ErrorCode.INVALID_ID


@pytest.mark.parametrize("locator", ["", "sim:" + "x" * 1020, "sim:é", "sim:\x00", "sim:a\nb", b"sim:", None])
def test_bad_locators_are_refused(locator):
    """A locator is printable ASCII of at most 1023 characters (the C locator buffer; the registry
    may ask for less): anything else is ``INVALID_SYSTEM_LOCATOR`` and opens nothing."""
    before = virtual.handles()
    for fn, args in [(smarpod.Open, (1, locator)), (smarpod.ConfigureController, (1, locator))]:
        with pytest.raises(Error) as ei:
            fn(*args)
        assert _code(ei) == ErrorCode.INVALID_SYSTEM_LOCATOR, (fn.__name__, locator)
    assert virtual.handles() == before
