"""The C interface of ``libsmarpod.so.1``: every function's prototype, the pose struct, the constants.

These are the facts of the vendor's C header (API 1.11): each function returns a
``Smarpod_Status`` (an ``unsigned int``, ``SMARPOD_OK`` 0 or an error code), writes its results
through pointers, and takes the device handle (``unsigned int``) first where it has one.
:data:`FUNCTIONS` drives everything the library build writes: the header ``SmarPod.h``
(:func:`header`), the C functions it exports and the Python functions that answer them
(:mod:`smarpod_pin.virtual.clib.bridge` answers every entry).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..codes import API_VERSION, HOLDTIME_INFINITE, ErrorCode, MoveStatus
from ..smarpod import MAX_LOCATOR as _MAX_LOCATOR

#: The longest locator ``Smarpod_Open`` takes [characters] (a locator buffer, less its ``NUL``).
MAX_LOCATOR: int = _MAX_LOCATOR
#: Default buffer sizes of the header's notes (``FindSystems``; the locator and the model list).
FIND_SYSTEMS_BUFFER: int = 256
LOCATOR_BUFFER: int = MAX_LOCATOR + 1
#: The largest handle of the deprecated interface (``SMARPOD_MAX_ID``).
MAX_ID: int = 7
#: Prefix of the Python twin (cffi ``extern "Python"``) of each exported C function.
PY_PREFIX: str = "smarpod_py_"


@dataclass(frozen=True)
class Function:
    """One exported C function.

    Attributes:
        name: Its C name (``"Smarpod_GetPose"``).
        params: Its parameters, ``(C type, name)`` pairs (``()`` for ``void``).
        deprecated: Whether the header lists it among the deprecated functions.
    """

    name: str
    params: tuple[tuple[str, str], ...]
    deprecated: bool = False

    @property
    def c_params(self) -> str:
        """The parameter list in C (``"void"`` for none)."""
        if not self.params:
            return "void"
        return ", ".join(f"{t}{n}" if t.endswith("*") else f"{t} {n}" for t, n in self.params)

    @property
    def arg_names(self) -> str:
        """The arguments, to pass them on (``"id, pose"``)."""
        return ", ".join(n for _, n in self.params)

    def prototype(self, prefix: str = "") -> str:
        """``Smarpod_Status NAME(params)`` (with ``prefix`` before ``NAME``)."""
        return f"Smarpod_Status {prefix}{self.name}({self.c_params})"


def _f(name: str, *params: str, deprecated: bool = False) -> Function:
    pairs = []
    for p in params:
        ctype, _, pname = p.rpartition(" ")
        stars = len(pname) - len(pname.lstrip("*"))
        pairs.append(((ctype + " " + "*" * stars) if stars else ctype, pname.lstrip("*")))
    return Function("Smarpod_" + name, tuple(pairs), deprecated)


_ID = "unsigned int smarpodId"

#: Every function of the vendor's header, in its order (the three deprecated ones last).
FUNCTIONS: tuple[Function, ...] = (
    _f("GetDLLVersion", "unsigned int *major", "unsigned int *minor", "unsigned int *update"),
    _f("GetStatusInfo", "Smarpod_Status status", "const char **statusInfo"),
    _f("GetModels", "unsigned int *modelList", "unsigned int *ioListSize"),
    _f("GetModelName", "unsigned int model", "const char **name"),
    _f("Open", "unsigned int *smarpodId", "unsigned int model", "const char *locator", "const char *options"),
    _f("Close", _ID),
    _f("FindSystems", "const char *options", "char *systems", "unsigned int *ioBufferSize"),
    _f("GetSystemLocator", _ID, "char *locator", "unsigned int *ioBufferSize"),
    _f("ConfigureSystem", _ID),
    _f("ConfigureController", "unsigned int model", "const char *locator", "const char *options"),
    _f("Set_ui", _ID, "unsigned int property", "unsigned int value"),
    _f("Set_i", _ID, "unsigned int property", "int value"),
    _f("Set_d", _ID, "unsigned int property", "double value"),
    _f("Get_ui", _ID, "unsigned int property", "unsigned int *value"),
    _f("Get_i", _ID, "unsigned int property", "int *value"),
    _f("Get_d", _ID, "unsigned int property", "double *value"),
    _f("SetSensorMode", _ID, "unsigned int mode"),
    _f("GetSensorMode", _ID, "unsigned int *mode"),
    _f("SetMaxFrequency", _ID, "unsigned int frequency"),
    _f("GetMaxFrequency", _ID, "unsigned int *frequency"),
    _f("SetSpeed", _ID, "int speedControl", "double speed"),
    _f("GetSpeed", _ID, "int *speedControl", "double *speed"),
    _f("SetAcceleration", _ID, "int accelControl", "double acceleration"),
    _f("GetAcceleration", _ID, "int *accelControl", "double *acceleration"),
    _f("FindReferenceMarks", _ID),
    _f("Calibrate", _ID),
    _f("IsReferenced", _ID, "int *referenced"),
    _f("SetPivot", _ID, "const double *pivot"),
    _f("GetPivot", _ID, "double *pivot"),
    _f("IsPoseReachable", _ID, "const Smarpod_Pose *pose", "int *reachable"),
    _f("GetPose", _ID, "Smarpod_Pose *pose"),
    _f("GetMoveStatus", _ID, "unsigned int *status"),
    _f("Move", _ID, "const Smarpod_Pose *pose", "unsigned int holdTime", "int waitForCompletion"),
    _f("Stop", _ID),
    _f("StopAndHold", _ID, "unsigned int holdTime"),
    _f("Standby", _ID),
    _f("SetCoordinateSystem", _ID, "const Smarpod_Pose *csys"),
    _f("GetCoordinateSystem", _ID, "Smarpod_Pose *csys"),
    _f("SetCurrentPoseAsZero", _ID),
    _f("SetAxesOrientation", _ID, "double rx", "double ry", "double rz"),
    _f("GetAxesOrientation", _ID, "double *rx", "double *ry", "double *rz"),
    _f("InitSystems", "const unsigned int *initList", "unsigned int initListSize", deprecated=True),
    _f("Initialize", _ID, "unsigned int hardwareModel", "unsigned int systemId", deprecated=True),
    _f("ReleaseAll", deprecated=True),
)

#: ``typedef`` of the status and of the pose struct (six doubles: m, m, m, deg, deg, deg).
TYPES = """typedef unsigned int Smarpod_Status;
typedef struct {
    double positionX;
    double positionY;
    double positionZ;
    double rotationX;
    double rotationY;
    double rotationZ;
} Smarpod_Pose;
"""


def _error_name(code: ErrorCode) -> str:
    return "SMARPOD_OK" if code == ErrorCode.OK else f"SMARPOD_{code.name}_ERROR"


def constants() -> list[tuple[str, int]]:
    """The header's ``#define``\\ s: ``(name, value)`` (status codes, properties, enumerations)."""
    from ..codes import Axis, Direction, FrefMethod, PivotMode, Property, SensorPowerMode

    out = [("SMARPOD_API_VERSION_MAJOR", API_VERSION[0]), ("SMARPOD_API_VERSION_MINOR", API_VERSION[1]),
           ("SMARPOD_API_VERSION_UPDATE", API_VERSION[2])]
    out += [(_error_name(c), int(c)) for c in ErrorCode]
    out += [("SMARPOD_DEFAULT", 0), ("SMARPOD_FALSE", 0), ("SMARPOD_TRUE", 1),
            ("SMARPOD_HOLDTIME_INFINITE", HOLDTIME_INFINITE)]
    out += [(f"SMARPOD_{p.name}", int(p)) for p in Property]
    out += [(f"SMARPOD_{a.name}", int(a)) for a in Axis]
    out += [(f"SMARPOD_{d.name}", int(d)) for d in Direction]
    out += [(f"SMARPOD_PIVOT_{m.name}", int(m)) for m in PivotMode]
    out += [(f"SMARPOD_METHOD_{m.name}", int(m)) for m in FrefMethod]
    out += [(f"SMARPOD_SENSORS_{m.name}", int(m)) for m in SensorPowerMode]
    out += [(f"SMARPOD_{s.name}", int(s)) for s in MoveStatus]
    out += [("SMARPOD_MOVING_ERROR", int(ErrorCode.BUSY)), ("SMARPOD_MAX_ID", MAX_ID),
            ("SMARPOD_FREF_DIRECTION", int(Property.FREF_ZDIRECTION))]
    return out


