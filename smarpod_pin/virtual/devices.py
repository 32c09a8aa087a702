"""A virtual SmarPod: its settings, its motion on a virtual clock and its recorded history.

A :class:`VirtualDevice` is what a handle of :mod:`smarpod_pin.virtual.smarpod` opens; the
semantics it implements (poses, coordinate system, axes orientation, timing, override, hold,
threads) are set out in :mod:`smarpod_pin.virtual`.
"""

from __future__ import annotations

import contextlib
import math
import threading
import weakref
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import rotations
from ..exceptions import OutOfRangeError, SmarPodError
from ..pose import MAX_ANGLE, MAX_TRANSLATION, Pose
from ..robot import SmarPod
from ..scene import Scene
from .clocks import VirtualClock
from .codes import (
    DEFAULT,
    HOLDTIME_INFINITE,
    Direction,
    ErrorCode,
    FrefMethod,
    MoveStatus,
    PivotMode,
    Property,
    Refusal,
    SensorPowerMode,
)

#: Virtual duration [s] of ``FindReferenceMarks`` (the virtual controller's choice).
REFERENCING_TIME: float = 5.0
#: Virtual duration [s] of ``Calibrate`` (the virtual controller's choice).
CALIBRATION_TIME: float = 3.0
#: Intervals of the path at which a move's actuator rates and travels are sampled.
TIMING_INTERVALS: int = 64
#: Times a ``Move`` is judged without the device's lock before it is judged holding it (each
#: try starts again when something happened on the device meanwhile).
MOVE_ATTEMPTS: int = 4
#: Largest frequency [Hz] accepted by ``SetMaxFrequency`` and ``FREF_AND_CAL_FREQUENCY``
#: (the virtual controller's range: 1 Hz to this).
MAX_FREQUENCY: int = 18500

_DEG = math.pi / 180.0
_warm_lock = threading.Lock()
_warmed: dict[int, weakref.ref[SmarPod]] = {}  # robots warmed up (VirtualDevice.warm_up), by id
_MODES = {PivotMode.RELATIVE: "relative", PivotMode.FIXED: "fixed"}
_DIRECTIONS = {DEFAULT, Direction.POSITIVE, Direction.NEGATIVE, Direction.POSITIVE | Direction.REVERSE,
               Direction.NEGATIVE | Direction.REVERSE, Direction.REVERSE}
_INT_DEFAULTS: dict[Property, int] = {
    Property.FREF_METHOD: DEFAULT,
    Property.FREF_ZDIRECTION: DEFAULT,
    Property.FREF_XDIRECTION: DEFAULT,
    Property.FREF_YDIRECTION: DEFAULT,
    Property.PIVOT_MODE: PivotMode.RELATIVE,
    Property.FREF_AND_CAL_FREQUENCY: 8000,
    Property.SIM_CHECK_PATH: 1,
}
_DOUBLE_DEFAULTS: dict[Property, float] = {
    Property.POSITIONERS_MIN_SPEED: 0.0,
    Property.SIM_MIN_CLEARANCE: 0.0,
}


# -- records ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Event:
    """Something the device did or refused.

    Attributes:
        time: Virtual time [s].
        kind: ``"open"``, ``"reference"``, ``"calibrate"``, ``"move"``, ``"arrive"``,
            ``"override"``, ``"stop"``, ``"hold_end"``, ``"standby"``, ``"refuse"``,
            ``"setting"`` or ``"close"``.
        detail: In words (a refusal gives the error code and every reason).
    """

    time: float
    kind: str
    detail: str = ""


@dataclass(frozen=True)
class Profile:
    """Time law of a move: the fraction :math:`s(t)` of the path made after ``t`` seconds.

    Attributes:
        length: ``L`` [m], the largest actuator rate :math:`|dq_k/ds|` along the path.
        speed: Actuator speed ``v`` [m/s].
        acceleration: Actuator acceleration ``a`` [m/s^2] (``None``: no acceleration phase).
        duration: Duration [s].
    """

    length: float
    speed: float
    acceleration: float | None
    duration: float

    @classmethod
    def make(cls, length: float, speed: float, acceleration: float | None) -> Profile:
        """The profile of a path of largest actuator rate ``length`` [m] at ``speed`` [m/s]."""
        if length <= 0.0:
            return cls(0.0, speed, acceleration, 0.0)
        if acceleration is None:
            return cls(length, speed, None, length / speed)
        if length >= speed * speed / acceleration:
            return cls(length, speed, acceleration, length / speed + speed / acceleration)
        return cls(length, speed, acceleration, 2.0 * math.sqrt(length / acceleration))

    def fraction(self, t: float) -> float:
        """Fraction of the path [0, 1] made ``t`` [s] after the start."""
        T = self.duration
        if T <= 0.0 or t >= T:
            return 1.0
        if t <= 0.0:
            return 0.0
        if self.acceleration is None:
            return t / T
        a, v, L = self.acceleration, self.speed, self.length
        ta = min(v / a, T / 2.0)
        if t < ta:
            d = 0.5 * a * t * t
        elif t <= T - ta:
            d = 0.5 * a * ta * ta + a * ta * (t - ta)
        else:
            d = L - 0.5 * a * (T - t) ** 2
        return min(max(d / L, 0.0), 1.0)


