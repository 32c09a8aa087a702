"""Locators and handles of the virtual controller: which robot a locator opens, which device a handle is.

A locator is bound to a robot (a :class:`smarpod_pin.SmarPod`, with its scene), a default
time scale and optionally a model code by :func:`configure`. The locator ``"sim:"`` and
every ``"sim:NAME"`` open the packaged nominal geometry with no scene until configured;
any other locator (e.g. the ``"usb:ix:0"`` of an existing script) opens only once it is
configured.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

from .._validate import integer
from ..exceptions import ArgumentTypeError
from ..robot import SmarPod
from ..scene import Scene
from .clocks import VirtualClock
from .codes import Error, ErrorCode, Refusal
from .devices import VirtualDevice

#: The locator of the default virtual device (the packaged nominal geometry, no scene).
SIM_LOCATOR: str = "sim:"
#: Model code of the virtual SmarPod (``GetModels``); not a vendor code. ``Open`` takes any model
#: code unless the locator was configured with one (:func:`configure`).
VIRTUAL_MODEL: int = 11525
#: Largest model code (an unsigned 32-bit integer).
MAX_MODEL: int = 0xFFFF_FFFF


@dataclass(frozen=True)
class Binding:
    """What a locator opens.

    Attributes:
        locator: The locator.
        robot: The robot (``None``: the packaged nominal geometry).
        time_scale: The devices' clock ``time_scale`` (real s per virtual s) when opened.
        model: The model code ``Open`` must be given (``None``: any).
    """

    locator: str
    robot: SmarPod | None
    time_scale: float = 1.0
    model: int | None = None


_lock = threading.Lock()
_bindings: dict[str, Binding] = {}
_devices: dict[int, VirtualDevice] = {}
_next_handle = 0
_nominal: SmarPod | None = None
_nominal_lock = threading.Lock()


def _nominal_robot() -> SmarPod:
    """The packaged nominal robot, built once and shared (a robot is thread-safe)."""
    global _nominal
    with _nominal_lock:
        if _nominal is None:
            _nominal = SmarPod.nominal()
        return _nominal


def _locator(value: Any) -> str:
    if not isinstance(value, str) or not value.strip() or value != value.strip():
        raise ArgumentTypeError("locator", value, 'a locator string such as "sim:" or "sim:NAME"')
    return value


def configure(
    locator: str,
    robot: SmarPod | None = None,
    scene: Scene | None = None,
    *,
    time_scale: float = 1.0,
    model: int | None = None,
) -> None:
    """Bind ``locator`` to a robot and a scene for the devices opened with it from now on.

    Devices already open keep what they were opened with. :func:`unconfigure` undoes it.

    Args:
        locator: ``"sim:"``, ``"sim:NAME"``, or any other string (e.g. an existing script's
            ``"usb:ix:0"``, so that the script runs unchanged).
        robot: A calibrated robot (:class:`smarpod_pin.SmarPod`); default the packaged
            nominal geometry.
        scene: Samples and obstacles (:class:`smarpod_pin.Scene`) applied to the robot
            (``robot.with_scene(scene)``); default the robot's own scene.
        time_scale: Real seconds per virtual second of the devices' clocks (``0``: on
            demand, for tests; :class:`~smarpod_pin.virtual.VirtualClock`).
        model: The model code ``Open`` must be given (else ``SYSTEM_CONFIGURATION``); default
            any.

    Raises:
        ArgumentTypeError: a bad locator, robot or scene. OutOfRangeError: a bad
            ``time_scale`` or ``model``.
    """
    loc = _locator(locator)
    if robot is not None and not isinstance(robot, SmarPod):
        raise ArgumentTypeError("robot", robot, "a smarpod_pin.SmarPod (SmarPod.nominal() or calibrated)")
    if scene is not None:
        if not isinstance(scene, Scene):
            raise ArgumentTypeError("scene", scene, "a smarpod_pin.Scene")
        robot = (robot if robot is not None else _nominal_robot()).with_scene(scene)
    scale = VirtualClock(time_scale).time_scale  # checked
    code = None if model is None else integer("model", model, lo=0, hi=MAX_MODEL)
    with _lock:
        _bindings.pop(loc, None)  # re-inserted last: FindSystems lists in configuration order
        _bindings[loc] = Binding(loc, robot, scale, code)


def unconfigure(locator: str | None = None) -> None:
    """Forget the binding of ``locator`` (``None``: of every locator). Open devices stay open."""
    with _lock:
        if locator is None:
            _bindings.clear()
        else:
            _bindings.pop(_locator(locator), None)


def binding(locator: str) -> Binding | None:
    """The binding of ``locator``, or ``None``."""
    with _lock:
        return _bindings.get(locator)


def locators() -> list[str]:
    """``"sim:"`` then every configured locator, in configuration order."""
    with _lock:
        return [SIM_LOCATOR, *(loc for loc in _bindings if loc != SIM_LOCATOR)]


def models() -> list[int]:
    """The virtual model code and every configured one, sorted."""
    with _lock:
        return sorted({VIRTUAL_MODEL, *(b.model for b in _bindings.values() if b.model is not None)})


def model_name(model: int) -> str | None:
    """The name of a model code of :func:`models`, else ``None``."""
    if model == VIRTUAL_MODEL:
        return "SmarPod 115.25 (virtual, smarpod_pin)"
    with _lock:
        for b in _bindings.values():
            if b.model == model:
                robot = b.robot if b.robot is not None else _nominal_robot()
                return f"{robot.geometry.name} (virtual, smarpod_pin, {b.locator})"
    return None


def set_model(model: int, locator: str) -> None:
    """``ConfigureController``: the model code ``locator`` opens with from now on."""
    with _lock:
        b = _bindings.get(locator)
        if b is None:
            if not locator.startswith(SIM_LOCATOR):
                raise Refusal(ErrorCode.INVALID_SYSTEM_LOCATOR, f"no virtual system at {locator!r} "
                              "(smarpod_pin.virtual.configure binds one)")
            b = Binding(locator, None)
        _bindings[locator] = Binding(locator, b.robot, b.time_scale, model)


def open_device(model: int, locator: str) -> int:
    """``Open``: a new device for ``locator``; its handle."""
    global _next_handle
    with _lock:
        b = _bindings.get(locator)
        if b is None:
            if not locator.startswith(SIM_LOCATOR):
                raise Refusal(ErrorCode.INVALID_SYSTEM_LOCATOR, f"no virtual system at {locator!r}: use "
                              '"sim:" or bind the locator first (smarpod_pin.virtual.configure)')
            b = Binding(locator, None)
        if b.model is not None and model != b.model:
            raise Refusal(ErrorCode.SYSTEM_CONFIGURATION, f"{locator!r} is configured for model {b.model}, "
                          f"not {model}")
        handle = _next_handle
        _next_handle += 1
    robot = b.robot if b.robot is not None else _nominal_robot()
    device = VirtualDevice(handle, locator, model, robot, VirtualClock(b.time_scale))
    with _lock:
        _devices[handle] = device
    return handle


def lookup(handle: Any) -> VirtualDevice:
    """The open device of ``handle``, or a refusal (``INVALID_ID``)."""
    with _lock:
        device = _devices.get(handle) if isinstance(handle, int) and not isinstance(handle, bool) else None
    if device is None:
        raise Refusal(ErrorCode.INVALID_ID, f"no open handle {handle!r}")
    return device


def handles() -> list[int]:
    """The handles open now, in the order they were opened."""
    with _lock:
        return sorted(_devices)


def close_device(handle: Any) -> None:
    """``Close``: stop the device and forget its handle (the device object stays readable)."""
    device = lookup(handle)
    with _lock:
        _devices.pop(handle, None)
    device.close()


def device(h: int) -> VirtualDevice:
    """The virtual device of the open handle ``h``: its robot, scene, pose, history, preview.

    Raises:
        Error: ``INVALID_ID`` for a handle that is not open (keep the device before ``Close``
            to read it afterwards).
    """
    try:
        return lookup(h)
    except Refusal as r:
        raise Error("device", r.code, r.message) from None


def clock(h: int) -> VirtualClock:
    """The virtual clock of the open handle ``h`` (set its ``time_scale``, ``advance`` it).

    Raises:
        Error: ``INVALID_ID`` for a handle that is not open.
    """
    try:
        return lookup(h).clock
    except Refusal as r:
        raise Error("clock", r.code, r.message) from None
