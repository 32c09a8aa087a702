"""Every input file is checked against its schema: geometry TOML, leg URDF, measurement JSON.

Each malformed file is made in ``tmp_path`` from a valid one (the packaged geometry and URDF,
a measurement file written by ``to_json``). Every case asserts the typed error, the file and
the field it names, and words of what was expected. The valid files still load.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from smarpod_pin import Geometry, Pose, SmarPod
from smarpod_pin.assembly import load_leg
from smarpod_pin.calibration import load_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.measurements import MeasurementSet, to_json
from smarpod_pin.exceptions import GeometryFileError, MeasurementFileError
from smarpod_pin.resources import leg_urdf_path, nominal_geometry_path

Edit = Callable[[str], "str | bytes"]


def sub(old: str, new: str, count: int = 1) -> Edit:
    """Replace ``old`` (which must be in the file, so a changed packaged file fails the test)."""

    def edit(text: str) -> str:
        assert old in text, f"{old!r} is not in the valid file"
        return text.replace(old, new, count)

    return edit


def append(extra: str) -> Edit:
    return lambda text: text + extra


def bad_byte(anchor: str, at: int) -> Edit:
    """The file as bytes with ``anchor[at]`` replaced by the invalid UTF-8 byte 0xFF."""

    def edit(text: str) -> bytes:
        raw = text.encode("utf-8")
        assert anchor.encode() in raw
        i = raw.index(anchor.encode()) + at
        return raw[:i] + b"\xff" + raw[i + 1 :]

    return edit


def _offset(text: str, anchor: str, at: int) -> int:
    return text.encode("utf-8").index(anchor.encode()) + at


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content, encoding="utf-8")
    return p


# -- geometry TOML ------------------------------------------------------------------------------
GEOMETRY = nominal_geometry_path().read_text(encoding="utf-8")
HOME = "value = 16.71"  # assembly.home_height
AZ = "[30.0, 150.0, 270.0]"  # assembly.leg_azimuths
DEV = '\n[deviations.A]\nscale = { value = [0.01, -0.02], unit = "", source = "test" }\n'

GEOMETRY_CASES: list[tuple[str, Edit, str, tuple[str, ...]]] = [
    # unknown names, with the nearest valid one
    ("typo section", append(DEV.replace("deviations", "deviation")), "deviation",
     ("unknown top-level keys or sections", "did you mean 'deviations'")),
    ("unknown leg", append(DEV.replace("deviations.A", "deviations.D")), "deviations.D",
     ("unknown legs ['D']", "legs are ['A', 'B', 'C']")),
    ("typo leg name", append(DEV.replace("deviations.A", "deviations.a")), "deviations.a", ("unknown legs",)),
    ("unknown top-level key", sub("schema = 2\n", "schema = 2\nnmae = 'x'\n"), "nmae",
     ("did you mean 'name'",)),
    ("unknown section", append("\n[extras]\n"), "extras",
     ("unknown top-level keys or sections", "expected one of")),
    ("typo key", sub("home_height =", "home_heigth ="), "assembly.home_heigth",
     ("in [assembly]", "did you mean 'home_height'")),
    ("key in the wrong section",
     sub("[dimensions]\n", "[dimensions]\nhome_height = { value = 1.0, unit = \"mm\" }\n"),
     "dimensions.home_height", ("unknown keys ['home_height'] in [dimensions]", "rotule_tilt_max")),
    ("status outside the dimensions",
     sub('value = 16.71, unit = "mm"', 'value = 16.71, unit = "mm", status = "assumed"'),
     "assembly.home_height.status", ("unknown fields ['status']", "expected one of: value, unit, source")),
    ("dimension without a status", sub('unit = "mm", status = "assumed", source = "ball of the rotule"',
                                        'unit = "mm", source = "ball of the rotule"'),
     "dimensions.rotule_radius", ("missing field 'status'", "'assumed', 'measured', 'datasheet'")),
    ("unknown status", sub('status = "assumed", source = "ball of the rotule"',
                           'status = "meassured", source = "ball of the rotule"'),
     "dimensions.rotule_radius", ("status must be one of", "did you mean 'measured'")),
    ("status not a string", sub('status = "assumed", source = "ball of the rotule"',
                                'status = 1, source = "ball of the rotule"'),
     "dimensions.rotule_radius", ("status must be one of",)),
    ("schema-1 section in a schema-2 file", sub("[dimensions]\n", "[limits]\n\n[dimensions]\n"), "limits",
     ("a section of schema 1", "[dimensions]", "each with a status")),
    ("typo deviation key", append(DEV.replace("scale =", "scael =")), "deviations.A.scael",
     ("unknown keys", "did you mean 'scale'")),
    ("typo entry field", sub('value = 16.71, unit = "mm"', 'value = 16.71, units = "mm"'),
     "assembly.home_height.units", ("unknown fields ['units']", "did you mean 'unit'")),
    # types
    ("boolean value", sub(HOME, "value = true"), "assembly.home_height", ("must be numeric", "a boolean")),
    ("string value", sub(HOME, 'value = "16.71"'), "assembly.home_height", ("must be numeric", "a string")),
    ("date value", sub(HOME, "value = 2024-01-01"), "assembly.home_height", ("must be numeric", "a date")),
    ("table value", sub(HOME, "value = { x = 1.0 }"), "assembly.home_height", ("must be numeric", "a table")),
    ("boolean in a list", sub(AZ, "[30.0, true, 270.0]"), "assembly.leg_azimuths",
     ("value[1] must be numeric", "a boolean", "deg")),
    ("string in a list", sub(AZ, '[30.0, "150", 270.0]'), "assembly.leg_azimuths", ("value[1]", "a string")),
    ("list for a number", sub(HOME, "value = [16.71]"), "assembly.home_height",
     ("must be a number", "not a list")),
    ("number for a list", sub(AZ, "30.0"), "assembly.leg_azimuths", ("list of 3 numbers",)),
    ("boolean schema", sub("schema = 2", "schema = true"), "schema", ("schema = 2 (an integer)",)),
    ("float schema", sub("schema = 2", "schema = 2.0"), "schema", ("an integer",)),
    ("unknown schema", sub("schema = 2", "schema = 3"), "schema", ("expected schema = 2", "got 3")),
    ("boolean deviation", append(DEV.replace("[0.01, -0.02]", "[true, false]")), "deviations.A.scale",
     ("value[0] must be numeric", "a boolean", "dimensionless")),
    ("section not a table", sub("schema = 2\n", "schema = 2\ndeviations = 5\n"), "deviations",
     ("must be a table of legs",)),
    ("leg not a table", append("\n[deviations]\nA = 3\n"), "deviations.A", ("must be a table",)),
    # units
    ("unit of the wrong dimension", sub('value = 16.71, unit = "mm"', 'value = 16.71, unit = "deg"'),
     "assembly.home_height", ("unit must be one of 'm', 'mm', 'um', 'nm'", "'deg'")),
    ("unit missing", sub('value = 16.71, unit = "mm", ', "value = 16.71, "), "assembly.home_height",
     ("missing field 'unit'",)),
    ("unit not a string", sub('value = 16.71, unit = "mm"', "value = 16.71, unit = 1"),
     "assembly.home_height", ("unit must be one of",)),
    ("infinite value", sub(HOME, "value = 1e999"), "assembly.home_height", ("must be finite",)),
    # degenerate geometry
    ("equal azimuths", sub(AZ, "[30.0, 30.0, 270.0]"), "assembly.leg_azimuths",
     ("legs A and B have coincident azimuths", "more than 1e-06 rad apart")),
    ("azimuths a turn apart", sub(AZ, "[30.0, 390.0, 270.0]"), "assembly.leg_azimuths",
     ("coincident", "modulo a turn")),
    # dimensions that disagree (smarpod_pin.dimensions.problems)
    ("stator as high as its stage",
     sub("stage_stator_height = { value = 4.0", "stage_stator_height = { value = 8.5"),
     "dimensions.stage_stator_height", ("is not below the stage's height 8.5 mm", "no height")),
    ("passive travel without home", sub("value = [-10.0, 10.0]", "value = [1.0, 10.0]"),
     "dimensions.passive_travel", ("does not hold home", "lower < 0 < upper")),
    ("neck as thick as the ball",
     sub("rotule_neck_radius = { value = 0.75", "rotule_neck_radius = { value = 1.5"),
     "dimensions.rotule_neck_radius", ("is not below the ball's radius 1.5 mm",)),
    ("tilt the socket cannot hold",
     sub("rotule_tilt_max = { value = 30.0", "rotule_tilt_max = { value = 61.0"),
     "dimensions.rotule_tilt_max", ("socket opening wider than the ball", "must be below 60 deg")),
    ("socket narrower than the ball", sub("socket_radius = { value = 2.5", "socket_radius = { value = 1.2"),
     "dimensions.socket_radius", ("does not enclose the ball",)),
    ("neck shorter than the ball", sub("rotule_height = { value = 5.2", "rotule_height = { value = 1.0"),
     "dimensions.rotule_height", ("puts the rail inside the ball",)),
    ("numerically coincident azimuths", sub(AZ, "[30.0, 150.0, 150.00000001]"), "assembly.leg_azimuths",
     ("legs B and C",)),
    ("zero actuator scale", append(DEV.replace("[0.01, -0.02]", "[-1, 0]")), "deviations.A.scale",
     ("value[0] (radial actuator)", "1 + k = 0.0", "k > -1")),
    ("negative actuator scale", append(DEV.replace("[0.01, -0.02]", "[0.0, -1.5]")), "deviations.A.scale",
     ("value[1] (tangential actuator)", "1 + k = -0.5")),
    # nesting
    ("nested arrays", sub(HOME, "value = [[[[16.71]]]]"), "assembly.home_height.value[0][0]",
     ("nested deeper than the format's 5 levels",)),
    ("deep dotted table", append("\n[" + ".".join(["deviations"] * 3000) + "]\n"),
     "deviations.deviations.deviations.deviations.deviations", ("nested deeper",)),
    ("arrays nested 3000 deep", sub(HOME, "value = " + "[" * 3000 + "]" * 3000), "",
     ("nested too deep to parse",)),
    ("inline tables nested 3000 deep", sub(HOME, "value = " + "{a = " * 3000 + "1" + "}" * 3000), "",
     ("nested too deep to parse",)),
    # encoding
    ("not UTF-8 (comment)", bad_byte("Nominal", 3), f"byte {_offset(GEOMETRY, 'Nominal', 3)}",
     (f"byte offset {_offset(GEOMETRY, 'Nominal', 3)} (line 1)", "invalid byte 0xff", "UTF-8")),
    ("not UTF-8 (value)", bad_byte("SmarPod 115.25 (nominal)", 0),
     f"byte {_offset(GEOMETRY, 'SmarPod 115.25 (nominal)', 0)}", ("not UTF-8 text",)),
    ("Latin-1 file", lambda t: t.replace("appendix A", "appendix \u00e9").encode("latin-1"),
     f"byte {GEOMETRY.encode().index(b'appendix A') + 9}", ("not UTF-8",)),
]


@pytest.mark.parametrize(("edit", "key", "needles"), [c[1:] for c in GEOMETRY_CASES],
                         ids=[c[0] for c in GEOMETRY_CASES])
def test_malformed_geometry_is_rejected(tmp_path, edit, key, needles):
    p = _write(tmp_path, "geom.toml", edit(GEOMETRY))
    with pytest.raises(GeometryFileError) as exc:
        Geometry.from_file(p)
    e = exc.value
    assert e.path == str(p)
    assert e.key == key
    msg = str(e)
    assert msg.startswith(f"{p} [{key}]: " if key else f"{p}: ")
    for needle in needles:
        assert needle in msg, msg


def test_from_dict_rejects_deep_python_structures():
    """A mapping built in Python, nested far beyond the recursion limit: an error, not a RecursionError."""
    import tomllib

    data: dict[str, Any] = tomllib.loads(GEOMETRY)
    node: dict[str, Any] = {}
    data["deviations"] = {"A": {"scale": node}}
    for _ in range(10_000):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(GeometryFileError, match="nested deeper") as exc:
        Geometry.from_dict(data, path="<deep>")
    assert exc.value.key == "deviations.A.scale.x.x"
    with pytest.raises(GeometryFileError, match="must be a table of sections"):
        Geometry.from_dict([1, 2], path="<list>")  # type: ignore[arg-type]


def test_valid_geometry_still_loads(tmp_path):
    g = Geometry.from_file(nominal_geometry_path())
    assert g.leg_names == ("A", "B", "C")
    np.testing.assert_allclose(np.degrees(g.leg_azimuths), [30.0, 150.0, 270.0])
    # legal edge cases: integers, azimuths a turn away, deviations with a scale near -1
    text = GEOMETRY.replace(AZ, "[30, 150.0, -90.0]") + DEV.replace("[0.01, -0.02]", "[-0.5, 0]")
    g2 = Geometry.from_file(_write(tmp_path, "ok.toml", text))
    assert g2.deviations[0].scale == (-0.5, 0.0)
    assert g2.leg_azimuths[2] == pytest.approx(-np.pi / 2)
    # the round trip of a calibrated geometry
    back = Geometry.from_file(_write(tmp_path, "back.toml", g2.to_toml()))
    assert back.deviations == g2.deviations


# -- leg URDF -----------------------------------------------------------------------------------
URDF = leg_urdf_path().read_text(encoding="utf-8")
RADIAL_AXIS = '<axis xyz="1 0 0"/>'
TANGENTIAL_AXIS = '<axis xyz="0 -1 0"/>'
PASSIVE_AXIS = '<axis xyz="-0.8660254037844386 0 0.5"/>'
RADIAL_LIMIT = '<limit lower="-0.006" upper="0.006" effort="3.0" velocity="0.013"/>'  # first: radial
PASSIVE_LIMIT = '<limit effort="0.0" velocity="1.0"/>'
GAZEBO = '\n  <gazebo reference="rotule"><material>Gazebo/Red</material></gazebo>\n</robot>'


def _deep_gazebo(levels: int) -> Edit:
    return sub("</robot>", "<gazebo>" + "<x>" * levels + "</x>" * levels + "</gazebo></robot>")


URDF_CASES: list[tuple[str, Edit, str, tuple[str, ...]]] = [
    # degenerate leg
    ("zero radial axis", sub(RADIAL_AXIS, '<axis xyz="0 0 0"/>'), "joint radial axis",
     ("is a zero vector", "non-zero direction")),
    ("zero passive axis", sub(PASSIVE_AXIS, '<axis xyz="0 0 0.0"/>'), "joint passive axis", ("zero vector",)),
    ("tangential axis along radial", sub(TANGENTIAL_AXIS, '<axis xyz="-2 0 0"/>'), "joint tangential axis",
     ("parallel to the joint radial axis", "linearly independent")),
    ("passive axis along tangential", sub(PASSIVE_AXIS, '<axis xyz="0 1 0"/>'), "joint passive axis",
     ("parallel to the joint tangential axis",)),
    ("coplanar axes", sub(PASSIVE_AXIS, '<axis xyz="1 1 0"/>'), "joint passive axis",
     ("coplanar with the radial and tangential axes", "|det| = 0")),
    ("nearly coplanar axes", sub(PASSIVE_AXIS, '<axis xyz="1 1 1e-9"/>'), "joint passive axis",
     ("coplanar",)),
    ("radial lower > upper", sub(RADIAL_LIMIT, RADIAL_LIMIT.replace('"-0.006" upper="0.006"',
                                                                     '"0.006" upper="-0.006"')),
     "joint radial limit", ("lower = 0.006 m is above upper = -0.006 m", "expected lower <= upper")),
    ("tangential lower > upper", sub('<limit lower="-0.006" upper="0.006" effort="3.0" velocity="0.013"/>\n  '
                                     '</joint>\n\n  <!-- Tangential slider',
                                     '<limit lower="0.02" upper="0.006" effort="3.0" velocity="0.013"/>\n  '
                                     '</joint>\n\n  <!-- Tangential slider'),
     "joint tangential limit", ("lower = 0.02 m is above upper = 0.006 m",)),
    ("missing upper", sub(RADIAL_LIMIT, RADIAL_LIMIT.replace('upper="0.006" ', "")),
     "joint radial limit @upper", ("missing", "upper bound [m]")),
    ("passive bounds", sub(PASSIVE_LIMIT, '<limit lower="-0.01" upper="0.01" effort="0.0" velocity="1.0"/>'),
     "joint passive limit @lower", ("dimensions.passive_travel", "remove lower and upper")),
    ("a shape", sub('<link name="rotule">',
                    '<link name="rotule"><visual><geometry><sphere radius="0.0015"/></geometry></visual>'),
     "link rotule visual", ("derived from the geometry file's [dimensions]", "remove the URDF's <visual>")),
    ("a collision shape", sub('<link name="rotule">', '<link name="rotule">\n    <collision><geometry>'
                                                     '<sphere radius="0.0015"/></geometry></collision>'),
     "link rotule collision", ("[dimensions]",)),
    ("missing limit", sub(PASSIVE_LIMIT, ""), "joint passive limit", ("missing <limit>",)),
    ("missing effort", sub(PASSIVE_LIMIT, PASSIVE_LIMIT.replace('effort="0.0" ', "")),
     "joint passive limit @effort", ("missing attribute 'effort'",)),
    # unknown names, with the nearest valid one
    ("typo element", sub(RADIAL_AXIS, '<axes xyz="1 0 0"/>'), "joint radial axes",
     ("unknown element <axes> in <joint>", "did you mean 'axis'")),
    ("typo attribute", sub('upper="0.006"', 'uper="0.006"'), "joint radial limit @uper",
     ("unknown attribute 'uper' of <limit>", "did you mean 'upper'")),
    ("typo top element", sub('<link name="rotule">', '<linc/>\n  <link name="rotule">'), "linc",
     ("unknown element <linc> in <robot>", "did you mean 'link'")),
    ("typo joint type", sub('type="prismatic"', 'type="prismatc"'), "joint radial @type",
     ("must be one of revolute", "did you mean 'prismatic'")),
    ("typo link name", sub('<parent link="radial_carriage"/>', '<parent link="radial_carriag"/>'),
     "joint tangential parent @link", ("no link named 'radial_carriag'", "did you mean 'radial_carriage'")),
    ("unknown robot attribute", sub('<robot name="smarpod_leg">', '<robot name="smarpod_leg" nmae="x">'),
     "robot @nmae", ("did you mean 'name'",)),
    ("root not robot", lambda t: "<?xml version='1.0'?><robots name='x'/>", "robots", ("must be <robot>",)),
    # types and counts
    ("word for a number", sub('upper="0.006"', 'upper="abc"'), "joint radial limit @upper",
     ("must be a finite number, got 'abc'",)),
    ("Python-only number syntax", sub('upper="0.006"', 'upper="1_0"'), "joint radial limit @upper",
     ("finite number",)),
    ("nan", sub('upper="0.006"', 'upper="nan"'), "joint radial limit @upper", ("finite number",)),
    ("overflowing number", sub('upper="0.006"', 'upper="1e999"'), "joint radial limit @upper",
     ("must be finite",)),
    ("two numbers for an axis", sub(RADIAL_AXIS, '<axis xyz="1 0"/>'), "joint radial axis @xyz",
     ("3 finite numbers",)),
    ("two numbers for a box", sub('<link name="leg_mount">', '<link name="leg_mount"><visual><geometry>'
                                                            '<box size="0.022 0.017"/></geometry></visual>'),
     "link leg_mount visual geometry box @size", ("3 finite numbers",)),
    ("word for a mass", sub('<mass value="0.012"/>', '<mass value="light"/>'),
     "link leg_mount inertial mass @value", ("finite number",)),
    ("missing joint type", sub('<joint name="rotule_mount" type="fixed">', '<joint name="rotule_mount">'),
     "joint rotule_mount @type", ("missing attribute 'type'",)),
    ("axis twice", sub(RADIAL_AXIS, RADIAL_AXIS + '<axis xyz="0 1 0"/>'), "joint radial axis[1]",
     ("given twice", "urdfdom reads only the first")),
    ("empty geometry",
     sub('<link name="rotule">', '<link name="rotule"><visual><geometry></geometry></visual>'),
     "link rotule visual geometry", ("exactly one shape",)),
    # nesting
    ("deep extension", _deep_gazebo(12), "gazebo x x x x x x x x x", ("nested 11 deep", "at most 10")),
    ("extension nested 3000 deep", _deep_gazebo(3000), "gazebo x x x x x x x x x", ("nested 11 deep",)),
    ("elements nested in a shape",
     sub('<link name="rotule">',
         '<link name="rotule"><visual><geometry><sphere radius="1"><sphere/></sphere></geometry></visual>'),
     "link rotule visual geometry sphere sphere", ("unknown element <sphere> in <sphere>", "none")),
    # syntax and encoding
    ("not well-formed", lambda t: "<robot name='x'><link></robot>", "line 1, column 24",
     ("does not parse", "not well-formed XML (mismatched tag)")),
    ("truncated", lambda t: t[: len(t) // 2], None, ("not well-formed XML",)),
    ("not UTF-8", bad_byte("SmarAct", 4), f"byte {_offset(URDF, 'SmarAct', 4)}",
     (f"byte offset {_offset(URDF, 'SmarAct', 4)}", "invalid byte 0xff", "UTF-8")),
    ("UTF-16 file", lambda t: t.encode("utf-16"), "byte 0", ("byte offset 0", "not UTF-8")),
]


@pytest.mark.parametrize(("edit", "key", "needles"), [c[1:] for c in URDF_CASES],
                         ids=[c[0] for c in URDF_CASES])
def test_malformed_urdf_is_rejected(tmp_path, capfd, edit, key, needles):
    p = _write(tmp_path, "leg.urdf", edit(URDF))
    capfd.readouterr()
    with pytest.raises(GeometryFileError) as exc:
        load_leg(p)
    e = exc.value
    assert e.path == str(p)
    if key is None:
        assert e.key.startswith("line ")
    else:
        assert e.key == key
    msg = str(e)
    assert msg.startswith(f"{p} [{e.key}]: ")
    for needle in needles:
        assert needle in msg, msg
    # caught before Pinocchio, or Pinocchio parsed it: urdfdom printed nothing
    assert capfd.readouterr().err == ""


def test_urdf_errors_reach_the_robot(tmp_path):
    p = _write(tmp_path, "leg.urdf", URDF.replace(RADIAL_AXIS, '<axis xyz="0 0 0"/>'))
    with pytest.raises(GeometryFileError, match=r"\[joint radial axis\]: xyz = '0 0 0' is a zero vector"):
        SmarPod.from_files(nominal_geometry_path(), urdf=p)


def test_valid_urdf_still_loads(tmp_path):
    model, _, _ = load_leg(leg_urdf_path())
    assert list(model.names)[1:] == ["radial", "tangential", "passive"]
    # extensions the package does not read are allowed; a scaled axis is a direction
    text = URDF.replace("\n</robot>", GAZEBO).replace(RADIAL_AXIS, '<axis xyz="2 0 0"/>')
    model2, _, _ = load_leg(_write(tmp_path, "ok.urdf", text))
    np.testing.assert_array_equal(model2.lowerPositionLimit, model.lowerPositionLimit)


def test_nominal_robot_builds():
    robot = SmarPod.nominal()
    assert robot.model.nq == 16
    assert np.abs(robot.closure_residual(robot.configuration(Pose()))).max() < 1e-12


# -- measurement JSON ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def measurement_doc() -> dict[str, Any]:
    """A valid measurement file (as parsed JSON) with the three blocks, as test_calibration_files makes it."""
    robot = SmarPod(syn.perturbed_geometry(Geometry.nominal(), 3))
    P = syn.random_poses(robot, 3, 1)
    T = np.random.default_rng(2).uniform(-5e-3, 5e-3, (3, 3))
    mset = MeasurementSet(
        poses=syn.simulate_poses(robot, P, seed=5),
        joint_displacements=syn.simulate_joint_displacements(robot, *syn.interferometer_rows(P[:1]), seed=6),
        distances=syn.simulate_distances(robot, P, T, np.tile([0.0, 0.0, -0.02], (3, 1)), seed=3),
    )
    return json.loads(to_json(mset))


def put(path: tuple[Any, ...], value: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """Set ``doc[path] = value`` (the path must exist in the valid file)."""

    def edit(doc: dict[str, Any]) -> dict[str, Any]:
        d = copy.deepcopy(doc)
        obj = d
        for k in path[:-1]:
            obj = obj[k]
        obj[path[-1]] = value
        return d

    return edit


def rename(path: tuple[Any, ...], new: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """Rename the field ``doc[path]`` (it must exist in the valid file)."""

    def edit(doc: dict[str, Any]) -> dict[str, Any]:
        d = copy.deepcopy(doc)
        obj = d
        for k in path[:-1]:
            obj = obj[k]
        obj[new] = obj.pop(path[-1])
        return d

    return edit


def text_edit(fn: Callable[[str], str | bytes]) -> Callable[[dict[str, Any]], str | bytes]:
    """An edit of the file's text (``json.dumps(doc, indent=1)``) rather than of the document."""
    return lambda doc: fn(json.dumps(doc, indent=1))


