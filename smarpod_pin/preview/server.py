"""One meshcat server per Python process, started on first use and reused by every preview.

:func:`meshcat.Visualizer` starts a server subprocess (ZMQ for commands, HTTP and
websockets for browsers, both bound to ``127.0.0.1`` only) and keeps the scene
tree there; :meth:`meshcat.Visualizer.static_html` asks that server for the
standalone page. Starting one per preview would leave a process behind each
call, so this module owns a single one:

- :func:`viewer` returns the shared :class:`meshcat.Visualizer`, starting the
  server when none runs (or when the previous one died);
- :func:`close_server` stops it;
- :func:`server_pid` tells which process it is (``None`` when none runs).

Every request waits at most :data:`TIMEOUT` [s] for the server; a server that
does not answer in time is stopped and :class:`~smarpod_pin.exceptions.PreviewError`
is raised, so a call never hangs.

The server never outlives the process that started it:

- on a normal exit (including one by an uncaught ``KeyboardInterrupt``, i.e. SIGINT),
  an :mod:`atexit` handler stops it and reaps it;
- on any other end (SIGTERM, SIGKILL, a crash, :func:`os._exit`), the server stops
  itself: it is started behind a watchdog thread that reads its standard input, whose
  only write end this process holds, and ends the server (``os._exit``) at end of
  file, i.e. as soon as the kernel closes this process's files. This needs no signal
  handler, so the program's own SIGTERM/SIGINT handling is left exactly as it was, and
  it holds on every platform and whatever thread started the server (Linux's
  ``PR_SET_PDEATHSIG`` fires when the *thread* that forked exits, and meshcat's
  launcher takes no ``preexec_fn``; so the server is started here, as meshcat starts
  it, plus the watchdog);
- a child made by :func:`os.fork` forgets the parent's server (and closes its copy
  of the write end): it starts its own on first use, and the parent's server does not
  wait for the child to end.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from typing import IO

import meshcat
import meshcat.visualizer
import zmq

from ..exceptions import PreviewError

TIMEOUT = 30.0
"""Longest wait for one answer of the meshcat server [s]."""

_lock = threading.RLock()
_viewer: meshcat.Visualizer | None = None


def _alive(vis: meshcat.Visualizer | None) -> bool:
    proc = None if vis is None else vis.window.server_proc
    return proc is not None and proc.poll() is None


_SERVER_SCRIPT = """\
import os, runpy, sys, threading
def _watch():
    try:
        while os.read(0, 65536):
            pass
    except OSError:
        pass
    os._exit(0)
