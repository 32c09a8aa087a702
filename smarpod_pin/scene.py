r"""The scene: samples carried by the platform, obstacles fixed in the chamber.

A SmarPod works inside a scanning electron microscope: samples (a stub, a holder, a
specimen) sit on its platform and move with it; the chamber holds obstacles (the pole
piece, detectors, the chamber walls) that never move. A :class:`Scene` lists both, with
their shapes and placements, so that a collision checker can tell the poses where a
sample hits an obstacle or a leg, or a leg or the platform hits an obstacle.

Frames and units (SI throughout: metres, radians):

- ``P``: the platform frame, origin ``E`` (the platform centre). A *sample* is placed by
  :math:`{}^P M_S`, its placement in ``P``; it moves with the platform.
- ``B``: the base frame. An *obstacle* is placed by :math:`{}^B M_O`, its placement in
  ``B``; it never moves.

Shapes (:class:`Box`, :class:`Cylinder`, :class:`Sphere`, :class:`Cone`, :class:`Mesh`) are
centred on their placement, the axes of a cylinder and a cone along the local ``z``, as in
URDF and coal; a mesh keeps the origin of its file. Each gives its coal collision geometry
(:meth:`Shape.collision_geometry`) and the radius of a sphere about its origin that holds
it (:attr:`Shape.bounding_radius`, for broad phases).

**One owner, no mutation.** A :class:`Scene` is immutable: :meth:`Scene.add_sample`,
:meth:`Scene.add_obstacle` and :meth:`Scene.without` return a *new* scene and leave the
one they are called on as it was, so calls chain::

    scene = (Scene()
             .add_sample("stub", Cylinder(6.35e-3, 10e-3), pin.SE3(np.eye(3), np.array([0, 0, 5e-3])))
             .add_obstacle("pole_piece", Cone(15e-3, 20e-3), pin.SE3(np.eye(3), np.array([0, 0, 60e-3]))))

(``scene.add_sample(...)`` alone, its result dropped, changes nothing.) A scene can be
shared between threads and pickled to worker processes; a mesh travels with its
triangles, so a worker does not need the file.

**Placements.** A body stores its placement as a translation ``xyz`` [m] and URDF's
roll-pitch-yaw angles ``rpy = (r, p, y)`` [rad], :math:`R = R_z(y)\, R_y(p)\, R_x(r)`
(:func:`pinocchio.rpy.rpyToMatrix`); :attr:`SceneBody.placement` is rebuilt from them.
A placement given as a :class:`pinocchio.SE3` is converted by
:func:`pinocchio.rpy.matrixToRpy`: the rotation read back is within a few ulps
(about 1e-15) of the one given, plus its defect of orthonormality (at most
:data:`ORTHONORMAL_TOLERANCE`). From then on, the stored numbers are exact: a scene
written with :meth:`Scene.to_toml` and read back with :meth:`Scene.from_file` is equal
to it, every float bit for bit (see "Exact round trip" below).

**Scene files** (TOML, UTF-8), units in the key names (mm, deg)::

    # smarpod-pin scene file
    schema = 1

    [[body]]
    name = "stub"
    frame = "platform"          # "platform" (a sample, placed in P) or "base" (an obstacle, in B)
    shape = "cylinder"          # "box", "cylinder", "sphere", "cone" or "mesh"
    radius_mm = 6.35
    length_mm = 10.0
    xyz_mm = [0.0, 0.0, 5.0]    # optional, default [0, 0, 0]
    rpy_deg = [0.0, 0.0, 0.0]   # optional, default [0, 0, 0]; URDF roll-pitch-yaw

    [[body]]
    name = "holder"
    frame = "platform"
    shape = "mesh"
    path = "meshes/holder.stl"  # relative: to the scene file's folder
    scale = 0.001               # optional (default 1): one number or three; the file in mm

Dimensions by shape: ``box``: ``size_mm = [lx, ly, lz]`` (full sizes); ``cylinder``
and ``cone``: ``radius_mm``, ``length_mm``; ``sphere``: ``radius_mm``; ``mesh``: ``path``,
``scale``. The file is checked against this schema when it is read: unknown keys are
rejected with the nearest valid name suggested; values are numbers (not booleans or
strings) of the right count, finite, sizes positive and at most :data:`MAX_LENGTH` (2 m),
coordinates within it; names valid and unique. Every problem raises
:class:`~smarpod_pin.exceptions.SceneFileError` naming the file, the body and the key.

Exact round trip: numbers are read as decimals (not through a binary float first) and
converted to SI in decimal arithmetic, then rounded once to the nearest float; the writer
writes, for each SI float, the shortest decimal (in mm or deg) that reads back to it
exactly (:mod:`smarpod_pin.decimal_units`). So ``Scene.from_file(p) == scene`` after ``scene.to_toml(p)``.

**Pinocchio.** :meth:`Scene.geometry_objects` makes the :class:`pinocchio.GeometryObject`
of every body (samples on the platform joint, obstacles on the universe), and
:func:`scene_pairs` the pairs a collision checker must test.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any, ClassVar

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import decimal_units, toml_writer
from ._validate import finite_array, integer, path_arg, positive, real
from .assembly import BASE_PLATE, Assembly
from .atomic import write_text
from .bounds import MAX_LENGTH as _MAX_LENGTH
from .exceptions import (
    ArgumentTypeError,
    InvalidInputError,
    MeshFileError,
    OutOfRangeError,
    PlacementError,
    SceneFileError,
    SceneNameError,
    ShapeError,
    UnknownOptionError,
)
from .geometry import did_you_mean, nesting_too_deep, read_toml, reject_unknown
from .geometry import kind_of as _kind
from .geometry import shown as _show
from .inputs import check_output

#: Largest size of a shape and largest coordinate of a placement [m]: the model's largest length,
#: :data:`smarpod_pin.bounds.MAX_LENGTH` (the SmarPod works in an SEM chamber, well under a metre
#: across: a larger value is taken for a unit slip, mm given as m).
MAX_LENGTH = _MAX_LENGTH
#: Largest ``max |R^T R - I|`` [-] of a rotation given in a placement.
ORTHONORMAL_TOLERANCE = 1e-9
#: Frame of a sample (placed in ``P``, moving with the platform) and of an obstacle (placed in ``B``).
PLATFORM_FRAME = "platform"
BASE_FRAME = "base"
FRAMES: tuple[str, ...] = (PLATFORM_FRAME, BASE_FRAME)
#: Kind of a body, by frame: ``"sample"`` on the platform, ``"obstacle"`` in the base.
KIND_OF_FRAME: dict[str, str] = {PLATFORM_FRAME: "sample", BASE_FRAME: "obstacle"}
#: Colours (RGBA, semi-transparent) of the geometry objects in previews.
SAMPLE_RGBA: tuple[float, float, float, float] = (0.15, 0.70, 0.35, 0.6)
OBSTACLE_RGBA: tuple[float, float, float, float] = (0.85, 0.20, 0.20, 0.45)
#: Mesh file suffixes accepted (lower case).
MESH_SUFFIXES: tuple[str, ...] = (".stl", ".obj")

#: A body name: a letter, then letters, digits, ``_`` or ``-``; at most 64 characters.
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}")
#: Names taken by the robot (geometry objects, frames, joints of :mod:`smarpod_pin.assembly`),
#: compared without case: ``universe``, the base plate, the platform and its frames.
RESERVED_NAMES: tuple[str, ...] = ("universe", "base")
RESERVED_PREFIXES_NOCASE: tuple[str, ...] = ("base_", "platform")
#: Prefixes of the legs' names (``A_radial``, ``B_rotule_0``...), compared with case.
RESERVED_PREFIXES: tuple[str, ...] = ("A_", "B_", "C_")


# -- checks ----------------------------------------------------------------------------
def _length(name: str, value: Any) -> float:
    """A length in ``(0, MAX_LENGTH]`` [m]."""
    x = real(name, value, "m")
    if not 0.0 < x <= MAX_LENGTH:
        raise OutOfRangeError(name, value, f"(0, {MAX_LENGTH:g}] m (lengths are in metres)")
    return x


def _numbers(name: str, value: Any, count: int, unit: str) -> list[Any]:
    """The ``count`` items of a list, tuple or 1-D array (not a string), unchecked."""
    expected = f"({count},) [{unit}]"
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ShapeError(name, expected, value.shape)
        items = value.tolist()
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        raise ArgumentTypeError(name, value, f"a sequence of {count} real numbers [{unit}]")
    if len(items) != count:
        raise ShapeError(name, expected, (len(items),))
    return items


def _vector(name: str, value: Any, unit: str, bound: float | None = None) -> tuple[float, float, float]:
    """Three finite reals [``unit``], each of magnitude at most ``bound`` if given."""
    items = _numbers(name, value, 3, unit)
    out = []
    for i, v in enumerate(items):
        x = real(f"{name}[{i}]", v, unit)
        if bound is not None and abs(x) > bound:
            raise OutOfRangeError(f"{name}[{i}]", v, f"[-{bound:g}, {bound:g}] {unit}")
        out.append(x + 0.0)  # -0.0 -> 0.0: the same value, written without the sign
    return out[0], out[1], out[2]


def check_placement(name: str, placement: Any) -> pin.SE3:
    """``placement`` checked as a rigid transformation: a :class:`pinocchio.SE3`, finite, its
    rotation orthonormal (``max |R^T R - I| <= ORTHONORMAL_TOLERANCE``) and proper (``det R > 0``),
    its translation within ``MAX_LENGTH`` [m] of the origin on every axis.

    Raises:
        ArgumentTypeError: not a ``pin.SE3`` (a 4x4 array, a tuple...).
        NonFiniteInputError: NaN or infinity in the rotation or translation.
        PlacementError: a rotation that is not orthonormal, or a reflection.
        OutOfRangeError: a coordinate beyond ``MAX_LENGTH``.
    """
    if not isinstance(placement, pin.SE3):
        raise ArgumentTypeError(name, placement, "a pinocchio.SE3 (rotation and translation [m])")
    R = finite_array(f"{name}.rotation", placement.rotation, (3, 3), "(3, 3)")
    _vector(f"{name}.translation", placement.translation.tolist(), "m", MAX_LENGTH)
    defect = float(np.abs(R.T @ R - np.eye(3)).max())
    if defect > ORTHONORMAL_TOLERANCE:
        raise PlacementError(
            name, f"rotation is not orthonormal: max |R^T R - I| = {defect:.3g} > {ORTHONORMAL_TOLERANCE:g} "
            "(dimensionless)", defect, ORTHONORMAL_TOLERANCE,
        )
    det = float(np.linalg.det(R))
    if det <= 0.0:
        raise PlacementError(name, f"rotation is a reflection: det R = {det:.6g}; expected +1", det, None)
    return placement


def check_name(name: Any) -> str:
    """``name`` if it may name a scene body: matches :data:`NAME_PATTERN`, not one of the robot's
    names or prefixes (:data:`RESERVED_NAMES`, :data:`RESERVED_PREFIXES_NOCASE` without case,
    :data:`RESERVED_PREFIXES` with case).

    Raises:
        SceneNameError: it may not.
    """
    if not isinstance(name, str):
        raise SceneNameError(name, f"must be a string, got {type(name).__name__}")
    if not NAME_PATTERN.fullmatch(name):
        raise SceneNameError(
            name, "expected a letter, then letters, digits, '_' or '-' (at most 64 characters)"
        )
    low = name.lower()
    if low in RESERVED_NAMES or low.startswith(RESERVED_PREFIXES_NOCASE) or name.startswith(
            RESERVED_PREFIXES):
        prefixes = (*RESERVED_PREFIXES_NOCASE, *RESERVED_PREFIXES)
        taken = ", ".join([*RESERVED_NAMES, *(p + "..." for p in prefixes)])
        raise SceneNameError(name, f"taken by the robot's own names ({taken})")
    return name


# -- shapes ----------------------------------------------------------------------------
class Shape:
    """A shape of a scene body, in its own frame, SI units (frozen dataclasses below)."""

    #: Name of the shape in scene files.
    kind: ClassVar[str] = ""

    def collision_geometry(self) -> coal.CollisionGeometry:
        """A new coal collision geometry of the shape, in its own frame [m]."""
        raise NotImplementedError

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest sphere about the shape's origin that holds it [m]."""
        raise NotImplementedError


