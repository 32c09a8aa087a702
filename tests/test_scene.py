"""The scene: shapes, bodies and names, scene files (exact round trip, schema errors), Pinocchio objects."""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import resources
from smarpod_pin.assembly import build_assembly
from smarpod_pin.exceptions import (
    ArgumentTypeError,
    GeometryFileError,
    InvalidInputError,
    MeshFileError,
    NonFiniteInputError,
    OutOfRangeError,
    PlacementError,
    SceneFileError,
    SceneNameError,
    ShapeError,
    SmarPodError,
    UnknownOptionError,
)
from smarpod_pin.geometry import Geometry
from smarpod_pin.scene import (
    MAX_LENGTH,
    OBSTACLE_RGBA,
    SAMPLE_RGBA,
    SCENE_CATEGORIES,
    Box,
    Cone,
    Cylinder,
    Mesh,
    Scene,
    SceneBody,
    Sphere,
    check_name,
    classify_scene_pair,
    robot_object_kinds,
    scene_pairs,
)

# The unit cube [-0.5, 0.5]^3: 8 corners, 12 outward triangles (two per face).
CUBE_VERTICES = np.array(
    [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=float
)
CUBE_TRIANGLES = (
    (0, 1, 3), (0, 3, 2),  # x = -0.5
    (4, 6, 7), (4, 7, 5),  # x = +0.5
    (0, 4, 5), (0, 5, 1),  # y = -0.5
    (2, 3, 7), (2, 7, 6),  # y = +0.5
    (0, 2, 6), (0, 6, 4),  # z = -0.5
    (1, 5, 7), (1, 7, 3),  # z = +0.5
)


def write_ascii_stl(path: Path, vertices: np.ndarray = CUBE_VERTICES, scale: float = 1.0) -> Path:
    lines = ["solid cube"]
    for tri in CUBE_TRIANGLES:
        a, b, c = (vertices[i] * scale for i in tri)
        n = np.cross(b - a, c - a)
        n = n / np.linalg.norm(n)
        lines += [f"  facet normal {n[0]:.1f} {n[1]:.1f} {n[2]:.1f}", "    outer loop"]
        lines += [f"      vertex {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}" for p in (a, b, c)]
        lines += ["    endloop", "  endfacet"]
    lines.append("endsolid cube")
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def write_obj(path: Path) -> Path:
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in CUBE_VERTICES]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in CUBE_TRIANGLES]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def aabb(geom: coal.CollisionGeometry) -> tuple[np.ndarray, np.ndarray]:
    geom.computeLocalAABB()
    return np.array(geom.aabb_local.min_), np.array(geom.aabb_local.max_)


def at(x: float = 0.0, y: float = 0.0, z: float = 0.0, rpy: tuple[float, ...] = (0, 0, 0)) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(np.array(rpy, dtype=float)), np.array([x, y, z]))


@pytest.fixture(scope="module")
def asm():
    return build_assembly(Geometry.nominal(), resources.leg_urdf_path())


@pytest.fixture()
def cube_stl(tmp_path: Path) -> Path:
    return write_ascii_stl(tmp_path / "cube.stl")


# -- shapes ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("make", "error"),
    [
        (lambda: Box((0.01, 0.02)), ShapeError),
        (lambda: Box((0.01, 0.02, 0.03, 0.04)), ShapeError),
        (lambda: Box(np.ones((3, 1)) * 0.01), ShapeError),
        (lambda: Box((0.01, math.nan, 0.03)), NonFiniteInputError),
        (lambda: Box((0.01, math.inf, 0.03)), NonFiniteInputError),
        (lambda: Box((0.01, -0.02, 0.03)), OutOfRangeError),
        (lambda: Box((0.0, 0.02, 0.03)), OutOfRangeError),
        (lambda: Box((0.01, True, 0.03)), ArgumentTypeError),
        (lambda: Box("abc"), ArgumentTypeError),
        (lambda: Box(0.01), ArgumentTypeError),
        (lambda: Box((0.01, "2", 0.03)), ArgumentTypeError),
        (lambda: Box((10.0, 20.0, 3.0)), OutOfRangeError),  # mm given as m
        (lambda: Cylinder(0.0, 0.01), OutOfRangeError),
        (lambda: Cylinder(0.01, -1e-3), OutOfRangeError),
        (lambda: Cylinder(True, 0.01), ArgumentTypeError),
        (lambda: Cylinder(0.01, None), ArgumentTypeError),
        (lambda: Cylinder(0.01, 1j), ArgumentTypeError),
        (lambda: Sphere(math.nan), NonFiniteInputError),
        (lambda: Sphere(-1e-3), OutOfRangeError),
        (lambda: Sphere(False), ArgumentTypeError),
        (lambda: Cone(0.01, math.inf), NonFiniteInputError),
        (lambda: Cone(-0.01, 0.01), OutOfRangeError),
        (lambda: Cone(3.0, 0.01), OutOfRangeError),
    ],
)
def test_shapes_refuse_bad_sizes(make, error):
    with pytest.raises(error) as info:
        make()
    assert isinstance(info.value, InvalidInputError) and isinstance(info.value, SmarPodError)


