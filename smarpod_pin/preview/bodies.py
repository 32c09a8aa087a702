r"""Bodies a preview draws beside the robot's own: the scene's samples and obstacles, and highlights.

**The scene.** A :class:`~smarpod_pin.scene.Scene` lists samples (placed in the platform frame
``P``, origin ``E``; they move with the platform) and obstacles (placed in the base frame
``B``; they never move). A preview draws each body from its shape, in metres:

- samples at ``/meshcat/scene/samples/<name>``, in the scene's sample colour
  (:data:`~smarpod_pin.scene.SAMPLE_RGBA`, semi-transparent green); in an animation each
  sample has one key per frame, as the robot's bodies;
- obstacles at ``/meshcat/scene/obstacles/<name>``, in the obstacle colour
  (:data:`~smarpod_pin.scene.OBSTACLE_RGBA`, semi-transparent red), placed once.

Their placements in ``B`` come from Pinocchio: :meth:`Scene.geometry_objects
<smarpod_pin.scene.Scene.geometry_objects>` puts a sample on the platform joint at
:math:`{}^J M_P\, {}^P M_S` and an obstacle on the universe at :math:`{}^B M_O`, and
:func:`pinocchio.updateGeometryPlacements` gives :math:`{}^B M` for every frame's
configuration: the placements a collision check uses. The robot's ``opacity`` does not
apply to them (their colours are already translucent); meshcat's control panel hides
``scene``, ``samples`` or ``obstacles`` with a click.

**Shapes.** Boxes and spheres are meshcat's primitives (symmetric: no orientation to get
wrong). Cylinders and cones are drawn as triangle meshes built here in the body's own
frame, axis along its ``z`` (a cone's apex at :math:`z = +\ell/2`, its base disc at
:math:`z = -\ell/2`, as coal's), rather than as three.js cylinders (axis ``y``) turned by an
intrinsic transform, which meshcat sends row by row and three.js reads column by column
(the turn would be inverted). A mesh is drawn from its triangles (already in metres, so
no file is read and no scale applied).

**Highlights.** :meth:`Preview.highlight <smarpod_pin.preview.scene.Preview.highlight>`
marks a frame (the first pose of a path that violates something): the bodies named (the
robot's geometry objects or the scene's bodies) are drawn again, opaque red
(:data:`HIGHLIGHT_RGBA`), where they are in that frame, at
``/meshcat/highlight/frame_<k>/<name>``; they stay in view for the whole animation, so the
page shows where the path fails while the robot moves.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import coal
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..assembly import SOCKET, Assembly
from ..exceptions import ArgumentTypeError, InvalidInputError
from ..scene import Box, Cone, Cylinder, Mesh, Scene, SceneBody, Shape, Sphere

SCENE = "scene"
"""meshcat node of the scene: ``/meshcat/scene/samples/<name>`` and ``/meshcat/scene/obstacles/<name>``."""
SAMPLES = "samples"
"""Node of the samples under :data:`SCENE`."""
OBSTACLES = "obstacles"
"""Node of the obstacles under :data:`SCENE`."""
HIGHLIGHT = "highlight"
"""meshcat node of the highlights: ``/meshcat/highlight/frame_<k>/<name>``."""
HIGHLIGHT_RGBA: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.9)
"""Colour (RGBA in [0, 1]) of highlighted bodies: red, nearly opaque."""
SEGMENTS = 48
"""Sides of the polygon approximating a cylinder's or a cone's circle."""


def scene_node(body: SceneBody) -> str:
    """Node of ``body`` under ``/meshcat``: ``scene/samples/<name>`` or ``scene/obstacles/<name>``."""
    return f"{SCENE}/{SAMPLES if body.kind == 'sample' else OBSTACLES}/{body.name}"


def highlight_node(frame: int, name: str) -> str:
    """Node of a highlighted body under ``/meshcat``: ``highlight/frame_<frame>/<name>``."""
    return f"{HIGHLIGHT}/frame_{frame}/{name}"


def check_scene(scene: Any, assembly: Assembly) -> Scene:
    """``scene`` (``None``: an empty one) checked: a :class:`Scene` whose names are not the robot's.

    Raises:
        ArgumentTypeError: not a :class:`Scene`.
        SceneNameError: a body named like a geometry object of the robot (visual or collision).
    """
    if scene is None:
        return Scene()
    if not isinstance(scene, Scene):
        raise ArgumentTypeError("scene", scene, "a smarpod_pin.Scene (Scene.from_file reads one)")
    scene.check_names(robot_names(assembly))
    return scene


def robot_names(assembly: Assembly) -> tuple[str, ...]:
    """Names of the robot's geometry objects: the collision model's, then the visual model's others."""
    names = [go.name for go in assembly.collision_model.geometryObjects]
    names += [go.name for go in assembly.visual_model.geometryObjects if go.name not in names]
    return tuple(names)


