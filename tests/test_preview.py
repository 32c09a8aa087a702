"""Meshcat previews: what the standalone HTML holds, decoded command by command.

Each page is meshcat's ``static_html``: the viewer's JavaScript inline, then one
``fetch("data:...;base64,...")`` per drawing command (msgpack). The tests decode
those commands and check them against the model: geometry placements against the
pose's own rigid motion, animation keys against every frame, overlays against the
arrays given, the camera against the scene's bounds.
"""

from __future__ import annotations

import base64
import math
import os
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from conftest import random_poses_within_travel

from smarpod_pin import ArgumentTypeError, NonFiniteInputError, Pose, ShapeError
from smarpod_pin.exceptions import ClosureError, InvalidInputError
from smarpod_pin.preview import Camera, Preview, close_server, placement_from_joints, server_pid

_CMD = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')

# Placements, joint values and camera maths below are direct computations (no
# iteration): they agree up to rounding, a few ulps of the 0.1 m scene, far under 1e-12 m.
EXACT = 1e-12
# Positions meshcat packs as float32 (points, vertices): relative rounding 2**-24 of
# coordinates below 0.1 m is under 1e-8 m.
FLOAT32 = 1e-8


def commands(html: str) -> list[dict]:
    """The drawing commands of a meshcat static page, in order."""
    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in _CMD.findall(html)]


def by_path(cmds: list[dict], kind: str) -> dict[str, dict]:
    """Last command of type ``kind`` per path."""
    return {c["path"]: c for c in cmds if c["type"] == kind}


def transform(cmd: dict) -> np.ndarray:
    """4x4 matrix of a set_transform command (meshcat sends it column-major)."""
    return np.array(cmd["matrix"], dtype=float).reshape(4, 4).T


def unpack_array(packed: dict, item: int) -> np.ndarray:
    """Array (N, item) of a meshcat packed buffer attribute."""
    ext = packed["array"]
    dtype = {0x17: np.float32, 0x16: np.uint32}[ext.type]
    return np.frombuffer(ext.data, dtype=dtype).reshape(-1, item)


def visual_node(name: str) -> str:
    return f"/meshcat/smarpod/visuals/{name}"


def geometry_corners(preview: Preview) -> np.ndarray:
    """Corners of every shown geometry object's AABB over every frame (independent of bounds())."""
    model, gm = preview.assembly.model, preview.geometry_model
    data, gdata = model.createData(), gm.createData()
    out = []
    for q in preview.configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gm, gdata)
        for k, go in enumerate(gm.geometryObjects):
            go.geometry.computeLocalAABB()
            lo, hi = np.array(go.geometry.aabb_local.min_), np.array(go.geometry.aabb_local.max_)
            for c in np.array(np.meshgrid(*zip(lo, hi))).reshape(3, -1).T:
                out.append(gdata.oMg[k].act(c))
    return np.array(out)


@pytest.fixture(scope="module", autouse=True)
def _stop_server():
    yield
    close_server()


# -- what is shown ------------------------------------------------------------------------
def test_pose_preview_places_every_body_at_the_pose(robot):
    pose = Pose.from_mm_deg(x=1.0, y=-0.5, z=-1.5, rx=3.0, ry=-2.0, rz=7.0)
    cmds = commands(robot.preview(pose).html())
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    for go in robot.visual_model.geometryObjects:
        assert visual_node(go.name) in objects
    # The platform disc moves with the pose's own rigid motion (not through Pinocchio's FK).
    disc = robot.visual_model.geometryObjects[robot.visual_model.getGeometryId("platform_disc")]
    expected = (robot.pose_to_se3(pose) * disc.placement).homogeneous
    np.testing.assert_allclose(transform(transforms[visual_node("platform_disc")]), expected, atol=EXACT)
    # The rotule spheres sit on the rotule points of the pose.
    rotules = robot.rotule_points(pose)
    for i, leg in enumerate(robot.leg_names):
        T = transform(transforms[visual_node(f"{leg}_rotule_0")])
        np.testing.assert_allclose(T[:3, 3], rotules[i], atol=EXACT)
    # A still: no animation.
    assert not [c for c in cmds if c["type"] == "set_animation"]


