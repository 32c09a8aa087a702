"""``smarpod-pin serve`` as a process: its first line, a session over loopback, SIGINT and SIGTERM.

Each test starts the command (``python -m smarpod_pin serve --port 0``), reads the port from
its first stdout line, talks to it over loopback and ends it by a signal, then checks the exit
status, that the process is gone and that its port is free. Every wait is bounded.
"""

from __future__ import annotations

import os
import queue
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from tcp_client import Client, listen_on

STARTUP = 120.0  # [s] imports and the first robot on a loaded machine
EXIT = 60.0  # [s] a clean stop

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


class Serve:
    """``smarpod-pin serve ARGS`` in a child process, its stdout read line by line in a thread."""

    def __init__(self, *args: str, cwd: Path, config: Path | None = None) -> None:
        env = {k: v for k, v in os.environ.items() if k != "SMARPOD_PIN_CONFIG"}
        if config is not None:
            env["SMARPOD_PIN_CONFIG"] = str(config)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "smarpod_pin", "serve", *args], cwd=cwd, env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def first_line(self) -> str:
        try:
            line = self.lines.get(timeout=STARTUP)
        except queue.Empty:
            self.kill()
            raise AssertionError(f"no first line within {STARTUP} s") from None
        if line is None:
            raise AssertionError(f"exited {self.proc.wait(EXIT)} without a line: {self.stderr()}")
        return line.rstrip("\n")

    def address(self) -> tuple[str, int]:
        line = self.first_line()
        assert line.startswith("listening on 127.0.0.1:"), line
        return "127.0.0.1", int(line.rsplit(":", 1)[1])

    def stderr(self) -> str:
        assert self.proc.stderr is not None
        return self.proc.stderr.read()

    def end(self, sig: signal.Signals) -> int:
        self.proc.send_signal(sig)
        return self.proc.wait(EXIT)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(EXIT)


def _gone_and_port_free(serve: Serve, port: int) -> None:
    assert serve.proc.poll() is not None
    with pytest.raises(ProcessLookupError):
        os.kill(serve.proc.pid, 0)  # reaped: nothing of it left running
    listen_on(port)


@pytest.fixture
def config(tmp_path) -> Path:
    path = tmp_path / "serve.toml"
    path.write_text('schema = 1\n[defaults]\ntime_scale = 0.01\n[locators."usb:ix:0"]\nmodel = 10001\n')
    return path


def test_a_session_then_sigint(tmp_path, config):
    serve = Serve("--port", "0", "--config", str(config), cwd=tmp_path)
    try:
        address = serve.address()
        with Client(address) as c:
            c.send("%set lineend-format 0\n")
            assert c.raw_line() == b"!0\r\n"
            assert c.ask("%set number-format 0") == "!0" and c.ask("%echo 1 2 3") == "1 2 3"
            assert c.ask("%info units", 2)[1] == "  u0: smarpod #0: model 10001, locator usb:ix:0 (active)"
            c.send("ref\n%echo (Reference response)\n")
            assert [c.line(), c.line()] == ["(Reference response)", "!0"]
            assert c.ask("vel 0.000001") == "!0" and c.ask("mov 1m 0 0 0 0 0") == "!0"  # 10 s real
            assert c.ask("mst?") == "2"
        with Client(address) as d:  # the first client dropped mid-move: still served
            assert d.ask("mst?") == "2" and 0.0 < d.numbers("pos?")[0] < 1e-3
            assert d.ask("bogus") == "!8" and d.ask("%echo ok") == "ok"
        assert serve.end(signal.SIGINT) == 130  # the command line's "interrupted", after a clean stop
        err = serve.stderr()
        assert "stopped (SIGINT)" in err and "Traceback" not in err
        _gone_and_port_free(serve, address[1])
    finally:
        serve.kill()


def test_sigterm_during_a_reference(tmp_path):
    serve = Serve("--port", "0", "--time-scale", "1", cwd=tmp_path)  # referencing takes 5 s
    try:
        address = serve.address()
        c = Client(address)
        assert c.ask("%info units", 2)[1] == "  u0: smarpod #0: model 11525, locator sim: (active)"
        c.send("ref\n")
        with Client(address) as d:
            d.wait_status(4)
        assert serve.end(signal.SIGTERM) == 0  # a service's normal stop
        replies = []
        with pytest.raises((ConnectionError, OSError)):  # the server closed the connection
            for _ in range(3):
                replies.append(c.line())
        assert replies in ([], ["!514"])  # the referencing stopped (its reply, if it made it out)
        c.close()
        err = serve.stderr()
        assert "stopped (SIGTERM)" in err and "Traceback" not in err
        _gone_and_port_free(serve, address[1])
    finally:
        serve.kill()


def _fails(tmp_path: Path, *args: str, config: Path | None = None) -> tuple[int, str, str]:
    serve = Serve(*args, cwd=tmp_path, config=config)
    try:
        status = serve.proc.wait(STARTUP)
        out = []
        while (line := serve.lines.get(timeout=EXIT)) is not None:  # the reader ends at end of file
            out.append(line)
        return status, serve.stderr(), "".join(out)
    finally:
        serve.kill()


@pytest.mark.parametrize("how", ["--config", "SMARPOD_PIN_CONFIG"])
def test_a_bad_configuration_is_one_line_and_exit_2(tmp_path, how):
    path = tmp_path / "bad.toml"
    path.write_text("schema = 1\n[defaults]\ntimescale = 0.1\n")
    if how == "--config":
        status, err, out = _fails(tmp_path, "--port", "0", "--config", str(path))
    else:
        status, err, out = _fails(tmp_path, "--port", "0", config=path)
    assert status == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "defaults.timescale" in lines[0]
    assert "did you mean 'time_scale'" in lines[0]


def test_a_remote_host_needs_the_flag(tmp_path):
    status, err, out = _fails(tmp_path, "--host", "0.0.0.0", "--port", "0")
    assert status == 2 and out == "" and "--allow-remote" in err and len(err.strip().splitlines()) == 1


def test_a_taken_port_is_exit_2(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        status, err, out = _fails(tmp_path, "--port", str(s.getsockname()[1]))
    assert status == 2 and out == "" and "address already in use" in err.lower()
