"""A line client of the text protocol for the tests: loopback only, every read bounded by a timeout."""

from __future__ import annotations

import socket
import time

TIMEOUT = 30.0  # [s] longest wait for one reply line (a loaded machine)


def listen_on(port: int) -> None:
    """Listen on loopback ``port`` and close at once: raises (``OSError``) unless the port is free,
    so that a new server may listen on it (``SO_REUSEADDR``, as servers do: closed connections wait)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen()


class Client:
    """One TCP connection; :meth:`ask` sends a line and reads ``n`` reply lines."""

    def __init__(self, address: tuple[str, int], timeout: float = TIMEOUT) -> None:
        assert address[0] in ("127.0.0.1", "::1"), "tests stay on loopback"
        self.sock = socket.create_connection(address, timeout=timeout)
        self.buf = b""

    def send(self, data: bytes | str) -> None:
        self.sock.sendall(data.encode() if isinstance(data, str) else data)

    def raw_line(self) -> bytes:
        """The next reply line with its end (LF or CR LF)."""
        while b"\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError(f"closed by the server; received so far {self.buf!r}")
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        return line + b"\n"

    def line(self) -> str:
        return self.raw_line().decode("ascii").rstrip("\r\n")

    def ask(self, line: str, n: int = 1) -> list[str] | str:
        """Send ``line`` (LF added); the reply line (``n`` = 1) or its ``n`` lines."""
        self.send(line + "\n")
        lines = [self.line() for _ in range(n)]
        return lines[0] if n == 1 else lines

    def numbers(self, line: str) -> list[float]:
        reply = self.ask(line)
        assert isinstance(reply, str) and not reply.startswith("!"), f"{line!r} answered {reply!r}"
        return [float(v) for v in reply.split(" ")]

    def wait_status(self, status: int, timeout: float = TIMEOUT) -> None:
        """Poll ``mst?`` until it reads ``status`` (bounded)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.ask("mst?") == str(status):
                return
            time.sleep(0.005)
        raise AssertionError(f"mst? did not read {status} within {timeout} s")

    def wait_answer(self, line: str, answer: str, timeout: float = TIMEOUT) -> None:
        """Send ``line`` until it is answered ``answer`` (bounded)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.ask(line) == answer:
                return
            time.sleep(0.005)
        raise AssertionError(f"{line!r} was not answered {answer!r} within {timeout} s")

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
