"""One meshcat server per Python process, started on first use and reused by every preview.

:func:`meshcat.Visualizer` starts a server subprocess (ZMQ for commands, HTTP and
websockets for browsers, both bound to ``127.0.0.1`` only) and keeps the scene
tree there; :meth:`meshcat.Visualizer.static_html` asks that server for the
standalone page. Starting one per preview would leave a process behind each
call, so this module owns a single one:

- :func:`viewer` returns the shared :class:`meshcat.Visualizer`, starting the
  server when none runs (or when the previous one died);
- :func:`close_server` stops it (it also stops when the interpreter exits);
- :func:`server_pid` tells which process it is (``None`` when none runs).

Every request waits at most :data:`TIMEOUT` [s] for the server; a server that
does not answer in time is stopped and :class:`~smarpod_pin.exceptions.PreviewError`
is raised, so a call never hangs.
"""

from __future__ import annotations

import contextlib
import io
import threading
from collections.abc import Iterator

import meshcat
import zmq

from ..exceptions import PreviewError

TIMEOUT = 30.0
"""Longest wait for one answer of the meshcat server [s]."""

_lock = threading.RLock()
_viewer: meshcat.Visualizer | None = None


def _alive(vis: meshcat.Visualizer | None) -> bool:
    proc = None if vis is None else vis.window.server_proc
    return proc is not None and proc.poll() is None


def _start() -> meshcat.Visualizer:
    try:
        # meshcat prints the server's address on stdout; a library call stays quiet.
        with contextlib.redirect_stdout(io.StringIO()):
            vis = meshcat.Visualizer()
    except (RuntimeError, OSError, zmq.ZMQError) as exc:
        raise PreviewError(f"could not start the meshcat server: {exc}") from exc
    sock = vis.window.zmq_socket
    sock.setsockopt(zmq.RCVTIMEO, int(TIMEOUT * 1000))
    sock.setsockopt(zmq.SNDTIMEO, int(TIMEOUT * 1000))
    sock.setsockopt(zmq.LINGER, 0)
    return vis


def viewer() -> meshcat.Visualizer:
    """The shared :class:`meshcat.Visualizer` (root path ``/meshcat``), started if needed.

    Raises:
        PreviewError: the server could not be started.
    """
    global _viewer
    with _lock:
        if not _alive(_viewer):
            close_server()
            _viewer = _start()
        return _viewer


@contextlib.contextmanager
def session() -> Iterator[meshcat.Visualizer]:
    """Hold the shared viewer for one scene: lock it, reset its scene tree, yield it.

    A server that fails to answer within :data:`TIMEOUT` is stopped (the next call
    starts a new one) and the failure is raised as :class:`PreviewError`.
    """
    with _lock:
        vis = viewer()
        try:
            reset(vis)
            yield vis
        except zmq.ZMQError as exc:
            close_server()
            raise PreviewError(
                f"the meshcat server did not answer within {TIMEOUT:g} s ({exc}); it was stopped"
            ) from exc


def reset(vis: meshcat.Visualizer) -> None:
    """Empty the server's whole scene tree (objects, camera and background properties, animation).

    ``vis.delete()`` only deletes ``/meshcat``; deleting the root path ``/``
    makes the server start a new tree, so nothing of an earlier preview leaks
    into the next page.
    """
    meshcat.Visualizer.view_into(vis.window, meshcat.path.Path(())).delete()


def server_pid() -> int | None:
    """Process id of the running meshcat server, or ``None``."""
    with _lock:
        return _viewer.window.server_proc.pid if _alive(_viewer) else None


def close_server() -> None:
    """Stop the shared meshcat server, if one runs (idempotent)."""
    global _viewer
    with _lock:
        vis, _viewer = _viewer, None
        if vis is None:
            return
        window = vis.window
        window.zmq_socket.close(linger=0)
        proc = window.server_proc
        if proc is not None:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            for pipe in (proc.stdout, proc.stderr):
                if pipe is not None:
                    pipe.close()