@dataclass(frozen=True)
class MoveRecord:
    """One move the device made (or is making).

    Attributes:
        index: Its number on the device, from 0.
        t_start: Virtual time [s] of the command.
        profile: Its time law (:class:`Profile`; ``profile.duration`` [s] is the planned duration).
        start, target: Model poses (``"smaract"`` convention, the device's pivot at the time).
        target_user: The target as the user gave it: ``(x, y, z)`` [m], ``(rx, ry, rz)`` [deg].
        hold_time: Hold time [ms] after arrival.
        outcome: ``"moving"``, ``"arrived"``, ``"overridden"`` or ``"stopped"``.
        t_end: Virtual time [s] it ended (``None`` while moving).
        fraction: Fraction of the path made when it ended (1 for an arrival).
        q_start, q_end: Joint values (3, 3) [m] at its start and end (``q_end`` ``None`` while
            moving).
        travel: Distance [m] each joint (3, 3) moved along the part of the path made
            (rows legs A, B, C; radial, tangential, passive), ``None`` while moving.
    """

    index: int
    t_start: float
    profile: Profile
    start: Pose
    target: Pose
    target_user: tuple[float, float, float, float, float, float]
    hold_time: int
    q_start: NDArray = field(repr=False)
    outcome: str = "moving"
    t_end: float | None = None
    fraction: float | None = None
    q_end: NDArray | None = field(default=None, repr=False)
    travel: NDArray | None = field(default=None, repr=False)

    @property
    def duration(self) -> float:
        """Planned duration [s]."""
        return self.profile.duration

    @property
    def t_arrival(self) -> float:
        """Planned arrival time [s]."""
        return self.t_start + self.profile.duration

    def values_at(self, t: float) -> NDArray:
        """Model pose values ``(x, y, z, rx, ry, rz)`` [m, rad] at virtual time ``t`` [s]."""
        s = self.profile.fraction(t - self.t_start)
        if self.fraction is not None:
            s = min(s, self.fraction)
        return _lerp(self.start, self.target, s)

    def pose_at(self, t: float) -> Pose:
        """Model pose at virtual time ``t`` [s] (clamped to the part of the path made)."""
        return _like(self.start, self.values_at(t))


@dataclass(frozen=True)
class History:
    """What a device recorded, in virtual time.

    Samples are taken at every start and end of a move (and at opening and referencing);
    between them a move is the straight line of its :class:`MoveRecord`
    (:meth:`VirtualDevice.trajectory` samples it).

    Attributes:
        times: Virtual times [s] (N,), non-decreasing.
        poses: The platform's poses there (N, 6) [m, rad], in one frame for all: the
            ``"smaract"`` convention about the default pivot (``E``), relative mode, no
            coordinate system (the model's pose of the placement).
        q: Joint values (N, 3, 3) [m] (rows legs A, B, C; radial, tangential, passive).
        events: Every :class:`Event`, in order.
        moves: Every :class:`MoveRecord`, in order.
    """

    times: NDArray
    poses: NDArray
    q: NDArray
    events: tuple[Event, ...]
    moves: tuple[MoveRecord, ...]


@dataclass(frozen=True)
class Snapshot:
    """The device at one instant, read in one go (no torn read).

    Attributes:
        time: Virtual time [s].
        status: The :class:`~smarpod_pin.virtual.smarpod.MoveStatus`.
        pose: The model pose (:class:`smarpod_pin.Pose`, ``"smaract"``, the device's pivot).
        user_pose: The pose as ``GetPose`` gives it: ``(x, y, z)`` [m], ``(rx, ry, rz)`` [deg].
        q: Joint values (3, 3) [m].
    """

    time: float
    status: MoveStatus
    pose: Pose
    user_pose: tuple[float, float, float, float, float, float]
    q: NDArray = field(repr=False)


@dataclass(frozen=True)
class _Plan:
    """A move as read from the device: ``time`` [s] it is dated, ``stamp`` (events so far)..."""

    time: float
    stamp: int
    user: tuple[float, ...]
    start: Pose
    target: Pose
    check_path: bool
    clearance: float
    speed: float
    acceleration: float | None


@dataclass(frozen=True)
class _Verdict:
    """A judged move: its ``profile`` and ``q_start``, or why it is refused."""

    profile: Profile | None = None
    q_start: NDArray | None = None
    reason: str = ""
    violation: Any = None


def _lerp(a: Pose, b: Pose, s: float) -> NDArray:
    """``(1 - s) a + s b`` over the six coordinates [m, rad] (the path check's formula)."""
    if s >= 1.0:
        return b.as_array()
    if s <= 0.0:
        return a.as_array()
    return (1.0 - s) * a.as_array() + s * b.as_array()


def _like(ref: Pose, values: NDArray) -> Pose:
    """A pose of ``values`` [m, rad] with the convention and pivot of ``ref``."""
    return Pose(*values.tolist(), convention=ref.convention, pivot=ref.pivot, pivot_mode=ref.pivot_mode)


def _user_tuple(values: NDArray) -> tuple[float, float, float, float, float, float]:
    """``(x, y, z, rx, ry, rz)`` [m, rad] as the interface's units [m, deg]."""
    v = [float(x) for x in values[:3]] + [float(math.degrees(a)) for a in values[3:]]
    return tuple(v)  # type: ignore[return-value]


