"""Constant-orientation workspace: the travel-limit polytope against the IGM, sampling and hand values."""

from __future__ import annotations

import itertools
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from scipy.optimize import linprog

from smarpod_pin import InvalidInputError, NonFiniteInputError, Pose, UnknownOptionError
from smarpod_pin.exceptions import EmptyWorkspaceError
from smarpod_pin.rotations import matrix
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace import plots, polygon_area, volumes_batch
from smarpod_pin.workspace.polytope import ConstantOrientationWorkspace

# Orientations [rad] well inside the workspace, one per sign pattern, plus home.
ORIENTATIONS = [
    (0.0, 0.0, 0.0),
    (3 * DEG, -2 * DEG, 5 * DEG),
    (-4 * DEG, 5 * DEG, -10 * DEG),
    (6 * DEG, 6 * DEG, 12 * DEG),
]
# The affine map q = A t + b and the IGM are both a few products of O(1) matrices with
# O(1e-2 m) vectors: they agree to rounding, far below 1e-15 m.
ROUND = 1e-15
# Points closer than this [m] to a limit are not classified (rounding of the two paths).
NEAR = 1e-12


def _poses(ws: ConstantOrientationWorkspace, t: np.ndarray) -> np.ndarray:
    return np.hstack([t, np.broadcast_to(ws.angles, t.shape)])


def _random_in_bbox(ws: ConstantOrientationWorkspace, n: int, seed: int, grow: float = 1.2) -> np.ndarray:
    ext = ws.axis_extents()
    c, half = ext.mean(axis=1), 0.5 * (ext[:, 1] - ext[:, 0]) * grow
    return c + np.random.default_rng(seed).uniform(-1, 1, (n, 3)) * half


@pytest.mark.parametrize("convention", ["thesis", "smaract"])
@pytest.mark.parametrize("pivot_mode", ["relative", "fixed"])
@pytest.mark.parametrize("angles", ORIENTATIONS[1:])
def test_halfspaces_are_the_igm_margins(robot, angles, convention, pivot_mode):
    pivot = (1.0 * MM, -2.0 * MM, 20.0 * MM)
    ws = robot.constant_orientation_workspace(
        *angles, convention=convention, pivot=pivot, pivot_mode=pivot_mode
    )
    t = np.random.default_rng(1).uniform(-8 * MM, 8 * MM, (500, 3))
    Q = robot.igm_batch(_poses(ws, t), convention, pivot, pivot_mode).reshape(-1, 9)
    lim = robot.limits
    margins = np.empty((len(t), 18))
    margins[:, 0::2] = Q - lim.lower.ravel()
    margins[:, 1::2] = lim.upper.ravel() - Q
    np.testing.assert_allclose(ws.slack(t), margins, rtol=0, atol=ROUND)
    # and the labels name the same limits as the reachability columns
    res = robot.reachable_batch(_poses(ws, t), convention, pivot, pivot_mode, collisions="none")
    assert ws.labels == res.labels[:18]
    sure = np.abs(margins) > NEAR
    assert np.array_equal(ws.violated(t)[sure], res.limit_violated[:, :18][sure])


@pytest.mark.parametrize("angles", ORIENTATIONS)
def test_polytope_against_sampling(robot, angles):
    """A translation inside the polytope is within every travel, one outside is not."""
    ws = robot.constant_orientation_workspace(*angles)
    t = _random_in_bbox(ws, 20000, seed=2)
    within = robot.limits.within(robot.igm_batch(_poses(ws, t)))
    sure = np.abs(ws.slack(t)).min(axis=1) > NEAR
    inside = ws.contains(t)
    assert inside.any() and (~inside).any()
    assert np.array_equal(inside[sure], within[sure])


@pytest.mark.parametrize("angles", ORIENTATIONS)
def test_vertices_lie_on_three_planes_and_inside(robot, angles):
    ws = robot.constant_orientation_workspace(*angles)
    s = ws.slack(ws.vertices)
    # qhull's intersections are solved in mm from planes of O(1) normals: rounding ~1e-15 mm.
    assert s.min() >= -NEAR
    assert np.all((np.abs(s) <= NEAR).sum(axis=1) >= 3)