def test_shape_errors_name_the_value_and_the_unit():
    with pytest.raises(OutOfRangeError) as info:
        Box((0.01, -0.02, 0.03))
    assert info.value.name == "Box size[1]" and info.value.value == -0.02
    assert "-0.02" in str(info.value) and f"(0, {MAX_LENGTH:g}] m" in str(info.value)
    with pytest.raises(NonFiniteInputError) as info2:
        Cylinder(0.01, math.nan)
    assert info2.value.name == "Cylinder length" and "nan" in str(info2.value)
    with pytest.raises(ArgumentTypeError) as info3:
        Sphere(True)
    assert "[m]" in str(info3.value) and "bool" in str(info3.value)


def test_primitive_shapes_give_coal_geometry_and_bounding_radius():
    box = Box(np.array([0.01, 0.02, 0.004]))
    assert box.size == (0.01, 0.02, 0.004) and all(type(s) is float for s in box.size)
    g = box.collision_geometry()
    assert isinstance(g, coal.Box)
    np.testing.assert_array_equal(2 * np.array(g.halfSide), [0.01, 0.02, 0.004])
    assert box.bounding_radius == pytest.approx(0.5 * math.sqrt(0.01**2 + 0.02**2 + 0.004**2), rel=1e-15)
    lo, hi = aabb(g)
    assert np.linalg.norm(hi) == pytest.approx(box.bounding_radius, rel=1e-12)

    for cls in (Cylinder, Cone):
        s = cls(0.005, 0.02)
        g = s.collision_geometry()
        assert isinstance(g, getattr(coal, cls.__name__))
        assert g.radius == 0.005 and 2 * g.halfLength == 0.02
        lo, hi = aabb(g)  # centred, axis along z
        np.testing.assert_allclose(lo, [-0.005, -0.005, -0.01], atol=1e-15)
        np.testing.assert_allclose(hi, [0.005, 0.005, 0.01], atol=1e-15)
        assert s.bounding_radius == pytest.approx(math.hypot(0.005, 0.01), rel=1e-15)
    sphere = Sphere(0.003)
    g = sphere.collision_geometry()
    assert isinstance(g, coal.Sphere) and g.radius == 0.003
    assert sphere.bounding_radius == 0.003


def test_shapes_are_frozen_and_hashable():
    box = Box((0.01, 0.02, 0.03))
    with pytest.raises(dataclasses.FrozenInstanceError):
        box.size = (1.0, 1.0, 1.0)  # type: ignore[misc]
    assert box == Box([0.01, 0.02, 0.03]) and hash(box) == hash(Box([0.01, 0.02, 0.03]))
    assert Cylinder(0.01, 0.02) != Cone(0.01, 0.02)


# -- meshes ----------------------------------------------------------------------------
def test_ascii_stl_cube_matches_the_box_primitive(cube_stl):
    mesh = Mesh(cube_stl)
    g = mesh.collision_geometry()
    assert isinstance(g, coal.BVHModelOBBRSS) and g.num_tris == 12
    lo, hi = aabb(g)
    blo, bhi = aabb(Box((1.0, 1.0, 1.0)).collision_geometry())
    np.testing.assert_allclose(lo, blo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, bhi, rtol=0, atol=1e-12)
    assert mesh.bounding_radius == pytest.approx(math.sqrt(3) / 2, rel=1e-15)
    assert mesh.triangles.shape == (12, 3) and mesh.vertices.shape == (8, 3)


def test_mesh_scale_one_number_or_three(cube_stl):
    small = Mesh(cube_stl, 0.01)
    assert small.scale == (0.01, 0.01, 0.01)
    lo, hi = aabb(small.collision_geometry())
    blo, bhi = aabb(Box((0.01, 0.01, 0.01)).collision_geometry())
    np.testing.assert_allclose(lo, blo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, bhi, rtol=0, atol=1e-12)
    lo, hi = aabb(Mesh(cube_stl, (0.01, 0.02, 0.03)).collision_geometry())
    np.testing.assert_allclose(hi, [0.005, 0.01, 0.015], rtol=0, atol=1e-12)
    assert Mesh(cube_stl, 1.0) == Mesh(str(cube_stl), (1.0, 1.0, 1.0))


def test_obj_cube_matches_the_box_primitive(tmp_path):
    mesh = Mesh(write_obj(tmp_path / "cube.obj"), 0.02)
    lo, hi = aabb(mesh.collision_geometry())
    blo, bhi = aabb(Box((0.02, 0.02, 0.02)).collision_geometry())
    np.testing.assert_allclose(lo, blo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, bhi, rtol=0, atol=1e-12)
    hull = mesh.convex_hull()
    assert hull.num_points == 8
    lo, hi = aabb(hull)
    np.testing.assert_allclose(hi, bhi, rtol=0, atol=1e-12)


def test_mesh_path_is_made_absolute(cube_stl, monkeypatch):
    monkeypatch.chdir(cube_stl.parent)
    assert Mesh("cube.stl").path == str(cube_stl)


