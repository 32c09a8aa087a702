"""Overlays drawn over the robot: point clouds, triangle meshes and polylines, from plain arrays.

Every coordinate is in the base frame ``B`` [m]; colours are RGB in [0, 1]. The
overlays take plain numpy arrays so that any module's output can be shown: a
workspace sample (points, coloured by whether each is reachable), a singularity
map (points coloured by a scalar such as a condition number), a workspace
polytope (its vertices and triangles, or its convex hull), a platform path.

A pose's translation ``(x, y, z)`` is a displacement of the pivot from home, not a
point of ``B``: add ``robot.home_position`` (``E`` at home) to place pivot
positions of the default pivot in ``B``.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, length_array
from ..exceptions import InvalidInputError, ShapeError


def _rgb_int(rgb: NDArray) -> int:
    """``0xRRGGBB`` of an RGB colour in [0, 1]."""
    r, g, b = (round(255 * float(c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def _colour_array(name: str, value: ArrayLike, n: int) -> NDArray:
    """RGB colours (n, 3) in [0, 1] from one colour (3,) or one per item (n, 3)."""
    c = np.asarray(value, dtype=float)
    if c.shape == (3,):
        c = np.broadcast_to(c, (n, 3))
    c = finite_array(name, c, (n, 3), f"(3,) or ({n}, 3), RGB in [0, 1]")
    if c.min(initial=0.0) < 0.0 or c.max(initial=0.0) > 1.0:
        bad = c[(c < 0.0) | (c > 1.0)][0]
        raise InvalidInputError(f"{name} must be RGB in [0, 1], got a component {bad!r}")
    return np.ascontiguousarray(c)


def colours_from_values(
    values: ArrayLike, cmap: str = "viridis", vmin: float | None = None, vmax: float | None = None
) -> NDArray:
    """RGB colours (N, 3) of scalars ``values`` (N,) through a matplotlib colour map.

    ``vmin`` and ``vmax`` (default: the values' range) map to the two ends of the
    map; values outside are clipped.

    Raises:
        ShapeError, NonFiniteInputError: ``values`` is not a finite (N,) array.
        InvalidInputError: unknown colour map or ``vmin > vmax``.
    """
    v = finite_array("values", values, (None,), "(N,)")
    import matplotlib  # the package's plotting library, imported only when used

    try:
        cm = matplotlib.colormaps[cmap]
    except KeyError as exc:
        raise InvalidInputError(f"unknown colour map {cmap!r}") from exc
    lo = float(vmin) if vmin is not None else float(v.min()) if len(v) else 0.0
    hi = float(vmax) if vmax is not None else float(v.max()) if len(v) else 1.0
    if lo > hi:
        raise InvalidInputError(f"vmin {lo!r} is above vmax {hi!r}")
    t = np.zeros_like(v) if hi == lo else np.clip((v - lo) / (hi - lo), 0.0, 1.0)
    return np.asarray(cm(t))[:, :3]


@dataclass(frozen=True)
class PointCloud:
    """Points drawn as squares of ``size`` [m].

    Attributes:
        points: Positions (N, 3) [m] in ``B``.
        colours: RGB (N, 3) in [0, 1].
        size: Side of each point [m] (it shrinks with distance like the scene).
    """

    points: NDArray
    colours: NDArray
    size: float

    def meshcat_object(self) -> mg.Points:
        """The meshcat object (positions and colours as float32 columns)."""
        return mg.PointCloud(
            self.points.T.astype(np.float32), self.colours.T.astype(np.float32), size=self.size
        )


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh.

    Attributes:
        vertices: Vertices (V, 3) [m] in ``B``.
        faces: Triangles (F, 3), indices into ``vertices``.
        colour: RGB (3,) in [0, 1] of the whole mesh, used when ``vertex_colours`` is None.
        vertex_colours: RGB (V, 3) in [0, 1] per vertex, or None.
        opacity: 1 is opaque, 0 invisible.
        wireframe: Draw the edges only.
    """

    vertices: NDArray
    faces: NDArray
    colour: NDArray
    vertex_colours: NDArray | None
    opacity: float
    wireframe: bool

    def meshcat_object(self) -> mg.Mesh:
        """The meshcat object (Lambert material, both faces lit)."""
        geom = mg.TriangularMeshGeometry(self.vertices, self.faces, color=self.vertex_colours)
        mat = mg.MeshLambertMaterial(
            color=0xFFFFFF if self.vertex_colours is not None else _rgb_int(self.colour),
            opacity=self.opacity,
            transparent=self.opacity < 1.0,
            wireframe=self.wireframe,
            vertexColors=self.vertex_colours is not None,
        )
        return mg.Mesh(geom, mat)


@dataclass(frozen=True)
class Polyline:
    """A line through points, in order.

    Attributes:
        points: Vertices (N, 3) [m] in ``B``.
        colour: RGB (3,) in [0, 1].
    """

    points: NDArray
    colour: NDArray

    def meshcat_object(self) -> mg.Line:
        """The meshcat object."""
        geom = mg.PointsGeometry(self.points.T.astype(np.float32))
        return mg.Line(geom, mg.LineBasicMaterial(color=_rgb_int(self.colour)))


Overlay = PointCloud | Mesh | Polyline


def point_cloud(
    points: ArrayLike,
    colours: ArrayLike | None = None,
    values: ArrayLike | None = None,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    size: float = 4e-4,
) -> PointCloud:
    """Check and build a :class:`PointCloud`.

    Args:
        points: Positions (N, 3) [m] in ``B``.
        colours: One RGB (3,) or one per point (N, 3), in [0, 1]; default a blue.
        values: Scalars (N,) coloured through ``cmap`` (instead of ``colours``).
        cmap, vmin, vmax: As :func:`colours_from_values`.
        size: Side of each point [m], > 0.
    """
    P = length_array("points", points, (None, 3), "(N, 3) [m]")
    n = len(P)
    if colours is not None and values is not None:
        raise InvalidInputError("give colours or values, not both")
    if values is not None:
        v = finite_array("values", values, (None,), f"({n},)")
        if len(v) != n:
            raise ShapeError("values", f"({n},), one per point", v.shape)
        c = colours_from_values(v, cmap, vmin, vmax)
    else:
        c = _colour_array("colours", (0.12, 0.47, 0.71) if colours is None else colours, n)
    return PointCloud(P, c, _positive("size", size))


def mesh(
    vertices: ArrayLike,
    faces: ArrayLike,
    colour: ArrayLike = (0.12, 0.47, 0.71),
    vertex_colours: ArrayLike | None = None,
    opacity: float = 0.35,
    wireframe: bool = False,
) -> Mesh:
    """Check and build a :class:`Mesh` (arguments as its attributes).

    Raises:
        ShapeError: wrong shapes.
        InvalidInputError: a face index outside ``[0, V)``, a colour outside [0, 1],
            an opacity outside [0, 1].
    """
    V = length_array("vertices", vertices, (None, 3), "(V, 3) [m]")
    idx = np.asarray(faces)
    if idx.ndim != 2 or idx.shape[1] != 3 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
        raise ShapeError("faces", "(F, 3) integer indices into the vertices", idx.shape)
    n_v = len(V)
    outside = (idx < 0) | (idx >= n_v)
    if outside.any():
        bad = int(idx[outside][0])
        raise InvalidInputError(f"faces index vertex {bad}, outside [0, {len(V)})")
    col = _colour_array("colour", colour, 1)[0]
    vcol = None if vertex_colours is None else _colour_array("vertex_colours", vertex_colours, len(V))
    op = float(opacity)
    if not 0.0 <= op <= 1.0:
        raise InvalidInputError(f"opacity must be in [0, 1], got {opacity!r}")
    return Mesh(V, idx.astype(np.uint32), col, vcol, op, bool(wireframe))


def convex_hull(points: ArrayLike, **kwargs: object) -> Mesh:
    """:class:`Mesh` of the convex hull of ``points`` (N, 3) [m] (needs scipy).

    Keyword arguments as :func:`mesh` (``colour``, ``opacity``, ``wireframe``).

    Raises:
        InvalidInputError: fewer than 4 points, or all in one plane.
    """
    P = length_array("points", points, (None, 3), "(N, 3) [m]")
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(P)
    except (QhullError, ValueError) as exc:
        raise InvalidInputError(
            f"the convex hull of {len(P)} points needs at least 4 points not all in one plane: {exc}"
        ) from exc
    return mesh(P, hull.simplices, **kwargs)  # type: ignore[arg-type]


def polyline(points: ArrayLike, colour: ArrayLike = (0.85, 0.1, 0.1)) -> Polyline:
    """Check and build a :class:`Polyline` through ``points`` (N, 3) [m], N >= 2."""
    P = length_array("points", points, (None, 3), "(N, 3) [m]")
    if len(P) < 2:
        raise ShapeError("points", "(N, 3) with N >= 2", P.shape)
    return Polyline(P, _colour_array("colour", colour, 1)[0])


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise InvalidInputError(f"{name} must be a finite positive length [m], got {value!r}")
    return v


__all__ = [
    "Mesh",
    "Overlay",
    "PointCloud",
    "Polyline",
    "colours_from_values",
    "convex_hull",
    "mesh",
    "point_cloud",
    "polyline",
]
