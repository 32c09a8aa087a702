"""Previews of a robot with a scene: samples and obstacles drawn where the checker places them,
highlighted frames, and the preview of a checked path.

The pages are decoded command by command (tests/test_preview.py's helpers) and checked against
the scene's own placements, composed here without Pinocchio's kinematics: a sample at
``pose_to_se3(pose) * placement`` (its placement in ``P`` carried by the platform), an obstacle
at its placement in ``B``.

Tolerances: placements are direct products of rigid transformations (``EXACT``, 1e-12 m, as in
tests/test_preview.py); vertices are float32 in meshcat (``FLOAT32``, 1e-8 m on bodies under 0.1 m).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from test_preview import EXACT, FLOAT32, by_path, commands, transform, unpack_array

from smarpod_pin import Box, Cone, LimitViolation, Mesh, OutOfRangeError, Pose, Scene
from smarpod_pin.exceptions import ArgumentTypeError, InvalidInputError, ShapeError
from smarpod_pin.preview import Preview, close_server, names_of_reasons, preview_path
from smarpod_pin.preview.bodies import HIGHLIGHT_RGBA, cone_mesh, cylinder_mesh
from smarpod_pin.scene import OBSTACLE_RGBA, SAMPLE_RGBA
from smarpod_pin.workspace.collisions import Collision

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sem_scene.toml"
MM = 1e-3


@pytest.fixture(scope="module", autouse=True)
def _stop_server():
    yield
    close_server()


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene.from_file(EXAMPLE)


@pytest.fixture(scope="module")
def sem(robot, scene):
    return robot.with_scene(scene)


def node(body) -> str:
    return f"/meshcat/scene/{'samples' if body.kind == 'sample' else 'obstacles'}/{body.name}"


def rgb_int(rgba) -> int:
    r, g, b = (round(255 * c) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def expected_placement(robot, body, pose: Pose) -> np.ndarray:
    """4x4 of a scene body in ``B`` at ``pose``, composed without Pinocchio's kinematics."""
    M = robot.pose_to_se3(pose) * body.placement if body.kind == "sample" else body.placement
    return M.homogeneous


def still(sem, pose: Pose, **kw: Any) -> Preview:
    return Preview(sem.assembly, sem.configuration(pose)[None], scene=sem.scene, **kw)


def vertices_in_b(cmd_object: dict, T: np.ndarray) -> np.ndarray:
    """Vertices (V, 3) [m] in ``B`` of a BufferGeometry object placed by its node's ``T``."""
    v = unpack_array(cmd_object["geometries"][0]["data"]["attributes"]["position"], 3).astype(float)
    return v @ T[:3, :3].T + T[:3, 3]


# -- the scene in a still -----------------------------------------------------------------
def test_scene_bodies_are_drawn_where_the_checker_places_them(sem, scene):
    pose = Pose.from_mm_deg(x=1.0, y=-0.5, z=-1.0, rx=2.0, ry=-1.5, rz=5.0)
    cmds = commands(still(sem, pose).html())
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    for body in scene:
        assert node(body) in objects, body.name
        np.testing.assert_allclose(transform(transforms[node(body)]), expected_placement(sem, body, pose),
                                   atol=EXACT)
        mat = objects[node(body)]["object"]["materials"][0]
        rgba = SAMPLE_RGBA if body.kind == "sample" else OBSTACLE_RGBA
        assert mat["color"] == rgb_int(rgba) and mat["transparent"]
        assert mat["opacity"] == pytest.approx(rgba[3], abs=1e-15)
    # the robot is drawn as before, and its own nodes hold no scene body
    assert not [p for p in objects if p.startswith("/meshcat/smarpod/") and p.rsplit("/", 1)[1] in scene]


def test_the_shapes_are_the_scene_shapes(sem, scene):
    objects = by_path(commands(still(sem, Pose()).html()), "set_object")
    box = objects["/meshcat/scene/samples/sample"]["object"]["geometries"][0]
    assert box["type"] == "BoxGeometry"
    assert [box["width"], box["height"], box["depth"]] == pytest.approx(scene.body("sample").shape.size,
                                                                        abs=0.0)
    stub = scene.body("stub").shape
    v = unpack_array(objects["/meshcat/scene/samples/stub"]["object"]["geometries"][0]["data"]["attributes"][
        "position"], 3)
    assert np.abs(np.hypot(v[:, 0], v[:, 1])[np.hypot(v[:, 0], v[:, 1]) > 0] - stub.radius).max() < FLOAT32
    assert np.abs(np.abs(v[:, 2]) - stub.length / 2).max() < FLOAT32