@pytest.mark.parametrize(
    ("content", "name", "words"),
    [
        (None, "missing.stl", "not found"),
        (b"", "empty.stl", "empty"),
        (b"  \n", "blank.stl", "empty"),
        (b"solid x\nendsolid x\n", "nofacet.stl", "coal cannot load"),
        (b"this is not a mesh\n", "garbage.stl", "coal cannot load"),
        (b"v 0 0 0\n", "cube.ply", "suffix"),
    ],
)
def test_bad_mesh_files_are_refused_naming_the_path(tmp_path, content, name, words):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(MeshFileError) as info:
        Mesh(p)
    assert info.value.path == str(p) and str(p) in str(info.value)
    assert words in info.value.reason
    assert isinstance(info.value, GeometryFileError) and isinstance(info.value, SmarPodError)


def test_a_folder_is_not_a_mesh(tmp_path):
    (tmp_path / "d.stl").mkdir()
    with pytest.raises(MeshFileError, match="folder"):
        Mesh(tmp_path / "d.stl")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_mesh_is_refused(cube_stl):
    cube_stl.chmod(0)
    try:
        with pytest.raises(MeshFileError, match="cannot read"):
            Mesh(cube_stl)
    finally:
        cube_stl.chmod(0o644)


def test_a_mesh_in_mm_needs_a_scale(tmp_path):
    p = write_ascii_stl(tmp_path / "big.stl", scale=20.0)  # a 20 mm cube written in mm
    with pytest.raises(OutOfRangeError, match=r"scale = 0\.001"):
        Mesh(p)
    assert Mesh(p, 1e-3).bounding_radius == pytest.approx(0.01 * math.sqrt(3), rel=1e-12)


@pytest.mark.parametrize(("scale", "error"), [(0.0, OutOfRangeError), (-1.0, OutOfRangeError),
                                              (True, ArgumentTypeError), ((1.0, 2.0), ShapeError),
                                              (math.nan, NonFiniteInputError), ("1", ArgumentTypeError)])
def test_mesh_scale_is_checked(cube_stl, scale, error):
    with pytest.raises(error):
        Mesh(cube_stl, scale)


def test_a_mesh_pickles_without_its_file(cube_stl):
    mesh = Mesh(cube_stl, 0.01)
    blob = pickle.dumps(mesh)
    cube_stl.unlink()
    back = pickle.loads(blob)
    assert back == mesh and back.digest == mesh.digest
    _, hi = aabb(back.collision_geometry())
    np.testing.assert_allclose(hi, [0.005] * 3, rtol=0, atol=1e-12)


def test_mesh_equality_follows_the_file_content(cube_stl):
    a = Mesh(cube_stl)
    write_ascii_stl(cube_stl, scale=0.5)
    assert Mesh(cube_stl) != a


# -- names -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    ["", "1stub", "has space", "dot.name", "x" * 65, "A_clip", "B_x", "C_rotule_0", "base", "Base",
     "base_plate", "platform", "platform_disc", "Platform_top", "platform_rotule_A", "universe", "UNIVERSE"],
)
def test_bad_or_robot_names_are_refused(name):
    with pytest.raises(SceneNameError) as info:
        check_name(name)
    assert info.value.name == name
    with pytest.raises(SceneNameError):
        Scene().add_sample(name, Sphere(1e-3), at())


@pytest.mark.parametrize("name", [3, None, b"stub"])
def test_names_must_be_strings(name):
    with pytest.raises(SceneNameError, match="string"):
        check_name(name)


def test_good_names_pass():
    for name in ("stub", "a_clip", "Holder-2", "x" * 64, "baseline_holder", "sample_A"):
        assert check_name(name) == name
    assert check_name("basement") == "basement"  # only "base" and "base_..." are the robot's


def test_every_robot_name_is_refused(asm):
    names = {go.name for gm in (asm.collision_model, asm.visual_model) for go in gm.geometryObjects}
    names |= {f.name for f in asm.model.frames} | set(asm.model.names)
    assert {"base_plate", "platform_disc", "platform", "universe", "A_rotule_0"} <= names
    for name in names:
        with pytest.raises(SceneNameError):
            check_name(name)


def test_names_are_unique_across_the_scene():
    scene = Scene().add_sample("stub", Sphere(1e-3), at())
    with pytest.raises(SceneNameError, match="already") as info:
        scene.add_obstacle("stub", Sphere(1e-3), at(z=0.05))
    assert info.value.name == "stub"
    body = scene.samples[0]
    with pytest.raises(SceneNameError, match="already"):
        Scene((body, body))


# -- placements ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("placement", "error"),
    [
        (np.eye(4), ArgumentTypeError),
        (((0, 0, 0), (0, 0, 0)), ArgumentTypeError),
        (None, ArgumentTypeError),
        (pin.SE3(np.eye(3) * 1.01, np.zeros(3)), PlacementError),  # not orthonormal
        (pin.SE3(np.array([[1.0, 1e-6, 0], [0, 1, 0], [0, 0, 1]]), np.zeros(3)), PlacementError),  # sheared
        (pin.SE3(np.diag([1.0, 1.0, -1.0]), np.zeros(3)), PlacementError),  # a reflection
        (pin.SE3(np.eye(3), np.array([0.0, math.nan, 0.0])), NonFiniteInputError),
        (pin.SE3(np.full((3, 3), math.inf), np.zeros(3)), NonFiniteInputError),
        (pin.SE3(np.eye(3), np.array([0.0, 0.0, 5.0])), OutOfRangeError),  # 5 m: mm given as m
    ],
)
def test_bad_placements_are_refused(placement, error):
    with pytest.raises(error):
        Scene().add_sample("stub", Sphere(1e-3), placement)
    with pytest.raises(error):
        Scene().add_obstacle("wall", Sphere(1e-3), placement)


