r"""Every limit check agrees at the limit boundary, with the shared tolerance of :mod:`smarpod_pin.limits`.

Construction. From poses within travel (:func:`conftest.random_poses_within_travel`)
along random directions :math:`d` (in box units: 4, 4, 2 mm, 8, 8, 8 deg), the
violation of pose :math:`P_0 + s\,d` in units of the tolerances is

.. math:: g(s) = \max\Big( \max_{ij} \frac{\max(q_{ij} - q_{hi,ij},\ q_{lo,ij} - q_{ij})}
          {\varepsilon_q},\ \frac{\theta - \theta_{max}}{\varepsilon_\theta} \Big)

(:math:`\varepsilon_q` = ``LIMIT_TOL`` [m], :math:`\varepsilon_\theta` = ``TILT_TOL`` [rad];
``q`` the exact IGM, :math:`\theta` the rotule tilt). The largest scale still within
every limit, :math:`g(s) \le 0`, is bisected to a relative :math:`2^{-64}`, then around
it the scales where :math:`g = \tau` for :math:`\tau \in \{-10, -0.1, 0, 0.1, 10\}`:
points just inside and just outside the limit by a tenth and ten times the tolerance,
and on the limit itself (:math:`g \le 0` by the batched IGM, where without a tolerance
the paths, rounding differently, disagreed). A point at :math:`\tau = 0.1` (outside by
a tenth of the tolerance) must be within for every check, one at :math:`\tau = 10`
violated.

Paths compared on every point: ``check_limits(igm(pose), pose)``, ``reachable``,
``reachable_batch``, ``limits.within(igm_batch)``, the DGM (``robot.dgm`` with the
feasible-mode rule, ``dgm_batch``, and :class:`~smarpod_pin.dgm.DGMSolver`'s ``solve`` and
``track`` with the compiled kernel and in Python), and the constant-orientation
polytope (``contains``, ``tilt_ok``, ``check``). The nominal robot's tilt limit (30 deg)
is out of reach of its travels, so a second robot with a 6 deg tilt limit puts the
tilt on the boundary.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_poses_within_travel

import smarpod_pin
from smarpod_pin import Pose, SmarPod
from smarpod_pin.dgm import DGMSolver
from smarpod_pin.exceptions import ActuatorLimitError, NoFeasibleAssemblyError
from smarpod_pin.limits import LIMIT_TOL, TILT_TOL, rotule_tilt

#: Signed distance beyond the limit of the test points, in units of the tolerance.
TARGETS: tuple[float, ...] = (-10.0, -0.1, 0.0, 0.1, 10.0)
#: Box units of the ray directions [m, m, m, rad, rad, rad].
BOX = np.array([4e-3, 4e-3, 2e-3, *np.radians([8.0, 8.0, 8.0])])
#: Columns of the violation components: actuator travels, passive travels, rotule tilt.
ACT, PAS, TILT = 0, 1, 2


def _components(robot: SmarPod, P: np.ndarray) -> np.ndarray:
    """Violation (N, 3) of poses ``P`` (N, 6) in tolerance units: actuators, passives, tilt."""
    Q = robot.igm_batch(P)
    lim = robot.limits
    over = np.maximum(Q - lim.upper, lim.lower - Q) / LIMIT_TOL  # (N, 3, 3), > 0 outside
    R, _ = robot.rigid_motions(P)
    tilt = (np.asarray(rotule_tilt(R)) - lim.rotule_tilt_max) / TILT_TOL
    return np.stack([over[:, :, :2].max(axis=(1, 2)), over[:, :, 2].max(axis=1), tilt], axis=1)


def _g(robot: SmarPod, P0: np.ndarray, D: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``g`` (N,) at scales ``s`` (N,) of the rays ``P0 + s D``."""
    return _components(robot, P0 + s[:, None] * D).max(axis=1)


def _level(robot: SmarPod, P0: np.ndarray, D: np.ndarray, lo: np.ndarray, hi: np.ndarray, tau: float):
    """Bisect per ray the scale where ``g = tau`` from ``g(lo) <= tau < g(hi)``: the ends ``(lo, hi)``."""
    assert np.all(_g(robot, P0, D, lo) <= tau) and np.all(_g(robot, P0, D, hi) > tau)
    lo, hi = lo.copy(), hi.copy()
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        inside = _g(robot, P0, D, mid) <= tau
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return lo, hi


def _widen(robot: SmarPod, P0: np.ndarray, D: np.ndarray, s0: np.ndarray, tau: float) -> np.ndarray:
    """Scales ``s0 (1 -+ delta)`` (minus for ``tau`` < 0) past the level ``tau``, ``delta`` grown per ray."""
    sign = -1.0 if tau < 0 else 1.0
    delta = np.full(len(s0), 1e-6)
    for _ in range(8):
        s = s0 * (1.0 + sign * delta)
        g = _g(robot, P0, D, s)
        short = g > tau if tau < 0 else g <= tau
        if not short.any():
            return s
        delta[short] *= 10.0
    raise AssertionError("no bracket of the level")


