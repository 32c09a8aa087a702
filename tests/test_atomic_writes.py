"""Nothing lost on write: every file the library writes is either its old self or the whole new one.

A write that fails half way (file size limit, disk full, an exception) leaves the old file
byte-identical and no temporary file behind; a completed one replaces the file entirely and
keeps its permissions; a missing folder or a folder as target is refused by name.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import pytest

from smarpod_pin import Geometry, SmarPod, atomic
from smarpod_pin.calibration import MeasurementSet, load_measurements, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.identification import CalibrationResult
from smarpod_pin.calibration.measurements import to_json
from smarpod_pin.exceptions import OutputFileError, SmarPodError
from smarpod_pin.preview import close_server

OLD = json.dumps({"format": "an old, small, valid file", "values": [1, 2, 3]}, indent=1).encode()

resource = pytest.importorskip("resource", reason="needs POSIX resource limits")

# Writes a payload of 4 MiB under a file size limit of 1 MiB: the kernel refuses the write
# past the limit with EFBIG (Python ignores SIGXFSZ), half way through.
_FSIZE_CHILD = textwrap.dedent(
    """
    import resource, sys
    from pathlib import Path
    from smarpod_pin.atomic import write_bytes
    from smarpod_pin.exceptions import OutputFileError

    path, how = sys.argv[1], sys.argv[2]
    hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
    limit = 1 << 20 if hard == resource.RLIM_INFINITY else min(1 << 20, hard)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    payload = b"new" * ((4 << 20) // 3 + 1)
    try:
        if how == "atomic":
            write_bytes(path, payload)
        else:
            Path(path).write_bytes(payload)
    except OutputFileError as exc:
        print(f"OutputFileError: {exc}")
        sys.exit(3)
    except OSError as exc:
        print(f"OSError: {exc}")
        sys.exit(4)
    sys.exit(0)
    """
)


def _run_fsize_child(path: Path, how: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _FSIZE_CHILD, str(path), how],
        capture_output=True, text=True, timeout=120, check=False,
    )


@pytest.fixture(scope="module")
def mset() -> MeasurementSet:
    robot = SmarPod.nominal()
    return MeasurementSet(poses=syn.simulate_poses(robot, syn.random_poses(robot, 4, 1), seed=5))


@pytest.fixture(scope="module", autouse=True)
def _stop_server():
    yield
    close_server()


# -- (1) a real write that fails half way -------------------------------------------------------
def test_file_size_limit_half_way_leaves_the_old_file(tmp_path):
    target = tmp_path / "data.json"
    target.write_bytes(OLD)
    res = _run_fsize_child(target, "atomic")
    assert res.returncode == 3, (res.stdout, res.stderr)
    assert str(target) in res.stdout and os.strerror(errno.EFBIG) in res.stdout, res.stdout
    assert target.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.json"]  # no .tmp left over


def test_file_size_limit_does_destroy_a_plain_write(tmp_path):
    """Control: the same failure through a plain write truncates the file (so the test above can fail)."""
    target = tmp_path / "data.json"
    target.write_bytes(OLD)
    res = _run_fsize_child(target, "plain")
    assert res.returncode == 4, (res.stdout, res.stderr)
    assert target.read_bytes() != OLD


# -- (2) injected failures ----------------------------------------------------------------------
def _only(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_failed_replace_leaves_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "out.html"
    target.write_bytes(OLD)

    def refuse(src, dst):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OutputFileError) as info:
        atomic.write_text(target, "<html>new</html>")
    assert info.value.path == str(target) and "left as it was" in str(info.value)
    assert os.strerror(errno.ENOSPC) in str(info.value)
    assert target.read_bytes() == OLD and _only(tmp_path) == ["out.html"]


class _HalfWriter:
    """A file object that writes half of the data, then fails (disk full) or is interrupted."""

    def __init__(self, fh, exc: BaseException) -> None:
        self._fh, self._exc = fh, exc

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self._fh.close()

    def write(self, data: bytes) -> int:
        self._fh.write(data[: len(data) // 2])
        self._fh.flush()
        raise self._exc

    def __getattr__(self, name):
        return getattr(self._fh, name)


@pytest.mark.parametrize("exc", [OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), KeyboardInterrupt()],
                         ids=["disk-full", "interrupted"])
def test_failed_file_write_leaves_the_old_file(tmp_path, monkeypatch, exc):
    target = tmp_path / "m.json"
    target.write_bytes(OLD)
    real_fdopen = os.fdopen
    monkeypatch.setattr(os, "fdopen", lambda fd, *a, **k: _HalfWriter(real_fdopen(fd, *a, **k), exc))
    if isinstance(exc, OSError):
        with pytest.raises(OutputFileError, match="left as it was"):
            atomic.write_bytes(target, b"x" * 100_000)
    else:  # not an I/O error: propagated as it is, after the clean-up
        with pytest.raises(KeyboardInterrupt):
            atomic.write_bytes(target, b"x" * 100_000)
    assert target.read_bytes() == OLD and _only(tmp_path) == ["m.json"]


def test_new_file_gets_the_umask_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        p = atomic.write_text(tmp_path / "new.txt", "x")
    finally:
        os.umask(old)
    assert p.read_text() == "x" and (p.stat().st_mode & 0o777) == 0o640


def test_symbolic_link_stays_a_link(tmp_path):
    real = tmp_path / "real.json"
    real.write_bytes(OLD)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic.write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    assert _only(tmp_path) == ["link.json", "real.json"]


def test_read_only_file_is_refused(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root may write any file")
    target = tmp_path / "ro.json"
    target.write_bytes(OLD)
    target.chmod(0o444)
    with pytest.raises(OutputFileError, match="not writable"):
        atomic.write_text(target, "new")
    assert target.read_bytes() == OLD


def test_save_figure_renders_then_writes(tmp_path):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    try:
        target = tmp_path / "fig.png"
        target.write_bytes(OLD)
        atomic.save_figure(fig, target, dpi=50)
        assert target.read_bytes().startswith(b"\x89PNG") and _only(tmp_path) == ["fig.png"]
        with pytest.raises(OutputFileError, match="image format"):
            atomic.save_figure(fig, tmp_path / "fig")
        with pytest.raises(OutputFileError, match="unknown image format"):
            atomic.save_figure(fig, tmp_path / "fig.nope")
    finally:
        plt.close(fig)


# -- (3) the library's writers --------------------------------------------------------------------
def _writers(mset):
    robot = SmarPod.nominal()
    result = SimpleNamespace(geometry=robot.geometry)
    return {
        "save_html": lambda p: robot.preview().save_html(p),
        "save_measurements": lambda p: save_measurements(p, mset),
        # save() uses the result's geometry only
        "CalibrationResult.save": lambda p: CalibrationResult.save(result, p),
    }


WRITERS = ["save_html", "save_measurements", "CalibrationResult.save"]


def robot_toml() -> bytes:
    return SmarPod.nominal().geometry.to_toml().encode()


@pytest.mark.parametrize("name", WRITERS)
def test_writer_replaces_an_existing_file_and_keeps_its_permissions(name, mset, tmp_path):
    target = tmp_path / "out"
    junk = b"OLD CONTENT " * 600_000  # 7 MB: longer than any new content
    target.write_bytes(junk)
    target.chmod(0o640)
    inode = target.stat().st_ino
    out = _writers(mset)[name](target)
    assert Path(out) == target
    data = target.read_bytes()
    assert b"OLD CONTENT" not in data and len(data) < len(junk)
    assert (target.stat().st_mode & 0o777) == 0o640
    assert target.stat().st_ino != inode  # replaced, not rewritten in place
    assert _only(tmp_path) == ["out"]
    if name == "save_html":
        assert data.decode("utf-8").rstrip().endswith("</html>") and b"MeshCat.Viewer" in data
    elif name == "save_measurements":
        assert data.decode("utf-8") == to_json(mset) + "\n"
        assert len(load_measurements(target)) == len(mset)
    else:
        assert Geometry.from_file(target).to_toml().encode() == data == robot_toml()


@pytest.mark.parametrize("name", WRITERS)
@pytest.mark.parametrize("where", ["missing-folder", "folder"])
def test_writer_refuses_a_bad_target_by_name(name, where, mset, tmp_path):
    target = tmp_path / "nope" / "out" if where == "missing-folder" else tmp_path
    with pytest.raises(OutputFileError) as info:
        _writers(mset)[name](target)
    assert isinstance(info.value, SmarPodError) and isinstance(info.value, OSError)
    assert info.value.path == str(target) and repr(str(target)) in str(info.value)
    assert ("does not exist" if where == "missing-folder" else "is a folder") in str(info.value)
    assert not (tmp_path / "nope").exists()