def test_the_pole_piece_points_down_at_the_working_distance(sem, scene):
    """coal's cone has its apex on +z; turned by 180 deg about x it points down at the sample."""
    cmds = commands(still(sem, Pose()).html())
    path = "/meshcat/scene/obstacles/pole_piece"
    T = transform(by_path(cmds, "set_transform")[path])
    V = vertices_in_b(by_path(cmds, "set_object")[path]["object"], T)
    apex = V[np.argmin(V[:, 2])]
    pole = scene.body("pole_piece")
    tip = pole.placement.act(np.array([0.0, 0.0, pole.shape.length / 2]))
    np.testing.assert_allclose(apex, tip, atol=FLOAT32)  # the drawn tip is coal's apex, in B
    np.testing.assert_allclose(tip, [0.0, 0.0, 36.21 * MM], atol=EXACT)
    # the clearance at home is the working distance: tip above the sample's top face
    sample_top = sem.home_position[2] + sem.platform_top + 6 * MM + 0.5 * MM
    c = sem.clearance(Pose())
    assert (c.first, c.second) == ("sample", "pole_piece")
    assert abs(c.distance - (tip[2] - sample_top)) < 1e-9 and abs(c.distance - 5 * MM) < 1e-9


@pytest.mark.parametrize("make", [cylinder_mesh, cone_mesh])
def test_cylinder_and_cone_meshes_are_closed_and_outward(make):
    import trimesh

    v, f = make(2.0, 3.0)
    m = trimesh.Trimesh(v, f, process=True)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0  # outward faces
    exact = np.pi * 4.0 * 3.0 * (1 / 3 if make is cone_mesh else 1.0)
    assert 0.99 * exact < m.volume < exact  # an inscribed 48-gon: 0.3 % short
    assert v[:, 2].min() == -1.5 and v[:, 2].max() == 1.5
    if make is cone_mesh:
        np.testing.assert_array_equal(v[-1], [0.0, 0.0, 1.5])  # apex on +z, as coal's


def test_a_mesh_body_is_drawn_from_its_triangles_without_its_file(robot, tmp_path):
    a = 4.0  # mm: the file is in mm, scale 0.001
    pts = np.array([[0, 0, 0], [a, 0, 0], [0, a, 0], [0, 0, a]], dtype=float)
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    lines = ["solid t"]
    for tri in faces:
        lines += ["facet normal 0 0 0", "outer loop", *[f"vertex {' '.join(map(str, pts[i]))}" for i in tri],
                  "endloop", "endfacet"]
    path = tmp_path / "tetra.stl"
    path.write_text("\n".join([*lines, "endsolid t"]) + "\n")
    top = robot.platform_top
    scene = Scene().add_sample("tetra", Mesh(path, 0.001), pin.SE3(np.eye(3), np.array([0.0, 0.0, top])))
    path.unlink()  # the scene holds the triangles: the page needs no file
    cmds = commands(Preview(robot.assembly, robot.configuration(Pose())[None], scene=scene).html())
    obj = by_path(cmds, "set_object")["/meshcat/scene/samples/tetra"]["object"]
    T = transform(by_path(cmds, "set_transform")["/meshcat/scene/samples/tetra"])
    V = vertices_in_b(obj, T)
    expected = scene.body("tetra").shape.vertices + robot.home_position + [0.0, 0.0, top]
    np.testing.assert_allclose(np.sort(V, axis=0), np.sort(expected, axis=0), atol=FLOAT32)


def test_no_scene_no_scene_nodes(robot):
    cmds = commands(robot.preview().html())
    assert not [c for c in cmds if "/meshcat/scene" in c.get("path", "") or "highlight" in c.get("path", "")]


def test_the_robot_opacity_leaves_the_scene_colours(sem):
    objects = by_path(commands(still(sem, Pose(), opacity=0.3).html()), "set_object")
    assert objects["/meshcat/scene/samples/stub"]["object"]["materials"][0]["opacity"] == pytest.approx(
        SAMPLE_RGBA[3], abs=1e-15)


