"""What each assumed dimension decides, and what a measurement changes.

- the study's verdicts are the robot's: its ranges those of ``axis_range`` on a robot built with the
  varied dimension (to the study's bisection tolerance), its volume and exclusions those of
  ``reachable_batch`` on the same sample;
- the ry example (platform clearance 4 / 5 / 6 mm, disc radius 20 / 24 mm) comes out of it;
- ``compare`` names the dimensions that differ and the poses whose verdict changed, with why;
- the limits page holds the nominal study as the code computes it (the whole study, run again);
- the command line's three commands.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin import dimensions as dims
from smarpod_pin.cli import main
from smarpod_pin.exceptions import InvalidInputError, UnknownOptionError
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace import sensitivity as sens
from smarpod_pin.workspace.ranges import axis_range
from smarpod_pin.workspace.sampling import sample_box

ROOT = Path(__file__).resolve().parents[1]
MEASURED = ROOT / "examples" / "measured_geometry.toml"


@pytest.fixture(scope="module")
def ry_study():
    keys = ["platform_clearance", "platform_radius"]
    return sens.study(Geometry.nominal(), keys=keys, axes=["ry"], samples=0)


def test_the_ry_example(ry_study):
    """ry ends where the tangential carriages touch the platform disc; the clearance under the
    platform and the disc's radius move it (to 0.01 deg, the table's digits)."""
    rows = {(k, v): r.verdicts.axis("ry") for r in ry_study.variants for k, v in [(r.key, r.value)]}
    nominal = ry_study.nominal.axis("ry")
    assert nominal.text() == "±12.07" and nominal.limited_by == "tangential_carriage vs platform_disc"
    assert [rows[("platform_clearance", c * MM)].text() for c in (4, 6)] == ["±9.56", "±13.68"]
    assert rows[("platform_clearance", 6 * MM)].limited_by == "radial travel"  # the disc clears the carriages
    assert [rows[("platform_radius", r * MM)].text() for r in (20, 24)] == ["±13.23", "±11.11"]
    assert all(rows[("platform_radius", r * MM)].limited_by == nominal.limited_by for r in (20, 24))


def test_the_study_ranges_are_the_robots(ry_study):
    """Each variant's range is axis_range's on the robot built with the varied dimension, at the
    default (finer) tolerance: they agree to the study's bisection tolerance RANGE_TOL (plus the
    robot's, 1e-9 rad)."""
    g = Geometry.nominal()
    for v in ry_study.variants:
        robot = SmarPod(g.with_dimensions({v.key: v.value}))
        lo, hi, _, _ = axis_range(robot.pose_evaluator, "ry", "all")
        r = v.verdicts.axis("ry")
        tol = sens.RANGE_TOL["rad"] + 1e-9
        assert abs(r.lower - lo) <= tol and abs(r.upper - hi) <= tol
    # the variants keep the other dimensions and say so
    assert [v.key for v in ry_study.variants] == ["platform_clearance"] * 2 + ["platform_radius"] * 2


def test_volume_and_exclusions_are_those_of_the_sample(robot):
    """The 6-D figures from reachable_batch on the same Sobol sample (collisions where the
    actuators allow the pose): the fractions exactly, the volume |B| p with its scramble error."""
    v = sens.verdicts(robot.geometry, axes=(), samples=4096, seed=5)
    P, rep, _ = sample_box(sens.DEFAULT_BOX, 4096, "sobol", 5)
    res = robot.reachable_batch(P)
    labels = res.labels
    act = [i for i, lab in enumerate(labels) if lab.split()[1] in ("radial", "tangential")
           and not lab.startswith("collision")]
    inside = ~res.limit_violated[:, act].any(axis=1)
    assert v.inside == int(inside.sum()) > 100
    np.testing.assert_array_equal(v.ok, res.ok)
    col = res.colliding[inside].any(axis=1).mean()
    passive = res.limit_violated[inside][:, [labels.index(f"{leg} passive {s}") for leg in "ABC"
                                             for s in ("lower", "upper")]].any(axis=1).mean()
    assert v.excluded["collisions"] == col and v.excluded["passive travel"] == passive
    box = float(np.prod(sens.DEFAULT_BOX[:, 1] - sens.DEFAULT_BOX[:, 0]))
    per = [box * res.ok[rep == r].mean() for r in np.unique(rep)]
    assert v.volume[0] == pytest.approx(np.mean(per), rel=1e-12)
    assert v.volume[1] == pytest.approx(np.std(per, ddof=1) / math.sqrt(len(per)), rel=1e-12)


def test_a_longer_travel_needs_a_longer_rail_and_the_study_shows_what_that_costs():
    """±12 mm of passive travel excludes fewer poses by the travel, and more by collisions: the
    rail, 4 mm longer, reaches the base plate and the platform."""
    s = sens.study(Geometry.nominal(), keys=["passive_travel"], axes=["z"], samples=4096)
    short, long_ = s.variants
    assert short.value == (-7 * MM, 7 * MM) and long_.value == (-12 * MM, 12 * MM)
    ex0, ex7, ex12 = (x.excluded for x in (s.nominal, short.verdicts, long_.verdicts))
    assert ex7["passive travel"] > ex0["passive travel"] > ex12["passive travel"]
    assert ex12["collisions"] > ex0["collisions"]
    z = long_.verdicts.axis("z")
    assert z.lower_by == "base_plate vs slide_rail" and z.lower > s.nominal.axis("z").lower


