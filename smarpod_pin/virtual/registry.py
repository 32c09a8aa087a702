"""Locators and handles of the virtual controller: which robot a locator opens, which device a handle is.

What a locator opens comes from three places, each over the next, key by key:

1. :func:`configure` (Python): a robot (a :class:`smarpod_pin.SmarPod`), a scene, a time
   scale, a model code;
2. the configuration file (:mod:`smarpod_pin.virtual.config`): the one given to
   :func:`use_config`, else the one the environment variable ``SMARPOD_PIN_CONFIG`` names;
3. the built-in defaults: the packaged nominal geometry, no scene, real time, any model code.

Without a configuration file, or with one that has no ``[locators]`` table, every
well-formed locator (:func:`~smarpod_pin.virtual.config.locator_problem`: ``"sim:"``, an
existing script's ``"usb:ix:0"``...) opens; an ill-formed one answers
``INVALID_SYSTEM_LOCATOR``. With a ``[locators]`` table only its locators and those given to
:func:`configure` exist; any other answers ``NO_SYSTEMS_FOUND``. A bad configuration file
answers ``SYSTEM_CONFIGURATION`` (and is printed once on stderr).

Robots are built once per geometry and scene and shared by the devices that open them (a
robot is thread-safe); each ``Open`` is still a device of its own.
"""

from __future__ import annotations

import os
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._validate import integer
from ..exceptions import ArgumentTypeError, ConfigFileError
from ..geometry import Geometry
from ..robot import SmarPod
from ..scene import Scene
from .clocks import VirtualClock
from .codes import Error, ErrorCode, Refusal
from .config import ENV_VAR, MAX_MODEL, NO_CONFIG, Config, Settings, locator_problem, read_config
from .devices import VirtualDevice

#: The locator ``FindSystems`` lists when nothing restricts the locators.
SIM_LOCATOR: str = "sim:"
#: Model code of the virtual SmarPod (``GetModels``); not a vendor code. ``Open`` takes any model
#: code unless the locator was configured with one (:func:`configure`, the configuration file).
VIRTUAL_MODEL: int = 11525

__all__ = ["SIM_LOCATOR", "VIRTUAL_MODEL", "clock", "config_error", "configure", "current_config", "device",
           "handles", "unconfigure", "use_config"]


@dataclass(frozen=True)
class Binding:
    """What :func:`configure` gave a locator (``None``: not given, the configuration's).

    Attributes:
        locator: The locator.
        robot: The robot, with its scene (:func:`configure` applies a scene given with it).
        scene: The scene, given without a robot (applied to the configuration's robot).
        time_scale: The devices' clock ``time_scale`` (real s per virtual s) when opened.
        model: The model code ``Open`` must be given.
    """

    locator: str
    robot: SmarPod | None = None
    scene: Scene | None = None
    time_scale: float | None = None
    model: int | None = None


@dataclass(frozen=True)
class Resolved:
    """What ``Open`` of a locator gets: the robot (with its scene), the clock's scale, the model code."""

    robot: SmarPod
    time_scale: float
    model: int | None


_lock = threading.Lock()  # the tables below; never held while a file is read or a robot built
_bindings: dict[str, Binding] = {}
_devices: dict[int, VirtualDevice] = {}
_next_handle = 0
# (id(geometry), id(scene)) -> (robot, geometry, scene): the robots built, their keys kept alive
_robots: dict[tuple[int, int], tuple[SmarPod, Any, Any]] = {}
_explicit: Config | None = None  # use_config's
_read: tuple[str, Config] | None = None  # the environment's file and what it gave
_printed: set[str] = set()
_last_error: str = ""
_nominal: SmarPod | None = None
_nominal_lock = threading.Lock()


def _locator(value: Any) -> str:
    problem = locator_problem(value)
    if problem is not None:
        raise ArgumentTypeError("locator", value, f'a locator such as "sim:" or "usb:ix:0" ({problem})')
    return value


def _refuse_locator(value: Any) -> None:
    problem = locator_problem(value)
    if problem is not None:
        raise Refusal(ErrorCode.INVALID_SYSTEM_LOCATOR, problem)


