"""Files shipped with the package, found with :mod:`importlib.resources`.

The wheel carries ``urdf/`` (the repository's top-level folder) as
``smarpod_pin/urdf`` and the geometry files in ``smarpod_pin/data``; in a source
checkout ``smarpod_pin/urdf`` is a link to ``../urdf``.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

LEG_URDF = "smarpod_leg.urdf"
NOMINAL_GEOMETRY = "smarpod_115_25.toml"


def _path(*parts: str) -> Path:
    return Path(str(files("smarpod_pin").joinpath(*parts)))


def leg_urdf_path() -> Path:
    """Path of the packaged one-leg URDF."""
    return _path("urdf", LEG_URDF)


def nominal_geometry_path() -> Path:
    """Path of the packaged nominal SmarPod 115.25 geometry file."""
    return _path("data", NOMINAL_GEOMETRY)
