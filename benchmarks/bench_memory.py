"""Memory follows the answer: the peak memory of each batch path at 1e6 poses against its output.

Run: ``.venv/bin/python benchmarks/bench_memory.py`` (``--n``, default 1e6). Each path runs
in a fresh process, once on a few poses (its kernels loaded), then once on the N poses under
``tracemalloc``, which traces every allocation of numpy's buffers and of Python objects; the
peak is what the call allocated beyond its input (the poses, made before). The output size
is the bytes of the arrays the result holds. Target: peak at most 2x the output.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from _timing import print_rows

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

SCRIPT = r"""
import dataclasses, json, sys, tracemalloc
import numpy as np
sys.path.insert(0, sys.argv[1])
from conftest import random_poses_within_travel
from smarpod_pin import Scene, SmarPod, compiled

robot = SmarPod.nominal()
name, n = sys.argv[2], int(sys.argv[3])
P = random_poses_within_travel(robot, n, seed=5)
Q = robot.igm_batch(P)[:, :, :2].reshape(n, 6).copy() if name == "dgm_batch" else None
sem = robot.with_scene(Scene.from_file(sys.argv[4]))
calls = {
    "igm_batch": lambda X: robot.igm_batch(X),
    "jacobian_batch": lambda X: robot.jacobian_batch(X),
    "direct_jacobian_batch": lambda X: robot.direct_jacobian_batch(X),
    "velocity_limits_batch": lambda X: robot.velocity_limits_batch(X),
    "singularity_measures": lambda X: robot.singularity_measures(X),
    "dgm_batch": lambda X: robot.dgm_batch(X),
    "reachable_batch, collisions='none'": lambda X: robot.reachable_batch(X, collisions="none"),
    "reachable_batch, collisions='all'": lambda X: robot.reachable_batch(X),
    "clearance_batch (SEM scene)": lambda X: sem.clearance_batch(X),
}
X = Q if Q is not None else P
fn = calls[name]
fn(X[:100])

def nbytes(r):
    if isinstance(r, np.ndarray):
        return r.nbytes
    if dataclasses.is_dataclass(r):
        return sum(nbytes(getattr(r, f.name)) for f in dataclasses.fields(r))
    return 0

tracemalloc.start()
r = fn(X)
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
paths = {k: compiled.kernels(v) is not None for k, v in
         (("pose", compiled.POSE), ("dgm", compiled.DGM), ("collision", compiled.COLLISION))}
print(json.dumps({"peak": peak, "output": nbytes(r), "input": X.nbytes, "compiled": all(paths.values())}))
"""

PATHS = (
    "igm_batch", "jacobian_batch", "direct_jacobian_batch", "velocity_limits_batch", "singularity_measures",
    "dgm_batch", "reachable_batch, collisions='none'", "reachable_batch, collisions='all'",
    "clearance_batch (SEM scene)",
)


def measure(name: str, n: int) -> dict[str, object]:
    """Peak, output and input bytes of path ``name`` on ``n`` poses, in a fresh process."""
    here = os.path.dirname(os.path.abspath(__file__))
    tests = os.path.join(here, "..", "tests")
    scene = os.path.join(here, "..", "examples", "sem_scene.toml")
    run = subprocess.run([sys.executable, "-c", SCRIPT, tests, name, str(n), scene], check=True,
                         capture_output=True, text=True)
    return json.loads(run.stdout)


def results(n: int = 1_000_000) -> list[dict[str, object]]:
    """Rows of the performance table: peak memory of each batch path against its output."""
    rows: list[dict[str, object]] = []
    for name in PATHS:
        m = measure(name, n)
        peak, out = float(m["peak"]), float(m["output"])  # type: ignore[arg-type]
        path = "compiled (C)" if m["compiled"] else "numpy"
        head, _, rest = name.partition(",")
        word, _, more = head.partition(" ")
        label = f"`{word}`{(' ' + more) if more else ''}{(',' + rest) if rest else ''}"
        rows.append({
            "what": f"peak memory of {label}, N = {n:.0e}, {path} (tracemalloc)",
            "figure": f"{peak / 2**20:.0f} MiB", "baseline": f"its output {out / 2**20:.0f} MiB",
            "ratio": f"{peak / out:.2f}x", "target": "<= 2x", "ok": peak <= 2 * out,
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=float, default=1e6)
    args = parser.parse_args()
    print_rows(results(int(args.n)))


if __name__ == "__main__":
    main()
