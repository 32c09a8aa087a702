"""Thread safety: a script thread drives the virtual controller while a GUI thread polls it.

The clocks run faster than real time (``time_scale`` 0.02 to 0.05: a virtual second lasts 20 to
50 ms), so the moves take real time and the threads do meet mid-move.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from conftest import vendor_pose_values, virtual_devices

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import SmarPod
from smarpod_pin.virtual.smarpod import Error, ErrorCode, MoveStatus, Pose

#: A direction in pose space [m, m, m, deg, deg, deg]: every move below runs along the ray k * V.
V = np.array([1e-3, 2e-3, -0.5e-3, 1.0, -1.0, 2.0])
SCALE = np.array([1e-3, 1e-3, 1e-3, 1.0, 1.0, 1.0])


@pytest.fixture(autouse=True)
def _clean():
    """Every test starts with no configured locator and leaves none (nor an open handle)."""
    yield from virtual_devices(0.05)


def _ready(time_scale: float = 0.05) -> int:
    h = smarpod.Open(1, "sim:")
    virtual.clock(h).time_scale = 0.0
    smarpod.FindReferenceMarks(h)  # no real wait for the referencing
    virtual.clock(h).time_scale = time_scale
    return h


def _on_ray(values: np.ndarray) -> float:
    """``k`` with ``values == k * V`` [m, deg]; fails for a pose off the ray (a torn read)."""
    u, v = values / SCALE, V / SCALE
    k = float(u @ v / (v @ v))
    assert np.abs(u - k * v).max() <= 1e-9, f"pose {values} is not on the ray: a torn read"
    return k


def _run(target, *args) -> tuple[threading.Thread, list[BaseException]]:
    errors: list[BaseException] = []

    def body() -> None:
        try:
            target(*args)
        except BaseException as exc:  # handed to the test thread
            errors.append(exc)

    t = threading.Thread(target=body, daemon=True)
    t.start()
    return t, errors


def test_a_gui_thread_polls_while_a_script_thread_moves():
    h = _ready(0.02)
    smarpod.SetSpeed(h, smarpod.TRUE, 3e-3)
    ks = [1.0, -0.8, 0.5, -1.0, 0.0]
    for k in ks:
        assert smarpod.IsPoseReachable(h, Pose(*(k * V)))
    dev = virtual.device(h)
    done = threading.Event()

    def script() -> None:
        for i, k in enumerate(ks):
            if i % 2 == 0:
                smarpod.Move(h, Pose(*(k * V)), 0, True)
            else:  # non-blocking, polled to completion as scripts do
                smarpod.Move(h, Pose(*(k * V)), 50, False)
                while smarpod.GetMoveStatus(h) == MoveStatus.MOVING:
                    time.sleep(0.001)
        done.set()

    seen: dict[str, int] = {"moving": 0, "polls": 0}

    def gui() -> None:
        while not done.is_set():
            _on_ray(vendor_pose_values(smarpod.GetPose(h)))
            status = smarpod.GetMoveStatus(h)
            assert status in (MoveStatus.MOVING, MoveStatus.HOLDING, MoveStatus.STOPPED)
            snap = dev.snapshot()  # status, pose and joint values of one instant
            k = _on_ray(np.array(snap.user_pose))
            if snap.status == MoveStatus.MOVING:
                seen["moving"] += 1
            else:  # standing still: at a target (or home)
                assert min(abs(k - t) for t in [0.0, *ks]) < 1e-9
            assert snap.q == pytest.approx(dev.robot.igm(snap.pose), abs=1e-15)
            seen["polls"] += 1

    gui_thread, gui_errors = _run(gui)
    script_thread, script_errors = _run(script)
    script_thread.join(30)
    done.set()
    gui_thread.join(30)
    assert not script_errors and not gui_errors, (script_errors, gui_errors)
    assert seen["moving"] > 0 and seen["polls"] > seen["moving"]
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(np.zeros(6), abs=1e-15)
    assert [m.outcome for m in dev.moves] == ["arrived"] * len(ks)


def _wait_moving(h: int) -> None:
    deadline = time.monotonic() + 10
    while smarpod.GetMoveStatus(h) != MoveStatus.MOVING:
        assert time.monotonic() < deadline
        time.sleep(0.001)


def test_stop_from_another_thread_ends_a_blocking_move():
    h = _ready(0.05)
    smarpod.SetSpeed(h, 1, 1e-3)
    thread, errors = _run(smarpod.Move, h, Pose(*V), 0, True)  # about 2.5 virtual s
    _wait_moving(h)
    time.sleep(0.02)
    smarpod.Stop(h)
    thread.join(10)
    assert len(errors) == 1 and isinstance(errors[0], Error)
    assert errors[0].code == ErrorCode.STOPPED and errors[0].func == "Move"
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    k = _on_ray(vendor_pose_values(smarpod.GetPose(h)))
    assert 0.0 < k < 1.0
    m = virtual.device(h).moves[-1]
    assert m.outcome == "stopped" and m.fraction == pytest.approx(k, rel=1e-9)


def test_a_move_from_another_thread_overrides_a_blocking_one():
    h = _ready(0.05)
    smarpod.SetSpeed(h, 1, 1e-3)
    thread, errors = _run(smarpod.Move, h, Pose(*V), 0, True)
    _wait_moving(h)
    smarpod.Move(h, Pose(*(-0.5 * V)), 0, False)
    thread.join(10)
    assert len(errors) == 1 and errors[0].code == ErrorCode.COMMAND_OVERRIDDEN
    assert smarpod.GetMoveStatus(h) == MoveStatus.MOVING  # the second move goes on
    virtual.clock(h).time_scale = 0.0
    virtual.clock(h).advance(100.0)
    assert _on_ray(vendor_pose_values(smarpod.GetPose(h))) == pytest.approx(-0.5)
    assert [m.outcome for m in virtual.device(h).moves] == ["overridden", "arrived"]


def test_close_from_another_thread_ends_a_blocking_move():
    h = _ready(0.05)
    smarpod.SetSpeed(h, 1, 1e-3)
    dev = virtual.device(h)
    thread, errors = _run(smarpod.Move, h, Pose(*V), 0, True)
    _wait_moving(h)
    smarpod.Close(h)
    thread.join(10)
    assert len(errors) == 1 and errors[0].code == ErrorCode.STOPPED
    assert dev.closed and dev.moves[-1].outcome == "stopped"
    with pytest.raises(Error) as ei:
        smarpod.GetPose(h)
    assert ei.value.code == ErrorCode.INVALID_ID


def test_referencing_blocks_and_other_threads_see_it():
    h = smarpod.Open(1, "sim:")
    virtual.clock(h).time_scale = 0.01  # 5 virtual s: 50 ms
    thread, errors = _run(smarpod.FindReferenceMarks, h)
    deadline = time.monotonic() + 10
    while smarpod.GetMoveStatus(h) != MoveStatus.REFERENCING:
        assert time.monotonic() < deadline
    with pytest.raises(Error) as ei:
        smarpod.Move(h, Pose(), 0, False)
    assert ei.value.code == ErrorCode.BUSY
    with pytest.raises(Error) as ei:
        smarpod.SetPivot(h, [0, 0, 1e-3])
    assert ei.value.code == ErrorCode.BUSY
    thread.join(10)
    assert not errors and smarpod.IsReferenced(h)
    assert smarpod.GetMoveStatus(h) == MoveStatus.STOPPED


def test_handles_driven_from_their_own_threads():
    handles = [_ready(0.02) for _ in range(4)]
    targets = [k * V for k in (0.3, -0.6, 0.9, -1.0)]

    def drive(h: int, target: np.ndarray) -> None:
        for k in (1.0, 0.5, 1.0):
            smarpod.Move(h, Pose(*(k * target)), 0, True)

    threads = [_run(drive, h, t) for h, t in zip(handles, targets)]
    for t, errors in threads:
        t.join(30)
        assert not errors
    for h, target in zip(handles, targets):
        assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(target, abs=1e-12)
        assert len(virtual.device(h).moves) == 3


def _gated_device(monkeypatch):
    """A referenced device of a robot whose path check then waits for a gate: a ``Move`` stays in
    its judgement until the test opens it (bounded: 10 s). Its clock runs on demand."""
    robot = SmarPod.nominal()
    virtual.configure("sim:gated", robot=robot, time_scale=0.0)
    h = smarpod.Open(1, "sim:gated")  # warmed up before the gate is put in
    smarpod.FindReferenceMarks(h)
    entered, gate = threading.Event(), threading.Event()
    check_path = robot.check_path

    def gated(*args, **kwargs):
        entered.set()
        assert gate.wait(10), "the gate was never opened"
        return check_path(*args, **kwargs)

    monkeypatch.setattr(robot, "check_path", gated)
    return h, entered, gate


def test_polls_never_wait_behind_a_path_check(monkeypatch):
    """While one thread's ``Move`` is being judged (its path check), another thread's
    ``GetMoveStatus``, ``GetPose``, ``IsPoseReachable`` and settings readings answer: the path
    check here waits until they have (were it judged holding the device's lock, they would block
    and the gate would time out)."""
    h, entered, gate = _gated_device(monkeypatch)
    thread, errors = _run(smarpod.Move, h, Pose(*(0.5 * V)), 0, True)
    assert entered.wait(10)
    answers = {}

    def poll() -> None:
        answers["status"] = smarpod.GetMoveStatus(h)
        answers["pose"] = smarpod.GetPose(h)
        answers["reachable"] = smarpod.IsPoseReachable(h, Pose(*(0.2 * V)))
        answers["speed"] = smarpod.GetSpeed(h)

    poller, poll_errors = _run(poll)
    poller.join(10)
    assert not poller.is_alive() and not poll_errors
    gate.set()
    thread.join(10)
    assert not errors
    assert answers["status"] == MoveStatus.STOPPED and answers["pose"] == Pose(0, 0, 0, 0, 0, 0)
    assert answers["reachable"] is True
    assert vendor_pose_values(smarpod.GetPose(h)) == pytest.approx(0.5 * V, abs=1e-12)


def test_a_stop_while_a_move_is_judged_comes_first(monkeypatch):
    """A ``Stop`` (or any command) that lands while a ``Move`` is judged is applied first; the
    ``Move`` then judges again from the device as it is, and starts."""
    h, entered, gate = _gated_device(monkeypatch)
    thread, errors = _run(smarpod.Move, h, Pose(*(0.5 * V)), 0, False)
    assert entered.wait(10)
    smarpod.SetSpeed(h, 1, 1e-3)  # lands while the move is judged
    gate.set()
    thread.join(10)
    assert not errors
    dev = virtual.device(h)
    kinds = [e.kind for e in dev.events]
    assert kinds[-2:] == ["setting", "move"]  # the setting first, then the move, judged again
    assert dev.moves[-1].profile.speed == 1e-3  # with the new speed


def test_stop_during_referencing_leaves_the_device_unreferenced():
    """Referencing again drops the old reference when it starts: a ``Stop`` meanwhile leaves the
    device unreferenced (``GetPose`` and ``Move`` answer ``NOT_REFERENCED``) until a referencing
    runs to its end. The platform stays where it was (the referencing motion is not modelled)."""
    h = _ready(0.05)
    smarpod.Move(h, Pose(*(0.3 * V)), 0, True)
    virtual.clock(h).time_scale = 0.01  # 5 virtual s: 50 ms
    thread, errors = _run(smarpod.FindReferenceMarks, h)
    deadline = time.monotonic() + 10
    while smarpod.GetMoveStatus(h) != MoveStatus.REFERENCING:
        assert time.monotonic() < deadline
    assert not smarpod.IsReferenced(h)
    smarpod.Stop(h)
    thread.join(10)
    assert len(errors) == 1 and errors[0].code == ErrorCode.STOPPED
    assert not smarpod.IsReferenced(h) and smarpod.GetMoveStatus(h) == MoveStatus.STOPPED
    for fn, args in [(smarpod.GetPose, ()), (smarpod.Move, (Pose(), 0, False))]:
        with pytest.raises(Error) as ei:
            fn(h, *args)
        assert ei.value.code == ErrorCode.NOT_REFERENCED
    assert virtual.device(h).pose.as_array()[:3] == pytest.approx(
        virtual.device(h).moves[-1].target.as_array()[:3], abs=1e-15)
    virtual.clock(h).time_scale = 0.0
    smarpod.FindReferenceMarks(h)
    assert smarpod.IsReferenced(h) and smarpod.GetPose(h) == Pose(0, 0, 0, 0, 0, 0)
