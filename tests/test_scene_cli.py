"""The command line with a scene: ``--scene FILE`` anywhere, ``clearance``, ``reachable --min-clearance-mm``.

Run as subprocesses (tests/test_cli.py's ``run``) on the example scene ``examples/sem_scene.toml``
(a stub and a sample on the platform, a pole piece 5 mm above the sample, an EDS detector), and
compared with the library's answers for the same robot and scene. Clearances: the same coal
queries in both processes, so equal to 1e-9 mm (printed with repr's 17 digits in JSON).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_cli import run

from smarpod_pin import Cone, Pose, Scene

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sem_scene.toml"
EX = str(EXAMPLE)
MM = 1e-3


@pytest.fixture(scope="module")
def sem(robot):
    return robot.with_scene(Scene.from_file(EXAMPLE))


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# -- the example file ---------------------------------------------------------------------
def test_the_example_loads_and_home_is_clear(sem):
    scene = sem.scene
    assert [b.kind for b in scene] == ["sample", "sample", "obstacle", "obstacle"]
    assert sem.reachable(Pose()).ok
    c = sem.clearance(Pose())
    assert c.distance > 0 and (c.first, c.second) == ("sample", "pole_piece")
    # the stub stands on the platform's top face, the sample on the stub
    stub, sample = scene.body("stub"), scene.body("sample")
    assert stub.xyz[2] - stub.shape.length / 2 == pytest.approx(sem.platform_top, abs=1e-15)
    assert sample.xyz[2] - sample.shape.size[2] / 2 == pytest.approx(stub.xyz[2] + stub.shape.length / 2,
                                                                     abs=1e-15)
    assert Scene.from_file(EXAMPLE) == scene  # read twice, equal


# -- clearance ----------------------------------------------------------------------------
def test_clearance_prints_the_closest_pair():
    out = run("clearance", "--scene", EX)
    assert out.stdout == "clearance 5.0000 mm: sample | pole_piece\n"
    # --scene before the subcommand, like --geometry
    assert run("--scene", EX, "clearance").stdout == out.stdout


def test_clearance_json_is_the_library_s(sem):
    args = ("--x-mm", "0.5", "--z-mm", "1", "--rx-deg", "2", "--rz-deg", "10")
    data = json.loads(run("clearance", *args, "--scene", EX, "--json").stdout)
    assert set(data) == {"pose_mm_deg", "scene", "clearance_mm", "first", "second", "within_limits"}
    pose = Pose.from_mm_deg(x=0.5, z=1, rx=2, rz=10)
    c = sem.clearance(pose)
    assert data["pose_mm_deg"] == pose.to_mm_deg().tolist() and data["scene"] == EX
    assert abs(data["clearance_mm"] - c.distance / MM) < 1e-9
    assert (data["first"], data["second"]) == (c.first, c.second) and data["within_limits"] is True
    every = json.loads(run("--scene", EX, "clearance", *args, "--all", "--json").stdout)
    pairs = every["pairs"]
    assert len(pairs) == len(c.pairs) and set(pairs[0]) == {"first", "second", "distance_mm"}
    d = [p["distance_mm"] for p in pairs]
    assert d == sorted(d) and d[0] == every["clearance_mm"]  # closest first
    lib = {(p.first, p.second): p.distance / MM for p in c.pairs}
    for p in pairs:
        assert abs(p["distance_mm"] - lib[p["first"], p["second"]]) < 1e-9


def test_clearance_all_lists_every_pair(sem):
    out = run("clearance", "--scene", EX, "--all").stdout.splitlines()
    assert out[0] == "clearance 5.0000 mm: sample | pole_piece"
    assert len(out) == 1 + len(sem.clearance(Pose()).pairs)
    assert out[1].split() == ["sample", "|", "pole_piece", "5.0000", "mm"]


def test_clearance_of_an_overlap_and_beyond_the_limits():
    out = run("clearance", "--scene", EX, "--z-mm", "7")  # 2 mm into the pole piece, beyond the travel
    assert out.stdout.startswith("clearance -2.0000 mm: sample | pole_piece (they overlap by 2.0000 mm)")
    assert "warning" in one_line(out.stderr) and "limit" in out.stderr


def test_clearance_without_a_scene_is_a_bad_request(tmp_path):
    out = run("clearance", "--z-mm", "1", check=False)
    assert out.returncode == 2 and out.stdout == ""
    assert "no scene: give --scene FILE" in one_line(out.stderr)
    empty = tmp_path / "empty.toml"
    empty.write_text("schema = 1\n")
    out = run("clearance", "--scene", str(empty), check=False)
    assert out.returncode == 2 and "no scene" in one_line(out.stderr) and str(empty) in out.stderr


# -- bad scene files ----------------------------------------------------------------------
BAD = {
    "size.toml": ('schema = 1\n[[body]]\nname = "chip"\nframe = "platform"\nshape = "box"\n'
                  'size_mm = [1, 2]\n', "body[0].size_mm"),
    "key.toml": ('schema = 1\n[[body]]\nname = "tip"\nframe = "base"\nshape = "cone"\nradius_mm = 1\n'
                 'lenght_mm = 2\n', "body[0].lenght_mm"),
    "syntax.toml": ("schema = 1\n[[body]\n", "not valid TOML"),
    "schema.toml": ("schema = 2\n", "schema"),
}


@pytest.mark.parametrize("name", sorted(BAD))
@pytest.mark.parametrize("command", [("clearance",), ("reachable",), ("preview", "--out", "{out}")])
def test_a_bad_scene_file_is_one_line_naming_file_and_key(tmp_path, name, command):
    text, key = BAD[name]
    path = tmp_path / name
    path.write_text(text)
    args = [a.replace("{out}", str(tmp_path / "p.html")) for a in command]
    out = run(*args, "--scene", str(path), check=False)
    assert out.returncode == 2 and out.stdout == ""
    line = one_line(out.stderr)
    assert str(path) in line and key in line
    assert not (tmp_path / "p.html").exists()


def test_a_missing_scene_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    out = run("reachable", "--scene", str(path), check=False)
    assert out.returncode == 2 and str(path) in one_line(out.stderr) and "cannot read" in out.stderr


def test_the_scene_file_is_an_input_not_an_output(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_bytes(EXAMPLE.read_bytes())
    out = run("--scene", str(scene), "preview", "--out", str(scene), check=False)
    assert out.returncode == 2 and "--out" in one_line(out.stderr)
    assert scene.read_bytes() == EXAMPLE.read_bytes()


# -- reachable with a scene ---------------------------------------------------------------
def test_min_clearance_refuses_a_pose_closer_than_the_margin():
    out = run("reachable", "--scene", EX, "--min-clearance-mm", "6", check=False)
    assert out.returncode == 1
    assert out.stdout.splitlines()[0] == "not reachable"
    assert "sample" in out.stdout and "pole_piece" in out.stdout and "0.006 m" in out.stdout
    assert run("reachable", "--scene", EX, "--min-clearance-mm", "4").stdout == "reachable\n"
    out = run("--scene", EX, "reachable", "--min-clearance-mm", "6", "--json", check=False)
    data = json.loads(out.stdout)
    assert data["reachable"] is False
    (r,) = data["reasons"]
    assert r["kind"] == "clearance" and (r["first"], r["second"]) == ("sample", "pole_piece")
    assert abs(r["distance_mm"] - 5.0) < 1e-9 and r["margin_mm"] == 6.0


def test_min_clearance_needs_a_scene_and_the_collisions():
    cases = [
        (("reachable", "--min-clearance-mm", "1"), "no scene: give --scene FILE"),
        (("reachable", "--scene", EX, "--min-clearance-mm", "1", "--no-collisions"), "give one"),
        (("reachable", "--scene", EX, "--min-clearance-mm", "-1"), "--min-clearance-mm"),
        (("reachable", "--scene", EX, "--min-clearance-mm", "nan"), "finite"),
    ]
    for args, text in cases:
        out = run(*args, check=False)
        assert out.returncode == 2 and text in one_line(out.stderr), (args, out.stderr)


def test_reachable_sees_the_scene_s_collisions(tmp_path, sem):
    """The pole piece lowered to 1 mm above the sample: 1.5 mm up, the sample hits it."""
    scene = sem.scene
    pole = scene.body("pole_piece")
    low = pin.SE3(pole.placement.rotation, pole.placement.translation - np.array([0.0, 0.0, 4e-3]))
    path = scene.without("pole_piece").add_obstacle("pole_piece", Cone(pole.shape.radius, pole.shape.length),
                                                    low).to_toml(tmp_path / "low.toml")
    assert run("reachable", "--z-mm", "1.5").stdout == "reachable\n"  # no scene: nothing to hit
    data = json.loads(run("reachable", "--z-mm", "1.5", "--scene", str(path), "--json", check=False).stdout)
    assert data["reachable"] is False
    hits = [r for r in data["reasons"] if r["kind"] == "collision"]
    assert {(r["first"], r["second"]) for r in hits} >= {("sample", "pole_piece")}
    assert all(r["penetration_mm"] >= 0 for r in hits)
    assert run("clearance", "--scene", str(path), "--z-mm", "0.5").stdout.startswith("clearance 0.5000 mm")


def test_help_names_the_scene_and_clearance():
    text = run("--help").stdout
    assert "--scene" in text and "clearance" in text
    sub = run("reachable", "--help").stdout
    assert "--min-clearance-mm" in sub and "--scene" in sub
    assert "--all" in run("clearance", "--help").stdout


# -- preview with a scene -----------------------------------------------------------------
def test_preview_with_a_scene(tmp_path, sem):
    out = tmp_path / "sem.html"
    done = run("preview", "--scene", EX, "--z-mm", "-1", "--out", str(out), "--json")
    data = json.loads(done.stdout)
    assert data["reachable"] is True and out.stat().st_size == data["bytes"]
    text = out.read_text(encoding="utf-8")
    from test_preview import commands

    paths = {c["path"] for c in commands(text) if c["type"] == "set_object"}
    assert {"/meshcat/scene/samples/sample", "/meshcat/scene/obstacles/pole_piece"} <= paths


# -- path and tilt-range ---------------------------------------------------------------------
def test_path_reports_the_first_violation():
    """A vertical rise of 4 mm: the radial travels (6 mm = sqrt(3) z) end at z = 3.4641 mm."""
    done = run("path", "--scene", EX, "--from-z-mm", "0", "--to-z-mm", "4", "--json", check=False)
    assert done.returncode == 1, done.stderr
    data = json.loads(done.stdout)
    v = data["first_violation"]
    # tolerance 1 um of motion: the rise is z = 4 mm * fraction
    assert abs(v["fraction"] * 4.0 - 6.0 / np.sqrt(3.0)) <= 1e-3
    assert {r["kind"] for r in v["reasons"]} == {"limit"}
    assert data["min_clearance_pair"] == ["sample", "pole_piece"] and data["min_clearance_mm"] > 0


def test_path_that_stays_clear_is_safe():
    done = run("path", "--from-z-mm", "0", "--to-x-mm", "2", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["ok"] and data["first_violation"] is None and data["poses_checked"] >= 2


def test_path_refuses_bad_values():
    done = run("path", "--to-z-mm", "1", "--tolerance-um", "0", check=False)
    assert done.returncode == 2 and "tolerance" in done.stderr


def test_tilt_range_names_the_limits():
    done = run("tilt-range", "--axis", "1", "0", "0", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["lower_deg"] < 0 < data["upper_deg"]
    assert data["limited_by"]["lower"] and data["limited_by"]["upper"]
    text = run("tilt-range", "--axis", "1", "0", "0").stdout
    assert text.startswith("tilt range") and "lower end:" in text
