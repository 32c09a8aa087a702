"""The virtual controller's behaviour from the model: reachability, paths, timing, status, settings.

Clocks run on demand (``time_scale=0``): a blocking call returns at once with the virtual
time at its end, a non-blocking move stays ``MOVING`` until the test advances the clock. The
numbers compared are the model's (``robot.reachable``, ``robot.check_path``, ``robot.igm``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import vendor_pose_values, virtual_devices

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import Cylinder, Scene, Sphere
from smarpod_pin import Pose as ModelPose
from smarpod_pin.virtual.smarpod import Error, ErrorCode, MoveStatus, Pose, Property

DEG = math.pi / 180


@pytest.fixture(autouse=True)
def _clean():
    """Every test starts with no configured locator and leaves none (nor an open handle)."""
    yield from virtual_devices()


def _ready(locator: str = "sim:") -> int:
    h = smarpod.Open(1, locator)
    smarpod.FindReferenceMarks(h)
    return h


def _model(x=0.0, y=0.0, z=0.0, rx=0.0, ry=0.0, rz=0.0, **kw) -> ModelPose:
    """A model pose from the interface's units [m, deg], "smaract" convention."""
    return ModelPose(x, y, z, rx * DEG, ry * DEG, rz * DEG, convention="smaract", **kw)


def _at(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z]))


@pytest.fixture(scope="module")
def pin_scene(robot) -> Scene:
    """A post on the platform and a pin 2 mm off-axis above it: home and x = 4 mm are clear, the
    straight move between them touches at x = 1 mm (fraction 0.25)."""
    top = robot.platform_top
    return (Scene().add_sample("post", Cylinder(0.5e-3, 10e-3), _at(0.0, 0.0, top + 5e-3))
            .add_obstacle("pin", Sphere(0.5e-3), _at(2e-3, 0.0, robot.home_position[2] + top + 8e-3)))


# -- reachability ---------------------------------------------------------------------------------
def test_is_pose_reachable_is_the_models_answer(robot):
    h = _ready()
    rng = np.random.default_rng(3)
    for values in rng.uniform(-1, 1, (40, 6)) * np.array([6e-3, 6e-3, 3e-3, 12, 12, 20]):
        ours = smarpod.IsPoseReachable(h, Pose(*values))
        assert ours == robot.reachable(_model(*values)).ok
    assert not smarpod.IsPoseReachable(h, Pose(5.0, 0, 0, 0, 0, 0))  # beyond the model's range: not reachable


def test_unreachable_moves_are_refused_and_nothing_moves():
    h = _ready()
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, True)
    dev = virtual.device(h)
    n = len(dev.moves)
    for target in (Pose(20e-3, 0, 0, 0, 0, 0), Pose(0, 0, 0, 40, 0, 0), Pose(3.0, 0, 0, 0, 0, 0)):
        with pytest.raises(Error) as ei:
            smarpod.Move(h, target, 0, True)
        assert ei.value.code == ErrorCode.POSE_UNREACHABLE and ei.value.func == "Move"
        assert ei.value.message
    assert "leg" in str(ei.value) or "range" in str(ei.value)
    assert len(dev.moves) == n and dev.events[-1].kind == "refuse"
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([1e-3, 0, 0, 0, 0, 0], abs=1e-15)
    with pytest.raises(Error) as ei:  # the rotule tilt (30 deg) is the model's
        smarpod.Move(h, Pose(0, 0, 0, 31, 0, 0), 0, True)
    assert "tilt" in ei.value.message


