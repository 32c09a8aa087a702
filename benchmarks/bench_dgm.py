"""DGM speed: warm Newton, every mode, batches, projection, CasADi, scipy's fsolve.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_dgm.py`` (pins numpy's BLAS
to one thread); ``--census`` adds the assembly-mode census quoted in
``smarpod_pin/dgm/modes.py``; ``--quick`` skips the batches, the projection and CasADi.
Targets: warm ``dgm`` <= 30 us, ``dgm_all`` <= 100 us, >= 20x faster than
``scipy.optimize.fsolve`` on the same equations.

The single-call figures are given for both paths of :class:`smarpod_pin.dgm.DGMSolver`:
the compiled kernel (C, the default when it builds) and the Python path
(``kernel=False``). The fsolve comparison is like for like: the same three distance
equations and their analytic Jacobian, the same warm start, both solvers run to the
rounding level (fsolve ``xtol=1e-14``, Newton ``tol=1e-15`` m; the final residuals are
printed); fsolve is given three sets of callbacks, the fastest of which sets the ratio.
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
from smarpod_pin.dgm import DGMSolver, ModeSolver, census

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from conftest import smooth_trajectory  # the tests' trajectory


def trajectory(robot: SmarPod, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The tests' smooth trajectory of ``n`` poses and its actuator values (n, 3, 2)."""
    P = smooth_trajectory(n)
    return P, robot.igm_batch(P)[:, :, :2].copy()


def single_calls(robot: SmarPod, qa_list: list[np.ndarray]) -> dict[str, float]:
    """Warm, cold and every-mode latencies of ``robot.dgm`` with its current solver."""
    state = {"prev": robot.dgm(qa_list[0])}

    def warm_loop() -> None:
        prev = state["prev"]
        for qa in qa_list:
            prev = robot.dgm(qa, guess=prev)
            prev.pose  # noqa: B018 - the pose is built in the call; read it as a caller would
        state["prev"] = robot.dgm(qa_list[0])

    t = {"warm": best_of(warm_loop, repeat=7) / len(qa_list)}
    res = robot.dgm(qa_list[0])
    pose_guess = res.pose
    t["warm_pose"] = best_of(lambda: robot.dgm(qa_list[1], guess=pose_guess).pose, repeat=7, number=5000)
    qa = qa_list[700]
    t["cold"] = best_of(lambda: robot.dgm(qa).pose, repeat=7, number=2000)
    t["all"] = best_of(lambda: robot.dgm_all(qa), repeat=7, number=2000)
    t["all_pose"] = best_of(lambda: [m.pose for m in robot.dgm_all(qa)], repeat=7, number=2000)
    return t


