"""A preview: the robot in one configuration or animated along a trajectory, overlays, a camera.

:class:`Preview` describes a scene; nothing is sent anywhere until it is
rendered. Rendering (:meth:`Preview.html`, :meth:`Preview.save_html`,
:meth:`Preview.url`) draws it in the process's one meshcat server
(:mod:`smarpod_pin.preview.server`) through
:class:`pinocchio.visualize.MeshcatVisualizer`, which loads the robot's visual
model (the URDF's visuals, the platform disc and the base plate) or its collision
model, and places every geometry object from the configuration. A trajectory
becomes a meshcat :class:`~meshcat.animation.Animation`: one key per frame and
geometry object, at ``fps`` frames per second, played when the page opens.

:meth:`Preview.html` returns meshcat's standalone page (``static_html``): one
HTML file holding the viewer's JavaScript and every drawing command, animation
included, that any browser opens without a server or a network.

A preview of a robot with a scene (``scene=``, :class:`~smarpod_pin.scene.Scene`) draws
its samples (moving with the platform) and obstacles (fixed) too, and
:meth:`Preview.highlight` marks a frame by drawing bodies red where they are in it
(:mod:`smarpod_pin.preview.bodies`).
"""

from __future__ import annotations

import html as html_lib
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import meshcat
import meshcat.animation
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from pinocchio.visualize import MeshcatVisualizer

from .._validate import finite_array, flag, integer, length_array, positive, real
from ..assembly import Assembly
from ..atomic import write_text
from ..exceptions import ArgumentTypeError, InvalidInputError
from ..inputs import check_output, files_read
from ..scene import Scene
from . import bodies, server
from . import overlays as ov
from .camera import Camera

ROOT = "smarpod"
"""meshcat node of the robot: ``/meshcat/smarpod/visuals/...`` and ``.../collisions/...``."""
OVERLAYS = "overlays"
"""meshcat node of the overlays: ``/meshcat/overlays/<name>``."""
GRID_SCALE = 0.02
"""Scale of meshcat's 20 m grid (0.5 m cells): 0.4 m with 10 mm cells."""
AXES_SCALE = 0.04
"""Scale of meshcat's 0.5 m axes of ``B`` at ``O``: 20 mm."""


#: Characters a page title cannot carry: an HTML parser drops or replaces them (NUL, the other
#: C0 and C1 controls but tab and line feed, a carriage return it turns into a line feed, lone
#: surrogates, noncharacters).
_NOT_IN_HTML = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\ud800-\udfff\ufdd0-\ufdef\ufffe\uffff]")


def html_title(text: object) -> str:
    """``text`` escaped for a page's ``<title>``: what a browser shows is ``text`` itself.

    Raises:
        ArgumentTypeError: ``text`` is not a string.
        InvalidInputError: it holds a character an HTML page cannot carry (a control character
            other than tab and line feed, a carriage return, a lone surrogate, a noncharacter).
    """
    if not isinstance(text, str):
        raise ArgumentTypeError("title", text, "a string (or None: meshcat's title)")
    bad = _NOT_IN_HTML.search(text)
    if bad is not None:
        raise InvalidInputError(
            f"title holds U+{ord(bad.group()):04X} at character {bad.start()}, which an HTML page cannot "
            "carry (a control character, a carriage return, a lone surrogate or a noncharacter)")
    return html_lib.escape(text, quote=False)


