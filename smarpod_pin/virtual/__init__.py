r"""A virtual SmarPod controller: the vendor's Python interface, answered by the model.

:mod:`smarpod_pin.virtual.smarpod` has the functions, enumerations, ``Pose`` and ``Error`` of
the vendor's package ``smaract.smarpod``: a script written for the real controller runs
unchanged with ``import smarpod_pin.virtual.smarpod as smarpod``. This package sets the
virtual devices up and looks inside them:

- Without configuration every well-formed locator (``"sim:"``, an existing script's
  ``"usb:ix:0"``) opens the packaged nominal geometry, no scene, on a real-time clock.
  A configuration file named by ``SMARPOD_PIN_CONFIG`` (:mod:`smarpod_pin.virtual.config`;
  :func:`use_config`) sets, without code, the robot (a geometry file or a calibration
  result), the scene, the clock speed and the model code, as defaults and per locator, and
  which locators exist. :func:`configure` binds a locator from Python (a calibrated
  :class:`smarpod_pin.SmarPod`, a :class:`smarpod_pin.Scene`, a clock speed, a model code),
  over the file; :func:`unconfigure` forgets it. ``FindSystems()`` lists ``"sim:"`` (or the
  file's locators) and the configured ones.
- :func:`device` gives the :class:`VirtualDevice` of a handle: its robot and scene, its pose
  and joint values now (:meth:`VirtualDevice.snapshot`), its moves, its recorded
  :class:`History`, and :meth:`VirtualDevice.preview`, the recorded motion as a meshcat page.
- :func:`handles` lists the handles open now.
- :func:`clock` gives its :class:`VirtualClock`: ``time_scale`` 1 is real time, 0 runs on
  demand (blocking calls return at once, :meth:`VirtualClock.advance` moves time on).

Example::

    import smarpod_pin.virtual as virtual
    import smarpod_pin.virtual.smarpod as smarpod
    from smarpod_pin import Scene, SmarPod

    virtual.configure("usb:ix:0", robot=SmarPod.nominal(), scene=Scene(), time_scale=0)
    h = smarpod.Open(10001, "usb:ix:0")
    smarpod.FindReferenceMarks(h)
    smarpod.Move(h, smarpod.Pose(1e-3, 0, 0, 0, 0, 2), 0, True)
    dev = virtual.device(h)
    print(dev.q)                                   # joint values now (3, 3) [m]
    dev.preview("moves.html")
    smarpod.Close(h)

Every Open is a new device, independent of the others (even on one locator): at home,
unreferenced, sensors enabled, speed control off, pivot ``[0, 0, 0]`` relative, no coordinate
system, its own clock. Nothing persists from one ``Open`` to the next.

Semantics
---------
Where the vendor's behaviour is not public, the virtual controller makes the choices below;
each is tested.

**Poses.** The interface's pose is ``(x, y, z)`` [m] and ``(rx, ry, rz)`` [deg]. It is read
in the ``"smaract"`` convention, :math:`R = R_z(r_z)\,R_y(r_y)\,R_x(r_x)` (an order open
controller simulators attribute to the vendor's programmer's guide; **not confirmed**), with
the device's pivot and pivot mode, and becomes a model pose
``smarpod_pin.Pose(x, y, z, rx_rad, ry_rad, rz_rad, convention="smaract", pivot=c,
pivot_mode=...)`` after the coordinate system or axes orientation below. When a setting
changes, the platform does not move: its placement is re-expressed.

**Pivot** (``SetPivot(h, [x, y, z])`` [m]): measured from the platform centre ``E`` at home
along the base's axes (the turned ones with an axes orientation). ``[0, 0, 0]``, the default,
is ``E``, the model's default pivot; the model pivot is :math:`c = E_0 + A\,p`.
``PIVOT_MODE`` ``RELATIVE`` (the default): the pivot moves with the platform; ``FIXED``: it
stays fixed in the base (:class:`smarpod_pin.Pose`).

**Coordinate system** (``SetCoordinateSystem(h, C)``): a zero offset. The model pose is the
given pose plus ``C``, coordinate by coordinate (m and deg). For translations and a rotation
about one axis this is a rigid change of the zero; with two or more angles it offsets the
angles (it is not a composition of rotations). Moves stay straight in the user's
coordinates, so the path check is exact for them. ``SetCurrentPoseAsZero`` sets ``C`` to the
current model pose: the pose reads zero, nothing moves.

**Axes orientation** (``SetAxesOrientation(h, rx, ry, rz)`` [deg], :math:`A = R_z R_y R_x`):
the user's axes are the base's turned by :math:`A` about ``E`` at home; a pose is the same
rigid motion seen in them: :math:`t_{model} = A\,t`, :math:`R_{model} = A\,R\,A^T`, pivot
:math:`A\,p`. Moves are straight in the model's coordinates (the controller's own, we
assume), so a move's user angles may curve slightly; the angles ``GetPose`` gives are then in
the principal range (``ry`` in [-90, 90] deg, the others in (-180, 180]). As the vendor's header says, a
coordinate system needs a zero axes orientation and the other way round
(``INVALID_PARAMETER``).

**Moves.** A move is the straight line :math:`x(s) = (1 - s)\,x_0 + s\,x_1` in the model's six
pose coordinates (the interpolation the path check assumes), from where the platform is to
the target. ``Move`` refuses (``POSE_UNREACHABLE``, every reason in the message, the platform
does not move) an end pose that ``robot.reachable`` rejects (travels of the actuators and
passive slides, rotule tilt, collisions with the scene, clearance
``Property.SIM_MIN_CLEARANCE``) and, with ``Property.SIM_CHECK_PATH`` on (the default), a path
``robot.check_path`` rejects, naming its first violation (fraction, pose, reasons). Off, only
the end pose is checked. ``IsPoseReachable`` judges the end pose only.

**Timing.** All axes arrive together; the actuator that needs the most time sets the
duration. The actuator speed ``v`` is the speed set (``SetSpeed`` with speed control on,
clipped to ``robot.actuator_max_speed``) or ``robot.actuator_max_speed`` (off, the default).
With ``L`` the largest rate :math:`|dq_k/ds|` [m] of the six actuators along the path (from
the IGM at :data:`TIMING_INTERVALS` intervals; for a translation, the slowest actuator's
travel :math:`\max_k |\Delta q_k|`), a move takes :math:`L / v`; with acceleration control
on (``SetAcceleration``, ``a`` [m/s^2]) the limiting actuator follows a trapezoidal profile,
:math:`L/v + v/a` (:math:`2\sqrt{L/a}` when it never reaches ``v``). Turning a control off
accepts any speed in [0, 1] m/s (acceleration in [0, 1000] m/s^2), ``0`` included (as
``SetSpeed(h, FALSE, 0.0)``); on, the value must be positive. The frequencies,
``POSITIONERS_MIN_SPEED`` and the referencing options are stored, not modelled. The clock
runs at real time unless configured otherwise. ``Open`` runs once, per robot and process,
what a move runs (reachability, path check, IGM: compiled code loaded from numba's cache,
about a second), so that no later call pays for it.

**Status, override, stop, hold.** ``MOVING`` until the end of the move, then ``HOLDING`` for
the hold time (``HOLDTIME_INFINITE``, 60000 ms: until the next command, so that a client
waiting for ``STOPPED`` after an infinite hold waits until it sends one), then ``STOPPED``.
A ``Move`` during a move overrides it: the new move starts where the platform is when the
call is made, the first move's record ends ``"overridden"``, and a ``Move`` call still
waiting for the first (another thread) raises ``COMMAND_OVERRIDDEN``. A refused ``Move``
leaves the move under way going. ``Stop`` stops where the platform is (``STOPPED``),
``StopAndHold`` stops and holds (``HOLDING``), ``Standby`` stops and stands by (``STANDBY``)
until the next move; a waiting call on the stopped move raises ``STOPPED``. Settings that
change what a pose means (pivot, pivot mode, coordinate system, axes orientation,
``ConfigureSystem``, disabling the sensors) are refused while moving (``NOT_STOPPED``).
``FindReferenceMarks`` (:data:`REFERENCING_TIME` virtual seconds, ``REFERENCING``; the
platform ends at home, the motion itself is not modelled) and ``Calibrate``
(:data:`CALIBRATION_TIME`, ``CALIBRATING``) block; meanwhile a move from another thread is
refused with ``BUSY``. Referencing drops the old reference when it starts (the positioners
search their marks anew): a ``Stop`` during it leaves the device **unreferenced**
(``IsReferenced`` false, ``GetPose`` and ``Move`` ``NOT_REFERENCED``) until a referencing runs
to its end; the platform stays where it was.

**Codes and names.** ``GetStatusInfo`` of a code that is none answers ``INVALID_PARAMETER``
(as the vendor's header says). ``GetModelName`` names every code ``Open`` accepts: the codes of
``GetModels`` by their robot, any other unsigned code as the virtual SmarPod with that code.

**Threads.** Each device has its own lock: a call from any thread sees the device before or
after another call, never half-way (``GetPose`` and ``GetMoveStatus`` from a GUI thread
while a script thread moves). A blocking call waits on a condition of that lock, so other
threads keep polling, and may ``Stop``, meanwhile. Accepting a move reads the device under
the lock, judges the move (reachability, path check, timing: milliseconds) without it, and
starts it under the lock if nothing happened on the device meanwhile, else judges it again
(:data:`~smarpod_pin.virtual.devices.MOVE_ATTEMPTS` tries, the last one holding the lock):
polls never wait behind a path check, and a command that lands meanwhile (a ``Stop``, a
setting) comes first. ``IsPoseReachable`` is judged without the lock too. A move from rest
starts when it is accepted; a move that overrides one under way is dated when its start
was read on the moving platform (a ``GetPose`` during its judgement, a few milliseconds,
may show the first move going on: the history records the override at the call).
"""

from __future__ import annotations

from .clocks import VirtualClock
from .config import ENV_VAR, Config, Settings, locator_problem, read_config
from .devices import (
    CALIBRATION_TIME,
    MAX_FREQUENCY,
    REFERENCING_TIME,
    TIMING_INTERVALS,
    Event,
    History,
    MoveRecord,
    Profile,
    Snapshot,
    VirtualDevice,
)
from .registry import (
    SIM_LOCATOR,
    VIRTUAL_MODEL,
    clock,
    config_error,
    configure,
    current_config,
    device,
    handles,
    unconfigure,
    use_config,
)

__all__ = [
    "CALIBRATION_TIME",
    "ENV_VAR",
    "MAX_FREQUENCY",
    "REFERENCING_TIME",
    "SIM_LOCATOR",
    "TIMING_INTERVALS",
    "VIRTUAL_MODEL",
    "Config",
    "Event",
    "History",
    "MoveRecord",
    "Profile",
    "Settings",
    "Snapshot",
    "VirtualClock",
    "VirtualDevice",
    "clock",
    "config_error",
    "configure",
    "current_config",
    "device",
    "handles",
    "locator_problem",
    "read_config",
    "unconfigure",
    "use_config",
]
