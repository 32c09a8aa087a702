"""Scene speed: clearances of a batch, a path check across the workspace, a tilt map.

Run: ``.venv/bin/python benchmarks/bench_scene.py`` (pins numpy's BLAS to one thread, as the
library does for its small dense algebra). The scene is the tests' (tests/test_scene_robot.py):
a 10 x 10 x 2 mm holder on the platform, a pole-piece face (cylinder, 5 mm radius) 3 mm above
it at home. Printed, with the baselines measured in the same run:

- ``clearance_batch`` of 1000 poses (the 6-D box +-3 mm, +-1 mm, +-3 deg) against 1000 calls of
  ``clearance`` (coal on every scene pair, pose by pose). Target: >= 5x faster;
- ``check_path`` of a move across the workspace (-3, -3, -1 mm, -4, -4, -6 deg to the opposite
  corner), the default 1 um tolerance, and of a move into the pole piece (first violation
  located to 1 um): the time, the poses checked and the poses checked per millimetre of motion
  (of the fastest body, the path's ``motion_bound``), against ``reachable_batch`` on the uniform
  grid that would give the same guarantee without the certificates (one pose per ``tolerance``
  of motion). Targets: >= 10x faster across the workspace, >= 5x into the pole piece (a
  shorter move: fewer grid poses);
- ``tilt_map`` of 36 azimuths through ``E`` at home (each bound exact to 1e-6 rad), with the
  scene and without. Target: <= 3 s with the scene.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pinocchio as pin
from _timing import best_of, fmt_time, print_rows

from smarpod_pin import Box, Cylinder, Pose, Scene, SmarPod

#: Gap [m] between the holder's top face and the pole piece at home.
GAP = 3e-3


def holder_robot(robot: SmarPod | None = None) -> SmarPod:
    """The nominal robot with the tests' holder and pole piece."""
    robot = SmarPod.nominal() if robot is None else robot
    top = robot.platform_top
    z_face = robot.home_position[2] + top + 2e-3 + GAP
    scene = (
        Scene()
        .add_sample("holder", Box((10e-3, 10e-3, 2e-3)), pin.SE3(np.eye(3), np.array([0.0, 0.0, top + 1e-3])))
        .add_obstacle("pole", Cylinder(5e-3, 4e-3), pin.SE3(np.eye(3), np.array([0.0, 0.0, z_face + 2e-3])))
    )
    return robot.with_scene(scene)


def _grid_time(robot: SmarPod, start: Pose, end: Pose, n: int) -> float:
    """Time [s] of ``reachable_batch`` on ``n`` poses evenly along the move (timed on at most 2e5, scaled)."""
    m = min(n, 200_000)
    s = np.linspace(0.0, 1.0, m)[:, None]
    P = (1 - s) * start.as_array() + s * end.as_array()
    return best_of(lambda: robot.reachable_batch(P), repeat=3) * n / m


