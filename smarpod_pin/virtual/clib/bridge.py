"""The Python side of ``libsmarpod.so.1``: each C function, translated onto the virtual controller.

The library calls these functions with the C arguments as cffi gives them (integers, floats
and pointers). Each one reads its inputs (a ``NULL`` pointer is ``SMARPOD_INVALID_PARAMETER_ERROR``
before anything is done), calls the virtual controller's function of the same name, and
writes its outputs only when the call succeeded. It returns the status: ``0``, the
:class:`~smarpod_pin.virtual.smarpod.Error`'s code, or ``SMARPOD_OTHER_ERROR`` (1) for any
other exception. No exception leaves: the host program only ever sees a status.

Messages: the first time an error with a given text happens, ``libsmarpod.so.1: `` and the
error (function, code name, code, every reason) are printed on stderr, one line; the same
text again is not repeated (a polling loop does not flood the log). ``Smarpod_GetStatusInfo``
gives the fixed text of a code (a static string); the reasons are only on stderr.

Strings handed out (``GetStatusInfo``, ``GetModelName``) are allocated once per distinct
text and never freed, as static strings are.

The deprecated functions: ``Smarpod_InitSystems`` checks its arguments and succeeds (a
virtual controller has nothing to initialise), ``Smarpod_Initialize`` answers
``SMARPOD_FEATURE_UNAVAILABLE_ERROR`` (use ``Smarpod_Open``), ``Smarpod_ReleaseAll`` closes
every handle opened through the library.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable
from typing import Any

from .. import registry, smarpod
from ..codes import ErrorCode
from . import api

#: Most distinct error texts printed on stderr (then no more are).
MAX_MESSAGES: int = 1000
#: Most distinct strings kept for ``GetStatusInfo`` / ``GetModelName`` (then a generic one).
MAX_STRINGS: int = 10000

_OK = int(ErrorCode.OK)
_OTHER = int(ErrorCode.OTHER)
_BAD = int(ErrorCode.INVALID_PARAMETER)
_BUFFER = int(ErrorCode.QUERYBUFFER_SIZE)

_lock = threading.Lock()
_printed: set[str] = set()
_strings: dict[str, Any] = {}
_opened: set[int] = set()


class _BadArgumentError(Exception):
    """A bad pointer or buffer argument (``SMARPOD_INVALID_PARAMETER_ERROR``)."""


def _say(text: str) -> None:
    """Print ``text`` on stderr once (the first :data:`MAX_MESSAGES` distinct texts)."""
    with _lock:
        if text in _printed or len(_printed) >= MAX_MESSAGES:
            return
        _printed.add(text)
    with contextlib.suppress(Exception):  # a closed stderr must not turn a status into a crash
        print(f"libsmarpod.so.1: {text}", file=sys.stderr, flush=True)


class Bridge:
    """The C functions of one loaded library, bound to its cffi ``ffi``.

    Args:
        ffi: The embedded module's ``ffi`` (pointers, strings, ``NULL``).
    """

    def __init__(self, ffi: Any) -> None:
        self.ffi = ffi
        self.null = ffi.NULL

    # -- helpers -------------------------------------------------------------------------------
    def _need(self, name: str, *pointers: Any) -> None:
        for p in pointers:
            if p == self.null:
                raise _BadArgumentError(f"{name} is NULL")

    def _static(self, text: str) -> Any:
        """A ``char[]`` holding ``text``, allocated once and kept for the life of the process."""
        with _lock:
            s = _strings.get(text)
            if s is None:
                if len(_strings) >= MAX_STRINGS:
                    text = "(smarpod_pin: too many distinct strings)"
                    s = _strings.get(text)
                if s is None:
                    s = self.ffi.new("char[]", text.encode("ascii", "replace"))
                    _strings[text] = s
            return s

    def _read_text(self, p: Any, limit: int) -> str:
        """A C string of at most ``limit`` characters read from ``p`` (one more if longer: refused later)."""
        return self.ffi.string(p, limit + 1).decode("latin-1")

    def _write_text(self, text: str, buf: Any, size: Any) -> int:
        """``text`` with its ``NUL`` into ``buf`` of ``*size`` bytes; ``*size`` = bytes needed."""
        self._need("ioBufferSize", size)
        data = text.encode("ascii", "replace") + b"\0"
        have = size[0]
        size[0] = len(data)
        if len(data) > have:
            return _BUFFER
        self._need("buffer", buf)
        self.ffi.memmove(buf, data, len(data))
        return _OK

    @staticmethod
    def _pose(p: Any) -> smarpod.Pose:
        return smarpod.Pose(p.positionX, p.positionY, p.positionZ, p.rotationX, p.rotationY, p.rotationZ)

    @staticmethod
    def _put_pose(out: Any, pose: smarpod.Pose) -> None:
        out.positionX, out.positionY, out.positionZ = pose.positionX, pose.positionY, pose.positionZ
        out.rotationX, out.rotationY, out.rotationZ = pose.rotationX, pose.rotationY, pose.rotationZ

    @staticmethod
    def _forward(name: str) -> Callable[..., int]:
        """The C function of a ``smarpod`` function ``name`` whose parameters are no pointers (a
        handle, codes, numbers): its arguments passed on as they are, ``SMARPOD_OK`` once it returns."""
        fn = getattr(smarpod, name)

        def forward(*args: Any) -> int:
            fn(*args)
            return _OK

        return forward

    # -- the functions (C name less "Smarpod_"; those without pointers are forwarded) --------------
    def GetDLLVersion(self, major: Any, minor: Any, update: Any) -> int:
        self._need("major, minor or update", major, minor, update)
        v = smarpod.GetDLLVersion()
        major[0], minor[0], update[0] = v
        return _OK

    def GetStatusInfo(self, status: int, info: Any) -> int:
        self._need("statusInfo", info)
        info[0] = self._static(smarpod.GetStatusInfo(status))
        return _OK

    def GetModels(self, models: Any, size: Any) -> int:
        self._need("ioListSize", size)
        codes = smarpod.GetModels()
        have = size[0]
        size[0] = len(codes)
        if len(codes) > have:
            return _BUFFER
        self._need("modelList", models)
        for k, c in enumerate(codes):
            models[k] = c
        return _OK

    def GetModelName(self, model: int, name: Any) -> int:
        self._need("name", name)
        name[0] = self._static(smarpod.GetModelName(model))
        return _OK

    def Open(self, handle: Any, model: int, locator: Any, options: Any) -> int:
        self._need("smarpodId or locator", handle, locator)
        h = smarpod.Open(model, self._read_text(locator, api.MAX_LOCATOR))
        with _lock:
            _opened.add(h)
        handle[0] = h
        return _OK

    def Close(self, h: int) -> int:
        smarpod.Close(h)
        with _lock:
            _opened.discard(h)
        return _OK

    def FindSystems(self, options: Any, systems: Any, size: Any) -> int:
        opts = "" if options == self.null else self._read_text(options, api.LOCATOR_BUFFER)
        return self._write_text(smarpod.FindSystems(opts), systems, size)

    def GetSystemLocator(self, h: int, locator: Any, size: Any) -> int:
        return self._write_text(smarpod.GetSystemLocator(h), locator, size)

    def ConfigureController(self, model: int, locator: Any, options: Any) -> int:
        self._need("locator", locator)
        smarpod.ConfigureController(model, self._read_text(locator, api.MAX_LOCATOR))
        return _OK

    def _get(self, name: str, out: Any, getter: Callable[..., Any], *args: Any) -> int:
        """``*out = getter(*args)`` (``out``, the parameter ``name``, checked first)."""
        self._need(name, out)
        out[0] = getter(*args)
        return _OK

    def Get_ui(self, h: int, prop: int, out: Any) -> int:
        return self._get("value", out, smarpod.Get_ui, h, prop)

    def Get_i(self, h: int, prop: int, out: Any) -> int:
        return self._get("value", out, smarpod.Get_i, h, prop)

    def Get_d(self, h: int, prop: int, out: Any) -> int:
        return self._get("value", out, smarpod.Get_d, h, prop)

    def GetSensorMode(self, h: int, mode: Any) -> int:
        return self._get("mode", mode, smarpod.GetSensorMode, h)

    def GetMaxFrequency(self, h: int, hz: Any) -> int:
        return self._get("frequency", hz, smarpod.GetMaxFrequency, h)

    def GetSpeed(self, h: int, control: Any, speed: Any) -> int:
        self._need("speedControl or speed", control, speed)
        control[0], speed[0] = smarpod.GetSpeed(h)
        return _OK

    def GetAcceleration(self, h: int, control: Any, accel: Any) -> int:
        self._need("accelControl or acceleration", control, accel)
        control[0], accel[0] = smarpod.GetAcceleration(h)
        return _OK

    def IsReferenced(self, h: int, out: Any) -> int:
        self._need("referenced", out)
        out[0] = int(smarpod.IsReferenced(h))
        return _OK

    def SetPivot(self, h: int, pivot: Any) -> int:
        self._need("pivot", pivot)
        smarpod.SetPivot(h, [pivot[0], pivot[1], pivot[2]])
        return _OK

    def GetPivot(self, h: int, pivot: Any) -> int:
        self._need("pivot", pivot)
        pivot[0], pivot[1], pivot[2] = smarpod.GetPivot(h)
        return _OK

    def IsPoseReachable(self, h: int, pose: Any, out: Any) -> int:
        self._need("pose or reachable", pose, out)
        out[0] = int(smarpod.IsPoseReachable(h, self._pose(pose)))
        return _OK

    def GetPose(self, h: int, out: Any) -> int:
        self._need("pose", out)
        self._put_pose(out, smarpod.GetPose(h))
        return _OK

    def GetMoveStatus(self, h: int, out: Any) -> int:
        return self._get("status", out, smarpod.GetMoveStatus, h)

    def Move(self, h: int, pose: Any, hold: int, wait: int) -> int:
        self._need("pose", pose)
        smarpod.Move(h, self._pose(pose), hold, 1 if wait else 0)
        return _OK

    def SetCoordinateSystem(self, h: int, pose: Any) -> int:
        self._need("csys", pose)
        smarpod.SetCoordinateSystem(h, self._pose(pose))
        return _OK

    def GetCoordinateSystem(self, h: int, out: Any) -> int:
        self._need("csys", out)
        self._put_pose(out, smarpod.GetCoordinateSystem(h))
        return _OK

    def GetAxesOrientation(self, h: int, rx: Any, ry: Any, rz: Any) -> int:
        self._need("rx, ry or rz", rx, ry, rz)
        rx[0], ry[0], rz[0] = smarpod.GetAxesOrientation(h)
        return _OK

    def InitSystems(self, systems: Any, count: int) -> int:
        if count > 0 and systems == self.null:
            raise _BadArgumentError("initList is NULL")
        if count > api.MAX_ID + 1:
            raise _BadArgumentError(f"initListSize must be at most {api.MAX_ID + 1}, got {count}")
        return _OK

    def Initialize(self, h: int, model: int, system: int) -> int:
        raise smarpod.Error("Initialize", ErrorCode.FEATURE_UNAVAILABLE,
                            "the deprecated Smarpod_Initialize is not supported: use Smarpod_Open")

    def ReleaseAll(self) -> int:
        with _lock:
            handles = sorted(_opened)
            _opened.clear()
        for h in handles:
            with contextlib.suppress(smarpod.Error):  # closed already by another way
                smarpod.Close(h)
        return _OK

    # -- every call ----------------------------------------------------------------------------
    def function(self, f: api.Function) -> Callable[..., int]:
        """The Python side of ``f``: its method here, else (no pointer parameter) :meth:`_forward`."""
        short = f.name.removeprefix("Smarpod_")
        method = getattr(self, short, None)
        if method is not None:
            return method
        if any(ctype.endswith("*") for ctype, _ in f.params):
            raise TypeError(f"{f.name} takes pointers: the bridge needs a method {short} for it")
        return self._forward(short)

    def call(self, name: str, fn: Callable[..., int]) -> Callable[..., int]:
        """``fn`` as the C function ``name``: its status, whatever it raises."""

        def c_function(*args: Any) -> int:
            try:
                return fn(*args)
            except smarpod.Error as e:
                if e.code == ErrorCode.SYSTEM_CONFIGURATION and e.message == registry.config_error():
                    return int(e.code)  # a bad configuration file: the registry printed it once
                _say(f"{name}: {ErrorCode(e.code).name if e.code in ErrorCode._value2member_map_ else e.code}"
                     f" ({e.code}){': ' + e.message if e.message else ''}")
                return int(e.code) if 0 < int(e.code) <= 0xFFFF_FFFF else _OTHER
            except _BadArgumentError as e:
                _say(f"{name}: INVALID_PARAMETER ({_BAD}): {e}")
                return _BAD
            except BaseException as e:  # nothing may reach the C caller
                _say(f"{name}: OTHER ({_OTHER}): {type(e).__name__}: {e}")
                return _OTHER

        c_function.__name__ = name
        return c_function


def bind(ffi: Any, lib: Any, version: str) -> Bridge:
    """Attach every function of :data:`~smarpod_pin.virtual.clib.api.FUNCTIONS` to the library's
    ``extern "Python"`` declarations (called once by the library's start-up code).

    Args:
        ffi: The embedded module's ``ffi``.
        lib: Its ``lib`` (unused: the exported functions are C).
        version: The smarpod-pin version the library was built with (a different one imported
            here is reported on stderr, once).
    """
    from ... import __version__

    if version != __version__:
        _say(f"built with smarpod-pin {version}, running with {__version__}: rebuild it "
             "(smarpod-pin virtual-lib)")
    bridge = Bridge(ffi)
    for f in api.FUNCTIONS:
        ffi.def_extern(name=api.PY_PREFIX + f.name, error=_OTHER)(bridge.call(f.name, bridge.function(f)))
    return bridge


__all__ = ["MAX_MESSAGES", "MAX_STRINGS", "Bridge", "bind"]
