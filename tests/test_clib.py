"""``libsmarpod.so.1``: the vendor's C interface answered by the virtual controller, as its clients call it.

- in this process through ctypes the way Odemis calls it (``CDLL(..., RTLD_GLOBAL)``, no
  ``argtypes``, ``byref`` structs, ``c_uint``/``c_double``/``c_ulong`` wrappers), from three
  threads: answers compared with :mod:`smarpod_pin.virtual.smarpod` and the model;
- in a C program compiled here with the system compiler, loading the library by name through
  ``LD_LIBRARY_PATH`` (``dlopen``), with three threads; and the guide's C example, linked with
  ``-lsmarpod``;
- every pointer argument ``NULL``, bad poses, unopened handles, bad locators, small buffers:
  a status each, nothing changed on the device;
- ``smarpod-pin virtual-lib``: cached per version and interpreter, concurrent builds, no compiler.

Everything is skipped, with its reason, where no C compiler exists (``.ci/run`` installs one).
Every loop is bounded and every subprocess has a timeout.
"""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys
import threading
import time
from ctypes import CDLL, RTLD_GLOBAL, Structure, byref, c_char_p, c_double, c_int, c_uint, c_ulong
from pathlib import Path

import numpy as np
import pytest
from conftest import vendor_pose_values, virtual_devices

import smarpod_pin
import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import cbuild
from smarpod_pin.virtual.clib import api, build
from smarpod_pin.virtual.smarpod import ErrorCode, MoveStatus, Pose

ROOT = Path(__file__).resolve().parents[1]
SMARPOD_PIN = Path(sys.executable).with_name("smarpod-pin")
needs_cc = pytest.mark.skipif(cbuild.compiler() is None,
                              reason="no C compiler (cc or gcc): .ci/run installs Debian's gcc")


class SmarpodPose(Structure):
    """The pose struct as a ctypes client declares it (six doubles: m, m, m, deg, deg, deg)."""

    _fields_ = [(n, c_double) for n in ("positionX", "positionY", "positionZ", "rotationX", "rotationY",
                                        "rotationZ")]


@pytest.fixture(scope="module")
def lib_dir() -> Path:
    if cbuild.compiler() is None:
        pytest.skip("no C compiler (cc or gcc): .ci/run installs Debian's gcc")
    return build.build_library()  # the session's cache (conftest): the build the docs load too


@pytest.fixture(scope="module")
def lib(lib_dir):
    return CDLL(str(lib_dir / build.SONAME), RTLD_GLOBAL)  # as Odemis does: no argtypes


@pytest.fixture(autouse=True)
def _clean():
    """Every test starts with no configured locator and leaves none (nor an open handle)."""
    yield from virtual_devices()


def _open(lib, locator: bytes = b"sim:") -> c_uint:
    h = c_uint()
    assert lib.Smarpod_Open(byref(h), c_ulong(10001), c_char_p(locator), c_char_p(b"")) == 0
    return h


def _ready(lib, time_scale: float = 0.0) -> c_uint:
    h = _open(lib)
    assert lib.Smarpod_FindReferenceMarks(h) == 0  # the clock on demand: no real wait
    virtual.clock(h.value).time_scale = time_scale
    return h


def _env(lib_dir: Path) -> dict:
    env = dict(os.environ)
    old = env.get("LD_LIBRARY_PATH")
    env["LD_LIBRARY_PATH"] = f"{lib_dir}:{old}" if old else str(lib_dir)
    return env


# -- the interface -----------------------------------------------------------------------------
def test_every_function_of_the_header_is_exported(lib, lib_dir):
    for f in api.FUNCTIONS:
        assert hasattr(lib, f.name), f.name
    assert len(api.FUNCTIONS) == 44 and sum(f.deprecated for f in api.FUNCTIONS) == 3
    header = (lib_dir / build.HEADER).read_text()
    for f in api.FUNCTIONS:
        assert f"SMARPOD_API {f.prototype()};" in header
    defines = dict(re.findall(r"^#define (SMARPOD_\w+)\s+(\d+)$", header, re.M))
    for code in ErrorCode:
        name = "SMARPOD_OK" if code == 0 else f"SMARPOD_{code.name}_ERROR"
        assert int(defines[name]) == code
    assert int(defines["SMARPOD_QUERYBUFFER_SIZE_ERROR"]) == 10
    assert int(defines["SMARPOD_STOPPED_ERROR"]) == 514
    assert int(defines["SMARPOD_MOVING"]) == MoveStatus.MOVING
    assert int(defines["SMARPOD_HOLDTIME_INFINITE"]) == 60000


