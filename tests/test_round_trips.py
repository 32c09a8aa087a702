"""What is written loads back: every writer, fed generated names and values (hypothesis).

For each writer (the geometry TOML a calibration saves, the scene TOML, the measurement JSON,
the preview's HTML title, the JSON the command line prints), names are arbitrary text
(quotes, backslashes, newlines, NUL, other control characters, non-ASCII, long) and values
floats of every size the reader accepts (subnormals, extremes of the accepted ranges). The
file is written, read back by the package's own reader, and compared: equal, bit for bit
where the format writes exact numbers (TOML: SI ``repr`` in geometry files, exact decimals in
scene files) -- or the writer refuses before writing, with a typed error.
"""

from __future__ import annotations

import dataclasses
import html.parser
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from smarpod_pin import Geometry, InvalidInputError, SmarPodError
from smarpod_pin.dimensions import STATUSES
from smarpod_pin.geometry import LegDeviation
from smarpod_pin.scene import MAX_LENGTH, Box, Cone, Cylinder, Mesh, Scene, SceneBody, Sphere
from smarpod_pin.sensors import ActuatorSensor, SensorModel

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
#: Any text Python holds but lone surrogates (no UTF-8 file holds one: refusal tested apart).
TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=40) | st.sampled_from(
    ["", "a\nb", 'q"uote', "back\\slash", "nul\x00", "\x7f\x1b[31m", "é 軸 😀", "x" * 5000, "'''", '"""',
     "[deviations]", "name = 1"])
