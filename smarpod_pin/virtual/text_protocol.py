r"""The SmarPod controller's ASCII text protocol, answered by the virtual devices.

The controller answers a line-based protocol on a TCP port (2000 in the public EPICS set-up);
``smarpod-pin serve`` (:mod:`smarpod_pin.virtual.server`) speaks it over TCP, and this module
parses one line, runs it through :mod:`smarpod_pin.virtual.smarpod` (one implementation: the
same devices, moves and refusals as the Python interface and the C library) and formats the
reply. It does no input or output itself.

**Lines.** One command a line. A line ends at LF, CR or CR LF; empty lines are ignored (no
reply). Replies end in LF, or CR LF after ``%set lineend-format 0`` (``1``: LF again), per
connection. A command word is matched without regard to case; arguments are separated by
spaces or tabs.

**Replies.** A command that does something answers ``!0``, or ``!N`` with ``N`` an error code
(:class:`~smarpod_pin.virtual.codes.ErrorCode`: the device's refusal, e.g. ``!550`` before
referencing, ``!551`` for an unreachable pose). A query answers its values separated by single
spaces, or ``!N``. A line that is not a command of this table answers ``!8``
(``FEATURE_UNAVAILABLE``); a command with bad arguments (their count, a number that is not
one, a value out of range, non-ASCII text, a line over :data:`MAX_LINE` characters) ``!4``
(``INVALID_PARAMETER``). The connection stays open.

**Numbers and units.** Positions [m], angles [deg], speeds [m/s], accelerations [m/s^2],
frequencies [Hz]. A length (a position or a pivot coordinate) written with a trailing ``m`` is
in millimetres (``1.5m`` is 1.5e-3 m); ``m`` anywhere else is refused (``!4``). A number is
``[+-]digits[.digits][e[+-]digits]`` (no ``nan``, ``inf``, ``0x``, ``_``); an integer argument
takes integer digits (or a number with a zero fraction, ``8000.0``). Numbers are written in
the automatic format of ``%set number-format 0`` (the default here): the shortest decimal text
that reads back to the same double, fixed or scientific as it is shortest (``0.001``,
``1e-05``, ``-0.5``); integers as integers.

============================  ===================================================================
command                       reply / effect
============================  ===================================================================
``pos?``                      ``x y z rx ry rz`` [m, deg] (``GetPose``)
``mov x y z rx ry rz``        ``!0`` once accepted: a move that does not wait (``Move`` with hold
                              0); poll ``mst?`` for its end
``rea? x y z rx ry rz``       ``1`` or ``0`` (``IsPoseReachable``)
``piv?`` / ``piv x y z``      the pivot [m] / set it (``GetPivot``, ``SetPivot``)
``pvm?`` / ``pvm N``          pivot mode, 0 relative, 1 fixed (``PIVOT_MODE``)
``mst?``                      move status: 0 stopped, 1 holding, 2 moving, 3 calibrating,
                              4 referencing, 5 standby (``GetMoveStatus``)
``stop``                      ``!0`` (``Stop``)
``ref`` / ``ref?``            reference, ``!0`` when done / ``1`` or ``0`` (``IsReferenced``)
``cal``                       calibrate the sensors, ``!0`` when done (``Calibrate``)
``sen?`` / ``sen N``          sensor mode, 0 disabled, 1 enabled, 2 power save
``frq?`` / ``frq HZ``         largest closed-loop frequency [Hz]
``vel?`` / ``vel V``          speed [m/s]; ``0``: speed control off (full speed)
``acc?`` / ``acc A``          acceleration [m/s^2]; ``0``: acceleration control off
``%unit?`` / ``%unit N``      the unit this connection drives (``u0``, ``u1``...) / select one
``%code? N``                  the text of error code ``N`` (``GetStatusInfo``)
``%echo TEXT``                ``TEXT``, as sent (clients synchronise with it)
``%info version``             ``Versions:`` and three indented lines
``%info status``              ``Status: ready`` and eight lines (``System Time``, network counts,
                              addresses...)
``%info units``               ``units:`` and a line per unit, ``(active)`` after this connection's
``%set lineend-format N``     ``0`` CR LF, ``1`` LF
``%set number-format N``      ``0`` automatic (the only format documented publicly; others ``!4``)
============================  ===================================================================

Choices where the controller's behaviour is not public (each tested):

- ``ref`` and ``cal`` answer when done (seconds), and the connection is served meanwhile: a
  ``%echo`` sent after ``ref`` is answered first, as the public EPICS protocol file expects (it
  sends ``ref`` then ``%echo (Reference response)`` and reads the echo before ``!0``). Every
  other command is answered in order.
- ``mov`` does not wait for the arrival (the EPICS file expects ``!0`` at once and polls
  ``mst?``); it holds 0 ms after arrival. A ``mov`` during a move overrides it.
- ``vel 0`` / ``acc 0`` turn speed / acceleration control off (the speed set is kept), ``vel?``
  answers ``0`` while it is off; a positive value turns it on at that value.
- ``%info`` values the virtual controller does not have: temperature and CPU load ``0.00``,
  serial IO zero, ``Low-Level: 0``. The version lines keep the format's words, with this
  package's name and version (``SmarAct Embedded Controller virtual smarpod_pin 0.1.0``, ``MCS
  library none``, ``SmarPod library: 1.11.0``, the interface version mirrored).
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from .. import __version__
from . import smarpod
from .codes import API_VERSION, ErrorCode, Property, Refusal

#: The controller's TCP port (the public EPICS set-up's).
DEFAULT_PORT: int = 2000
#: Longest line [characters] (without its end); a longer one is answered ``!4`` and dropped.
MAX_LINE: int = 1024
#: ``%set lineend-format N``: the line end of the replies.
LINE_ENDS: dict[int, str] = {0: "\r\n", 1: "\n"}
#: ``%set number-format N`` values understood: ``0``, automatic fixed/scientific.
NUMBER_FORMATS: tuple[int, ...] = (0,)

_log = logging.getLogger(__name__)
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_ANSWER_NOW, _IN_THREAD, _DEFERRED = "now", "thread", "deferred"


@dataclass(frozen=True)
class Unit:
    """A SmarPod unit of the server: a virtual device opened once, shared by every connection.

    Attributes:
        index: Its number (``u0``, ``u1``...: the order of ``FindSystems``).
        locator: The locator it was opened with.
        model: The model code it was opened with.
        handle: Its handle in :mod:`smarpod_pin.virtual.smarpod`.
    """

    index: int
    locator: str
    model: int
    handle: int


@dataclass
class Session:
    """One connection's state: its unit, its line end, its number format, its peer's address."""

    unit: int = 0
    line_end: str = "\n"
    number_format: int = 0
    peer: str = ""


class Host(Protocol):
    """What a command needs from the server: the units and the ``%info status`` lines."""

    @property
    def units(self) -> Sequence[Unit]: ...

    def status_lines(self, session: Session) -> list[str]: ...


@dataclass(frozen=True)
class Call:
    """A line, ready to run.

    Attributes:
        word: The command word (lower case; ``""`` for an empty line, which gets no reply).
        mode: ``"now"`` (quick: may run on the event loop), ``"thread"`` (may take
            milliseconds: checks a path, a reachability) or ``"deferred"`` (takes seconds:
            ``ref``, ``cal``; the connection is served meanwhile and the reply comes when done).
        run: Runs the command; the reply's lines (no line ends). Never raises.
    """

    word: str
    mode: str
    run: Callable[[], list[str]]


# -- numbers ------------------------------------------------------------------------------------
def format_number(value: float | int, number_format: int = 0) -> str:
    """``value`` as the protocol writes it: an integer as one, a float in the automatic format
    (the shortest text that reads back to the same double, ``repr``)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    v = float(value)
    if v == 0.0:
        return "0"  # also -0.0
    if v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    return repr(v)


