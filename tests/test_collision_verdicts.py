"""Batch collision verdicts (exact tests + coal within the bands) against one coal pass per pose.

The reference is the checker's per-pose coal path (``CollisionChecker._colliding``,
``_penetrations``): coal's collision test with GJK tolerance 1e-10 m, its verdict the
geometry's outside coal's precision (collisions.py). The batches must give exactly its
verdicts, pair by pair, on 1e5 configurations: random poses over a box far wider than the
travels (checked with every collision, as ``collisions="all"`` does), plus poses bisected
onto contact boundaries down to distances of 1e-16 .. 1e-5 m, across the bands where the
exact tests hand over to coal. Both batch paths (C kernel, numpy) are compared.
"""

from __future__ import annotations

import math
import pickle
import threading

import numpy as np
import pinocchio as pin
import pytest

from smarpod_pin.pose import rigid_motions
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace import collision_shapes as cs
from smarpod_pin.workspace.collisions import (
    SMALL_BATCH,
    CollisionChecker,
    history_free,
    kernel_module,
)

N_RANDOM = 96_000
N_BOUNDARY = 2_000  # segments bisected onto the contact boundary (two poses each)
# Wider than every travel (6 mm, ~14 deg): the legs run into each other and the platform.
WIDE = np.array([10 * MM, 10 * MM, 6 * MM, 20 * DEG, 20 * DEG, 30 * DEG])


def _configurations(robot, poses):
    R, p = rigid_motions(poses, robot.home_position)
    return robot.pose_evaluator.configurations(robot.igm_batch(poses), R, p)


def _pair_collides(ch, q, k):
    """The coal reference's verdict on checked pair ``k`` alone at configuration ``q``."""
    return pin.computeCollision(ch.geometry_model, ch._placed(q), int(k))


