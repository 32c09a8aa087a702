"""``smarpod-pin serve``: the controller's text protocol over TCP, on the virtual devices.

An :mod:`asyncio` server (the standard library, no other dependency) answers the text protocol
of :mod:`smarpod_pin.virtual.text_protocol` for any number of clients at once:

- **Units.** At start the server opens one device per locator of ``FindSystems`` (``"sim:"``
  without a configuration file; the file's ``[locators]`` in their order with one): ``u0``,
  ``u1``..., each with its configured model code (else
  :data:`~smarpod_pin.virtual.VIRTUAL_MODEL`). Every connection starts on ``u0``
  (``%unit N`` selects another). All connections share the devices, as on the hardware: what
  one moves, the others read (its pose, its status), a ``stop`` from one stops the move of
  another.
- **Threads.** The event loop answers the quick commands itself; ``mov`` and ``rea?`` (a path
  or reachability check, milliseconds) and ``ref`` / ``cal`` (seconds, answered when done while
  the connection is served meanwhile) run on a pool of worker threads, so that other clients
  keep being answered.
- **Connections.** A client that drops (even mid-move, even while its ``ref`` runs) leaves
  the server serving and the device doing what it was told: the move goes on to its end.
  Bytes that are not ASCII, a line over :data:`~smarpod_pin.virtual.text_protocol.MAX_LINE`
  characters, or an unknown command are answered ``!N`` and the connection stays open.
- **Stopping.** SIGINT or SIGTERM (:func:`run`) ends it cleanly: it stops listening, closes the
  connections, closes the devices (a ``ref`` under way ends ``STOPPED``), joins its worker
  threads and releases the port; the exit status is 130 after SIGINT (the command line's
  "interrupted"), 0 after SIGTERM (a service's normal stop).
- **No authentication**, as the protocol has none: the server listens on the loopback
  interface (``127.0.0.1``) unless ``--host`` names another address *and* ``--allow-remote``
  is given, and then warns on stderr (:func:`check_host`).

:class:`ServerThread` runs a server on its own event loop in a thread (tests, benchmarks).
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import re
import signal
import socket
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import IO, Any

from ..exceptions import InvalidInputError
from . import registry, smarpod
from .codes import Refusal
from .text_protocol import DEFAULT_PORT, MAX_LINE, Call, Session, Unit, encode, prepare

#: Worker threads for the commands that take time (``mov``, ``rea?``, ``ref``, ``cal``); at least
#: two per unit.
WORKERS: int = 8
#: Longest wait [s] for the connections and the workers to end when the server stops.
SHUTDOWN_TIMEOUT: float = 30.0
#: Address the server listens on by default (loopback only).
DEFAULT_HOST: str = "127.0.0.1"

_EOL = re.compile(rb"[\r\n]")


def check_host(host: str, allow_remote: bool) -> str | None:
    """Check that the server may listen on ``host``; a warning to print, or ``None``.

    Loopback addresses (``127.0.0.1``, ``::1``, ``localhost``) are always allowed. Any other
    (``0.0.0.0``, ``""``, a network address) only with ``allow_remote``, and with a warning:
    the protocol has no authentication.

    Raises:
        InvalidInputError: a non-loopback host without ``allow_remote``, or a host that does
            not resolve.
    """
    if host:
        try:
            infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
        except (socket.gaierror, UnicodeError) as exc:
            raise InvalidInputError(f"--host {host!r} does not resolve: {exc}") from None
        if all(ipaddress.ip_address(info[4][0].split("%")[0]).is_loopback for info in infos):
            return None
    shown = host or "every interface"
    if not allow_remote:
        raise InvalidInputError(
            f"--host {shown!r} is not a loopback address: the protocol has no authentication, so "
            "anyone who reaches the port could move the device; add --allow-remote to listen there anyway")
    return (f"warning: listening on {shown} without authentication (the protocol has none): anyone who "
            "reaches this port can move the virtual SmarPod")


def open_units() -> list[Unit]:
    """Open one device per locator of ``FindSystems``, in order (``u0``, ``u1``...).

    Raises:
        smarpod_pin.virtual.smarpod.Error: a locator that does not open (its devices already
            opened are closed).
    """
    units: list[Unit] = []
    try:
        for locator in smarpod.FindSystems().splitlines():
            try:
                model = registry.model_for(locator)
            except Refusal as r:
                raise smarpod.Error("Open", r.code, r.message) from None
            units.append(Unit(len(units), locator, model, smarpod.Open(model, locator)))
    except BaseException:
        close_units(units)
        raise
    return units


def close_units(units: Sequence[Unit]) -> None:
    """Close the units' devices (what is under way stops; a waiting call ends ``STOPPED``)."""
    for u in units:
        with contextlib.suppress(smarpod.Error):
            smarpod.Close(u.handle)


def address_text(host: str, port: int) -> str:
    """``HOST:PORT`` (``[HOST]:PORT`` for an IPv6 address)."""
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


