"""Throughput of the Jacobians, conditioning, accuracy maps and speed limits over many poses.

Run: ``.venv/bin/python benchmarks/bench_jacobian.py [--n 100000] [--repeat 3]``

Prints, for ``n`` random poses within joint travel, the best-of-``repeat`` wall time and
poses per second of each vectorised map, then single-call costs (closed form and the
general Pinocchio path) and the ratios between them.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from smarpod_pin import Pose, SmarPod


def random_poses(robot: SmarPod, n: int, seed: int = 0) -> np.ndarray:
    """``n`` random poses (n, 6) [m, rad] within joint travel (box +-4 mm, +-2 mm in z, +-8 deg)."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < n:
        P = rng.uniform(-1, 1, (2 * n, 6)) * np.array([4e-3, 4e-3, 2e-3, *np.radians([8, 8, 8])])
        out.append(P[robot.limits.within(robot.igm_batch(P))])
    return np.concatenate(out)[:n]


def best_time(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time [s] of ``repeat`` calls."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return float(best)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="poses in the batch")
    ap.add_argument("--repeat", type=int, default=3, help="repeats (best time is kept)")
    ap.add_argument("--single", type=int, default=2000, help="poses for the single-call loops")
    args = ap.parse_args()

    robot = SmarPod.nominal()
    P = random_poses(robot, args.n)
    n = P.shape[0]
    print(f"smarpod-pin Jacobian benchmark: {n} poses within travel, best of {args.repeat}")
    print(f"{'batch operation':48s} {'time [s]':>10s} {'poses/s':>12s} {'us/pose':>9s}")

    batch = {
        "jacobian_batch (inverse J, closed form)": lambda: robot.jacobian_batch(P),
        "direct_jacobian_batch (J^-1, rcond-checked)": lambda: robot.direct_jacobian_batch(P),
        "cond(J_L) only (one batched SVD)": lambda: np.linalg.cond(
            robot.jacobian_batch(P) * np.r_[np.ones(3), np.full(3, 1 / robot.characteristic_length)]
        ),
        "singularity_measures (sigma_min(A_L), cond(J_L))": lambda: robot.singularity_measures(P),
        "accuracy_map (3 sources: worst case + cov)": lambda: robot.accuracy_map(P),
        "velocity_limits_batch": lambda: robot.velocity_limits_batch(P),
    }
    times = {}
    for name, fn in batch.items():
        t = best_time(fn, args.repeat)
        times[name] = t
        print(f"{name:48s} {t:10.4f} {n / t:12.3e} {1e6 * t / n:9.3f}")

    m = min(args.single, n)
    poses = [Pose.from_array(p) for p in P[:m]]
    t_single = best_time(lambda: [robot.jacobian(p) for p in poses], args.repeat) / m
    t_vk = best_time(lambda: [robot.velocity_kinematics(p) for p in poses], args.repeat) / m
    mg = min(m, 500)
    t_pin = best_time(lambda: [robot.velocity_kinematics_pinocchio(p) for p in poses[:mg]], args.repeat) / mg
    print()
    print(f"{'single call':48s} {'us/call':>10s}")
    print(f"{'robot.jacobian (closed form)':48s} {1e6 * t_single:10.2f}")
    print(f"{'robot.velocity_kinematics (closed: J, J^-1, J_p)':48s} {1e6 * t_vk:10.2f}")
    print(f"{'robot.velocity_kinematics_pinocchio (general)':48s} {1e6 * t_pin:10.2f}")
    t_batch = times["jacobian_batch (inverse J, closed form)"] / n
    print()
    print(f"ratio single-call / batched, per pose (jacobian):      {t_single / t_batch:8.1f}")
    print(f"ratio general path / closed form (velocity_kinematics): {t_pin / t_vk:8.1f}")


if __name__ == "__main__":
    main()
