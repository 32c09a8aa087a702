"""IGM speed: the batch against a hand-vectorised numpy IGM, the single call, the projection.

Run: ``.venv/bin/python benchmarks/bench_igm.py`` (pins numpy's BLAS to one thread, as the
library does for its small dense algebra).
Targets: ``igm_batch`` >= 3x the hand-vectorised numpy IGM (N = 1e6, one thread), single
call <= 10 us; ``workers=2`` prints its speed-up (it scales with the cores).

The baseline is the IGM as a user would vectorise it with numpy from the robot's maps
(rotation entries by broadcasting, the rigid motion and the leg maps as matrix products,
in two forms, the faster of which counts), measured in the same run on the same poses;
its joints are checked against ``igm_batch`` (to 1e-15 m).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _timing import best_of, fmt_time, print_rows

from smarpod_pin import Pose, SmarPod
from smarpod_pin.compiled import pose_kernels
from smarpod_pin.igm import closed_form_batch


def numpy_igm(robot: SmarPod, P: np.ndarray) -> np.ndarray:
    """The IGM vectorised by hand with numpy: joints (N, 3, 3) [m] of thesis-convention poses.

    Rotation entries written out (R = Rx Ry Rz), the rigid motion and the leg maps as
    matrix products (the fastest of the forms tried: ``einsum`` is 3x slower).
    """
    m = robot.maps
    c = robot.home_position
    cx, cy, cz = np.cos(P[:, 3]), np.cos(P[:, 4]), np.cos(P[:, 5])
    sx, sy, sz = np.sin(P[:, 3]), np.sin(P[:, 4]), np.sin(P[:, 5])
    R = np.empty((P.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cz, -cy * sz, sy
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy
    p = c + P[:, :3] - R @ c
    X = (R @ m.v.T).transpose(0, 2, 1) + p[:, None, :] - m.p0  # (N, legs, xyz)
    return np.stack([X[:, k] @ m.axes_inv[k].T for k in range(3)], axis=1)


def numpy_igm_one_product(robot: SmarPod, P: np.ndarray) -> np.ndarray:
    """The same, with the legs' maps as one (N, 12) x (12, 9) product ``[vec(R) p] [W; G] + b``."""
    m = robot.maps
    cx, cy, cz = np.cos(P[:, 3]), np.cos(P[:, 4]), np.cos(P[:, 5])
    sx, sy, sz = np.sin(P[:, 3]), np.sin(P[:, 4]), np.sin(P[:, 5])
    X = np.empty((P.shape[0], 12))
    X[:, 0], X[:, 1], X[:, 2] = cy * cz, -cy * sz, sy
    X[:, 3], X[:, 4], X[:, 5] = cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy
    X[:, 6], X[:, 7], X[:, 8] = sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy
    c = robot.home_position
    X[:, 9:] = c + P[:, :3] - X[:, :9].reshape(-1, 3, 3) @ c
    return (X @ np.vstack([m.W, m.G]) + m.b).reshape(-1, 3, 3)


def results(n: int = 1_000_000) -> list[dict[str, object]]:
    """Rows of the performance table."""
    robot = SmarPod.nominal()
    rng = np.random.default_rng(0)
    P = rng.uniform(-1, 1, (n, 6)) * np.array([4e-3, 4e-3, 2e-3, 0.1, 0.1, 0.1])
    for f in (numpy_igm, numpy_igm_one_product):
        assert np.abs(f(robot, P[:10000]) - robot.igm_batch(P[:10000])).max() <= 1e-15
    # The baseline: the faster of the two hand-vectorised forms.
    t_np = min(best_of(lambda f=f: f(robot, P), repeat=3) for f in (numpy_igm, numpy_igm_one_product))
    t_b = best_of(lambda: robot.igm_batch(P), repeat=5)
    t_w = best_of(lambda: robot.igm_batch(P, workers=2), repeat=5)
    path = "compiled (C)" if pose_kernels() is not None else "numpy (no C compiler)"
    t_npp = best_of(lambda: closed_form_batch(robot.maps, P, robot.home_position, compiled=False), repeat=3)
    pose = Pose.from_mm_deg(x=0.5, y=-0.2, z=-1.0, rx=2.0, ry=-1.0, rz=3.0)
    t_1 = best_of(lambda: robot.igm(pose), repeat=7, number=20000)
    return [
        {"what": f"`igm_batch`, N = 1e6, {path}", "figure": fmt_time(t_b),
         "baseline": f"hand-vectorised numpy IGM {fmt_time(t_np)}", "ratio": f"{t_np / t_b:.1f}x faster",
         "target": ">= 3x", "ok": t_np / t_b >= 3},
        {"what": "`igm_batch`, N = 1e6, `workers=2`", "figure": fmt_time(t_w),
         "baseline": f"one thread {fmt_time(t_b)}", "ratio": f"{t_b / t_w:.2f}x", "target": "", "ok": True},
        {"what": "`igm_batch`, N = 1e6, numpy path", "figure": fmt_time(t_npp),
         "baseline": f"hand-vectorised numpy IGM {fmt_time(t_np)}", "ratio": f"{t_np / t_npp:.1f}x faster",
         "target": "", "ok": True},
        {"what": "`igm` (one pose)", "figure": fmt_time(t_1), "baseline": "", "ratio": "",
         "target": "<= 10 us", "ok": t_1 <= 10e-6},
    ]


def main() -> None:
    print_rows(results())
    robot = SmarPod.nominal()
    pose = Pose.from_mm_deg(x=0.5, y=-0.2, z=-1.0, rx=2.0, ry=-1.0, rz=3.0)
    t_single = best_of(lambda: robot.igm(pose), repeat=7, number=20000)
    t_proj = best_of(lambda: robot.igm_projection(pose), repeat=5, number=500)
    res = robot.igm_projection(pose)
    print(f"igm_projection (single): {fmt_time(t_proj)} per call, {res.iterations} Gauss-Newton iterations; "
          f"{t_proj / t_single:.0f}x the closed form")


if __name__ == "__main__":
    main()