@dataclass(frozen=True)
class Box(Shape):
    """A box centred on its origin, edges along the local axes.

    Attributes:
        size: Full sizes ``(lx, ly, lz)`` [m], each in ``(0, MAX_LENGTH]`` (as ``coal.Box``).
    """

    size: tuple[float, float, float]
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        items = _numbers("Box size", self.size, 3, "m")
        sizes = tuple(_length(f"Box size[{i}]", v) for i, v in enumerate(items))
        object.__setattr__(self, "size", sizes)

    def collision_geometry(self) -> coal.Box:
        """``coal.Box(lx, ly, lz)`` [m]."""
        return coal.Box(*self.size)

    @property
    def bounding_radius(self) -> float:
        """Half the diagonal [m]."""
        return 0.5 * float(np.linalg.norm(self.size))


@dataclass(frozen=True)
class Cylinder(Shape):
    """A cylinder centred on its origin, its axis the local ``z``: ``|z| <= length / 2``.

    Attributes:
        radius: Radius [m], in ``(0, MAX_LENGTH]``.
        length: Length along ``z`` [m], in ``(0, MAX_LENGTH]``.
    """

    radius: float
    length: float
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _length("Cylinder radius", self.radius))
        object.__setattr__(self, "length", _length("Cylinder length", self.length))

    def collision_geometry(self) -> coal.Cylinder:
        """``coal.Cylinder(radius, length)`` [m]."""
        return coal.Cylinder(self.radius, self.length)

    @property
    def bounding_radius(self) -> float:
        """``hypot(radius, length / 2)`` [m]."""
        return float(np.hypot(self.radius, self.length / 2))