@pytest.mark.parametrize("angles", ORIENTATIONS)
def test_volume_two_exact_paths(robot, angles):
    """qhull's half-space intersection and the vectorised vertex enumeration give the same volume."""
    ws = robot.constant_orientation_workspace(*angles)
    v = volumes_batch(robot.pose_evaluator, np.array([angles]))[0]
    # Both are exact up to rounding of O(1) numbers in mm: relative 1e-9 is generous.
    assert v == pytest.approx(ws.volume, rel=1e-9)
    box = np.array([[-2, 3], [-1, 1.5], [-1, 4]]) * MM
    assert volumes_batch(robot.pose_evaluator, np.array([angles]), box=box)[0] == pytest.approx(
        ws.clipped(box).volume, rel=1e-9
    )


@pytest.mark.parametrize("angles", ORIENTATIONS[:2])
def test_volume_against_monte_carlo(robot, angles):
    ws = robot.constant_orientation_workspace(*angles)
    ext = ws.axis_extents()
    n = 200_000
    t = ext[:, 0] + np.random.default_rng(3).random((n, 3)) * (ext[:, 1] - ext[:, 0])
    p = robot.limits.within(robot.igm_batch(_poses(ws, t))).mean()
    vbox = float(np.prod(ext[:, 1] - ext[:, 0]))
    se = vbox * math.sqrt(p * (1 - p) / n)  # binomial standard error of the MC estimate
    assert abs(vbox * p - ws.volume) < 4 * se


@pytest.mark.parametrize("angles", ORIENTATIONS[:3])
def test_volume_is_the_integral_of_the_slice_areas(robot, angles):
    """Between two consecutive vertex heights the section area is a quadratic in z, so
    Simpson's rule on each piece integrates it exactly (up to rounding)."""
    ws = robot.constant_orientation_workspace(*angles)
    zs = np.unique(np.round(ws.vertices[:, 2], 13))
    total = 0.0
    for z0, z1 in itertools.pairwise(zs):
        a0, am, a1 = (polygon_area(ws.slice("z", z)) for z in (z0, 0.5 * (z0 + z1), z1))
        total += (z1 - z0) / 6 * (a0 + 4 * am + a1)
    assert total == pytest.approx(ws.volume, rel=1e-9)


def test_slice_polygon_is_the_section(robot):
    ws = robot.constant_orientation_workspace(*ORIENTATIONS[1])
    z = 0.7 * MM
    poly = ws.slice("z", z)
    # vertices on the boundary of the 3-D polytope
    s = ws.slack(np.column_stack([poly, np.full(len(poly), z)]))
    assert s.min() >= -NEAR and np.all(np.abs(s).min(axis=1) <= NEAR)
    # counter-clockwise, convex
    e = np.diff(np.vstack([poly, poly[:1]]), axis=0)
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    assert np.all(cross > 0)
    assert len(ws.slice("z", 50 * MM)) == 0


def test_hand_values_at_home(robot):
    """At home: x is bounded by leg C tangential (q = -x), z by the radial joints
    (q_radial = sqrt(3) z, the conventions page: z = -2 mm gives -3.4641 mm), each to +-6 mm."""
    ws = robot.constant_orientation_workspace(0, 0, 0)
    lo, hi = ws.line_range([1, 0, 0])
    assert (lo, hi) == pytest.approx((-6 * MM, 6 * MM), abs=ROUND)
    lo, hi = ws.line_range([0, 0, 1])
    assert (lo, hi) == pytest.approx((-6 * MM / math.sqrt(3), 6 * MM / math.sqrt(3)), abs=ROUND)
    assert ws.tilt == 0.0 and ws.tilt_ok