def header() -> str:
    """The text of ``SmarPod.h``: the vendor's names, values and prototypes (our wording)."""
    lines = [
        "/* SmarPod.h: the SmarPod controller's C interface (API "
        + ".".join(map(str, API_VERSION)) + "), answered by the",
        " * smarpod_pin virtual controller (libsmarpod.so.1). Units: m, deg, ms, m/s, m/s^2, Hz.",
        " * Written by smarpod-pin from its interface table; the names and values are the vendor's. */",
        "#ifndef SMARPOD_H",
        "#define SMARPOD_H",
        "",
        '#define SMARPOD_API __attribute__((visibility("default")))',
        "#define SMARPOD_CC",
        "",
    ]
    lines += [f"#define {n:<40} {v}" for n, v in constants()]
    lines += ["", "#ifdef __cplusplus", 'extern "C" {', "#endif", "", TYPES]
    for f in FUNCTIONS:
        note = "  /* deprecated */" if f.deprecated else ""
        lines.append(f"SMARPOD_API {f.prototype()};{note}")
    lines += ["", "#ifdef __cplusplus", "}", "#endif", "", "#endif /* SMARPOD_H */", ""]
    return "\n".join(lines)


__all__ = [
    "FIND_SYSTEMS_BUFFER",
    "FUNCTIONS",
    "LOCATOR_BUFFER",
    "MAX_ID",
    "MAX_LOCATOR",
    "PY_PREFIX",
    "TYPES",
    "Function",
    "constants",
    "header",
]
