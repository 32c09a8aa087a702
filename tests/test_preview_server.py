"""No meshcat server outlives the process that started it.

Each test runs a real process that renders a preview (which starts the process's meshcat
server) and prints the server's PID, then ends it one way (normal exit, SIGTERM, SIGINT,
SIGKILL, with a forked child still alive), and checks that the server is gone (or a zombie)
within a few seconds, and that the process ended with its usual status.
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from smarpod_pin.exceptions import PreviewError
from smarpod_pin.preview import close_server, server, server_pid

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")

STARTUP = 120.0  # [s] import, assembly, server start and first page in the child
GONE_WITHIN = 5.0  # [s]

_CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    # the usual dispositions, whatever this test runner inherited
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from smarpod_pin import SmarPod
    from smarpod_pin.preview import server_pid
    SmarPod.nominal().preview().html()
    line = str(server_pid())
    if sys.argv[1] == "fork":
        kid = os.fork()
        if kid == 0:  # a forked child that outlives its parent
            time.sleep(60)
            os._exit(0)
        line += f" {kid}"
    print(line, flush=True)
    if sys.argv[1] == "exit":
        sys.exit(0)
    time.sleep(60)
    sys.exit(7)  # not reached: the test signals first
    """
)


def _state(pid: int) -> str:
    """The process's state letter (``"Z"`` for a zombie), or ``"gone"``."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return "gone"
    except PermissionError:
        pass
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "gone"
    for line in status.splitlines():
        if line.startswith("State:"):
            return line.split()[1]
    return "?"


def _ended(pid: int) -> bool:
    return _state(pid) in ("gone", "Z", "X")


def _wait_gone(pid: int, timeout: float) -> float | None:
    """Seconds until ``pid`` ended (gone or zombie), or ``None`` if still running after ``timeout``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if _ended(pid):
            return time.monotonic() - t0
        time.sleep(0.01)
    return None


def _first_line(proc: subprocess.Popen[str], timeout: float) -> str:
    q: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: q.put(proc.stdout.readline() if proc.stdout else ""), daemon=True).start()
    try:
        return q.get(timeout=timeout)
    except queue.Empty:
        pytest.fail(f"the child printed nothing within {timeout:g} s")


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize(
    ("how", "sig", "code"),
    [
        ("exit", None, 0),
        ("wait", signal.SIGTERM, -signal.SIGTERM),
        ("wait", signal.SIGINT, -signal.SIGINT),  # KeyboardInterrupt, then Python's exit by SIGINT
        ("wait", signal.SIGKILL, -signal.SIGKILL),
        ("fork", signal.SIGTERM, -signal.SIGTERM),
    ],
    ids=["exit", "SIGTERM", "SIGINT", "SIGKILL", "SIGTERM-with-forked-child"],
)
def test_server_ends_with_its_process(how, sig, code):
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, how],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    pids: list[int] = []
    try:
        line = _first_line(proc, STARTUP)
        if not line.strip():
            proc.wait(timeout=30)
            pytest.fail(f"the child printed no PID; its stderr: {proc.stderr.read() if proc.stderr else ''}")
        pids = [int(w) for w in line.split()]
        srv = pids[0]
        if sig is not None:
            assert not _ended(srv), "the server must run while its process runs"
            proc.send_signal(sig)
        assert proc.wait(timeout=30) == code
        took = _wait_gone(srv, GONE_WITHIN)
        assert took is not None, f"server {srv} still {_state(srv)} {GONE_WITHIN:g} s after its process"
        for kid in pids[1:]:  # the forked child still runs: it did not keep the server alive
            assert not _ended(kid)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        for pid in pids:
            _kill(pid)
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()


def test_signal_handlers_are_left_alone(robot):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        robot.preview().html()
        assert server_pid() is not None
        assert {s: signal.getsignal(s) for s in before} == before
    finally:
        close_server()


def test_close_server_reaps_it(robot):
    try:
        robot.preview().html()
        pid = server_pid()
        assert pid is not None and not _ended(pid)
        close_server()
        assert server_pid() is None and _state(pid) == "gone"  # killed and reaped, no zombie
    finally:
        close_server()


@pytest.mark.parametrize(("executable", "needle"), [("/nonexistent/python", "could not start"),
                                                     ("/bin/false", "exited with code 1")])
def test_server_that_cannot_start_is_a_preview_error(robot, monkeypatch, executable, needle):
    if not Path(executable).exists() and executable != "/nonexistent/python":
        pytest.skip(f"no {executable}")
    close_server()
    monkeypatch.setattr(server.sys, "executable", executable)
    try:
        with pytest.raises(PreviewError, match=needle):
            robot.preview().html()
        assert server_pid() is None
    finally:
        monkeypatch.undo()
        close_server()