# -- the configuration file ----------------------------------------------------------------------
def use_config(path: str | Path | None) -> Config:
    """Use the configuration file ``path`` from now on, whatever ``SMARPOD_PIN_CONFIG`` says.

    ``None``: go back to the environment variable. Devices already open keep what they were
    opened with. (``smarpod-pin serve --config FILE`` calls this.)

    Returns:
        The configuration read (:data:`~smarpod_pin.virtual.config.NO_CONFIG` for ``None``
        with the variable unset).

    Raises:
        ConfigFileError: a bad file (the configuration in use does not change).
    """
    global _explicit
    cfg = None if path is None else read_config(path)
    with _lock:
        _explicit = cfg
        _robots.clear()
    return current_config() if cfg is None else cfg


def current_config() -> Config:
    """The configuration in use: :func:`use_config`'s, else the file ``SMARPOD_PIN_CONFIG`` names.

    The file is read once while it is good, and again at every call while it is bad.

    Raises:
        Error: ``SYSTEM_CONFIGURATION`` for a bad file, its message naming the file, the key or
            line and what is wrong (also printed once on stderr).
    """
    try:
        return _config()
    except Refusal as r:
        raise Error("current_config", r.code, r.message) from None


def config_error() -> str:
    """The message of the last bad configuration file met (``""``: none since the last good one)."""
    with _lock:
        return _last_error


def _config() -> Config:
    """:func:`current_config` for the interface: a bad file is a refusal (``SYSTEM_CONFIGURATION``)."""
    global _read, _last_error
    source = os.environ.get(ENV_VAR, "")
    with _lock:
        if _explicit is not None:
            return _explicit
        if not source:
            _last_error = ""
            return NO_CONFIG
        if _read is not None and _read[0] == source:
            return _read[1]
    try:
        cfg = read_config(source)
    except ConfigFileError as exc:
        message = f"{ENV_VAR}={source}: {exc}"
        with _lock:
            _last_error = message
            first = message not in _printed
            _printed.add(message)
        if first:
            print(f"smarpod_pin.virtual: {message}", file=sys.stderr, flush=True)
        raise Refusal(ErrorCode.SYSTEM_CONFIGURATION, message) from None
    with _lock:
        if _read is None or _read[0] != source:
            _read, _last_error = (source, cfg), ""
            _robots.clear()
        return _read[1]


def _build(settings: Settings) -> SmarPod:
    """The robot of ``settings`` (nominal geometry, no scene where not set), built once."""
    geometry = settings.geometry if settings.geometry is not None else Geometry.nominal()
    key = (id(geometry), id(settings.scene))
    with _lock:
        hit = _robots.get(key)
    if hit is not None:
        return hit[0]
    robot = SmarPod(geometry) if geometry is not Geometry.nominal() else _shared_nominal()
    if settings.scene is not None and len(settings.scene):
        robot = robot.with_scene(settings.scene)
    with _lock:
        return _robots.setdefault(key, (robot, geometry, settings.scene))[0]


def _shared_nominal() -> SmarPod:
    """The packaged nominal robot, built once and shared (a robot is thread-safe)."""
    global _nominal
    with _nominal_lock:
        if _nominal is None:
            _nominal = SmarPod.nominal()
        return _nominal


def _forget(b: Binding | None) -> None:
    """Drop the robots built for the scene of binding ``b`` (``_lock`` held)."""
    if b is not None and b.scene is not None:
        for key in [k for k in _robots if k[1] == id(b.scene)]:
            del _robots[key]


def _no_system(cfg: Config, locator: str) -> Refusal:
    """``NO_SYSTEMS_FOUND``: ``locator`` is not among the locators ``cfg`` lists."""
    return Refusal(ErrorCode.NO_SYSTEMS_FOUND, f"no virtual system at {locator!r}: the configuration "
                   f"{cfg.path} lists {', '.join(map(repr, cfg.listed or ()))}")