def test_a_non_orthonormal_rotation_reports_its_defect():
    with pytest.raises(PlacementError) as info:
        Scene().add_sample("stub", Sphere(1e-3), pin.SE3(np.eye(3) * 1.01, np.zeros(3)))
    assert info.value.deviation == pytest.approx(1.01**2 - 1, rel=1e-12)
    assert info.value.tolerance == 1e-9 and "stub" in str(info.value)


def test_a_shape_must_be_a_shape():
    with pytest.raises(ArgumentTypeError):
        Scene().add_sample("stub", coal.Sphere(1e-3), at())  # type: ignore[arg-type]
    with pytest.raises(UnknownOptionError):
        SceneBody("stub", Sphere(1e-3), (0, 0, 0), (0, 0, 0), "chamber")


def test_a_placement_is_kept_to_a_few_ulps():
    rng = np.random.default_rng(1)
    for _ in range(200):
        M = pin.SE3(pin.exp3(rng.normal(size=3) * 2), rng.uniform(-0.1, 0.1, 3))
        body = Scene().add_sample("s", Sphere(1e-3), M).samples[0]
        np.testing.assert_allclose(body.placement.homogeneous, M.homogeneous, rtol=0, atol=2e-15)


# -- the scene -------------------------------------------------------------------------
def example_scene(mesh: Path | None = None) -> Scene:
    scene = (
        Scene()
        .add_sample("stub", Cylinder(6.35e-3, 10e-3), at(z=5e-3))
        .add_obstacle("pole_piece", Cone(15e-3, 20e-3), at(z=0.06, rpy=(math.pi, 0, 0)))
        .add_obstacle("detector", Box((0.02, 0.01, 0.003)), at(0.03, -0.01, 0.05, (0.1, -0.2, 0.3)))
        .add_sample("bead", Sphere(1.23456789e-3), at(1e-3, 2e-3, 11e-3))
    )
    if mesh is not None:
        scene = scene.add_sample("holder", Mesh(mesh, 0.004), at(-3e-3, 0, 4e-3, (0, 0, 0.5)))
    return scene


def test_add_returns_a_new_scene_and_leaves_the_old_one():
    empty = Scene()
    one = empty.add_sample("stub", Sphere(1e-3), at())
    assert len(empty) == 0 and len(one) == 1 and not empty and one
    two = one.add_obstacle("wall", Box((0.1, 0.01, 0.1)), at(y=0.05))
    assert one.names == ("stub",) and two.names == ("stub", "wall")
    assert two.without("stub").names == ("wall",) and two.names == ("stub", "wall")
    with pytest.raises(dataclasses.FrozenInstanceError):
        two.bodies = ()  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        two.samples[0].xyz = (1.0, 0.0, 0.0)  # type: ignore[misc]


def test_a_placement_returned_is_a_copy():
    scene = Scene().add_sample("stub", Sphere(1e-3), at(z=1e-3))
    M = scene.samples[0].placement
    M.translation = np.array([1.0, 1.0, 1.0])
    assert scene.samples[0].placement.translation[2] == 1e-3 and scene.samples[0].xyz == (0.0, 0.0, 1e-3)


def test_accessors():
    scene = example_scene()
    assert scene.names == ("stub", "pole_piece", "detector", "bead")
    assert [b.name for b in scene.samples] == ["stub", "bead"]
    assert [b.name for b in scene.obstacles] == ["pole_piece", "detector"]
    assert all(b.frame == "platform" and b.kind == "sample" for b in scene.samples)
    assert all(b.frame == "base" and b.kind == "obstacle" for b in scene.obstacles)
    assert [b.name for b in scene] == list(scene.names) and len(scene) == 4
    assert "bead" in scene and "nothing" not in scene
    assert scene.body("detector").shape == Box((0.02, 0.01, 0.003))
    with pytest.raises(SceneNameError, match="did you mean 'detector'"):
        scene.body("detektor")
    with pytest.raises(SceneNameError):
        scene.without("nothing")
    text = repr(scene)
    assert text.startswith("Scene(samples=[stub: Cylinder(") and "obstacles=[pole_piece: Cone(" in text
    assert scene.kinds() == (("stub", "sample"), ("pole_piece", "obstacle"), ("detector", "obstacle"),
                             ("bead", "sample"))


def test_equality_and_hash():
    assert example_scene() == example_scene() and hash(example_scene()) == hash(example_scene())
    assert example_scene() != example_scene().without("bead")
    moved = example_scene().without("bead").add_sample("bead", Sphere(1.23456789e-3), at(1e-3, 2e-3, 12e-3))
    assert moved != example_scene()


