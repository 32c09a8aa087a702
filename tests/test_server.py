"""``smarpod-pin serve``'s protocol over real loopback sockets, the server in a thread of this process.

The server runs on its own event loop (``ServerThread``, port 0: a free one); clients are plain
sockets. Its devices are the same as the Python interface's, so a reply is compared with the
Python call on the unit's handle in the same instant. Clocks run fast (``time_scale`` 0.01: the
5 s referencing takes 50 ms) unless a test needs a move to last; every wait is bounded.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from tcp_client import TIMEOUT, Client, listen_on

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin.exceptions import InvalidInputError
from smarpod_pin.virtual.codes import STATUS_INFO, ErrorCode
from smarpod_pin.virtual.server import ServerThread, check_host
from smarpod_pin.virtual.text_protocol import format_number, parse_integer, parse_number

FIELDS = ("positionX", "positionY", "positionZ", "rotationX", "rotationY", "rotationZ")


@pytest.fixture(autouse=True)
def _clean():
    virtual.unconfigure()
    virtual.use_config(None)
    yield
    virtual.unconfigure()
    virtual.use_config(None)


def _config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "serve.toml"
    path.write_text("schema = 1\n" + text)
    virtual.use_config(path)
    return path


@pytest.fixture
def fast(tmp_path):
    """A server with one unit ("sim:"), its clock a hundred times faster than real time."""
    _config(tmp_path, "[defaults]\ntime_scale = 0.01\n")
    with ServerThread() as srv:
        yield srv


def _pose(h: int) -> list[float]:
    p = smarpod.GetPose(h)
    return [getattr(p, f) for f in FIELDS]


def _referenced(c: Client) -> None:
    assert c.ask("ref") == "!0"


# -- the EPICS StreamDevice start-up exchange -------------------------------------------------------
def test_the_epics_start_up_exchange_and_its_line_ends(fast):
    with Client(fast.address) as c:
        c.send("%echo before\n")
        assert c.raw_line() == b"before\n"  # LF until the client asks for CR LF
        c.send("%set lineend-format 0\n")
        assert c.raw_line() == b"!0\r\n"
        c.send("%set number-format 0\n")
        assert c.raw_line() == b"!0\r\n"
        c.send("%echo 1.5 -2 3e-05\n")  # the IOC's synchronisation: its values sent back as sent
        assert c.raw_line() == b"1.5 -2 3e-05\r\n"
        c.send("%echo (Reference response)\r\n")  # CR LF from the client too
        assert c.raw_line() == b"(Reference response)\r\n"
        c.send("%set lineend-format 1\n")
        assert c.raw_line() == b"!0\n"
        c.send("%set number-format 1\n%set lineend-format 2\n%set colour 0\n")  # not documented: refused
        assert [c.raw_line() for _ in range(3)] == [b"!4\n"] * 3


def test_reference_as_the_epics_protocol_sends_it(fast):
    """``ref`` then ``%echo (Reference response)``: the echo first, ``!0`` when referencing ends."""
    with Client(fast.address) as c:
        h = fast.units[0].handle
        assert c.ask("pos?") == f"!{ErrorCode.NOT_REFERENCED:d}" and c.ask("ref?") == "0"
        c.send("ref\n%echo (Reference response)\n")
        assert c.line() == "(Reference response)"  # answered while the referencing runs
        assert c.line() == "!0"
        assert c.ask("ref?") == "1" and smarpod.IsReferenced(h)
        assert c.numbers("pos?") == [0.0] * 6 == _pose(h)
        assert c.ask("cal") == "!0" and virtual.device(h).calibrated


def test_moves_in_millimetres_and_replies_equal_the_python_calls(fast):
    with Client(fast.address) as c:
        h = fast.units[0].handle
        _referenced(c)
        assert c.ask("mov 1m -0.5m 0.2m 1 -2 3") == "!0"  # answered at once; poll mst?
        c.wait_status(0)
        got = c.numbers("pos?")
        assert got == _pose(h)  # the same floats: repr reads back to the same double
        target = [1e-3, -0.5e-3, 0.2e-3, 1.0, -2.0, 3.0]
        assert got == pytest.approx(target, abs=1e-12)  # the arrival pose, to the deg-rad round trips
        assert c.ask("rea? 7m 0 0 0 0 0") == "0" and c.ask("rea? 0.001 0 0 0 0 0") == "1"
        assert c.ask("rea? 7m 0 0 0 0 0") == str(int(smarpod.IsPoseReachable(h, smarpod.Pose(7e-3))))
        assert c.ask("mov 7m 0 0 0 0 0") == f"!{ErrorCode.POSE_UNREACHABLE:d}"
        assert c.numbers("pos?") == got  # a refused move moves nothing


def test_settings_and_their_queries(fast):
    with Client(fast.address) as c:
        h = fast.units[0].handle
        assert c.ask("piv 1m 0 -2.5m") == "!0" and c.numbers("piv?") == [1e-3, 0.0, -2.5e-3]
        assert smarpod.GetPivot(h) == [1e-3, 0.0, -2.5e-3]
        assert c.ask("pvm?") == "0" and c.ask("pvm 1") == "!0" and c.ask("pvm?") == "1"
        assert c.ask("pvm 2") == "!4"
        assert c.ask("sen?") == "1" and c.ask("sen 2") == "!0" and c.ask("sen?") == "2"
        assert c.ask("sen 7") == "!4" and c.ask("sen 1") == "!0"
        assert c.ask("frq?") == "18500" and c.ask("frq 8000.0") == "!0" and c.ask("frq?") == "8000"
        assert c.ask("frq 0") == "!4"
        assert c.ask("vel?") == "0"  # speed control off
        assert c.ask("vel 0.001") == "!0" and c.ask("vel?") == "0.001" and smarpod.GetSpeed(h) == (1, 0.001)
        assert c.ask("vel 0") == "!0" and c.ask("vel?") == "0" and smarpod.GetSpeed(h) == (0, 0.001)
        assert c.ask("acc 2.5") == "!0" and c.ask("acc?") == "2.5" and smarpod.GetAcceleration(h) == (1, 2.5)
        assert c.ask("acc 0") == "!0" and c.ask("acc?") == "0"
        assert c.ask("vel -1") == "!4" and c.ask("vel 1m") == "!4"  # mm only on lengths


def test_codes_info_and_units(fast):
    with Client(fast.address) as c:
        assert c.ask("%code? 551") == STATUS_INFO[ErrorCode.POSE_UNREACHABLE]
        assert c.ask("%code? 12345") == f"!{ErrorCode.INVALID_PARAMETER:d}"  # the header's rule
        version = c.ask("%info version", 4)
        assert version[0] == "Versions:" and version[1].startswith("  SmarAct Embedded Controller ")
        assert version[2].startswith("  MCS library") and version[3] == "  SmarPod library: 1.11.0"
        status = c.ask("%info status", 9)
        assert status[0] == "Status: ready" and status[1].startswith("System Time: ")
        assert status[4].startswith("Network IO: ok (") and status[4].endswith(" connections)")
        assert status[5] == "IP address: 127.0.0.1" and status[6] == "Connected network client: 127.0.0.1"
        assert c.ask("%info units", 2) == ["units:", "  u0: smarpod #0: model 11525, locator sim: (active)"]
        assert c.ask("%unit?") == "0" and c.ask("%unit 1") == "!4"
        assert c.ask("%info bogus") == "!4"


def test_units_are_the_configured_locators(tmp_path):
    _config(tmp_path, '[defaults]\ntime_scale = 0.01\n[locators."usb:ix:0"]\nmodel = 10001\n'
                      '[locators."usb:ix:1"]\n')
    with ServerThread() as srv, Client(srv.address) as a, Client(srv.address) as b:
        assert [u.locator for u in srv.units] == ["usb:ix:0", "usb:ix:1"]
        assert [u.model for u in srv.units] == [10001, virtual.VIRTUAL_MODEL]
        assert b.ask("%unit 1") == "!0" and b.ask("%unit?") == "1" and a.ask("%unit?") == "0"
        assert b.ask("%info units", 3) == ["units:", "  u0: smarpod #0: model 10001, locator usb:ix:0",
                                           "  u1: smarpod #1: model 11525, locator usb:ix:1 (active)"]
        _referenced(b)
        assert b.ask("ref?") == "1" and a.ask("ref?") == "0"  # unit 1 referenced, unit 0 not
        assert smarpod.IsReferenced(srv.units[1].handle) and not smarpod.IsReferenced(srv.units[0].handle)
        b.send("%unit 0\nref\n%unit 1\n")  # a referencing stays on the unit it was sent to
        assert [b.line(), b.line(), b.line()] == ["!0", "!0", "!0"]
        assert a.ask("ref?") == "1" and b.ask("%unit?") == "1"


# -- several clients on one device ----------------------------------------------------------------
def test_what_one_client_moves_the_other_reads(fast):
    h = fast.units[0].handle
    with Client(fast.address) as a, Client(fast.address) as b:
        _referenced(a)
        assert b.ask("ref?") == "1"
        assert a.ask("vel 0.000001") == "!0"  # 1 um/s: 1 mm takes 1000 virtual s, 10 s real
        assert a.ask("mov 1m 0 0 0 0 0") == "!0"
        assert b.ask("mst?") == "2"
        xs = []
        for _ in range(5):
            p = b.numbers("pos?")
            assert 0.0 <= p[0] < 1e-3 and p[1:] == [0.0] * 5  # on the straight path, not there yet
            xs.append(p[0])
            time.sleep(0.02)
        assert xs == sorted(xs) and xs[-1] > xs[0]  # it moves on between the reads
        assert b.ask("stop") == "!0"  # one client stops what the other started
        assert a.ask("mst?") == "0" and a.numbers("pos?") == b.numbers("pos?") == _pose(h)
        assert 0.0 < _pose(h)[0] < 1e-3


def test_a_client_that_drops_mid_move_leaves_the_server_serving(fast):
    h = fast.units[0].handle
    with Client(fast.address) as a:
        _referenced(a)
        assert a.ask("vel 0.0001") == "!0"  # 1 mm: 10 virtual s, 0.1 s real
        a.send("mov 1m 0 0 0 0 0\n")
        assert a.line() == "!0"
    with Client(fast.address) as b:  # the first one has gone; the move goes on to its end
        b.wait_status(0)
        assert b.numbers("pos?") == pytest.approx([1e-3, 0, 0, 0, 0, 0], abs=1e-12)
        assert virtual.device(h).moves[-1].outcome == "arrived"
    def references() -> int:
        return sum(e.kind == "reference" for e in virtual.device(h).events)

    done = references()
    with Client(fast.address) as a:  # a drop without reading the reply, while referencing
        a.send("ref\n")
    with Client(fast.address) as b:  # the referencing may start after this client connects
        end = time.monotonic() + TIMEOUT
        while references() == done and time.monotonic() < end:
            time.sleep(0.005)
        assert references() == done + 1, "the referencing of the client that dropped did not end"
        assert b.ask("ref?") == "1" and b.ask("mst?") == "0" and b.ask("%echo still here") == "still here"


def test_a_reference_holds_up_no_client_and_a_stop_ends_it(tmp_path):
    _config(tmp_path, "[defaults]\ntime_scale = 1.0\n")  # real time: referencing takes 5 s
    with ServerThread() as srv, Client(srv.address) as a, Client(srv.address) as b:
        a.send("ref\n")
        b.wait_status(4)  # referencing, seen by the other client
        assert b.ask("pos?") == f"!{ErrorCode.NOT_REFERENCED:d}" and b.ask("mov 0 0 0 0 0 0") == "!515"
        assert a.ask("%echo meanwhile") == "meanwhile"  # the one referencing is answered too...
        assert b.ask("mst?") == "4"  # ...all while the referencing runs
        assert b.ask("stop") == "!0"
        assert a.line() == f"!{ErrorCode.STOPPED:d}" and a.ask("ref?") == "0" and b.ask("mst?") == "0"


def test_many_clients_at_once(fast):
    errors: list[BaseException] = []

    def poll() -> None:
        try:
            with Client(fast.address) as c:
                for k in range(40):
                    assert c.ask(f"%echo {k}") == str(k)
                    assert c.ask("mst?") == "0"
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=poll) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors and not any(t.is_alive() for t in threads)


# -- bad lines --------------------------------------------------------------------------------------
def test_bad_lines_are_answered_and_the_connection_kept(fast):
    with Client(fast.address) as c:
        _referenced(c)
        bad = {
            "hello": "!8", "POS": "!8", "mov 1 2": "!4", "mov nan 0 0 0 0 0": "!4", "mov inf 0 0 0 0 0": "!4",
            "mov 0x1 0 0 0 0 0": "!4", "mov 1_0 0 0 0 0 0": "!4", "mov 1m 0 0 0 0 1m": "!4",
            "piv 1e400 0 0": "!4", "pos? 3": "!4", "%unit 5": "!4", "%unit -1": "!4", "%code? x": "!4",
            "frq 1.5": "!4", "%set lineend-format": "!4", "stop now": "!4",
        }
        for line, reply in bad.items():
            assert c.ask(line) == reply, line
        c.send(b"mov \xe9 0 0 0 0 0\n")  # not ASCII
        assert c.line() == "!4"
        c.send(b"\x00\x01\n")
        assert c.line() == "!8"
        c.send(b"%echo " + b"x" * 5000 + b"\n")  # over-long: one reply, the rest of the line dropped
        assert c.line() == "!4"
        c.send("\n\r\n   \n%echo after blank lines\n")  # blank lines get no reply
        assert c.line() == "after blank lines"
        assert c.ask("POS?") == "0 0 0 0 0 0"  # command words regardless of case
        assert c.ask("\tmst? ") == "0"


# -- the server's life -------------------------------------------------------------------------------
def test_closing_the_server_closes_its_devices_threads_and_port(tmp_path):
    _config(tmp_path, "[defaults]\ntime_scale = 1.0\n")  # referencing: 5 s real, stopped at close
    before = set(virtual.handles())
    srv = ServerThread()
    with srv:
        dev = virtual.device(srv.units[0].handle)
        port = srv.address[1]
        c = Client(srv.address)
        c.send("ref\n")
        Client(srv.address).wait_status(4)
    assert dev.closed and not dev.referenced  # the referencing was stopped by the close
    assert [e.detail for e in dev.events if e.kind == "stop"] == ["referencing stopped; Close"]
    replies = []
    with pytest.raises((ConnectionError, OSError)):  # the connection was closed...
        for _ in range(3):
            replies.append(c.line())
    assert replies in ([], ["!514"])  # ...after the stopped referencing's reply, if it made it out
    c.close()
    assert set(virtual.handles()) == before  # the unit's device was closed
    assert not [t for t in threading.enumerate() if t.name.startswith("smarpod-serve")]
    listen_on(port)  # the port is free again: a new server may listen on it


def test_a_bad_configuration_file_fails_to_start(tmp_path, monkeypatch):
    path = tmp_path / "bad.toml"
    path.write_text("schema = 1\n[defaults]\nmodel = -3\n")
    monkeypatch.setenv(virtual.ENV_VAR, str(path))
    before = set(virtual.handles())
    with pytest.raises(smarpod.Error) as ei, ServerThread():
        pass
    assert ei.value.code == ErrorCode.SYSTEM_CONFIGURATION and "defaults.model" in ei.value.message
    assert set(virtual.handles()) == before


def test_hosts(monkeypatch):
    assert check_host("127.0.0.1", False) is None and check_host("localhost", False) is None
    assert check_host("::1", False) is None
    for host in ("0.0.0.0", ""):
        with pytest.raises(InvalidInputError, match="--allow-remote"):
            check_host(host, False)
        assert "without authentication" in check_host(host, True)
    with pytest.raises(InvalidInputError, match="does not resolve"):
        check_host("no-such-host.invalid", True)


# -- numbers ----------------------------------------------------------------------------------------
def test_numbers_read_back_exactly():
    import random

    rng = random.Random(7)
    for _ in range(2000):
        v = rng.uniform(-1, 1) * 10 ** rng.randint(-12, 3)
        assert float(format_number(v)) == v
    assert [format_number(v) for v in (0.0, -0.0, 2.0, 1e-5, 0.001, -0.5, 7, True)] == [
        "0", "0", "2", "1e-05", "0.001", "-0.5", "7", "1"]
    assert parse_number("1.5m", length=True) == 1.5e-3 and parse_number("-.5") == -0.5
    assert parse_number("2E3") == 2000.0 and parse_integer("8000.0") == 8000
    for bad in ("1.5m", "nan", "inf", "1e400", "", "+", "1.2.3", "0x10", " 1"):
        with pytest.raises(Exception) as ei:
            parse_number(bad)
        assert getattr(ei.value, "code", None) == ErrorCode.INVALID_PARAMETER, bad


def test_the_command_line_overrides_every_unit(tmp_path, monkeypatch):
    import argparse

    from smarpod_pin.virtual.server import set_up

    examples = Path(__file__).resolve().parents[1] / "examples"
    path = tmp_path / "two.toml"
    path.write_text('schema = 1\n[defaults]\ntime_scale = 0.5\n[locators."usb:ix:0"]\n[locators."usb:ix:1"]\n'
                    'scene = "none"\n')
    monkeypatch.setenv(virtual.ENV_VAR, str(path))  # read by set_up when --config is not given
    args = argparse.Namespace(config=None, host="127.0.0.1", allow_remote=False, time_scale=0.25,
                              geometry=examples / "calibrated_geometry.toml", urdf=None,
                              scene=examples / "sem_scene.toml")
    assert set_up(args) is None
    with ServerThread() as srv:
        assert [u.locator for u in srv.units] == ["usb:ix:0", "usb:ix:1"]
        for u in srv.units:
            dev = virtual.device(u.handle)
            assert dev.robot.geometry.name == "simulated bench robot, calibrated"
            assert len(dev.scene) == 4 and dev.clock.time_scale == 0.25
    args.geometry = args.scene = args.time_scale = None
    assert set_up(args) is None  # nothing to override: the file's settings
    virtual.unconfigure()
    with ServerThread() as srv:
        assert [virtual.device(u.handle).clock.time_scale for u in srv.units] == [0.5, 0.5]
    args.host = "0.0.0.0"
    with pytest.raises(InvalidInputError):
        set_up(args)
    args.allow_remote = True
    assert "without authentication" in set_up(args)  # the warning the command prints
