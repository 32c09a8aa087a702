"""Sampled workspaces: samplers, reasons, volume estimates against each other and the exact
integrated volume, chunking, progress, and a Dask cluster giving the same results."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from smarpod_pin import InvalidInputError, Pose, UnknownOptionError
from smarpod_pin.units import DEG, MM
from smarpod_pin.workspace import estimate_volume, plots, sample_box, volumes_batch

ANGLES = np.array([[-12, 12], [-12, 12], [-20, 20]]) * DEG
BOX6 = np.vstack([
    np.array([[-6, 6], [-6, 6], [-3.5, 3.5]]) * MM,
    np.array([[-10, 10], [-10, 10], [-15, 15]]) * DEG,
])
# Two independent estimates of one volume agree within 4 combined standard errors
# (a two-sided normal test at about 6e-5; the seeds are fixed, so the test is deterministic).
SIGMAS = 4.0


def _key(r):
    return (r.leg, r.joint, r.side) if hasattr(r, "leg") else (r.first, r.second)


def _agree(a, b):
    return abs(a.value - b.value) <= SIGMAS * math.hypot(a.error, b.error)


def test_samplers():
    box = np.array([[0.0, 1.0], [-2.0, 2.0]])
    pts, rep, shape = sample_box(box, 1000, "sobol", seed=3, replicates=4)
    assert pts.shape == (1024, 2) and shape is None  # 4 scrambles of 2^8
    assert np.bincount(rep).tolist() == [256] * 4
    assert (pts >= box[:, 0]).all() and (pts <= box[:, 1]).all()
    pts2, _, _ = sample_box(box, 1000, "sobol", seed=3, replicates=4)
    np.testing.assert_array_equal(pts, pts2)
    g, _, shape = sample_box(box, 100, "grid")
    assert shape == (10, 10) and g.shape == (100, 2)
    np.testing.assert_allclose(np.unique(g[:, 0]), (np.arange(10) + 0.5) / 10)
    r1, _, _ = sample_box(box, 50, "random", seed=1)
    r2, _, _ = sample_box(box, 50, "random", seed=2)
    assert not np.array_equal(r1, r2)
    with pytest.raises(UnknownOptionError):
        sample_box(box, 10, "halton")
    with pytest.raises(InvalidInputError):
        sample_box(box, 0, "random")


def test_estimators_on_a_known_set():
    """The disc x^2 + y^2 <= 1 in [-1, 1]^2: area pi."""
    box = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    for method in ("sobol", "random"):
        pts, rep, shape = sample_box(box, 8192, method, seed=0)
        est = estimate_volume((pts**2).sum(axis=1) <= 1, 4.0, method, "1", rep, shape)
        assert abs(est.value - math.pi) <= SIGMAS * est.error
    pts, rep, shape = sample_box(box, 160**2, "grid")
    est = estimate_volume((pts**2).sum(axis=1) <= 1, 4.0, "grid", "1", rep, shape)
    assert abs(est.value - math.pi) <= est.error  # the boundary cells bound the grid error here
    assert "not statistical" in est.error_kind


@pytest.fixture(scope="module")
def ows(robot):
    return robot.orientation_workspace(position=(0.5 * MM, -0.3 * MM, 0.2 * MM), angle_box=ANGLES, n=4096,
                                       chunk_size=700, progress=False)


def test_orientation_sample_verdicts_and_reasons(robot, ows):
    res = robot.reachable_batch(ows.poses)  # one shot, no chunks
    np.testing.assert_array_equal(ows.result.violated, res.violated)
    np.testing.assert_array_equal(ows.result.penetration, res.penetration)
    assert ows.poses.shape == (4096, 6)
    np.testing.assert_array_equal(ows.poses[:, :3], np.tile([0.5 * MM, -0.3 * MM, 0.2 * MM], (4096, 1)))
    kinds = ows.counts()
    assert any(k.startswith("collision") for k in kinds) and any("radial" in k for k in kinds)
    for k in np.flatnonzero(~ows.ok)[:15]:
        one = robot.reachable(Pose(*ows.poses[k]))
        assert not one.ok
        assert [_key(r) for r in one.reasons] == [_key(r) for r in ows.reasons(k).reasons]


def test_orientation_volume_estimators_agree(robot, ows):
    rnd = robot.orientation_workspace(position=(0.5 * MM, -0.3 * MM, 0.2 * MM), angle_box=ANGLES, n=4096,
                                      method="random", seed=5, progress=False)
    assert ows.volume.unit == "rad^3" and ows.volume.value > 0
    assert _agree(ows.volume, rnd.volume)
    assert _agree(ows.volume_within_limits, rnd.volume_within_limits)
    assert ows.volume.value < ows.volume_within_limits.value  # collisions remove poses
    grid = robot.orientation_workspace(position=(0.5 * MM, -0.3 * MM, 0.2 * MM), angle_box=ANGLES, n=20**3,
                                       method="grid", collisions="none", progress=False)
    ref = ows.volume_within_limits
    assert abs(grid.volume.value - ref.value) <= grid.volume.error + SIGMAS * ref.error


def test_6d_sampling_against_exact_integrated_volume(robot):
    """Monte Carlo over the 6-D box against exact polytope volumes (clipped to the same
    translation box) integrated over orientation samples: the same set, two estimators."""
    mc = robot.workspace_6d(BOX6, n=2**15, collisions="none", progress=False)
    iv = robot.integrated_workspace_volume(BOX6[3:], n=512, translation_box=BOX6[:3], progress=False)
    assert mc.volume.unit == iv.volume.unit == "m^3 rad^3"
    assert _agree(mc.volume, iv.volume)
    assert iv.volume.error < mc.volume.error  # exact in position: far less noise per sample
    # each orientation's volume is the polytope's
    k = 7
    ws = robot.constant_orientation_workspace(*iv.angles[k], box=BOX6[:3])
    assert iv.position_volumes[k] == pytest.approx(ws.volume, rel=1e-9)
    rnd = robot.integrated_workspace_volume(BOX6[3:], n=512, translation_box=BOX6[:3], method="random",
                                            seed=9, progress=False)
    assert _agree(rnd.volume, iv.volume)


@pytest.fixture(scope="module")
def low_tilt_robot():
    """The nominal robot with a rotule tilt limit of 5 deg (nominal 30 deg never binds:
    the travels stop rx and ry near 13 deg)."""
    import tomllib

    from smarpod_pin import Geometry, SmarPod, resources

    d = tomllib.loads(resources.nominal_geometry_path().read_text())
    d["dimensions"]["rotule_tilt_max"]["value"] = 5.0
    return SmarPod(Geometry.from_dict(d))


def test_integrated_volume_applies_the_tilt(low_tilt_robot):
    """Orientations tilted beyond the limit count zero even where the travels allow them."""
    robot = low_tilt_robot
    box = np.array([[-8, 8], [-8, 8], [-5, 5]]) * DEG
    iv = robot.integrated_workspace_volume(box, n=256, progress=False)
    tilted = ~iv.tilt_ok
    assert tilted.any() and (iv.position_volumes[tilted] > 0).any()
    vb = float(np.prod(np.diff(box, axis=1)))
    f = np.where(iv.tilt_ok, iv.position_volumes, 0.0)
    assert iv.volume.value == pytest.approx(vb * f.mean(), rel=1e-12)
    np.testing.assert_array_equal(iv.position_volumes, volumes_batch(robot.pose_evaluator, iv.angles))
    # and the sampled orientation workspace names the tilt as the reason
    ows = robot.orientation_workspace(angle_box=box, n=512, collisions="none", progress=False)
    assert ows.counts()["rotule_tilt upper"] > 0
    k = int(np.flatnonzero(ows.result.limit_violated[:, 18])[0])
    tilt = next(r for r in ows.reasons(k).reasons if r.joint == "rotule_tilt")
    assert tilt.value > tilt.limit == pytest.approx(5 * DEG, rel=1e-15)


def test_progress_bar(robot, capsys):
    robot.orientation_workspace(angle_box=ANGLES, n=512, chunk_size=128, collisions="none", progress=True)
    err = capsys.readouterr().err
    assert "orientation workspace" in err and "4/4" in err


def test_sampling_errors(robot):
    with pytest.raises(InvalidInputError):
        robot.orientation_workspace(angle_box=[[1, 0], [0, 1], [0, 1]], progress=False)
    with pytest.raises(UnknownOptionError):
        robot.workspace_6d(n=64, collisions="maybe", progress=False)
    with pytest.raises(UnknownOptionError):
        robot.integrated_workspace_volume(n=64, method="grid", progress=False)
    with pytest.raises(InvalidInputError):
        robot.orientation_workspace(n=64, chunk_size=0, progress=False)


def test_sample_plot(ows):
    fig = plots.plot_samples(ows, show_excluded=True)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "reachable" in labels and "collision" in labels


def test_dask_gives_identical_results(robot, ows):
    """On worker processes (the evaluator shipped by pickling: rebuilt from geometry and URDF)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        d = robot.orientation_workspace(position=(0.5 * MM, -0.3 * MM, 0.2 * MM), angle_box=ANGLES, n=4096,
                                        chunk_size=700, progress=False, client=client)
        iv_d = robot.integrated_workspace_volume(ANGLES, n=128, chunk_size=32, progress=False, client=client)
    for name in ("q", "tilt", "limit_violated", "collision_checked"):
        np.testing.assert_array_equal(getattr(d.result, name), getattr(ows.result, name))
    np.testing.assert_array_equal(d.result.penetration, ows.result.penetration)  # nan where free, on both
    assert d.volume == ows.volume and d.volume_within_limits == ows.volume_within_limits
    iv = robot.integrated_workspace_volume(ANGLES, n=128, chunk_size=32, progress=False)
    np.testing.assert_array_equal(iv_d.position_volumes, iv.position_volumes)
    assert iv_d.volume == iv.volume
