"""DGM speed (issue 3): warm Newton, every mode, batches, projection, CasADi, scipy's fsolve.

Run: ``.venv/bin/python benchmarks/bench_dgm.py`` (pins numpy's BLAS to one thread);
``--census`` adds the assembly-mode census quoted in ``smarpod_pin/dgm_modes.py``.
Targets: warm ``dgm`` <= 30 us, ``dgm_all`` <= 100 us, >= 20x faster than
``scipy.optimize.fsolve`` on the same equations.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import warnings

import numpy as np
import pinocchio as pin
from _timing import best_of, fmt_time
from scipy.optimize import fsolve

from smarpod_pin import Pose, SmarPod

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))


def trajectory(robot: SmarPod, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A closed trajectory of ``n`` poses (steps of a few um) and its actuator values (n, 3, 2)."""
    t = np.linspace(0.0, 1.0, n)
    P = np.stack(
        [
            2e-3 * np.sin(2 * np.pi * t),
            2e-3 * np.sin(4 * np.pi * t),
            1e-3 * np.sin(6 * np.pi * t),
            0.05 * np.sin(2 * np.pi * t),
            0.05 * np.sin(6 * np.pi * t),
            0.1 * t,
        ],
        axis=1,
    )
    return P, robot.igm_batch(P)[:, :, :2].copy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--census", action="store_true", help="also count the modes over the workspace")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="The iteration is not making good progress")
    warnings.filterwarnings("ignore", message="xtol=")
    robot = SmarPod.nominal()
    dgm = robot._dgm

    # -- single warm dgm along a trajectory (guess = previous result), pose read --------
    _, Q = trajectory(robot, 2000)
    qa_list = list(Q)
    state = {"prev": robot.dgm(qa_list[0])}

    def warm_loop() -> None:
        prev = state["prev"]
        for qa in qa_list:
            prev = robot.dgm(qa, guess=prev)
            prev.pose  # noqa: B018 - materialise the Pose (lazy), as a caller would
        state["prev"] = robot.dgm(qa_list[0])

    t_warm = best_of(warm_loop, repeat=7) / len(qa_list)
    print(f"dgm warm (guess = previous result, .pose read): {fmt_time(t_warm)} per call (target <= 30 us)")
    res = robot.dgm(qa_list[0])
    print(f"  iterations per call on this trajectory: {res.iterations} cold, "
          f"{robot.dgm(qa_list[1], guess=res).iterations} warm")
    pose_guess = res.pose
    t_warm_pose = best_of(lambda: robot.dgm(qa_list[1], guess=pose_guess).pose, repeat=7, number=5000)
    print(f"dgm warm (guess = a Pose): {fmt_time(t_warm_pose)} per call")
    qa = qa_list[700]
    t_cold = best_of(lambda: robot.dgm(qa).pose, repeat=7, number=2000)
    print(f"dgm cold (no guess: every mode, the feasible one): {fmt_time(t_cold)} per call")

    # -- every mode -----------------------------------------------------------------------
    t_all = best_of(lambda: robot.dgm_all(qa), repeat=7, number=2000)
    n_modes = len(robot.dgm_all(qa))
    print(f"dgm_all: {fmt_time(t_all)} per call, {n_modes} real modes (target <= 100 us)")
    t_all_p = best_of(lambda: [m.pose for m in robot.dgm_all(qa)], repeat=7, number=2000)
    print(f"dgm_all + every .pose built: {fmt_time(t_all_p)} per call")
    t_roots = best_of(lambda: dgm.modes.roots(dgm.lines(qa.ravel().tolist())), repeat=7, number=5000)
    print(f"  of which the eigenvalue method (8 complex roots): {fmt_time(t_roots)}")

    # -- projection on Pinocchio ----------------------------------------------------------
    t_proj = best_of(lambda: robot.dgm_projection(qa, res), repeat=5, number=300)
    print(f"dgm_projection (Pinocchio, warm): {fmt_time(t_proj)} per call, "
          f"{robot.dgm_projection(qa, res).iterations} iterations; ratio / dgm warm {t_proj / t_warm:.0f}x")

    # -- batches --------------------------------------------------------------------------
    N = 10_000
    _, QN = trajectory(robot, N)
    for label, kw in (
        ("track from home (vectorised Newton)", {"guess": Pose()}),
        ("feasible mode (batched eigen method)", {}),
        ("warm start along the trajectory", {"warm_start": True}),
    ):
        t = best_of(lambda kw=kw: robot.dgm_batch(QN, **kw), repeat=3)
        print(f"dgm_batch N = {N}, {label}: {fmt_time(t)} -> {N / t:.3g} samples/s ({fmt_time(t / N)} each)")

    # -- CasADi ---------------------------------------------------------------------------
    cas = robot.dgm_casadi()
    near = robot.dgm(qa_list[699])  # the previous trajectory sample: a warm start for qa
    exact = robot.dgm(qa, guess=near)
    sol = cas.solve(qa, guess=near)
    t_rf = best_of(lambda: cas.solve(qa, guess=near), repeat=5, number=200)
    print(f"CasADi rootfinder (newton, warm): {fmt_time(t_rf)} per call, {sol.iterations} iterations")
    t_rf_home = best_of(lambda: cas.solve(qa), repeat=5, number=200)
    its = cas.solve(qa).iterations
    print(f"CasADi rootfinder (from home): {fmt_time(t_rf_home)} per call, {its} iterations")
    ip = cas.solve(qa, guess=near, method="ipopt")
    t_ip = best_of(lambda: cas.solve(qa, guess=near, method="ipopt"), repeat=3, number=30)
    print(f"CasADi IPOPT (bounded NLP, warm): {fmt_time(t_ip)} per call, {ip.iterations} iterations")
    print(f"  |CasADi - Newton| passive: rootfinder {np.abs(sol.passive - exact.passive).max():.1e} m, "
          f"IPOPT {np.abs(ip.passive - exact.passive).max():.1e} m")
    print(f"  ratios: rootfinder / dgm warm {t_rf / t_warm:.0f}x, IPOPT / dgm warm {t_ip / t_warm:.0f}x")

    # -- scipy fsolve on the same equations -----------------------------------------------
    # One trajectory step away from home (MINPACK bounds its first step by 100 |x|, so
    # from s ~ 0, as at home, fsolve stalls: that case is printed too).
    prev, nxt = robot.dgm(qa_list[700]), qa_list[701]
    b = dgm.lines(nxt.ravel().tolist())
    s0 = prev.passive

    def fun(s: np.ndarray) -> np.ndarray:
        return dgm.residual(s, b)

    def jac(s: np.ndarray) -> np.ndarray:
        return dgm.jacobian(s, b)

    t_fs = best_of(lambda: fsolve(fun, s0, fprime=jac, xtol=1e-14), repeat=7, number=500)
    t_fs_nj = best_of(lambda: fsolve(fun, s0, xtol=1e-14), repeat=7, number=500)
    s_fs, info, ier, _ = fsolve(fun, s0, fprime=jac, xtol=1e-14, full_output=True)
    ours = robot.dgm(nxt, guess=prev)
    print(f"scipy fsolve (analytic Jacobian, same start, equations only): {fmt_time(t_fs)} "
          f"({info['nfev']} evaluations, ier {ier}); without Jacobian: {fmt_time(t_fs_nj)}; "
          f"|s_fsolve - s_dgm| = {np.abs(s_fs - ours.passive).max():.1e} m")
    t_same = best_of(lambda: robot.dgm(nxt, guess=prev).pose, repeat=7, number=5000)
    print(f"dgm warm on that step (incl. pose, {ours.iterations} iterations): {fmt_time(t_same)} -> "
          f"ratio fsolve / dgm = "
          f"{t_fs / t_same:.1f}x with Jacobian, {t_fs_nj / t_same:.1f}x without (target >= 20x)")
    t_newton = best_of(lambda: dgm.newton(b, tuple(s0)), repeat=7, number=5000)
    print(f"  equations only (our Newton on the same 3 equations, same start): {fmt_time(t_newton)} -> "
          f"ratio fsolve / Newton = {t_fs / t_newton:.1f}x")
    # The same 3 equations written plainly with numpy arrays, as a user would for fsolve.
    B = np.array(b).reshape(3, 3)
    u, d2 = dgm.u, dgm.d**2

    def fun_np(s: np.ndarray) -> np.ndarray:
        P = B + s[:, None] * u
        v = P[[0, 1, 2]] - P[[1, 2, 0]]
        return (np.einsum("ij,ij->i", v, v) - d2) / (2 * dgm.d)

    t_fs_np = best_of(lambda: fsolve(fun_np, s0, xtol=1e-14), repeat=7, number=500)
    print(f"scipy fsolve, the 3 equations in plain numpy, numerical Jacobian: {fmt_time(t_fs_np)} -> "
          f"ratio {t_fs_np / t_same:.1f}x")
    # The general formulation: the 9 Pinocchio closures in the 9 unknowns (passive joints and
    # platform free-flyer, along pin.integrate from the previous configuration).
    proj = robot._dgm_projection
    q_prev = robot.configuration_from(prev.q, prev.placement)
    q_prev[proj.idx_act_q] = nxt.ravel()

    def fun_pin(z: np.ndarray) -> np.ndarray:
        dv = np.zeros(robot.model.nv)
        dv[proj.unknown_v] = z
        return proj.residual(pin.integrate(robot.model, q_prev, dv))

    z_fs = fsolve(fun_pin, np.zeros(9), xtol=1e-14)
    dv = np.zeros(robot.model.nv)
    dv[proj.unknown_v] = z_fs
    err_pin = np.abs(robot.joints_of(pin.integrate(robot.model, q_prev, dv))[:, 2] - ours.passive).max()
    t_fs_pin = best_of(lambda: fsolve(fun_pin, np.zeros(9), xtol=1e-14), repeat=5, number=100)
    print(f"scipy fsolve, the 9 Pinocchio closures in the 9 unknowns, numerical Jacobian: "
          f"{fmt_time(t_fs_pin)} "
          f"(error {err_pin:.1e} m) -> ratio {t_fs_pin / t_same:.0f}x")
    b0 = dgm.lines(qa_list[1].ravel().tolist())
    s_home, _, ier0, msg = fsolve(lambda s: dgm.residual(s, b0), res.passive, xtol=1e-14, full_output=True)
    err0 = np.abs(s_home - robot.dgm(qa_list[1], guess=res).passive).max()
    print(f"  fsolve from home (s ~ 0): ier {ier0}, error {err0:.1e} m ({msg.strip()[:60]}...)")

    if args.census:
        census_report(robot)


def census_report(robot: SmarPod) -> None:
    """The numbers of ``smarpod_pin/dgm_modes.py``'s docstring."""
    from conftest import random_poses_within_travel

    from smarpod_pin.dgm_modes import census

    print("\nhome:")
    for m in robot.dgm_all(np.zeros((3, 2))):
        s_mm = np.round(m.passive * 1e3, 2)
        print(f"  mode {m.mode} ({m.mode_name}): s = {s_mm} mm, feasible {m.feasible}")
    P = random_poses_within_travel(robot, 20_000, seed=7)
    print("\nrandom poses within travel (tests/conftest.py box, seed 7):")
    print(census(robot, robot.igm_batch(P)[:, :, :2]).summary())
    Qu = np.random.default_rng(3).uniform(-6e-3, 6e-3, (20_000, 3, 2))
    print("\nactuators uniform in the travel box +-6 mm (seed 3):")
    print(census(robot, Qu).summary())


if __name__ == "__main__":
    main()
