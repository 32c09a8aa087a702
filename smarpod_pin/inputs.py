"""The files a command or a method reads, so that no writer overwrites one of them.

An output must never be a file the work that writes it read: the files given (a geometry,
a URDF, a scene, measurements) and the files those name (the URDF's meshes, the scene's
meshes, the geometry file a robot or a calibration started from). Each object that read
files says which, by an ``input_files()`` method (:class:`~smarpod_pin.geometry.Geometry`,
:class:`~smarpod_pin.assembly.Assembly`, :class:`~smarpod_pin.scene.Scene`,
:class:`~smarpod_pin.robot.SmarPod`, :class:`~smarpod_pin.calibration.MeasurementSet`...);
:func:`files_read` gathers them from any mix of such objects and paths, and
:func:`check_output` refuses an output that is one of them, with
:class:`~smarpod_pin.exceptions.OutputFileError` naming both paths. Files are compared by
resolved path and, when both exist, by device and inode (:func:`smarpod_pin.atomic.same_file`):
another spelling, a symbolic link or a hard link of an input is that input.

Every writer of the package checks its target so, before any work: the command line's
(``preview --out``, ``calibrate --output-toml``, ``workspace --plot``), and the library's
(:meth:`Preview.save_html <smarpod_pin.preview.Preview.save_html>`,
:meth:`Scene.to_toml <smarpod_pin.scene.Scene.to_toml>`,
:meth:`IdentificationResult.save <smarpod_pin.calibration.identification.IdentificationResult.save>`,
:func:`~smarpod_pin.calibration.measurements.save_measurements`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .atomic import check_output as _check_output


def files_read(*sources: object) -> tuple[Path, ...]:
    """The files ``sources`` read, each once, in order.

    A source is a path (``str`` or ``os.PathLike``), ``None`` (nothing), an object with an
    ``input_files()`` method (its files), or a list, tuple or set of sources. Names that are
    not files (``"<dict>"``, the geometry of :meth:`Geometry.from_dict`) are left out.
    """
    out: dict[str, Path] = {}
    stack: list[object] = list(sources)
    while stack:
        s = stack.pop(0)
        if s is None:
            continue
        if isinstance(s, (str, os.PathLike)):
            p = Path(s)
            if str(s) and not str(s).startswith("<"):
                out.setdefault(os.path.abspath(p), p)
        elif isinstance(s, (list, tuple, set, frozenset)):
            stack[:0] = list(s)
        elif callable(getattr(s, "input_files", None)):
            stack[:0] = list(s.input_files())  # type: ignore[attr-defined]
    return tuple(out.values())


def existing_files(paths: Iterable[str | os.PathLike[str]]) -> tuple[Path, ...]:
    """The paths of ``paths`` that are files now (for the ``input_files()`` methods)."""
    out = []
    for p in paths:
        try:
            if p and Path(p).is_file():
                out.append(Path(p))
        except (OSError, ValueError):  # an unreadable folder, a NUL in a stored name
            continue
    return tuple(out)


def check_output(path: str | os.PathLike[str], name: str, *sources: object) -> Path:
    """``path`` checked as an output before any work: writable
    (:func:`smarpod_pin.atomic.check_target`) and none of :func:`files_read` of ``sources``.

    Args:
        path: The file to write.
        name: How the caller calls it (``"--out"``, ``"path"``), for the message.
        sources: What the work read (paths, objects with ``input_files()``, lists of them).

    Raises:
        OutputFileError: ``path`` is one of those files (the message names it and the input),
            a folder, in a missing folder, or a read-only file.
    """
    return _check_output(path, name, files_read(*sources))


__all__ = ["check_output", "existing_files", "files_read"]
