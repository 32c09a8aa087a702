"""Singularities: type I (legs) and type II (platform), measures, search, and their checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import InvalidInputError, Pose, SingularPoseError, singularity_plots
from smarpod_pin import singularity as sing
from smarpod_pin import velocity as vel


@pytest.fixture(scope="module")
def found(robot):
    # modest sizes keep the run short; the stopping criterion is the bracket xtol = 1e-12
    return robot.find_singularities(n_rays=600, n_steps=400, refine_rounds=4, seed=1)


# -- type I ---------------------------------------------------------------------------------
def test_type_i_measure_is_constant_and_equals_sin_alpha(robot):
    """Prismatic legs: B is constant, so type I is everywhere or nowhere; nominal: nowhere.

    N_i [a_r a_t] has singular values the cosines of the principal angles between the
    actuator plane (horizontal) and the plane orthogonal to u_i: 1 (t_i lies in both) and
    sin(alpha) (angle between their normals z and u_i is 90 deg - alpha).
    """
    poses = random_poses_within_travel(robot, 100, seed=31)
    m = robot.singularity_measures(poses)
    np.testing.assert_array_equal(m.serial, np.broadcast_to(m.serial[0], m.serial.shape))
    np.testing.assert_allclose(m.serial[0], np.sin(robot.slide_inclination), rtol=1e-14)
    # |det M_i| = sin(alpha) too for unit axes r, t orthogonal
    det = np.abs(np.linalg.det(robot.maps.axes))
    np.testing.assert_allclose(det, np.sin(robot.slide_inclination), rtol=1e-14)
    c = robot.classify_singularity(Pose.from_array(poses[0]))
    assert not c.type_i.any() and c.kind == "regular"


def test_type_i_appears_for_a_leg_whose_axes_are_coplanar(robot):
    """A horizontal passive slide (alpha = 0) on leg B: its map is singular, at every pose."""
    axes = robot.maps.axes.copy()
    r = axes[1][:, 0]
    axes[1][:, 2] = -r  # slide along -r, in the plane of r and t
    maps = dataclasses.replace(robot.maps, axes=axes)
    s = sing.serial_measure(maps)
    assert s[1] < 1e-15 and s[0] > 0.4 and s[2] > 0.4
    measure = sing.SingularityMeasure(
        serial=np.tile(s, (1, 1)), parallel=np.array([0.5]), condition=np.array([3.0]), length=0.016
    )
    c = sing.classify(measure, 0, tol=1e-12)
    assert c.type_i.tolist() == [False, True, False] and c.kind == "type I" and c.singular
    # and the locked-actuator projection B has lost rank
    _, B = sing.gosselin_angeles(maps, np.zeros((1, 3, 3)))
    assert np.linalg.svd(B, compute_uv=False)[-1] < 1e-15


def test_jacobian_is_b_inverse_times_a(robot):
    poses = random_poses_within_travel(robot, 50, seed=32)
    for P in poses[:10]:
        pose = Pose.from_array(P, pivot=(1e-3, 2e-3, 18e-3))
        R, p = pose.rigid_motion(robot.home_position)
        c = robot.twist_reference_point(pose)
        rho = vel.rotule_offsets(robot.maps, R[None], p[None], c[None])
        A, B = sing.gosselin_angeles(robot.maps, rho)
        # a 2x2 block solve per leg with cond(B) = 1/sin(alpha) = 2: rounding ~ 1e-15
        np.testing.assert_allclose(np.linalg.solve(B, A[0]), robot.jacobian(pose), atol=1e-14)


# -- type II ----------------------------------------------------------------------------------
def test_type_ii_depends_on_the_orientation_only(robot):
    rng = np.random.default_rng(33)
    angles = rng.uniform(-0.5, 0.5, (20, 3))
    base = np.zeros((20, 6))
    base[:, 3:] = angles
    d0 = np.linalg.det(robot.jacobian_batch(base))
    for mode in ("relative", "fixed"):
        moved = base.copy()
        moved[:, :3] = rng.uniform(-5e-3, 5e-3, (20, 3))
        d = np.linalg.det(robot.jacobian_batch(moved, pivot=(3e-3, -1e-3, 25e-3), pivot_mode=mode))
        # a change of reference point is unimodular: same determinant up to rounding
        np.testing.assert_allclose(d, d0, rtol=1e-12)


def test_rotation_of_90_degrees_about_z_is_a_type_ii_singularity(robot):
    """Analytic: at rz = +-90 deg, rho_i = -+ e t_i; rows (t_i, 0) and (w_i, -+ e u_i) of A.

    A nu = 0 has the solution v = (0, 0, v_z), u_i . omega = cos(alpha) v_z / e (+-): the
    platform rises while it turns, with every actuator locked.
    """
    alpha = float(robot.slide_inclination[0])
    e = robot.characteristic_length
    u = robot.maps.axes[:, :, 2]
    for sign in (1.0, -1.0):
        for t in ([0, 0, 0], [2e-3, -1e-3, 1e-3]):
            pose = Pose(*t, rz=sign * np.pi / 2)
            c = robot.classify_singularity(pose, tol=1e-14)
            assert c.type_ii and c.kind == "type II" and c.parallel < 1e-14
            w = np.linalg.solve(u, np.full(3, sign * np.cos(alpha) / e))
            nu = np.r_[0.0, 0.0, 1.0, w]
            # J nu = 0: the locked actuators do not hold this twist (|J| ~ 2, |nu| ~ 100)
            assert np.abs(robot.jacobian(pose) @ nu).max() < 1e-12
    # and just off it the pose is regular
    assert not robot.classify_singularity(Pose(rz=np.pi / 2 - 0.05)).type_ii


def test_search_finds_singular_poses(robot, found):
    assert found.found and found.poses.shape[0] > 100
    # a zero of det A_L lies in each final bracket: sigma_min at the midpoint is below the
    # spectral-norm change of A_L across the bracket (xtol = 1e-12) plus rounding
    assert (found.bracket <= 1e-12).all()
    assert (found.parallel <= found.bound).all()
    assert found.bound.max() < 1e-11
    # the classifier agrees with that tolerance, through the robot's API
    for P, b in zip(found.poses[:20], found.bound[:20]):
        c = robot.classify_singularity(Pose.from_array(P), tol=b)
        assert c.type_ii and not c.type_i.any()
    # and the direct Jacobian is refused there, by both paths
    nearest = Pose.from_array(found.nearest)
    with pytest.raises(SingularPoseError):
        robot.direct_jacobian(nearest)


def test_locked_actuators_leave_the_platform_mobile_at_a_found_singularity(robot, found):
    """At a found type II pose the closure Jacobian with actuators locked loses rank."""
    pose = Pose.from_array(found.nearest)
    cv = vel.ClosureVelocity(robot.assembly, robot.characteristic_length)
    q = robot.configuration(pose)
    K = cv.constraint_jacobian(q)
    c = robot.twist_reference_point(pose)
    T = cv.twist_to_freeflyer(q, c)
    scale = np.r_[np.ones(3), np.full(3, 1 / robot.characteristic_length)]
    Kl = np.hstack([K[:, cv.idx_pas], K[:, cv.idx_ff] @ T * scale])  # (9, 9)
    _, s, Vt = np.linalg.svd(Kl)
    # same bound as the closed form (the general path differs by an orthogonal row basis and
    # the invertible leg blocks, cond <= 2): 10x the bracket bound
    assert s[-1] < 10 * found.bound[0]
    assert s[-2] > 1e-3  # a one-dimensional kernel
    nu = Vt[-1, 3:] * scale  # the twist the locked actuators cannot stop
    assert np.abs(robot.jacobian(pose) @ nu).max() < 10 * found.bound[0] * np.abs(nu).max()


def test_regular_poses_are_not_singular(robot, found):
    poses = random_poses_within_travel(robot, 2000, seed=34)
    m = robot.singularity_measures(poses)
    # far from the tolerance the search met (1e-11): the datasheet workspace is regular
    assert m.parallel.min() > 0.1
    assert np.isfinite(m.condition).all() and m.condition.max() < 20
    assert not robot.classify_singularity(Pose.from_array(poses[0]), tol=found.bound.max()).singular


def test_singularities_lie_outside_the_datasheet_workspace(robot, found):
    h = robot.datasheet_half_ranges
    np.testing.assert_allclose(h, [5e-3, 5e-3, 2.5e-3, *np.radians([8.5, 10.0, 17.5])], rtol=1e-12)
    assert found.margin > 1.0 and not found.inside_datasheet.any()
    # the margin is the first crossing: no sign change of det on the segment below it
    d = found.directions[np.argmin(found.scale)]
    s = np.linspace(0.0, found.margin - 1e-9, 2001)
    P = np.zeros((s.size, 6))
    P[:, 3:] = s[:, None] * d * h[3:]
    det = np.linalg.det(robot.jacobian_batch(P))
    assert (det > 0).all()
    # a dense check of the datasheet box itself: det > 0 at every sampled orientation
    rng = np.random.default_rng(35)
    Q = np.zeros((20000, 6))
    Q[:, 3:] = rng.uniform(-1, 1, (20000, 3)) * h[3:]
    assert (np.linalg.det(robot.jacobian_batch(Q)) > 0).all()
    # excess: how far outside the box the angles are [rad]
    k = found.pose_scale.size - 1
    assert (found.excess[k] >= 0).all() and found.excess.shape == (found.poses.shape[0], 3)


def test_rz_axis_ray_finds_90_degrees(robot):
    """On the rz axis the first crossing is the analytic 90 deg (search on a one-ray set)."""
    h = robot.datasheet_half_ranges
    hit = sing.first_crossings(
        robot.maps, np.array([[0.0, 0.0, 1.0]]), h[3:], robot.home_position, robot.characteristic_length,
        "thesis", 12.0, 400, 1e-13, False,
    )
    lo, hi, ok = hit
    assert ok[0]
    # bisection bracket of 1e-13 box units = 1e-13 * 17.5 deg in rz
    assert lo[0] * h[5] <= np.pi / 2 + 1e-12 and hi[0] * h[5] >= np.pi / 2 - 1e-12


def test_travel_check_by_linear_programming(robot, found):
    lim = robot.limits
    assert sing.travel_feasible(robot.maps, np.eye(3), lim)
    Rz90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert not sing.travel_feasible(robot.maps, Rz90, lim)
    # a feasible rotation: within travel at zero translation
    R5 = Pose.from_mm_deg(rz=5).rotation
    assert sing.travel_feasible(robot.maps, R5, lim)
    # none of the nearest singular orientations is reachable within joint travel
    for P in found.poses[:30]:
        assert not sing.travel_feasible(robot.maps, Pose.from_array(P).rotation, lim)


def test_measure_is_scale_consistent(robot):
    """Expressing every length in millimetres leaves the length-scaled measures unchanged."""
    poses = random_poses_within_travel(robot, 50, seed=36)
    m_si = robot.singularity_measures(poses)
    k = 1e3
    maps_mm = dataclasses.replace(robot.maps, p0=robot.maps.p0 * k, v=robot.maps.v * k)
    P_mm = poses.copy()
    P_mm[:, :3] *= k
    m_mm = sing.measures_batch(maps_mm, P_mm, robot.home_position * k, robot.characteristic_length * k)
    np.testing.assert_allclose(m_mm.parallel, m_si.parallel, rtol=1e-12)
    np.testing.assert_allclose(m_mm.condition, m_si.condition, rtol=1e-12)
    # whereas the raw (unscaled, L = 1 length unit) condition number is unit-dependent
    raw_si = np.linalg.cond(robot.jacobian_batch(poses))
    raw_mm = np.linalg.cond(vel.closed_form_batch(maps_mm, P_mm, robot.home_position * k)[0])
    assert np.abs(raw_mm / raw_si - 1).min() > 0.5


def test_bad_inputs(robot):
    with pytest.raises(InvalidInputError, match="characteristic length"):
        robot.singularity_measures(np.zeros((1, 6)), length=-1.0)
    with pytest.raises(InvalidInputError, match="tol"):
        robot.classify_singularity(Pose(), tol=-1.0)
    with pytest.raises(InvalidInputError, match="n_rays"):
        robot.find_singularities(n_rays=0)
    with pytest.raises(InvalidInputError, match="Pose"):
        robot.classify_singularity((0, 0, 0, 0, 0, 0))


def _partner_distance(robot, modes_solver, pose):
    """Passive-value distance [m] from the pose's own assembly mode to the nearest other one."""
    q = robot.igm(pose)
    modes = modes_solver.solve(q[:, :2], check_travel=False)
    d = np.sort([np.linalg.norm(m.q[:, 2] - q[:, 2]) for m in modes])
    assert d[0] < 1e-12  # the pose's own mode is among them (DGM stops at 1e-15 m)
    return d[1] if d.size > 1 else 0.0, len(modes)