def boundary_points(robot: SmarPod, n: int, seed: int, pose_scale: float = 1.0, rot_weight: float = 1.0):
    """Points (5 n, 6) at ``g = tau`` for each of the five :data:`TARGETS` (``tau``-major), and ``tau``."""
    rng = np.random.default_rng(seed)
    P0 = random_poses_within_travel(robot, 2 * n, seed=seed, scale=pose_scale)
    P0 = P0[_components(robot, P0).max(axis=1) < -1e6][:n]  # well inside every limit, tilt too
    assert len(P0) == n
    D = rng.normal(size=(n, 6)) * np.r_[1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight]
    D *= BOX / np.linalg.norm(D, axis=1, keepdims=True)
    out = np.ones(n)
    for _ in range(40):  # a scale outside on every ray
        far = _components(robot, P0 + out[:, None] * D).max(axis=1) <= 0.0
        if not far.any():
            break
        out[far] *= 2.0
    s_in, s_out = _level(robot, P0, D, np.zeros(n), out, 0.0)  # g(s_in) <= 0 < g(s_out)
    pts = []
    for tau in TARGETS:
        if tau < 0:
            lo, hi = _widen(robot, P0, D, s_in, tau), s_out
        else:
            lo, hi = s_in, _widen(robot, P0, D, s_out, tau)
        pts.append(P0 + _level(robot, P0, D, lo, hi, tau)[0][:, None] * D)
    return np.concatenate(pts), np.repeat(TARGETS, n)


def _low_tilt_robot(tmp: Path, tilt_deg: float) -> SmarPod:
    src = Path(smarpod_pin.__file__).parent / "data" / "smarpod_115_25.toml"
    text = src.read_text()
    old = "rotule_tilt_max = { value = 30.0,"
    assert text.count(old) == 1
    path = tmp / "low_tilt.toml"
    path.write_text(text.replace(old, f"rotule_tilt_max = {{ value = {tilt_deg},"))
    return SmarPod.from_files(path)


@pytest.fixture(scope="module", params=["nominal", "tilt 6 deg"])
def case(request, robot, tmp_path_factory):
    """(robot, points (M, 6), tau (M,), components (M, 3)) on the nominal and a low-tilt robot."""
    if request.param == "nominal":
        bot, (P, tau) = robot, boundary_points(robot, 1000, seed=11)
    else:
        bot = _low_tilt_robot(tmp_path_factory.mktemp("tilt"), 6.0)
        P, tau = boundary_points(bot, 200, seed=12, pose_scale=0.4, rot_weight=3.0)
    C = _components(bot, P)
    return bot, P, tau, C


def test_points_are_on_the_boundary(case):
    """The construction: each point at ``g = tau`` (to 1 %), every verdict clear of the tolerance.

    (The tilt resolves to about 1e-15 rad, one ulp of R_zz over sin(theta): 1e-3 TILT_TOL.)
    """
    robot, _, tau, C = case
    g = C.max(axis=1)
    assert np.all(np.abs(g - tau) <= 0.01 * np.abs(tau) + 0.005), np.abs(g - tau).max()
    # No component near the tolerance itself (then each limit's verdict is unambiguous).
    assert np.all((C <= 0.5) | (C >= 2.0))
    outside = tau > 1
    kinds = {k: int(np.sum(outside & (C[:, k] > 1))) for k in (ACT, PAS, TILT)}
    # Which limit each ray meets (seeds 11, 12): nominal 964 actuators, 36 passives; low tilt 25, 0, 175.
    if robot.limits.rotule_tilt_max > np.radians(20):  # nominal: the travels bound
        assert kinds[ACT] > 500 and kinds[PAS] >= 20 and kinds[TILT] == 0, kinds
    else:
        assert kinds[TILT] > 100, kinds


def test_igm_and_igm_batch_agree_bit_for_bit(case):
    robot, P, _, _ = case
    batch = robot.igm_batch(P)
    single = np.array([robot.igm(Pose(*p)) for p in P.tolist()])
    assert np.array_equal(single, batch), int(np.sum(np.any(single != batch, axis=(1, 2))))
    # and for any batch size
    for n in (1, 3, 7):
        parts = np.concatenate([robot.igm_batch(P[i : i + n]) for i in range(0, 140, n)])
        assert np.array_equal(parts, batch[: len(parts)])