def test_joint_values_give_the_pose_they_came_from(robot):
    for x in random_poses_within_travel(robot, 20, seed=6):
        pose = Pose.from_array(x)
        q = robot.igm(pose)
        M = placement_from_joints(robot.maps, robot.home_position, q)
        assert np.linalg.norm(pin.log6(M.actInv(robot.pose_to_se3(pose))).vector) < EXACT
        q_pin = robot.preview(q).configurations[0]
        # The general Pinocchio path: the three closures hold in the configuration shown.
        assert np.abs(robot.closure_residual(q_pin)).max() < EXACT
        np.testing.assert_allclose(robot.joints_of(q_pin), q, atol=0.0)


def test_joint_values_that_do_not_close_raise_with_their_residual(robot):
    q = robot.igm(Pose.from_mm_deg(z=-1.0))
    q[1, 2] += 1e-4  # leg B's passive slide 0.1 mm off
    with pytest.raises(ClosureError) as err:
        robot.preview(q)
    assert err.value.residual > 1e-5
    assert err.value.tolerance == 1e-6
    np.testing.assert_array_equal(err.value.q, q)
    # A looser tolerance accepts them; the best-fit platform is then shown.
    robot.preview(q, tol=1e-3)


def test_configuration_is_shown_as_given(robot):
    q_pin = robot.configuration(Pose.from_mm_deg(ry=4.0))
    preview = robot.preview(q_pin)
    np.testing.assert_array_equal(preview.configurations[0], q_pin)
    with pytest.raises(ValueError):
        preview.configurations[0, 0] = 1.0  # read-only
    Q = np.array([q_pin, q_pin])
    Preview(robot, Q)
    Q[0, 0] = 1.0  # the caller's array stays writable, and the preview kept a copy
    np.testing.assert_array_equal(robot.preview().configurations[0], pin.neutral(robot.model))


def test_actuator_values_go_through_the_dgm(robot):
    pose = Pose.from_mm_deg(x=0.5, rz=3.0)
    q_active = robot.igm(pose)[:, :2]
    if not hasattr(robot, "dgm"):
        with pytest.raises(InvalidInputError, match=r"robot\.dgm"):
            robot.preview(q_active)
        pytest.skip("robot.dgm not available: checked the typed error only")
    q_pin = robot.preview(q_active).configurations[0]
    M = robot.platform_placement(q_pin)
    # The DGM's stopping criterion: closure residual below 1e-12 m; the pose
    # recovered from the rotules keeps it within 1e-10 m, rad.
    assert np.linalg.norm(pin.log6(M.actInv(robot.pose_to_se3(pose))).vector) < 1e-10
    Q = robot.preview_trajectory(robot.igm_batch(circle(5))[:, :, :2]).configurations
    for x, q in zip(circle(5), Q):
        M = robot.platform_placement(q)
        assert np.linalg.norm(pin.log6(M.actInv(robot.pose_to_se3(Pose.from_array(x)))).vector) < 1e-10


def test_actuator_adapter_warm_starts_along_a_trajectory(robot):
    """The adapter's contract with a DGM ``(q_active, guess) -> result`` with .q, .placement.

    A stand-in DGM that looks the answer up in the trajectory's own poses checks the
    adapter (shapes, warm start, placement), not the DGM (tests/test_dgm.py tests that).
    """
    from types import SimpleNamespace

    from smarpod_pin.preview import configuration_of, trajectory_configurations

    poses = [Pose.from_array(x) for x in circle(6)[:5]]
    table = [(robot.igm(p)[:, :2], p) for p in poses]
    guesses, answers = [], []

    def dgm(q_active, guess):
        guesses.append(guess)
        (p,) = [p for qa, p in table if np.array_equal(qa, q_active)]
        answers.append(SimpleNamespace(q=robot.igm(p), placement=robot.pose_to_se3(p), pose=p))
        return answers[-1]

    arr = np.array([qa for qa, _ in table])
    Q = trajectory_configurations(robot.assembly, robot.maps, arr, dgm=dgm)
    assert guesses[0] is None and guesses[1:] == answers[:-1]  # each frame warm-started from the previous
    for p, q in zip(poses, Q):
        np.testing.assert_array_equal(q, robot.configuration(p))
    q2 = configuration_of(robot.assembly, robot.maps, table[2][0], dgm=dgm)
    np.testing.assert_array_equal(q2, robot.configuration(poses[2]))
    with pytest.raises(InvalidInputError, match="direct geometric model"):
        configuration_of(robot.assembly, robot.maps, table[2][0])