NAMES = TEXT.filter(bool)


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats in [lo, hi]: subnormals, the ends, tiny and large magnitudes among them."""
    tiny = 2.2250738585072014e-308
    extras = [v for v in (lo, hi, 0.0, -0.0, 5e-324, -5e-324, tiny, 1e-300) if lo <= v <= hi]
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False,
                     allow_subnormal=lo < tiny and hi > -tiny) | st.sampled_from(extras)


# -- geometry (calibration saves it) ----------------------------------------------------------
def _deviation(draw) -> LegDeviation:
    f = _floats(-1e-3, 1e-3)
    a = _floats(-0.1, 0.1)
    return LegDeviation(
        zero_offset=tuple(draw(f) for _ in range(3)),
        axis_tilt=tuple((draw(a), draw(a)) for _ in range(3)),
        scale=(draw(_floats(-0.5, 0.5)), draw(_floats(-0.5, 0.5))),
        platform_point=tuple(draw(f) for _ in range(3)),
    )


@st.composite
def geometries(draw) -> Geometry:
    nominal = Geometry.nominal()
    legs = tuple(draw(st.lists(NAMES, min_size=3, max_size=3, unique=True)))
    quantities = dict(nominal.quantities)
    for k in draw(st.lists(st.sampled_from(sorted(quantities)), max_size=4)):
        q = quantities[k]
        status = draw(st.sampled_from(STATUSES)) if q.status else ""  # a dimension's, any
        quantities[k] = dataclasses.replace(q, source=draw(TEXT), status=status)  # any source text
    sensors = []
    for _ in range(6):
        if draw(st.booleans()):
            sensors.append(ActuatorSensor())
            continue
        sensors.append(ActuatorSensor((draw(_floats(-1e-6, 1e-6)),), draw(_floats(1e-3, 1e-2)),
                                      (draw(_floats(1e-4, 1e-2)),), (draw(_floats(-1e-7, 1e-7)),),
                                      (draw(_floats(-1e-7, 1e-7)),)))
    return Geometry(path="<generated>", name=draw(TEXT), leg_names=legs, quantities=quantities,
                    deviations=tuple(_deviation(draw) for _ in range(3)), sensors=SensorModel(tuple(sensors)))


def _same_geometry(a: Geometry, b: Geometry) -> None:
    assert (b.name, b.leg_names, b.deviations, b.sensors) == (a.name, a.leg_names, a.deviations, a.sensors)
    assert list(b.quantities) == list(a.quantities)
    for k, qa in a.quantities.items():
        qb = b.quantities[k]
        assert (qb.value, qb.source, qb.status) == (qa.value, qa.source, qa.status), k  # SI: bit for bit


@SETTINGS
@given(g=geometries())
def test_geometry_toml_reads_back_equal(g, tmp_path):
    text = g.to_toml()
    _same_geometry(g, Geometry.from_dict(tomllib.loads(text)))
    path = tmp_path / "g.toml"
    path.write_text(text, encoding="utf-8")
    _same_geometry(g, Geometry.from_file(path))


def test_geometry_names_with_surrogates_are_refused_before_writing(tmp_path):
    from smarpod_pin.atomic import write_text

    g = Geometry.nominal().with_deviations(Geometry.nominal().deviations, name="bad \udcff name")
    with pytest.raises(InvalidInputError, match="lone surrogate U\\+DCFF"):
        write_text(tmp_path / "g.toml", g.to_toml())  # the text is refused before the file is opened
    assert not os.listdir(tmp_path)


def test_calibrate_names_with_newlines_and_nul_load_back(tmp_path):
    """``calibrate --name $'a\\nb'`` (or a NUL) writes a file that loads, with that name."""
    from smarpod_pin import SmarPod
    from smarpod_pin.calibration import save_measurements
    from smarpod_pin.calibration import synthetic as syn

    robot = SmarPod(syn.perturbed_geometry(Geometry.nominal(), 1))
    from smarpod_pin.calibration import MeasurementSet

    mset = MeasurementSet(poses=syn.simulate_poses(robot, syn.random_poses(robot, 40, 2), seed=3))
    meas = save_measurements(tmp_path / "m.json", mset)
    for k, name in enumerate(["a\nb", "nul\x00here", 'q"\\ \t é']):
        out = tmp_path / f"cal{k}.toml"
        run = subprocess.run([sys.executable, "-m", "smarpod_pin", "calibrate", str(meas), "--output-toml",
                              str(out), "--name", name, "--no-progress", "--max-iter", "5"],
                             capture_output=True, text=True, timeout=300) if "\x00" not in name else None
        if run is None:  # a NUL cannot pass through argv: the library call the command makes
            from smarpod_pin.calibration.identification import identify

            identify(mset, Geometry.nominal(), name=name, progress=False, max_iter=5).save(out)
        else:
            assert run.returncode == 0, run.stderr
        assert Geometry.from_file(out).name == name


# -- scenes -------------------------------------------------------------------------------------
SIZES = _floats(5e-324, MAX_LENGTH).filter(lambda x: x > 0)
COORDS = _floats(-MAX_LENGTH, MAX_LENGTH)
ANGLES = _floats(-10.0, 10.0)
BODY_NAMES = st.from_regex(r"[A-Za-z][A-Za-z0-9_-]{0,63}", fullmatch=True).filter(
    lambda n: n.lower() not in ("universe", "base") and not n.lower().startswith(("base_", "platform"))
    and not n.startswith(("A_", "B_", "C_")))
#: Mesh file names: anything a file system takes (no "/" nor NUL).
FILE_NAMES = st.text(st.characters(exclude_categories=("Cs",), exclude_characters="/\x00"), min_size=1,
                     max_size=30).filter(lambda n: n not in (".", ".."))

TETRAHEDRON = "solid t\n" + "".join(
    f"facet normal 0 0 0\nouter loop\n{''.join(f'vertex {v}' + chr(10) for v in f)}endloop\nendfacet\n"
    for f in (("0 0 0", "1 0 0", "0 1 0"), ("0 0 0", "0 1 0", "0 0 1"), ("0 0 0", "0 0 1", "1 0 0"),
              ("1 0 0", "0 1 0", "0 0 1"))) + "endsolid t\n"


@st.composite
def scenes(draw, folder: Path) -> Scene:
    bodies = []
    for name in draw(st.lists(BODY_NAMES, max_size=4, unique_by=str.lower)):
        kind = draw(st.sampled_from(["box", "cylinder", "sphere", "cone", "mesh"]))
        if kind == "box":
            shape = Box(tuple(draw(SIZES) for _ in range(3)))
        elif kind == "sphere":
            shape = Sphere(draw(SIZES))
        elif kind == "mesh":
            sub = folder / draw(st.sampled_from(["", "in side", "q\"'\\"]))
            sub.mkdir(exist_ok=True)
            f = sub / (draw(FILE_NAMES) + ".stl")
            try:
                f.write_text(TETRAHEDRON)
            except OSError:  # a name this file system refuses (too long in bytes)
                assume(False)
            shape = Mesh(f, draw(st.sampled_from([1e-3, 1.0, (1e-3, 2e-3, 5e-4)])))
        else:
            shape = (Cylinder if kind == "cylinder" else Cone)(draw(SIZES), draw(SIZES))
        xyz = tuple(draw(COORDS) for _ in range(3))
        rpy = tuple(draw(ANGLES) for _ in range(3))
        bodies.append(SceneBody(name, shape, xyz, rpy, draw(st.sampled_from(["platform", "base"]))))
    return Scene(tuple(bodies))


@SETTINGS
@given(data=st.data())
def test_scene_toml_reads_back_equal(data, tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    scene = data.draw(scenes(folder))
    for target in (folder / "scene.toml", folder / "elsewhere" / "scene.toml"):
        target.parent.mkdir(exist_ok=True)
        scene.to_toml(target)
        assert Scene.from_file(target) == scene  # every float bit for bit


# -- measurements ---------------------------------------------------------------------------------
@st.composite
def measurement_sets(draw):
    from smarpod_pin.calibration import MeasurementSet
    from smarpod_pin.calibration.measurements import DistanceMeasurements, JointDisplacementMeasurements

    n = draw(st.integers(1, 3))
    # The containers take any finite value: every size, up to the float range (in SI).
    big = 1.7976931348623157e308
    q = _floats(-6e-3, 6e-3) | _floats(-big, big)
    t, a = _floats(-1e-2, 1e-2) | _floats(-big, big), _floats(-0.3, 0.3) | _floats(-big, big)
    sig = (_floats(1e-12, 1e-3) | _floats(5e-324, big)).filter(lambda x: x > 0)

    def poses() -> np.ndarray:
        return np.array([[draw(t) for _ in range(3)] + [draw(a) for _ in range(3)] for _ in range(n)])

    disp = JointDisplacementMeasurements(
        poses(), poses(), np.array([draw(st.integers(0, 2)) for _ in range(n)]),
        np.array([draw(st.integers(0, 2)) for _ in range(n)]), np.array([draw(t) for _ in range(n)]),
        np.array([draw(sig) for _ in range(n)]), run=tuple(draw(NAMES) for _ in range(n)),
        estimate_cosine_error=draw(st.booleans()))
    labels = draw(st.lists(NAMES, min_size=n, max_size=n, unique=True))
    pts = np.array([[draw(t) for _ in range(3)] for _ in range(n)])
    dist = DistanceMeasurements(
        pts, np.array([[draw(q) for _ in range(6)] for _ in range(n)]).reshape(n, 3, 2),
        np.array([[draw(t) for _ in range(3)] for _ in range(n)]), np.zeros((n, 3, 2)),
        np.zeros(n, dtype=bool),
        np.array([abs(draw(t)) for _ in range(n)]), np.array([draw(sig) for _ in range(n)]),
        np.array([draw(sig) for _ in range(n)]), tuple(labels), None, draw(st.booleans()))
    return MeasurementSet(joint_displacements=disp, distances=dist)




@SETTINGS
@given(mset=measurement_sets())
def test_measurement_json_reads_back_equal(mset, tmp_path_factory):
    from smarpod_pin.calibration import load_measurements, save_measurements

    tmp_path = tmp_path_factory.mktemp("m")
    try:
        path = save_measurements(tmp_path / "m.json", mset)
    except InvalidInputError as exc:  # refused before writing: only what the file format refuses
        assert (mset.distances.distance == 0).any() and "distance_mm: must be positive" in str(exc)
        assert not (tmp_path / "m.json").exists()
        return
    back = load_measurements(path)
    for a, b in zip(mset.blocks(), back.blocks(), strict=True):
        for f in a.__dataclass_fields__:
            x, y = getattr(a, f), getattr(b, f)
            if isinstance(x, np.ndarray):  # mm, deg, um... written exactly (decimal_units): bit for bit
                np.testing.assert_array_equal(y, x, strict=True)
            else:
                assert y == x, f  # labels, runs, flags: exact


# -- HTML previews ------------------------------------------------------------------------------------
class _Title(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.inside, self.text = False, ""

    def handle_starttag(self, tag, attrs):
        self.inside |= tag == "title"

    def handle_endtag(self, tag):
        self.inside &= tag != "title"

    def handle_data(self, data):
        if self.inside:
            self.text += data


@settings(max_examples=300, deadline=None)
@given(title=st.text() | st.sampled_from(["</title><script>x</script>", "&amp;", "a\r\nb", "\x00"]))
def test_preview_titles_read_back_or_are_refused(title):
    from smarpod_pin.preview.scene import html_title

    try:
        escaped = html_title(title)
    except InvalidInputError:
        assert any((ord(c) < 32 and c not in "\t\n") or 0x7F <= ord(c) <= 0x9F or 0xD800 <= ord(c) <= 0xDFFF
                   or 0xFDD0 <= ord(c) <= 0xFDEF or c in "\ufffe\uffff" for c in title)
        return
    p = _Title()
    p.feed(f"<html><head><title>{escaped}</title></head><body></body></html>")
    p.close()
    assert p.text == title


def test_a_saved_preview_carries_its_title(robot, tmp_path):
    title = 'Tilt <5°> & "quotes"\nsecond line'
    pv = robot.preview()
    pv.title = title
    p = _Title()
    p.feed(pv.save_html(tmp_path / "p.html").read_text(encoding="utf-8"))
    assert p.text == title
    pv.title = 42
    with pytest.raises(SmarPodError):
        pv.save_html(tmp_path / "q.html")


# -- JSON printed by the command line -------------------------------------------------------------------
def _strict_json(text: str):
    def no_constant(c):
        raise AssertionError(f"{c} is not JSON")

    return json.loads(text, parse_constant=no_constant)


@settings(max_examples=25, deadline=None)
@given(x=_floats(-3.0, 3.0), z=_floats(-3.0, 3.0), rz=_floats(-30.0, 30.0),
       command=st.sampled_from(["igm", "reachable", "clearance", "path", "dgm", "tilt-range", "workspace"]))
def test_command_line_json_is_json(x, z, rz, command, tmp_path_factory):
    """Whatever the answer (yes, no), ``--json`` prints strict JSON (no NaN or Infinity)."""
    import contextlib
    import io

    from smarpod_pin.cli import main

    root = Path(__file__).resolve().parents[1]
    args = {
        "igm": ["igm", "--x-mm", repr(x), "--z-mm", repr(z), "--rz-deg", repr(rz)],
        "reachable": ["reachable", "--x-mm", repr(x), "--z-mm", repr(z), "--rz-deg", repr(rz)],
        "clearance": ["--scene", str(root / "examples" / "sem_scene.toml"), "clearance", "--x-mm", repr(x),
                      "--z-mm", repr(z), "--all"],
        "path": ["path", "--to-x-mm", repr(x), "--to-z-mm", repr(z), "--to-rz-deg", repr(rz)],
        "dgm": ["dgm", "--q-mm", repr(x), repr(z), "0", "0", "0", "0", "--all", "--allow-out-of-travel"],
        "tilt-range": ["tilt-range", "--axis", repr(x), repr(z), "1", "--no-collisions"],
        "workspace": ["workspace", "--rx-deg", repr(x), "--rz-deg", repr(rz)],
    }[command]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([*args, "--json"])
    if status in (0, 1):
        _strict_json(out.getvalue())
    else:
        assert status == 2 and err.getvalue().count("\n") == 1, err.getvalue()