def test_an_inconsistent_variant_is_reported_not_raised():
    # a ball of 1 mm on a neck of 0.8 mm: a socket allows at most 90 - asin(0.8) = 36.9 deg
    g = Geometry.nominal().with_dimensions({"rotule_radius": 1.0 * MM, "rotule_neck_radius": 0.8 * MM})
    s = sens.study(g, keys=["rotule_tilt_max"], axes=["ry"], samples=0)
    bad = [v for v in s.variants if v.verdicts is None]
    assert [v.value for v in bad] == [45 * DEG] and "socket opening wider than the ball" in bad[0].error
    assert "not a consistent geometry" in s.markdown()
    with pytest.raises(UnknownOptionError):
        sens.study(g, keys=["rotule_radious"])


def test_only_assumed_dimensions_are_varied():
    g = Geometry.from_file(MEASURED)
    keys = {v.key for v in sens.study(g, axes=(), samples=0).variants}
    assert keys == {s.key for s in dims.SPECS if s.study} - {"platform_radius", "platform_clearance"}


def test_compare_names_what_differs_and_the_poses_that_changed(robot):
    measured = SmarPod.from_files(MEASURED)
    c = sens.compare(robot.geometry, measured.geometry, axes=["ry"], samples=4096)
    assert [k for k, _, _ in c.changed] == ["platform_radius", "platform_clearance"]
    assert all(a.status == "assumed" and b.status == "measured" for _, a, b in c.changed)
    ok_a, ok_b = robot.reachable_batch(c.poses).ok, measured.reachable_batch(c.poses).ok
    np.testing.assert_array_equal(c.lost, np.flatnonzero(ok_a & ~ok_b))
    np.testing.assert_array_equal(c.gained, np.flatnonzero(ok_b & ~ok_a))
    assert len(c.lost) > 0 and sum(c.lost_by.values()) >= len(c.lost)
    assert all(lab.startswith("collision") and "platform_disc" in lab for lab in c.lost_by)
    text = str(c)
    assert "platform_radius: 22 mm (assumed) -> 21.3 mm (measured" in text
    assert "no longer reachable" in text
    same = sens.compare(robot.geometry, robot.geometry, axes=["ry"], samples=64)
    assert same.changed == () and len(same.lost) == len(same.gained) == 0
    assert "no dimension differs" in str(same)


def test_the_limits_page_holds_the_nominal_study(tmp_path):
    """The tables of docs/limits.md are the study of the packaged geometry, computed again (so they
    cannot drift from the code; ``smarpod-pin sensitivity --update-page docs/limits.md`` writes them)."""
    page = ROOT / "docs" / "limits.md"
    text = page.read_text(encoding="utf-8")
    shown = text.split(sens.START, 1)[1].split(sens.END, 1)[0]
    assert shown == "\n" + sens.study(Geometry.nominal()).markdown()
    copy = tmp_path / "limits.md"
    copy.write_text(text.replace(shown, "\nstale\n"), encoding="utf-8")
    assert main(["sensitivity", "--keys", "platform_clearance", "--axes", "ry", "--samples", "0",
                 "--update-page", str(copy)]) == 0
    assert "stale" not in copy.read_text(encoding="utf-8") and "platform_clearance | 4 mm" in copy.read_text()
    none = tmp_path / "none.md"
    none.write_text("no markers", encoding="utf-8")
    with pytest.raises(InvalidInputError, match="markers"):
        sens.update_page(none, sens.study(Geometry.nominal(), keys=[], axes=(), samples=0))


def test_the_commands(capsys):
    assert main(["dimensions", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [d["key"] for d in out["dimensions"]] == list(dims.KEYS)
    assert out["derived"]["slide_rail_length"]["value"] == pytest.approx(27 * MM, abs=1e-15)
    assert main(["--geometry", str(MEASURED), "dimensions"]) == 0
    text = capsys.readouterr().out
    assert "platform_clearance" in text and "measured" in text and "socket_opening_radius" in text
    assert main(["sensitivity", "--keys", "rotule_tilt_max", "--axes", "rx", "--samples", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [v["value"] for v in out["variants"]] == [15 * DEG, 45 * DEG]
    assert out["nominal"]["ranges"]["rx"]["lower_by"] == "radial travel"
    assert main(["compare-geometry", str(MEASURED), "--axes", "ry", "--samples", "256", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [c["key"] for c in out["changed"]] == ["platform_radius", "platform_clearance"]
    assert main(["sensitivity", "--keys", "nope"]) == 2
    assert "unknown dimension 'nope'" in capsys.readouterr().err
    assert main(["compare-geometry", "missing.toml"]) == 2