def test_a_move_through_a_collision_is_refused_naming_the_first_violation(pin_scene):
    virtual.configure("sim:chamber", scene=pin_scene, time_scale=0)
    h = _ready("sim:chamber")
    assert virtual.device(h).scene is not None and len(virtual.device(h).scene) == 2
    end = Pose(4e-3, 0, 0, 0, 0, 0)
    assert smarpod.IsPoseReachable(h, end)  # both ends are clear ...
    assert not smarpod.IsPoseReachable(h, Pose(2e-3, 0, 0, 0, 0, 0))
    with pytest.raises(Error) as ei:  # ... the straight path between them is not
        smarpod.Move(h, end, 0, True)
    err = ei.value
    assert err.code == ErrorCode.POSE_UNREACHABLE
    assert "post collides with pin" in err.message and "fraction 0.25" in err.message
    assert "x=1 mm" in err.message  # the first violation's pose, in the user's coordinates
    assert smarpod.GetMoveStatus(h) != MoveStatus.MOVING
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(np.zeros(6), abs=1e-15)
    # around it: aside, along, back
    for p in (Pose(0, 2e-3, 0, 0, 0, 0), Pose(4e-3, 2e-3, 0, 0, 0, 0), end):
        smarpod.Move(h, p, 0, True)
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([4e-3, 0, 0, 0, 0, 0], abs=1e-15)
    # with the virtual path check off, only the end pose is judged
    for p in (Pose(4e-3, 2e-3, 0, 0, 0, 0), Pose(0, 2e-3, 0, 0, 0, 0), Pose()):
        smarpod.Move(h, p, 0, True)
    smarpod.Set_ui(h, Property.SIM_CHECK_PATH, smarpod.FALSE)
    smarpod.Move(h, end, 0, True)
    assert smarpod.GetPose(h).positionX == pytest.approx(4e-3, abs=1e-15)


def test_min_clearance_property(pin_scene):
    virtual.configure("sim:chamber", scene=pin_scene, time_scale=0)
    h = _ready("sim:chamber")
    near = Pose(3.2e-3, 0, 0, 0, 0, 0)  # 0.2 mm from the pin
    assert smarpod.IsPoseReachable(h, near)
    smarpod.Set_d(h, Property.SIM_MIN_CLEARANCE, 0.5e-3)
    assert not smarpod.IsPoseReachable(h, near)
    with pytest.raises(Error) as ei:
        smarpod.Move(h, near, 0, True)
    assert ei.value.code == ErrorCode.POSE_UNREACHABLE and "clearance" in ei.value.message


def test_move_refuses_exactly_the_paths_the_model_refuses(pin_scene):
    """Random moves in the pin's scene: ``Move`` refuses a move iff ``robot.check_path`` does, and
    names its first violation."""
    virtual.configure("sim:chamber", scene=pin_scene, time_scale=0)
    h = _ready("sim:chamber")
    robot = virtual.device(h).robot
    rng = np.random.default_rng(11)
    refused = accepted = 0
    while refused + accepted < 16:
        a, b = rng.uniform(-4e-3, 4e-3, (2, 2))
        start, end = Pose(a[0], a[1], 0, 0, 0, 0), Pose(b[0], b[1], 0, 0, 0, 0)
        if not (smarpod.IsPoseReachable(h, start) and smarpod.IsPoseReachable(h, end)):
            continue
        smarpod.Set_ui(h, Property.SIM_CHECK_PATH, 0)
        smarpod.Move(h, start, 0, True)
        smarpod.Set_ui(h, Property.SIM_CHECK_PATH, 1)
        check = robot.check_path(_model(a[0], a[1]), _model(b[0], b[1]))
        if check.ok:
            smarpod.Move(h, end, 0, True)
            accepted += 1
        else:
            with pytest.raises(Error) as ei:
                smarpod.Move(h, end, 0, True)
            assert ei.value.code == ErrorCode.POSE_UNREACHABLE
            assert f"fraction {check.first_violation.fraction:.6g}" in ei.value.message
            refused += 1
    assert refused and accepted