# -- the device -------------------------------------------------------------------------------
class VirtualDevice:
    """A virtual SmarPod controller with its positioner (semantics: :mod:`smarpod_pin.virtual`).

    Opened by ``Open`` of :mod:`smarpod_pin.virtual.smarpod`; get it with
    ``smarpod_pin.virtual.device(h)``. It stays readable after ``Close`` (its history, its
    preview).

    Args:
        handle: The interface handle.
        locator: The locator it was opened with.
        model: The model code it was opened with.
        robot: The model that answers (a :class:`smarpod_pin.SmarPod`, with its scene).
        clock: Its virtual clock.

    Attributes:
        handle: The handle.
        locator: The locator.
        model_code: The model code.
        robot: The :class:`smarpod_pin.SmarPod` (limits, collisions with its scene, IGM).
        clock: The :class:`~smarpod_pin.virtual.VirtualClock`.
    """

    def __init__(self, handle: int, locator: str, model: int, robot: SmarPod, clock: VirtualClock) -> None:
        self.handle = handle
        self.locator = locator
        self.model_code = model
        self.robot = robot
        self.clock = clock
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._E0 = robot.home_position
        self._closed = False
        self._referenced = False
        self._calibrated = False
        self._sensor_mode = SensorPowerMode.ENABLED
        self._max_frequency = MAX_FREQUENCY
        self._speed_control = 0
        self._speed = robot.actuator_max_speed
        self._accel_control = 0
        self._accel = 1.0
        self._ints = dict(_INT_DEFAULTS)
        self._doubles = dict(_DOUBLE_DEFAULTS)
        self._pivot_user = (0.0, 0.0, 0.0)
        self._csys_user = (0.0,) * 6  # [m, deg] as given
        self._csys = np.zeros(6)  # [m, rad]
        self._axes_user = (0.0, 0.0, 0.0)  # [deg] as given
        self._A: NDArray | None = None
        self._base_status = MoveStatus.STOPPED
        self._hold_until = math.inf
        self._busy: tuple[MoveStatus, float, float] | None = None  # (status, t_start, t_end)
        self._move: int | None = None  # index of the move under way
        self._interrupts = 0  # counts Stop, Standby, Close, overrides: waiting calls look at it
        self._moves: list[MoveRecord] = []
        self._events: list[Event] = []
        self._samples: list[tuple[float, Pose]] = []
        self._state = self._model_pose(np.zeros(6))
        self._record(0.0, "open", f"{locator!r}, model code {model}, {robot!r}")
        self._samples.append((0.0, self._state))

    # -- inspection (users) --------------------------------------------------------------------
    def __repr__(self) -> str:
        state = "closed" if self._closed else self.status.name
        return f"<VirtualDevice {self.handle} {self.locator!r}: {state}, {len(self._moves)} moves>"

    @property
    def scene(self) -> Scene:
        """The scene (samples and obstacles) of :attr:`robot`."""
        return self.robot.scene

    @property
    def closed(self) -> bool:
        """Whether its handle was closed."""
        return self._closed

    @property
    def referenced(self) -> bool:
        """Whether it is referenced."""
        return self._referenced

    @property
    def calibrated(self) -> bool:
        """Whether ``Calibrate`` ran to its end on it."""
        return self._calibrated

    def snapshot(self) -> Snapshot:
        """Time, status, model pose, user pose and joint values now, read at one instant."""
        with self._lock:
            now = self._settle()
            pose = self._pose_now(now)
            return Snapshot(now, self._status(), pose, _user_tuple(self._to_user(pose)), self.robot.igm(pose))

    @property
    def status(self) -> MoveStatus:
        """The move status now."""
        with self._lock:
            self._settle()
            return self._status()

    @property
    def pose(self) -> Pose:
        """The model pose now (:class:`smarpod_pin.Pose`, ``"smaract"``, the device's pivot and mode)."""
        with self._lock:
            return self._pose_now(self._settle())

    @property
    def q(self) -> NDArray:
        """Joint values now (3, 3) [m]: rows legs A, B, C; columns radial, tangential, passive."""
        return self.snapshot().q

    @property
    def moves(self) -> tuple[MoveRecord, ...]:
        """Every move so far (the one under way last, ``outcome == "moving"``)."""
        with self._lock:
            self._settle()
            return tuple(self._moves)

    @property
    def events(self) -> tuple[Event, ...]:
        """Every event so far."""
        with self._lock:
            self._settle()
            return tuple(self._events)

    @property
    def history(self) -> History:
        """The recorded history (:class:`History`): times, poses, joint values, events, moves."""
        with self._lock:
            self._settle()
            samples = list(self._samples)
            events, moves = tuple(self._events), tuple(self._moves)
        times = np.array([t for t, _ in samples])
        canon = [self.robot.pose_from_se3(self.robot.pose_to_se3(p), "smaract") for _, p in samples]
        poses = np.array([p.as_array() for p in canon]).reshape(-1, 6)
        q = np.array([self.robot.igm(p) for _, p in samples]).reshape(-1, 3, 3)
        return History(times, poses, q, events, moves)

    def trajectory(self, fps: float = 30.0) -> tuple[NDArray, list[Pose]]:
        """The recorded motion sampled every ``1 / fps`` [s] of virtual time, move by move.

        Only the moves are sampled (not the time the platform stood still between them): each
        move from its start to its end (or to now, for the move under way), both included.

        Returns:
            Virtual times (F,) [s] and the model poses there (F :class:`smarpod_pin.Pose`,
            each with its move's pivot); the current pose alone when nothing moved.
        """
        f = float(fps)
        if not (math.isfinite(f) and 0.0 < f <= 1e4):
            raise OutOfRangeError("fps", fps, "(0, 1e4] 1/s")
        with self._lock:
            now = self._settle()
            moves = list(self._moves)
            current = self._pose_now(now)
        times: list[float] = []
        poses: list[Pose] = []
        for m in moves:
            end = now if m.t_end is None else m.t_end
            n = max(1, math.ceil((end - m.t_start) * f - 1e-9))
            for t in np.linspace(m.t_start, end, n + 1):
                times.append(float(t))
                poses.append(m.pose_at(float(t)))
        if not poses:
            return np.array([now]), [current]
        return np.array(times), poses

    def preview(
        self, path: str | Path, fps: float = 30.0, *, max_frames: int = 1800, loop: bool = True,
        trace: bool = True, opacity: float = 1.0, collisions: bool = False,
    ) -> Path:
        """Save the recorded motion as a standalone meshcat HTML page (the scene drawn).

        The frames are :meth:`trajectory` ``(fps)`` (virtual time plays as real time); with more
        than ``max_frames`` of them, ``fps`` is lowered to fit. Built by
        :meth:`smarpod_pin.SmarPod.preview_trajectory`.

        Args:
            path: The HTML file to write (its folder must exist).
            fps: Frames per second [1/s] of virtual time.
            max_frames: Most frames.
            loop, trace, opacity, collisions: As :meth:`smarpod_pin.SmarPod.preview_trajectory`.

        Returns:
            The path written.
        """
        f = float(fps)
        n_moves = len(self.moves)
        times, poses = self.trajectory(f)
        if len(poses) > max_frames:  # the moves' total duration, at most max_frames frames
            span = sum((m.t_end if m.t_end is not None else times[-1]) - m.t_start for m in self.moves)
            f = max(1e-3, (max_frames - 2 * n_moves) / max(span, 1e-9))
            times, poses = self.trajectory(f)
        preview = self.robot.preview_trajectory(
            poses, fps=f, loop=loop, trace=trace, opacity=opacity, collisions=collisions)
        preview.title = f"virtual SmarPod {self.locator}: {n_moves} moves"
        return preview.save_html(path)

    def warm_up(self) -> None:
        """Run once what a move runs on this device's robot (once per robot and process).

        The first reachability check, path check and batch IGM of a process load compiled
        code (numba's cache) and modules, seconds on a slow machine; ``Open`` calls this so
        that no call a client times (a non-blocking ``Move``) pays for it. Later devices of
        the same robot return at once.
        """
        key = id(self.robot)
        with _warm_lock:
            ref = _warmed.get(key)
            if ref is not None and ref() is self.robot:
                return
        home = self._model_pose(np.zeros(6))
        near = self._model_pose(np.array([1e-6, 0.0, 0.0, 0.0, 0.0, 1e-6]))
        vmax = self.robot.actuator_max_speed
        with contextlib.suppress(SmarPodError):  # a robot the checks refuse: nothing to warm
            self.robot.reachable(near)
            self.robot.check_path(home, near)
            self._profile(home, near, vmax, None)
            self.robot.igm(home)
            self._to_user(home)
        with _warm_lock:
            _warmed[key] = weakref.ref(self.robot)

    # -- internals: state ----------------------------------------------------------------------
    def _record(self, t: float, kind: str, detail: str = "") -> None:
        self._events.append(Event(float(t), kind, detail))

    def _enter(self) -> float:
        """Check the handle is open and bring the state up to now; the virtual time [s]."""
        if self._closed:
            raise Refusal(ErrorCode.INVALID_ID, f"handle {self.handle} is closed")
        return self._settle()

    def _status(self) -> MoveStatus:
        if self._busy is not None:
            return self._busy[0]
        if self._move is not None:
            return MoveStatus.MOVING
        return self._base_status

    def _settle(self) -> float:
        """Apply what happened up to now (arrival, end of hold, of referencing); the time [s]."""
        now = self.clock.now()
        if self._move is not None:
            m = self._moves[self._move]
            if now >= m.t_arrival:
                self._finish_move(m.t_arrival, "arrived")
                self._start_hold(m.t_arrival, m.hold_time)
                self._record(m.t_arrival, "arrive", f"move {m.index} arrived after {m.duration:.6g} s")
        if self._busy is not None and now >= self._busy[2]:
            kind, _, t_end = self._busy
            self._busy = None
            self._base_status = MoveStatus.STOPPED
            if kind == MoveStatus.REFERENCING:
                self._referenced = True
                self._state = self._model_pose(np.zeros(6))  # home, in any pivot and mode
                self._samples.append((t_end, self._state))
                self._record(t_end, "reference", "referenced; the platform is at home")
            else:
                self._calibrated = True
                self._record(t_end, "calibrate", "sensors calibrated")
            self._cond.notify_all()
        if self._base_status == MoveStatus.HOLDING and self._move is None and now >= self._hold_until:
            self._base_status = MoveStatus.STOPPED
            self._record(self._hold_until, "hold_end")
            self._hold_until = math.inf
        return now

    def _start_hold(self, t: float, hold_ms: int) -> None:
        if hold_ms <= 0:
            self._base_status, self._hold_until = MoveStatus.STOPPED, math.inf
        else:
            self._base_status = MoveStatus.HOLDING
            self._hold_until = math.inf if hold_ms >= HOLDTIME_INFINITE else t + hold_ms / 1000.0

    def _finish_move(self, t: float, outcome: str) -> MoveRecord:
        """End the move under way at ``t`` [s] with ``outcome``; the platform stays where it is."""
        assert self._move is not None
        m = self._moves[self._move]
        s = 1.0 if outcome == "arrived" else m.profile.fraction(t - m.t_start)
        end_values = _lerp(m.start, m.target, s)
        end = m.target if s >= 1.0 else _like(m.start, end_values)
        q_end = self.robot.igm(end)
        travel = self._travel(m.start, m.target, s)
        done = replace(m, outcome=outcome, t_end=float(t), fraction=float(s), q_end=q_end, travel=travel)
        self._moves[self._move] = done
        self._move = None
        self._state = end
        self._samples.append((float(t), end))
        self._cond.notify_all()
        return done

    def _interrupt(self, now: float, kind: str, detail: str) -> None:
        """Stop the move or activity under way at ``now`` (Stop, StopAndHold, Standby, Close)."""
        self._interrupts += 1
        if self._move is not None:
            m = self._finish_move(now, "stopped")
            self._record(now, kind, f"move {m.index} stopped at fraction {m.fraction:.6g}; {detail}")
        elif self._busy is not None:
            what = self._busy[0].name.lower()
            self._busy = None
            self._record(now, kind, f"{what} stopped; {detail}")
        else:
            self._record(now, kind, detail)
        self._cond.notify_all()

    def _require_idle(self, what: str = "") -> None:
        """Refuse (``BUSY``, ``NOT_STOPPED``) unless nothing is under way; ``what``: the setting."""
        head = f"{what}: " if what else ""
        if self._busy is not None:
            raise Refusal(ErrorCode.BUSY, f"{head}the controller is {self._busy[0].name.lower()}")
        if self._move is not None:
            raise Refusal(ErrorCode.NOT_STOPPED, f"{head}the platform is moving (Stop it first)")

    def _require_sensors(self) -> None:
        if self._sensor_mode == SensorPowerMode.DISABLED:
            raise Refusal(ErrorCode.SENSORS_DISABLED, "the sensors are disabled (SetSensorMode)")

    # -- internals: poses ----------------------------------------------------------------------
    @property
    def _mode(self) -> str:
        return _MODES[PivotMode(self._ints[Property.PIVOT_MODE])]

    def _pivot_model(self) -> tuple[float, float, float]:
        p = np.array(self._pivot_user)
        if self._A is not None:
            p = self._A @ p
        c = self._E0 + p
        return (float(c[0]), float(c[1]), float(c[2]))

    def _model_pose(self, values: NDArray) -> Pose:
        """The model pose of model values ``(x, y, z, rx, ry, rz)`` [m, rad] in the current options.

        Raises:
            OutOfRangeError: a translation beyond 1 m or an angle beyond two turns.
        """
        return Pose(*[float(v) for v in values], convention="smaract", pivot=self._pivot_model(),
                    pivot_mode=self._mode)

    def _to_model(self, user: NDArray) -> NDArray:
        """User values (6,) [m, rad] to model values (6,) [m, rad] (coordinate system, axes)."""
        t, a = user[:3].copy(), user[3:].copy()
        if self._A is not None:
            A = self._A
            t = A @ t
            a = rotations.angles(A @ rotations.matrix(*a.tolist(), "smaract") @ A.T, "smaract")
        return np.concatenate([t, a]) + self._csys

    def _to_user(self, pose: Pose) -> NDArray:
        """Model pose to user values (6,) [m, rad]."""
        d = pose.as_array() - self._csys
        if self._A is not None:
            A = self._A
            t = A.T @ d[:3]
            a = rotations.angles(A.T @ rotations.matrix(*d[3:].tolist(), "smaract") @ A, "smaract")
            d = np.concatenate([t, a])
        return d

    def _express(self, pose: Pose) -> Pose:
        """``pose`` (any options) as the same placement in the device's current options."""
        pivot, mode = self._pivot_model(), self._mode
        if pose.convention == "smaract" and pose.pivot == pivot and pose.pivot_mode == mode:
            return pose
        placement = self.robot.pose_to_se3(pose)
        return self.robot.pose_from_se3(placement, "smaract", pivot, mode)

    def _pose_now(self, now: float) -> Pose:
        """The model pose at ``now`` (a settled state), in the current options."""
        if self._move is not None:
            return self._moves[self._move].pose_at(now)
        self._state = self._express(self._state)
        return self._state

    def _target(self, pose_user: tuple[float, ...]) -> Pose:
        """The model pose of a user pose [m, deg], or a refusal (out of the model's pose range)."""
        u = np.array([*pose_user[:3], *(v * _DEG for v in pose_user[3:])], dtype=float)
        m = self._to_model(u)
        try:
            return self._model_pose(m)
        except OutOfRangeError as exc:
            raise Refusal(ErrorCode.POSE_UNREACHABLE, f"outside the model's pose range "
                          f"(+-{MAX_TRANSLATION:g} m, +-{MAX_ANGLE:.6g} rad): {exc}") from None

    # -- internals: timing ---------------------------------------------------------------------
    def _samples_q(self, a: Pose, b: Pose, s_end: float) -> NDArray:
        s = np.linspace(0.0, s_end, TIMING_INTERVALS + 1)
        P = (1.0 - s)[:, None] * a.as_array() + s[:, None] * b.as_array()
        return self.robot.igm_batch(P, "smaract", a.pivot, a.pivot_mode)

    def _travel(self, a: Pose, b: Pose, s_end: float) -> NDArray:
        """Distance [m] each joint (3, 3) moves along the path from ``a`` to fraction ``s_end``."""
        if s_end <= 0.0:
            return np.zeros((3, 3))
        return np.abs(np.diff(self._samples_q(a, b, s_end), axis=0)).sum(axis=0)

    def _profile(self, a: Pose, b: Pose, v: float, acc: float | None) -> Profile:
        """The time law of the move from ``a`` to ``b`` at actuator speed ``v`` [m/s] and
        acceleration ``acc`` [m/s^2] (``None``: none)."""
        if np.array_equal(a.as_array(), b.as_array()):
            return Profile.make(0.0, v, acc)
        Q = self._samples_q(a, b, 1.0)
        rate = float(np.abs(np.diff(Q[:, :, :2], axis=0)).max()) * TIMING_INTERVALS
        return Profile.make(rate, v, acc)

    # -- internals: waiting --------------------------------------------------------------------
    def _wait_move(self, index: int) -> None:
        """Block until move ``index`` arrives (the lock held); refusals if it does not."""
        while True:
            self._settle()
            m = self._moves[index]
            if m.outcome == "arrived":
                return
            if m.outcome == "overridden":
                raise Refusal(ErrorCode.COMMAND_OVERRIDDEN,
                              f"move {index} was overridden by another Move at {m.t_end:.6g} s")
            if m.outcome == "stopped":
                why = "the handle was closed" if self._closed else "Stop, StopAndHold or Standby"
                raise Refusal(ErrorCode.STOPPED, f"move {index} was stopped ({why}) at fraction "
                              f"{m.fraction if m.fraction is not None else 0.0:.6g}")
            self._sleep_until(m.t_arrival)

    def _wait_busy(self, t_end: float, interrupts: int, what: str) -> None:
        while True:
            self._settle()
            if self._interrupts != interrupts:
                raise Refusal(ErrorCode.STOPPED, f"{what} was stopped")
            if self._busy is None:
                return
            self._sleep_until(t_end)

    def _sleep_until(self, t: float) -> None:
        remaining = t - self.clock.now()
        if self.clock.time_scale == 0.0:
            self.clock.advance_to(t)
        else:
            self._cond.wait(self.clock.real_wait(remaining))

    # -- commands (the interface calls these with checked arguments) ---------------------------
    def close(self) -> None:
        """End the session: stop what is under way; the device stays readable."""
        with self._lock:
            if self._closed:
                return
            now = self._settle()
            if self._move is not None or self._busy is not None:
                self._interrupt(now, "stop", "Close")
            self._closed = True
            self._record(now, "close")
            self._cond.notify_all()

    def configure_system(self) -> None:
        with self._lock:
            now = self._enter()
            self._require_idle()
            self._record(now, "setting", "ConfigureSystem")

    def get_property(self, prop: int, kind: str) -> int | float:
        """Property ``prop`` read as ``kind`` (``"i"`` integer, ``"d"`` double)."""
        with self._lock:
            self._enter()
            p = self._property(prop, kind)
            return self._ints[p] if kind == "i" else self._doubles[p]

    def _property(self, prop: int, kind: str) -> Property:
        try:
            p = Property(prop)
        except ValueError:
            raise Refusal(ErrorCode.UNKNOWN_PROPERTY, f"no property {prop!r}") from None
        if kind == "i" and p not in self._ints:
            raise Refusal(ErrorCode.INVALID_PARAMETER, f"{p.name} is a double: use Get_d / Set_d")
        if kind == "d" and p not in self._doubles:
            raise Refusal(ErrorCode.INVALID_PARAMETER, f"{p.name} is an integer: use Get_ui / Set_ui")
        return p

    def set_property(self, prop: int, value: int | float, kind: str) -> None:
        """Set property ``prop`` (checked against its valid values) as ``kind``."""
        with self._lock:
            now = self._enter()
            p = self._property(prop, kind)
            bad = Refusal(ErrorCode.INVALID_PARAMETER, f"{p.name} cannot be {value!r}")
            if kind == "d":
                if p == Property.SIM_MIN_CLEARANCE and not 0.0 <= value <= 1.0:
                    raise Refusal(ErrorCode.INVALID_PARAMETER, f"{p.name}: [0, 1] m, got {value!r}")
                if p == Property.POSITIONERS_MIN_SPEED and not 0.0 <= value <= 1.0:
                    raise Refusal(ErrorCode.INVALID_PARAMETER, f"{p.name}: [0, 1] m/s, got {value!r}")
                self._doubles[p] = float(value)
            else:
                v = int(value)
                if p == Property.FREF_METHOD and v not in (DEFAULT, *FrefMethod):
                    raise bad
                if p in (Property.FREF_XDIRECTION, Property.FREF_YDIRECTION, Property.FREF_ZDIRECTION) and (
                        v not in _DIRECTIONS):
                    raise bad
                if p == Property.FREF_AND_CAL_FREQUENCY and not 1 <= v <= MAX_FREQUENCY:
                    raise Refusal(ErrorCode.INVALID_PARAMETER,
                                  f"{p.name} must be in [1, {MAX_FREQUENCY}] Hz, got {value!r}")
                if p == Property.SIM_CHECK_PATH and v not in (0, 1):
                    raise bad
                if p == Property.PIVOT_MODE:
                    if v not in (PivotMode.RELATIVE, PivotMode.FIXED):
                        raise bad
                    if v != self._ints[p]:
                        self._require_idle("PIVOT_MODE")
                self._ints[p] = v
                if p == Property.PIVOT_MODE:
                    self._pose_now(now)  # the same placement, expressed in the new mode
            self._record(now, "setting", f"{p.name} = {value!r}")

    def set_sensor_mode(self, mode: int) -> None:
        with self._lock:
            now = self._enter()
            try:
                m = SensorPowerMode(mode)
            except ValueError:
                raise Refusal(ErrorCode.INVALID_PARAMETER, f"no sensor mode {mode!r}") from None
            if m == SensorPowerMode.DISABLED and m != self._sensor_mode:
                self._require_idle("SetSensorMode(DISABLED)")
            self._sensor_mode = m
            self._record(now, "setting", f"sensor mode {m.name}")

    def get_sensor_mode(self) -> int:
        with self._lock:
            self._enter()
            return int(self._sensor_mode)

    def set_max_frequency(self, hz: int) -> None:
        with self._lock:
            now = self._enter()
            if not 1 <= hz <= MAX_FREQUENCY:
                raise Refusal(ErrorCode.INVALID_PARAMETER, f"frequency must be in [1, {MAX_FREQUENCY}] Hz, "
                              f"got {hz!r}")
            self._max_frequency = int(hz)
            self._record(now, "setting", f"max frequency {hz} Hz")

    def get_max_frequency(self) -> int:
        with self._lock:
            self._enter()
            return self._max_frequency

    def set_speed(self, control: int, speed: float) -> None:
        with self._lock:
            now = self._enter()
            if control not in (0, 1):
                raise Refusal(ErrorCode.INVALID_PARAMETER, f"speed control must be 0 or 1, got {control!r}")
            if control and not (math.isfinite(speed) and 0.0 < speed <= 1.0):
                raise Refusal(ErrorCode.INVALID_PARAMETER, f"speed must be in (0, 1] m/s, got {speed!r}")
            if not control and not (math.isfinite(speed) and 0.0 <= speed <= 1.0):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              f"speed must be in [0, 1] m/s (speed control off), got {speed!r}")
            self._speed_control, self._speed = int(control), float(speed)
            self._record(now, "setting", f"speed control {control}, speed {speed:g} m/s")

    def get_speed(self) -> tuple[int, float]:
        with self._lock:
            self._enter()
            return self._speed_control, self._speed

    def set_acceleration(self, control: int, accel: float) -> None:
        with self._lock:
            now = self._enter()
            if control not in (0, 1):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              f"acceleration control must be 0 or 1, got {control!r}")
            if control and not (math.isfinite(accel) and 0.0 < accel <= 1e3):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              f"acceleration must be in (0, 1000] m/s^2, got {accel!r}")
            if not control and not (math.isfinite(accel) and 0.0 <= accel <= 1e3):
                raise Refusal(ErrorCode.INVALID_PARAMETER, "acceleration must be in [0, 1000] m/s^2 "
                              f"(acceleration control off), got {accel!r}")
            self._accel_control, self._accel = int(control), float(accel)
            self._record(now, "setting", f"acceleration control {control}, acceleration {accel:g} m/s^2")

    def get_acceleration(self) -> tuple[int, float]:
        with self._lock:
            self._enter()
            return self._accel_control, self._accel

    def find_reference_marks(self) -> None:
        with self._lock:
            now = self._enter()
            self._require_sensors()
            self._require_idle()
            interrupts = self._interrupts
            if self._referenced:
                self._referenced = False
                self._record(now, "setting", "referencing again: the old reference is dropped")
            self._busy = (MoveStatus.REFERENCING, now, now + REFERENCING_TIME)
            self._wait_busy(now + REFERENCING_TIME, interrupts, "referencing")

    def is_referenced(self) -> bool:
        with self._lock:
            self._enter()
            return self._referenced

    def calibrate(self) -> None:
        with self._lock:
            now = self._enter()
            self._require_sensors()
            self._require_idle()
            interrupts = self._interrupts
            self._busy = (MoveStatus.CALIBRATING, now, now + CALIBRATION_TIME)
            self._wait_busy(now + CALIBRATION_TIME, interrupts, "calibration")

    def set_pivot(self, pivot: tuple[float, float, float]) -> None:
        with self._lock:
            now = self._enter()
            if max(abs(v) for v in pivot) > MAX_TRANSLATION:
                raise Refusal(ErrorCode.INVALID_PARAMETER, f"pivot beyond {MAX_TRANSLATION:g} m: {pivot!r}")
            if pivot != self._pivot_user:
                self._require_idle()
                self._pivot_user = pivot
                self._pose_now(now)  # the same placement, expressed about the new pivot
            self._record(now, "setting", f"pivot {list(pivot)} m")

    def get_pivot(self) -> list[float]:
        with self._lock:
            self._enter()
            return list(self._pivot_user)

    def is_pose_reachable(self, pose_user: tuple[float, ...]) -> bool:
        with self._lock:
            self._enter()
            try:
                target = self._target(pose_user)
            except Refusal:
                return False
            clearance = self._doubles[Property.SIM_MIN_CLEARANCE]
        # judged without the lock: the robot is thread-safe, and polls from other threads go on
        return bool(self.robot.reachable(target, min_clearance=clearance).ok)

    def get_pose(self) -> tuple[float, float, float, float, float, float]:
        with self._lock:
            now = self._enter()
            self._require_sensors()
            if not self._referenced:
                raise Refusal(ErrorCode.NOT_REFERENCED, "the positioners are not referenced")
            return _user_tuple(self._to_user(self._pose_now(now)))

    def get_move_status(self) -> int:
        with self._lock:
            self._enter()
            return int(self._status())

    def move(self, pose_user: tuple[float, ...], hold_ms: int, wait: bool) -> None:
        """Start (and with ``wait`` finish) the move to ``pose_user`` [m, deg], holding ``hold_ms``.

        Accepting a move reads the device (the start, the target, the settings) holding the lock,
        judges it (reachability, path check, timing) without the lock, then takes the lock
        again to start it if nothing happened on the device meanwhile (no event recorded);
        otherwise it judges again, up to :data:`MOVE_ATTEMPTS` times, the last one holding
        the lock. Polls from other threads thus never wait behind a path check.
        """
        for attempt in range(MOVE_ATTEMPTS):
            with self._lock:
                now = self._enter()
                plan = self._plan(now, pose_user)
                if attempt == MOVE_ATTEMPTS - 1:
                    verdict = self._judge(plan)
                    index = self._commit(plan, verdict, hold_ms, self._settle())
                    break
            verdict = self._judge(plan)
            with self._lock:
                now = self._enter()
                if len(self._events) != plan.stamp:
                    continue  # something happened on the device meanwhile: judge again
                index = self._commit(plan, verdict, hold_ms, now)
                break
        if wait:
            with self._lock:
                self._wait_move(index)

    def _plan(self, now: float, pose_user: tuple[float, ...]) -> _Plan:
        """What a move to ``pose_user`` needs, read from the device at ``now`` (the lock held)."""
        self._require_sensors()
        if self._busy is not None:
            raise Refusal(ErrorCode.BUSY, f"the controller is {self._busy[0].name.lower()}")
        if not self._referenced:
            raise Refusal(ErrorCode.NOT_REFERENCED, "the positioners are not referenced "
                          "(FindReferenceMarks)")
        try:
            target = self._target(pose_user)
        except Refusal as r:
            self._record(now, "refuse", f"{r.code.name}: {r.message}")
            raise
        vmax = self.robot.actuator_max_speed
        return _Plan(
            time=now, stamp=len(self._events), user=tuple(float(v) for v in pose_user),
            start=self._pose_now(now), target=target, check_path=bool(self._ints[Property.SIM_CHECK_PATH]),
            clearance=self._doubles[Property.SIM_MIN_CLEARANCE],
            speed=min(self._speed, vmax) if self._speed_control else vmax,
            acceleration=self._accel if self._accel_control else None,
        )

    def _judge(self, plan: _Plan) -> _Verdict:
        """Reachability of the target, the path check and the timing of ``plan`` (no device state)."""
        reach = self.robot.reachable(plan.target, min_clearance=plan.clearance)
        if not reach.ok:
            return _Verdict(reason=f"target {_fmt(plan.user)} {reach}")
        if plan.check_path:
            check = self.robot.check_path(plan.start, plan.target, min_clearance=plan.clearance)
            if not check.ok:
                return _Verdict(violation=check.first_violation)
        return _Verdict(profile=self._profile(plan.start, plan.target, plan.speed, plan.acceleration),
                        q_start=self.robot.igm(plan.start))

    def _commit(self, plan: _Plan, verdict: _Verdict, hold_ms: int, now: float) -> int:
        """Start the judged move of ``plan``, or refuse it; its index.

        ``now`` [s] is the time of the commit. A platform at rest starts then (it is where it
        was when the plan was read: nothing happened since). A move that overrides one under
        way is dated ``plan.time``, when its start pose was read on the moving platform.
        """
        pose_user, start, target = plan.user, plan.start, plan.target
        if self._move is not None:
            now = plan.time
        if verdict.profile is None:
            if verdict.violation is not None:
                v = verdict.violation
                where = _fmt(_user_tuple(self._to_user(v.pose)))
                r = Refusal(ErrorCode.POSE_UNREACHABLE, f"the straight path to {_fmt(pose_user)} leaves "
                            f"the reachable set at fraction {v.fraction:.6g}, pose {where}: "
                            + "; ".join(str(r) for r in v.reasons))
            else:
                r = Refusal(ErrorCode.POSE_UNREACHABLE, verdict.reason)
            self._record(now, "refuse", f"{r.code.name}: {r.message}")
            raise r
        profile = verdict.profile
        if self._move is not None:
            old = self._finish_move(now, "overridden")
            self._interrupts += 1
            self._record(now, "override", f"move {old.index} overridden at fraction {old.fraction:.6g}")
        index = len(self._moves)
        self._moves.append(MoveRecord(
            index=index, t_start=now, profile=profile, start=start, target=target,
            target_user=pose_user, hold_time=hold_ms, q_start=verdict.q_start,  # type: ignore[arg-type]
        ))
        self._move = index
        self._base_status = MoveStatus.STOPPED
        self._hold_until = math.inf
        self._samples.append((now, start))
        self._record(now, "move", f"move {index} to {_fmt(pose_user)}, {profile.duration:.6g} s")
        self._cond.notify_all()
        self._settle()  # a move of zero duration arrives at once
        return index

    def stop(self, hold_ms: int | None, standby: bool = False) -> None:
        """Stop where the platform is; hold ``hold_ms`` [ms] (``None``: no hold), or stand by."""
        with self._lock:
            now = self._enter()
            if standby:
                what = "Standby"
            elif hold_ms is None:
                what = "Stop"
            else:
                what = f"StopAndHold({hold_ms} ms)"
            self._interrupt(now, "standby" if standby else "stop", what)
            if standby:
                self._base_status, self._hold_until = MoveStatus.STANDBY, math.inf
            elif hold_ms is None:
                self._base_status, self._hold_until = MoveStatus.STOPPED, math.inf
            else:
                self._start_hold(now, hold_ms)

    def set_coordinate_system(self, csys_user: tuple[float, ...]) -> None:
        with self._lock:
            now = self._enter()
            nonzero = any(v != 0.0 for v in csys_user)
            if nonzero and self._A is not None:
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              "a coordinate system needs a zero axes orientation (SetAxesOrientation)")
            values = np.array([*csys_user[:3], *(v * _DEG for v in csys_user[3:])], dtype=float)
            if np.any(np.abs(values[:3]) > MAX_TRANSLATION) or np.any(np.abs(values[3:]) > MAX_ANGLE):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                                   f"coordinate system out of range: {_fmt(csys_user)}")
            self._require_idle()
            self._csys_user = tuple(float(v) for v in csys_user)
            self._csys = values
            self._record(now, "setting", f"coordinate system {_fmt(csys_user)}")

    def get_coordinate_system(self) -> tuple[float, ...]:
        with self._lock:
            self._enter()
            return self._csys_user

    def set_current_pose_as_zero(self) -> None:
        with self._lock:
            now = self._enter()
            self._require_sensors()
            if not self._referenced:
                raise Refusal(ErrorCode.NOT_REFERENCED, "the positioners are not referenced")
            if self._A is not None:
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              "a coordinate system needs a zero axes orientation (SetAxesOrientation)")
            self._require_idle()
            values = self._pose_now(now).as_array()
            self._csys = values
            self._csys_user = _user_tuple(values)
            self._record(now, "setting", f"current pose as zero: coordinate system {_fmt(self._csys_user)}")

    def set_axes_orientation(self, angles_deg: tuple[float, float, float]) -> None:
        with self._lock:
            now = self._enter()
            nonzero = any(v != 0.0 for v in angles_deg)
            if nonzero and np.any(self._csys != 0.0):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                              "an axes orientation needs a zero coordinate system (SetCoordinateSystem)")
            a = np.array(angles_deg, dtype=float) * _DEG
            if np.any(np.abs(a) > MAX_ANGLE):
                raise Refusal(ErrorCode.INVALID_PARAMETER,
                                   f"axes orientation out of range: {angles_deg!r} deg")
            self._require_idle()
            self._axes_user = tuple(float(v) for v in angles_deg)  # type: ignore[assignment]
            self._A = rotations.matrix(*a.tolist(), "smaract") if nonzero else None
            self._pose_now(now)  # the pivot turns with the axes: the placement re-expressed
            self._record(now, "setting", f"axes orientation {list(angles_deg)} deg")

    def get_axes_orientation(self) -> tuple[float, float, float]:
        with self._lock:
            self._enter()
            return self._axes_user


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    """A pose ``(x, y, z [m], rx, ry, rz [deg])`` in words, in mm and deg."""
    v = list(values)
    return ("(" + ", ".join(f"{n}={x * 1e3:.6g} mm" for n, x in zip("xyz", v[:3])) + ", "
            + ", ".join(f"{n}={x:.6g} deg" for n, x in zip(("rx", "ry", "rz"), v[3:])) + ")")


__all__ = [
    "CALIBRATION_TIME",
    "MAX_FREQUENCY",
    "MOVE_ATTEMPTS",
    "REFERENCING_TIME",
    "TIMING_INTERVALS",
    "Event",
    "History",
    "MoveRecord",
    "Profile",
    "Snapshot",
    "VirtualDevice",
]
