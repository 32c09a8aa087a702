"""Workspace speed: the exact constant-orientation workspace per orientation, 6-D sampling
throughput (limits only, and with collisions), single reachability latency, and how many
plain Monte Carlo samples the exact-in-position estimator saves.

Run: ``.venv/bin/python benchmarks/bench_workspace.py`` (pins numpy's BLAS to one thread).
Add ``--dask`` to time an orientation sweep of 2^18 samples on a local Dask cluster of worker
processes (the robot's evaluator shipped by pickling) against one process.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math
import sys
import time

import numpy as np
from _timing import best_of, fmt_time

from smarpod_pin import Pose, SmarPod
from smarpod_pin.workspace import volumes_batch

DEG = math.pi / 180
MM = 1e-3


def main() -> None:
    robot = SmarPod.nominal()
    rng = np.random.default_rng(0)
    robot.pose_evaluator  # noqa: B018  build the checker once, outside the timings

    # -- exact constant-orientation workspace ----------------------------------------------
    K = 256
    ang = rng.uniform(-1, 1, (K, 3)) * np.array([8, 8, 15]) * DEG

    def one_by_one() -> None:
        for a in ang:
            robot.constant_orientation_workspace(*a).volume  # noqa: B018

    t_ws = best_of(one_by_one, repeat=3) / K
    print(f"constant-orientation workspace + exact volume (linprog + qhull): {fmt_time(t_ws)} "
          "per orientation")
    t_vb = best_of(lambda: volumes_batch(robot.pose_evaluator, ang), repeat=3) / K
    print(f"volumes_batch (vectorised vertex enumeration + hull): {fmt_time(t_vb)} per orientation "
          f"({t_ws / t_vb:.1f}x faster)")
    ws = robot.constant_orientation_workspace(*ang[0])
    pts = rng.uniform(-6, 6, (1_000_000, 3)) * MM
    t_c = best_of(lambda: ws.contains(pts), repeat=3)
    print(f"polytope.contains, N = 1e6: {fmt_time(t_c)} -> {1e6 / t_c:.3g} points/s")
    t_ext = best_of(lambda: ws.extent([0.3, 0.4, 0.5]), repeat=5, number=2000)
    print(f"extent along a direction (vertex max, vertices cached): {fmt_time(t_ext)}")

    # -- 6-D sampling throughput --------------------------------------------------------------
    box = np.vstack([np.array([[-6, 6], [-6, 6], [-3.5, 3.5]]) * MM,
                     np.array([[-10, 10], [-10, 10], [-15, 15]]) * DEG])
    N = 2**16
    t_lim = best_of(lambda: robot.workspace_6d(box, n=N, collisions="none", progress=False), repeat=3)
    print(f"6-D sampling, limits only, N = {N}: {fmt_time(t_lim)} -> {N / t_lim:.3g} poses/s")
    N2 = 2**13
    t_feas = best_of(lambda: robot.workspace_6d(box, n=N2, collisions="feasible", progress=False), repeat=2)
    s = robot.workspace_6d(box, n=N2, collisions="feasible", progress=False)
    frac = s.result.collision_checked.mean()
    print(f"6-D sampling, collisions where within limits ({100 * frac:.1f} % of samples), N = {N2}: "
          f"{fmt_time(t_feas)} -> {N2 / t_feas:.3g} poses/s")
    t_all = best_of(lambda: robot.workspace_6d(box, n=N2, collisions="all", progress=False), repeat=2)
    print(f"6-D sampling, collisions on every sample (all reasons), N = {N2}: "
          f"{fmt_time(t_all)} -> {N2 / t_all:.3g} poses/s "
          f"({t_all / N2 * 1e6:.1f} us per pose; {robot.collision_checker.n_pairs} pairs)")

    pose = Pose.from_mm_deg(x=0.5, y=-0.2, z=0.5, rx=1.0, ry=-1.0, rz=3.0)
    t_one = best_of(lambda: robot.reachable(pose), repeat=5, number=2000)
    t_one_nc = best_of(lambda: robot.reachable(pose, collisions="none"), repeat=5, number=2000)
    print(f"reachable (single): {fmt_time(t_one)} with collisions, {fmt_time(t_one_nc)} limits only")

    # -- exact-in-position estimator vs plain Monte Carlo ------------------------------------
    t0 = time.perf_counter()
    iv = robot.integrated_workspace_volume(box[3:], n=1024, translation_box=box[:3], progress=False)
    t_iv = time.perf_counter() - t0
    mc = robot.workspace_6d(box, n=2**17, collisions="none", progress=False)
    print(f"6-D volume (travel + tilt) in the box: integrated exact {iv.volume} in {fmt_time(t_iv)}")
    print(f"                                      Monte Carlo      {mc.volume}")
    # samples for an equal standard error scale as error^2
    n_mc_equal = mc.volume.n * (mc.volume.error / iv.volume.error) ** 2
    t_mc_per = t_lim / N
    print(f"plain Monte Carlo needs ~{n_mc_equal:.3g} samples ({fmt_time(n_mc_equal * t_mc_per)}) "
          f"for the integrated estimator's error from {iv.volume.n} orientations ({fmt_time(t_iv)}): "
          f"{n_mc_equal * t_mc_per / t_iv:.1f}x the time")

    if "--dask" in sys.argv:
        from distributed import Client, LocalCluster

        workers = 2
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        with cluster as c, Client(c) as client:
            kw = {"n": 2**18, "chunk_size": 2**14, "progress": False}
            local = robot.orientation_workspace(**kw)
            t_loc = best_of(lambda: robot.orientation_workspace(**kw), repeat=1)
            remote = robot.orientation_workspace(client=client, **kw)
            t_dk = best_of(lambda: robot.orientation_workspace(client=client, **kw), repeat=1)
            same = bool(np.array_equal(local.result.q, remote.result.q) and local.volume == remote.volume)
            print(f"orientation sweep n = {kw['n']} with collisions: one process {fmt_time(t_loc)}, "
                  f"Dask ({workers} worker processes) {fmt_time(t_dk)}: speed-up {t_loc / t_dk:.2f}x; "
                  f"results identical: {same}")


if __name__ == "__main__":
    main()