@pytest.mark.parametrize(
    ("target", "error"),
    [
        (np.zeros(6), ShapeError),  # a pose or six actuator values? refused
        (np.zeros((2, 3)), ShapeError),
        (np.full((3, 3), np.nan), NonFiniteInputError),
        ("home", ArgumentTypeError),  # a string is not an array of numbers
        ((1 + 2j) * np.ones((3, 3)), ArgumentTypeError),
    ],
)
def test_bad_targets_raise_typed_errors(robot, target, error):
    with pytest.raises(error):
        robot.preview(target)


# -- trajectories -------------------------------------------------------------------------
def circle(n: int = 25) -> np.ndarray:
    s = np.linspace(0.0, 2 * math.pi, n)
    P = np.zeros((n, 6))
    P[:, 0], P[:, 1], P[:, 5] = 2e-3 * np.cos(s), 2e-3 * np.sin(s), np.radians(5.0) * np.sin(s)
    return P


def test_trajectory_is_an_animation_with_one_key_per_frame(robot):
    P = circle(25)
    preview = robot.preview_trajectory(P, fps=12.5)
    assert preview.is_animated and preview.n_frames == 25
    assert preview.duration == pytest.approx(24 / 12.5, rel=0, abs=1e-15)
    cmds = commands(preview.html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"] == {"play": True, "repetitions": math.inf}
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert set(clips) == {visual_node(go.name) for go in robot.visual_model.geometryObjects}
    clip = clips[visual_node("platform_disc")]
    assert clip["fps"] == 12.5
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    assert [k["time"] for k in tracks[".position"]] == list(range(25))
    disc = robot.visual_model.geometryObjects[robot.visual_model.getGeometryId("platform_disc")]
    for k, x in enumerate(P):
        M = robot.pose_to_se3(Pose.from_array(x)) * disc.placement
        np.testing.assert_allclose(tracks[".position"][k]["value"], M.translation, atol=EXACT)
        qx, qy, qz, qw = tracks[".quaternion"][k]["value"]
        R = pin.Quaternion(qw, qx, qy, qz).toRotationMatrix()
        np.testing.assert_allclose(R, M.rotation, atol=EXACT)
    # The trace of the platform's top centre is drawn, one vertex per frame.
    path = by_path(cmds, "set_object")["/meshcat/overlays/platform_path"]["object"]
    pts = unpack_array(path["geometries"][0]["data"]["attributes"]["position"], 3)
    assert pts.shape == (25, 3)
    top = [robot.platform_placement(q).translation for q in preview.configurations]
    np.testing.assert_allclose(pts[:, :2], np.array(top)[:, :2], atol=1e-4)  # above E's path


def test_trajectory_forms_agree(robot):
    P = circle(9)
    from_array = robot.preview_trajectory(P).configurations
    from_poses = robot.preview_trajectory([Pose.from_array(x) for x in P]).configurations
    from_joints = robot.preview_trajectory(robot.igm_batch(P)).configurations
    from_configs = robot.preview_trajectory(from_array).configurations
    for Q in (from_poses, from_joints, from_configs):
        for a, b in zip(from_array, Q):
            Ma, Mb = robot.platform_placement(a), robot.platform_placement(b)
            assert np.linalg.norm(pin.log6(Ma.actInv(Mb)).vector) < EXACT
            np.testing.assert_allclose(robot.joints_of(a), robot.joints_of(b), atol=EXACT)


def test_trajectory_played_once(robot):
    cmds = commands(robot.preview_trajectory(circle(5), loop=False, trace=False).html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"]["repetitions"] == 1
    assert "/meshcat/overlays/platform_path" not in by_path(cmds, "set_object")


@pytest.mark.parametrize("bad", [np.zeros((0, 6)), np.zeros((4, 5)), np.zeros(6)])
def test_bad_trajectories_raise(robot, bad):
    with pytest.raises(ShapeError):
        robot.preview_trajectory(bad)


def test_bad_fps_raises(robot):
    with pytest.raises(InvalidInputError, match="fps"):
        robot.preview_trajectory(circle(3), fps=0.0)


# -- overlays -----------------------------------------------------------------------------
def test_point_cloud_overlay_holds_the_points_and_colours(robot):
    rng = np.random.default_rng(3)
    pts = robot.home_position + rng.uniform(-4e-3, 4e-3, (200, 3))
    values = rng.uniform(0.0, 5.0, 200)
    preview = robot.preview().add_points(pts, values=values, cmap="viridis", name="workspace")
    rgb = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 1.0]])
    preview.add_points(pts[:2], rgb, size=1e-3, name="two")
    objs = by_path(commands(preview.html()), "set_object")
    obj = objs["/meshcat/overlays/workspace"]["object"]
    assert obj["object"]["type"] == "Points"
    attrs = obj["geometries"][0]["data"]["attributes"]
    np.testing.assert_allclose(unpack_array(attrs["position"], 3), pts, atol=FLOAT32)
    colours = unpack_array(attrs["color"], 3)
    import matplotlib

    cm = matplotlib.colormaps["viridis"]
    # The smallest value takes the map's first colour, the largest its last (float32: 1e-7).
    np.testing.assert_allclose(colours[np.argmin(values)], cm(0.0)[:3], atol=1e-7)
    np.testing.assert_allclose(colours[np.argmax(values)], cm(1.0)[:3], atol=1e-7)
    two = objs["/meshcat/overlays/two"]["object"]
    np.testing.assert_array_equal(unpack_array(two["geometries"][0]["data"]["attributes"]["color"], 3), rgb)
    assert two["materials"][0]["size"] == 1e-3