def _lookup_settings(locator: str) -> tuple[Config, Binding | None, Settings]:
    """The configuration, the binding and the file's settings of ``locator``, or a refusal
    (``NO_SYSTEMS_FOUND``, ``SYSTEM_CONFIGURATION``)."""
    cfg = _config()
    with _lock:
        b = _bindings.get(locator)
    s = cfg.settings(locator)
    if s is None:
        if b is None:
            raise _no_system(cfg, locator)
        s = cfg.defaults
    return cfg, b, s


def _model(b: Binding | None, s: Settings) -> int | None:
    return b.model if b is not None and b.model is not None else s.model


def _resolve(locator: str) -> Resolved:
    """What ``Open`` of ``locator`` gets, or a refusal (``NO_SYSTEMS_FOUND``, ``SYSTEM_CONFIGURATION``)."""
    cfg, b, s = _lookup_settings(locator)
    if b is not None and b.robot is not None:
        robot = b.robot  # its scene applied already (configure)
    else:
        try:
            robot = _build(s if b is None or b.scene is None else Settings(s.geometry, b.scene))
        except Exception as exc:  # a geometry that does not assemble, a scene that clashes: no crash
            keys = " and ".join(s.keys[k] for k in ("geometry", "scene") if k in s.keys)
            where = f"{cfg.path} [{keys}]" if cfg.path is not None and keys else "the configuration"
            raise Refusal(ErrorCode.SYSTEM_CONFIGURATION, f"{where}: cannot build the robot of {locator!r}: "
                          f"{type(exc).__name__}: {exc}") from None
    scale = b.time_scale if b is not None and b.time_scale is not None else s.time_scale
    return Resolved(robot, 1.0 if scale is None else scale, _model(b, s))


def model_for(locator: str) -> int:
    """The model code to open ``locator`` with: its configured code, else :data:`VIRTUAL_MODEL`.

    Raises:
        Refusal: ``INVALID_SYSTEM_LOCATOR``, ``NO_SYSTEMS_FOUND``, ``SYSTEM_CONFIGURATION``.
    """
    _refuse_locator(locator)
    model = _model(*_lookup_settings(locator)[1:])
    return VIRTUAL_MODEL if model is None else model


# -- Python configuration ------------------------------------------------------------------------
def configure(
    locator: str,
    robot: SmarPod | None = None,
    scene: Scene | None = None,
    *,
    time_scale: float | None = None,
    model: int | None = None,
) -> None:
    """Bind ``locator`` to a robot and a scene for the devices opened with it from now on.

    What is given overrides the configuration file (:mod:`smarpod_pin.virtual.config`) for
    this locator; what is not (``None``) is the file's, else the built-in default. The locator
    exists from now on, even when the file lists others. Devices already open keep what they
    were opened with. :func:`unconfigure` undoes it.

    Args:
        locator: ``"sim:"``, ``"sim:NAME"``, or any other well-formed locator (e.g. an existing
            script's ``"usb:ix:0"``, so that the script runs unchanged).
        robot: A calibrated robot (:class:`smarpod_pin.SmarPod`), with its own scene unless
            ``scene`` is given; default the configuration's (the packaged nominal geometry).
        scene: Samples and obstacles (:class:`smarpod_pin.Scene`) applied to the robot
            (``robot.with_scene(scene)``); default the robot's own (given a robot), else the
            configuration's (none).
        time_scale: Real seconds per virtual second of the devices' clocks (``0``: on demand,
            for tests; :class:`~smarpod_pin.virtual.VirtualClock`); default the
            configuration's (1, real time).
        model: The model code ``Open`` must be given (else ``SYSTEM_CONFIGURATION``); default
            the configuration's (any).

    Raises:
        ArgumentTypeError: a bad locator, robot or scene. OutOfRangeError: a bad
            ``time_scale`` or ``model``.
    """
    loc = _locator(locator)
    if robot is not None and not isinstance(robot, SmarPod):
        raise ArgumentTypeError("robot", robot, "a smarpod_pin.SmarPod (SmarPod.nominal() or calibrated)")
    if scene is not None and not isinstance(scene, Scene):
        raise ArgumentTypeError("scene", scene, "a smarpod_pin.Scene")
    if robot is not None and scene is not None:
        robot, scene = robot.with_scene(scene), None
    scale = None if time_scale is None else VirtualClock(time_scale).time_scale  # checked
    code = None if model is None else integer("model", model, lo=0, hi=MAX_MODEL)
    with _lock:
        _forget(_bindings.pop(loc, None))  # re-inserted last: FindSystems lists in configuration order
        _bindings[loc] = Binding(loc, robot, scene, scale, code)


