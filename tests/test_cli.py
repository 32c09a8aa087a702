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
    assert out.returncode == 1 and out.stdout == ""  # the answer is no: a limit is violated
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "limit" in lines[0] and "-0.006 m" in lines[0]
    out = run("igm", "--z-mm", "-5", check=False)  # the values and the violations, exit 1
    assert out.returncode == 1 and "limit violated" in out.stdout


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
    out = run("reachable", "--x-mm", "7", "--json", check=False)
    assert out.returncode == 1  # the answer is no
    data = json.loads(out.stdout)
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


# -- failures: one line, the exit-code rule, nothing lost -----------------------------------
def _one_line(out: subprocess.CompletedProcess) -> str:
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    return lines[0]


def test_exit_codes_follow_one_rule(tmp_path):
    assert run("igm", "--z-mm", "-1", check=False).returncode == 0  # within every limit
    assert run("igm", "--z-mm", "-5", check=False).returncode == 1  # a limit violated
    assert run("reachable", "--z-mm", "-1", check=False).returncode == 0
    assert run("reachable", "--x-mm", "7", check=False).returncode == 1
    assert run("dgm", "--q-mm", "0", "0", "0", "0", "0", "0", check=False).returncode == 0
    out = run("dgm", "--q-mm", "9", "0", "0", "0", "0", "0", check=False)  # out of travel: bad request
    assert out.returncode == 2 and "--allow-out-of-travel" in _one_line(out)
    out = run("dgm", "--q-mm", "9", "0", "0", "0", "0", "0", "--allow-out-of-travel", check=False)
    assert out.returncode == 1 and "no real assembly" in _one_line(out)  # answered: no mode within limits
    missing_urdf, missing_toml = str(tmp_path / "x.urdf"), str(tmp_path / "missing.toml")
    bads = [("igm", "--x-mm", "1e300"), ("igm", "--convention", "zyx"), ("--urdf", missing_urdf, "igm"),
            ("igm", "--geometry", missing_toml)]
    for bad in bads:
        out = run(*bad, check=False)
        assert out.returncode == 2, bad
        _one_line(out)
    out = run("workspace", "--rz-deg", "90", check=False)  # no translation within travel: the answer is no
    assert out.returncode == 1 and "no pose" in _one_line(out)
    assert "exit status" in run("--help").stdout and "replaced" in run("preview", "--help").stdout


def test_global_options_before_or_after_the_subcommand(tmp_path):
    geo = tmp_path / "g.toml"
    from smarpod_pin import Geometry

    geo.write_text(Geometry.nominal().to_toml(), encoding="utf-8")
    a = run("--geometry", str(geo), "igm", "--z-mm", "-1", "--json").stdout
    b = run("igm", "--z-mm", "-1", "--json", "--geometry", str(geo)).stdout
    assert a == b
    out = run("igm", "--geometry", str(tmp_path / "nope.toml"), check=False)
    assert out.returncode == 2 and "nope.toml" in _one_line(out)


def test_urdf_alone_is_used(tmp_path):
    from smarpod_pin import resources

    urdf = tmp_path / "leg.urdf"
    urdf.write_text(resources.leg_urdf_path().read_text(encoding="utf-8"), encoding="utf-8")
    assert run("--urdf", str(urdf), "igm", "--z-mm", "-1").returncode == 0
    urdf.write_text("<robot name='broken'>", encoding="utf-8")
    out = run("--urdf", str(urdf), "igm", "--z-mm", "-1", check=False)
    assert out.returncode == 2 and str(urdf) in _one_line(out)


def test_outputs_are_checked_first_and_never_an_input(tmp_path):
    geo = tmp_path / "g.toml"
    from smarpod_pin import Geometry

    geo.write_text(Geometry.nominal().to_toml(), encoding="utf-8")
    before = geo.read_bytes()
    out = run("--geometry", str(geo), "preview", "--out", str(geo), check=False)
    assert out.returncode == 2 and "one of this command's inputs" in _one_line(out)
    assert geo.read_bytes() == before
    out = run("workspace", "--plot", str(geo), "--geometry", str(geo), check=False)
    assert out.returncode == 2 and geo.read_bytes() == before
    for target in (tmp_path / "missing" / "p.html", tmp_path):
        out = run("preview", "--out", str(target), check=False)
        assert out.returncode == 2 and str(target) in _one_line(out)


