r"""The virtual controller's configuration file: which locators exist and what each one opens.

Without a configuration, every well-formed locator (:func:`locator_problem`) opens the packaged
nominal robot with an empty scene on a real-time clock, for any model code. A TOML file named
by the environment variable ``SMARPOD_PIN_CONFIG`` (:data:`ENV_VAR`; or given to
``smarpod-pin serve --config FILE``, or to :func:`smarpod_pin.virtual.use_config`) changes
this, as defaults and per locator, without a line of code: so that a control program that
loads the virtual controller (its C library, its TCP server) runs against a calibrated robot
and the sample's scene unchanged. The format (UTF-8, schema-checked like the geometry and scene
files: an unknown key is refused with the valid ones listed)::

    # smarpod-pin virtual controller configuration
    schema = 1                          # required

    [defaults]                          # optional: what every locator opens
    geometry = "calibrated.toml"        # a geometry file, e.g. a calibration result
                                        # (identify(...).save() writes one); "nominal" (the
                                        # default): the packaged SmarPod 115.25 geometry
    scene = "sem_scene.toml"            # a scene file (Scene.from_file); "none" (the
                                        # default): no scene
    time_scale = 1.0                    # real s per virtual s, in [0, 1000]: 1 real time (the
                                        # default), 0.01 a hundred times faster, 0 on demand
    model = 10001                       # the model code Open must be given (default: any)

    [locators."usb:ix:0"]               # optional; with it, only the locators listed exist
    [locators."sim:fast"]               # each takes the keys of [defaults], which it overrides
    time_scale = 0.01
    scene = "none"

Rules:

- Paths are relative to the folder of the configuration file (or absolute).
- Without a ``[locators]`` table every well-formed locator opens the defaults, and
  ``FindSystems`` lists ``"sim:"``. With one, only its locators exist: ``FindSystems`` lists
  them in the file's order and ``Open`` of any other answers ``NO_SYSTEMS_FOUND`` (3). A
  locator is a TOML key, quoted (``[locators."usb:ix:0"]``).
- ``model`` restricts ``Open`` (``SYSTEM_CONFIGURATION`` for another code) and is listed by
  ``GetModels``; ``time_scale`` is the devices' :class:`~smarpod_pin.virtual.VirtualClock`.
- The geometry and scene files are read and checked with the configuration: a bad one is an
  error of the configuration, naming both files and the keys.
- :func:`smarpod_pin.virtual.configure` still binds a locator from Python; what it is given
  overrides the file, key by key.

A bad file never crashes the client: ``FindSystems``, ``GetModels`` and ``Open`` answer
``SYSTEM_CONFIGURATION`` (512), the message naming the file, the key or line and what is
wrong; the same message is printed once on stderr (a C or TCP client has no other way to
see it). The file is read again at the next call while it is bad, and once while it is good
(a changed file takes effect in a new process, or when the variable names another file).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import toml_writer
from .._validate import path_arg
from ..exceptions import ConfigFileError, GeometryFileError
from ..geometry import Geometry, did_you_mean, kind_of, nesting_too_deep, read_toml, shown
from ..scene import Scene
from .clocks import MAX_TIME_SCALE  # the limit VirtualClock checks

#: The environment variable that names the configuration file.
ENV_VAR: str = "SMARPOD_PIN_CONFIG"
#: The schema version of the configuration file (its ``schema`` key).
SCHEMA_VERSION: int = 1
#: Most characters in a locator (the C interface's locator buffer of 1024 bytes, less its ``NUL``).
MAX_LOCATOR_LENGTH: int = 1023
#: Largest model code (an unsigned 32-bit integer).
MAX_MODEL: int = 0xFFFF_FFFF
#: ``geometry = "nominal"``: the packaged nominal geometry.
NOMINAL: str = "nominal"
#: ``scene = "none"``: no scene.
NO_SCENE: str = "none"

_TOP_KEYS: tuple[str, ...] = ("schema", "defaults", "locators")
_SETTING_KEYS: tuple[str, ...] = ("geometry", "scene", "time_scale", "model")
_MAX_DEPTH = 3  # file > [locators] > [locators."x"] (values are scalars)
_LOCATOR = re.compile(r"[A-Za-z][A-Za-z0-9_.+-]*:[\x21-\x7e]*")


def locator_problem(value: Any) -> str | None:
    """Why ``value`` is not a well-formed locator, or ``None`` when it is one.

    A locator is ``scheme:rest`` (the vendor's shape: ``"usb:ix:0"``,
    ``"network:192.168.1.200:5000"``, ``"sim:"``): a scheme of ASCII letters, digits and
    ``_.+-`` starting with a letter, a colon, then printable ASCII without spaces; at most
    :data:`MAX_LOCATOR_LENGTH` characters.
    """
    if not isinstance(value, str):
        return f"a locator is a string, got {kind_of(value)} {shown(value)}"
    if not value:
        return "a locator cannot be empty"
    if len(value) > MAX_LOCATOR_LENGTH:
        return f"a locator has at most {MAX_LOCATOR_LENGTH} characters, got {len(value)}"
    if _LOCATOR.fullmatch(value) is None:
        return (f"{shown(value)} is not a locator: expected scheme:rest (e.g. \"usb:ix:0\", \"sim:\"), "
                "printable ASCII without spaces")
    return None


@dataclass(frozen=True)
class Settings:
    """What a locator opens; ``None`` in a field: not set here (the defaults', or the built-in value).

    Attributes:
        geometry: The robot's geometry (``geometry = "nominal"``: :meth:`Geometry.nominal`).
        scene: The scene (``scene = "none"``: an empty :class:`~smarpod_pin.Scene`).
        time_scale: Real seconds per virtual second of the devices' clocks.
        model: The model code ``Open`` must be given.
        keys: For messages: the file's key of each field set, e.g. ``{"geometry":
            'locators."usb:ix:0".geometry'}``.
    """

    geometry: Geometry | None = None
    scene: Scene | None = None
    time_scale: float | None = None
    model: int | None = None
    keys: dict[str, str] = field(default_factory=dict, repr=False, compare=False)

    def over(self, base: Settings) -> Settings:
        """These settings, each field not set taken from ``base``."""
        merged = {f: getattr(self, f) if getattr(self, f) is not None else getattr(base, f)
                  for f in _SETTING_KEYS}
        keys = {**base.keys, **self.keys}
        return Settings(**merged, keys={f: keys[f] for f in _SETTING_KEYS if f in keys})


@dataclass(frozen=True)
class Config:
    """A read configuration (:func:`read_config`); :data:`NO_CONFIG` when there is none.

    Attributes:
        path: The file (``None``: no configuration).
        defaults: The ``[defaults]`` table.
        locators: The ``[locators]`` tables, in the file's order, each already merged over
            the defaults; ``None`` without the table (every well-formed locator exists).
    """

    path: str | None
    defaults: Settings = Settings()
    locators: dict[str, Settings] | None = None

    def settings(self, locator: str) -> Settings | None:
        """What ``locator`` opens, or ``None`` when the configuration lists other locators only."""
        if self.locators is None:
            return self.defaults
        return self.locators.get(locator)

    @property
    def listed(self) -> tuple[str, ...] | None:
        """The locators of the ``[locators]`` table in order, or ``None`` without one."""
        return None if self.locators is None else tuple(self.locators)

    def all_settings(self) -> list[Settings]:
        """The settings of every locator the file names (the defaults when it names none)."""
        return [self.defaults] if self.locators is None else list(self.locators.values())


#: No configuration: every well-formed locator opens the nominal robot, no scene, real time.
NO_CONFIG = Config(None)


def _key(locator: str) -> str:
    """The dotted key of a locator's table (the locator quoted unless it is a bare TOML key)."""
    return f"locators.{toml_writer.key(locator)}"