def test_scene_pickles(cube_stl):
    scene = example_scene(cube_stl)
    back = pickle.loads(pickle.dumps(scene))
    assert back == scene and back.names == scene.names
    assert back.body("holder").shape.digest == scene.body("holder").shape.digest


def test_scene_refuses_what_is_not_a_body():
    with pytest.raises(ArgumentTypeError):
        Scene(("stub",))  # type: ignore[arg-type]
    with pytest.raises(ArgumentTypeError):
        Scene(3)  # type: ignore[arg-type]


# -- scene files -----------------------------------------------------------------------
def bits(scene: Scene) -> list[tuple[float, ...]]:
    return [(*b.xyz, *b.rpy, *b.placement.homogeneous.ravel()) for b in scene]


def test_round_trip_is_exact(tmp_path, cube_stl):
    scene = example_scene(cube_stl)
    p = scene.to_toml(tmp_path / "scene.toml")
    back = Scene.from_file(p)
    assert back == scene
    for a, b in zip(bits(back), bits(scene)):  # bit for bit, rotations included
        assert [x.hex() for x in a] == [x.hex() for x in b]
    back.to_toml(tmp_path / "again.toml")
    assert (tmp_path / "again.toml").read_text() == p.read_text()


def test_round_trip_is_exact_for_awkward_floats(tmp_path):
    rng = np.random.default_rng(7)
    scene = Scene()
    for i in range(60):
        R = pin.exp3(rng.normal(size=3) * 3)
        if i % 10 == 0:  # gimbal lock: pitch +-90 deg
            R = pin.rpy.rpyToMatrix(rng.normal(), math.copysign(math.pi / 2, rng.normal()), rng.normal())
        t = rng.normal(size=3) * 10.0 ** rng.uniform(-12, -0.5, 3)
        size = tuple(10.0 ** rng.uniform(-8, 0.2, 3))
        add = scene.add_sample if i % 2 else scene.add_obstacle
        scene = add(f"b{i}", Box(size), pin.SE3(R, t))
    scene = scene.add_sample("tiny", Sphere(5e-324), at(5e-324, -2.0, 2.0, (math.pi, -math.pi / 2, 1e-300)))
    p = scene.to_toml(tmp_path / "scene.toml")
    back = Scene.from_file(p)
    assert back == scene
    for a, b in zip(bits(back), bits(scene)):
        assert [x.hex() for x in a] == [x.hex() for x in b]


def test_file_format_by_hand(tmp_path):
    (tmp_path / "scene.toml").write_text(
        """schema = 1

[[body]]
name = "stub"
frame = "platform"
shape = "cylinder"
radius_mm = 6.35
length_mm = 10
xyz_mm = [0, 0, 5.0]

[[body]]
name = "wall"
frame = "base"
shape = "box"
size_mm = [100, 10.5, 1e2]
rpy_deg = [30, 20, 90]
""",
        encoding="utf-8",
    )
    scene = Scene.from_file(tmp_path / "scene.toml")
    stub, wall = scene.body("stub"), scene.body("wall")
    assert stub.shape == Cylinder(0.00635, 0.01) and stub.xyz == (0.0, 0.0, 0.005)
    assert stub.rpy == (0.0, 0.0, 0.0) and stub.frame == "platform"
    assert wall.shape.size == (0.1, 0.0105, 0.1) and wall.xyz == (0.0, 0.0, 0.0)
    r, p, y = np.radians([30, 20, 90])
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(wall.placement.rotation, Rz @ Ry @ Rx, rtol=0, atol=1e-15)  # URDF rpy
    # each the float nearest to the exact angle (pi / 6 rounded once, not math.pi / 6)
    assert wall.rpy == (0.5235987755982989, 0.3490658503988659, math.pi / 2)
    np.testing.assert_allclose(wall.rpy, np.radians([30, 20, 90]), rtol=4e-16, atol=0)


def test_empty_scene_file(tmp_path):
    (tmp_path / "s.toml").write_text("schema = 1\n", encoding="utf-8")
    assert Scene.from_file(tmp_path / "s.toml") == Scene()
    assert Scene.from_file(Scene().to_toml(tmp_path / "t.toml")) == Scene()