class Server:
    """The text-protocol server on the running event loop (:meth:`start`, :meth:`aclose`).

    Opens its units when made (:func:`open_units`) and closes them in :meth:`aclose`.

    Raises:
        smarpod_pin.virtual.smarpod.Error: a unit does not open (a bad configuration file).
    """

    def __init__(self) -> None:
        self._units = open_units()
        workers = max(WORKERS, 2 * len(self._units))
        self._pool = ThreadPoolExecutor(workers, thread_name_prefix="smarpod-serve")
        self._server: asyncio.Server | None = None
        self._tasks: set[asyncio.Task[Any]] = set()
        self._writers: set[asyncio.StreamWriter] = set()
        self._t0 = time.monotonic()
        self._host = ""
        self._bytes_in = self._bytes_out = self._connections = 0
        self._closed = False

    # -- what the protocol asks (text_protocol.Host) --------------------------------------------
    @property
    def units(self) -> Sequence[Unit]:
        """The units (``u0`` first)."""
        return self._units

    def status_lines(self, session: Session) -> list[str]:
        """The ``%info status`` block: uptime, network counts since the start, the addresses."""
        up = int(time.monotonic() - self._t0)
        days, rest = divmod(up, 86400)
        hours, seconds = divmod(rest, 3600)
        return ["Status: ready", f"System Time: {days}d:{hours}h:{seconds}s", "Temperature: 0.00",
                "CPU Load: 0.00",
                f"Network IO: ok ({self._bytes_in} bytes read, {self._bytes_out} bytes written, "
                f"{self._connections} connections)",
                f"IP address: {self._host}", f"Connected network client: {session.peer}",
                "Serial IO: ok (0 bytes read, 0 bytes written)", "Low-Level: 0"]

    # -- life ------------------------------------------------------------------------------------
    async def start(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> tuple[str, int]:
        """Listen on ``host:port`` (``port`` 0: a free one); the first address listened on.

        Raises:
            OSError: the port is taken, the address cannot be bound.
        """
        self._server = await asyncio.start_server(self._client, host or None, port)
        name = self._server.sockets[0].getsockname()
        self._host = name[0]
        return name[0], name[1]

    async def aclose(self) -> None:
        """Stop listening, close the connections and the devices, wait for the workers (bounded)."""
        if self._closed:
            return
        self._closed = True
        if self._server is not None:
            self._server.close()
        for w in list(self._writers):
            w.close()
        close_units(self._units)  # a ref or cal under way ends now (STOPPED)
        if self._tasks:
            await asyncio.wait(list(self._tasks), timeout=SHUTDOWN_TIMEOUT)
        if self._server is not None:
            await self._server.wait_closed()
        self._pool.shutdown(wait=True)

    # -- a connection ----------------------------------------------------------------------------
    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._tasks.add(task)
        self._writers.add(writer)
        self._connections += 1
        peer = writer.get_extra_info("peername")
        session = Session(peer=str(peer[0]) if peer else "")
        buf = bytearray()
        dropping = False  # inside a line over MAX_LINE, already answered
        try:
            while not self._closed:
                data = await reader.read(65536)
                if not data:
                    break
                self._bytes_in += len(data)
                buf += data
                while True:
                    m = _EOL.search(buf)
                    if m is None:
                        if len(buf) > MAX_LINE:
                            if not dropping:
                                await self._reply(writer, session, ["!4"])
                            dropping = True
                            buf.clear()
                        break
                    line = bytes(buf[:m.start()])
                    del buf[:m.end()]
                    if dropping:  # the end of the over-long line
                        dropping = False
                        continue
                    if len(line) > MAX_LINE:
                        await self._reply(writer, session, ["!4"])
                        continue
                    await self._answer(prepare(line.decode("latin-1"), session, self), writer, session)
        except (ConnectionError, OSError):
            pass  # the client went away; the devices carry on
        finally:
            self._writers.discard(writer)
            writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await writer.wait_closed()
            self._tasks.discard(task)

    async def _answer(self, call: Call, writer: asyncio.StreamWriter, session: Session) -> None:
        if call.mode == "deferred":  # answered when done; this connection is served meanwhile
            task = asyncio.create_task(self._later(call, writer, session))
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
            return
        if call.mode == "thread":
            await self._later(call, writer, session)
        else:
            await self._reply(writer, session, call.run())

    async def _later(self, call: Call, writer: asyncio.StreamWriter, session: Session) -> None:
        """Run ``call`` on a worker thread, then reply."""
        lines = await asyncio.get_running_loop().run_in_executor(self._pool, call.run)
        await self._reply(writer, session, lines)

    async def _reply(self, writer: asyncio.StreamWriter, session: Session, lines: list[str]) -> None:
        if not lines or writer.is_closing():
            return
        data = encode(lines, session)
        self._bytes_out += len(data)
        try:
            writer.write(data)
            await writer.drain()
        except (ConnectionError, OSError):
            pass


def run(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, out: IO[str] | None = None,
        err: IO[str] | None = None) -> int:
    """Serve until SIGINT or SIGTERM (main thread); print ``listening on HOST:PORT`` first, flushed.

    Returns:
        The exit status after the clean stop: 130 for SIGINT (the command line's "interrupted"),
        0 for SIGTERM (a service's normal stop).

    Raises:
        smarpod_pin.virtual.smarpod.Error: a unit does not open. OSError: the address cannot be bound.
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    got: list[str] = []

    async def main() -> None:
        loop = asyncio.get_running_loop()
        stop = asyncio.Event()

        def on_signal(sig: signal.Signals) -> None:
            got.append(sig.name)
            stop.set()

        server = Server()
        try:
            bound = await server.start(host, port)
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.add_signal_handler(sig, on_signal, sig)
            print(f"listening on {address_text(*bound)}", file=out, flush=True)
            await stop.wait()
        finally:
            await server.aclose()  # a second signal meanwhile (Ctrl-C twice) only records itself
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        if not got:  # a SIGINT before the handlers were in place: the command line's "interrupted"
            raise
        # else a repeated SIGINT in the instant between the clean stop and the loop's end
    print(f"smarpod-pin serve: stopped ({got[0] if got else 'done'}); devices closed", file=err, flush=True)
    return 130 if got and got[0] == "SIGINT" else 0


class ServerThread:
    """A :class:`Server` on its own event loop in a thread, for tests and benchmarks.

    Use as a context manager; :attr:`address` is ``(host, port)``::

        with ServerThread(port=0) as srv:
            sock = socket.create_connection(srv.address)

    Args:
        host: The address to listen on (loopback by default).
        port: The port (``0``: a free one).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = 0) -> None:
        self._bind = (host, port)
        self._ready = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None
        self.address: tuple[str, int] = (host, port)
        self.units: Sequence[Unit] = ()
        self._thread = threading.Thread(target=self._main, name="smarpod-serve-loop")

    def _main(self) -> None:
        try:
            asyncio.run(self._amain())
        except BaseException as exc:  # reported by __enter__
            self._error = exc
            self._ready.set()

    async def _amain(self) -> None:
        server = Server()
        try:
            self.address = await server.start(*self._bind)
            self.units = server.units
            self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
            self._ready.set()
            await self._stop.wait()
        finally:
            await server.aclose()

    def __enter__(self) -> ServerThread:
        self._thread.start()
        if not self._ready.wait(SHUTDOWN_TIMEOUT * 4):
            self.close()
            raise TimeoutError(f"the server did not start within {SHUTDOWN_TIMEOUT * 4:g} s")
        if self._error is not None:
            self._thread.join(SHUTDOWN_TIMEOUT)
            raise self._error
        return self

    def close(self) -> None:
        """Stop the server and join its thread."""
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(SHUTDOWN_TIMEOUT * 2)

    def __exit__(self, *exc: object) -> None:
        self.close()