def parse_number(token: str, *, length: bool = False) -> float:
    """A number token [SI]; with ``length``, a trailing ``m`` means millimetres.

    Raises:
        Refusal: ``INVALID_PARAMETER`` for anything else (``nan``, ``inf``, a float overflow).
    """
    text = token
    scale = 1.0
    if length and text.endswith("m"):
        text, scale = text[:-1], 1e-3
    if _NUMBER.fullmatch(text) is None:
        unit = " (a trailing m means mm)" if length else ""
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"not a number{unit}: {token!r}")
    v = float(text) * scale
    if not math.isfinite(v):
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"number out of range: {token!r}")
    return v


def parse_integer(token: str) -> int:
    """An integer token (``8000`` or ``8000.0``).

    Raises:
        Refusal: ``INVALID_PARAMETER`` for anything else.
    """
    v = parse_number(token)
    if not v.is_integer():
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"not an integer: {token!r}")
    return int(v)


def _count(args: list[str], n: int, usage: str) -> None:
    if len(args) != n:
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"{usage}: expected {n} argument{'s' * (n != 1)}, "
                      f"got {len(args)}")


def _pose(args: list[str], usage: str) -> smarpod.Pose:
    _count(args, 6, usage)
    xyz = [parse_number(t, length=True) for t in args[:3]]
    angles = [parse_number(t) for t in args[3:]]
    return smarpod.Pose(*xyz, *angles)