def test_limit_checks_agree(case):
    """check_limits, reachable, reachable_batch, within: tau 0.1 within, 10 violated; true limits reported."""
    robot, P, tau, C = case
    lim = robot.limits
    ok = C.max(axis=1) <= 1.0
    travel_ok = C[:, :2].max(axis=1) <= 1.0
    assert np.array_equal(ok, tau < 1)
    bad = []
    for k, p in enumerate(P.tolist()):
        pose = Pose(*p)
        viol = robot.check_limits(robot.igm(pose), pose)
        reach = robot.reachable(pose, collisions="none")
        if (not viol) != ok[k] or reach.ok != ok[k]:
            bad.append(k)
        for v in (*viol, *reach.limit_violations):  # the true value and limit, not the widened bound
            if v.unit == "rad":
                assert v.limit == lim.rotule_tilt_max and v.value > lim.rotule_tilt_max + TILT_TOL
            else:
                i, j = lim.leg_names.index(v.leg), lim.joint_names.index(v.joint)
                assert v.limit == (lim.lower if v.side == "lower" else lim.upper)[i, j]
                assert abs(v.value - v.limit) > LIMIT_TOL
    assert not bad, f"{len(bad)} of {len(P)} points disagree, tau {np.unique(tau[bad]).tolist()}"
    assert np.array_equal(robot.reachable_batch(P, collisions="none").ok, ok)
    assert np.array_equal(robot.limits.within(robot.igm_batch(P)), travel_ok)


def _outcome(solver: DGMSolver, qa: np.ndarray, s0: np.ndarray, track: bool) -> tuple[str, object]:
    try:
        r = solver.track(qa, tuple(s0)) if track else solver.solve(qa, tuple(s0))
    except ActuatorLimitError as exc:
        return "actuator", exc
    assert r is not None
    assert bool(r.violations) == (not r.feasible)
    return ("feasible" if r.feasible else "infeasible"), r


def test_dgm_agrees(case):
    """robot.dgm, dgm_batch and both DGMSolver paths (kernel, Python) give the verdict of check_limits."""
    robot, P, tau, C = case
    Q = robot.igm_batch(P)
    act_bad = C[:, ACT] > 1
    other_bad = (C[:, PAS] > 1) | (C[:, TILT] > 1)
    py = DGMSolver(robot.assembly, robot.maps, robot.limits, kernel=False)
    kn = DGMSolver(robot.assembly, robot.maps, robot.limits, kernel=None)
    expected = np.where(act_bad, "actuator", np.where(other_bad, "infeasible", "feasible"))
    bad = []
    for k in range(len(P)):
        qa, s = Q[k, :, :2], Q[k, :, 2]
        try:
            res = robot.dgm(qa)
            got = "feasible" if res.feasible else "infeasible"
            assert np.abs(res.q[:, 2] - s).max() < 1e-12  # the IGM's own mode
        except ActuatorLimitError as exc:
            got = "actuator"
            lim = robot.limits
            for v in exc.violations:  # the true limit of that actuator
                i, j = lim.leg_names.index(v.leg), lim.joint_names.index(v.joint)
                assert v.limit == (lim.lower if v.side == "lower" else lim.upper)[i, j]
        except NoFeasibleAssemblyError:
            got = "infeasible"
        outcomes = [_outcome(sv, qa, s, track) for sv in (py, kn) for track in (False, True)]
        if got != expected[k] or any(o[0] != expected[k] for o in outcomes):
            bad.append(k)
            continue
        if expected[k] != "actuator":  # kernel and Python: the same solution
            rs = [o[1] for o in outcomes]
            assert all(np.abs(r.passive - s).max() < 1e-12 for r in rs)
            assert len({r.violations for r in rs}) == 1
            true_limits = (*robot.limits.lower[:, 2], *robot.limits.upper[:, 2], robot.limits.rotule_tilt_max)
            assert all(v.limit in true_limits for v in rs[0].violations)
    assert not bad, f"{len(bad)} of {len(P)} points disagree, tau {np.unique(tau[bad]).tolist()}"
    # The vectorised path (result_batch): inputs within actuator travel at once, the others one by one.
    batch = robot.dgm_batch(Q[~act_bad, :, :2], select="track")
    assert np.abs(batch.q[:, :, 2] - Q[~act_bad, :, 2]).max() < 1e-12
    assert np.array_equal(batch.feasible, ~other_bad[~act_bad])
    for k in np.flatnonzero(act_bad):
        with pytest.raises(ActuatorLimitError):
            robot.dgm_batch(Q[k : k + 1, :, :2])


def test_polytope_agrees(case):
    """The constant-orientation polytope: contains, tilt_ok and check at each point's orientation."""
    robot, P, tau, C = case
    travel_ok = C[:, :2].max(axis=1) <= 1.0
    bad = []
    for k, p in enumerate(P.tolist()):
        ws = robot.constant_orientation_workspace(*p[3:])
        t = np.array(p[:3])
        if (
            bool(ws.contains(t)[0]) != travel_ok[k]
            or bool(ws.violated(t).any()) == travel_ok[k]
            or ws.tilt_ok != (C[k, TILT] <= 1.0)
            or bool(ws.check(t, collisions="none").ok[0]) != (tau[k] < 1)
        ):
            bad.append(k)
    assert not bad, f"{len(bad)} of {len(P)} points disagree, tau {np.unique(tau[bad]).tolist()}"