def set_up(args: Any) -> str | None:
    """What ``smarpod-pin serve`` does before serving: check the host, use the configuration, apply
    the command line's overrides; the warning to print (a remote host), or ``None``.

    ``args``: ``config`` (a file, else ``SMARPOD_PIN_CONFIG``'s), ``host``, ``allow_remote``,
    ``time_scale``, and the global ``geometry``, ``urdf``, ``scene``: these replace the
    configuration's robot, scene and time scale for every unit
    (:func:`smarpod_pin.virtual.configure`; a robot given without a scene has none).

    Raises:
        ConfigFileError: a bad configuration file. InvalidInputError: a host refused
            (:func:`check_host`). GeometryFileError: a bad ``--geometry``, ``--urdf`` or ``--scene``.
    """
    import os

    from ..geometry import Geometry
    from ..robot import SmarPod
    from ..scene import Scene
    from .config import ENV_VAR

    warning = check_host(args.host, args.allow_remote)
    registry.use_config(args.config or os.environ.get(ENV_VAR) or None)  # a bad file: one error line
    robot = scene = None
    if args.geometry is not None or args.urdf is not None:
        geometry = Geometry.nominal() if args.geometry is None else Geometry.from_file(args.geometry)
        robot = SmarPod(geometry, args.urdf)
    if args.scene is not None:
        scene = Scene.from_file(args.scene)
    if robot is not None or scene is not None or args.time_scale is not None:
        for locator in smarpod.FindSystems().splitlines():
            registry.configure(locator, robot=robot, scene=scene, time_scale=args.time_scale)
    return warning


def serve_command(args: Any) -> int:
    """``smarpod-pin serve``: :func:`set_up`, the warning if any, then :func:`run`; the exit status."""
    warning = set_up(args)
    if warning:
        print(f"smarpod-pin serve: {warning}", file=sys.stderr, flush=True)
    return run(args.host, args.port)


__all__ = ["DEFAULT_HOST", "Server", "ServerThread", "address_text", "check_host", "close_units",
           "open_units", "run", "serve_command", "set_up"]