def _boundary_poses(robot, ch, P, ref, rng):
    """Poses on either side of one pair's contact boundary, at random depths of bisection.

    For a pair ``k`` (half the segments on the platform disc's pairs, half on pairs of boxes
    and spheres) a segment from a pose where ``k`` is free to one where it collides (both
    judged by the coal reference) is bisected ``d`` times on ``k``'s verdict, d uniform in
    [8, 45]: the two ends are then apart by 2^-d of a segment about 1e-2 m long, so their
    distances to contact spread over 1e-16 .. 1e-5 m.
    """
    disc = ch.tables.pair_kind == cs.PAIR_BOX_CYLINDER
    lo, hi, pair = [], [], []
    for group in (disc, ~disc):
        cols = np.flatnonzero(group & (ref.sum(axis=0) > 0))
        for k in rng.choice(cols, N_BOUNDARY // 2):
            lo.append(P[rng.choice(np.flatnonzero(~ref[:, k]))])
            hi.append(P[rng.choice(np.flatnonzero(ref[:, k]))])
            pair.append(k)
    lo, hi, pair = np.array(lo), np.array(hi), np.array(pair)
    depth = rng.integers(8, 46, len(pair))
    for step in range(int(depth.max())):
        rows = np.flatnonzero(depth > step)
        mid = 0.5 * (lo[rows] + hi[rows])
        v = np.array([_pair_collides(ch, q, k) for q, k in zip(_configurations(robot, mid), pair[rows])])
        hi[rows[v]], lo[rows[~v]] = mid[v], mid[~v]
    return np.vstack([lo, hi])


@pytest.fixture(scope="module")
def sweep(robot):
    """1e5 configurations and the coal reference's verdict on each checked pair."""
    ch = robot.collision_checker
    rng = np.random.default_rng(20240611)
    P = rng.uniform(-1, 1, (N_RANDOM, 6)) * WIDE
    Q = _configurations(robot, P)
    ref = np.array([ch._colliding(q) for q in Q])
    B = _boundary_poses(robot, ch, P, ref, rng)
    QB = _configurations(robot, B)
    refB = np.array([ch._colliding(q) for q in QB])
    return np.vstack([Q, QB]), np.vstack([ref, refB])


def test_the_sweep_is_hard(robot, sweep):
    """Many colliding poses, many pairs near contact, and many in the bands (coal decides those)."""
    Q, ref = sweep
    assert len(Q) == N_RANDOM + 2 * N_BOUNDARY >= 100_000
    frac = ref.any(axis=1).mean()
    assert 0.3 < frac < 0.8, frac
    ch = robot.collision_checker
    undecided = ch.pair_states(Q) == cs.UNDECIDED
    disc = ch.tables.pair_kind == cs.PAIR_BOX_CYLINDER
    boundary = slice(N_RANDOM, None)
    # boxes within 1e-9 m of contact (mostly stages of two legs on each other's faces at a zero
    # gap) and the disc within its band, in the random poses and on the bisected boundary
    assert undecided[:N_RANDOM][:, ~disc].any(axis=1).sum() > 1000
    assert undecided[boundary][:, disc].any(axis=1).sum() > 1000
    assert undecided[boundary][:, ~disc].any(axis=1).sum() > 100
    assert undecided[:N_RANDOM].any(axis=1).mean() < 0.1


@pytest.mark.parametrize("kernel", [True, False], ids=["C", "numpy"])
def test_verdicts_equal_coal_on_1e5_poses(robot, sweep, kernel):
    if kernel and kernel_module() is None:
        pytest.skip("no C compiler: only the numpy path runs")
    Q, ref = sweep
    ch = CollisionChecker(robot.assembly, kernel=kernel)
    assert ch.uses_kernel is kernel
    pairs = ch.colliding_batch(Q)
    bad = np.argwhere(pairs != ref)
    assert bad.size == 0, [(int(n), ch.pairs[k].first, ch.pairs[k].second, ref[n, k]) for n, k in bad[:10]]
    np.testing.assert_array_equal(ch.in_collision_batch(Q), ref.any(axis=1))


def test_both_paths_give_the_same_states(robot, sweep):
    """Same tests in another operation order: a state could differ only for a margin within
    rounding (about 1e-18 m) of a band's edge, a chance of about 1e-16 per pair (and the
    verdict would not: coal agrees there); the boundary poses included."""
    if kernel_module() is None:
        pytest.skip("no C compiler: only the numpy path runs")
    Q, _ = sweep
    ch = robot.collision_checker
    some = np.vstack([Q[:16_000], Q[N_RANDOM:]])
    np.testing.assert_array_equal(ch.pair_states(some, kernel=True), ch.pair_states(some, kernel=False))


def test_penetrations_equal_the_per_pose_path(robot, sweep):
    """Depths by coal's distance on the colliding pairs: the values of the per-pose pass, bitwise."""
    Q, _ = sweep
    sel = np.r_[0:3000, N_RANDOM : N_RANDOM + 2 * N_BOUNDARY]
    ch = robot.collision_checker
    ref = np.array([ch._penetrations(q) for q in Q[sel]])
    np.testing.assert_array_equal(ch.penetrations_batch(Q[sel]), ref)
    mask = np.arange(len(sel)) % 3 == 0
    got = ch.penetrations_batch(Q[sel], mask=mask)
    np.testing.assert_array_equal(got[mask], ref[mask])
    assert np.isnan(got[~mask]).all()


def test_reachability_results_unchanged(robot):
    """``reachable_batch`` (collisions through the batch verdicts) against the per-pose coal pass."""
    rng = np.random.default_rng(3)
    P = rng.uniform(-1, 1, (4000, 6)) * WIDE
    res = robot.reachable_batch(P, collisions="all")
    ch = robot.collision_checker
    ref = np.array([ch._penetrations(q) for q in _configurations(robot, P)])
    np.testing.assert_array_equal(res.penetration, ref)
    feas = robot.reachable_batch(P, collisions="feasible")
    np.testing.assert_array_equal(feas.penetration[feas.collision_checked], ref[feas.collision_checked])
    assert np.isnan(feas.penetration[~feas.collision_checked]).all()


def test_coal_default_tolerance_only_misses_overlaps(robot, sweep):
    """What the GJK tolerance 1e-10 m changes against coal's default (1e-6 m), through
    Pinocchio: every pose where the default differs is one where it misses a collision, and
    coal's own signed distance (EPA, tolerance 1e-6 m) confirms the overlap to that tolerance."""
    Q, ref = sweep
    ch = robot.collision_checker
    gm = ch.geometry_model
    data, default = robot.model.createData(), history_free(pin.GeometryData(gm))
    verdict = np.array([pin.computeCollisions(robot.model, data, gm, default, q, True) for q in Q])
    differ = np.flatnonzero(verdict != ref.any(axis=1))
    print(f"coal's default verdict differs on {np.sum(differ < N_RANDOM)} of {N_RANDOM} random poses "
          f"and {np.sum(differ >= N_RANDOM)} of {2 * N_BOUNDARY} boundary poses")
    assert not verdict[differ].any()  # the default only ever says "free" where they differ
    tol = 2 * max(default.distanceRequests[0].gjk_tolerance, default.distanceRequests[0].epa_tolerance)
    for n in differ:
        pin.computeCollisions(robot.model, data, gm, default, Q[n], False)
        for k in np.flatnonzero(ref[n]):
            assert pin.computeDistance(gm, default, int(k)).min_distance <= tol


def test_calibrated_robot():
    """A perturbed geometry (tilted prismatic axes, shifted mounts): the tables read its model."""
    from test_deviations import perturbed_geometry

    from smarpod_pin import SmarPod

    calibrated = SmarPod(perturbed_geometry(7))
    ch = calibrated.collision_checker
    assert {jm.shortname() for jm in calibrated.model.joints[1:10]} == {"JointModelPrismaticUnaligned"}
    P = np.random.default_rng(8).uniform(-1, 1, (6000, 6)) * WIDE
    Q = _configurations(calibrated, P)
    ref = np.array([ch._colliding(q) for q in Q])
    assert 0.3 < ref.any(axis=1).mean() < 0.8
    np.testing.assert_array_equal(ch.colliding_batch(Q), ref)
    np.testing.assert_array_equal(CollisionChecker(calibrated.assembly, kernel=False).colliding_batch(Q), ref)


def test_small_batches_and_loading(robot):
    """Small batches go pose by pose to coal until the kernel is loaded; same answers."""
    ch = CollisionChecker(robot.assembly)
    P = np.random.default_rng(4).uniform(-1, 1, (SMALL_BATCH + 10, 6)) * WIDE
    Q = _configurations(robot, P)
    ref = np.array([ch._colliding(q) for q in Q])
    np.testing.assert_array_equal(ch.colliding_batch(Q[:5]), ref[:5])
    np.testing.assert_array_equal(ch.colliding_batch(Q), ref)
    numpy_checker = CollisionChecker(robot.assembly, kernel=False)
    assert numpy_checker._path(SMALL_BATCH - 1)[0] == "coal"
    assert numpy_checker._path(SMALL_BATCH)[0] == "numpy"
    np.testing.assert_array_equal(numpy_checker.in_collision_batch(Q), ref.any(axis=1))


def test_pickle_and_threads_in_batches(robot, sweep):
    Q, ref = sweep
    Q, ref = Q[:4000], ref[:4000]
    ch = pickle.loads(pickle.dumps(robot.collision_checker))
    np.testing.assert_array_equal(ch.colliding_batch(Q), ref)
    out = {}

    def work(i):
        out[i] = ch.colliding_batch(Q[i::2])

    ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    np.testing.assert_array_equal(out[0], ref[0::2])
    np.testing.assert_array_equal(out[1], ref[1::2])


def test_placements_are_pinocchio_s(robot, sweep):
    """The tables' forward kinematics against pin.updateGeometryPlacements (to rounding, 1e-16 m)."""
    Q, _ = sweep
    ch = robot.collision_checker
    Rg, tg = cs.placements(Q[:200], ch.tables)
    data, gd = robot.model.createData(), pin.GeometryData(ch.geometry_model)
    for n in range(200):
        pin.updateGeometryPlacements(robot.model, data, ch.geometry_model, gd, Q[n])
        for g, M in enumerate(gd.oMg):
            np.testing.assert_allclose(Rg[n, g], M.rotation, rtol=0, atol=1e-15)
            np.testing.assert_allclose(tg[n, g], M.translation, rtol=0, atol=1e-16)


# -- the exact tests on hand-made shapes -------------------------------------------------------
def _rot(axis, angle):
    return pin.exp3(np.asarray(axis, dtype=float) / np.linalg.norm(axis) * angle)


def _one(x):
    return np.asarray(x, dtype=float)[None]


def test_box_box_by_hand():
    """Unit cubes (half-side 0.5 m): face gaps, and an edge-edge crossing that only an edge axis separates."""
    eye, h = np.eye(3), np.full(3, 0.5)
    for gap, state in ((0.1, cs.FREE), (-0.1, cs.COLLIDES), (1e-10, cs.UNDECIDED), (-1e-10, cs.UNDECIDED)):
        got = cs.box_box(_one(eye), _one([0, 0, 0]), _one(h), _one(eye), _one([1 + gap, 0, 0]), _one(h))
        assert got[0] == state, gap
    # Edge on edge: A turned 45 deg about y (its top edge along y), B turned 45 deg about x
    # (its bottom edge along x) and set above: the edges cross, the gap between them is
    # along z = y x x, an edge product and no face normal; every face axis shows overlap.
    Ra, Rb = _rot([0, 1, 0], math.pi / 4), _rot([1, 0, 0], math.pi / 4)
    for gap, state in ((0.05, cs.FREE), (-0.05, cs.COLLIDES)):
        tb = np.array([0.0, 0.0, math.sqrt(2) + gap])  # the edges' heights: +-0.5 sqrt(2)
        got = cs.box_box(_one(Ra), _one([0, 0, 0]), _one(h), _one(Rb), _one(tb), _one(h))
        assert got[0] == state, gap
        faces = np.vstack([Ra.T, Rb.T])
        overlap = np.abs(faces @ tb) - np.abs(faces @ Ra) @ h - np.abs(faces @ Rb) @ h
        assert (overlap < 0).all()


def _coal_box_box(Ra, ta, ha, Rb, tb, hb):
    import coal

    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.gjk_tolerance = req.epa_tolerance = 1e-12
    return coal.distance(coal.Box(*(2 * ha)), coal.Transform3s(Ra, ta), coal.Box(*(2 * hb)),
                         coal.Transform3s(Rb, tb), req, res)


def test_box_box_random_against_coal_distance():
    """Random box pairs: a decided state agrees with the sign of coal's signed distance (tight)."""
    rng = np.random.default_rng(5)
    n = 3000
    R = np.array([_rot(rng.normal(size=3), rng.uniform(0, math.pi)) for _ in range(2 * n)])
    h = rng.uniform(0.1, 1.0, (2 * n, 3))
    t = rng.uniform(-1.5, 1.5, (2 * n, 3))
    t[:n] = 0.0
    states = cs.box_box(R[:n], t[:n], h[:n], R[n:], t[n:], h[n:])
    d = np.array([_coal_box_box(R[k], t[k], h[k], R[n + k], t[n + k], h[n + k]) for k in range(n)])
    decided = states != cs.UNDECIDED
    np.testing.assert_array_equal(states[decided] == cs.COLLIDES, d[decided] < 0)
    assert decided.mean() > 0.99 and (states == cs.COLLIDES).any() and (states == cs.FREE).any()


def test_nearly_parallel_edges_leave_a_collision_to_coal():
    """Boxes turned by 1e-7 rad against each other: an edge product of norm ~1e-7 cannot
    back a collision claim (its direction is known to eps / 1e-7 only), so deep overlaps
    stay undecided, while a gap is still proved by the face axes."""
    eye, h = np.eye(3), np.full(3, 0.5)
    Rb = _rot([1, 1, 0], 1e-7)
    deep = cs.box_box(_one(eye), _one([0, 0, 0]), _one(h), _one(Rb), _one([0.5, 0, 0]), _one(h))
    apart = cs.box_box(_one(eye), _one([0, 0, 0]), _one(h), _one(Rb), _one([1.5, 0, 0]), _one(h))
    assert deep[0] == cs.UNDECIDED and apart[0] == cs.FREE


def test_box_sphere_and_spheres_by_hand():
    eye, h = np.eye(3), np.array([1.0, 2.0, 3.0])
    d = cs.box_sphere(np.stack([eye] * 3), np.zeros((3, 3)), np.stack([h] * 3),
                      np.array([[1.5, 0, 0], [2.0, 3.0, 0], [0.2, 0, 0]]), np.array([0.25, 0.5, 0.1]))
    np.testing.assert_allclose(d, [0.25, math.hypot(1, 1) - 0.5, -(0.8 + 0.1)], rtol=0, atol=1e-15)
    d = cs.sphere_sphere(np.zeros((1, 3)), np.array([1.0]), np.array([[3.0, 4.0, 0]]), np.array([2.0]))
    np.testing.assert_allclose(d, [2.0], rtol=0, atol=1e-15)


def test_axis_gap_by_hand():
    """A disc of radius 1 m and half-length 0.1 m beside and over a unit cube (half-side 0.5 m)."""
    h = np.full((1, 3), 0.5)
    up = np.array([[0.0, 0.0, 1.0]])
    # disc in the plane z = 0 beside the cube: the axis is 2 m from x = 0.5, gap 1.5 m
    assert cs.axis_gap(h, up, np.array([[2.0, 0, 0]]), np.array([0.1]))[0] == pytest.approx(1.5, abs=1e-15)
    # corner-wise: the nearest box edge (x = y = 0.5) is sqrt(2) (2 - 0.5) from the axis
    g = cs.axis_gap(h, up, np.array([[2.0, 2.0, 0]]), np.array([0.1]))[0]
    assert g == pytest.approx(math.sqrt(2) * 1.5, abs=1e-15)
    # slab above the cube: empty
    assert cs.axis_gap(h, up, np.array([[0.0, 0, 0.7]]), np.array([0.1]))[0] == math.inf
    # axis through the cube
    assert cs.axis_gap(h, up, np.array([[0.3, 0, 0.55]]), np.array([0.1]))[0] == 0.0
    # tilted axis, the slab cutting the cube's top: against a brute-force search over a grid
    # of the cube (spacing 1e-2 m; its points in the slab are within 2e-2 m of the minimiser)
    n = np.array([math.sin(0.3), 0.0, math.cos(0.3)])
    c = np.array([1.0, 0.0, 0.2])
    g = cs.axis_gap(h, n[None], c[None], np.array([0.05]))[0]
    grid = np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 101)] * 3, indexing="ij"), -1).reshape(-1, 3)
    v = grid - c
    a = v @ n
    inside = np.abs(a) <= 0.05
    brute = np.linalg.norm(v[inside] - a[inside, None] * n, axis=1).min()
    assert inside.any() and 0.0 < g <= brute + 1e-15 and brute - g < 2e-2


