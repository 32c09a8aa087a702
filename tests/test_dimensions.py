"""Named dimensions: one value each in the geometry file, the shapes and limits derived from them.

- every length and angle of the file has a plausible range, checked on reading (each key, each
  element of a list: below, above, not finite), with a typed error naming key, value, range, unit;
- schema-1 files are read as schema 2; ``with_dimensions`` and the writer keep value, status, source;
- no drawn part leaves its guide over the workspace (measured on the placed shapes), the rail just
  covers its block at both ends of the passive travel, and the socket's rim meets the neck at
  exactly the tilt limit;
- every refusal that rests on a dimension says which, and whether it is assumed or measured.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomllib

from smarpod_pin import Geometry, GeometryFileError, GeometryRangeError, Pose, SmarPod
from smarpod_pin import dimensions as dims
from smarpod_pin.exceptions import NonFiniteInputError, ShapeError, UnknownOptionError
from smarpod_pin.geometry import plausible_ranges
from smarpod_pin.guides import RIM_POINTS, guide_margins
from smarpod_pin.resources import nominal_geometry_path
from smarpod_pin.units import FACTORS, MM

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOMINAL = tomllib.loads(nominal_geometry_path().read_text(encoding="utf-8"))
SECTION_KEYS = [k for k in plausible_ranges() if "*" not in k]


def _entry(data: dict, key: str) -> dict:
    section, name = key.split(".")
    return data[section][name]


def _outside(lo: float, hi: float) -> tuple[float, float]:
    """A value below ``lo`` and one above ``hi`` (in the file's unit)."""
    return lo - max(1.0, abs(lo)), hi + max(1.0, abs(hi))


def _cases() -> list[tuple[str, int | None, str]]:
    out = []
    for key in SECTION_KEYS:
        value = _entry(NOMINAL, key)["value"]
        for i in range(len(value)) if isinstance(value, list) else [None]:
            for side in ("below", "above"):
                out.append((key, i, side))
    return out


def _same(a: Geometry, b: Geometry) -> bool:
    """The same values (SI), sources and statuses (the writer writes SI units)."""
    return {k: (q.value, q.source, q.status) for k, q in a.quantities.items()} == {
        k: (q.value, q.source, q.status) for k, q in b.quantities.items()}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize(("key", "index", "side"), _cases(), ids=[f"{k}[{i}]-{s}" for k, i, s in _cases()])
def test_every_value_is_checked_against_its_plausible_range(key, index, side):
    (lo_si, hi_si), _ = plausible_ranges()[key]
    data = copy.deepcopy(NOMINAL)
    entry = _entry(data, key)
    f = FACTORS[entry["unit"]]
    below, above = _outside(lo_si / f, hi_si / f)
    bad = below if side == "below" else above
    if index is None:
        entry["value"] = bad
    else:
        entry["value"][index] = bad
    with pytest.raises(GeometryRangeError) as exc:
        Geometry.from_dict(data, path="<test>")
    e = exc.value
    assert isinstance(e, GeometryFileError) and e.path == "<test>"
    assert e.key == (key if index is None else f"{key}[{index}]")
    assert e.value == bad and e.unit == entry["unit"]
    assert e.low == pytest.approx(lo_si / f, rel=1e-15) and e.high == pytest.approx(hi_si / f, rel=1e-15)
    msg = str(e)
    assert f"[{e.key}]" in msg and repr(bad) in msg and "plausible range" in msg and entry["unit"] in msg


@pytest.mark.parametrize("key", SECTION_KEYS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_value_must_be_finite(key, bad):
    data = copy.deepcopy(NOMINAL)
    entry = _entry(data, key)
    if isinstance(entry["value"], list):
        entry["value"][0] = bad
    else:
        entry["value"] = bad
    with pytest.raises(GeometryFileError, match="must be finite") as exc:
        Geometry.from_dict(data)
    assert exc.value.key == key and not isinstance(exc.value, GeometryRangeError)


@pytest.mark.parametrize(("table", "key", "value", "unit", "where"), [
    ("deviations", "zero_offset", [0.0, 20.0, 0.0], "mm", "deviations.A.zero_offset[1]"),
    ("deviations", "axis_tilt_passive", [1.0, 0.0], "rad", "deviations.A.axis_tilt_passive[0]"),
    ("deviations", "platform_point", [0.0, 0.0, -1e300], "m", "deviations.A.platform_point[2]"),
    ("sensors", "radial_poly", [2.0], "mm", "sensors.A.radial_poly[0]"),
    ("sensors", "radial_poly_length", 5.0, "m", "sensors.A.radial_poly_length"),
])
def test_calibration_sections_have_plausible_ranges_too(table, key, value, unit, where):
    data = copy.deepcopy(NOMINAL)
    data[table] = {"A": {key: {"value": value, "unit": unit, "source": "test"}}}
    if key == "radial_poly":
        data[table]["A"]["radial_poly_length"] = {"value": 6.0, "unit": "mm", "source": "test"}
    if key == "radial_poly_length":
        data[table]["A"]["radial_poly"] = {"value": [1e-6], "unit": "m", "source": "test"}
    with pytest.raises(GeometryRangeError) as exc:
        Geometry.from_dict(data)
    assert exc.value.key == where and exc.value.unit == unit


def test_a_huge_circumradius_is_refused_before_any_solver_sees_it(tmp_path):
    """``rotule_circumradius = 1e300 mm`` used to load, and the DGM then divided by zero."""
    text = nominal_geometry_path().read_text(encoding="utf-8").replace("value = 15.96", "value = 1e300")
    with pytest.raises(GeometryRangeError) as exc:
        SmarPod.from_files(_write(tmp_path, "g.toml", text))
    e = exc.value
    assert (e.key, e.value, e.low, e.high) == ("assembly.rotule_circumradius", 1e300, 1.0, 100.0)
    assert e.unit == "mm"
    assert str(e).endswith("value 1e+300 mm is outside its plausible range [1, 100] mm")


def test_the_nominal_dimensions_and_their_documented_ranges():
    g = Geometry.nominal()
    assert list(g.dimensions) == list(dims.KEYS)
    for s in dims.SPECS:
        v = np.atleast_1d(g.dimensions[s.key])
        assert (s.plausible[0] <= v).all() and (v <= s.plausible[1]).all(), s.key
        for study in s.study:  # the study's values are plausible and of the key's shape
            w = np.atleast_1d(study)
            assert w.shape == v.shape and (s.plausible[0] <= w).all() and (w <= s.plausible[1]).all(), s.key
        assert g.status(s.key) == ("datasheet" if s.key == "stage_size" else "assumed")
    assert dims.problems(g.dimensions) == []


def test_schema_1_files_are_read_as_schema_2(tmp_path):
    """A schema-1 file ([limits], [body]) gives the dimensions it had, the others the nominal ones."""
    v1 = copy.deepcopy(NOMINAL)
    v1["schema"] = 1
    d = v1.pop("dimensions")
    v1["limits"] = {"rotule_tilt_max": {"value": 25.0, "unit": "deg", "source": "old file"}}
    v1["body"] = {k: {"value": d[k]["value"], "unit": d[k]["unit"], "source": "old file"}
                  for k in ("platform_radius", "platform_thickness")}
    v1["body"]["platform_clearance"] = {"value": 4.5, "unit": "mm", "source": "old file"}
    v1["body"]["base_size"] = {"value": [115.0, 101.4, 2.0], "unit": "mm", "source": "old file"}
    g = Geometry.from_dict(v1)
    nominal = Geometry.nominal()
    assert g.rotule_tilt_max == pytest.approx(math.radians(25.0), rel=1e-15)
    assert g.dimensions["platform_clearance"] == 4.5 * MM and g.dimensions["base_thickness"] == 2.0 * MM
    for key in dims.KEYS:
        q = g.quantities[f"dimensions.{key}"]
        assert q.status == "assumed"
        if key not in ("rotule_tilt_max", "platform_radius", "platform_thickness", "platform_clearance",
                       "base_thickness"):
            assert q.value == nominal.dimensions[key] and "schema-1 file" in q.source
    # written back, it is schema 2 and reads back the same
    back = Geometry.from_file(_write(tmp_path, "v2.toml", g.to_toml()))
    assert "schema = 2" in g.to_toml() and _same(back, g)
    # the old sections are checked as before
    bad = copy.deepcopy(v1)
    bad["body"]["platfrom_radius"] = bad["body"].pop("platform_radius")
    with pytest.raises(GeometryFileError, match=r"did you mean 'platform_radius'\?") as exc:
        Geometry.from_dict(bad)
    assert exc.value.key == "body.platfrom_radius"
    bad = copy.deepcopy(v1)
    bad["body"]["base_size"]["value"] = [110.0, 101.4, 2.0]
    with pytest.raises(GeometryFileError, match=r"differs from datasheet\.footprint"):
        Geometry.from_dict(bad)


def test_with_dimensions_and_the_writer_keep_value_status_and_source(tmp_path):
    g = Geometry.nominal().with_dimensions(
        {"platform_clearance": 4.62e-3, "passive_travel": (-8e-3, 9e-3)}, status="measured",
        source='caliper "B", 2025-03-14')
    assert g.status("platform_clearance") == g.status("passive_travel") == "measured"
    assert g.dimensions["passive_travel"] == (-8e-3, 9e-3)
    back = Geometry.from_file(_write(tmp_path, "m.toml", g.to_toml()))
    assert _same(back, g)  # values (SI, exact), statuses and sources
    robot = SmarPod(back)
    np.testing.assert_array_equal(robot.limits.lower[:, 2], -8e-3)
    np.testing.assert_array_equal(robot.limits.upper[:, 2], 9e-3)
    with pytest.raises(UnknownOptionError):
        g.with_dimensions({"platform_clearence": 1e-3})
    with pytest.raises(UnknownOptionError):
        g.with_dimensions({"platform_clearance": 1e-3}, status="guessed")
    with pytest.raises(ShapeError):
        g.with_dimensions({"passive_travel": 1e-3})
    with pytest.raises(NonFiniteInputError):
        g.with_dimensions({"platform_clearance": math.nan})
    with pytest.raises(GeometryRangeError, match=r"\[dimensions.platform_clearance\]"):
        g.with_dimensions({"platform_clearance": 1.0})
    with pytest.raises(GeometryFileError, match="does not hold home") as exc:
        g.with_dimensions({"passive_travel": (1e-3, 2e-3)})
    assert exc.value.key == "dimensions.passive_travel"


# -- guides over the workspace ------------------------------------------------------------------
BOX = np.array([6.5 * MM, 6.5 * MM, 3.6 * MM, *np.radians([14.0, 14.0, 23.0])])


@pytest.fixture(scope="module")
def within(robot):
    """Configurations (N, nq) of 4000 random poses within every travel and the tilt limit."""
    P = np.random.default_rng(23).uniform(-1, 1, (60000, 6)) * BOX
    res = robot.reachable_batch(P, collisions="none")
    ok = res.within_limits
    R, p = robot.rigid_motions(P[ok])
    return robot.pose_evaluator.configurations(res.q[ok], R, p)[:4000]


def test_no_drawn_part_leaves_its_guide_over_the_workspace(robot, within):
    """Measured on the placed shapes at every pose within the limits: each slider keeps its centre
    over its stator, each rail lies on its block, each ball stays in its socket. A joint may be
    LIMIT_TOL (1e-12 m) beyond its travel and still within, so a margin may be that much below 0."""
    assert len(within) == 4000
    margins = guide_margins(robot.assembly, robot.geometry, within)
    assert len(margins) == 3 * len(dims.guides())
    for key, m in margins.items():
        assert m.min() >= -1e-12, (key, m.min())
    # the stages overhang their stators by design: at least L/2 - 6 mm of support remains
    L = robot.geometry.dimensions["stage_size"][0]
    for key in (k for k in margins if "carriage_0 on" in k):
        assert margins[key].min() >= L / 2 - 6 * MM - 1e-15


def test_the_rail_just_covers_its_block_at_both_ends_of_the_travel(robot):
    """The rail is as long as the block plus the travel: margin 0 at q_lo and q_hi (to the
    placements' rounding, 1e-16 m), negative by exactly the excess beyond (a longer travel needs a
    longer rail)."""
    lo, hi = robot.geometry.dimensions["passive_travel"]
    q0 = pin.neutral(robot.model)
    rows = []
    for s in (lo, hi, lo - 1e-6, hi + 1e-6, 0.5 * (lo + hi)):
        q = q0.copy()
        for leg in robot.assembly.legs:
            q[leg.idx_q[2]] = s
        rows.append(q)
    m = guide_margins(robot.assembly, robot.geometry, np.array(rows))
    for leg in "ABC":
        rail = m[f"{leg} slide_rail_0 on slide_block_0"]
        np.testing.assert_allclose(rail[:4], [0.0, 0.0, -1e-6, -1e-6], rtol=0, atol=1e-15)
        assert rail[4] == pytest.approx((hi - lo) / 2, abs=1e-15)
    d = robot.geometry.dimensions
    assert dims.rail_length(d) == pytest.approx(d["slide_block_size"][0] + hi - lo, abs=1e-18)


def test_the_socket_meets_the_neck_at_the_tilt_limit(robot):
    """The seated margin is r_b sin(phi0 - theta) - r_n (module docstring of smarpod_pin.dimensions),
    zero at theta = rotule_tilt_max; measured on the placed shapes to the rim's sampling error
    a (1 - cos(pi / RIM_POINTS)). The tilt is about x through E, beyond the travels (the geometry
    does not care)."""
    d = robot.geometry.dimensions
    s = dims.socket(d)
    rb, rn = d["rotule_radius"], d["rotule_neck_radius"]
    err = s.opening_radius * (1 - math.cos(math.pi / RIM_POINTS)) + 1e-15
    tmax = robot.limits.rotule_tilt_max
    thetas = [0.0, 0.5 * tmax, tmax, tmax + 0.01]
    Q = np.array([robot.configuration(Pose(rx=t)) for t in thetas])
    m = guide_margins(robot.assembly, robot.geometry, Q)
    for leg in "ABC":
        seat = m[f"{leg} rotule_0 on socket_0"]
        expected = [rb * math.sin(s.opening_angle - t) - rn for t in thetas]
        np.testing.assert_allclose(seat, expected, rtol=0, atol=err)
    assert abs(dims.tilt_from_socket(rb, rn, s.opening_radius) - tmax) < 1e-15
    assert s.opening_radius < rb  # the socket holds the ball


def test_the_tilt_limit_moves_the_sockets_and_nothing_else():
    g = Geometry.nominal()
    r, r2 = SmarPod(g), SmarPod(g.with_dimensions({"rotule_tilt_max": math.radians(20.0)}))
    assert r2.limits.rotule_tilt_max == math.radians(20.0)
    for a, b in zip(r.collision_model.geometryObjects, r2.collision_model.geometryObjects):
        assert a.name == b.name
        if a.name.endswith("socket_0"):  # a narrower opening: a lower rim, a taller socket
            assert b.geometry.halfLength > a.geometry.halfLength
        else:
            assert a.placement == b.placement and a.geometry == b.geometry, a.name


# -- what a verdict rests on --------------------------------------------------------------------
def test_refusals_name_the_dimensions_they_rest_on(robot):
    # an actuator's travel is the datasheet's: nothing to say
    r = robot.reachable(Pose.from_mm_deg(x=7.0))
    assert not r.ok and r.basis == () and r.assumed == () and "(assumed" not in str(r)
    # the passive travel and the tilt limit are assumed dimensions
    r = robot.reachable(Pose.from_mm_deg(z=-5.5), collisions="none")
    passive = [v for v in r.limit_violations if v.joint == "passive"]
    assert passive and all(v.basis == (("passive_travel", "assumed"),) for v in passive)
    assert str(passive[0]).endswith("(assumed: passive_travel)")
    r = robot.reachable(Pose(ry=math.radians(33), pivot=(0.0, 0.0, 0.2)), collisions="none")
    (tilt,) = [v for v in r.limit_violations if v.joint == "rotule_tilt"]
    assert tilt.basis == (("rotule_tilt_max", "assumed"),)
    assert str(tilt).endswith("(assumed: rotule_tilt_max)")
    # a collision: both shapes' dimensions, the datasheet's not named in the text
    r = robot.reachable(Pose.from_mm_deg(rx=-2.0, ry=12.5))
    (hit,) = r.collisions
    keys = dict(hit.basis)
    assert keys["stage_size"] == "datasheet" and keys["platform_clearance"] == "assumed"
    assert "stage_size" not in str(hit) and "platform_clearance" in str(hit)
    assert set(r.assumed) == {k for k, s in hit.basis if s == "assumed"}
    # the batch says the same
    P = np.array([[0, 0, 0, -2 * math.pi / 180, 12.5 * math.pi / 180, 0]])
    assert robot.reachable_batch(P).reasons(0).reasons == r.reasons


def test_a_measured_dimension_is_said_to_be_measured():
    robot = SmarPod.from_files(EXAMPLES / "measured_geometry.toml")
    r = robot.reachable(Pose.from_mm_deg(ry=11.5))
    (hit,) = [c for c in r.collisions if c.first == "A_tangential_carriage_0"]
    basis = dict(hit.basis)
    assert basis["platform_clearance"] == basis["platform_radius"] == "measured"
    assert "measured: platform_radius, platform_clearance" in str(hit)
    assert "platform_clearance" not in r.assumed and "stage_stator_height" in r.assumed


def test_the_dgm_says_what_its_feasibility_rests_on(robot):
    """The other assembly modes at home are refused by the passive travel and the tilt limit:
    both assumed dimensions, said in each violation."""
    modes = robot.dgm_all(np.zeros((3, 2)))
    assert modes[0].feasible and modes[0].violations == ()
    refused = [v for res in modes[1:] for v in res.violations]
    assert refused and {v.joint for v in refused} <= {"passive", "rotule_tilt", "rotule_height"}
    expected = {"passive": (("passive_travel", "assumed"),), "rotule_tilt": (("rotule_tilt_max", "assumed"),)}
    for v in refused:
        assert v.basis == expected.get(v.joint, ()), v