MEASUREMENT_CASES: list[tuple[str, Callable[[dict[str, Any]], Any], str, tuple[str, ...]]] = [
    # unknown names, with the nearest valid one
    ("typo block", rename(("poses",), "pose"), "pose", ("unknown field 'pose'", "did you mean 'poses'")),
    ("typo row field", rename(("poses", "rows", 0, "q_active_mm"), "q_active_m"), "poses.rows[0].q_active_m",
     ("did you mean 'q_active_mm'",)),
    ("typo sigma unit", rename(("poses", "sigma_translation_um"), "sigma_translation_nm"),
     "poses.sigma_translation_nm", ("did you mean 'sigma_translation_um'",)),
    ("typo endpoint field", rename(("distances", "rows", 0, "a", "platform_point_mm"), "platform_pont_mm"),
     "distances.rows[0].a.platform_pont_mm", ("did you mean 'platform_point_mm'",)),
    ("typo joint", put(("joint_displacements", "rows", 0, "joint"), "A.radail"),
     "joint_displacements.rows[0].joint", ("did you mean 'A.radial'",)),
    ("typo convention", put(("convention",), "thesys"), "convention", ("did you mean 'thesis'",)),
    # types
    ("boolean schema", put(("schema",), True), "schema", ("must be 1 (an integer)",)),
    ("float schema", put(("schema",), 1.0), "schema", ("an integer",)),
    ("boolean in a list", put(("poses", "rows", 1, "q_active_mm", 0), True), "poses.rows[1].q_active_mm[0]",
     ("finite number, got true",)),
    ("string in a list", put(("poses", "rows", 1, "pose_mm_deg", 3), "0.1"), "poses.rows[1].pose_mm_deg[3]",
     ('finite number, got "0.1"',)),
    ("string number", put(("joint_displacements", "rows", 0, "displacement_mm"), "1.0"),
     "joint_displacements.rows[0].displacement_mm", ("finite number",)),
    ("boolean sigma", put(("distances", "sigma_um"), False), "distances.sigma_um",
     ("finite number, got false",)),
    ("convention not a string", put(("convention",), ["thesis"]), "convention", ("must be one of",)),
    ("field given twice", text_edit(lambda t: t.replace('"schema": 1,', '"schema": 1,\n "schema": 1,')),
     "schema", ("given twice",)),
    # nesting
    ("nested arrays", put(("poses", "rows", 0, "q_active_mm", 0), [[0.0]]), "poses.rows[0].q_active_mm[0][0]",
     ("nested deeper than the format's 6 levels",)),
    ("arrays nested 3000 deep", put(("poses", "rows", 0, "q_active_mm", 0), "DEEP"), "",
     ("nested too deep to parse",)),
    # encoding
    ("not UTF-8", text_edit(bad_byte("thesis", 2)), "byte", ("invalid byte 0xff at byte offset", "UTF-8")),
    ("UTF-16 file", text_edit(lambda t: t.encode("utf-16")), "byte 0", ("byte offset 0 (line 1)",)),
]