def results() -> list[dict[str, object]]:
    """Rows of the performance table."""
    bare = SmarPod.nominal()
    robot = holder_robot(bare)
    rng = np.random.default_rng(0)
    P = rng.uniform(-1, 1, (1000, 6)) * np.array([3e-3, 3e-3, 1e-3, *np.radians([3.0, 3.0, 3.0])])
    robot.clearance_batch(P[:10])
    t_cb = best_of(lambda: robot.clearance_batch(P), repeat=5)
    poses = [Pose.from_array(p) for p in P]
    t_single = best_of(lambda: [robot.clearance(p) for p in poses], repeat=3)
    assert np.array_equal(robot.clearance_batch(P), [robot.clearance(p).distance for p in poses])

    a, b = Pose.from_mm_deg(-3, -3, -1, -4, -4, -6), Pose.from_mm_deg(3, 3, 1, 4, 4, 6)
    robot.check_path(Pose(), Pose(z=1e-3))  # loads the compiled kernels (once per process)
    t_path = best_of(lambda: robot.check_path(a, b), repeat=7)
    c = robot.check_path(a, b)
    n_grid = int(np.ceil(c.motion_bound / c.tolerance)) + 1
    t_grid = _grid_time(robot, a, b, n_grid)
    per_mm = c.n_checked / (c.motion_bound * 1e3)
    hit_end = Pose(z=4.3e-3)
    t_hit = best_of(lambda: robot.check_path(Pose(), hit_end), repeat=7)
    h = robot.check_path(Pose(), hit_end)
    hit_mm = h.first_violation.fraction * h.motion_bound * 1e3
    t_grid_hit = _grid_time(robot, Pose(), hit_end, int(np.ceil(h.motion_bound / h.tolerance)) + 1)

    az = np.radians(np.arange(0.0, 360.0, 10.0))
    robot.tilt_map(None, az[:1])
    t_map = best_of(lambda: robot.tilt_map(None, az), repeat=3)
    t_map_bare = best_of(lambda: bare.tilt_map(None, az), repeat=3)
    m = robot.tilt_map(None, az)
    n_map = sum(ch.n_checked for r in m.ranges for ch in r.checks)
    ratio_cb, ratio_path, ratio_hit = t_single / t_cb, t_grid / t_path, t_grid_hit / t_hit
    return [
        {"what": "`clearance_batch`, 1000 poses, holder and pole-piece scene", "figure": fmt_time(t_cb),
         "baseline": f"1000 `clearance` calls {fmt_time(t_single)}", "ratio": f"{ratio_cb:.1f}x faster",
         "target": ">= 5x", "ok": ratio_cb >= 5},
        {"what": f"`check_path` across the workspace (ok; {c.n_checked} poses, {per_mm:.2f} per mm of "
                 f"motion; motion bound {c.motion_bound * 1e3:.1f} mm; 1 um)", "figure": fmt_time(t_path),
         "baseline": f"`reachable_batch` on a 1 um grid ({n_grid} poses) {fmt_time(t_grid)}",
         "ratio": f"{ratio_path:.0f}x faster", "target": ">= 10x", "ok": ratio_path >= 10},
        {"what": f"`check_path` into the pole piece (first violation to 1 um; {h.n_checked} poses, "
                 f"{h.n_checked / hit_mm:.1f} per mm up to it)", "figure": fmt_time(t_hit),
         "baseline": f"`reachable_batch` on a 1 um grid {fmt_time(t_grid_hit)}",
         "ratio": f"{ratio_hit:.0f}x faster", "target": ">= 5x", "ok": ratio_hit >= 5},
        {"what": f"`tilt_map`, 36 azimuths, bounds to 1e-6 rad, holder scene ({n_map} poses)",
         "figure": fmt_time(t_map), "baseline": f"no scene {fmt_time(t_map_bare)}",
         "ratio": f"{t_map / t_map_bare:.2f}x", "target": "<= 3 s", "ok": t_map <= 3.0},
    ]


def main() -> None:
    print_rows(results())
    robot = holder_robot()
    a, b = Pose.from_mm_deg(-3, -3, -1, -4, -4, -6), Pose.from_mm_deg(3, 3, 1, 4, 4, 6)
    for tol in (1e-6, 1e-8):
        for margin in (0.0, 1e-3):
            def run(tol: float = tol, margin: float = margin) -> object:
                return robot.check_path(a, b, tolerance=tol, min_clearance=margin)

            c = run()
            t = best_of(run, repeat=5)
            print(f"check_path across the workspace, tolerance {tol:g} m, min_clearance {margin:g} m: "
                  f"{fmt_time(t)}, {c.n_checked} poses ({c.n_checked / (c.motion_bound * 1e3):.2f} per mm), "
                  f"{'ok' if c.ok else 'refused at ' + format(c.first_violation.fraction, '.6f')}")
    up = Pose(z=4.3e-3)
    for tol in (1e-6, 1e-8):
        h = robot.check_path(Pose(), up, tolerance=tol)
        t = best_of(lambda tol=tol: robot.check_path(Pose(), up, tolerance=tol), repeat=5)
        z = h.first_violation.fraction * up.z
        print(f"check_path into the pole piece, tolerance {tol:g} m: {fmt_time(t)}, {h.n_checked} poses, "
              f"contact found at z = {z * 1e3:.9f} mm (gap {GAP * 1e3:g} mm, error {abs(z - GAP):.1e} m)")


if __name__ == "__main__":
    main()
