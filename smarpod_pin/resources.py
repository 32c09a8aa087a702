"""Files shipped with the package, found next to its modules.

The wheel carries ``urdf/`` (the repository's top-level folder) as
``smarpod_pin/urdf`` and the geometry files in ``smarpod_pin/data``; in a source
checkout ``smarpod_pin/urdf`` is a link to ``../urdf``. The package is installed as
files (hatchling's wheel, never a zip), so they are paths beside ``__file__``
(start-up: :mod:`importlib.resources` would import ``tempfile``, ``zipfile`` and more).
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).parent

LEG_URDF = "smarpod_leg.urdf"
NOMINAL_GEOMETRY = "smarpod_115_25.toml"


def _path(*parts: str) -> Path:
    return _PACKAGE.joinpath(*parts)


def leg_urdf_path() -> Path:
    """Path of the packaged one-leg URDF."""
    return _path("urdf", LEG_URDF)


def nominal_geometry_path() -> Path:
    """Path of the packaged nominal SmarPod 115.25 geometry file."""
    return _path("data", NOMINAL_GEOMETRY)
