"""Identifiability per measurement kind: ranks, and the null spaces against the analytic invariances."""

from __future__ import annotations

import numpy as np
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import MeasurementSet, ParameterSet, Problem, analyse, identify
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.parameters import PER_LEG, all_names
from smarpod_pin.calibration.sensitivity import tilted_axis_and_jacobian

N = 120
Z = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def nominal():
    g = Geometry.nominal()
    return g, SmarPod(g), ParameterSet.make(g)


def _jacobian(robot, ps, mset):
    prob = Problem(mset, ps)
    _, J, _ = prob.evaluate(ps.values())
    return J


def _tilt_basis(a):
    return tilted_axis_and_jacobian(a / np.linalg.norm(a), Z, np.zeros(2))[1]  # N = [n1 n2] (3, 2)


def _axis_shift(robot, i, k, d):
    """Deviation vector (42,) that moves axis k of leg i by d (first order): tilts and scale."""
    a = robot.maps.axes[i][:, k]
    th = np.zeros(3 * PER_LEG)
    th[i * PER_LEG + 3 + 2 * k : i * PER_LEG + 5 + 2 * k] = _tilt_basis(a).T @ d
    if k < 2:
        th[i * PER_LEG + 9 + k] = a @ d
    return th


def _passive_gauge(robot):
    """The 9 invariances of pose data: per leg, p0, a_r and a_t shifted along the passive axis a_p."""
    out = []
    for i in range(3):
        ap = robot.maps.axes[i][:, 2]
        v = np.zeros(3 * PER_LEG)
        v[i * PER_LEG : i * PER_LEG + 3] = ap
        out += [v, _axis_shift(robot, i, 0, ap), _axis_shift(robot, i, 1, ap)]
    return np.array(out).T


def _rigid_gauge(robot, centre=(0.0, 0.0, 0.0)):
    """The 6 small rigid motions of the whole leg set about ``centre`` (platform points fixed in P)."""
    out = []
    for w, t in [(e, np.zeros(3)) for e in np.eye(3)] + [(np.zeros(3), e) for e in np.eye(3)]:
        v = np.zeros(3 * PER_LEG)
        for i in range(3):
            v[i * PER_LEG : i * PER_LEG + 3] = np.cross(w, robot.maps.p0[i] - centre) + t
            for k in range(3):
                v += _axis_shift(robot, i, k, np.cross(w, robot.maps.axes[i][:, k]))
        out.append(v)
    return np.array(out).T


def _in_null_space(J, V):
    """Largest |J v| / (|J| |v|) over the columns v of V (scaled to typical units)."""
    return np.max(np.linalg.norm(J @ V, axis=0) / (np.linalg.norm(J, 2) * np.linalg.norm(V, axis=0)))


def test_pose_measurements_rank_33_and_the_passive_axis_invariances(nominal):
    _g, robot, ps = nominal
    P = syn.random_poses(robot, N, 1)
    J = _jacobian(robot, ps, MeasurementSet(poses=syn.simulate_poses(robot, P, noise=False)))
    ident = analyse(J, ps)
    assert ident.rank == 33
    G = _passive_gauge(robot)
    # the 9 analytic invariances are in the null space (to rounding: 1e-16 relative, times
    # the condition of the 42 columns), and they span it: together with the SVD's null basis
    # they still make rank 9
    assert _in_null_space(J, G) < 1e-12
    assert np.linalg.matrix_rank(np.hstack([G / ps.typical[:, None], ident.null_space / ps.typical[:, None]]),
                                 tol=1e-8) == 9
    # the named combinations are invisible too
    for c in ident.combinations:
        v = np.zeros(len(ps))
        v[[ps.names.index(n) for n in c.names]] = c.coefficients
        assert _in_null_space(J, v[:, None]) < 1e-12
    # a rigid motion of the legs is seen by pose measurements (they are in B)
    assert _in_null_space(J, _rigid_gauge(robot)) > 1e-4
    assert len(ident.unidentifiable) == 9 and len(ident.combinations) == 9
    # one combination per leg along the passive axis,
    # e.g. A.zero_offset.x + 0.5774 A.zero_offset.y - 0.6667 A.zero_offset.z
    texts = [str(c) for c in ident.combinations]
    assert sum("zero_offset" in t and "tilt" not in t for t in texts) == 3
    assert sum("axis_tilt.radial.n2" in t and "scale.radial" in t for t in texts) == 3