# -- timing ------------------------------------------------------------------------------------
def test_a_move_takes_the_time_of_its_slowest_actuator(robot):
    h = _ready()
    clock = virtual.clock(h)
    vmax = robot.actuator_max_speed
    target = Pose(1e-3, -0.5e-3, 0.3e-3, 0, 0, 0)  # a translation: actuators linear in the fraction
    dq = np.abs(robot.igm(_model(1e-3, -0.5e-3, 0.3e-3))[:, :2]).max()
    t0 = clock.now()
    smarpod.Move(h, target, 0, True)  # speed control off: the actuators' maximum speed
    assert clock.now() - t0 == pytest.approx(dq / vmax, rel=1e-12)
    smarpod.SetSpeed(h, smarpod.TRUE, 1e-3)
    t0 = clock.now()
    smarpod.Move(h, Pose(), 0, True)
    assert clock.now() - t0 == pytest.approx(dq / 1e-3, rel=1e-12)
    smarpod.SetSpeed(h, smarpod.TRUE, 1.0)  # above the actuators' speed: clipped to it
    t0 = clock.now()
    smarpod.Move(h, target, 0, True)
    assert clock.now() - t0 == pytest.approx(dq / vmax, rel=1e-12)
    # a rotation: the actuators' rates vary along the path; the peak one sets the pace
    smarpod.SetSpeed(h, smarpod.TRUE, 2e-3)
    smarpod.Move(h, Pose(), 0, True)
    t0 = clock.now()
    smarpod.Move(h, Pose(0, 0, 0, 4, -3, 10), 0, True)
    m = virtual.device(h).moves[-1]
    travel = np.abs(m.q_end - m.q_start)[:, :2].max()
    assert clock.now() - t0 == pytest.approx(m.duration) and m.duration >= travel / 2e-3
    assert m.duration == pytest.approx(travel / 2e-3, rel=0.05)
    # a move to where the platform is takes no time
    t0 = clock.now()
    smarpod.Move(h, Pose(0, 0, 0, 4, -3, 10), 0, True)
    assert clock.now() == t0


def test_acceleration_gives_a_trapezoidal_profile(robot):
    h = _ready()
    clock = virtual.clock(h)
    v, a = 2e-3, 0.01
    smarpod.SetSpeed(h, 1, v)
    smarpod.SetAcceleration(h, 1, a)
    L = np.abs(robot.igm(_model(2e-3))[:, :2]).max()  # longer than v^2 / a = 0.4 mm: cruises
    t0 = clock.now()
    smarpod.Move(h, Pose(2e-3, 0, 0, 0, 0, 0), 0, False)
    T = L / v + v / a
    assert virtual.device(h).moves[-1].duration == pytest.approx(T)
    clock.advance(v / a)  # end of the acceleration: half a v^2 / a behind constant speed
    assert smarpod.GetPose(h).positionX == pytest.approx(2e-3 * (0.5 * v * v / a) / L, rel=1e-9)
    clock.advance_to(t0 + T / 2)
    assert smarpod.GetPose(h).positionX == pytest.approx(1e-3, rel=1e-9)  # symmetric
    clock.advance_to(t0 + T * (1 + 1e-12))
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    t0 = clock.now()
    smarpod.Move(h, Pose(1.9e-3, 0, 0, 0, 0, 0), 0, True)  # short: never reaches v
    L = np.abs(robot.igm(_model(1.9e-3))[:, :2] - robot.igm(_model(2e-3))[:, :2]).max()
    assert clock.now() - t0 == pytest.approx(2 * math.sqrt(L / a), rel=1e-9)


# -- status, non-blocking moves, stop, override, hold ------------------------------------------
def test_a_non_blocking_move_polled_to_completion_then_held():
    h = _ready()
    clock = virtual.clock(h)
    smarpod.SetSpeed(h, 1, 1e-3)
    target = Pose(1e-3, 0, 0, 0, 0, 0)  # leg C tangential travels 1 mm: 1 s
    t0 = clock.now()
    smarpod.Move(h, target, 500, False)
    assert clock.now() == t0  # returned at once
    seen = []
    while smarpod.GetMoveStatus(h) == MoveStatus.MOVING:
        x = smarpod.GetPose(h).positionX
        assert x == pytest.approx(1e-3 * (clock.now() - t0), rel=1e-9, abs=1e-15)  # interpolated
        seen.append(x)
        clock.advance(0.1)
    assert len(seen) in (10, 11) and seen == sorted(seen)  # 0.1 s steps: ten, or eleven by rounding
    move = virtual.device(h).moves[-1]
    assert move.outcome == "arrived" and move.t_end - t0 == pytest.approx(1.0)
    clock.advance_to(move.t_end + 0.45)
    assert smarpod.GetMoveStatus(h) == MoveStatus.HOLDING
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([1e-3, 0, 0, 0, 0, 0], abs=1e-15)
    clock.advance_to(move.t_end + 0.55)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    kinds = [e.kind for e in virtual.device(h).events]
    assert kinds[-3:] == ["move", "arrive", "hold_end"]
    # an infinite hold lasts until the next command
    smarpod.Move(h, Pose(), smarpod.HOLDTIME_INFINITE, True)
    clock.advance(1e6)
    assert smarpod.GetMoveStatus(h) == MoveStatus.HOLDING
    smarpod.Stop(h)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED


def test_stop_mid_move_stops_where_the_platform_is(robot):
    h = _ready()
    clock = virtual.clock(h)
    smarpod.SetSpeed(h, 1, 1e-3)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, False)
    clock.advance(0.4)
    smarpod.Stop(h)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    assert smarpod.GetPose(h).positionX == pytest.approx(0.4e-3, rel=1e-9)
    clock.advance(10.0)
    assert smarpod.GetPose(h).positionX == pytest.approx(0.4e-3, rel=1e-9)  # it stays
    dev = virtual.device(h)
    m = dev.moves[-1]
    assert m.outcome == "stopped" and m.fraction == pytest.approx(0.4) and m.t_end == pytest.approx(5.4)
    assert m.q_end == pytest.approx(robot.igm(_model(0.4e-3)), abs=1e-15)
    assert dev.q == pytest.approx(robot.igm(_model(0.4e-3)), abs=1e-15)
    assert m.travel[2, 1] == pytest.approx(0.4e-3, rel=1e-9)  # leg C tangential
    # StopAndHold holds, Standby stands by
    smarpod.Move(h, Pose(), 0, False)
    clock.advance(0.1)
    smarpod.StopAndHold(h, 200)
    assert smarpod.GetMoveStatus(h) == MoveStatus.HOLDING
    clock.advance(0.25)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    smarpod.Move(h, Pose(), 0, False)
    smarpod.Standby(h)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STANDBY
    smarpod.Move(h, Pose(), 0, True)  # a move wakes it
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED


def test_a_second_move_overrides_the_first():
    h = _ready()
    clock = virtual.clock(h)
    smarpod.SetSpeed(h, 1, 1e-3)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, False)
    clock.advance(0.5)
    smarpod.Move(h, Pose(0.5e-3, 1e-3, 0, 0, 0, 0), 0, False)  # overrides from x = 0.5 mm
    dev = virtual.device(h)
    first, second = dev.moves[-2:]
    assert first.outcome == "overridden" and first.fraction == pytest.approx(0.5)
    assert second.start.as_array() == pytest.approx([0.5e-3, 0, 0, 0, 0, 0], abs=1e-15)
    assert smarpod.GetMoveStatus(h) == MoveStatus.MOVING
    assert "override" in [e.kind for e in dev.events]
    clock.advance(second.duration)
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([0.5e-3, 1e-3, 0, 0, 0, 0], abs=1e-15)
    # a refused Move leaves the move under way going
    smarpod.Move(h, Pose(), 0, False)
    clock.advance(0.2)
    with pytest.raises(Error):
        smarpod.Move(h, Pose(50e-3, 0, 0, 0, 0, 0), 0, False)
    assert smarpod.GetMoveStatus(h) == MoveStatus.MOVING and dev.moves[-1].outcome == "moving"


def test_settings_that_change_a_pose_are_refused_while_moving():
    h = _ready()
    smarpod.SetSpeed(h, 1, 1e-3)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, False)
    for fn, args in ((smarpod.SetPivot, ([0, 0, 1e-3],)), (smarpod.Set_ui, (Property.PIVOT_MODE, 1)),
                     (smarpod.SetCoordinateSystem, (Pose(1e-3),)), (smarpod.SetAxesOrientation, (0, 0, 1)),
                     (smarpod.SetCurrentPoseAsZero, ()), (smarpod.ConfigureSystem, ()),
                     (smarpod.FindReferenceMarks, ()), (smarpod.Calibrate, ()),
                     (smarpod.SetSensorMode, (smarpod.SensorPowerMode.DISABLED,))):
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert ei.value.code == ErrorCode.NOT_STOPPED, fn.__name__
    smarpod.SetSpeed(h, 1, 2e-3)  # a speed may change (for the next move)
    smarpod.Set_ui(h, Property.PIVOT_MODE, smarpod.PivotMode.RELATIVE)  # unchanged: allowed


