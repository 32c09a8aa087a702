"""Atomic file writes: a file the package writes is either the old one or the whole new one.

:func:`write_text` and :func:`write_bytes` write into a temporary file in the target's own
folder (so the final rename never crosses a file system), flush and ``fsync`` it, then
:func:`os.replace` it onto the target. A write that fails half way (disk full, file size
limit, an exception) removes the temporary file and leaves the old target untouched.

Also guaranteed:

- an existing target keeps its permission bits; a new one gets ``0o666`` minus the umask
  (as :func:`open` would give it); a target that is a symbolic link stays a link (the file
  it points to is replaced);
- a target that is a folder, in a missing folder, or an existing file this user may not
  write is refused with :class:`~smarpod_pin.exceptions.OutputFileError` before anything
  is written (:func:`check_target` runs these checks alone, e.g. before a long rendering);
- an existing target that is not a regular file (``/dev/null``, a FIFO) is written
  straight through: there is nothing to replace atomically;
- the rename itself is made durable (the folder is ``fsync``-ed, where the system allows).

:func:`save_figure` renders a matplotlib figure to bytes, then writes them this way.
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .exceptions import OutputFileError

_umask_lock = threading.Lock()


def check_target(path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` can be written as a file; returns it as a :class:`~pathlib.Path`.

    Raises:
        OutputFileError: ``path`` is a folder, its folder does not exist (or is not a
            folder), or it is an existing file this user may not write.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputFileError(p, "is a folder, not a file")
    real = Path(os.path.realpath(p))
    if not real.parent.is_dir():
        raise OutputFileError(p, f"its folder {str(p.parent)!r} does not exist")
    if real.exists() and not os.access(real, os.W_OK):
        raise OutputFileError(p, "the existing file is not writable")
    return p


def _umask() -> int:
    try:  # Linux: read it, without changing the process-wide value
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _umask_lock:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path.

    Raises:
        OutputFileError: ``path`` is a folder, its folder does not exist, or the write
            failed (the old file, if any, is left as it was).
    """
    shown = check_target(path)
    p = Path(os.path.realpath(shown))  # through a symbolic link: replace the file it names
    try:
        old = p.stat()
    except OSError:
        old = None
    if old is not None and not stat.S_ISREG(old.st_mode):
        return _write_through(shown, p, data)
    try:
        import tempfile  # start-up: with the first file written

        fd, tmp = tempfile.mkstemp(prefix=f".{p.name[:200]}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise OutputFileError(shown, f"cannot write in its folder: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, stat.S_IMODE(old.st_mode) if old is not None else 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            why = exc.strerror or str(exc)
            raise OutputFileError(shown, f"write failed, the old file is left as it was: {why}") from exc
        raise
    _fsync_folder(p.parent)
    return shown


def _write_through(shown: Path, p: Path, data: bytes) -> Path:
    """Write into an existing non-regular file (a device, a FIFO) in place."""
    try:
        with open(p, "wb") as fh:
            fh.write(data)
    except OSError as exc:
        raise OutputFileError(shown, f"write failed: {exc.strerror or exc}") from exc
    return shown


def write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`write_bytes`); returns the path."""
    return write_bytes(path, text.encode(encoding))


def save_figure(fig: Any, path: str | os.PathLike[str], **savefig_kwargs: Any) -> Path:
    """Save a matplotlib figure to ``path`` atomically (see :func:`write_bytes`); returns the path.

    The figure is rendered in memory (``fig.savefig`` into a buffer), in the format named
    by ``savefig_kwargs["format"]`` or else by the file's suffix (``.png``, ``.pdf``,
    ``.svg``...), then written in one go: a failed rendering writes nothing.

    Raises:
        OutputFileError: as :func:`write_bytes`, or the format cannot be told (no suffix) or
            is not one matplotlib writes.
    """
    p = check_target(path)
    fmt = savefig_kwargs.pop("format", None) or p.suffix.lstrip(".").lower()
    if not fmt:
        raise OutputFileError(p, "no file suffix to tell the image format (e.g. .png, .pdf, .svg)")
    canvas = getattr(fig, "canvas", None)
    known = canvas.get_supported_filetypes() if hasattr(canvas, "get_supported_filetypes") else None
    if known is not None and fmt not in known:
        raise OutputFileError(p, f"unknown image format {fmt!r}; known: {', '.join(sorted(known))}")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **savefig_kwargs)
    return write_bytes(p, buf.getvalue())


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """``True`` when ``a`` and ``b`` name the same file (links and relative paths resolved)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
    except OSError:
        pass
    return pa.resolve() == pb.resolve()


def check_output(
    path: str | os.PathLike[str], flag: str, inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """``path`` checked as an output before any work: writable (:func:`check_target`) and
    none of ``inputs`` (the files the same command reads).

    Raises:
        OutputFileError: a folder, a missing folder, a read-only file, or one of the inputs
            (the message names ``flag`` and the input).
    """
    for src in inputs:
        if same_file(path, src):
            raise OutputFileError(path, f"{flag} is {str(src)!r}, one of this command's inputs (a file it "
                                        "reads): not overwritten")
    return check_target(path)