def test_relative_mesh_path_is_resolved_against_the_file_folder(tmp_path, monkeypatch):
    folder = tmp_path / "sub"
    (folder / "meshes").mkdir(parents=True)
    write_ascii_stl(folder / "meshes" / "cube.stl")
    (folder / "scene.toml").write_text(
        'schema = 1\n[[body]]\nname = "holder"\nframe = "platform"\nshape = "mesh"\n'
        'path = "meshes/cube.stl"\nscale = 0.001\n',
        encoding="utf-8",
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    scene = Scene.from_file(Path("..") / "sub" / "scene.toml")
    mesh = scene.body("holder").shape
    assert isinstance(mesh, Mesh) and mesh.path == str(folder / "meshes" / "cube.stl")
    assert mesh.scale == (0.001, 0.001, 0.001)
    # written back: relative inside the file's folder, absolute outside it
    text = scene.to_toml(folder / "out.toml").read_text(encoding="utf-8")
    assert 'path = "meshes/cube.stl"' in text
    text = scene.to_toml(elsewhere / "out.toml").read_text(encoding="utf-8")
    assert f"path = {str(folder / 'meshes' / 'cube.stl')!r}".replace("'", '"') in text
    assert Scene.from_file(elsewhere / "out.toml") == scene


def test_to_toml_writes_atomically_and_refuses_a_folder(tmp_path):
    from smarpod_pin.exceptions import OutputFileError

    with pytest.raises(OutputFileError):
        example_scene().to_toml(tmp_path)
    with pytest.raises(OutputFileError):
        example_scene().to_toml(tmp_path / "missing" / "s.toml")
    assert list(tmp_path.iterdir()) == []


BODY = 'name = "stub"\nframe = "platform"\nshape = "cylinder"\nradius_mm = 6.35\nlength_mm = 10.0\n'


def scene_error(tmp_path: Path, text: str) -> SceneFileError:
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8") if isinstance(text, str) else p.write_bytes(text)
    with pytest.raises(SceneFileError) as info:
        Scene.from_file(p)
    err = info.value
    assert isinstance(err, GeometryFileError) and isinstance(err, SmarPodError)
    assert err.path == str(p) and str(p) in str(err)
    return err


@pytest.mark.parametrize(
    ("body", "key", "words"),
    [
        (BODY.replace("radius_mm", "radius_mn"), "body[0].radius_mn", "did you mean 'radius_mm'"),
        (BODY + "colour = 3\n", "body[0].colour", "unknown key"),
        (BODY + "size_mm = [1, 2, 3]\n", "body[0].size_mm", "not a key of a cylinder body"),
        (BODY.replace('"cylinder"', '"cylindre"'), "body[0].shape", "did you mean 'cylinder'"),
        (BODY.replace('"platform"', '"plattform"'), "body[0].frame", "did you mean 'platform'"),
        (BODY.replace('frame = "platform"\n', ""), "body[0].frame", "missing key 'frame'"),
        (BODY.replace('shape = "cylinder"\n', ""), "body[0].shape", "missing key 'shape'"),
        (BODY.replace("length_mm = 10.0\n", ""), "body[0].length_mm", "missing key 'length_mm'"),
        (BODY.replace("6.35", "true"), "body[0].radius_mm", "numeric"),
        (BODY.replace("6.35", '"6.35"'), "body[0].radius_mm", "numeric"),
        (BODY.replace("6.35", "[6.35]"), "body[0].radius_mm", "must be a number"),
        (BODY.replace("6.35", "nan"), "body[0].radius_mm", "finite"),
        (BODY.replace("6.35", "-inf"), "body[0].radius_mm", "finite"),
        (BODY.replace("6.35", "-6.35"), "body[0].radius_mm", "positive"),
        (BODY.replace("6.35", "0"), "body[0].radius_mm", "positive"),
        (BODY.replace("6.35", "2500"), "body[0].radius_mm", "at most 2000 mm"),
        (BODY + "xyz_mm = [1, 2]\n", "body[0].xyz_mm", "a list of 3 numbers"),
        (BODY + "xyz_mm = [1, 2, 3, 4]\n", "body[0].xyz_mm", "a list of 3 numbers"),
        (BODY + "xyz_mm = [1, false, 3]\n", "body[0].xyz_mm", "value[1] must be numeric"),
        (BODY + "xyz_mm = [1, 2, 3000]\n", "body[0].xyz_mm", "at most 2000 mm"),
        (BODY + "rpy_deg = [0, inf, 0]\n", "body[0].rpy_deg", "value[1] must be finite"),
        (BODY + "rpy_deg = 90\n", "body[0].rpy_deg", "a list of 3 numbers"),
    ],
)
def test_bad_bodies_are_refused_naming_body_and_key(tmp_path, body, key, words):
    err = scene_error(tmp_path, "schema = 1\n[[body]]\n" + body)
    assert err.key == key and words in str(err)
    assert err.body == "stub" and "(body 'stub')" in str(err)


def test_unknown_top_level_key_suggests_the_nearest(tmp_path):
    err = scene_error(tmp_path, "schema = 1\n[[bodies]]\n" + BODY)
    assert err.key == "bodies" and "did you mean 'body'" in err.reason


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("[[body]]\n" + BODY, "schema", "schema = 1"),
        ("schema = 2\n", "schema", "schema = 1"),
        ("schema = true\n", "schema", "schema = 1"),
        ("schema = 1\nbody = 3\n", "body", "array of tables"),
        ("schema = 1\nbody = [1, 2]\n", "body", "array of tables"),
        ("schema = 1\n[[body]]\n" + BODY.replace('name = "stub"\n', ""), "body[0].name", "missing key"),
        ("schema = 1\n[[body]]\n" + BODY.replace('"stub"', '"A_stub"'), "body[0].name", "robot"),
        ("schema = 1\n[[body]]\n" + BODY.replace('"stub"', '"has space"'), "body[0].name", "letter"),
        ("schema = 1\n[[body]]\n" + BODY + "[[body]]\n" + BODY, "body[1].name", "already names"),
        ("schema = 1\n[[body]]\n" + BODY.replace("6.35", "[[[1]]]"), "body[0].radius_mm[0]", "nested"),
        ("schema = 1\n[[body]]\n" + BODY + "rpy_deg = [0, 0, [90]]\n", "body[0].rpy_deg[2]", "nested"),
        ("schema = 1\n[[body\n", "", "not valid TOML"),
    ],
)
def test_bad_files_are_refused(tmp_path, text, key, words):
    err = scene_error(tmp_path, text)
    assert err.key == key and words in str(err)


