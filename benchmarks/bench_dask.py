"""Dask: a 2e5-pose 6-D sweep with collisions on 2 worker processes against the same sweep serially.

Run: ``.venv/bin/python benchmarks/bench_dask.py`` (needs the ``dask`` extra). The workers
pay their start-up (imports, the robot rebuilt from its pickle, the kernels loaded) in a
warm-up sweep first; then both runs are timed (best of 3) and their results compared
(identical verdicts, reasons and depths). What a chunk sends back is measured too (its
pickle: the lean result holds the colliding pairs as entries).
"""

from __future__ import annotations

import os
import pickle
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _timing import fmt_time

from smarpod_pin import SmarPod

N = 200_000
CHUNK = 25_000


def results(n: int = N, workers: int = 2) -> list[dict[str, object]]:
    """Rows of the performance table: the sweep on ``workers`` processes against serial."""
    from distributed import Client, LocalCluster

    robot = SmarPod.nominal()
    kw = {"n": n, "method": "random", "seed": 1, "collisions": "all", "chunk_size": CHUNK, "progress": False}

    def best(fn, repeat: int = 3) -> tuple[float, object]:
        t, out = float("inf"), None
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            t = min(t, time.perf_counter() - t0)
        return t, out

    robot.workspace_6d(**{**kw, "n": 4096})  # kernels loaded
    t_serial, serial = best(lambda: robot.workspace_6d(**kw))
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    with cluster as c, Client(c) as client:
        robot.workspace_6d(client=client, **kw)  # the workers' start-up
        t_dask, dask = best(lambda: robot.workspace_6d(client=client, **kw))
    a, b = serial.result, dask.result
    fields = ("q", "tilt", "limit_violated", "collision_checked", "collision_rows", "collision_pairs",
              "collision_depths")
    same = all(np.array_equal(getattr(a, f), getattr(b, f)) for f in fields)
    chunk = robot.pose_evaluator.evaluate(serial.poses[:CHUNK])
    size = len(pickle.dumps(chunk))
    return [{
        "what": f"`workspace_6d` N = {n:.0e} with collisions, Dask, {workers} worker processes "
                f"(results {'identical' if same else 'DIFFERENT'}; a chunk of {CHUNK} poses sends back "
                f"{size / 1e6:.1f} MB)",
        "figure": fmt_time(t_dask), "baseline": f"serial {fmt_time(t_serial)}",
        "ratio": f"{t_serial / t_dask:.2f}x", "target": ">= 1.5x", "ok": same and t_serial / t_dask >= 1.5,
    }]


if __name__ == "__main__":
    for r in results():
        print(r)