# -- the commands --------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Line:
    """One parsed line in the context it runs in."""

    args: list[str]
    rest: str  # the text after the command word, leading blanks removed
    session: Session
    host: Host
    h: int  # the handle of the session's unit when the line came (a deferred call keeps it)

    def numbers(self, *values: float | int) -> list[str]:
        return [" ".join(format_number(v, self.session.number_format) for v in values)]


_OK = ["!0"]


def _pos(c: _Line) -> list[str]:
    _count(c.args, 0, "pos?")
    p = smarpod.GetPose(c.h)
    return c.numbers(p.positionX, p.positionY, p.positionZ, p.rotationX, p.rotationY, p.rotationZ)


def _mov(c: _Line) -> list[str]:
    smarpod.Move(c.h, _pose(c.args, "mov x y z rx ry rz"), 0, False)
    return _OK


def _rea(c: _Line) -> list[str]:
    return c.numbers(int(smarpod.IsPoseReachable(c.h, _pose(c.args, "rea? x y z rx ry rz"))))


def _piv_query(c: _Line) -> list[str]:
    _count(c.args, 0, "piv?")
    return c.numbers(*smarpod.GetPivot(c.h))


def _piv(c: _Line) -> list[str]:
    _count(c.args, 3, "piv x y z")
    smarpod.SetPivot(c.h, [parse_number(t, length=True) for t in c.args])
    return _OK


def _pvm(c: _Line) -> list[str]:
    _count(c.args, 1, "pvm N")
    smarpod.Set_ui(c.h, Property.PIVOT_MODE, parse_integer(c.args[0]))  # the device checks 0 or 1
    return _OK


def _query(fn: Callable[[int], float | int], usage: str) -> Callable[[_Line], list[str]]:
    """A query without arguments: the one value ``fn(handle)`` (a ``bool`` written ``1`` or ``0``)."""
    def run(c: _Line) -> list[str]:
        _count(c.args, 0, usage)
        return c.numbers(fn(c.h))

    return run


def _command(fn: Callable[[int], object], usage: str) -> Callable[[_Line], list[str]]:
    def run(c: _Line) -> list[str]:
        _count(c.args, 0, usage)
        fn(c.h)
        return _OK

    return run