@pytest.mark.parametrize(("edit", "field", "needles"), [c[1:] for c in MEASUREMENT_CASES],
                         ids=[c[0] for c in MEASUREMENT_CASES])
def test_malformed_measurements_are_rejected(tmp_path, measurement_doc, edit, field, needles):
    doc = edit(measurement_doc)
    if isinstance(doc, dict):
        text = json.dumps(doc, indent=1).replace('"DEEP"', "[" * 3000 + "]" * 3000)
    else:
        text = doc
    p = _write(tmp_path, "m.json", text)
    with pytest.raises(MeasurementFileError) as exc:
        load_measurements(p)
    e = exc.value
    assert e.path == str(p)
    if field == "byte":  # offset of the bad byte in the written file
        at = p.read_bytes().index(b"\xff")
        assert e.field == f"byte {at}"
        assert f"byte offset {at}" in str(e)
    else:
        assert e.field == field
    msg = str(e)
    assert msg.startswith(f"{p}: {e.field}: " if e.field else f"{p}: ")
    for needle in needles:
        assert needle in msg, msg


def test_valid_measurements_still_load(tmp_path, measurement_doc):
    m = load_measurements(_write(tmp_path, "m.json", json.dumps(measurement_doc)))
    assert len(m) == 3 + len(measurement_doc["joint_displacements"]["rows"]) + 3


def test_every_file_type_has_many_malformed_cases():
    """The three lists above (so that deleting cases is noticed)."""
    assert len(GEOMETRY_CASES) >= 30
    assert len(URDF_CASES) >= 30
    assert len(MEASUREMENT_CASES) >= 15