@dataclass(frozen=True)
class Cone(Shape):
    """A cone centred on its origin, its axis the local ``z``: base disc at ``z = -length / 2``,
    apex at ``z = +length / 2`` (as ``coal.Cone``).

    Attributes:
        radius: Radius of the base [m], in ``(0, MAX_LENGTH]``.
        length: Height along ``z`` [m], in ``(0, MAX_LENGTH]``.
    """

    radius: float
    length: float
    kind: ClassVar[str] = "cone"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _length("Cone radius", self.radius))
        object.__setattr__(self, "length", _length("Cone length", self.length))

    def collision_geometry(self) -> coal.Cone:
        """``coal.Cone(radius, length)`` [m]."""
        return coal.Cone(self.radius, self.length)

    @property
    def bounding_radius(self) -> float:
        """``hypot(radius, length / 2)`` (the base rim) [m]."""
        return float(np.hypot(self.radius, self.length / 2))


@dataclass(frozen=True)
class Sphere(Shape):
    """A sphere centred on its origin.

    Attributes:
        radius: Radius [m], in ``(0, MAX_LENGTH]``.
    """

    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _length("Sphere radius", self.radius))

    def collision_geometry(self) -> coal.Sphere:
        """``coal.Sphere(radius)`` [m]."""
        return coal.Sphere(self.radius)

    @property
    def bounding_radius(self) -> float:
        """The radius [m]."""
        return self.radius


@dataclass(frozen=True)
class Mesh(Shape):
    """A triangle mesh read from an STL (ASCII or binary) or OBJ file by coal, in the file's own frame.

    The file is read once, on construction; the mesh keeps its (scaled) vertices and
    triangles, so it pickles without the file. Two meshes are equal when their paths,
    scales and file contents (SHA-256) are.

    Attributes:
        path: The file, made absolute (against the working folder) on construction.
        scale: Scale of the file's coordinates to metres, per axis ``(sx, sy, sz)`` [m per file
            unit] (a single number for the three); e.g. ``0.001`` for a file in mm. Positive.
        digest: SHA-256 (hex) of the file's bytes.

    Raises:
        MeshFileError: the file is missing, a folder, unreadable, empty, not STL/OBJ, or holds
            no triangle coal can load.
        OutOfRangeError: a scale that is not positive, or a mesh reaching farther than
            :data:`MAX_LENGTH` from its origin (a file in mm needs ``scale=0.001``).
    """

    path: str | os.PathLike[str]
    scale: float | tuple[float, float, float] = 1.0
    kind: ClassVar[str] = "mesh"
    digest: str = field(init=False, repr=False)
    _vertices: NDArray = field(init=False, repr=False, compare=False)
    _triangles: NDArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = Path(os.path.abspath(path_arg("Mesh path", self.path)))
        scale = _scale("Mesh scale", self.scale)
        raw = _read_mesh_bytes(p)
        vertices, triangles = _load_mesh(p, scale)
        extent = float(np.linalg.norm(vertices, axis=1).max())
        if extent > MAX_LENGTH:
            raise OutOfRangeError(
                f"extent of mesh {str(p)!r} (farthest vertex x scale from its origin)", extent,
                f"[0, {MAX_LENGTH:g}] m (with scale {scale}; a file in mm needs scale = 0.001)",
            )
        import hashlib  # start-up: with the first mesh

        for name, value in (("path", str(p)), ("scale", scale), ("digest", hashlib.sha256(raw).hexdigest()),
                            ("_vertices", vertices), ("_triangles", triangles)):
            object.__setattr__(self, name, value)

    @property
    def vertices(self) -> NDArray:
        """Vertices (N, 3) [m], scaled, in the mesh frame (a copy)."""
        return self._vertices.copy()

    @property
    def triangles(self) -> NDArray:
        """Vertex indices (M, 3) of the triangles (a copy)."""
        return self._triangles.copy()

    def collision_geometry(self) -> coal.BVHModelOBBRSS:
        """A new coal BVH (``BVHModelOBBRSS``) of the triangles [m]."""
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(self._triangles), len(self._vertices))
        bvh.addVertices(self._vertices)
        bvh.addTriangles(self._triangles)
        bvh.endModel()
        return bvh

    def convex_hull(self) -> coal.ConvexBase:
        """The convex hull of the vertices, a coal ``Convex`` [m] (faster, conservative)."""
        bvh = self.collision_geometry()
        bvh.buildConvexHull(True, "Qt")
        return bvh.convex

    @property
    def bounding_radius(self) -> float:
        """Distance of the farthest vertex from the mesh origin [m]."""
        return float(np.linalg.norm(self._vertices, axis=1).max())


SHAPES: dict[str, type[Shape]] = {s.kind: s for s in (Box, Cylinder, Sphere, Cone, Mesh)}