def _reject_unknown(path: Path, table: dict[str, Any], where: str, valid: tuple[str, ...], what: str) -> None:
    unknown = [str(k) for k in table if k not in valid]
    if unknown:
        at = f"{where}.{unknown[0]}" if where else unknown[0]
        raise ConfigFileError(path, at, f"unknown {what} {unknown[0]!r}{did_you_mean(unknown[0], valid)}; "
                                        f"expected one of: {', '.join(valid)}")


def _settings(path: Path, table: Any, where: str) -> Settings:
    """One ``[defaults]`` or ``[locators."x"]`` table, its files read and checked."""
    if not isinstance(table, dict):
        raise ConfigFileError(path, where, f"must be a table [{where}], got {kind_of(table)} {shown(table)}")
    _reject_unknown(path, table, where, _SETTING_KEYS, "key")
    folder = Path(path).resolve().parent
    out: dict[str, Any] = {}
    keys: dict[str, str] = {}

    def file_value(name: str, special: str) -> Path | None:
        v = table[name]
        if not isinstance(v, str) or not v or "\x00" in v:
            raise ConfigFileError(path, f"{where}.{name}", f"must be a file path (a non-empty string) or "
                                  f"{special!r}, got {kind_of(v)} {shown(v)}")
        return None if v == special else folder / v

    if "geometry" in table:
        keys["geometry"] = key = f"{where}.geometry"
        p = file_value("geometry", NOMINAL)
        try:
            out["geometry"] = Geometry.nominal() if p is None else Geometry.from_file(p)
        except GeometryFileError as exc:
            raise ConfigFileError(path, key, f"bad geometry file: {exc}") from exc
    if "scene" in table:
        keys["scene"] = key = f"{where}.scene"
        p = file_value("scene", NO_SCENE)
        try:
            out["scene"] = Scene() if p is None else Scene.from_file(p)
        except GeometryFileError as exc:  # SceneFileError, MeshFileError
            raise ConfigFileError(path, key, f"bad scene file: {exc}") from exc
    if "time_scale" in table:
        keys["time_scale"] = key = f"{where}.time_scale"
        v = table["time_scale"]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigFileError(path, key, f"must be a number (real s per virtual s), got {kind_of(v)} "
                                  f"{shown(v)}")
        if not (math.isfinite(v) and 0.0 <= v <= MAX_TIME_SCALE):
            raise ConfigFileError(path, key, f"must be in [0, {MAX_TIME_SCALE:g}] real s per virtual s "
                                  f"(1: real time, 0: on demand), got {shown(v)}")
        out["time_scale"] = float(v)
    if "model" in table:
        keys["model"] = key = f"{where}.model"
        v = table["model"]
        if type(v) is not int:
            raise ConfigFileError(path, key, f"must be an integer model code, got {kind_of(v)} {shown(v)}")
        if not 0 <= v <= MAX_MODEL:
            raise ConfigFileError(path, key, f"must be in [0, {MAX_MODEL}] (an unsigned 32-bit code), "
                                  f"got {v}")
        out["model"] = v
    return Settings(**out, keys=keys)


