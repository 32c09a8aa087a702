"""libsmarpod.so.1 round trips: GetPose and GetMoveStatus from C and from ctypes, against the Python call.

Each figure is the time of one call through the library (``Smarpod_GetPose``,
``Smarpod_GetMoveStatus``), from a C program compiled here (it loads the library with
``LD_LIBRARY_PATH``, references its device, 5 s on the real-time clock, then times its loops)
and from ctypes in this process (called as Odemis calls it: no ``argtypes``, ``byref``), against
the same call of :mod:`smarpod_pin.virtual.smarpod` in this process, measured in the same run.
Aim: the library within 3x of the Python call. Also: how long ``GetMoveStatus`` waits while
another thread's ``Move`` is being judged (its path check), the aim well under 1 ms.

Run: ``python benchmarks/bench_clib.py`` (needs a C compiler).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from _timing import best_of, fmt_time, print_rows

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import cbuild
from smarpod_pin.virtual.clib import build

TIMER_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "SmarPod.h"
static double now(void) {
    struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(int argc, char **argv) {
    unsigned int id, st; Smarpod_Pose p; int n = argc > 1 ? atoi(argv[1]) : 20000, r, k;
    double best_pose = 1e9, best_status = 1e9, t;
    if (Smarpod_Open(&id, 10001, "sim:", "") || Smarpod_FindReferenceMarks(id)) return 1;
    for (r = 0; r < 5; r++) {
        t = now(); for (k = 0; k < n; k++) Smarpod_GetPose(id, &p);
        t = (now() - t) / n; if (t < best_pose) best_pose = t;
        t = now(); for (k = 0; k < n; k++) Smarpod_GetMoveStatus(id, &st);
        t = (now() - t) / n; if (t < best_status) best_status = t;
    }
    printf("%.9g %.9g\n", best_pose, best_status);
    return Smarpod_Close(id);
}
"""


class _Pose(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double)
                for n in ("positionX", "positionY", "positionZ", "rotationX", "rotationY", "rotationZ")]


def _python_calls(h: int, number: int) -> tuple[float, float]:
    return (best_of(lambda: smarpod.GetPose(h), 5, number),
            best_of(lambda: smarpod.GetMoveStatus(h), 5, number))


def from_c(folder: Path, number: int) -> tuple[float, float]:
    """Per-call time [s] of GetPose and GetMoveStatus from a C program."""
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "timer.c", Path(tmp) / "timer"
        src.write_text(TIMER_C)
        subprocess.run([cbuild.compiler() or "cc", "-O2", f"-I{folder}", str(src), "-o", str(exe),
                        f"-L{folder}", "-lsmarpod"], check=True, timeout=120)
        env = dict(os.environ, LD_LIBRARY_PATH=str(folder))
        out = subprocess.run([str(exe), str(number)], env=env, capture_output=True, text=True, timeout=300,
                             check=True)
    pose, status = (float(v) for v in out.stdout.split())
    return pose, status


def from_ctypes(folder: Path, number: int) -> tuple[tuple[float, float], tuple[float, float], int]:
    """Per-call times [s] (GetPose, GetMoveStatus) through ctypes, and of the Python calls; the handle."""
    lib = ctypes.CDLL(str(folder / build.SONAME), ctypes.RTLD_GLOBAL)
    h = ctypes.c_uint()
    assert lib.Smarpod_Open(ctypes.byref(h), ctypes.c_ulong(10001), ctypes.c_char_p(b"sim:"),
                            ctypes.c_char_p(b"")) == 0
    virtual.clock(h.value).time_scale = 0.0
    assert lib.Smarpod_FindReferenceMarks(h) == 0
    virtual.clock(h.value).time_scale = 1.0
    pose, status = _Pose(), ctypes.c_uint()
    through = (best_of(lambda: lib.Smarpod_GetPose(h, ctypes.byref(pose)), 5, number),
               best_of(lambda: lib.Smarpod_GetMoveStatus(h, ctypes.byref(status)), 5, number))
    return through, _python_calls(h.value, number), h.value


def polls_while_judged(h: int, moves: int = 40) -> np.ndarray:
    """Times [s] of GetMoveStatus from one thread while another starts moves (each judged: path check)."""
    stop, lat = threading.Event(), []

    def poll() -> None:
        while not stop.is_set():
            t0 = time.perf_counter()
            smarpod.GetMoveStatus(h)
            lat.append(time.perf_counter() - t0)
            time.sleep(0.0005)

    thread = threading.Thread(target=poll)
    thread.start()
    try:
        for k in range(moves):
            smarpod.Move(h, smarpod.Pose(1e-3 * (k % 3), 0.5e-3 * (k % 2), 0, 0, 0, 2.0 * (k % 2)), 0, False)
            time.sleep(0.01)
            smarpod.Stop(h)
    finally:
        stop.set()
        thread.join(10)
    return np.array(lat)


def results(number: int = 20000) -> list[dict[str, object]]:
    """Rows of the performance table: what, figure, baseline, ratio, target."""
    folder = build.build_library()
    (ct_pose, ct_status), (py_pose, py_status), h = from_ctypes(folder, number)
    c_pose, c_status = from_c(folder, number)
    lat = polls_while_judged(h)
    smarpod.Close(h)
    rows: list[dict[str, object]] = []
    for what, t, base in (("`Smarpod_GetPose` from C", c_pose, py_pose),
                          ("`Smarpod_GetMoveStatus` from C", c_status, py_status),
                          ("`Smarpod_GetPose` from ctypes (as Odemis)", ct_pose, py_pose),
                          ("`Smarpod_GetMoveStatus` from ctypes (as Odemis)", ct_status, py_status)):
        name = "GetPose" if "GetPose" in what else "GetMoveStatus"
        rows.append({"what": what, "figure": fmt_time(t), "baseline": f"{fmt_time(base)} (Python `{name}`)",
                     "ratio": f"{t / base:.2f}x", "target": "<= 3x", "ok": t / base <= 3.0})
    p99, worst = float(np.percentile(lat, 99)), float(lat.max())
    rows.append({"what": "`GetMoveStatus` while another thread's `Move` is judged (99th percentile, worst)",
                 "figure": f"{fmt_time(p99)}, {fmt_time(worst)}", "baseline": f"{len(lat)} polls",
                 "ratio": "", "target": "< 1 ms", "ok": worst < 1e-3})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20000, help="calls per timed loop")
    args = parser.parse_args()
    if cbuild.compiler() is None:
        sys.exit("no C compiler: the library cannot be built")
    virtual.configure("sim:", time_scale=1.0)
    print_rows(results(args.number))


if __name__ == "__main__":
    main()
