"""IGM speed: batch throughput (N = 1e6), single-call latency, projection latency.

Run: ``.venv/bin/python benchmarks/bench_igm.py`` (pins numpy's BLAS to one thread).
Targets: batch >= 5e6 poses/s on one core, single call <= 10 us.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _timing import best_of, fmt_time

from smarpod_pin import Pose, SmarPod


def main() -> None:
    robot = SmarPod.nominal()
    rng = np.random.default_rng(0)
    N = 1_000_000
    P = rng.uniform(-1, 1, (N, 6)) * np.array([4e-3, 4e-3, 2e-3, 0.1, 0.1, 0.1])
    t_batch = best_of(lambda: robot.igm_batch(P), repeat=5)
    print(f"igm_batch, N = {N:.0e}: {fmt_time(t_batch)} -> {N / t_batch:.3g} poses/s (target >= 5e6)")

    pose = Pose.from_mm_deg(x=0.5, y=-0.2, z=-1.0, rx=2.0, ry=-1.0, rz=3.0)
    t_single = best_of(lambda: robot.igm(pose), repeat=7, number=20000)
    print(f"igm (single, pose given): {fmt_time(t_single)} per call (target <= 10 us)")
    t_with_pose = best_of(
        lambda: robot.igm(Pose(5e-4, -2e-4, -1e-3, 0.03, -0.02, 0.05)), repeat=7, number=20000
    )
    print(f"igm (single, Pose built in the call): {fmt_time(t_with_pose)} per call")

    t_proj = best_of(lambda: robot.igm_projection(pose), repeat=5, number=500)
    res = robot.igm_projection(pose)
    print(f"igm_projection (single): {fmt_time(t_proj)} per call, {res.iterations} Gauss-Newton iterations")
    print(f"ratio projection / closed form (single): {t_proj / t_single:.0f}x")
    print(f"ratio projection / closed form (per pose in batch): {t_proj / (t_batch / N):.0f}x")


if __name__ == "__main__":
    main()