@pytest.mark.parametrize("where", ["rz90", "found"])
def test_two_assembly_modes_merge_at_a_type_ii_singularity(robot, found, where):
    """Approaching a type II pose, another real DGM root closes in on the pose's own: a double root.

    Along a ray crossing the singular surface transversally, the partner root is at a distance
    linear in the distance to the crossing; at the crossing the two are one (the DGM's mode solver).
    """
    modes = pytest.importorskip("smarpod_pin.dgm.modes")
    dgm = pytest.importorskip("smarpod_pin.dgm")
    ms = modes.ModeSolver(dgm.DGMSolver(robot.assembly, robot.maps, robot.limits))
    target = np.r_[0, 0, 0, 0, 0, np.pi / 2] if where == "rz90" else found.nearest
    dist = []
    for f in (1e-2, 1e-3, 1e-4):
        d, _ = _partner_distance(robot, ms, Pose.from_array(target * (1 - f)))
        dist.append(d)
    dist = np.array(dist)
    # linear approach: each tenfold step closer divides the distance by about ten
    np.testing.assert_allclose(dist[1:] / dist[:-1], 0.1, rtol=0.05)
    # whereas at a regular pose of the workspace the other modes are far (> 20 mm)
    d_reg, _ = _partner_distance(robot, ms, Pose.from_mm_deg(rx=3, ry=-2, rz=5))
    assert d_reg > 0.02 and dist[-1] < 1e-3 * d_reg
    # at the singular pose itself the two are one root (merged by the mode solver's DEDUP)
    if where == "rz90":
        _, n0 = _partner_distance(robot, ms, Pose.from_array(target))
        _, n1 = _partner_distance(robot, ms, Pose.from_array(target * (1 - 1e-2)))
        assert n0 == n1 - 1


def test_plot_search_returns_a_figure(found):
    from matplotlib.figure import Figure

    fig = singularity_plots.plot_search(found)
    assert isinstance(fig, Figure) and len(fig.axes) == 4  # three projections and a colour bar
    assert len(fig.axes[0].collections[0].get_offsets()) == min(found.poses.shape[0], 4000)


def test_measure_map_and_its_plot(robot):
    import matplotlib

    matplotlib.use("Agg")
    from smarpod_pin.singularity_plots import measure_map, plot_measure_map

    _, w, sigma = measure_map(robot, ("rx", "rz"), extent=6.0, n=41)
    assert sigma.shape == (41, 41)
    # the centre of the grid is home
    assert sigma[20, 20] == pytest.approx(robot.singularity_measures(np.zeros((1, 6))).parallel[0], abs=1e-15)
    # rz = +-90 deg is type II singular (see test above): the measure dips near it
    row = np.argmin(np.abs(np.abs(w) - np.pi / 2))
    assert sigma[row].max() < 0.1 * sigma[20, 20]
    fig = plot_measure_map(robot, ("rx", "ry"), extent=2.0, n=21)
    assert len(fig.axes) == 2