@pytest.mark.parametrize("angles", ORIENTATIONS)
def test_extents_against_linprog(robot, angles):
    ws = robot.constant_orientation_workspace(*angles)
    dirs = np.vstack([np.eye(3), np.random.default_rng(4).normal(size=(4, 3))])
    for d in dirs:
        u = d / np.linalg.norm(d)
        lo, hi = ws.extent(d)
        # HiGHS in mm, default primal/dual feasibility tolerance 1e-7 (mm): 1e-10 m.
        r_hi = linprog(-u, A_ub=ws.H, b_ub=ws.h / MM, bounds=[(None, None)] * 3, method="highs")
        r_lo = linprog(u, A_ub=ws.H, b_ub=ws.h / MM, bounds=[(None, None)] * 3, method="highs")
        assert hi == pytest.approx(-r_hi.fun * MM, abs=1e-10)
        assert lo == pytest.approx(r_lo.fun * MM, abs=1e-10)
        assert ws.support(d) @ u == pytest.approx(hi, abs=ROUND)
    np.testing.assert_allclose(ws.axis_extents(), [ws.extent(e) for e in np.eye(3)], atol=ROUND)


def test_line_range_is_exact(robot):
    ws = robot.constant_orientation_workspace(*ORIENTATIONS[2])
    u = np.array([0.3, -0.5, 0.8])
    o = np.array([0.5, 0.2, -0.3]) * MM
    lo, hi = ws.line_range(u, o)
    u = u / np.linalg.norm(u)
    shrink = np.array([lo, hi]) * (1 - 1e-9)
    grow = np.array([lo, hi]) * (1 + 1e-9)
    assert ws.contains(o + shrink[:, None] * u).all()
    assert not ws.contains(o + grow[:, None] * u).any()
    with pytest.raises(EmptyWorkspaceError):
        ws.line_range(u, o + 20 * MM)


def test_fixed_pivot_is_the_rotated_relative_polytope(robot):
    """Fixed pivot: p = R t + (I - R) c; relative: p = t + (I - R) c. So t is inside the
    fixed-pivot polytope iff R t is inside the relative one, with the same volume."""
    a = ORIENTATIONS[3]
    rel = robot.constant_orientation_workspace(*a, pivot_mode="relative")
    fix = robot.constant_orientation_workspace(*a, pivot_mode="fixed")
    R = matrix(*a)
    assert fix.volume == pytest.approx(rel.volume, rel=1e-9)
    t = _random_in_bbox(fix, 5000, seed=5)
    sure = (np.abs(fix.slack(t)).min(axis=1) > NEAR) & (np.abs(rel.slack(t @ R.T)).min(axis=1) > NEAR)
    assert np.array_equal(fix.contains(t)[sure], rel.contains(t @ R.T)[sure])


def test_pivot_position_halfspaces(robot):
    """Relative pivot c: the platform point c ends at P = c + t (checked on the rigid motion)."""
    c = np.array([2.0, -1.0, 25.0]) * MM
    a = ORIENTATIONS[2]
    ws = robot.constant_orientation_workspace(*a, pivot=c)
    H, hp = ws.pivot_position_halfspaces
    t = _random_in_bbox(ws, 2000, seed=8)
    R, p = ws.rotation, ws.rigid_translations(t)
    P = c @ R.T + p  # where the platform point c goes
    np.testing.assert_allclose(P, c + t, atol=ROUND)
    np.testing.assert_allclose(hp - P @ H.T, ws.slack(t), atol=ROUND)
    with pytest.raises(InvalidInputError):
        _ = robot.constant_orientation_workspace(*a, pivot=c, pivot_mode="fixed").pivot_position_halfspaces


def test_empty_orientation(robot):
    ws = robot.constant_orientation_workspace(0, 0, 60 * DEG)  # tangential strokes far beyond 6 mm
    assert ws.is_empty and ws.volume == 0.0 and ws.vertices.shape == (0, 3)
    assert not ws.contains(np.zeros((1, 3)))[0]
    with pytest.raises(EmptyWorkspaceError):
        ws.extent([1, 0, 0])
    assert volumes_batch(robot.pose_evaluator, np.array([[0, 0, 60 * DEG]]))[0] == 0.0