def test_not_utf8_and_missing_files(tmp_path):
    err = scene_error(tmp_path, b"schema = 1\n# caf\xe9\n")
    assert err.key == "byte 16" and "UTF-8" in err.reason
    with pytest.raises(SceneFileError, match="cannot read"):
        Scene.from_file(tmp_path / "nothing.toml")


def test_a_missing_mesh_in_a_file_names_the_body_and_the_path(tmp_path):
    err = scene_error(
        tmp_path,
        'schema = 1\n[[body]]\nname = "holder"\nframe = "base"\nshape = "mesh"\npath = "gone.stl"\n',
    )
    assert err.key == "body[0].path" and err.body == "holder"
    assert str(tmp_path / "gone.stl") in err.reason and "not found" in err.reason


def test_a_bad_mesh_scale_in_a_file(tmp_path, cube_stl):
    head = 'schema = 1\n[[body]]\nname = "holder"\nframe = "base"\nshape = "mesh"\npath = "cube.stl"\n'
    assert scene_error(tmp_path, head + "scale = 0\n").key == "body[0].scale"
    assert scene_error(tmp_path, head + "scale = [1, 2]\n").key == "body[0].scale"
    assert scene_error(tmp_path, head + "scale = 1000\n").key == "body[0].scale"  # 1 m cube x 1000
    (tmp_path / "ok.toml").write_text(head + "scale = [0.01, 0.02, 0.03]\n", encoding="utf-8")
    assert Scene.from_file(tmp_path / "ok.toml").body("holder").shape.scale == (0.01, 0.02, 0.03)


def test_from_dict_takes_plain_floats():
    data = {"schema": 1, "body": [{"name": "bead", "frame": "platform", "shape": "sphere", "radius_mm": 1.5,
                                   "xyz_mm": [0.1, 0.2, 0.3]}]}
    body = Scene.from_dict(data).body("bead")
    assert body.shape == Sphere(0.0015) and body.xyz == (1e-4, 2e-4, 3e-4)


# -- Pinocchio objects ---------------------------------------------------------------------
def test_geometry_objects_are_placed_by_se3_algebra(cube_stl):
    d = np.array([1e-3, -2e-3, 7e-3])
    joint_M_platform = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.0, 1e-3, 2e-3]))
    obstacle_M = at(0.02, 0.01, 0.06, (0.3, 0.2, 0.1))
    scene = (Scene().add_sample("stub", Cylinder(3e-3, 4e-3), pin.SE3(np.eye(3), d))
             .add_obstacle("wall", Box((0.01, 0.02, 0.03)), obstacle_M)
             .add_sample("holder", Mesh(cube_stl, 0.005), at(z=1e-3)))
    objs = scene.geometry_objects(7, joint_M_platform, platform_frame_id=12)
    assert [o.name for o in objs] == list(scene.names) and [n for n, _ in scene.kinds()] == list(scene.names)
    stub, wall, holder = objs
    assert stub.parentJoint == 7 and stub.parentFrame == 12
    expected = joint_M_platform * pin.SE3(np.eye(3), d)
    assert stub.placement.isApprox(expected, 1e-15)
    np.testing.assert_allclose(stub.placement.translation, joint_M_platform.act(d), rtol=0, atol=1e-17)
    assert wall.parentJoint == 0 and wall.parentFrame == 0 and wall.placement.isApprox(obstacle_M, 1e-15)
    assert isinstance(stub.geometry, coal.Cylinder) and isinstance(wall.geometry, coal.Box)
    assert isinstance(holder.geometry, coal.BVHModelOBBRSS) and holder.meshPath == str(cube_stl)
    np.testing.assert_array_equal(holder.meshScale, [0.005] * 3)
    np.testing.assert_array_equal(stub.meshColor, SAMPLE_RGBA)
    np.testing.assert_array_equal(wall.meshColor, OBSTACLE_RGBA)
    assert SAMPLE_RGBA[:3] != OBSTACLE_RGBA[:3] and SAMPLE_RGBA[3] < 1 and OBSTACLE_RGBA[3] < 1
    assert scene.geometry_objects(7)[0].placement.isApprox(pin.SE3(np.eye(3), d), 0.0)
    assert stub.geometry is not scene.geometry_objects(7)[0].geometry  # a new coal object each call


@pytest.mark.parametrize(("args", "error"), [((0,), OutOfRangeError), ((True,), ArgumentTypeError),
                                             ((1.0,), ArgumentTypeError), ((1, np.eye(4)), ArgumentTypeError),
                                             ((1, None, -1), OutOfRangeError)])