@pytest.mark.parametrize("compiler", ["cc", "c++"])
def test_the_header_compiles_in_c_and_cpp_with_every_prototype(lib_dir, tmp_path, compiler):
    if compiler == "c++" and subprocess.run(["which", "c++"], capture_output=True).returncode != 0:
        pytest.skip("no C++ compiler (c++)")
    src = tmp_path / ("check.c" if compiler == "cc" else "check.cpp")
    refs = ",\n".join(f"    (void *){f.name}" for f in api.FUNCTIONS)
    src.write_text('#include "SmarPod.h"\n#include <stdio.h>\nint main(void) {\n'
                   f"    void *all[] = {{\n{refs}\n    }};\n"
                   '    printf("%d %d\\n", (int)(sizeof(all) / sizeof(all[0])), (int)sizeof(Smarpod_Pose));\n'
                   "    return 0;\n}\n")
    exe = tmp_path / "check"
    subprocess.run([compiler, "-Wall", "-Werror", f"-I{lib_dir}", str(src), "-o", str(exe), f"-L{lib_dir}",
                    "-lsmarpod"], check=True, timeout=120)
    out = subprocess.run([str(exe)], env=_env(lib_dir), capture_output=True, text=True, timeout=60,
                         check=True)
    assert out.stdout.split() == [str(len(api.FUNCTIONS)), str(6 * 8)]


def test_answers_are_the_virtual_controllers(lib):
    ma, mi, up = c_uint(), c_uint(), c_uint()
    assert lib.Smarpod_GetDLLVersion(byref(ma), byref(mi), byref(up)) == 0
    assert (ma.value, mi.value, up.value) == smarpod.GetDLLVersion()
    models, n = (c_uint * 8)(), c_uint(8)
    assert lib.Smarpod_GetModels(models, byref(n)) == 0
    assert list(models[: n.value]) == smarpod.GetModels()
    h = _ready(lib)
    dev = virtual.device(h.value)
    assert dev.locator == "sim:" and dev.model_code == 10001
    referenced = c_int(-1)
    assert lib.Smarpod_IsReferenced(h, byref(referenced)) == 0 and referenced.value == 1
    assert lib.Smarpod_Set_ui(h, c_uint(smarpod.Property.PIVOT_MODE), c_uint(smarpod.PivotMode.FIXED)) == 0
    value = c_uint()
    assert lib.Smarpod_Get_ui(h, c_uint(smarpod.Property.PIVOT_MODE), byref(value)) == 0 and value.value == 1
    assert lib.Smarpod_Set_d(h, c_uint(smarpod.Property.POSITIONERS_MIN_SPEED), c_double(1e-6)) == 0
    d = c_double()
    assert lib.Smarpod_Get_d(h, c_uint(smarpod.Property.POSITIONERS_MIN_SPEED), byref(d)) == 0
    assert d.value == 1e-6
    pivot = (c_double * 3)(0.0, 0.0, 1e-3)
    assert lib.Smarpod_SetPivot(h, pivot) == 0
    back = (c_double * 3)()
    assert lib.Smarpod_GetPivot(h, back) == 0 and list(back) == [0.0, 0.0, 1e-3]
    assert lib.Smarpod_SetSpeed(h, c_int(0), c_double(0)) == 0  # Odemis turns speed control off so
    control, speed = c_int(), c_double()
    assert lib.Smarpod_GetSpeed(h, byref(control), byref(speed)) == 0
    assert (control.value, speed.value) == (0, 0.0)
    assert lib.Smarpod_SetAcceleration(h, c_int(0), c_double(0)) == 0
    # reachability is the model's, pose by pose (inside, beyond a travel, a tilt too far)
    robot = dev.robot
    for values in ([0, 0, 0, 0, 0, 0], [1e-3, -1e-3, 0.5e-3, 2, -3, 10], [7e-3, 0, 0, 0, 0, 0],
                   [0, 0, 0, 25, 0, 0], [0, 0, -4e-3, 0, 0, 0]):
        pose = SmarpodPose(*values)
        r = c_int(-1)
        assert lib.Smarpod_IsPoseReachable(h, byref(pose), byref(r)) == 0
        assert bool(r.value) == smarpod.IsPoseReachable(h.value, Pose(*values)), values
        model_pose = smarpod_pin.Pose(*values[:3], *np.radians(values[3:]), convention="smaract",
                                      pivot=robot.home_position + np.array([0, 0, 1e-3]), pivot_mode="fixed")
        assert bool(r.value) == robot.reachable(model_pose).ok, values
    target = SmarpodPose(1e-3, -0.5e-3, 0.2e-3, 1.0, -2.0, 5.0)
    assert lib.Smarpod_Move(h, byref(target), c_uint(0), c_int(1)) == 0
    pose = SmarpodPose()
    assert lib.Smarpod_GetPose(h, byref(pose)) == 0
    # back from the model's joint values: the pose read is the target, to the DGM's tolerance
    assert vendor_pose_values(pose) == pytest.approx(vendor_pose_values(target), abs=1e-12)
    res = robot.dgm(dev.q[:, :2])  # the joint values now, back through the DGM: the same placement
    solved, now = robot.pose_to_se3(res.pose).homogeneous, robot.pose_to_se3(dev.pose).homogeneous
    np.testing.assert_allclose(solved, now, atol=1e-9)  # Newton stops at 1e-12 m; room for the conditioning
    status = c_uint(99)
    assert lib.Smarpod_GetMoveStatus(h, byref(status)) == 0 and status.value == MoveStatus.STOPPED
    assert lib.Smarpod_Close(h) == 0
    assert lib.Smarpod_Close(h) == ErrorCode.INVALID_ID


