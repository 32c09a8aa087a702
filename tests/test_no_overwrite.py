"""No input is ever overwritten, nor any file an input names.

Every writer of the package (the command line's ``preview --out``, ``workspace --plot``,
``calibrate --output-toml``; the library's ``Preview.save_html``, ``Scene.to_toml``,
``save_measurements``, ``IdentificationResult.save``) is pointed at every kind of file its
work reads -- the geometry file, the URDF (which names no file: the shapes come from the
geometry's dimensions), the scene file, a mesh the scene names, a measurement file -- spelt
four ways: the same path, another spelling of it (``folder/../folder/name``), a symbolic link
to it, a hard link to it. Each time the write is refused with
:class:`~smarpod_pin.exceptions.OutputFileError` (exit status 2 on the command line) naming the
output and the input, and the input is left byte for byte as it was.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import warnings
from pathlib import Path

import pytest

from smarpod_pin import Geometry, OutputFileError, SmarPod, resources
from smarpod_pin.calibration import load_measurements, save_measurements
from smarpod_pin.cli import main
from smarpod_pin.exceptions import CalibrationWarning
from smarpod_pin.inputs import files_read
from smarpod_pin.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
TETRAHEDRON = "solid t\n" + "".join(
    "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {v}\n" for v in f) + "endloop\nendfacet\n"
    for f in (("0 0 0", "0.001 0 0", "0 0.001 0"), ("0 0 0", "0 0.001 0", "0 0 0.001"),
              ("0 0 0", "0 0 0.001", "0.001 0 0"), ("0.001 0 0", "0 0.001 0", "0 0 0.001"))) + "endsolid t\n"


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> dict[str, Path]:
    """Input files of every kind, in one folder: geometry, URDF, scene naming a mesh,
    measurements."""
    d = tmp_path_factory.mktemp("inputs")
    files = {
        "geometry": d / "geometry.toml", "urdf": d / "leg.urdf",
        "scene": d / "scene.toml", "scene mesh": d / "holder.stl", "measurements": d / "poses.json",
    }
    shutil.copy(resources.nominal_geometry_path(), files["geometry"])
    urdf = resources.leg_urdf_path().read_text()
    files["urdf"].write_text(urdf)
    files["scene mesh"].write_text(TETRAHEDRON)
    files["scene"].write_text('schema = 1\n\n[[body]]\nname = "holder"\nframe = "platform"\nshape = "mesh"\n'
                              'path = "holder.stl"\nxyz_mm = [0.0, 0.0, 30.0]\n')
    shutil.copy(ROOT / "examples" / "pose_measurements.json", files["measurements"])
    return files


SPELLINGS = ("same path", "other spelling", "symbolic link", "hard link")


def _target(world: dict[str, Path], kind: str, spelling: str, out: Path) -> Path:
    """An output path naming the input ``kind``, spelt ``spelling``, created in ``out``."""
    src = world[kind]
    if spelling == "same path":
        return src
    if spelling == "other spelling":
        return src.parent / ".." / src.parent.name / src.name
    link = out / f"{spelling.replace(' ', '_')}_{src.name}"
    with contextlib.suppress(FileNotFoundError):
        link.unlink()
    (link.symlink_to if spelling == "symbolic link" else link.hardlink_to)(src)
    return link


def _cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, err.getvalue()


def _snapshot(world: dict[str, Path]) -> dict[str, bytes]:
    return {k: p.read_bytes() for k, p in world.items()}


def _globals(world):
    return ["--geometry", str(world["geometry"]), "--urdf", str(world["urdf"])]


#: command line writers: (name, argv builder, the input kinds its work reads)
CLI_WRITERS = {
    "preview --out": (lambda w, out: [*_globals(w), "--scene", str(w["scene"]), "preview", "--out", str(out)],
                      ("geometry", "urdf", "scene", "scene mesh")),
    "workspace --plot": (lambda w, out: [*_globals(w), "--scene", str(w["scene"]), "workspace", "--plot",
                                         str(out)],
                         ("geometry", "urdf", "scene", "scene mesh")),
    "calibrate --output-toml": (lambda w, out: [*_globals(w), "calibrate", str(w["measurements"]),
                                                "--output-toml", str(out), "--no-progress",
                                                "--max-iter", "3"],
                                ("geometry", "urdf", "measurements")),
}


@pytest.mark.parametrize("spelling", SPELLINGS)
@pytest.mark.parametrize("writer", sorted(CLI_WRITERS))
def test_command_line_writers_refuse_every_file_their_work_reads(world, writer, spelling, tmp_path):
    build, kinds = CLI_WRITERS[writer]
    before = _snapshot(world)
    for kind in kinds:
        target = _target(world, kind, spelling, tmp_path)
        status, err = _cli(build(world, target))
        assert status == 2, (writer, kind, spelling, err)
        assert "one of this command's inputs" in err and str(target) in err and world[kind].name in err, err
        assert err.count("\n") == 1, err
    assert _snapshot(world) == before


def _library_writers(world):
    robot = SmarPod(Geometry.from_file(world["geometry"]), world["urdf"],
                    scene=Scene.from_file(world["scene"]))
    mset = load_measurements(world["measurements"])
    from smarpod_pin.calibration.identification import identify

    with warnings.catch_warnings():  # three iterations on data of another robot: a poor fit, as meant
        warnings.simplefilter("ignore", CalibrationWarning)
        result = identify(mset, Geometry.from_file(world["geometry"]), urdf=world["urdf"], progress=False,
                          max_iter=3, estimate=("A.zero_offset.*",))
    return {
        "Preview.save_html": (robot.preview().save_html, ("geometry", "urdf", "scene mesh")),
        "Scene.to_toml": (robot.scene.to_toml, ("scene mesh",)),
        "save_measurements": (lambda p: save_measurements(p, mset), ("measurements",)),
        "IdentificationResult.save": (result.save, ("geometry", "urdf", "measurements")),
    }


def test_library_writers_refuse_every_file_their_work_reads(world, tmp_path):
    writers = _library_writers(world)
    before = _snapshot(world)
    for name, (write, kinds) in writers.items():
        for kind in kinds:
            for spelling in SPELLINGS:
                target = _target(world, kind, spelling, tmp_path)
                with pytest.raises(OutputFileError) as info:
                    write(target)
                    pytest.fail(f"{name} wrote {target} ({kind}, {spelling})")
                assert str(target) in str(info.value) and world[kind].name in str(info.value), (name, kind)
    assert _snapshot(world) == before
    for name, (write, _) in writers.items():  # elsewhere, each writes
        out = tmp_path / f"out_{name}{'.html' if 'Preview' in name else '.toml'}"
        assert write(out).exists(), name


def test_files_read_gathers_what_each_object_read(world):
    robot = SmarPod(Geometry.from_file(world["geometry"]), world["urdf"],
                    scene=Scene.from_file(world["scene"]))
    got = {os.path.realpath(p) for p in files_read(robot)}
    want = {os.path.realpath(world[k]) for k in ("geometry", "urdf", "scene mesh")}
    assert got == want
    assert files_read(None, "<dict>", [world["scene"], (world["scene"],)]) == (world["scene"],)
    mset = load_measurements(world["measurements"])
    assert files_read(mset.merged(mset)) == (world["measurements"],)
    assert files_read(SmarPod.nominal()) == (resources.nominal_geometry_path(), resources.leg_urdf_path())