def test_mesh_and_hull_overlays(robot):
    cube = np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T * 4e-3 + robot.home_position
    preview = robot.preview().add_hull(cube, colour=(0.2, 0.8, 0.2), opacity=0.5, name="hull")
    tri = np.array([[0, 1, 2]])
    preview.add_mesh(cube[:3], tri, vertex_colours=np.eye(3), name="triangle")
    objs = by_path(commands(preview.html()), "set_object")
    hull = objs["/meshcat/overlays/hull"]["object"]
    data = hull["geometries"][0]["data"]
    assert unpack_array(data["index"], 3).shape == (12, 3)  # a cube's hull: 6 faces, 12 triangles
    np.testing.assert_allclose(unpack_array(data["attributes"]["position"], 3), cube, atol=FLOAT32)
    mat = hull["materials"][0]
    assert mat["color"] == 0x33CC33 and mat["opacity"] == 0.5 and mat["transparent"]
    tri_obj = objs["/meshcat/overlays/triangle"]["object"]
    np.testing.assert_array_equal(
        unpack_array(tri_obj["geometries"][0]["data"]["attributes"]["color"], 3), np.eye(3)
    )


@pytest.mark.parametrize(
    "build",
    [
        lambda p: p.add_points(np.zeros((3, 2))),
        lambda p: p.add_points(np.zeros((3, 3)), colours=(1.2, 0.0, 0.0)),
        lambda p: p.add_points(np.zeros((3, 3)), values=np.zeros(2)),
        lambda p: p.add_points(np.zeros((3, 3)), size=0.0),
        lambda p: p.add_points(np.zeros((3, 3)), name="a/b"),
        lambda p: p.add_mesh(np.zeros((3, 3)), [[0, 1, 3]]),
        lambda p: p.add_mesh(np.zeros((3, 3)), [[0.0, 1.0, 2.0]]),
        lambda p: p.add_hull(np.zeros((5, 3))),
        lambda p: p.add_path(np.zeros((1, 3))),
        lambda p: p.remove("nothing"),
    ],
)
def test_bad_overlays_raise_typed_errors(robot, build):
    with pytest.raises(InvalidInputError):
        build(robot.preview())


# -- the page -----------------------------------------------------------------------------
def test_html_is_standalone(robot, tmp_path):
    out = robot.preview(Pose.from_mm_deg(z=-2.0)).add_points([[0, 0, 0.03]]).save_html(tmp_path / "p.html")
    text = out.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text and len(text) > 500_000  # the viewer's JavaScript is inline
    assert not re.search(r"<script[^>]*\bsrc\s*=", text, re.IGNORECASE)
    assert not re.search(r"<link[^>]*\bhref\s*=", text, re.IGNORECASE)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text, re.IGNORECASE)
    # Every drawing command is inline data, none fetched from elsewhere.
    assert re.findall(r'fetch\("([a-z]+):', text) and set(re.findall(r'fetch\("([a-z]+):', text)) == {"data"}


def test_scenes_do_not_leak_into_each_other(robot):
    robot.preview().add_points([[0, 0, 0.03]], name="first").look_at([0, 0, 0], [0.3, 0, 0]).html()
    cmds = commands(robot.preview().html())
    assert not [c for c in cmds if "overlays" in c.get("path", "")]
    positions = [c for c in cmds if c["type"] == "set_property" and c["property"] == "position"]
    assert len(positions) == 1  # only this preview's camera