def lean_callbacks(dgm: DGMSolver, b: list[float]) -> tuple:
    """The distance errors and their Jacobian in plain floats, coefficients precomputed."""
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = dgm.coefficients(b)
    uA, uB, uC = dgm._uu
    kAB, kBC, kCA = dgm._uij
    iAB, iBC, iCA = dgm._inv2d

    def fun(s: np.ndarray) -> list[float]:
        x, y, z = s.tolist()
        return [
            (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB,
            (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC,
            (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA,
        ]

    def jac(s: np.ndarray) -> list[list[float]]:
        x, y, z = s.tolist()
        return [
            [2.0 * (c1 + x * uA - y * kAB) * iAB, 2.0 * (-c2 + y * uB - x * kAB) * iAB, 0.0],
            [0.0, 2.0 * (c4 + y * uB - z * kBC) * iBC, 2.0 * (-c5 + z * uC - y * kBC) * iBC],
            [2.0 * (-c8 + x * uA - z * kCA) * iCA, 0.0, 2.0 * (c7 + z * uC - x * kCA) * iCA],
        ]

    return fun, jac


def numba_callbacks(dgm: DGMSolver, b: list[float]) -> tuple | None:
    """The same errors and Jacobian compiled by numba (``None`` without numba)."""
    try:
        from numba import njit
    except ImportError:
        return None

    @njit(cache=False)
    def fun(s: np.ndarray, C: np.ndarray) -> np.ndarray:
        x, y, z = s[0], s[1], s[2]
        uA, uB, uC, kAB, kBC, kCA = C[9], C[10], C[11], C[12], C[13], C[14]
        e = np.empty(3)
        e[0] = (C[0] + 2.0 * (x * C[1] - y * C[2]) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * C[15]
        e[1] = (C[3] + 2.0 * (y * C[4] - z * C[5]) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * C[16]
        e[2] = (C[6] + 2.0 * (z * C[7] - x * C[8]) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * C[17]
        return e

    @njit(cache=False)
    def jac(s: np.ndarray, C: np.ndarray) -> np.ndarray:
        x, y, z = s[0], s[1], s[2]
        J = np.zeros((3, 3))
        J[0, 0] = 2.0 * (C[1] + x * C[9] - y * C[12]) * C[15]
        J[0, 1] = 2.0 * (-C[2] + y * C[10] - x * C[12]) * C[15]
        J[1, 1] = 2.0 * (C[4] + y * C[10] - z * C[13]) * C[16]
        J[1, 2] = 2.0 * (-C[5] + z * C[11] - y * C[13]) * C[16]
        J[2, 2] = 2.0 * (C[7] + z * C[11] - x * C[14]) * C[17]
        J[2, 0] = 2.0 * (-C[8] + x * C[9] - z * C[14]) * C[17]
        return J

    C = np.array([*dgm.coefficients(b), *dgm._uu, *dgm._uij, *dgm._inv2d])
    fun(np.zeros(3), C)
    jac(np.zeros(3), C)
    return fun, jac, C


def compare_fsolve(robot: SmarPod, solvers: dict[str, DGMSolver], qa_list: list[np.ndarray]) -> None:
    """Like for like: our Newton and scipy's fsolve on the same 3 equations, same start."""
    dgm = robot._dgm
    # One trajectory step away from home (MINPACK bounds its first step by 100 |x|, so
    # from s ~ 0, as at home, fsolve stalls: that case is printed at the end).
    prev, nxt = robot.dgm(qa_list[700]), qa_list[701]
    b = dgm.lines(nxt.ravel().tolist())
    s0 = prev.passive
    s0t = tuple(s0.tolist())
    ours = robot.dgm(nxt, guess=prev)
    err_ours = np.abs(dgm.residual(ours.passive, b)).max()
    print(f"\nLike for like on one trajectory step: the 3 distance equations e(s) [m], start s0 = the "
          f"previous sample's passive values; Newton stops at max|e| <= 1e-15 m "
          f"({ours.iterations} iterations, final max|e| {err_ours:.1e} m), fsolve at xtol = 1e-14.")

    variants = {}
    variants["fsolve, callbacks DGMSolver.residual/.jacobian"] = (
        lambda s: dgm.residual(s, b), lambda s: dgm.jacobian(s, b), ())
    fun_l, jac_l = lean_callbacks(dgm, b)
    variants["fsolve, lean float callbacks (coefficients precomputed)"] = (fun_l, jac_l, ())
    nb = numba_callbacks(dgm, b)
    if nb is not None:
        variants["fsolve, numba-compiled callbacks"] = (nb[0], nb[1], (nb[2],))
    t_fs = {}
    for name, (fun, jac, extra) in variants.items():
        t_fs[name] = best_of(lambda f=fun, j=jac, a=extra: fsolve(f, s0, args=a, fprime=j, xtol=1e-14),
                             repeat=7, number=500)
        s_fs, info, ier, _ = fsolve(fun, s0, args=extra, fprime=jac, xtol=1e-14, full_output=True)
        err = np.abs(dgm.residual(s_fs, b)).max()
        print(f"  {name}: {fmt_time(t_fs[name])} ({info['nfev']} evaluations, {info['njev']} Jacobians, "
              f"ier {ier}, final max|e| {err:.1e} m, |s - s_dgm| {np.abs(s_fs - ours.passive).max():.1e} m)")
    fun_ref = variants["fsolve, callbacks DGMSolver.residual/.jacobian"][0]
    t_nj = best_of(lambda: fsolve(fun_ref, s0, xtol=1e-14), repeat=7, number=500)
    print(f"  fsolve, DGMSolver.residual, finite-difference Jacobian: {fmt_time(t_nj)}")
    best_name = min(t_fs, key=t_fs.get)
    t_best = t_fs[best_name]

    print(f"\n  ratios against the fastest fsolve ({fmt_time(t_best)}: {best_name.split(', ', 1)[1]}) "
          f"and against fsolve with the DGMSolver callbacks "
          f"({fmt_time(t_fs['fsolve, callbacks DGMSolver.residual/.jacobian'])}):")
    t_ref = t_fs["fsolve, callbacks DGMSolver.residual/.jacobian"]
    for label, solver in solvers.items():
        t_core = best_of(lambda sv=solver: sv.newton(b, s0t), repeat=7, number=20000)
        print(f"  solver core, our Newton ({label}) on the same equations: {fmt_time(t_core)} -> "
              f"fsolve / Newton = {t_best / t_core:.1f}x (fastest fsolve), {t_ref / t_core:.1f}x "
              f"(DGMSolver callbacks) (target >= 20x)")
    for label, solver in solvers.items():
        robot.__dict__["_dgm"] = solver  # the facade's solvers, swapped for the benchmark
        robot.__dict__["_dgm_modes"] = ModeSolver(solver)
        t_full = best_of(lambda: robot.dgm(nxt, guess=prev).pose, repeat=7, number=10000)
        print(f"  full call robot.dgm(q, guess=prev).pose ({label}: checks, Newton, placement, residual, "
              f"limits, mode, Pose): {fmt_time(t_full)} -> fsolve / full call = {t_best / t_full:.1f}x "
              f"(fastest fsolve), {t_ref / t_full:.1f}x (DGMSolver callbacks)")
    robot.__dict__["_dgm"] = dgm  # the facade's solvers, swapped for the benchmark
    robot.__dict__["_dgm_modes"] = ModeSolver(dgm)

    # The same 3 equations written plainly with numpy arrays, as a user would for fsolve.
    B = np.array(b).reshape(3, 3)
    u, d2 = dgm.u, dgm.d**2

    def fun_np(s: np.ndarray) -> np.ndarray:
        P = B + s[:, None] * u
        v = P[[0, 1, 2]] - P[[1, 2, 0]]
        return (np.einsum("ij,ij->i", v, v) - d2) / (2 * dgm.d)

    t_fs_np = best_of(lambda: fsolve(fun_np, s0, xtol=1e-14), repeat=7, number=500)
    print(f"  fsolve, the 3 equations in plain numpy, finite-difference Jacobian: {fmt_time(t_fs_np)}")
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
    print(f"  fsolve, the 9 Pinocchio closures in the 9 unknowns, finite-difference Jacobian: "
          f"{fmt_time(t_fs_pin)} (error {err_pin:.1e} m)")
    res = robot.dgm(qa_list[0])
    b0 = dgm.lines(qa_list[1].ravel().tolist())
    s_home, _, ier0, msg = fsolve(lambda s: dgm.residual(s, b0), res.passive, xtol=1e-14, full_output=True)
    err0 = np.abs(s_home - robot.dgm(qa_list[1], guess=res).passive).max()
    print(f"  fsolve from home (s ~ 0): ier {ier0}, error {err0:.1e} m ({msg.strip()[:60]}...)")


def results(n: int = 100_000) -> list[dict[str, object]]:
    """Rows of the performance table: warm dgm, dgm_batch per pose, fsolve on the same equations."""
    from conftest import random_poses_within_travel

    robot = SmarPod.nominal()
    P = random_poses_within_travel(robot, n, seed=3)
    Q = robot.igm_batch(P)[:, :, :2].copy()
    robot.dgm_batch(Q[:10])  # warm (bench_fresh times the calls of a fresh process)
    prev = robot.dgm(Q[0])
    t_warm = best_of(lambda: robot.dgm(Q[1], guess=prev).pose, repeat=7, number=20000)
    t_cold = best_of(lambda: robot.dgm(Q[1]).pose, repeat=7, number=20000)
    t_b = best_of(lambda: robot.dgm_batch(Q), repeat=3) / n
    t_w = best_of(lambda: robot.dgm_batch(Q, workers=2), repeat=3) / n
    py = DGMSolver(robot.assembly, robot.maps, robot.limits, kernel=False)
    from smarpod_pin.dgm.selection import solve_batch

    t_np = best_of(lambda: solve_batch(py, ModeSolver(py), Q), repeat=3) / n
    dgm = robot._dgm
    nxt = Q[2]
    b = dgm.lines(nxt.ravel().tolist())
    s0 = robot.dgm(Q[1]).passive
    fun, jac = lean_callbacks(dgm, b)
    t_fs = best_of(lambda: fsolve(fun, s0, fprime=jac, xtol=1e-14), repeat=7, number=500)
    t_core = best_of(lambda: dgm.newton(b, tuple(s0.tolist())), repeat=7, number=20000)
    path = "compiled (C)" if dgm.uses_kernel else "Python (no C compiler)"
    start = robot.dgm(Q[1])  # fsolve's start too: the same equations from the same passive values
    t_call = best_of(lambda: robot.dgm(nxt, guess=start), repeat=7, number=20000)
    rows = [
        {"what": f"`dgm`, warm (guess = previous result, `.pose` read), {path}", "figure": fmt_time(t_warm),
         "baseline": "", "ratio": "", "target": "<= 10 us", "ok": t_warm <= 10e-6},
        {"what": "`dgm`, no guess (the feasible mode nearest home)", "figure": fmt_time(t_cold),
         "baseline": "", "ratio": "", "target": "", "ok": True},
        {"what": f"`dgm_batch`, N = {n:.0e} within travel, default selection, per pose",
         "figure": fmt_time(t_b),
         "baseline": f"warm `dgm` {fmt_time(t_warm)}", "ratio": f"{t_b / t_warm:.2f}x", "target": "<= 0.33x",
         "ok": t_b <= t_warm / 3},
        {"what": "`dgm_batch`, `workers=2`, per pose", "figure": fmt_time(t_w), "baseline": f"one thread "
         f"{fmt_time(t_b)}", "ratio": f"{t_b / t_w:.2f}x", "target": "", "ok": True},
        {"what": "`dgm_batch`, numpy path, per pose", "figure": fmt_time(t_np), "baseline": "",
         "ratio": "", "target": "", "ok": True},
        {"what": f"`robot.dgm(q, guess=previous)` itself (checks, Newton, placement, limits, pose), {path}",
         "figure": fmt_time(t_call),
         "baseline": f"`scipy.optimize.fsolve` on the 3 equations {fmt_time(t_fs)}",
         "ratio": f"{t_fs / t_call:.1f}x faster", "target": ">= 20x", "ok": t_fs / t_call >= 20},
        {"what": "DGM Newton alone on the 3 distance equations", "figure": fmt_time(t_core),
         "baseline": f"`scipy.optimize.fsolve`, analytic Jacobian {fmt_time(t_fs)}",
         "ratio": f"{t_fs / t_core:.0f}x faster", "target": ">= 20x", "ok": t_fs / t_core >= 20},
    ]
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--census", action="store_true", help="also count the modes over the workspace")
    parser.add_argument("--quick", action="store_true", help="skip batches, projection and CasADi")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="The iteration is not making good progress")
    warnings.filterwarnings("ignore", message="xtol=")
    robot = SmarPod.nominal()
    dgm = robot._dgm
    solvers = {"compiled kernel": dgm} if dgm.uses_kernel else {}
    python_path = DGMSolver(robot.assembly, robot.maps, robot.limits, kernel=False)
    solvers["Python path"] = dgm if not dgm.uses_kernel else python_path
    if dgm.uses_kernel:
        print("the compiled C kernel is the default; the Python path for reference")
    else:
        print("no C compiler: Python path only")

    # -- single calls, both paths -----------------------------------------------------------
    _, Q = trajectory(robot, 2000)
    qa_list = list(Q)
    res = robot.dgm(qa_list[0])
    print(f"(iterations on the trajectory: {res.iterations} for sample 0 from home, "
          f"{robot.dgm(qa_list[1], guess=res).iterations} warm)")
    times = {}
    for label, solver in solvers.items():
        robot.__dict__["_dgm"] = solver  # the facade's solvers, swapped for the benchmark
        robot.__dict__["_dgm_modes"] = ModeSolver(solver)
        times[label] = t = single_calls(robot, qa_list)
        print(f"[{label}]")
        print(f"  dgm warm (guess = previous result, .pose read): {fmt_time(t['warm'])} per call "
              f"(target <= 30 us)")
        print(f"  dgm warm (guess = a Pose): {fmt_time(t['warm_pose'])} per call")
        print(f"  dgm cold (no guess: every mode, the feasible one): {fmt_time(t['cold'])} per call")
        print(f"  dgm_all: {fmt_time(t['all'])} per call, {len(robot.dgm_all(qa_list[700]))} real modes "
              f"(target <= 100 us); with every .pose built: {fmt_time(t['all_pose'])}")
    robot.__dict__["_dgm"] = dgm  # the facade's solvers, swapped for the benchmark
    robot.__dict__["_dgm_modes"] = ModeSolver(dgm)
    if len(times) == 2:
        a, b = times["compiled kernel"], times["Python path"]
        print(f"  kernel gain: warm {b['warm'] / a['warm']:.1f}x, dgm_all {b['all'] / a['all']:.2f}x")
    qa = qa_list[700]
    t_roots = best_of(lambda: ModeSolver(dgm).roots(dgm.lines(qa.ravel().tolist())), repeat=7, number=5000)
    print(f"  of dgm_all, the eigenvalue method (8 complex roots): {fmt_time(t_roots)}")

    # -- scipy fsolve on the same equations -----------------------------------------------
    compare_fsolve(robot, solvers, qa_list)
    if args.quick:
        return
    t_warm = times[next(iter(solvers))]["warm"]

    # -- projection on Pinocchio ----------------------------------------------------------
    print()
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

    if args.census:
        census_report(robot)


def census_report(robot: SmarPod) -> None:
    """The numbers of ``smarpod_pin/dgm/modes.py``'s docstring."""
    from conftest import random_poses_within_travel

    print("\nhome:")
    for m in robot.dgm_all(np.zeros((3, 2))):
        s_mm = np.round(m.passive * 1e3, 2)
        print(f"  mode {m.mode} ({m.mode_name}): s = {s_mm} mm, feasible {m.feasible}")
    P = random_poses_within_travel(robot, 20_000, seed=7)
    print("\nrandom poses within travel (tests/conftest.py box, seed 7):")
    print(census(ModeSolver(robot._dgm), robot.igm_batch(P)[:, :, :2]).summary())
    Qu = np.random.default_rng(3).uniform(-6e-3, 6e-3, (20_000, 3, 2))
    print("\nactuators uniform in the travel box +-6 mm (seed 3):")
    print(census(ModeSolver(robot._dgm), Qu).summary())


if __name__ == "__main__":
    main()