def unconfigure(locator: str | None = None) -> None:
    """Forget the binding of ``locator`` (``None``: of every locator). Open devices stay open."""
    loc = None if locator is None else _locator(locator)
    with _lock:
        for gone in list(_bindings) if loc is None else [loc]:
            _forget(_bindings.pop(gone, None))


# -- what the interface asks -----------------------------------------------------------------------
def locators() -> list[str]:
    """``FindSystems``: the configuration's locators (``"sim:"`` when it lists none), then those
    given to :func:`configure`, in order."""
    cfg = _config()
    with _lock:
        first = list(cfg.listed) if cfg.listed is not None else [SIM_LOCATOR]
        return first + [loc for loc in _bindings if loc not in first]


def _codes(cfg: Config) -> tuple[set[int], bool]:
    """The model codes configured (``cfg`` and :func:`configure`), and whether some locator takes any code."""
    with _lock:
        bound = list(_bindings.values())
    settings = cfg.all_settings()  # [defaults] without a [locators] table
    codes = {m for m in [*(b.model for b in bound), *(s.model for s in settings)] if m is not None}
    return codes, any(s.model is None for s in settings)


def models() -> list[int]:
    """``GetModels``: the virtual model code and every configured one, sorted."""
    codes, _ = _codes(_config())
    return sorted({VIRTUAL_MODEL, *codes})


def model_name(model: int) -> str | None:
    """``GetModelName``: a name for every code ``Open`` takes for some locator, else ``None``.

    :data:`VIRTUAL_MODEL` and the codes a locator takes whatever its model (no ``model``
    configured) are named by the default geometry; a configured code by its locator's geometry.
    """
    cfg = _config()
    codes, any_code = _codes(cfg)
    if model in codes:
        with _lock:
            bound = [b for b in _bindings.values() if b.model == model]
        if bound:
            b = bound[0]
            name = b.robot.geometry.name if b.robot is not None else _geometry(cfg.settings(b.locator)).name
            return f"{name} (virtual, smarpod_pin, {b.locator})"
        for loc, s in (cfg.locators or {"": cfg.defaults}).items():
            if s.model == model:
                return f"{_geometry(s).name} (virtual, smarpod_pin{', ' + loc if loc else ''})"
    if model == VIRTUAL_MODEL or any_code:
        return f"{_geometry(cfg.defaults).name} (virtual, smarpod_pin)"
    return None


def _geometry(s: Settings | None) -> Geometry:
    return s.geometry if s is not None and s.geometry is not None else Geometry.nominal()


def set_model(model: int, locator: str) -> None:
    """``ConfigureController``: the model code ``locator`` opens with from now on."""
    _refuse_locator(locator)
    cfg = _config()
    with _lock:
        b = _bindings.get(locator)
        if b is None and cfg.settings(locator) is None:
            raise _no_system(cfg, locator)
        b = b or Binding(locator)
        _bindings[locator] = Binding(locator, b.robot, b.scene, b.time_scale, model)


def open_device(model: int, locator: str) -> int:
    """``Open``: a new device for ``locator``; its handle."""
    global _next_handle
    _refuse_locator(locator)
    r = _resolve(locator)
    if r.model is not None and model != r.model:
        raise Refusal(ErrorCode.SYSTEM_CONFIGURATION, f"{locator!r} is configured for model {r.model}, "
                      f"not {model}")
    # the first calls of a move, made here so that no call a client times pays for them
    VirtualDevice(-1, locator, model, r.robot, VirtualClock(0.0)).warm_up()
    with _lock:
        handle = _next_handle
        _next_handle += 1
    device = VirtualDevice(handle, locator, model, r.robot, VirtualClock(r.time_scale))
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