# -- pivot, coordinate system, axes orientation ------------------------------------------------
def test_pivot_and_pivot_mode_follow_the_model(robot):
    h = _ready()
    E0 = robot.home_position
    smarpod.SetPivot(h, [0.0, 0.0, 10e-3])  # 10 mm above the platform centre at home
    smarpod.Set_ui(h, Property.PIVOT_MODE, smarpod.PivotMode.FIXED)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 5, 0), 0, True)
    dev = virtual.device(h)
    expected = _model(1e-3, ry=5, pivot=tuple(E0 + [0, 0, 10e-3]), pivot_mode="fixed")
    assert dev.q == pytest.approx(robot.igm(expected), abs=1e-15)
    R, p = dev.pose.rigid_motion(E0)
    c = E0 + [0, 0, 10e-3]
    assert R @ c + p == pytest.approx(c + R @ [1e-3, 0, 0], abs=1e-15)  # fixed pivot: v -> R (v - c + t) + c
    # changing the pivot or its mode moves nothing; the pose reads differently
    q = dev.q
    smarpod.Set_ui(h, Property.PIVOT_MODE, smarpod.PivotMode.RELATIVE)
    smarpod.SetPivot(h, [0, 0, 0])
    assert dev.q == pytest.approx(q, abs=1e-15)
    back = robot.pose_from_se3(robot.pose_to_se3(expected), "smaract")
    got = vendor_pose_values(smarpod.GetPose(h))
    assert got[:3] == pytest.approx(back.translation, abs=1e-15)
    assert got[3:] == pytest.approx(np.degrees(back.angles), abs=1e-12)


def test_coordinate_system_is_a_zero_offset(robot):
    h = _ready()
    dev = virtual.device(h)
    smarpod.SetCoordinateSystem(h, Pose(1e-3, 0, -0.5e-3, 0, 0, 2))
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([-1e-3, 0, 0.5e-3, 0, 0, -2], abs=1e-12)
    smarpod.Move(h, Pose(0, 0, 0, 0, 0, 0), 0, True)  # the coordinate system's zero
    assert dev.pose.as_array() == pytest.approx([1e-3, 0, -0.5e-3, 0, 0, 2 * DEG], abs=1e-15)
    smarpod.Move(h, Pose(0.5e-3, 0, 0, 1, 0, 0), 0, True)
    assert dev.pose.as_array() == pytest.approx([1.5e-3, 0, -0.5e-3, DEG, 0, 2 * DEG], abs=1e-15)
    assert smarpod.IsPoseReachable(h, Pose(4.5e-3, 0, 0, 0, 0, 0)) == robot.reachable(
        _model(5.5e-3, 0, -0.5e-3, 0, 0, 2)).ok
    # the current pose as zero
    smarpod.SetCoordinateSystem(h, Pose())
    smarpod.SetCurrentPoseAsZero(h)
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(np.zeros(6), abs=1e-15)
    frame = vendor_pose_values(smarpod.GetCoordinateSystem(h))
    assert frame == pytest.approx([1.5e-3, 0, -0.5e-3, 1, 0, 2], abs=1e-12)
    smarpod.Move(h, Pose(0, 0, 0.5e-3, 0, 0, 0), 0, True)
    assert dev.pose.as_array() == pytest.approx([1.5e-3, 0, 0, DEG, 0, 2 * DEG], abs=1e-15)