def test_interferometer_rank_and_unobservable_offsets_and_scales(nominal):
    _g, robot, ps = nominal
    P = syn.random_poses(robot, N, 2)
    m = syn.simulate_joint_displacements(robot, *syn.interferometer_rows(P), noise=False)
    J = _jacobian(robot, ps, MeasurementSet(joint_displacements=m))
    ident = analyse(J, ps)
    # displacements along the stages: zero offsets cancel in differences, scales in |a| q
    for name in ps.names:
        if ".zero_offset." in name or ".scale." in name:
            assert name in ident.unidentifiable
            # exactly cancelling terms: zero to rounding (eps times the largest entry)
            assert np.abs(J[:, ps.names.index(name)]).max() <= 1e-14 * np.abs(J).max()
    # per leg, the tangential axis tilted toward the passive axis changes no stage
    # displacement to first order; leg C has only its radial stage measured (3 more)
    assert ident.rank == 22
    assert sum(".axis_tilt.tangential.n1" in str(c) and ".axis_tilt.tangential.n2" in str(c)
               for c in ident.combinations) == 3
    assert {"C.axis_tilt.radial.n1", "C.axis_tilt.passive.n1"} <= set(ident.unidentifiable)


def test_the_thesis_protocol_alone_determines_five_combinations(nominal):
    _g, robot, ps = nominal
    m = syn.simulate_joint_displacements(robot, *syn.thesis_protocol_rows(), noise=False)
    ident = analyse(_jacobian(robot, ps, MeasurementSet(joint_displacements=m)), ps)
    assert ident.rank == 5


def test_tracker_distances_miss_the_rigid_motions(nominal):
    _g, robot, ps = nominal
    rng = np.random.default_rng(0)
    P, P2 = syn.random_poses(robot, N, 3), syn.random_poses(robot, N, 4)
    T = rng.uniform(-10e-3, 10e-3, (N, 3))
    m = syn.simulate_distances(robot, P, T, T, poses_b=P2, noise=False)
    J = _jacobian(robot, ps, MeasurementSet(distances=m))
    ident = analyse(J, ps)
    assert ident.rank == 33 - 6
    assert _in_null_space(J, _rigid_gauge(robot)) < 1e-12
    assert _in_null_space(J, _passive_gauge(robot)) < 1e-12


def test_ball_bar_to_one_base_point_misses_the_rotations_about_it(nominal):
    _g, robot, ps = nominal
    rng = np.random.default_rng(1)
    P = syn.random_poses(robot, N, 5)
    b = np.array([0.0, 0.0, -30e-3])
    m = syn.simulate_distances(robot, P, rng.uniform(-10e-3, 10e-3, (N, 3)), np.tile(b, (N, 1)), noise=False)
    J = _jacobian(robot, ps, MeasurementSet(distances=m))
    assert analyse(J, ps).rank == 33 - 3
    assert _in_null_space(J, _rigid_gauge(robot, b)[:, :3]) < 1e-12


def test_identify_reports_and_holds_the_unidentifiable(nominal):
    g, robot, _ps = nominal
    true = SmarPod(syn.perturbed_geometry(g, 2))
    P = syn.random_poses(robot, 40, 6)
    m = syn.simulate_joint_displacements(true, *syn.interferometer_rows(P), seed=1)
    res = identify(MeasurementSet(joint_displacements=m), g, progress=False)
    held = set(res.identifiability.unidentifiable)
    assert held and held.isdisjoint(res.estimated.names)
    assert set(res.estimated.names) | held == set(all_names())
    # held parameters keep their base (nominal: zero) values in the calibrated geometry
    full = np.concatenate([d.as_vector() for d in res.geometry.deviations])
    for name in held:
        assert full[all_names().index(name)] == 0.0
    report = res.report()
    assert "unidentifiable (20)" in report
    for c in res.identifiability.combinations:
        assert str(c) in report


def test_the_subset_is_decided_on_the_nominal_assembly(nominal):
    """From a deviated start, second-order effects make two invariances weakly visible to the
    interferometer (singular values ~ |tilt| s_1); the subset is still the nominal one."""
    g, robot, _ = nominal
    start = syn.perturbed_geometry(g, 7, name="previous calibration")
    ps = ParameterSet.make(start)
    true = SmarPod(syn.perturbed_geometry(g, 2))
    P = syn.random_poses(robot, 40, 8)
    rows = syn.interferometer_rows(P)
    m = MeasurementSet(joint_displacements=syn.simulate_joint_displacements(true, *rows))
    prob = Problem(m, ps)
    at_nominal, at_base = prob.identifiability(), prob.identifiability(at="base")
    assert at_nominal.rank == 22 and at_base.rank == 24
    weak = at_base.singular_values[22:24] / at_base.singular_values[0]
    assert np.all((weak > 1e-8) & (weak < 1e-2))
    res = identify(m, parameters=ps, progress=False)
    assert res.identifiability.rank == 22 and len(res.estimated) == 22
    # pose data: the invariances are exact at any deviations
    mp = MeasurementSet(poses=syn.simulate_poses(true, P, noise=False))
    assert Problem(mp, ps).identifiability(at="base").rank == 33