def test_camera_frames_the_robot(robot):
    P = circle(9)
    P[:, 2] = -3e-3
    preview = robot.preview_trajectory(P).add_points([[0.0, 0.0, 0.05]])
    cam = preview.camera
    cmds = commands(preview.html())
    rig = transform(by_path(cmds, "set_transform")["/Cameras/default"])
    np.testing.assert_allclose(rig[:3, :3], np.eye(3), atol=0.0)
    np.testing.assert_allclose(rig[:3, 3], cam.target, atol=EXACT)
    props = {c["property"]: c["value"] for c in cmds if c["path"] == "/Cameras/default/rotated/<object>"}
    # meshcat's viewer turns its node /Cameras/default/rotated by Rx(pi/2) (three.js has y
    # up): the camera in B is target + Rx(pi/2) position.
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    np.testing.assert_allclose(Rx @ np.array(props["position"]) + cam.target, cam.position, atol=EXACT)
    assert props["fov"] == pytest.approx(math.degrees(cam.fov), abs=1e-12)
    # Framed on the 0.1 m robot, not metres away: every body of every frame, and the
    # overlay, in view of a square window.
    assert 0.1 < cam.distance < 0.5
    corners = geometry_corners(preview)
    assert cam.sees(corners, aspect=1.0).all()
    assert cam.sees([[0.0, 0.0, 0.05]]).all()
    assert corners.min(axis=0) == pytest.approx(preview.bounds()[0], abs=EXACT)


def test_camera_sees_is_a_frustum_test():
    cam = Camera(np.zeros(3), np.array([0.2, 0.0, 0.0]), fov=math.radians(60.0))
    half = math.tan(math.radians(30.0)) * 0.2
    assert cam.sees([[0, 0, 0], [0, 0, 0.99 * half], [0, 0.99 * half, 0]]).all()
    assert not cam.sees([[0, 0, 1.01 * half]]).any()
    assert not cam.sees([[0.4, 0, 0]]).any()  # behind the camera
    assert cam.sees([[0, 1.5 * half, 0]], aspect=2.0).all()
    with pytest.raises(InvalidInputError):
        Camera(np.zeros(3), np.zeros(3))


def test_look_at_fixes_the_camera(robot):
    preview = robot.preview().look_at([0, 0, 0.01], [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(preview.camera.position, [0.1, 0.1, 0.1])
    preview.frame(azimuth=0.0, elevation=0.0)
    assert preview.camera.position[1] == pytest.approx(preview.camera.target[1], abs=EXACT)
    with pytest.raises(InvalidInputError):
        preview.frame(elevation=math.pi / 2)


def test_opacity_and_collision_model(robot):
    objs = by_path(commands(robot.preview(opacity=0.4).html()), "set_object")
    mat = objs[visual_node("platform_disc")]["object"]["materials"][0]
    assert mat["transparent"] and mat["opacity"] == pytest.approx(0.4, abs=1e-12)
    assert robot.visual_model.geometryObjects[0].meshColor[3] == 1.0  # the robot's model untouched
    cmds = commands(robot.preview(collisions=True).html())
    vis = {c["path"]: c["value"] for c in cmds if c["type"] == "set_property" and c["property"] == "visible"}
    assert vis["/meshcat/smarpod/collisions"] is True and vis["/meshcat/smarpod/visuals"] is False


def test_live_url(robot):
    assert robot.preview().url().startswith("http://127.0.0.1:")


def test_jupyter_display(robot):
    html = robot.preview()._repr_html_()
    assert html.startswith("<div") and "<iframe srcdoc=" in html and "MeshCat.Viewer" in html


# -- the server ---------------------------------------------------------------------------
def meshcat_children() -> list[int]:
    """Pids of this process's children running a meshcat server (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (d / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if int(stat[1]) == os.getpid() and "meshcat" in cmd and stat[0] != "Z":
            out.append(int(d.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to list processes")
def test_one_server_for_many_previews(robot):
    robot.preview().html()
    pid = server_pid()
    for k in range(4):
        robot.preview(Pose.from_mm_deg(z=-k * 0.5)).html()
        assert server_pid() == pid
    assert meshcat_children() == [pid]
    close_server()
    assert server_pid() is None and meshcat_children() == []
    close_server()  # idempotent
    robot.preview().html()  # starts again
    assert len(meshcat_children()) == 1 and server_pid() != pid