def test_tilt_and_collisions_on_top(robot):
    ws = robot.constant_orientation_workspace(0, 33 * DEG, 0, pivot=(0, 0, 0.2))
    assert ws.tilt == pytest.approx(33 * DEG, abs=1e-15) and not ws.tilt_ok
    # The polytope is the travel limits only; collisions are checked on top. Tilted by
    # rx = -2, ry = 12.5 deg (about E) the platform's lowest point, on its underside's rim,
    # is at z_low = h_E + c cos(theta) - r sin(theta), theta = acos(cos rx cos ry), over A's
    # tangential carriage whose top is at h_E + 0.29 mm (test_reachability: by hand, 0.23 mm
    # below it). Both translations are within travel; at t = 0 the platform hits A's
    # carriage, lifted by 0.5 mm its lowest point is above every carriage top, so the
    # horizontal plane through the tops separates it from them.
    rx, ry = -2 * DEG, 12.5 * DEG
    wst = robot.constant_orientation_workspace(rx, ry, 0)
    t = np.array([[0, 0, 0], [0, 0, 0.5 * MM]])
    assert wst.contains(t).all()
    theta = math.acos(math.cos(rx) * math.cos(ry))
    c, r = (robot.geometry.value(f"dimensions.platform_{k}") for k in ("clearance", "radius"))
    z_low = robot.home_position[2] + c * math.cos(theta) - r * math.sin(theta)
    top = robot.home_position[2] + 0.29 * MM
    assert z_low < top < z_low + t[1, 2]
    res = wst.check(t)
    assert res.ok.tolist() == [False, True] and res.within_limits.all()
    hit = [robot.collision_checker.pair_names[k] for k in np.flatnonzero(res.colliding[0])]
    assert hit == [("A_tangential_carriage_0", "platform_disc")]


def test_clipped_and_errors(robot):
    ws = robot.constant_orientation_workspace(*ORIENTATIONS[1])
    big = np.array([[-1, 1]] * 3)
    assert ws.clipped(big).volume == pytest.approx(ws.volume, rel=1e-12)
    assert len(ws.clipped(big).labels) == 24
    with pytest.raises(InvalidInputError):
        ws.clipped([[1, 0], [0, 1], [0, 1]])
    with pytest.raises(InvalidInputError):
        ws.extent([0, 0, 0])
    with pytest.raises(NonFiniteInputError):
        robot.constant_orientation_workspace(float("nan"), 0, 0)
    with pytest.raises(UnknownOptionError):
        robot.constant_orientation_workspace(0, 0, 0, convention="zyx")
    with pytest.raises(UnknownOptionError):
        robot.constant_orientation_workspace(0, 0, 0, pivot_mode="floating")
    with pytest.raises(InvalidInputError):
        ws.slice("w", 0.0)
    with pytest.raises(InvalidInputError):
        ws.contains(np.zeros((4, 2)))


def test_matches_reachable_of_single_poses(robot):
    ws = robot.constant_orientation_workspace(*ORIENTATIONS[1])
    for t in _random_in_bbox(ws, 20, seed=6):
        r = robot.reachable(Pose(*t, *ORIENTATIONS[1]), collisions="none")
        if np.abs(ws.slack(t)).min() > NEAR:
            assert r.ok == bool(ws.contains(t)[0])


def test_plots_return_figures(robot):
    ws = robot.constant_orientation_workspace(*ORIENTATIONS[1])
    fig = plots.plot_polytope(ws)
    ax = fig.axes[0]
    assert len(ax.collections) >= 1 and "mm^3" in ax.get_title()
    fig = plots.plot_polytope_slices(ws, "z", n=4)
    assert len(fig.axes[0].patches) == 4
    fig = plots.plot_reason_map(robot.pose_evaluator, axes=("x", "z"), n=21)
    assert fig.axes[0].images[0].get_array().shape == (21, 21)
    empty = robot.constant_orientation_workspace(0, 0, 60 * DEG)
    assert len(plots.plot_polytope(empty).axes[0].collections) == 0
