"""Round trips of ``smarpod-pin serve`` over loopback TCP against the Python calls, in one run.

Run: ``.venv/bin/python benchmarks/bench_server.py`` (``--n N`` round trips per figure,
default 2000). The server runs as a process of its own (``python -m smarpod_pin serve --port 0``,
as a lab runs it; a clock a hundred times faster than real time, so that referencing takes
50 ms); a client socket of this process sends ``pos?`` and ``mst?`` one at a time and waits for
each reply (what an EPICS IOC's poll does). The baselines are ``GetPose`` and ``GetMoveStatus``
of :mod:`smarpod_pin.virtual.smarpod` called in this process on a device of its own, in the
same state (referenced, at rest; and during a move, the pose interpolated). Medians over the
round trips (the best in parentheses). Target: a TCP query under 1 ms on loopback.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _timing import fmt_time, print_rows, samples

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod


class _Line:
    """A blocking line client on loopback (TCP_NODELAY, as the server's side)."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=30)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = b""

    def ask(self, line: str) -> str:
        self.sock.sendall(line.encode() + b"\n")
        while b"\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            self.buf += chunk
        reply, _, self.buf = self.buf.partition(b"\n")
        return reply.decode().rstrip("\r")


def _start() -> tuple[subprocess.Popen, int]:
    env = {k: v for k, v in os.environ.items() if k != "SMARPOD_PIN_CONFIG"}
    cmd = [sys.executable, "-m", "smarpod_pin", "serve", "--port", "0", "--time-scale", "0.01"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            text=True, env=env)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # the first line: listening on HOST:PORT
    if not line.startswith("listening on "):
        proc.kill()
        raise RuntimeError(f"smarpod-pin serve did not start: {line!r}")
    return proc, int(line.strip().rsplit(":", 1)[1])


def measure(n: int = 2000) -> dict[str, tuple[float, float, float, float]]:
    """``{case: (tcp median, tcp best, python median, python best)}`` [s] for pos?/mst?, at rest
    and moving."""
    virtual.configure("sim:bench", time_scale=0.01)
    h = smarpod.Open(1, "sim:bench")
    smarpod.FindReferenceMarks(h)
    proc, port = _start()
    out: dict[str, tuple[float, float, float, float]] = {}
    try:
        c = _Line(port)
        assert c.ask("ref") == "!0"
        for state in ("at rest", "moving"):
            if state == "moving":  # 1 mm at 1 um/s: 1000 virtual s, 10 s real, longer than the runs
                assert c.ask("vel 0.000001") == "!0" and c.ask("mov 1m 0 0 0 0 0") == "!0"
                smarpod.SetSpeed(h, 1, 1e-6)
                smarpod.Move(h, smarpod.Pose(1e-3, 0, 0, 0, 0, 0), 0, False)
            calls = (("pos?", lambda: smarpod.GetPose(h)), ("mst?", lambda: smarpod.GetMoveStatus(h)))
            for query, call in calls:
                for _ in range(50):  # warm both
                    c.ask(query)
                    call()
                tcp = samples(lambda q=query: c.ask(q), n)
                py = samples(call, n)
                out[f"{query} {state}"] = (statistics.median(tcp), min(tcp), statistics.median(py), min(py))
            if state == "moving":
                assert c.ask("mst?") == "2" and smarpod.GetMoveStatus(h) == 2  # measured mid-move
        c.sock.close()
    finally:
        proc.terminate()
        proc.wait(60)
        smarpod.Close(h)
        virtual.unconfigure("sim:bench")
    return out


def results(n: int = 2000) -> list[dict[str, object]]:
    """Rows of the performance table."""
    rows = []
    for case, (tcp, tcp_best, py, _) in measure(n).items():
        query, state = case.split(" ", 1)
        call = "GetPose" if query == "pos?" else "GetMoveStatus"
        rows.append({
            "what": f"`{query}` over loopback TCP, `smarpod-pin serve` ({state}), median round trip",
            "figure": f"{fmt_time(tcp)} (best {fmt_time(tcp_best)})",
            "baseline": f"`smarpod.{call}` Python call {fmt_time(py)}",
            "ratio": f"{tcp / py:.0f}x", "target": "< 1 ms", "ok": tcp < 1e-3,
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="round trips per figure (default 2000)")
    args = parser.parse_args()
    print_rows(results(args.n))


if __name__ == "__main__":
    main()