def _scale(name: str, value: Any) -> tuple[float, float, float]:
    """A positive finite scale, one number for the three axes or three."""
    if isinstance(value, list | tuple | np.ndarray):
        items = _numbers(name, value, 3, "-")
        s = [positive(f"{name}[{i}]", v) for i, v in enumerate(items)]
        return s[0], s[1], s[2]
    x = positive(name, value)
    return x, x, x


def _read_mesh_bytes(p: Path) -> bytes:
    """The bytes of a mesh file: present, a file, readable, not empty, a known suffix."""
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise MeshFileError(
            p, f"unknown mesh suffix {p.suffix!r}; expected one of {', '.join(MESH_SUFFIXES)} (STL or OBJ)"
        )
    if p.is_dir():
        raise MeshFileError(p, "is a folder, not a mesh file")
    if not p.exists():
        raise MeshFileError(p, "mesh file not found")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise MeshFileError(p, f"cannot read mesh file: {exc.strerror or exc}") from exc
    if not raw.strip():
        raise MeshFileError(p, f"mesh file is empty ({len(raw)} bytes); expected triangles (STL or OBJ)")
    return raw


def _load_mesh(p: Path, scale: tuple[float, float, float]) -> tuple[NDArray, NDArray]:
    """Vertices (N, 3) [m] and triangles (M, 3) read by coal's mesh loader (assimp)."""
    try:
        bvh = coal.MeshLoader().load(str(p), np.array(scale))
    except (ValueError, RuntimeError) as exc:
        raise MeshFileError(p, f"coal cannot load the mesh: {_loader_message(str(exc))}") from exc
    if bvh.num_tris == 0:
        raise MeshFileError(p, "the mesh holds no triangles")
    vertices = np.array(bvh.vertices(), dtype=float).reshape(-1, 3)
    triangles = np.array(
        [[bvh.tri_indices(i)[k] for k in range(3)] for i in range(bvh.num_tris)], dtype=np.int64
    )
    if not np.isfinite(vertices).all():
        raise MeshFileError(p, "the mesh has non-finite vertex coordinates")
    vertices.flags.writeable = False
    triangles.flags.writeable = False
    return vertices, triangles


def _loader_message(text: str) -> str:
    """The useful lines of a coal/assimp loader error (after ``message:``, before ``Hint:``)."""
    lines = [ln.strip() for ln in text.splitlines()]
    try:
        start = next(i for i, ln in enumerate(lines) if ln.startswith("message:"))
    except StopIteration:
        return text.strip()
    out = []
    for ln in lines[start:]:
        if ln.startswith("Hint:"):
            break
        ln = ln.removeprefix("message:").strip()
        if ln and not ln.startswith("Could not load resource"):
            out.append(ln)
    msg = "; ".join(out) or text.strip()
    return msg if len(msg) <= 300 else msg[:297] + "..."


# -- bodies and scenes ----------------------------------------------------------------
@dataclass(frozen=True)
class SceneBody:
    r"""A body of the scene: a shape, fixed to the platform (a sample) or to the base (an obstacle).

    Attributes:
        name: Unique in its scene (see :func:`check_name`).
        shape: Its shape, in the body frame.
        xyz: Translation of the body frame in its parent frame (``P`` or ``B``) (3,) [m].
        rpy: Rotation of the body frame in its parent frame, URDF roll-pitch-yaw (3,) [rad]:
            :math:`R = R_z(y)\, R_y(p)\, R_x(r)`.
        frame: ``"platform"`` (a sample, placed in ``P``) or ``"base"`` (an obstacle, placed in ``B``).
    """

    name: str
    shape: Shape
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    frame: str

    def __post_init__(self) -> None:
        check_name(self.name)
        if not isinstance(self.shape, Shape) or type(self.shape) is Shape:
            raise ArgumentTypeError(
                f"shape of body {self.name!r}", self.shape, "a Box, Cylinder, Sphere, Cone or Mesh"
            )
        if self.frame not in FRAMES:
            raise UnknownOptionError(f"frame of body {self.name!r}", self.frame, FRAMES)
        object.__setattr__(self, "xyz", _vector(f"xyz of body {self.name!r}", self.xyz, "m", MAX_LENGTH))
        object.__setattr__(self, "rpy", _vector(f"rpy of body {self.name!r}", self.rpy, "rad"))

    @classmethod
    def from_placement(cls, name: str, shape: Shape, placement: pin.SE3, frame: str) -> SceneBody:
        """A body placed by ``placement`` (a ``pin.SE3`` in ``P`` or ``B`` [m]), checked by
        :func:`check_placement`; its rotation is stored as ``pin.rpy.matrixToRpy`` of it."""
        check_name(name)
        M = check_placement(f"placement of body {name!r}", placement)
        rpy = pin.rpy.matrixToRpy(np.array(M.rotation))
        return cls(name, shape, tuple(M.translation.tolist()), tuple(rpy.tolist()), frame)  # type: ignore[arg-type]

    @property
    def placement(self) -> pin.SE3:
        """A new ``pin.SE3`` of the body frame in its parent frame: ``(rpyToMatrix(rpy), xyz)`` [m]."""
        return pin.SE3(pin.rpy.rpyToMatrix(np.array(self.rpy)), np.array(self.xyz))

    @property
    def kind(self) -> str:
        """``"sample"`` (on the platform) or ``"obstacle"`` (in the base)."""
        return KIND_OF_FRAME[self.frame]


