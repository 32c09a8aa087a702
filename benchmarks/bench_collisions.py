"""Collision verdicts: the batch (exact tests, compiled) against a plain loop of coal passes.

Run: ``.venv/bin/python benchmarks/bench_collisions.py`` (pins numpy's BLAS to one thread).
Poses: the 6-D sweep box of ``bench_workspace.py`` (+-6, +-6, +-3.5 mm, +-10, +-10,
+-15 deg), every pose checked (``collisions="all"``). Printed per pose, with the baseline
measured in the same run:

- the batch verdict ``CollisionChecker.in_collision_batch`` (the C kernel when a compiler is
  there, and the numpy path) against a plain loop of ``pin.computeCollisions`` over the
  same pairs (stop at the first collision; the checker's geometry model, coal's default
  requests). Target: >= 3x faster per pose;
- ``reachable_batch`` with collisions against the same sweep judged as before the batch
  verdicts (the limits, then one coal pass with penetration depths per pose).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math

import numpy as np
import pinocchio as pin
from _timing import best_of, fmt_time

from smarpod_pin import SmarPod
from smarpod_pin.pose import rigid_motions
from smarpod_pin.workspace.collision_shapes import UNDECIDED
from smarpod_pin.workspace.collisions import SMALL_BATCH, CollisionChecker

DEG = math.pi / 180
MM = 1e-3
#: The sweep box of bench_workspace.py: x, y, z [m], rx, ry, rz [rad].
BOX = np.array([6 * MM, 6 * MM, 3.5 * MM, 10 * DEG, 10 * DEG, 15 * DEG])


def sweep(robot: SmarPod, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` poses (n, 6) uniform in :data:`BOX` and their configurations (n, nq)."""
    P = np.random.default_rng(seed).uniform(-1, 1, (n, 6)) * BOX
    R, p = rigid_motions(P, robot.home_position)
    return P, robot.pose_evaluator.configurations(robot.igm_batch(P), R, p)


def coal_loop(robot: SmarPod, checker: CollisionChecker, Q: np.ndarray) -> np.ndarray:
    """The baseline: ``pin.computeCollisions`` pose by pose over the checker's pairs (stop at first)."""
    model, gm = robot.model, checker.geometry_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    return np.array([pin.computeCollisions(model, data, gm, gdata, q, True) for q in Q])


def per_pose_reachability(robot: SmarPod, checker: CollisionChecker, P: np.ndarray, Q: np.ndarray) -> None:
    """``reachable_batch`` as before the batch verdicts: the limits, then a coal pass per pose."""
    robot.reachable_batch(P, collisions="none")
    for q in Q:
        checker.penetrations(q)


def results(n: int = 2**15, n_loop: int = 4096) -> list[dict[str, object]]:
    """Rows of the performance table (per pose; the coal loops on the first ``n_loop`` poses)."""
    robot = SmarPod.nominal()
    checker = robot.collision_checker
    P, Q = sweep(robot, n)
    checker.in_collision_batch(Q[:SMALL_BATCH])  # warm: the kernels loaded (bench_fresh times the first call)
    numpy_checker = CollisionChecker(robot.assembly, kernel=False)
    path = "compiled (C)" if checker.uses_kernel else "numpy (no C compiler)"
    t_batch = best_of(lambda: checker.in_collision_batch(Q), repeat=5) / n
    t_numpy = best_of(lambda: numpy_checker.in_collision_batch(Q), repeat=3) / n
    t_loop = best_of(lambda: coal_loop(robot, checker, Q[:n_loop]), repeat=3) / n_loop
    t_reach = best_of(lambda: robot.reachable_batch(P, collisions="all"), repeat=3) / n
    Pl, Ql = P[:n_loop], Q[:n_loop]
    t_before = best_of(lambda: per_pose_reachability(robot, checker, Pl, Ql), repeat=2) / n_loop
    loop = f"`pin.computeCollisions` loop {fmt_time(t_loop)}"
    return [
        {"what": f"collision verdict `in_collision_batch`, {path}, per pose", "figure": fmt_time(t_batch),
         "baseline": loop, "ratio": f"{t_loop / t_batch:.1f}x faster", "target": ">= 3x",
         "ok": t_loop / t_batch >= 3},
        {"what": "collision verdict `in_collision_batch`, numpy path, per pose",
         "figure": fmt_time(t_numpy), "baseline": loop, "ratio": f"{t_loop / t_numpy:.1f}x faster",
         "target": "", "ok": True},
        {"what": "`reachable_batch` with collisions (6-D sweep), per pose", "figure": fmt_time(t_reach),
         "baseline": f"limits + a coal pass per pose {fmt_time(t_before)}",
         "ratio": f"{t_before / t_reach:.1f}x faster", "target": "", "ok": True},
    ]


def main() -> None:
    robot = SmarPod.nominal()
    checker = robot.collision_checker
    n = 2**15
    P, Q = sweep(robot, n)
    verdict = checker.in_collision_batch(Q)
    states = checker.pair_states(Q)
    reference = np.array([checker.in_collision(q) for q in Q])  # coal, GJK tolerance 1e-10 m
    default = coal_loop(robot, checker, Q)
    res = robot.reachable_batch(P, collisions="all")
    print(f"{checker.n_pairs} pairs; sweep of {n} poses: {100 * verdict.mean():.1f} % colliding, "
          f"{100 * (~res.ok).mean():.1f} % unreachable; "
          f"{100 * (states == UNDECIDED).any(axis=1).mean():.2f} % of the poses with a pair left to coal")
    print(f"verdicts differing from the checker's coal pass: {int((verdict != reference).sum())}; "
          f"from coal's default tolerance: {int((verdict != default).sum())}")
    for r in results():
        print(f"{r['what']}: {r['figure']} ({r['baseline']}) {r['ratio']}"
              f"{'; target ' + str(r['target']) if r['target'] else ''}{'' if r['ok'] else ' MISSED'}")


if __name__ == "__main__":
    main()