class Preview:
    """The robot shown in one configuration, or animated along a trajectory.

    Build it with :meth:`SmarPod.preview` or :meth:`SmarPod.preview_trajectory`;
    add overlays; save it. Every ``add_*`` method returns the preview, so calls chain.

    Args:
        assembly: The robot's Pinocchio side (model, visual and collision models).
        configurations: Full configurations (F, nq), one per frame (F = 1: a still).
        fps: Frames per second of the animation, > 0.
        loop: Repeat the animation forever (else play it once and stay on the last frame).
        collisions: Show the collision model (coal shapes) instead of the visual model.
        opacity: Opacity of the robot's bodies in [0, 1]; lower it to see overlays
            inside the robot (a workspace of ``E`` lies under the platform disc).
        scene: Samples and obstacles to draw (:class:`~smarpod_pin.scene.Scene`; ``None``:
            none): samples at ``/meshcat/scene/samples/<name>``, moving with the platform
            (placed in ``P``), obstacles at ``/meshcat/scene/obstacles/<name>``, fixed in
            ``B``, in the scene's colours (semi-transparent green and red), whatever
            ``opacity`` and ``collisions`` (see :mod:`smarpod_pin.preview.bodies`).

    Raises:
        ShapeError, NonFiniteInputError: ``configurations`` not a finite (F, nq) array.
        InvalidInputError: no configuration, a bad ``fps`` or ``opacity``.
        ArgumentTypeError: ``scene`` not a :class:`~smarpod_pin.scene.Scene`.
        SceneNameError: a scene body named like one of the robot's geometry objects.

    Example:
        >>> from smarpod_pin import SmarPod, Pose
        >>> robot = SmarPod.nominal()
        >>> p = robot.preview(Pose.from_mm_deg(z=-2.0, rz=5.0))
        >>> p.add_points([[0.0, 0.0, 0.03]], size=1e-3).save_html("pose.html")  # doctest: +SKIP
    """

    def __init__(
        self,
        assembly: Assembly,
        configurations: ArrayLike,
        fps: float = 30.0,
        loop: bool = True,
        collisions: bool = False,
        opacity: float = 1.0,
        scene: Scene | None = None,
    ) -> None:
        nq = assembly.model.nq
        Q = np.array(finite_array("configurations", configurations, (None, nq), f"(F, {nq})"))
        if len(Q) == 0:
            raise InvalidInputError("a preview needs at least one configuration")
        f = positive("fps", fps, "1/s", hi=1e4)
        op = real("opacity", opacity, lo=0.0, hi=1.0)
        self.assembly = assembly
        #: Title of the saved page (``None``: meshcat's). Set it to say what the page shows.
        self.title: str | None = None
        self.opacity = op
        self._Q = Q
        self._Q.flags.writeable = False
        self.fps = f
        self.loop = flag("loop", loop)
        self._collisions = flag("collisions", collisions)
        self._scene = bodies.check_scene(scene, assembly)
        self._scene_model: pin.GeometryModel | None = None
        self._highlights: dict[int, bodies.Highlight] = {}
        self._robot_box: NDArray | None = None
        self._overlays: dict[str, ov.Overlay] = {}
        self._camera: Camera | None = None
        self._framing: dict[str, float] = {}
        self._count = 0

    def __repr__(self) -> str:
        what = "still" if self.n_frames == 1 else f"{self.n_frames} frames at {self.fps:g} fps"
        scene = f", {len(self._scene)} scene bodies" if len(self._scene) else ""
        marks = f", {len(self._highlights)} highlight(s)" if self._highlights else ""
        return f"<Preview of {self.assembly.name!r}: {what}, {len(self._overlays)} overlay(s){scene}{marks}>"

    # -- what is shown -------------------------------------------------------------------
    @property
    def configurations(self) -> NDArray:
        """The frames' configurations (F, nq), read-only."""
        return self._Q

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return len(self._Q)

    @property
    def is_animated(self) -> bool:
        """Whether the preview is an animation (more than one frame)."""
        return self.n_frames > 1

    @property
    def duration(self) -> float:
        """Length of the animation [s], ``(F - 1) / fps`` (0 for a still)."""
        return (self.n_frames - 1) / self.fps

    @property
    def overlays(self) -> dict[str, ov.Overlay]:
        """The overlays by name (a copy)."""
        return dict(self._overlays)

    @property
    def collisions(self) -> bool:
        """Whether the collision model is shown instead of the visual model."""
        return self._collisions

    @property
    def geometry_model(self) -> pin.GeometryModel:
        """The robot's geometry model shown (visual, or collision when ``collisions``)."""
        return self.assembly.collision_model if self.collisions else self.assembly.visual_model

    @property
    def scene(self) -> Scene:
        """The scene drawn (empty: none)."""
        return self._scene

    @property
    def scene_model(self) -> pin.GeometryModel:
        """Geometry model of the scene's bodies (:func:`~smarpod_pin.preview.bodies.scene_model`),
        built on first use; do not modify it."""
        if self._scene_model is None:
            self._scene_model = bodies.scene_model(self.assembly, self._scene)
        return self._scene_model

    @property
    def highlights(self) -> dict[int, bodies.Highlight]:
        """The highlighted frames (:meth:`highlight`), by frame index (a copy)."""
        return dict(self._highlights)

    # -- highlights ----------------------------------------------------------------------
    def highlight(
        self,
        frame: int = 0,
        names: Iterable[str] | None = None,
        *,
        rgba: ArrayLike = bodies.HIGHLIGHT_RGBA,
    ) -> Preview:
        """Mark frame ``frame``: draw the bodies ``names`` red where they are in that frame.

        Meant for the first pose of a path that violates a limit or a clearance, or collides:
        the violating pair (:func:`~smarpod_pin.preview.bodies.names_of_reasons` gives the
        names of a pose's reasons). The copies, in ``rgba`` (default
        :data:`~smarpod_pin.preview.bodies.HIGHLIGHT_RGBA`, red), sit at
        ``/meshcat/highlight/frame_<frame>/<name>`` for the whole animation, while the robot
        moves. A frame highlighted again is replaced.

        Args:
            frame: Index of the frame, in ``[0, n_frames)`` (0 for a still).
            names: Geometry objects of the robot (its collision or visual model, e.g.
                ``"A_rotule_0"``, ``"platform_disc"``) or bodies of the scene; ``None``: the
                platform's collision shapes and every sample.
            rgba: Colour, RGBA in [0, 1].

        Raises:
            ArgumentTypeError, OutOfRangeError: ``frame`` not an integer in range.
            InvalidInputError: an unknown name, or a colour outside [0, 1].
        """
        k = integer("frame", frame, lo=0, hi=self.n_frames - 1)
        chosen = bodies.default_highlight(self.assembly, self._scene) if names is None else (
            bodies.check_highlight_names(names, self.assembly, self._scene))
        c = finite_array("rgba", rgba, (4,), "(4,) RGBA in [0, 1]")
        if c.min() < 0.0 or c.max() > 1.0:
            raise InvalidInputError(f"rgba must be in [0, 1], got {c.tolist()}")
        r, g, b, a = (float(x) for x in c)
        self._highlights[k] = bodies.Highlight(k, chosen, (r, g, b, a))
        return self

    # -- overlays ------------------------------------------------------------------------
    def add(self, overlay: ov.Overlay, name: str | None = None) -> Preview:
        """Add an overlay built by :mod:`smarpod_pin.preview.overlays` (same name: replaced)."""
        if not isinstance(overlay, ov.PointCloud | ov.Mesh | ov.Polyline):
            raise InvalidInputError(f"not an overlay: {type(overlay).__name__}")
        if name is None:
            name = f"{type(overlay).__name__.lower()}_{self._count}"
        if not isinstance(name, str) or not name or "/" in name:
            raise InvalidInputError(f"overlay name must be a non-empty string without '/', got {name!r}")
        self._count += 1
        self._overlays[name] = overlay
        return self

    def add_points(
        self,
        points: ArrayLike,
        colours: ArrayLike | None = None,
        *,
        values: ArrayLike | None = None,
        cmap: str = "viridis",
        vmin: float | None = None,
        vmax: float | None = None,
        size: float = 4e-4,
        name: str | None = None,
    ) -> Preview:
        """Add a point cloud: ``points`` (N, 3) [m] in ``B`` (a workspace or singularity map).

        Colour it with ``colours`` (one RGB or (N, 3), in [0, 1]) or with scalar
        ``values`` (N,) through the matplotlib map ``cmap`` over ``[vmin, vmax]``;
        ``size`` is each point's side [m]. See :func:`~smarpod_pin.preview.overlays.point_cloud`.
        """
        return self.add(ov.point_cloud(points, colours, values, cmap, vmin, vmax, size), name)

    def add_mesh(
        self,
        vertices: ArrayLike,
        faces: ArrayLike,
        *,
        colour: ArrayLike = (0.12, 0.47, 0.71),
        vertex_colours: ArrayLike | None = None,
        opacity: float = 0.35,
        wireframe: bool = False,
        name: str | None = None,
    ) -> Preview:
        """Add a triangle mesh: ``vertices`` (V, 3) [m] in ``B``, ``faces`` (F, 3) indices."""
        return self.add(ov.mesh(vertices, faces, colour, vertex_colours, opacity, wireframe), name)

    def add_hull(
        self,
        points: ArrayLike,
        *,
        colour: ArrayLike = (0.12, 0.47, 0.71),
        opacity: float = 0.35,
        wireframe: bool = False,
        name: str | None = None,
    ) -> Preview:
        """Add the convex hull of ``points`` (N, 3) [m] in ``B`` (e.g. a workspace polytope's vertices)."""
        return self.add(ov.convex_hull(points, colour=colour, opacity=opacity, wireframe=wireframe), name)

    def add_path(
        self, points: ArrayLike, *, colour: ArrayLike = (0.85, 0.1, 0.1), name: str | None = None
    ) -> Preview:
        """Add a polyline through ``points`` (N, 3) [m] in ``B``."""
        return self.add(ov.polyline(points, colour), name)

    def remove(self, name: str) -> Preview:
        """Remove the overlay ``name``."""
        if name not in self._overlays:
            raise InvalidInputError(f"no overlay {name!r}; overlays: {sorted(self._overlays)}")
        del self._overlays[name]
        return self

    # -- camera --------------------------------------------------------------------------
    def look_at(
        self, target: ArrayLike, position: ArrayLike, fov: float = math.radians(45.0)
    ) -> Preview:
        """Fix the camera: look at ``target`` from ``position`` (3,) [m] in ``B``; ``fov`` [rad]."""
        t = length_array("target", target, (3,), "(3,) [m]")
        p = length_array("position", position, (3,), "(3,) [m]")
        d = float(np.linalg.norm(p - t))
        self._camera = Camera(t, p, fov, near=d / 100, far=100 * d)
        return self

    def frame(
        self,
        azimuth: float = math.radians(-60.0),
        elevation: float = math.radians(25.0),
        fov: float = math.radians(45.0),
        margin: float = 1.1,
    ) -> Preview:
        """Frame the whole scene (robot over every frame, and the overlays), the default.

        Arguments as :meth:`~smarpod_pin.preview.camera.Camera.framing` [rad].
        """
        self._framing = {"azimuth": azimuth, "elevation": elevation, "fov": fov, "margin": margin}
        Camera.framing(*self.bounds(), **self._framing)  # check the arguments now
        self._camera = None
        return self

    @property
    def camera(self) -> Camera:
        """The camera the page opens with: fixed by :meth:`look_at`, else framing :meth:`bounds`."""
        return self._camera if self._camera is not None else Camera.framing(*self.bounds(), **self._framing)

    def bounds(self) -> tuple[NDArray, NDArray]:
        """Axis-aligned box ``(lower, upper)`` (3,) [m] in ``B`` holding the scene.

        The shown geometry objects' bounding boxes (coal's local AABB, placed) over
        every frame, the scene's bodies' likewise, and every overlay's points.
        """
        if self._robot_box is None:
            self._robot_box = self._geometry_box()
        pts = [self._robot_box]
        for o in self._overlays.values():
            pts.append(o.vertices if isinstance(o, ov.Mesh) else o.points)
        P = np.concatenate(pts)
        return P.min(axis=0), P.max(axis=0)

    def _geometry_box(self) -> NDArray:
        """Corners (2, 3) [m] of the box holding every shown geometry object (the robot's and the
        scene's) over every frame."""
        model = self.assembly.model
        models = [self.geometry_model] + ([self.scene_model] if len(self._scene) else [])
        data = model.createData()
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for gm in models:
            gdata = gm.createData()
            # (G, 8, 3) in each geometry object's frame
            C = np.array([bodies.local_corners(go.geometry, go.meshScale) for go in gm.geometryObjects])
            for q in self._Q:
                pin.forwardKinematics(model, data, q)
                pin.updateGeometryPlacements(model, data, gm, gdata)
                R = np.array([M.rotation for M in gdata.oMg])  # (G, 3, 3)
                t = np.array([M.translation for M in gdata.oMg])  # (G, 3)
                P = np.einsum("gij,gkj->gki", R, C) + t[:, None, :]  # (G, 8, 3) in B
                lo = np.minimum(lo, P.min(axis=(0, 1)))
                hi = np.maximum(hi, P.max(axis=(0, 1)))
        return np.array([lo, hi])

    def _scene_placements(self, q: NDArray) -> list[pin.SE3]:
        """Placements in ``B`` of the scene's bodies in configuration ``q`` (scene order)."""
        model, gm = self.assembly.model, self.scene_model
        data, gdata = model.createData(), gm.createData()
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gm, gdata)
        return [M.copy() for M in gdata.oMg]

    # -- rendering -----------------------------------------------------------------------
    def render(self, vis: meshcat.Visualizer) -> None:
        """Draw the scene into the (emptied) meshcat visualizer ``vis``."""
        translucent = self.opacity < 1.0
        viz = MeshcatVisualizer(
            self.assembly.model, self.assembly.collision_model, self.assembly.visual_model,
            copy_models=translucent
        )
        if translucent:  # on the visualizer's copies of the geometry models
            for gm in (viz.visual_model, viz.collision_model):
                for go in gm.geometryObjects:
                    go.meshColor = np.array([*go.meshColor[:3], go.meshColor[3] * self.opacity])
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=ROOT)
        viz.displayCollisions(self.collisions)
        viz.displayVisuals(not self.collisions)
        viz.display(self._Q[0])
        samples = self._render_scene(vis)
        if self.is_animated:
            anim = meshcat.animation.Animation(default_framerate=self.fps)
            try:
                for k, q in enumerate(self._Q):
                    with anim.at_frame(vis, k) as frame:
                        # The visualizer places every shown geometry object through
                        # self.viewer[name].set_transform: pointed at the animation
                        # frame, it records the frame's keys instead.
                        viz.viewer = frame
                        viz.display(q)
                        if samples:
                            placements = self._scene_placements(q)
                            for i, node in samples:
                                frame[node].set_transform(placements[i].homogeneous)
            finally:
                viz.viewer = vis
            vis.set_animation(anim, play=True, repetitions=math.inf if self.loop else 1)
        self._render_highlights(vis)
        for name, o in self._overlays.items():
            vis[f"{OVERLAYS}/{name}"].set_object(o.meshcat_object())
        lower, _ = self.bounds()
        grid = np.diag([GRID_SCALE, GRID_SCALE, GRID_SCALE, 1.0])
        grid[2, 3] = lower[2] - 1e-4  # just below the lowest body, clear of the base plate
        vis["/Grid"].set_transform(grid)
        vis["/Axes"].set_transform(np.diag([AXES_SCALE, AXES_SCALE, AXES_SCALE, 1.0]))
        self.camera.apply(vis)

    def _render_scene(self, vis: meshcat.Visualizer) -> list[tuple[int, str]]:
        """Draw the scene's bodies at the first frame; ``(index, node)`` of the samples (to animate)."""
        if not len(self._scene):
            return []
        gm = self.scene_model
        placements = self._scene_placements(self._Q[0])
        samples = []
        for i, (body, go) in enumerate(zip(self._scene, gm.geometryObjects)):
            node = bodies.scene_node(body)
            obj = vis[node]
            obj.set_object(bodies.shape_geometry(body.shape), bodies.material(go.meshColor))
            obj.set_transform(placements[i].homogeneous)
            if body.kind == "sample":
                samples.append((i, node))
        return samples

    def _render_highlights(self, vis: meshcat.Visualizer) -> None:
        """Draw the highlighted bodies, red, where they are in their frame (static nodes)."""
        if not self._highlights:
            return
        model = self.assembly.model
        robot_models = (self.assembly.collision_model, self.assembly.visual_model)
        data = model.createData()
        for k, h in sorted(self._highlights.items()):
            q = self._Q[k]
            pin.forwardKinematics(model, data, q)
            scene_at = self._scene_placements(q) if len(self._scene) else []
            datas = []
            for gm in robot_models:
                gdata = gm.createData()
                pin.updateGeometryPlacements(model, data, gm, gdata)
                datas.append(gdata)
            mat = bodies.material(h.rgba)
            for name in h.names:
                geom, M = self._highlighted(name, robot_models, datas, scene_at)
                node = vis[bodies.highlight_node(k, name)]
                node.set_object(geom, mat)
                node.set_transform(M)

    def _highlighted(
        self,
        name: str,
        robot_models: tuple[pin.GeometryModel, ...],
        datas: list[Any],
        scene_at: list[pin.SE3],
    ) -> tuple[Any, NDArray]:
        """Meshcat geometry and 4x4 placement in ``B`` of a highlighted body (a scene body first)."""
        if name in self._scene:
            i = self._scene.names.index(name)
            return bodies.shape_geometry(self._scene.body(name).shape), scene_at[i].homogeneous
        for gm, gdata in zip(robot_models, datas):
            if gm.existGeometryName(name):
                g = gm.getGeometryId(name)
                go = gm.geometryObjects[g]
                return bodies.coal_geometry(go.geometry), gdata.oMg[g].homogeneous
        raise InvalidInputError(f"no body {name!r} to highlight")  # pragma: no cover - names are checked

    def html(self) -> str:
        """The standalone HTML page of the scene (viewer, drawing commands and animation inline).

        Its ``<title>`` is :attr:`title` (HTML-escaped) when one is set.
        """
        with server.session() as vis:
            self.render(vis)
            page = vis.static_html()
        if self.title:
            page = page.replace("<title>MeshCat</title>", f"<title>{html_title(self.title)}</title>", 1)
        return page

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` (UTF-8) and return the path.

        The target is checked before the scene is rendered, and written atomically
        (:func:`smarpod_pin.atomic.write_text`): it holds either its old content or the
        whole page, never part of it, and an existing file keeps its permissions.

        Raises:
            OutputFileError: ``path`` is a folder, its folder does not exist, the write failed, or
                it is a file the preview draws from (the URDF, its meshes, the scene's meshes, the
                geometry file: :mod:`smarpod_pin.inputs`).
            PreviewError: the meshcat server could not render the scene.
        """
        out = check_output(path, "path", self)
        return write_text(out, self.html())

    def input_files(self) -> tuple[Path, ...]:
        """The files the preview draws from (:mod:`smarpod_pin.inputs`): its robot's and its scene's."""
        return files_read(self.assembly, self._scene)

    def url(self) -> str:
        """Draw the scene in the running meshcat server and return its address on ``127.0.0.1``.

        The page shows this scene until the next preview is rendered.
        """
        with server.session() as vis:
            self.render(vis)
            return vis.url()

    def _repr_html_(self) -> str:
        """Inline display in Jupyter: the standalone page in an iframe."""
        return (
            '<div style="height: 420px; width: 100%; resize: both; overflow: hidden">'
            f'<iframe srcdoc="{html_lib.escape(self.html(), quote=True)}" '
            'style="width: 100%; height: 100%; border: none"></iframe></div>'
        )