def _setter(fn: Callable[[int, int], object], usage: str) -> Callable[[_Line], list[str]]:
    def run(c: _Line) -> list[str]:
        _count(c.args, 1, usage)
        value = parse_integer(c.args[0])
        if value < 0:
            raise Refusal(ErrorCode.INVALID_PARAMETER, f"{usage}: must be >= 0, got {value}")
        fn(c.h, value)
        return _OK

    return run


def _controlled(get: Callable[[int], tuple[int, float]], usage: str) -> Callable[[_Line], list[str]]:
    """``vel?`` / ``acc?``: the value set with control on, ``0`` with it off."""
    def run(c: _Line) -> list[str]:
        _count(c.args, 0, usage)
        on, value = get(c.h)
        return c.numbers(value if on else 0)

    return run


def _control(get: Callable[[int], tuple[int, float]], set_: Callable[[int, int, float], object],
             usage: str) -> Callable[[_Line], list[str]]:
    """``vel V`` / ``acc A``: control on at ``V`` (> 0), or off (``0``, the value set kept)."""
    def run(c: _Line) -> list[str]:
        _count(c.args, 1, usage)
        value = parse_number(c.args[0])
        if value == 0.0:
            set_(c.h, 0, get(c.h)[1])
        else:
            set_(c.h, 1, value)
        return _OK

    return run


def _unit_query(c: _Line) -> list[str]:
    _count(c.args, 0, "%unit?")
    return c.numbers(c.session.unit)


def _unit(c: _Line) -> list[str]:
    _count(c.args, 1, "%unit N")
    n = parse_integer(c.args[0])
    if not 0 <= n < len(c.host.units):
        raise Refusal(ErrorCode.INVALID_PARAMETER, f"no unit {n}: units 0 to {len(c.host.units) - 1}")
    c.session.unit = n
    return _OK


def _code(c: _Line) -> list[str]:
    _count(c.args, 1, "%code? N")
    return [smarpod.GetStatusInfo(parse_integer(c.args[0]))]


def _echo(c: _Line) -> list[str]:
    return [c.rest]


def _info(c: _Line) -> list[str]:
    _count(c.args, 1, "%info version|status|units")
    topic = c.args[0].lower()
    if topic == "version":
        return ["Versions:", f"  SmarAct Embedded Controller virtual smarpod_pin {__version__}",
                "  MCS library none", "  SmarPod library: " + ".".join(map(str, API_VERSION))]
    if topic == "status":
        return c.host.status_lines(c.session)
    if topic == "units":
        return ["units:", *(f"  u{u.index}: smarpod #{u.index}: model {u.model}, locator {u.locator}"
                            + (" (active)" if u.index == c.session.unit else "") for u in c.host.units)]
    raise Refusal(ErrorCode.INVALID_PARAMETER, f"%info {c.args[0]!r}: expected version, status or units")


def _set(c: _Line) -> list[str]:
    _count(c.args, 2, "%set lineend-format|number-format N")
    what, n = c.args[0].lower(), parse_integer(c.args[1])
    if what == "lineend-format":
        if n not in LINE_ENDS:
            raise Refusal(ErrorCode.INVALID_PARAMETER, f"lineend-format {n}: 0 (CR LF) or 1 (LF)")
        c.session.line_end = LINE_ENDS[n]
        return _OK
    if what == "number-format":
        if n not in NUMBER_FORMATS:
            raise Refusal(ErrorCode.INVALID_PARAMETER, f"number-format {n}: only 0 (automatic)")
        c.session.number_format = n
        return _OK
    raise Refusal(ErrorCode.INVALID_PARAMETER,
                  f"%set {c.args[0]!r}: expected lineend-format or number-format")