def scene_model(assembly: Assembly, scene: Scene) -> pin.GeometryModel:
    """A geometry model of the scene's bodies, in the scene's order, as a collision check places them.

    Samples on the platform joint at :math:`{}^J M_P\\, {}^P M_S`, obstacles on the universe at
    :math:`{}^B M_O` (:meth:`Scene.geometry_objects`), colours from the scene; a mesh's
    ``meshPath`` is cleared and its ``meshScale`` set to 1: its geometry already holds the
    scaled triangles [m], which is what a preview draws and frames.
    """
    jMp = assembly.model.frames[assembly.platform_frame_id].placement
    gm = pin.GeometryModel()
    for go in scene.geometry_objects(assembly.platform_joint_id, jMp, assembly.platform_frame_id):
        go.meshPath = ""
        go.meshScale = np.ones(3)
        gm.addGeometryObject(go)
    return gm


# -- shapes to meshcat geometries ---------------------------------------------------------
def _circle(radius: float, n: int = SEGMENTS) -> NDArray:
    """Points (n, 2) [m] of a regular polygon of circumradius ``radius``, counter-clockwise from +x."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def _disc(ring: NDArray, z: float, up: bool, start: int) -> tuple[NDArray, NDArray]:
    """A flat disc at height ``z``: vertices (n + 1, 3) (the centre last) and faces (n, 3), facing
    ``+z`` if ``up`` (counter-clockwise seen from above), else ``-z``; indices offset by ``start``."""
    n = len(ring)
    v = np.vstack([np.column_stack([ring, np.full(n, z)]), [[0.0, 0.0, z]]])
    k = np.arange(n)
    c = np.full(n, n)
    f = np.stack([c, k, (k + 1) % n] if up else [c, (k + 1) % n, k], axis=1)
    return v, f + start


def cylinder_mesh(radius: float, length: float, n: int = SEGMENTS) -> tuple[NDArray, NDArray]:
    """A closed cylinder of ``radius`` [m], axis ``z``, ``|z| <= length / 2`` [m], as coal's.

    Returns vertices (V, 3) [m] and outward-facing triangles (F, 3). The side and the two caps
    have their own vertices, so the viewer's vertex normals keep the rims sharp.
    """
    ring = _circle(radius, n)
    h = length / 2.0
    k = np.arange(n)
    lo = np.column_stack([ring, np.full(n, -h)])
    hi = np.column_stack([ring, np.full(n, h)])
    side_v = np.vstack([lo, hi])
    side_f = np.vstack([
        np.stack([k, (k + 1) % n, n + k], axis=1),
        np.stack([(k + 1) % n, n + (k + 1) % n, n + k], axis=1),
    ])
    top_v, top_f = _disc(ring, h, True, 2 * n)
    bot_v, bot_f = _disc(ring, -h, False, 3 * n + 1)
    return np.vstack([side_v, top_v, bot_v]), np.vstack([side_f, top_f, bot_f])


def cone_mesh(radius: float, length: float, n: int = SEGMENTS) -> tuple[NDArray, NDArray]:
    """A closed cone as coal's: base disc of ``radius`` [m] at ``z = -length / 2``, apex at
    ``z = +length / 2`` [m] (the last vertex). Vertices (V, 3) [m], outward-facing triangles (F, 3)."""
    ring = _circle(radius, n)
    h = length / 2.0
    k = np.arange(n)
    side_v = np.vstack([np.column_stack([ring, np.full(n, -h)]), [[0.0, 0.0, h]]])
    side_f = np.stack([k, (k + 1) % n, np.full(n, n)], axis=1)
    base_v, base_f = _disc(ring, -h, False, n)
    v = np.vstack([side_v[:n], base_v, side_v[n:]])  # side ring, base ring and centre, the apex last
    side_f = np.where(side_f == n, len(v) - 1, side_f)
    return v, np.vstack([side_f, base_f])


def shape_geometry(shape: Shape) -> mg.Geometry:
    """The meshcat geometry of a scene shape, in the body's frame [m] (see the module docstring).

    Raises:
        ArgumentTypeError: not one of the scene's shapes.
    """
    if isinstance(shape, Box):
        return mg.Box(list(shape.size))
    if isinstance(shape, Sphere):
        return mg.Sphere(shape.radius)
    if isinstance(shape, Cylinder):
        return mg.TriangularMeshGeometry(*cylinder_mesh(shape.radius, shape.length))
    if isinstance(shape, Cone):
        return mg.TriangularMeshGeometry(*cone_mesh(shape.radius, shape.length))
    if isinstance(shape, Mesh):
        return mg.TriangularMeshGeometry(shape.vertices, shape.triangles)
    raise ArgumentTypeError("shape", shape, "a Box, Cylinder, Sphere, Cone or Mesh")


def _bvh_triangles(geom: Any) -> tuple[NDArray, NDArray]:
    """Vertices (V, 3) [m] and triangles (F, 3) of a coal BVH model."""
    v = np.array(geom.vertices(), dtype=float).reshape(-1, 3)
    f = np.array([[geom.tri_indices(i)[k] for k in range(3)] for i in range(geom.num_tris)], dtype=np.int64)
    return v, f.reshape(-1, 3)


def coal_geometry(geom: coal.CollisionGeometry) -> mg.Geometry:
    """The meshcat geometry of a coal collision geometry (a robot's geometry object), in its frame [m].

    Boxes, spheres, cylinders, cones, capsules (as cylinders), BVH meshes and convex shapes, as
    coal holds them (what a collision check tests: no ``meshScale`` applied). Anything else
    is drawn as its local axis-aligned bounding box.
    """
    if isinstance(geom, coal.Box):
        return mg.Box((2.0 * np.asarray(geom.halfSide)).tolist())
    if isinstance(geom, coal.Sphere):
        return mg.Sphere(float(geom.radius))
    if isinstance(geom, coal.Cylinder | coal.Capsule):
        return mg.TriangularMeshGeometry(*cylinder_mesh(float(geom.radius), 2.0 * float(geom.halfLength)))
    if isinstance(geom, coal.Cone):
        return mg.TriangularMeshGeometry(*cone_mesh(float(geom.radius), 2.0 * float(geom.halfLength)))
    if isinstance(geom, coal.BVHModelBase):
        return mg.TriangularMeshGeometry(*_bvh_triangles(geom))
    if isinstance(geom, coal.ConvexBase):
        v = np.array(geom.points(), dtype=float).reshape(-1, 3)
        f = np.array([[geom.polygons(i)[k] for k in range(3)] for i in range(geom.num_polygons)])
        return mg.TriangularMeshGeometry(v, f.reshape(-1, 3))
    lo, hi = local_corners(geom)[[0, 7]]
    return mg.Box((hi - lo).tolist())


def material(rgba: ArrayLike) -> mg.MeshPhongMaterial:
    """A Phong material of colour ``rgba`` (4,) in [0, 1], transparent when alpha < 1."""
    r, g, b, a = (float(c) for c in np.asarray(rgba, dtype=float)[:4])
    colour = (round(255 * r) << 16) | (round(255 * g) << 8) | round(255 * b)
    return mg.MeshPhongMaterial(color=colour, opacity=a, transparent=a < 1.0)


def local_corners(geom: coal.CollisionGeometry, scale: ArrayLike = (1.0, 1.0, 1.0)) -> NDArray:
    """Corners (8, 3) [m] of the local axis-aligned bounding box of ``geom`` (coal's), scaled."""
    geom.computeLocalAABB()
    bb = geom.aabb_local
    lo, hi = np.array(bb.min_), np.array(bb.max_)
    corners = np.array([[(lo, hi)[k >> j & 1][j] for j in range(3)] for k in range(8)])
    return corners * np.asarray(scale, dtype=float)


# -- highlights ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Highlight:
    """A frame marked in a preview, and the bodies drawn red where they are in it.

    Attributes:
        frame: Index of the frame (0 for a still).
        names: Names of the bodies: the robot's geometry objects (collision or visual model)
            or the scene's bodies.
        rgba: Their colour, RGBA in [0, 1].
    """

    frame: int
    names: tuple[str, ...]
    rgba: tuple[float, float, float, float] = HIGHLIGHT_RGBA


def default_highlight(assembly: Assembly, scene: Scene) -> tuple[str, ...]:
    """What a highlight without names shows: the platform's collision shapes and every sample."""
    gm = assembly.collision_model
    mine = [go.name for go in gm.geometryObjects if go.parentJoint == assembly.platform_joint_id]
    return (*mine, *(b.name for b in scene.samples))


def check_highlight_names(names: Any, assembly: Assembly, scene: Scene) -> tuple[str, ...]:
    """``names`` (an iterable of strings) checked against the robot's and the scene's names,
    duplicates dropped (first kept).

    Raises:
        ArgumentTypeError: a string (not a list of names) or a name that is not a string.
        InvalidInputError: an unknown name, or no name.
    """
    if isinstance(names, str | bytes) or not isinstance(names, Iterable):
        raise ArgumentTypeError("names", names, "a list of body names (geometry objects or scene bodies)")
    known = (*robot_names(assembly), *scene.names)
    out: list[str] = []
    for n in names:
        if not isinstance(n, str):
            raise ArgumentTypeError("name of a highlighted body", n, "a string")
        if n not in known:
            from ..geometry import did_you_mean

            raise InvalidInputError(
                f"cannot highlight {n!r}: no geometry object or scene body of that name"
                f"{did_you_mean(n, known)}; bodies: {', '.join(known)}"
            )
        if n not in out:
            out.append(n)
    if not out:
        raise InvalidInputError("a highlight needs at least one body name (or names=None: the platform)")
    return tuple(out)


def names_of_reasons(
    assembly: Assembly, reasons: Sequence[Any], scene: Scene | None = None
) -> tuple[str, ...]:
    """The bodies a list of reasons (a pose's violations) concerns, for :meth:`Preview.highlight`.

    - a pair (a :class:`~smarpod_pin.workspace.collisions.Collision` or a
      :class:`~smarpod_pin.workspace.reachability.ClearanceViolation`: attributes ``first``
      and ``second``): both bodies;
    - a joint limit (a :class:`~smarpod_pin.exceptions.LimitViolation`: ``leg``, ``joint``):
      the collision shapes moved by that joint (joint ``<leg>_<joint>``); the rotule tilt
      (``joint = "rotule_tilt"``, a platform limit without a leg): the rotules and their
      sockets, whose contact it is (the shapes named ``*rotule*`` on the passive joint of the
      leg, or of every leg, then its socket ``<leg>_socket_0``); another limit without a leg:
      the platform's shapes.

    Names that are neither the robot's nor the scene's are skipped; order kept, no duplicate.
    """
    scene = Scene() if scene is None else scene
    known = set(robot_names(assembly)) | set(scene.names)
    model, gm = assembly.model, assembly.collision_model
    out: list[str] = []

    def add(names: Iterable[str]) -> None:
        out.extend(n for n in names if n in known and n not in out)

    for r in reasons:
        if hasattr(r, "first") and hasattr(r, "second"):
            add([str(r.first), str(r.second)])
        elif hasattr(r, "leg") and hasattr(r, "joint"):
            leg, joint = str(r.leg), str(r.joint)
            if joint.startswith("rotule"):
                for L in (L for L in assembly.legs if not leg or L.name == leg):
                    jid = _joint_id(model, f"{L.name}_passive")
                    on = [go.name for go in gm.geometryObjects if go.parentJoint == jid]
                    add([*([n for n in on if "rotule" in n] or on), f"{L.name}_{SOCKET}"])
                continue
            jid = assembly.platform_joint_id if not leg else _joint_id(model, f"{leg}_{joint}")
            add(go.name for go in gm.geometryObjects if go.parentJoint == jid)
    return tuple(out)


def _joint_id(model: pin.Model, name: str) -> int:
    """Id of the joint ``name`` of ``model``, or -1 when it has none of that name."""
    return int(model.getJointId(name)) if model.existJointName(name) else -1


__all__ = [
    "HIGHLIGHT",
    "HIGHLIGHT_RGBA",
    "OBSTACLES",
    "SAMPLES",
    "SCENE",
    "Highlight",
    "check_highlight_names",
    "check_scene",
    "coal_geometry",
    "cone_mesh",
    "cylinder_mesh",
    "default_highlight",
    "highlight_node",
    "local_corners",
    "material",
    "names_of_reasons",
    "robot_names",
    "scene_model",
    "scene_node",
    "shape_geometry",
]
