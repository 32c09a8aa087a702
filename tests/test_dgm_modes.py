"""Every assembly mode: eigenvalue method against multi-start Newton and Pinocchio.

Tolerances: each mode is polished by the Newton of ``smarpod_pin.dgm`` (stop at
distance errors <= TOL = 1e-15 m), so its closure residual is ~1e-16 m and the
required 1e-12 m holds with margin. Two solutions are the same mode when they agree
to DEDUP = 1e-9 m: far below the smallest distance between two distinct modes met
here (> 1 mm) and far above the Newton precision.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel

import smarpod_pin.dgm.modes as dm
from smarpod_pin import NoFeasibleAssemblyError, Pose, UnknownOptionError
from smarpod_pin.dgm import TOL, DGMSolver, ModeSolver
from smarpod_pin.dgm.modes import DEDUP, census
from smarpod_pin.dgm.selection import select

CLOSURE = 1e-12  # the required bound [m]


def multistart(robot, qa: np.ndarray, n: int = 600, seed: int = 0) -> np.ndarray:
    """Distinct real solutions found by vectorised Newton from ``n`` random starts in +-80 mm."""
    dgm = DGMSolver(robot.assembly, robot.maps, robot.limits)
    rng = np.random.default_rng(seed)
    Bl = np.broadcast_to(dgm.lines_batch(np.asarray(qa, dtype=float).reshape(1, 3, 2))[0], (n, 3, 3))
    S, _, ok = dgm.newton_batch(Bl, rng.uniform(-0.08, 0.08, (n, 3)), max_iter=100)
    sols: list[np.ndarray] = []
    for s in S[ok]:
        if all(np.abs(s - t).max() > DEDUP for t in sols):
            sols.append(s)
    return np.array(sols)


def _same_sets(a: np.ndarray, b: np.ndarray) -> bool:
    if len(a) != len(b):
        return False
    return all(np.abs(b - x).max(axis=1).min() <= DEDUP for x in a)


def _actuator_samples(robot) -> list[np.ndarray]:
    rng = np.random.default_rng(5)
    P = random_poses_within_travel(robot, 6, seed=21)
    inside = [robot.igm(Pose.from_array(p))[:, :2] for p in P]
    box = list(rng.uniform(-6e-3, 6e-3, (40, 3, 2)))
    return [np.zeros((3, 2)), *inside, *box]


def test_as_many_modes_as_multistart_newton(robot):
    counts = set()
    for qa in _actuator_samples(robot):
        modes = robot.dgm_all(qa)
        S = np.array([m.passive for m in modes])
        ref = multistart(robot, qa)
        msg = f"{len(S)} modes by the eigen method, {len(ref)} by multi-start at {qa.ravel()}"
        assert _same_sets(S, ref), msg
        counts.add(len(S))
    assert 8 in counts and min(counts) < 8  # the sample exercises fewer-than-8 cases too


def test_each_mode_closes_the_loops_in_pinocchio(robot):
    for qa in _actuator_samples(robot)[:12]:
        for m in robot.dgm_all(qa):
            q_pin = robot.configuration_from(m.q, m.placement)
            r = np.linalg.norm(robot.closure_residual(q_pin), axis=1).max()
            assert r <= CLOSURE and m.residual <= CLOSURE
            np.testing.assert_allclose(robot.joints_of(q_pin)[:, :2], qa, atol=0)
            # Its pose gives back its joints through the IGM (the inverse of this mode).
            np.testing.assert_allclose(robot.igm(m.pose), m.q, rtol=0, atol=CLOSURE)


def test_home_modes_and_codes(robot):
    modes = robot.dgm_all(np.zeros((3, 2)))
    assert len(modes) == 8 and sorted(m.mode for m in modes) == list(range(8))
    assert modes[0].feasible and modes[0].mode == 0 and sum(m.feasible for m in modes) == 1
    np.testing.assert_allclose(modes[0].passive, 0.0, atol=CLOSURE)
    # 3-fold symmetry: the passive values of the one-folded modes are permutations of each other.
    one = sorted((m for m in modes if m.mode in (1, 2, 4)), key=lambda m: m.mode)
    for k, m in enumerate(one):
        assert np.argmax(m.passive) == k
        np.testing.assert_allclose(np.sort(m.passive), np.sort(one[0].passive), atol=1e-12)


def test_order_and_selection(robot):
    qa = robot.igm(Pose.from_mm_deg(x=1.0, ry=3.0))[:, :2]
    modes = robot.dgm_all(qa)
    feas = [m.feasible for m in modes]
    assert feas == sorted(feas, reverse=True)
    norms = [float(np.linalg.norm(m.passive)) for m in modes if not m.feasible]
    assert norms == sorted(norms)
    target = modes[-1]
    assert select(modes, "nearest", target.passive) is target
    assert select(modes, "feasible", target.passive) is modes[0]
    assert select(modes, "nearest") is modes[0]
    with pytest.raises(UnknownOptionError):
        select(modes, "first")
    with pytest.raises(NoFeasibleAssemblyError):
        select(modes[1:], "feasible")


def test_stetter_eigenvalues_are_the_linear_form_at_the_roots(robot):
    ms = ModeSolver(DGMSolver(robot.assembly, robot.maps, robot.limits))
    qa = robot.igm(Pose.from_mm_deg(y=0.7, rz=2.0))[:, :2].ravel().tolist()
    b = ms.dgm.lines(qa)
    A = ms.multiplication_matrix(ms.coefficients(b))
    lam = np.sort_complex(np.linalg.eigvals(A))
    roots = ms.real_passive(b)
    assert len(roots) == 8
    f = np.sort(np.array([np.dot(dm.KAPPA, r[:3]) / ms.scale for r in roots]))
    # Eigenvalues of a nonsymmetric 8 x 8 with O(1) entries and distinct eigenvalues:
    # error ~ eps * |A| * cond(V), 1e-13 to 1e-12 here; 1e-9 allows cond(V) up to 1e6.
    np.testing.assert_allclose(np.sort(lam.real), f, atol=1e-9)
    assert np.abs(lam.imag).max() <= 1e-9


def test_batch_enumeration_matches_single(robot):
    ms = ModeSolver(DGMSolver(robot.assembly, robot.maps, robot.limits))
    dgm = ms.dgm
    samples = _actuator_samples(robot)
    Qa = np.array(samples)
    S, _, valid = ms.solve_batch(dgm.lines_batch(Qa), TOL)
    for k, qa in enumerate(samples):
        single = np.array([r[:3] for r in ms.real_passive(dgm.lines(qa.ravel().tolist()))])
        assert _same_sets(S[k][valid[k]], single)
        assert np.isnan(S[k][~valid[k]]).all()


def test_numpy_eig_fallback(robot):
    ms = ModeSolver(DGMSolver(robot.assembly, robot.maps, robot.limits))
    b = ms.dgm.lines(robot.igm(Pose.from_mm_deg(x=-1.0, rx=2.0))[:, :2].ravel().tolist())
    A = ms.multiplication_matrix(ms.coefficients(b))
    roots = [(V[1:4] / V[0]).T.real for V in (dm.eigenvectors(A), dm.eigenvectors(A, lapack=False))]
    assert _same_sets(roots[0], roots[1])


def test_census_of_poses_within_travel(robot):
    P = random_poses_within_travel(robot, 300, seed=4)
    ms = ModeSolver(DGMSolver(robot.assembly, robot.maps, robot.limits))
    c = census(ms, robot.igm_batch(P)[:, :, :2], chunk=128, progress=False)
    # The documented finding (module docstring): inside the travel box, 8 real modes and
    # exactly one feasible, the working mode (code 0), far from the others.
    assert c.n == 300 and c.real_counts[8] == 300 and c.feasible_counts[1] == 300
    assert c.feasible_codes[0] == 300 and c.min_separation > 20e-3 and c.min_fold_margin < -5e-3
    assert "feasible modes" in c.summary()