def test_axes_orientation_turns_the_users_axes(robot):
    h = _ready()
    dev = virtual.device(h)
    smarpod.SetAxesOrientation(h, 0, 0, 90)
    smarpod.Move(h, Pose(1e-3, 0, 0, 0, 0, 0), 0, True)  # the user's x is the base's y
    assert dev.pose.as_array() == pytest.approx([0, 1e-3, 0, 0, 0, 0], abs=1e-15)
    smarpod.Move(h, Pose(0, 0, 0, 3, 0, 0), 0, True)  # a turn about the user's x is one about the base's y
    assert dev.pose.as_array() == pytest.approx([0, 0, 0, 0, 3 * DEG, 0], abs=1e-15)
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx([0, 0, 0, 3, 0, 0], abs=1e-12)
    smarpod.SetPivot(h, [5e-3, 0, 0])  # the pivot in the user's axes: the base's y
    assert dev.pose.pivot == pytest.approx(tuple(robot.home_position + [0, 5e-3, 0]), abs=1e-15)
    # a general one: the same rigid motion seen in turned axes
    smarpod.SetPivot(h, [0, 0, 0])
    smarpod.Move(h, Pose(), 0, True)
    smarpod.SetAxesOrientation(h, 10, -20, 30)
    target = Pose(1e-3, -0.5e-3, 0.2e-3, 2, -1, 4)
    smarpod.Move(h, target, 0, True)
    A = ModelPose(0, 0, 0, 10 * DEG, -20 * DEG, 30 * DEG, convention="smaract").rotation
    user = _model(1e-3, -0.5e-3, 0.2e-3, 2, -1, 4)
    assert dev.pose.rotation == pytest.approx(A @ user.rotation @ A.T, abs=1e-14)
    assert dev.pose.translation == pytest.approx(A @ user.translation, abs=1e-15)
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(vendor_pose_values(target), abs=1e-12)
    smarpod.Move(h, Pose(), 0, True)
    smarpod.SetAxesOrientation(h, 0, 0, 0)
    smarpod.SetCoordinateSystem(h, Pose(1e-3))  # allowed again with a zero orientation


# -- two handles, history, preview ----------------------------------------------------------------
def test_two_handles_are_independent(pin_scene):
    virtual.configure("sim:chamber", scene=pin_scene, time_scale=0)
    a, b = _ready(), smarpod.Open(1, "sim:chamber")
    assert not smarpod.IsReferenced(b)
    smarpod.FindReferenceMarks(b)
    smarpod.SetSpeed(a, 1, 1e-3)
    smarpod.SetPivot(b, [0, 0, 5e-3])
    smarpod.Move(a, Pose(2e-3, 0, 0, 0, 0, 0), 0, False)
    assert smarpod.GetMoveStatus(a) == MoveStatus.MOVING and smarpod.GetMoveStatus(b) == MoveStatus.STOPPED
    assert smarpod.IsPoseReachable(a, Pose(2e-3, 0, 0, 0, 0, 0))  # no scene on "sim:"
    assert not smarpod.IsPoseReachable(b, Pose(2e-3, 0, 0, 0, 0, 0))  # the pin on "sim:chamber"
    virtual.clock(a).advance(10.0)
    assert virtual.clock(b).now() == virtual.REFERENCING_TIME  # its own clock
    assert vendor_pose_values(smarpod.GetPose(b)) == pytest.approx(np.zeros(6), abs=1e-15)
    assert smarpod.GetPose(a).positionX == pytest.approx(2e-3, abs=1e-15)
    assert smarpod.GetPivot(a) == [0, 0, 0] and smarpod.GetSpeed(b)[0] == 0
    smarpod.Close(a)
    assert smarpod.GetMoveStatus(b) == MoveStatus.STOPPED  # closing one leaves the other open
    smarpod.Close(b)


def test_history_and_preview(tmp_path, robot):
    h = _ready()
    smarpod.SetSpeed(h, 1, 2e-3)
    targets = [Pose(1e-3, 0, 0, 0, 0, 0), Pose(0, 1e-3, -0.5e-3, 0, 0, 3), Pose()]
    for p in targets:
        smarpod.Move(h, p, 100, True)
    dev = virtual.device(h)
    hist = dev.history
    assert len(hist.moves) == 3 and all(m.outcome == "arrived" for m in hist.moves)
    assert hist.times.shape == (len(hist.poses),) and np.all(np.diff(hist.times) >= 0)
    assert hist.q.shape == (len(hist.times), 3, 3)
    for pose, q in zip(hist.poses, hist.q):
        assert q == pytest.approx(robot.igm(ModelPose.from_array(pose, convention="smaract")), abs=1e-15)
    assert hist.poses[-1] == pytest.approx(np.zeros(6), abs=1e-15)
    assert [e.kind for e in hist.events][:2] == ["open", "reference"]
    times, poses = dev.trajectory(fps=50)
    assert len(times) == len(poses) and np.all(np.diff(times) >= 0)
    out = dev.preview(tmp_path / "moves.html", fps=20)
    assert out == tmp_path / "moves.html" and out.stat().st_size > 10_000
    smarpod.Close(h)
    assert dev.closed and len(dev.history.moves) == 3  # still readable after Close