def test_geometry_objects_check_their_arguments(args, error):
    with pytest.raises(error):
        example_scene().geometry_objects(*args)


def test_geometry_objects_follow_the_platform_in_the_assembly(asm):
    d = np.array([2e-3, 1e-3, 6e-3])
    scene = (example_scene().add_sample("probe", Sphere(1e-3), pin.SE3(np.eye(3), d)))
    fp = asm.platform_frame_id
    jMp = asm.model.frames[fp].placement
    gm = asm.collision_model.copy()
    for go in scene.geometry_objects(asm.platform_joint_id, jMp, fp):
        gm.addGeometryObject(go)
    data, gdata = asm.model.createData(), gm.createData()
    E = asm.home_placement.translation + [1e-3, 0, -5e-4]
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.05, -0.03, 0.1), E)
    q = asm.configuration(np.zeros((3, 3)), placement)
    pin.framesForwardKinematics(asm.model, data, q)
    pin.updateGeometryPlacements(asm.model, data, gm, gdata)
    oMp = data.oMf[fp]
    assert oMp.isApprox(placement, 1e-12)
    for b in scene:
        oMg = gdata.oMg[gm.getGeometryId(b.name)]
        want = oMp * b.placement if b.frame == "platform" else b.placement
        assert oMg.isApprox(want, 1e-12), b.name
    np.testing.assert_allclose(gdata.oMg[gm.getGeometryId("probe")].translation, oMp.act(d), atol=1e-15)


def test_scene_pairs_categories(asm):
    robot = robot_object_kinds(asm)
    kinds = dict(robot)
    assert kinds["base_plate"] == "base" and kinds["platform_disc"] == "platform"
    assert kinds["A_leg_mount_0"] == "mount" and kinds["B_rotule_0"] == "leg"
    scene = example_scene()
    pairs = scene_pairs(scene, robot)
    got = {(p.first, p.second): p.category for p in pairs}
    assert {p.category for p in pairs} == set(SCENE_CATEGORIES)
    assert got[("stub", "pole_piece")] == "sample-obstacle" and got[("bead", "detector")] == "sample-obstacle"
    assert got[("stub", "A_rotule_0")] == "sample-leg" and got[("stub", "C_leg_mount_0")] == "sample-leg"
    assert got[("stub", "base_plate")] == "sample-base"
    assert got[("detector", "platform_disc")] == "platform-obstacle"
    assert got[("detector", "A_radial_carriage_0")] == "leg-obstacle"
    assert ("stub", "platform_disc") not in got  # never sample-platform
    assert ("detector", "base_plate") not in got and ("detector", "A_leg_mount_0") not in got  # both fixed
    assert ("stub", "bead") not in got and ("pole_piece", "detector") not in got
    assert len(pairs) == len(set(got))
    assert classify_scene_pair("sample", "platform")[0] == "excluded"
    assert classify_scene_pair("obstacle", "obstacle")[0] == "excluded"


def test_scene_pairs_refuse_clashes_and_unknown_kinds():
    scene = example_scene()
    with pytest.raises(SceneNameError, match="robot"):
        scene_pairs(scene, [("stub", "leg")])
    with pytest.raises(UnknownOptionError):
        scene_pairs(scene, [("x", "arm")])


def test_pairs_find_a_sample_hitting_an_obstacle(asm):
    h = asm.home_placement.translation[2]
    scene = (Scene().add_sample("tall", Cylinder(2e-3, 40e-3), at(z=22e-3))
             .add_obstacle("pole_piece", Cone(10e-3, 10e-3), at(z=h + 0.05)))  # sample top: h + 42 mm
    fp = asm.platform_frame_id
    gm = asm.collision_model.copy()
    for go in scene.geometry_objects(asm.platform_joint_id, asm.model.frames[fp].placement, fp):
        gm.addGeometryObject(go)
    pairs = scene_pairs(scene, robot_object_kinds(asm))
    for p in pairs:
        gm.addCollisionPair(pin.CollisionPair(gm.getGeometryId(p.first), gm.getGeometryId(p.second)))
    data, gdata = asm.model.createData(), gm.createData()

    def colliding(dz: float) -> set[tuple[str, str]]:
        q = asm.configuration(np.zeros((3, 3)), at(z=h + dz))
        pin.computeCollisions(asm.model, data, gm, gdata, q, False)
        out = set()
        for k, cp in enumerate(gm.collisionPairs):
            if gdata.collisionResults[k].isCollision():
                out.add((gm.geometryObjects[cp.first].name, gm.geometryObjects[cp.second].name))
        return out

    assert colliding(0.0) == set()
    assert ("tall", "pole_piece") in colliding(12e-3)


def test_a_mesh_that_cannot_be_read_is_refused(cube_stl, monkeypatch):
    def refuse(self: Path) -> bytes:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", refuse)
    with pytest.raises(MeshFileError, match="cannot read mesh file: Permission denied") as info:
        Mesh(cube_stl)
    assert info.value.path == str(cube_stl)