@dataclass(frozen=True)
class Scene:
    """Samples on the platform and obstacles in the chamber; immutable (see the module's docstring).

    Attributes:
        bodies: Every body, in the order they were added (names unique).

    Raises:
        ArgumentTypeError: an item of ``bodies`` that is not a :class:`SceneBody`.
        SceneNameError: two bodies of the same name.
    """

    bodies: tuple[SceneBody, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.bodies, str | bytes) or not isinstance(self.bodies, Iterable):
            raise ArgumentTypeError("bodies", self.bodies, "an iterable of SceneBody")
        bodies = tuple(self.bodies)
        seen: set[str] = set()
        for i, b in enumerate(bodies):
            if not isinstance(b, SceneBody):
                raise ArgumentTypeError(f"bodies[{i}]", b, "a SceneBody")
            if b.name in seen:
                raise SceneNameError(b.name, "already names another body of the scene")
            seen.add(b.name)
        object.__setattr__(self, "bodies", bodies)

    # -- building: each returns a new scene ----------------------------------------------
    def add_sample(self, name: str, shape: Shape, placement: pin.SE3) -> Scene:
        """A new scene with a sample: ``shape`` fixed to the platform at ``placement`` (``pin.SE3``
        in ``P``, origin ``E`` [m]). This scene is left as it was.

        Raises:
            SceneNameError: a refused or taken name. ArgumentTypeError: not a shape or not a
            ``pin.SE3``. NonFiniteInputError, PlacementError, OutOfRangeError: a bad placement.
        """
        return self._with(SceneBody.from_placement(self._free(name), shape, placement, PLATFORM_FRAME))

    def add_obstacle(self, name: str, shape: Shape, placement: pin.SE3) -> Scene:
        """A new scene with an obstacle: ``shape`` fixed in the chamber at ``placement`` (``pin.SE3``
        in ``B`` [m]). This scene is left as it was. Raises as :meth:`add_sample`."""
        return self._with(SceneBody.from_placement(self._free(name), shape, placement, BASE_FRAME))

    def without(self, name: str) -> Scene:
        """A new scene without the body ``name``.

        Raises:
            SceneNameError: no body of that name.
        """
        self.body(name)
        return Scene(tuple(b for b in self.bodies if b.name != name))

    def _free(self, name: str) -> str:
        check_name(name)
        if name in self.names:
            raise SceneNameError(name, "already names another body of the scene")
        return name

    def _with(self, body: SceneBody) -> Scene:
        return Scene((*self.bodies, body))

    # -- reading -------------------------------------------------------------------------
    @property
    def samples(self) -> tuple[SceneBody, ...]:
        """The bodies fixed to the platform, in order."""
        return tuple(b for b in self.bodies if b.frame == PLATFORM_FRAME)

    @property
    def obstacles(self) -> tuple[SceneBody, ...]:
        """The bodies fixed in the base, in order."""
        return tuple(b for b in self.bodies if b.frame == BASE_FRAME)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of every body, in order."""
        return tuple(b.name for b in self.bodies)

    def body(self, name: str) -> SceneBody:
        """The body ``name``.

        Raises:
            SceneNameError: no body of that name (the nearest is suggested).
        """
        for b in self.bodies:
            if b.name == name:
                return b
        raise SceneNameError(name, f"no such body in the scene{did_you_mean(name, self.names)}; "
                                   f"bodies: {', '.join(self.names) or 'none'}")

    def __len__(self) -> int:
        return len(self.bodies)

    def __iter__(self) -> Iterator[SceneBody]:
        return iter(self.bodies)

    def __contains__(self, name: object) -> bool:
        return any(b.name == name for b in self.bodies)

    def __repr__(self) -> str:
        def part(bodies: tuple[SceneBody, ...]) -> str:
            return "[" + ", ".join(f"{b.name}: {b.shape!r}" for b in bodies) + "]"

        return f"Scene(samples={part(self.samples)}, obstacles={part(self.obstacles)})"

    # -- Pinocchio -----------------------------------------------------------------------
    def geometry_objects(
        self,
        platform_joint_id: int,
        joint_M_platform: pin.SE3 | None = None,
        platform_frame_id: int | None = None,
    ) -> list[pin.GeometryObject]:
        r"""New :class:`pinocchio.GeometryObject` of every body, in order (:meth:`kinds` gives their kinds).

        A sample's parent joint is ``platform_joint_id`` and its placement in that joint
        :math:`{}^J M_P \, {}^P M_S`, with ``joint_M_platform`` :math:`= {}^J M_P` the placement
        of the platform frame ``P`` in its joint (the frame's ``placement``; identity if
        ``None``) and :math:`{}^P M_S` the body's placement; its parent frame is
        ``platform_frame_id`` (left unset, as pinocchio's reduced constructor does, if ``None``).
        An obstacle's parent joint and frame are the universe (0), its placement
        :math:`{}^B M_O`. Colours: :data:`SAMPLE_RGBA` and :data:`OBSTACLE_RGBA`. A mesh
        keeps its path and scale (for viewers that load the file).

        Raises:
            ArgumentTypeError, OutOfRangeError: ``platform_joint_id`` not an integer >= 1,
                ``platform_frame_id`` not an integer >= 0.
            ArgumentTypeError, PlacementError: ``joint_M_platform`` not a rigid ``pin.SE3``.
        """
        jp = integer("platform_joint_id", platform_joint_id, lo=1)
        fp = None if platform_frame_id is None else integer("platform_frame_id", platform_frame_id, lo=0)
        jMp = pin.SE3.Identity() if joint_M_platform is None else check_placement(
            "joint_M_platform", joint_M_platform)
        return [_geometry_object(b, jp, fp, jMp) for b in self.bodies]

    def kinds(self) -> tuple[tuple[str, str], ...]:
        """``(name, kind)`` of every body, in the order of :meth:`geometry_objects`; kind
        ``"sample"`` or ``"obstacle"``."""
        return tuple((b.name, b.kind) for b in self.bodies)

    def input_files(self) -> tuple[Path, ...]:
        """The mesh files of its bodies (:mod:`smarpod_pin.inputs`)."""
        return tuple(Path(b.shape.path) for b in self.bodies if isinstance(b.shape, Mesh))

    def check_names(self, robot_names: Iterable[str]) -> None:
        """Refuse a body named like one of ``robot_names`` (the robot's geometry objects).

        Raises:
            SceneNameError: a body's name is one of the robot's.
        """
        taken = set(robot_names)
        for b in self.bodies:
            if b.name in taken:
                raise SceneNameError(b.name, "is also the name of a geometry object of the robot")

    # -- files ---------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Scene:
        """Read and check a scene TOML file (format: the module's docstring).

        Relative mesh paths are taken relative to the file's folder.

        Raises:
            SceneFileError: missing or unreadable file, not UTF-8, TOML syntax error, or any
                schema error of :meth:`from_dict` (naming the body and the key).
        """
        p = path_arg("path", path)
        data = read_toml(
            p, SceneFileError, "scene file",
            f"nested too deep to parse; expected at most {MAX_DEPTH} levels "
            "(file > [[body]] array > body table > value array)",
            parse_float=Decimal,
        )
        return cls.from_dict(data, path=str(p), folder=Path(os.path.abspath(p)).parent)

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], path: str = "<dict>", folder: str | os.PathLike[str] = "."
    ) -> Scene:
        """Build from the parsed TOML mapping (see :meth:`from_file`), checked against the schema.

        Floats may be ``float`` or :class:`decimal.Decimal` (what :meth:`from_file` reads, for an
        exact conversion to SI). ``folder``: where relative mesh paths start.

        Raises:
            SceneFileError: naming ``path``, the body (``body[i]`` and its name) and the key.
        """
        if not isinstance(data, dict):
            raise SceneFileError(path, "", f"must be a table of keys, got {_kind(data)}")
        deep = nesting_too_deep(data, MAX_DEPTH)
        if deep is not None:
            raise SceneFileError(path, deep, f"tables or arrays nested deeper than the format's {MAX_DEPTH} "
                                             "levels (file > [[body]] array > body table > value array)")
        reject_unknown(data, _TOP_KEYS, "top-level key", lambda key, why: SceneFileError(path, key, why))
        schema = data.get("schema")
        if type(schema) is not int or schema != SCHEMA_VERSION:
            raise SceneFileError(path, "schema", f"expected schema = {SCHEMA_VERSION} (an integer), got "
                                                 f"{schema!r}")
        bodies = data.get("body", [])
        if not isinstance(bodies, list) or not all(isinstance(b, dict) for b in bodies):
            raise SceneFileError(path, "body", f"must be an array of tables [[body]], got {_kind(bodies)}")
        out: list[SceneBody] = []
        for i, table in enumerate(bodies):
            body = _read_body(path, Path(folder), i, table)
            if body.name in (b.name for b in out):
                raise SceneFileError(path, f"body[{i}].name", "already names another body of the scene "
                                     "(names must be unique)", body.name)
            out.append(body)
        return cls(tuple(out))

    def toml_text(self, folder: str | os.PathLike[str] | None = None) -> str:
        """The scene as TOML text that :meth:`from_file` reads back to an equal scene.

        ``folder``: the folder of the file to be; a mesh inside it is written with a path
        relative to it, any other with its absolute path (``None``: every path absolute).
        """
        base = None if folder is None else Path(os.path.abspath(folder))
        lines = [
            "# smarpod-pin scene file: samples (frame = \"platform\", placed in P, origin E) and",
            "# obstacles (frame = \"base\", placed in B). Lengths in mm, angles in deg; rpy_deg =",
            "# [roll, pitch, yaw] as in URDF: R = Rz(yaw) Ry(pitch) Rx(roll).",
            f"schema = {SCHEMA_VERSION}",
        ]
        for b in self.bodies:
            lines += ["", "[[body]]", *_body_lines(b, base)]
        return "\n".join(lines) + "\n"

    def to_toml(self, path: str | os.PathLike[str]) -> Path:
        """Write the scene to ``path`` atomically (:mod:`smarpod_pin.atomic`); returns the path.

        Mesh paths inside the file's folder are written relative to it (the folder can move).

        Raises:
            OutputFileError: ``path`` cannot be written (a folder, a missing folder...), or is one
                of the scene's mesh files (:mod:`smarpod_pin.inputs`).
        """
        p = check_output(path_arg("path", path), "path", self)
        return write_text(p, self.toml_text(Path(os.path.abspath(p)).parent))


def _geometry_object(b: SceneBody, jp: int, fp: int | None, jMp: pin.SE3) -> pin.GeometryObject:
    """The geometry object of one body (see :meth:`Scene.geometry_objects`)."""
    sample = b.frame == PLATFORM_FRAME
    joint, frame, placement = (jp, fp, jMp * b.placement) if sample else (0, 0, b.placement)
    geom = b.shape.collision_geometry()
    if frame is None:
        go = pin.GeometryObject(b.name, joint, placement, geom)
    else:
        go = pin.GeometryObject(b.name, joint, frame, placement, geom)
    if isinstance(b.shape, Mesh):
        go.meshPath = b.shape.path
        go.meshScale = np.array(b.shape.scale)
        go.overrideMaterial = True
    go.meshColor = np.array(SAMPLE_RGBA if sample else OBSTACLE_RGBA)
    return go


# -- collision pairs -----------------------------------------------------------------------
#: Kinds of the robot's geometry objects :func:`scene_pairs` takes: the base plate, a leg's mount
#: (fixed to the base), a leg's moving parts (``"leg"``; ``"stage"`` and ``"rotule_body"`` as the
#: collision checker names them), the platform.
ROBOT_KINDS: tuple[str, ...] = ("base", "mount", "leg", "stage", "rotule_body", "platform")
#: Categories of the pairs :func:`scene_pairs` gives.
SCENE_CATEGORIES: tuple[str, ...] = (
    "sample-obstacle", "sample-leg", "sample-base", "platform-obstacle", "leg-obstacle"
)
_MOVING_LEG = ("leg", "stage", "rotule_body")


@dataclass(frozen=True)
class ScenePair:
    """A pair of geometry objects a collision checker must test.

    Attributes:
        first: The scene body (the sample, for a sample-obstacle pair).
        second: The robot's geometry object, or the obstacle.
        category: One of :data:`SCENE_CATEGORIES`.
        reason: Why it is checked.
    """

    first: str
    second: str
    category: str
    reason: str


def classify_scene_pair(body_kind: str, other_kind: str) -> tuple[str, str]:
    """``(category, reason)`` of a scene body (``"sample"`` or ``"obstacle"``) against an object of
    kind ``other_kind`` (one of :data:`ROBOT_KINDS`, or ``"sample"``/``"obstacle"``); category
    ``"excluded"`` when the pair is never checked.

    Checked: sample-obstacle, sample-leg (the moving parts and the mounts), sample-base,
    platform-obstacle, leg-obstacle (the moving parts). Excluded: sample-platform and
    sample-sample (carried together), obstacle-obstacle, obstacle-base and obstacle-mount
    (all fixed in the chamber: their relative placement never changes).
    """
    kinds = {body_kind, other_kind}
    if kinds == {"sample", "obstacle"}:
        return "sample-obstacle", "a sample against an obstacle"
    if body_kind == "sample":
        if other_kind in (*_MOVING_LEG, "mount"):
            return "sample-leg", "a sample against a leg"
        if other_kind == "base":
            return "sample-base", "a sample against the base plate"
        return "excluded", "carried by the platform with it: their relative placement never changes"
    if other_kind == "platform":
        return "platform-obstacle", "the platform against an obstacle"
    if other_kind in _MOVING_LEG:
        return "leg-obstacle", "a leg against an obstacle"
    return "excluded", "both fixed in the chamber: their relative placement never changes"


def scene_pairs(scene: Scene, robot_objects: Iterable[tuple[str, str]]) -> tuple[ScenePair, ...]:
    """The pairs to check between the scene and the robot, and within the scene.

    ``robot_objects``: ``(name, kind)`` of each geometry object of the robot's collision model,
    kind one of :data:`ROBOT_KINDS` (:func:`robot_object_kinds` gives them for an assembly).
    Order: for each scene body, the robot's objects in the given order; then the
    sample-obstacle pairs (sample first). The checker adds :meth:`Scene.geometry_objects` to
    (a copy of) its collision model and a ``pin.CollisionPair`` of the two ids
    (``getGeometryId(first)``, ``getGeometryId(second)``) for each pair; see
    :func:`classify_scene_pair` for what is excluded.

    Raises:
        UnknownOptionError: an unknown robot kind.
        SceneNameError: a scene body named like one of the robot's objects.
    """
    robot = [(str(n), k) for n, k in robot_objects]
    for n, k in robot:
        if k not in ROBOT_KINDS:
            raise UnknownOptionError(f"kind of robot object {n!r}", k, ROBOT_KINDS)
    scene.check_names(n for n, _ in robot)
    pairs = []
    for b in scene:
        for n, k in robot:
            category, reason = classify_scene_pair(b.kind, k)
            if category != "excluded":
                pairs.append(ScenePair(b.name, n, category, f"{reason} ({b.name} against {n})"))
    for s in scene.samples:
        for o in scene.obstacles:
            why = f"sample {s.name} against obstacle {o.name}"
            pairs.append(ScenePair(s.name, o.name, "sample-obstacle", why))
    return tuple(pairs)


def robot_object_kinds(assembly: Assembly, geometry_model: pin.GeometryModel | None = None) -> list[
        tuple[str, str]]:
    """``(name, kind)`` of each object of the assembly's collision model (or ``geometry_model``):
    ``"platform"`` on the platform joint, ``"leg"`` on a leg joint, ``"base"`` for the base
    plate, ``"mount"`` for another object fixed to the universe (a leg's mount)."""
    gm = assembly.collision_model if geometry_model is None else geometry_model
    leg_joints = {j for leg in assembly.legs for j in leg.joint_ids}
    out = []
    for go in gm.geometryObjects:
        j = go.parentJoint
        if j == assembly.platform_joint_id:
            kind = "platform"
        elif j in leg_joints:
            kind = "leg"
        else:
            kind = "base" if go.name.startswith(BASE_PLATE) else "mount"
        out.append((go.name, kind))
    return out


# -- scene files ---------------------------------------------------------------------------
SCHEMA_VERSION = 1
#: Deepest nesting of the format (the file counts 1): file > ``[[body]]`` array > body table > value array.
MAX_DEPTH = 4
_TOP_KEYS: tuple[str, ...] = ("schema", "body")
_COMMON_KEYS: tuple[str, ...] = ("name", "frame", "shape", "xyz_mm", "rpy_deg")
#: Keys of each shape: (key, required).
_SHAPE_KEYS: dict[str, tuple[tuple[str, bool], ...]] = {
    "box": (("size_mm", True),),
    "cylinder": (("radius_mm", True), ("length_mm", True)),
    "sphere": (("radius_mm", True),),
    "cone": (("radius_mm", True), ("length_mm", True)),
    "mesh": (("path", True), ("scale", False)),
}
_ALL_KEYS: tuple[str, ...] = (*_COMMON_KEYS, *dict.fromkeys(k for ks in _SHAPE_KEYS.values() for k, _ in ks))
#: One millimetre [m], one degree [rad] and one, as decimals (exact conversions: smarpod_pin.decimal_units).
_MM, _DEG, _ONE = decimal_units.MM, decimal_units.DEG, decimal_units.ONE
_si, _exact_text = decimal_units.to_si, decimal_units.exact_text


def _list(values: Sequence[float], factor: Decimal) -> str:
    return "[" + ", ".join(_exact_text(v, factor) for v in values) + "]"


def _body_lines(b: SceneBody, folder: Path | None) -> list[str]:
    """The ``[[body]]`` table of one body."""
    s = b.shape
    text = toml_writer.string
    lines = [f"name = {text(b.name)}", f"frame = {text(b.frame)}", f"shape = {text(s.kind)}"]
    if isinstance(s, Box):
        lines.append(f"size_mm = {_list(s.size, _MM)}")
    elif isinstance(s, Cylinder | Cone):
        lines += [f"radius_mm = {_exact_text(s.radius, _MM)}", f"length_mm = {_exact_text(s.length, _MM)}"]
    elif isinstance(s, Sphere):
        lines.append(f"radius_mm = {_exact_text(s.radius, _MM)}")
    elif isinstance(s, Mesh):
        scale = _exact_text(s.scale[0], _ONE) if len(set(s.scale)) == 1 else _list(s.scale, _ONE)
        lines += [f"path = {text(_mesh_path_text(s.path, folder), 'mesh path')}", f"scale = {scale}"]
    lines += [f"xyz_mm = {_list(b.xyz, _MM)}", f"rpy_deg = {_list(b.rpy, _DEG)}"]
    return lines


def _mesh_path_text(path: str, folder: Path | None) -> str:
    """``path`` relative to ``folder`` (with ``/``) when inside it, else absolute."""
    if folder is not None:
        try:
            return Path(path).relative_to(folder).as_posix()
        except ValueError:
            pass
    return path


def _read_body(path: str, folder: Path, i: int, t: dict[str, Any]) -> SceneBody:
    """Body ``i`` of the file: known keys, a valid name, frame and shape, its dimensions and placement."""
    where = f"body[{i}]"
    raw_name = t.get("name")
    name = raw_name if isinstance(raw_name, str) else ""

    def fail(key: str, reason: str) -> SceneFileError:
        return SceneFileError(path, f"{where}.{key}" if key else where, reason, name)

    reject_unknown(t, _ALL_KEYS, "key", fail)

    if raw_name is None:
        raise fail("name", "missing key 'name' (a string)")
    try:
        check_name(raw_name)
    except SceneNameError as exc:
        raise fail("name", f"{raw_name!r}: {exc.reason}") from exc
    frame = _word(t, "frame", FRAMES, fail)
    kind = _word(t, "shape", tuple(SHAPES), fail)
    keys = _SHAPE_KEYS[kind]
    valid = (*_COMMON_KEYS, *(k for k, _ in keys))
    for k in t:
        if k not in valid:
            raise fail(k, f"not a key of a {kind} body{did_you_mean(k, valid)}; a {kind} takes: "
                          f"{', '.join(valid)}")
    for k, required in keys:
        if required and k not in t:
            raise fail(k, f"missing key {k!r} of a {kind} body")
    shape = _read_shape(t, kind, folder, fail)
    xyz = _read_numbers(t, "xyz_mm", 3, "mm", fail, default=(0, 0, 0), bound=MAX_LENGTH)
    rpy = _read_numbers(t, "rpy_deg", 3, "deg", fail, default=(0, 0, 0))
    try:
        return SceneBody(raw_name, shape, xyz, rpy, frame)  # type: ignore[arg-type]
    except InvalidInputError as exc:  # pragma: no cover - every value is checked above
        raise fail("", str(exc)) from exc


def _word(t: dict[str, Any], key: str, valid: tuple[str, ...], fail: Any) -> str:
    """A string key that must be one of ``valid``."""
    if key not in t:
        raise fail(key, f"missing key {key!r}; expected one of: {', '.join(map(repr, valid))}")
    v = t[key]
    if not isinstance(v, str) or v not in valid:
        hint = did_you_mean(v, valid) if isinstance(v, str) else ""
        raise fail(key, f"must be one of {', '.join(map(repr, valid))}, got {_show(v)}{hint}")
    return v


def _read_shape(t: dict[str, Any], kind: str, folder: Path, fail: Any) -> Shape:
    """The shape of a body table, in SI."""
    if kind == "box":
        return Box(_read_numbers(t, "size_mm", 3, "mm", fail, must_be_positive=True))  # type: ignore[arg-type]
    if kind == "sphere":
        return Sphere(_read_numbers(t, "radius_mm", None, "mm", fail, must_be_positive=True)[0])
    if kind in ("cylinder", "cone"):
        r = _read_numbers(t, "radius_mm", None, "mm", fail, must_be_positive=True)[0]
        n = _read_numbers(t, "length_mm", None, "mm", fail, must_be_positive=True)[0]
        return SHAPES[kind](r, n)  # type: ignore[call-arg]
    p = t["path"]
    if not isinstance(p, str) or not p:
        raise fail("path", f"must be a non-empty string (a mesh file), got {_show(p)}")
    count = 3 if isinstance(t.get("scale"), list) else None
    scale = _read_numbers(t, "scale", count, "", fail, default=(1,), must_be_positive=True, factor=_ONE)
    full = Path(os.path.abspath(Path(folder) / p))
    try:
        return Mesh(full, scale if count else scale[0])
    except MeshFileError as exc:
        raise fail("path", f"{exc.path}: {exc.reason}") from exc
    except InvalidInputError as exc:
        raise fail("scale", str(exc)) from exc


def _read_numbers(
    t: dict[str, Any],
    key: str,
    count: int | None,
    unit: str,
    fail: Any,
    *,
    default: tuple[int, ...] | None = None,
    must_be_positive: bool = False,
    bound: float | None = None,
    factor: Decimal | None = None,
) -> tuple[float, ...]:
    """Key ``key`` in SI: a number (``count`` None) or a list of ``count`` numbers, not booleans or
    strings, finite; positive and at most :data:`MAX_LENGTH` if ``must_be_positive`` (for lengths), of
    magnitude at most ``bound`` [SI] if given."""
    f = factor if factor is not None else {"mm": _MM, "deg": _DEG}[unit]
    u = f" {unit}" if unit else ""
    what = "a number" if count is None else f"a list of {count} numbers"
    if key not in t:
        if default is None:  # pragma: no cover - required keys are checked before
            raise fail(key, f"missing key {key!r}")
        return tuple(float(x) for x in default)
    raw = t[key]
    if (count is None) == isinstance(raw, list) or (count is not None and len(raw) != count):
        raise fail(key, f"must be {what}{f' [{unit}]' if unit else ''}, got {_show(raw)} ({_kind(raw)})")
    items = [raw] if count is None else raw
    out = []
    for i, x in enumerate(items):
        at = "value" if count is None else f"value[{i}]"
        if isinstance(x, bool) or not isinstance(x, int | float | Decimal):
            raise fail(key, f"{at} must be numeric (an integer or a float{u}), got {_show(x)} ({_kind(x)})")
        d = Decimal(repr(x)) if isinstance(x, float) else Decimal(x)
        si = _si(d, f) if d.is_finite() else float("nan")
        if not np.isfinite(si):
            raise fail(key, f"{at} must be finite, got {_show(x)}{u}")
        limit = MAX_LENGTH if must_be_positive and unit == "mm" else bound
        if must_be_positive and not d > 0:
            raise fail(key, f"{at} must be positive (> 0{u}), got {_show(x)}{u}")
        if limit is not None and abs(si) > limit:
            raise fail(key, f"{at} must be at most {limit / float(_MM):g} mm in magnitude, got {_show(x)}{u}")
        out.append(si)
    return tuple(out)


__all__ = [
    "BASE_FRAME",
    "FRAMES",
    "MAX_LENGTH",
    "OBSTACLE_RGBA",
    "ORTHONORMAL_TOLERANCE",
    "PLATFORM_FRAME",
    "ROBOT_KINDS",
    "SAMPLE_RGBA",
    "SCENE_CATEGORIES",
    "SHAPES",
    "Box",
    "Cone",
    "Cylinder",
    "Mesh",
    "Scene",
    "SceneBody",
    "ScenePair",
    "Shape",
    "Sphere",
    "check_name",
    "check_placement",
    "classify_scene_pair",
    "robot_object_kinds",
    "scene_pairs",
]
