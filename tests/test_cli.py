"""The command line, run as a subprocess: units in flags and fields, JSON, one-line errors."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from smarpod_pin import Pose

EXE = shutil.which("smarpod-pin")


def run(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [EXE] if EXE else [sys.executable, "-m", "smarpod_pin"]
    out = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120)
    if check:
        assert out.returncode == 0, out.stderr
    return out


def test_demo_prints_the_protocol():
    out = run("demo").stdout
    assert out.count("step ") == 6 and "rz +1 deg" in out and "travel used" in out
    assert "-3.4641" in out  # radial after z = -2 mm (Table 4.3)


def test_demo_json_matches_the_library(robot):
    data = json.loads(run("demo", "--json").stdout)
    last = data["protocol"][-1]
    np.testing.assert_allclose(
        last["q_mm"], robot.igm(Pose.from_mm_deg(z=-2, rz=3)) * 1e3, atol=1e-12
    )


def test_igm_json(robot):
    data = json.loads(run("igm", "--x-mm", "1", "--rz-deg", "2", "--json").stdout)
    np.testing.assert_allclose(data["q_mm"], robot.igm(Pose.from_mm_deg(x=1, rz=2)) * 1e3, atol=1e-12)
    assert data["violations"] == []


def test_igm_strict_fails_with_one_line():
    out = run("igm", "--z-mm", "-5", "--strict", check=False)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "limit" in lines[0] and "-0.006 m" in lines[0]


def test_bad_values_fail_with_one_line():
    out = run("igm", "--convention", "zyx", check=False)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and "zyx" in out.stderr
    out = run("igm", "--x-mm", "nan", check=False)
    assert out.returncode == 2 and "finite" in out.stderr


def test_dgm_inverts_igm(robot):
    pose = Pose.from_mm_deg(x=0.3, y=-0.2, z=-0.5, rx=1, ry=-2, rz=3)
    q = robot.igm(pose)[:, :2] * 1e3
    data = json.loads(run("dgm", "--q-mm", *map(repr, q.ravel().tolist()), "--json").stdout)
    # DGM converges to a closure residual below 1e-12 m; printed in mm/deg
    np.testing.assert_allclose(data["pose_mm_deg"], pose.to_mm_deg(), atol=1e-8)
    assert data["feasible"] is True


def test_dgm_out_of_travel_is_an_error():
    out = run("dgm", "--q-mm", "9", "0", "0", "0", "0", "0", check=False)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_reachable():
    assert json.loads(run("reachable", "--z-mm", "-1", "--json").stdout)["reachable"] is True
    data = json.loads(run("reachable", "--x-mm", "7", "--json").stdout)
    assert data["reachable"] is False
    assert {r["joint"] for r in data["reasons"] if r["kind"] == "limit"} >= {"tangential"}
    assert all(r["unit"] == "m" for r in data["reasons"] if r["kind"] == "limit")


def test_workspace(robot):
    data = json.loads(run("workspace", "--rz-deg", "10", "--json").stdout)
    ws = robot.constant_orientation_workspace(0, 0, np.radians(10))
    assert data["volume_mm3"] == pytest.approx(ws.volume * 1e9, rel=1e-12)
    assert set(data["extent_mm"]) == {"x", "y", "z"}


def test_preview_writes_standalone_html(tmp_path):
    out = tmp_path / "p.html"
    run("preview", "--z-mm", "-1", "--rx-deg", "3", "--out", str(out))
    text = out.read_text()
    assert out.stat().st_size > 100_000 and "<html" in text.lower()


def test_usage_errors_are_one_line():
    cases = (("preview", "--z-mm", "1"), ("igm", "--x-mm", "abc"), ("dgm", "--q-mm", "1", "2"), ("nope",))
    for args in cases:
        out = run(*args, check=False)
        assert out.returncode == 2
        assert len(out.stderr.strip().splitlines()) == 1 and "error" in out.stderr