def test_preview_refuses_conflicting_flags_and_flags_an_unreachable_pose(tmp_path):
    q0 = ["0"] * 6
    out = run("preview", "--q-mm", *q0, "--z-mm", "1", "--out", str(tmp_path / "a.html"), check=False)
    assert out.returncode == 2 and "--q-mm" in _one_line(out) and not (tmp_path / "a.html").exists()
    page = tmp_path / "far.html"
    out = run("preview", "--x-mm", "7", "--out", str(page), check=False)
    assert out.returncode == 1 and "not reachable" in _one_line(out)
    assert "<title>SmarPod at x=7" in page.read_text(encoding="utf-8") and "NOT reachable" in page.read_text()


def test_a_closed_pipe_ends_quietly():
    cmd = [EXE] if EXE else [sys.executable, "-m", "smarpod_pin"]
    proc = subprocess.Popen([*cmd, "demo"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline()
    proc.stdout.close()  # as `smarpod-pin demo | head -1`
    _, err = proc.communicate(timeout=120)
    assert err == b"" and proc.returncode in (0, 141)


def test_ctrl_c_prints_one_line_and_exits_130():
    import signal
    import time

    code = ("import sys; from smarpod_pin.cli import main; print('ready', flush=True); "
            "sys.exit(main(['workspace', '--ranges']))")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"  # imports done
    time.sleep(0.5)  # inside the computation (it takes seconds)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the command finished before the interrupt")
    assert proc.returncode == 130 and err.decode().strip() == "smarpod-pin: interrupted"


def test_debug_shows_the_traceback():
    out = run("--debug", "igm", "--x-mm", "nan", check=False)
    assert out.returncode == 2 and "Traceback" in out.stderr


def test_a_command_line_builds_the_subcommands_it_names_only():
    """Start-up: `igm ...` builds the igm parser alone; without a subcommand, or asking for help,
    every one is built, in the order of `COMMANDS`, and a line naming none is refused listing them."""
    import argparse
    import contextlib
    import io

    from smarpod_pin.cli import COMMANDS, build_parser, main

    def choices(parser: argparse.ArgumentParser) -> list[str]:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return list(sub.choices)

    assert choices(build_parser(["igm", "--z-mm", "-1"])) == ["igm"]
    assert choices(build_parser(["--geometry", "g.toml", "calibrate", "m.json"])) == ["calibrate"]
    assert choices(build_parser(None)) == choices(build_parser(["igm", "--help"])) == list(COMMANDS)
    assert choices(build_parser(["bogus"])) == list(COMMANDS)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
        main(["bogus"])
    assert "invalid choice: 'bogus'" in err.getvalue() and "virtual-lib" in err.getvalue()


def test_kernels_builds_into_the_cache_and_says_where(tmp_path):
    """`kernels` builds every library not built yet into the cache and says where (one line each);
    `--status` builds nothing; without a compiler each line says so (exit 0: nothing failed)."""
    import os

    from smarpod_pin import cbuild, compiled

    env = {**os.environ, cbuild.CACHE_ENV: str(tmp_path)}
    names = list(cbuild.REGISTRY)
    assert {"pose", "dgm", "dgm_track", "collision"} <= set(names) and compiled.DGM_TRACK.extension
    cli = [sys.executable, "-m", "smarpod_pin", "kernels"]
    status = subprocess.run([*cli, "--status"], capture_output=True, text=True, env=env, check=True)
    lines = status.stdout.splitlines()
    assert [line.split(":")[0] for line in lines] == names
    if cbuild.compiler() is None:
        assert all(line.endswith("no C compiler") for line in lines)
        return
    # an extension needs the Python headers; without them it is said not built, and never tried
    skipped = [n for n in names if cbuild.REGISTRY[n].extension and not cbuild._api_mode()]
    for name, line in zip(names, lines):
        assert ("the Python headers are not installed" if name in skipped else ": not built yet (") in line
    built = subprocess.run(cli, capture_output=True, text=True, env=env, check=True)
    for name, line in zip(names, built.stdout.splitlines()):
        assert name in skipped or ": built, " + str(tmp_path) in line, built.stdout
    assert built.stderr.count("compiled in") == len(names) - len(skipped)
    again = subprocess.run(cli, capture_output=True, text=True, env=env, check=True)
    assert again.stdout == built.stdout and again.stderr == ""  # nothing to build the second time