def test_box_cylinder_random_against_coal_distance():
    """Random box-cylinder pairs: a decided state agrees with the sign of coal's distance (tight)."""
    import coal

    rng = np.random.default_rng(6)
    n = 3000
    RA = np.array([_rot(rng.normal(size=3), rng.uniform(0, math.pi)) for _ in range(n)])
    RC = np.array([_rot(rng.normal(size=3), rng.uniform(0, math.pi)) for _ in range(n)])
    hA = rng.uniform(0.1, 1.0, (n, 3))
    size = np.column_stack([rng.uniform(0.1, 1.5, n), rng.uniform(0.02, 0.5, n), np.zeros(n)])
    tA, tC = np.zeros((n, 3)), rng.uniform(-1.5, 1.5, (n, 3))
    states = cs.box_cylinder(RA, tA, hA, RC, tC, size, np.full(n, cs.curved_band(1.5)))
    req = coal.DistanceRequest()
    req.gjk_tolerance = req.epa_tolerance = 1e-10
    d = np.array([
        coal.distance(coal.Box(*(2 * hA[k])), coal.Transform3s(RA[k], tA[k]),
                      coal.Cylinder(size[k, 0], 2 * size[k, 1]), coal.Transform3s(RC[k], tC[k]), req,
                      coal.DistanceResult())
        for k in range(n)
    ])
    clear = np.abs(d) > 1e-6  # coal's distance is known to its tolerances; compare signs away from 0
    decided = states != cs.UNDECIDED
    np.testing.assert_array_equal((states == cs.COLLIDES)[decided & clear], (d < 0)[decided & clear])
    assert decided.mean() > 0.99 and (states == cs.COLLIDES).any() and (states == cs.FREE).any()