def read_config(path: str | Path) -> Config:
    """Read and check a configuration file (format: the module's docstring).

    Checked: a readable UTF-8 file, valid TOML (the error gives the line and column),
    ``schema = 1``, no unknown key (the valid ones listed, the nearest suggested), each value
    of its type and range, every locator well-formed, a non-empty ``[locators]``, and each
    geometry and scene file it names (read and checked by :meth:`Geometry.from_file` and
    :meth:`Scene.from_file`, relative to this file's folder).

    Raises:
        ConfigFileError: naming the file, the key (e.g. ``locators."usb:ix:0".time_scale``) or
            the line, and what is wrong.
    """
    p = path_arg("path", path)
    data = read_toml(p, ConfigFileError, "configuration file",
                     f"nested too deep to parse; expected at most {_MAX_DEPTH} levels "
                     '(file > [locators] > [locators."x"])')
    deep = nesting_too_deep(data, _MAX_DEPTH)
    if deep is not None:
        raise ConfigFileError(p, deep, f"tables or arrays nested deeper than the format's {_MAX_DEPTH} "
                                       'levels (file > [locators] > [locators."x"] > scalar values)')
    _reject_unknown(p, data, "", _TOP_KEYS, "top-level key")
    schema = data.get("schema")
    if type(schema) is not int or schema != SCHEMA_VERSION:
        raise ConfigFileError(p, "schema", f"expected schema = {SCHEMA_VERSION} (an integer), got "
                                           f"{shown(schema)}")
    defaults = _settings(p, data.get("defaults", {}), "defaults")
    locators = None
    if "locators" in data:
        table = data["locators"]
        if not isinstance(table, dict):
            raise ConfigFileError(p, "locators", 'must be a table of locator tables ([locators."usb:ix:0"]), '
                                                 f"got {kind_of(table)} {shown(table)}")
        if not table:
            raise ConfigFileError(p, "locators", "lists no locator: list at least one "
                                                 '([locators."usb:ix:0"]), or remove the table to let every '
                                                 "locator open the defaults")
        locators = {}
        for loc, sub in table.items():
            problem = locator_problem(loc)
            if problem is not None:
                raise ConfigFileError(p, _key(loc), problem)
            locators[loc] = _settings(p, sub, _key(loc)).over(defaults)
    return Config(str(p), defaults, locators)


__all__ = [
    "ENV_VAR",
    "MAX_LOCATOR_LENGTH",
    "NOMINAL",
    "NO_CONFIG",
    "NO_SCENE",
    "SCHEMA_VERSION",
    "Config",
    "Settings",
    "locator_problem",
    "read_config",
]