def test_the_camera_frames_the_scene(sem, scene):
    preview = still(sem, Pose())
    lo, hi = preview.bounds()
    pole = scene.body("pole_piece")
    assert hi[2] >= pole.xyz[2] + pole.shape.length / 2 - EXACT  # the cone's base, 61.21 mm up
    det = scene.body("eds_detector")
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.array(
        det.shape.size) / 2
    in_b = np.array([det.placement.act(c) for c in corners])
    assert (in_b <= hi + EXACT).all() and (in_b >= lo - EXACT).all()
    assert preview.camera.sees(in_b, aspect=1.0).all()


def test_bad_scene_argument(robot):
    with pytest.raises(ArgumentTypeError, match="scene"):
        Preview(robot.assembly, robot.configuration(Pose())[None], scene="examples/sem_scene.toml")


# -- animation ----------------------------------------------------------------------------
def z_sweep(n: int = 5) -> np.ndarray:
    P = np.zeros((n, 6))
    P[:, 2] = np.linspace(-2e-3, 2e-3, n)
    P[:, 3] = np.radians(np.linspace(0.0, 3.0, n))
    return P


def test_samples_move_with_the_platform_obstacles_stay(sem, scene):
    P = z_sweep(5)
    Q = np.array([sem.configuration(Pose.from_array(x)) for x in P])
    cmds = commands(Preview(sem.assembly, Q, fps=10.0, scene=scene).html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    for body in scene:
        if body.kind == "obstacle":
            assert node(body) not in clips  # placed once, never moved
            continue
        tracks = {t["name"]: t["keys"] for t in clips[node(body)]["tracks"]}
        assert [k["time"] for k in tracks[".position"]] == list(range(5))
        for k, x in enumerate(P):
            M = expected_placement(sem, body, Pose.from_array(x))
            np.testing.assert_allclose(tracks[".position"][k]["value"], M[:3, 3], atol=EXACT)
            qx, qy, qz, qw = tracks[".quaternion"][k]["value"]
            R = pin.Quaternion(qw, qx, qy, qz).toRotationMatrix()
            np.testing.assert_allclose(R, M[:3, :3], atol=EXACT)


# -- highlights ---------------------------------------------------------------------------
def test_highlight_draws_the_bodies_red_where_they_are_in_that_frame(sem, scene):
    P = z_sweep(5)
    Q = np.array([sem.configuration(Pose.from_array(x)) for x in P])
    names = ["sample", "pole_piece", "A_radial_carriage_0"]
    preview = Preview(sem.assembly, Q, scene=scene).highlight(3, names)
    assert set(preview.highlights) == {3}
    cmds = commands(preview.html())
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    pose = Pose.from_array(P[3])
    for name in ("sample", "pole_piece"):
        path = f"/meshcat/highlight/frame_3/{name}"
        expected = expected_placement(sem, scene.body(name), pose)
        np.testing.assert_allclose(transform(transforms[path]), expected, atol=EXACT)
        mat = objects[path]["object"]["materials"][0]
        assert mat["color"] == 0xFF0000 and mat["opacity"] == pytest.approx(HIGHLIGHT_RGBA[3], abs=1e-15)
    # a robot body: where the collision model has it at that frame's configuration
    gm = sem.collision_model
    data, gdata = sem.model.createData(), gm.createData()
    pin.forwardKinematics(sem.model, data, Q[3])
    pin.updateGeometryPlacements(sem.model, data, gm, gdata)
    g = gm.getGeometryId("A_radial_carriage_0")
    T = transform(transforms["/meshcat/highlight/frame_3/A_radial_carriage_0"])
    np.testing.assert_allclose(T, gdata.oMg[g].homogeneous, atol=EXACT)
    box = objects["/meshcat/highlight/frame_3/A_radial_carriage_0"]["object"]["geometries"][0]
    sizes = 2 * gm.geometryObjects[g].geometry.halfSide
    np.testing.assert_allclose([box["width"], box["height"], box["depth"]], sizes, atol=0.0)
    # the highlight is static: not in the animation
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert not [a for a in anim["animations"] if "highlight" in a["path"]]


def test_highlight_defaults_and_refusals(sem, scene):
    preview = still(sem, Pose()).highlight()
    sockets = tuple(f"{leg}_socket_0" for leg in "ABC")
    assert preview.highlights[0].names == ("platform_disc", *sockets, "stub", "sample")
    objects = by_path(commands(preview.html()), "set_object")
    assert {p for p in objects if "highlight" in p} == {
        f"/meshcat/highlight/frame_0/{n}" for n in ("platform_disc", *sockets, "stub", "sample")}
    with pytest.raises(InvalidInputError, match="pole_pice"):
        preview.highlight(0, ["pole_pice"])  # a typo: the nearest name is suggested
    with pytest.raises(OutOfRangeError):
        preview.highlight(1)  # a still has frame 0 only
    with pytest.raises(ArgumentTypeError):
        preview.highlight(0, "sample")  # a name, not a list of names
    with pytest.raises(ArgumentTypeError):
        preview.highlight(0.0)
    with pytest.raises(InvalidInputError):
        preview.highlight(0, [])
    with pytest.raises(InvalidInputError):
        preview.highlight(0, ["sample"], rgba=(1.5, 0, 0, 1))


def test_names_of_reasons(sem, scene):
    asm = sem.assembly
    reasons = [
        Collision("sample", "pole_piece", 1e-4),
        LimitViolation("A", "radial", 7e-3, 6e-3, "upper", "m"),
        LimitViolation("B", "passive", 0.011, 0.01, "upper", "m"),
        Collision("sample", "pole_piece", 2e-4),  # again: no duplicate
        "something else",
    ]
    assert names_of_reasons(asm, reasons, scene) == (
        "sample", "pole_piece", "A_radial_carriage_0", "A_tangential_stator_0", "B_slide_rail_0",
        "B_rotule_neck_0", "B_rotule_0")
    tilt = LimitViolation("", "rotule_tilt", 0.7, 0.6, "upper", "rad")  # a platform limit: every rotule
    assert names_of_reasons(asm, [tilt]) == tuple(
        f"{leg}_{part}" for leg in "ABC" for part in ("rotule_neck_0", "rotule_0", "socket_0"))
    assert names_of_reasons(asm, [Collision("sample", "pole_piece", 1e-4)]) == ()  # no scene: unknown names


# -- a checked path -----------------------------------------------------------------------
@dataclass(frozen=True)
class FakeViolation:
    """A stand-in of the path checker's PathViolation (.fraction, .pose, .reasons)."""

    fraction: float
    pose: Any
    reasons: tuple


@dataclass(frozen=True)
class FakeCheck:
    """A stand-in of the path checker's PathCheck (.ok, .first_violation, .poses, .q, .fractions)."""

    ok: bool
    first_violation: FakeViolation | None
    poses: np.ndarray
    q: np.ndarray
    fractions: np.ndarray


def rise(sem, n: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Poses (n, 6) rising from home to z = 6 mm (the pole piece is 5 mm above), their fractions."""
    P = np.zeros((n, 6))
    P[:, 2] = np.linspace(0.0, 6e-3, n)
    return P, np.linspace(0.0, 1.0, n)


def check_of(sem, P, f, k: int | None, pose: Pose | None = None, fraction: float | None = None) -> FakeCheck:
    if k is None and pose is None:
        return FakeCheck(True, None, P, sem.igm_batch(P), f)
    pose = Pose.from_array(P[k]) if pose is None else pose
    reasons = sem.reachable(pose).reasons
    v = FakeViolation(float(f[k]) if fraction is None else fraction, pose, tuple(reasons))
    return FakeCheck(False, v, P, sem.igm_batch(P), f)


def test_preview_path_highlights_the_first_violation(sem, scene):
    P, f = rise(sem)
    k = 6  # z = 6 mm: the sample is 1 mm into the pole piece
    check = check_of(sem, P, f, k)
    assert any({getattr(r, "first", None), getattr(r, "second", None)} == {"sample", "pole_piece"}
               for r in check.first_violation.reasons)
    p = preview_path(sem.assembly, sem.maps, check, scene=scene, fps=5.0)
    assert p.n_frames == len(P) and set(p.highlights) == {k}
    assert {"sample", "pole_piece"} <= set(p.highlights[k].names)
    assert "first violation at 100 %" in p.title and "pole_piece" in p.title
    for j, x in enumerate(P):  # the frames are the checked poses
        M = sem.platform_placement(p.configurations[j])
        assert np.linalg.norm(pin.log6(M.actInv(sem.pose_to_se3(Pose.from_array(x)))).vector) < EXACT
    objs = by_path(commands(p.html()), "set_object")
    assert "/meshcat/highlight/frame_6/sample" in objs and "/meshcat/highlight/frame_6/pole_piece" in objs
    assert "/meshcat/scene/obstacles/pole_piece" in objs
    clear = unpack_array(objs["/meshcat/overlays/platform_path"]["object"]["geometries"][0]["data"][
        "attributes"]["position"], 3)
    assert clear.shape == (k + 1, 3)
    mark = unpack_array(objs["/meshcat/overlays/first_violation"]["object"]["geometries"][0]["data"][
        "attributes"]["position"], 3)
    top = sem.pose_to_se3(Pose.from_array(P[k])).act(np.array([0.0, 0.0, sem.platform_top + 1e-4]))
    np.testing.assert_allclose(mark[0], top, atol=FLOAT32)
    assert "/meshcat/overlays/platform_path_violating" not in objs  # the last frame: nothing after it


def test_preview_path_inserts_a_refined_violation(sem, scene):
    P, f = rise(sem)
    pose = Pose(z=5.2e-3)  # between the samples at 5 and 6 mm: fraction 0.8667
    check = check_of(sem, P, f, 5, pose=pose, fraction=5.2 / 6.0)
    p = preview_path(sem.assembly, sem.maps, check, scene=scene)
    assert p.n_frames == len(P) + 1 and set(p.highlights) == {6}
    M = sem.platform_placement(p.configurations[6])
    assert np.linalg.norm(pin.log6(M.actInv(sem.pose_to_se3(pose))).vector) < EXACT
    assert set(p.overlays) == {"platform_path", "platform_path_violating", "first_violation"}
    assert len(p.overlays["platform_path"].points) == 7
    assert len(p.overlays["platform_path_violating"].points) == 2


def test_preview_path_of_a_clear_path(sem, scene):
    P, f = rise(sem)
    P, f = P[:4], f[:4] / f[3]
    p = preview_path(sem.assembly, sem.maps, check_of(sem, P, f, None), scene=scene, trace=True)
    assert p.highlights == {} and set(p.overlays) == {"platform_path"}
    assert "every one of 4 poses" in p.title


def test_preview_path_refusals(sem):
    P, f = rise(sem)
    good = check_of(sem, P, f, None)
    with pytest.raises(ArgumentTypeError):
        preview_path(sem.assembly, sem.maps, object())
    with pytest.raises(InvalidInputError, match="sorted"):
        preview_path(sem.assembly, sem.maps, FakeCheck(True, None, P, good.q, f[::-1]))
    with pytest.raises(ShapeError):
        preview_path(sem.assembly, sem.maps, FakeCheck(True, None, P, good.q, f[:3]))
    with pytest.raises(ShapeError):
        preview_path(sem.assembly, sem.maps, FakeCheck(True, None, P, good.q[:, :2], f))


# -- the facade ---------------------------------------------------------------------------
def test_facade_previews_draw_the_scene(sem, scene):
    objs = by_path(commands(sem.preview(Pose.from_mm_deg(z=-1.0)).html()), "set_object")
    assert {node(b) for b in scene} <= set(objs)
    p = sem.preview_trajectory(z_sweep(3))
    assert len(p.scene) == len(scene)
    (anim,) = [c for c in commands(p.html()) if c["type"] == "set_animation"]
    assert {node(b) for b in scene.samples} <= {a["path"] for a in anim["animations"]}


def test_facade_with_a_box_scene(robot):
    s = Scene().add_obstacle("wall", Box((0.01, 0.2, 0.1)), pin.SE3(np.eye(3), np.array([0.09, 0.0, 0.05])))
    s = s.add_obstacle("tip", Cone(1e-3, 2e-3), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))
    objs = by_path(commands(robot.with_scene(s).preview().html()), "set_object")
    assert {"/meshcat/scene/obstacles/wall", "/meshcat/scene/obstacles/tip"} <= set(objs)


def test_facade_preview_path(sem, scene):
    P, f = rise(sem)
    p = sem.preview_path(check_of(sem, P, f, 6))
    assert len(p.scene) == len(scene) and set(p.highlights) == {6}
    assert {"sample", "pole_piece"} <= set(p.highlights[6].names)