def test_three_threads_as_odemis_polls(lib):
    """A thread moves and waits; one polls ``GetPose`` and ``GetMoveStatus`` all along; one stops
    the move mid-way: the blocking ``Move`` returns ``SMARPOD_STOPPED_ERROR`` (514), the poses read
    lie on the straight path, the platform stays where it was stopped."""
    h = _ready(lib, time_scale=1.0)
    assert lib.Smarpod_SetSpeed(h, c_int(1), c_double(1e-4)) == 0  # 0.1 mm/s: seconds long
    target = SmarpodPose(1e-3, 0.5e-3, 0, 0, 0, 2.0)
    results: dict = {"polls": []}

    def mover() -> None:
        results["move"] = lib.Smarpod_Move(h, byref(target), c_uint(0), c_int(1))

    def poller() -> None:
        deadline = time.monotonic() + 20
        while "move" not in results and time.monotonic() < deadline:
            s, p = c_uint(), SmarpodPose()
            assert lib.Smarpod_GetMoveStatus(h, byref(s)) == 0
            assert lib.Smarpod_GetPose(h, byref(p)) == 0
            results["polls"].append((s.value, vendor_pose_values(p)))
            time.sleep(0.002)

    def stopper() -> None:
        deadline = time.monotonic() + 20
        while not any(s == MoveStatus.MOVING for s, _ in list(results["polls"])):
            if time.monotonic() > deadline:
                return
            time.sleep(0.001)
        time.sleep(0.1)
        results["stop"] = lib.Smarpod_Stop(h)

    threads = [threading.Thread(target=f) for f in (mover, poller, stopper)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert not any(t.is_alive() for t in threads)
    assert results["move"] == ErrorCode.STOPPED and results["stop"] == 0
    statuses = [s for s, _ in results["polls"]]
    assert MoveStatus.MOVING in statuses and len(results["polls"]) > 5
    goal = vendor_pose_values(target)
    for _, p in results["polls"]:  # on the segment from home to the target (user = model coordinates)
        k = float(p @ goal / (goal @ goal))
        assert 0.0 <= k <= 1.0 and np.abs(p - k * goal).max() <= 1e-12
    final = SmarpodPose()
    assert lib.Smarpod_GetPose(h, byref(final)) == 0
    assert 0.0 < final.positionX < 1e-3 and virtual.device(h.value).moves[-1].outcome == "stopped"


# -- bad input -----------------------------------------------------------------------------------
def _arguments(f: api.Function, h: c_uint, null: int | None) -> list:
    """Valid ctypes arguments for ``f`` on handle ``h``, the pointer parameter ``null`` made NULL."""
    args: list = []
    keep: list = []
    for k, (ctype, name) in enumerate(f.params):
        if k == null:
            args.append(None)
            continue
        if name == "smarpodId" and ctype == "unsigned int":
            args.append(h)
        elif ctype == "unsigned int *" and name in ("ioBufferSize", "ioListSize"):
            v = c_uint(1024)
            keep.append(v)
            args.append(byref(v))
        elif ctype in ("char *",):
            buf = ctypes.create_string_buffer(1024)
            keep.append(buf)
            args.append(buf)
        elif ctype == "const char *":
            args.append(c_char_p(b"sim:" if name == "locator" else b""))
        elif ctype == "const char **":
            p = c_char_p()
            keep.append(p)
            args.append(byref(p))
        elif ctype in ("const Smarpod_Pose *", "Smarpod_Pose *"):
            p = SmarpodPose()
            keep.append(p)
            args.append(byref(p))
        elif ctype in ("const double *", "double *"):
            a = (c_double * 3)()
            keep.append(a)
            args.append(a)
        elif ctype.endswith("*"):
            base = {"unsigned int *": c_uint, "int *": c_int, "const unsigned int *": c_uint}[ctype]
            v = (base * 8)()
            keep.append(v)
            args.append(v)
        elif ctype == "double":
            args.append(c_double(0.0))
        elif ctype == "int":
            args.append(c_int(0))
        else:
            args.append(c_uint(0))
    args.append(keep)  # kept alive by the caller
    return args


#: Pointer parameters a NULL is accepted for (reserved options, an empty list).
NULL_ACCEPTED = {("Smarpod_Open", "options"), ("Smarpod_FindSystems", "options"),
                 ("Smarpod_ConfigureController", "options"), ("Smarpod_InitSystems", "initList")}


def test_a_null_pointer_anywhere_is_an_invalid_parameter_and_changes_nothing(lib):
    h = _ready(lib)
    dev = virtual.device(h.value)
    checked = 0
    for f in api.FUNCTIONS:
        for k, (ctype, name) in enumerate(f.params):
            if not ctype.endswith("*") or (f.name, name) in NULL_ACCEPTED:
                continue
            events = len(dev.events)
            *args, _keep = _arguments(f, h, k)
            status = getattr(lib, f.name)(*args)
            expected = ErrorCode.INVALID_PARAMETER
            if f.name == "Smarpod_Initialize":
                expected = ErrorCode.FEATURE_UNAVAILABLE
            assert status == expected, (f.name, name, status)
            assert len(dev.events) == events, (f.name, name)  # nothing happened on the device
            checked += 1
    assert checked > 30  # every pointer parameter of the header but the four that take NULL
    assert smarpod.GetPose(h.value) == Pose() and smarpod.IsReferenced(h.value)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_pose_is_refused_before_the_device(lib, bad):
    h = _ready(lib)
    dev = virtual.device(h.value)
    events = len(dev.events)
    for field in range(6):
        values = [0.0] * 6
        values[field] = bad
        pose, r = SmarpodPose(*values), c_int(-1)
        assert lib.Smarpod_Move(h, byref(pose), c_uint(0), c_int(0)) == ErrorCode.INVALID_PARAMETER
        assert lib.Smarpod_IsPoseReachable(h, byref(pose), byref(r)) == ErrorCode.INVALID_PARAMETER
        assert r.value == -1
        assert lib.Smarpod_SetCoordinateSystem(h, byref(pose)) == ErrorCode.INVALID_PARAMETER
    bad_axes = lib.Smarpod_SetAxesOrientation(h, c_double(bad), c_double(0), c_double(0))
    assert bad_axes == ErrorCode.INVALID_PARAMETER
    assert lib.Smarpod_SetSpeed(h, c_int(1), c_double(bad)) == ErrorCode.INVALID_PARAMETER
    assert lib.Smarpod_SetPivot(h, (c_double * 3)(0, bad, 0)) == ErrorCode.INVALID_PARAMETER
    assert len(dev.events) == events and not dev.moves


def test_an_unopened_handle_is_an_invalid_id_for_every_function_that_takes_one(lib):
    closed = _open(lib)
    assert lib.Smarpod_Close(closed) == 0
    for handle in (closed, c_uint(123456), c_uint(0xFFFF_FFFF)):
        for f in api.FUNCTIONS:
            if not f.params or f.params[0] != ("unsigned int", "smarpodId") or f.name == "Smarpod_Initialize":
                continue
            *args, _keep = _arguments(f, handle, None)
            assert getattr(lib, f.name)(*args) == ErrorCode.INVALID_ID, f.name


@pytest.mark.parametrize("locator", [b"sim:" + b"x" * 2000, "sim:é".encode(), b"sim:\xff\xfe", b"",
                                     b"sim:a b\x01"])
def test_bad_locators_are_refused(lib, locator):
    before = virtual.handles()
    h = c_uint(77)
    status = lib.Smarpod_Open(byref(h), c_uint(1), c_char_p(locator), c_char_p(b""))
    assert status == ErrorCode.INVALID_SYSTEM_LOCATOR and h.value == 77 and virtual.handles() == before
    configured = lib.Smarpod_ConfigureController(c_uint(1), c_char_p(locator), None)
    assert configured == ErrorCode.INVALID_SYSTEM_LOCATOR


def test_buffers_too_small_give_the_size_needed(lib):
    text = (smarpod.FindSystems() + "\0").encode()
    for size in (0, 1, len(text) - 1):
        buf, n = ctypes.create_string_buffer(max(size, 1)), c_uint(size)
        assert lib.Smarpod_FindSystems(c_char_p(b""), buf, byref(n)) == ErrorCode.QUERYBUFFER_SIZE
        assert n.value == len(text)
    buf, n = ctypes.create_string_buffer(len(text)), c_uint(len(text))
    assert lib.Smarpod_FindSystems(None, buf, byref(n)) == 0 and n.value == len(text)
    assert buf.value.decode() == smarpod.FindSystems()
    h = _open(lib, b"sim:" + b"y" * 40)
    buf, n = ctypes.create_string_buffer(10), c_uint(10)
    assert lib.Smarpod_GetSystemLocator(h, buf, byref(n)) == ErrorCode.QUERYBUFFER_SIZE and n.value == 45
    buf, n = ctypes.create_string_buffer(1024), c_uint(1024)
    assert lib.Smarpod_GetSystemLocator(h, buf, byref(n)) == 0 and buf.value == b"sim:" + b"y" * 40
    models, n = (c_uint * 1)(), c_uint(0)
    assert lib.Smarpod_GetModels(models, byref(n)) == ErrorCode.QUERYBUFFER_SIZE
    assert n.value == len(smarpod.GetModels())


def test_status_texts_and_model_names_are_static_strings(lib):
    first, again = c_char_p(), c_char_p()
    assert lib.Smarpod_GetStatusInfo(c_uint(551), byref(first)) == 0
    assert lib.Smarpod_GetStatusInfo(c_uint(551), byref(again)) == 0
    address = ctypes.cast(first, ctypes.c_void_p).value
    assert address == ctypes.cast(again, ctypes.c_void_p).value  # the same string, kept
    for code in ErrorCode:
        info = c_char_p()
        assert lib.Smarpod_GetStatusInfo(c_uint(code), byref(info)) == 0
        assert info.value.decode() == smarpod.GetStatusInfo(code)
    info = c_char_p(b"untouched")
    assert lib.Smarpod_GetStatusInfo(c_uint(12345), byref(info)) == ErrorCode.INVALID_PARAMETER
    assert info.value == b"untouched"
    for code in (10001, 11525, 7):
        name = c_char_p()
        assert lib.Smarpod_GetModelName(c_uint(code), byref(name)) == 0
        assert name.value.decode() == smarpod.GetModelName(code)
    assert ctypes.string_at(address) == smarpod.GetStatusInfo(551).encode()  # still there


def test_deprecated_functions(lib):
    ids = (c_uint * 2)(0, 1)
    assert lib.Smarpod_InitSystems(ids, c_uint(2)) == 0
    assert lib.Smarpod_InitSystems(None, c_uint(0)) == 0
    assert lib.Smarpod_InitSystems(ids, c_uint(api.MAX_ID + 2)) == ErrorCode.INVALID_PARAMETER
    assert lib.Smarpod_Initialize(c_uint(0), c_uint(10001), c_uint(0)) == ErrorCode.FEATURE_UNAVAILABLE
    a, b = _open(lib), _open(lib)
    assert lib.Smarpod_ReleaseAll() == 0
    assert a.value not in virtual.handles() and b.value not in virtual.handles()


# -- C programs and other processes --------------------------------------------------------------
def _compile(source: Path, exe: Path, lib_dir: Path, *extra: str) -> None:
    subprocess.run([cbuild.compiler() or "cc", "-Wall", "-Wextra", "-Werror", f"-I{lib_dir}", str(source),
                    "-o", str(exe), *extra], check=True, timeout=120)


def test_a_c_program_loads_the_library_by_name_and_drives_it_from_three_threads(lib_dir, tmp_path):
    exe = tmp_path / "threads"
    _compile(ROOT / "tests" / "c" / "threads.c", exe, lib_dir, "-ldl", "-pthread")
    target = [1e-3, 0.5e-3, 0.0, 0.0, 0.0, 2.0]
    probes = [[0, 0, 0, 0, 0, 0], [7e-3, 0, 0, 0, 0, 0], [1e-3, -1e-3, 0.5e-3, 2, -3, 10],
              [0, 0, 0, 25, 0, 0]]
    argv = [str(exe), "sim:", *map(repr, target), *(repr(v) for p in probes for v in p)]
    run = subprocess.run(argv, env=_env(lib_dir), capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = [ln.split() for ln in run.stdout.splitlines()]
    assert not [ln for ln in lines if ln[0] == "error"], run.stdout
    robot = smarpod_pin.SmarPod.nominal()
    reach = [ln for ln in lines if ln[0] == "reach"]
    assert len(reach) == len(probes)
    for ln, probe in zip(reach, probes):
        values = [float(v) for v in ln[1:7]]
        assert values == probe and ln[8] == "0"
        pose = smarpod_pin.Pose(*values[:3], *np.radians(values[3:]), convention="smaract")
        assert (ln[7] == "1") == robot.reachable(pose).ok, probe
    goal = np.array(target)
    polls = [(int(ln[1]), np.array([float(v) for v in ln[2:8]])) for ln in lines if ln[0] == "poll"]
    assert any(s == MoveStatus.MOVING for s, _ in polls)
    for _, p in polls:
        k = float(p @ goal / (goal @ goal))
        assert -1e-15 <= k <= 1.0 and np.abs(p - k * goal).max() <= 1e-12  # on the straight path
    assert ["stop", "0"] in lines and ["move", str(int(ErrorCode.STOPPED))] in lines
    final = next(ln for ln in lines if ln[0] == "final")
    p = np.array([float(v) for v in final[2:8]])
    assert final[1] == str(int(MoveStatus.STOPPED)) and 0 < p[0] < 1e-3


def test_the_guides_c_example_builds_and_runs(lib_dir, tmp_path):
    exe = tmp_path / "smarpod_client"
    _compile(ROOT / "examples" / "smarpod_client.c", exe, lib_dir, f"-L{lib_dir}", "-lsmarpod")
    run = subprocess.run([str(exe), "sim:"], env=_env(lib_dir), capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    major, minor, update = smarpod.GetDLLVersion()
    assert run.stdout.splitlines() == [
        f"library {major}.{minor}.{update}", "reachable 1",
        "pose 1.000000 0.000000 -0.500000 mm, 0.000000 0.000000 5.000000 deg, status 0"]
    bad = subprocess.run([str(exe), "usb:ix:0 bad"], env=_env(lib_dir), capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 1 and "Open: error 9" in bad.stderr


ODEMIS_STYLE = """
import sys
from ctypes import CDLL, RTLD_GLOBAL, Structure, byref, c_char_p, c_double, c_int, c_uint, c_ulong
import smarpod_pin.virtual as virtual
class Pose(Structure):
    _fields_ = [(n, c_double) for n in ("positionX", "positionY", "positionZ", "rotationX", "rotationY",
                                        "rotationZ")]
core = CDLL("libsmarpod.so.1", RTLD_GLOBAL)
h = c_uint()
assert core.Smarpod_Open(byref(h), c_ulong(10001), c_char_p(b"sim:"), c_char_p(b"")) == 0
virtual.clock(h.value).time_scale = 0  # the same devices as the Python interface: one runtime
assert core.Smarpod_FindReferenceMarks(h) == 0
p = Pose(1e-3, 0, 0, 0, 0, 0)
assert core.Smarpod_Move(h, byref(p), c_uint(0), c_int(1)) == 0
q = Pose()
assert core.Smarpod_GetPose(h, byref(q)) == 0
print(q.positionX, virtual.device(h.value).moves[-1].outcome, "_smarpod_pin_clib" in sys.modules)
"""


def test_a_python_host_loads_it_by_name_and_shares_its_interpreter(lib_dir):
    run = subprocess.run([sys.executable, "-c", ODEMIS_STYLE], env=_env(lib_dir), capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["0.001", "arrived", "True"]


# -- the build -----------------------------------------------------------------------------------
@needs_cc
def test_virtual_lib_builds_once_per_version_and_interpreter(tmp_path, monkeypatch):
    env = dict(os.environ, **{cbuild.CACHE_ENV: str(tmp_path / "cache")})
    cmd = [str(SMARPOD_PIN), "virtual-lib"]
    first = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    folder = Path(first.stdout.splitlines()[-1])
    assert folder.is_absolute() and folder.parent.parent == (tmp_path / "cache").resolve()
    assert (folder / "libsmarpod.so.1").is_file()
    assert os.readlink(folder / "libsmarpod.so") == "libsmarpod.so.1"
    stamp = (folder / "libsmarpod.so.1").stat().st_mtime_ns
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert Path(again.stdout.splitlines()[-1]) == folder
    assert (folder / "libsmarpod.so.1").stat().st_mtime_ns == stamp  # reused, not rebuilt
    # another package version (or interpreter) is another build
    monkeypatch.setattr(smarpod_pin, "__version__", "0.0.0-test")
    other = build.build_library(tmp_path / "cache")
    assert other != folder and other.name.startswith("0.0.0-test-py")
    monkeypatch.setattr(sys, "executable", sys.executable + "-elsewhere")
    assert build.build_library(tmp_path / "cache") not in (folder, other)


@needs_cc
def test_concurrent_builds_do_not_corrupt_each_other(tmp_path):
    code = ("from smarpod_pin.virtual.clib import build_library; import sys; "
            "print(build_library(sys.argv[1]))")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    folders = {o.strip().splitlines()[-1] for o, _ in outs}
    assert len(folders) == 1
    folder = Path(folders.pop())
    assert sorted(p.name for p in folder.iterdir()) == ["SmarPod.h", "build.json", "libsmarpod.so",
                                                         "libsmarpod.so.1"]
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]  # no temporary folder left
    run = subprocess.run([sys.executable, "-c", ODEMIS_STYLE], env=_env(folder), capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def test_without_a_compiler_virtual_lib_says_so_in_one_line(tmp_path):
    env = dict(os.environ, PATH=str(tmp_path), CC="", **{cbuild.CACHE_ENV: str(tmp_path / "cache")})
    run = subprocess.run([str(SMARPOD_PIN), "virtual-lib"], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.count("\n") == 1 and "no C compiler" in run.stderr


TWO_BUILDS = """
import sys
from ctypes import CDLL, RTLD_GLOBAL, byref, c_uint
first, second = (CDLL(path, RTLD_GLOBAL) for path in sys.argv[1:3])
v = [c_uint() for _ in range(3)]
print(first.Smarpod_GetDLLVersion(*map(byref, v)), second.Smarpod_GetDLLVersion(*map(byref, v)),
      first.Smarpod_GetDLLVersion(*map(byref, v)))
"""


def test_a_second_build_loaded_into_one_process_refuses_every_call(lib_dir, tmp_path):
    """Two different files of the library in one Python process would share one embedded module:
    the second one answers ``SMARPOD_OTHER_ERROR`` to every call, says why on stderr, and the
    first goes on answering (no crash)."""
    other = build.build_library(tmp_path, force=True)
    assert other != lib_dir
    paths = [str(lib_dir / build.SONAME), str(other / build.SONAME)]
    run = subprocess.run([sys.executable, "-c", TWO_BUILDS, *paths],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["0", "1", "0"]
    assert "another build of the library is loaded" in run.stderr
