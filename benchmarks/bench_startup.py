"""Start-up: wall time of short commands against ``python -c "import numpy, pinocchio"``, and the
first call of the DGM and of ``reachable`` in a fresh process against a warm call.

Run: ``.venv/bin/python benchmarks/bench_startup.py`` (``--runs N``, default 15; medians).
Pins numpy's BLAS to one thread as the library does for its small dense algebra. The
commands run as after ``pip install`` (which compiles every module to bytecode): with
``PYTHONDONTWRITEBYTECODE`` unset and one untimed run first, so Python reads the
package's ``.pyc`` files rather than compiling its sources at every start (about 27 ms
for the modules ``igm`` loads, when a machine sets ``PYTHONDONTWRITEBYTECODE=1``).
Targets: ``smarpod-pin igm --z-mm -1`` within 1.3x the baseline; the first ``dgm`` and the
first ``reachable`` of a process within 50 ms of a warm call.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

BIN = Path(sys.executable).parent
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
CLI = str(BIN / "smarpod-pin")

# A fresh process times its own first and warm calls and prints them as JSON.
FIRST_CALLS = r"""
import json, time
import numpy as np
from smarpod_pin import Pose, SmarPod
robot = SmarPod.nominal()
qa = robot.igm(Pose.from_mm_deg(x=0.5, z=-1.0, rz=2.0))[:, :2]
out = {}
pose = Pose.from_mm_deg(z=-1.0)
for name, call in (("dgm", lambda: robot.dgm(qa)), ("reachable", lambda: robot.reachable(pose))):
    t0 = time.perf_counter(); call(); first = time.perf_counter() - t0
    warm = []
    for _ in range(50):
        t0 = time.perf_counter(); call(); warm.append(time.perf_counter() - t0)
    out[name] = (first, min(warm))
print(json.dumps(out))
"""


def median_wall(cmd: list[str], runs: int) -> float:
    """Median wall time [s] of ``runs`` runs of ``cmd`` (output discarded)."""
    times = []
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)  # .pyc
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def first_calls(runs: int) -> dict[str, tuple[float, float]]:
    """Median over fresh processes of (first call, warm call) [s] of ``dgm`` and ``reachable``."""
    samples = [
        json.loads(subprocess.run([sys.executable, "-c", FIRST_CALLS], check=True, capture_output=True,
                                  text=True, env=ENV).stdout)
        for _ in range(runs)
    ]
    return {
        k: (sorted(s[k][0] for s in samples)[runs // 2], sorted(s[k][1] for s in samples)[runs // 2])
        for k in samples[0]
    }


def results(runs: int = 15) -> list[dict[str, object]]:
    """Rows of the performance table: what, figure, baseline, ratio, target."""
    base = median_wall([sys.executable, "-c", "import numpy, pinocchio"], runs)
    rows: list[dict[str, object]] = []
    for label, cmd, target in (
        ("`import smarpod_pin`", [sys.executable, "-c", "import smarpod_pin"], None),
        ("`smarpod-pin igm --z-mm -1`", [CLI, "igm", "--z-mm", "-1"], 1.3),
        ("`smarpod-pin dgm --q-mm 0 0 0 0 0 0`", [CLI, "dgm", "--q-mm", "0", "0", "0", "0", "0", "0"], None),
        ("`smarpod-pin reachable --z-mm -1`", [CLI, "reachable", "--z-mm", "-1"], None),
    ):
        t = median_wall(cmd, runs)
        rows.append({
            "what": label, "figure": f"{t * 1e3:.0f} ms",
            "baseline": f"{base * 1e3:.0f} ms (`python -c \"import numpy, pinocchio\"`)",
            "ratio": f"{t / base:.2f}x", "target": "" if target is None else f"<= {target}x",
            "ok": target is None or t / base <= target,
        })
    for name, (first, warm) in first_calls(max(5, runs // 3)).items():
        rows.append({"what": f"first `{name}` in a process", "figure": f"{first * 1e3:.1f} ms",
                     "baseline": f"warm call {warm * 1e6:.0f} us", "ratio": f"+{(first - warm) * 1e3:.1f} ms",
                     "target": "<= +50 ms", "ok": first - warm <= 0.05})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()
    for r in results(args.runs):
        print(f"{r['what']}: {r['figure']} (baseline {r['baseline']}): {r['ratio']} "
              f"{('target ' + str(r['target'])) if r['target'] else ''} {'' if r['ok'] else 'MISSED'}")


if __name__ == "__main__":
    main()
