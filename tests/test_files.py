"""Packaged files: the URDF (two parsers), the geometry file and its round trip, the wheel."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.resources import leg_urdf_path, nominal_geometry_path


def test_packaged_files_exist():
    assert leg_urdf_path().is_file()
    assert nominal_geometry_path().is_file()


def test_urdf_parses_with_an_independent_parser_and_agrees_with_pinocchio():
    yourdfpy = pytest.importorskip("yourdfpy")
    urdf = yourdfpy.URDF.load(str(leg_urdf_path()), load_meshes=False, build_scene_graph=False)
    joints = {j.name: j for j in urdf.robot.joints}
    model = pin.buildModelFromUrdf(str(leg_urdf_path()))
    for k, name in enumerate(("radial", "tangential", "passive"), start=1):
        j = joints[name]
        assert j.type == "prismatic"
        np.testing.assert_allclose(model.jointPlacements[k].translation, j.origin[:3, 3], atol=0)
        if name == "passive":  # its travel is the geometry file's: no bounds in the URDF
            assert j.limit.lower is None and j.limit.upper is None
            continue
        assert model.lowerPositionLimit[k - 1] == j.limit.lower == -0.006
        assert model.upperPositionLimit[k - 1] == j.limit.upper == 0.006
    assert {link.name for link in urdf.robot.links} >= {"leg_mount", "rotule"}
    # the shapes are the geometry file's dimensions: the URDF has none
    assert not any(link.visuals or link.collisions for link in urdf.robot.links)


def test_the_robots_shapes_and_passive_travel_come_from_the_dimensions():
    robot = SmarPod.nominal()
    d = robot.geometry.dimensions
    np.testing.assert_array_equal(robot.limits.lower[:, 2], d["passive_travel"][0])
    np.testing.assert_array_equal(robot.limits.upper[:, 2], d["passive_travel"][1])
    gm = robot.collision_model
    mount = gm.geometryObjects[gm.getGeometryId("A_leg_mount_0")].geometry
    L, W, _ = d["stage_size"]  # the SLC-1720-S footprint 22 x 17 mm, its stator part of its height
    np.testing.assert_allclose(2 * mount.halfSide, [L, W, d["stage_stator_height"]], rtol=1e-15)
    # drawn and checked alike: the visual model holds the same shapes, in the same places
    for go in gm.geometryObjects:
        vo = robot.visual_model.geometryObjects[robot.visual_model.getGeometryId(go.name)]
        assert vo.parentJoint == go.parentJoint and vo.placement == go.placement
        assert type(vo.geometry) is type(go.geometry)


def test_every_value_has_its_source():
    g = Geometry.nominal()
    assert all(q.source for q in g.quantities.values())
    assert "thesis" in g.source("assembly.rotule_circumradius")
    assert g.status("rotule_tilt_max") == "assumed" and g.status("stage_size") == "datasheet"
    assert all(q.status in ("assumed", "measured", "datasheet") for k, q in g.quantities.items()
               if k.startswith("dimensions."))


def test_geometry_round_trips_through_toml(tmp_path):
    g = Geometry.nominal()
    p = tmp_path / "copy.toml"
    p.write_text(g.to_toml())
    back = Geometry.from_file(p)
    # written in SI (repr of each float): values come back bit for bit, sources too
    assert {k: (q.value, q.source) for k, q in back.quantities.items()} == {
        k: (q.value, q.source) for k, q in g.quantities.items()
    }
    assert back.leg_names == g.leg_names and back.name == g.name and back.deviations == g.deviations
    r1, r2 = SmarPod(g), SmarPod.from_files(p)
    np.testing.assert_array_equal(r1.maps.p0, r2.maps.p0)


def test_a_changed_geometry_changes_the_model(tmp_path):
    text = nominal_geometry_path().read_text().replace("value = 15.96", "value = 17.0")
    p = tmp_path / "wide.toml"
    p.write_text(text)
    r = SmarPod.from_files(p)
    np.testing.assert_allclose(np.linalg.norm(r.maps.p0 - r.home_position, axis=1), 17e-3, atol=1e-17)


def test_works_outside_the_checkout(tmp_path):
    code = "from smarpod_pin import SmarPod, Pose; r = SmarPod.nominal(); print(r.igm(Pose(z=-0.002))[0, 2])"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    assert float(out.stdout) == pytest.approx(-0.004, abs=1e-15)


def test_pinocchio_objects_are_exposed():
    r = SmarPod.nominal()
    assert r.model.nq == 16 and r.model.nv == 15
    assert len(r.constraint_models) == 3
    names = list(r.model.names)
    for leg in "ABC":
        for j in ("radial", "tangential", "passive"):
            assert f"{leg}_{j}" in names
        assert r.model.existFrame(f"{leg}_rotule")
    geoms = {g.name for g in r.collision_model.geometryObjects}
    assert {"A_rotule_0", "platform_disc", "base_plate"} <= geoms