#: Command word -> (how it runs, what it does).
COMMANDS: dict[str, tuple[str, Callable[[_Line], list[str]]]] = {
    "pos?": (_ANSWER_NOW, _pos),
    "mov": (_IN_THREAD, _mov),
    "rea?": (_IN_THREAD, _rea),
    "piv?": (_ANSWER_NOW, _piv_query),
    "piv": (_ANSWER_NOW, _piv),
    "pvm?": (_ANSWER_NOW, _query(lambda h: smarpod.Get_ui(h, Property.PIVOT_MODE), "pvm?")),
    "pvm": (_ANSWER_NOW, _pvm),
    "mst?": (_ANSWER_NOW, _query(smarpod.GetMoveStatus, "mst?")),
    "stop": (_ANSWER_NOW, _command(smarpod.Stop, "stop")),
    "ref": (_DEFERRED, _command(smarpod.FindReferenceMarks, "ref")),
    "ref?": (_ANSWER_NOW, _query(smarpod.IsReferenced, "ref?")),
    "cal": (_DEFERRED, _command(smarpod.Calibrate, "cal")),
    "sen?": (_ANSWER_NOW, _query(smarpod.GetSensorMode, "sen?")),
    "sen": (_ANSWER_NOW, _setter(smarpod.SetSensorMode, "sen N")),
    "frq?": (_ANSWER_NOW, _query(smarpod.GetMaxFrequency, "frq?")),
    "frq": (_ANSWER_NOW, _setter(smarpod.SetMaxFrequency, "frq HZ")),
    "vel?": (_ANSWER_NOW, _controlled(smarpod.GetSpeed, "vel?")),
    "vel": (_ANSWER_NOW, _control(smarpod.GetSpeed, smarpod.SetSpeed, "vel V")),
    "acc?": (_ANSWER_NOW, _controlled(smarpod.GetAcceleration, "acc?")),
    "acc": (_ANSWER_NOW, _control(smarpod.GetAcceleration, smarpod.SetAcceleration, "acc A")),
    "%unit?": (_ANSWER_NOW, _unit_query),
    "%unit": (_ANSWER_NOW, _unit),
    "%code?": (_ANSWER_NOW, _code),
    "%echo": (_ANSWER_NOW, _echo),
    "%info": (_ANSWER_NOW, _info),
    "%set": (_ANSWER_NOW, _set),
}


def _refused(code: int) -> Callable[[], list[str]]:
    return lambda: [f"!{int(code)}"]


def prepare(line: str, session: Session, host: Host) -> Call:
    """The :class:`Call` of one line (its end removed); bad syntax gives a call answering ``!N``."""
    if not line.isascii():
        return Call("", _ANSWER_NOW, _refused(ErrorCode.INVALID_PARAMETER))
    text = line.strip(" \t")
    if not text:
        return Call("", _ANSWER_NOW, lambda: [])
    head, _, tail = text.replace("\t", " ").partition(" ")
    word = head.lower()
    spec = COMMANDS.get(word)
    if spec is None:
        return Call(word, _ANSWER_NOW, _refused(ErrorCode.FEATURE_UNAVAILABLE))
    mode, fn = spec
    parsed = _Line(tail.split(), text[len(head):].lstrip(" \t"), session, host,
                   host.units[session.unit].handle)

    def run() -> list[str]:
        try:
            return fn(parsed)
        except Refusal as r:
            return [f"!{int(r.code)}"]
        except smarpod.Error as e:
            return [f"!{e.code}"]
        except Exception:  # a bug of ours must not end the connection, nor the server: logged
            _log.exception("%r failed", line)
            return [f"!{int(ErrorCode.OTHER)}"]

    return Call(word, mode, run)


def encode(lines: Sequence[str], session: Session) -> bytes:
    """The reply's bytes: each line with the session's line end."""
    end = session.line_end
    return "".join(line + end for line in lines).encode("ascii", "replace")


__all__ = [
    "COMMANDS",
    "DEFAULT_PORT",
    "LINE_ENDS",
    "MAX_LINE",
    "NUMBER_FORMATS",
    "Call",
    "Host",
    "Session",
    "Unit",
    "encode",
    "format_number",
    "parse_integer",
    "parse_number",
    "prepare",
]