threading.Thread(target=_watch, name="parent-watchdog", daemon=True).start()
sys.argv[0] = "meshcat.servers.zmqserver"
runpy.run_module("meshcat.servers.zmqserver", run_name="__main__", alter_sys=True)
"""
"""Runs meshcat's server (as ``python -m meshcat.servers.zmqserver`` would) behind a watchdog
thread that ends the process when its standard input reaches end of file."""


def _spawn() -> tuple[subprocess.Popen[bytes], str, str]:
    """Start the server process as meshcat does, its stdin a pipe only this process writes to.

    Returns the process, its ZMQ address and its web address.
    """
    env = dict(os.environ)
    # As meshcat: its own folder first on the path, so the child imports the same meshcat.
    site = os.path.dirname(os.path.dirname(os.path.abspath(meshcat.__file__)))
    env["PYTHONPATH"] = os.pathsep.join([site, *filter(None, [env.get("PYTHONPATH")])])
    with tempfile.TemporaryFile() as log:  # the child keeps its own handle
        try:
            proc = subprocess.Popen(
                [sys.executable, "-u", "-c", _SERVER_SCRIPT],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=log,  # a file, not a pipe: a long session's log never blocks the server
                env=env,
                start_new_session=True,  # as meshcat: the terminal's Ctrl-C is this process's
            )
        except OSError as exc:
            raise PreviewError(f"could not start the meshcat server: {exc}") from exc
        try:
            zmq_url, web_url = _read_urls(proc, log)
        except BaseException:
            _stop(proc)
            raise
    return proc, zmq_url, web_url


def _read_urls(proc: subprocess.Popen[bytes], log: IO[bytes]) -> tuple[str, str]:
    """Wait (at most :data:`TIMEOUT`) for the ``zmq_url=`` and ``web_url=`` lines the server prints.

    Returns the two addresses.

    Raises:
        PreviewError: the server exited or printed neither within the time (its log is quoted).
    """
    found: dict[str, str] = {}
    done = threading.Event()

    def read() -> None:
        try:
            for raw in proc.stdout or ():
                key, sep, value = raw.decode("utf-8", "replace").strip().partition("=")
                if sep and key in ("zmq_url", "web_url"):
                    found[key] = value
                    if len(found) == 2:
                        break
        except (OSError, ValueError):
            pass
        finally:
            done.set()

    threading.Thread(target=read, name="meshcat-server-start", daemon=True).start()
    if done.wait(TIMEOUT) and len(found) == 2:
        return found["zmq_url"], found["web_url"]
    code = proc.poll()
    if code is None and done.is_set():  # its output closed: it is exiting, give it a moment to be reaped
        with contextlib.suppress(subprocess.TimeoutExpired):
            code = proc.wait(timeout=2.0)
    if code is not None:
        why = f"it exited with code {code}"
    elif done.is_set():
        why = "it closed its output without printing its addresses"
    else:
        why = f"it did not start within {TIMEOUT:g} s"
    _stop(proc)
    log.seek(0)
    tail = log.read()[-2000:].decode("utf-8", "replace").strip()
    raise PreviewError(f"could not start the meshcat server: {why}" + (f"; its log: {tail}" if tail else ""))


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Kill the server process, reap it (waiting at most 5 s) and close its pipes."""
    with contextlib.suppress(OSError, ValueError):
        if proc.stdin is not None:
            proc.stdin.close()  # the watchdog ends the server even if the kill below is lost
    if proc.poll() is None:
        with contextlib.suppress(OSError):
            proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5.0)
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            with contextlib.suppress(OSError):
                pipe.close()


def _start() -> meshcat.Visualizer:
    proc, zmq_url, web_url = _spawn()
    try:
        # The window meshcat.Visualizer() would make, on our process (meshcat's own start
        # would also print the address on stdout; a library call stays quiet).
        window = meshcat.visualizer.ViewerWindow.__new__(meshcat.visualizer.ViewerWindow)
        window.server_proc = proc
        window.zmq_url = zmq_url
        window.web_url = web_url
        window.connect_zmq()
        vis = meshcat.Visualizer(window=window)
        sock = window.zmq_socket
        sock.setsockopt(zmq.RCVTIMEO, int(TIMEOUT * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(TIMEOUT * 1000))
        sock.setsockopt(zmq.LINGER, 0)
    except zmq.ZMQError as exc:
        _stop(proc)
        raise PreviewError(f"could not connect to the meshcat server: {exc}") from exc
    except BaseException:
        _stop(proc)
        raise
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
    """Stop the shared meshcat server, if one runs, and reap it (idempotent).

    Guaranteed to return within a few seconds: the process is killed, not asked to stop.
    """
    global _viewer
    with _lock:
        vis, _viewer = _viewer, None
        if vis is None:
            return
        window = vis.window
        window.zmq_socket.close(linger=0)
        if window.server_proc is not None:
            _stop(window.server_proc)


def _close_at_exit() -> None:
    """:mod:`atexit` handler: stop the server even if another thread still holds the lock."""
    if _lock.acquire(timeout=5.0):
        try:
            close_server()
        finally:
            _lock.release()
        return
    vis = _viewer  # a thread is stuck in a request: stop the server under it
    if vis is not None and vis.window.server_proc is not None:
        _stop(vis.window.server_proc)


def _forget_in_child() -> None:
    """After :func:`os.fork`, in the child: drop the parent's server and lock.

    The child closes its copy of the watchdog pipe (so the parent's server ends with the
    parent, not with the last child) and never talks to, nor kills, the parent's server.
    """
    global _lock, _viewer
    _lock = threading.RLock()
    vis, _viewer = _viewer, None
    proc = None if vis is None else vis.window.server_proc
    if proc is not None and proc.stdin is not None:
        with contextlib.suppress(OSError, ValueError):
            proc.stdin.close()
    _forked_off.append(vis)  # never closed here: its socket and process are the parent's


_forked_off: list[meshcat.Visualizer | None] = []
atexit.register(_close_at_exit)
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)
