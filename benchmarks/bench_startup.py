"""Start-up: wall time of every command line of ``smarpod-pin`` against ``python -c "import numpy,
pinocchio"``.

Run: ``.venv/bin/python benchmarks/bench_startup.py`` (``--runs N``, default 15; medians).
Pins numpy's BLAS to one thread as the library does for its small dense algebra. The
commands run as after ``pip install`` (which compiles every module to bytecode): with
``PYTHONDONTWRITEBYTECODE`` unset and one untimed run first (which also fills the kernel
cache), so Python reads the package's ``.pyc`` files rather than compiling its sources at
every start (about 27 ms for the modules ``igm`` loads, when a machine sets
``PYTHONDONTWRITEBYTECODE=1``). Target: ``smarpod-pin igm --z-mm -1`` within 1.3x the
baseline. The first calls of each path in a fresh process: ``bench_fresh.py``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import print_rows

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

BIN = Path(sys.executable).parent
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
CLI = str(BIN / "smarpod-pin")

def median_wall(cmd: list[str], runs: int) -> float:
    """Median wall time [s] of ``runs`` runs of ``cmd`` (output discarded)."""
    times = []

    def run() -> None:  # exit 0 (yes) or 1 (no, e.g. a path that fails) are answers; 2 is a bad call
        done = subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV)
        if done.returncode not in (0, 1):
            raise RuntimeError(f"{' '.join(cmd)}: exit {done.returncode}: {done.stderr.decode()[-300:]}")

    run()  # .pyc files and the kernel cache
    for _ in range(runs):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def results(runs: int = 15) -> list[dict[str, object]]:
    """Rows of the performance table: what, figure, baseline, ratio, target."""
    base = median_wall([sys.executable, "-c", "import numpy, pinocchio"], runs)
    rows: list[dict[str, object]] = []
    root = Path(__file__).resolve().parent.parent
    scene = str(root / "examples" / "sem_scene.toml")
    data = str(root / "examples" / "pose_measurements.json")
    with tempfile.TemporaryDirectory() as tmp:
        for label, cmd, target in (
            ("`import smarpod_pin`", [sys.executable, "-c", "import smarpod_pin"], None),
            ("`smarpod-pin igm --z-mm -1`", [CLI, "igm", "--z-mm", "-1"], 1.3),
            ("`smarpod-pin dgm --q-mm 0 0 0 0 0 0`", [CLI, "dgm", "--q-mm", *["0"] * 6], None),
            ("`smarpod-pin reachable --z-mm -1`", [CLI, "reachable", "--z-mm", "-1"], None),
            ("`smarpod-pin --scene sem_scene.toml clearance`", [CLI, "--scene", scene, "clearance"], None),
            ("`smarpod-pin path --to-z-mm -1`", [CLI, "path", "--to-z-mm", "-1"], None),
            ("`smarpod-pin tilt-range --axis 1 0 0`", [CLI, "tilt-range", "--axis", "1", "0", "0"], None),
            ("`smarpod-pin workspace`", [CLI, "workspace"], None),
            ("`smarpod-pin demo`", [CLI, "demo"], None),
            ("`smarpod-pin preview --z-mm -1 --out x.html`",
             [CLI, "preview", "--z-mm", "-1", "--out", os.path.join(tmp, "x.html")], None),
            ("`smarpod-pin calibrate pose_measurements.json --output-toml x.toml`",
             [CLI, "calibrate", data, "--output-toml", os.path.join(tmp, "x.toml"), "--no-progress"], None),
        ):
            t = median_wall(cmd, runs)
            rows.append({
                "what": label, "figure": f"{t * 1e3:.0f} ms",
                "baseline": f"{base * 1e3:.0f} ms (`python -c \"import numpy, pinocchio\"`)",
                "ratio": f"{t / base:.2f}x", "target": "" if target is None else f"<= {target}x",
                "ok": target is None or t / base <= target,
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()
    print_rows(results(args.runs))


if __name__ == "__main__":
    main()
