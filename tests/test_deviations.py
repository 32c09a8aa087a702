"""Geometric errors (deviations) applied to the Pinocchio model, read back by every path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import Geometry, GeometryFileError, Pose, SmarPod
from smarpod_pin.geometry import LegDeviation
from smarpod_pin.resources import nominal_geometry_path


def perturbed_geometry(seed: int = 0) -> Geometry:
    rng = np.random.default_rng(seed)
    devs = [
        LegDeviation.from_vector(
            np.concatenate([
                rng.normal(0, 50e-6, 3),  # zero offset [m]
                rng.normal(0, 2e-3, 6),  # axis tilts [rad]
                rng.normal(0, 1e-2, 2),  # actuator scales [-]
                rng.normal(0, 50e-6, 3),  # platform point [m]
            ])
        )
        for _ in range(3)
    ]
    return Geometry.nominal().with_deviations(tuple(devs), name="perturbed")


@pytest.fixture(scope="module")
def perturbed() -> SmarPod:
    return SmarPod(perturbed_geometry())


def test_deviations_are_in_the_model(perturbed, robot):
    g = perturbed.geometry
    for i, dev in enumerate(g.deviations):
        # the rotule at q = 0 moves by the zero offset
        np.testing.assert_allclose(perturbed.maps.p0[i] - robot.maps.p0[i], dev.zero_offset, atol=1e-17)
        # the platform point moves by its offset (P is parallel to B at home)
        np.testing.assert_allclose(perturbed.maps.v[i] - robot.maps.v[i], dev.platform_point, atol=1e-17)
        for k in range(3):
            a0 = robot.maps.axes[i][:, k]
            a1 = perturbed.maps.axes[i][:, k]
            scale = 1.0 + (dev.scale[k] if k < 2 else 0.0)
            assert np.linalg.norm(a1) == pytest.approx(scale, abs=1e-15)
            tilt = np.arccos(np.clip(a0 @ a1 / np.linalg.norm(a1), -1, 1))
            assert tilt == pytest.approx(np.hypot(*dev.axis_tilt[k]), abs=1e-9)


def test_closed_form_matches_projection_on_a_perturbed_robot(perturbed):
    poses = random_poses_within_travel(perturbed, 200, seed=5)
    Q = perturbed.igm_batch(poses)
    for P, q in zip(poses, Q):
        pose = Pose.from_array(P)
        res = perturbed.igm_projection(pose)
        # projection stopped at residual <= 1e-14; |J^-1| ~ 2: joint error below 1e-13 m
        assert np.abs(res.q - q).max() < 1e-12
        np.testing.assert_allclose(perturbed.igm(pose), q, atol=1e-16)
        assert np.abs(perturbed.closure_residual(perturbed.configuration(pose))).max() < 1e-12


def test_home_is_not_q_zero_on_a_perturbed_robot(perturbed):
    assert np.abs(perturbed.igm(Pose())).max() > 1e-6


def test_deviations_round_trip_exactly(tmp_path):
    g = perturbed_geometry(3)
    p = tmp_path / "calibrated.toml"
    p.write_text(g.to_toml())
    back = Geometry.from_file(p)
    assert back.deviations == g.deviations
    r1, r2 = SmarPod(g), SmarPod.from_files(p)
    np.testing.assert_array_equal(r1.maps.axes, r2.maps.axes)
    np.testing.assert_array_equal(r1.maps.p0, r2.maps.p0)


def test_deviation_units_and_errors(tmp_path):
    text = nominal_geometry_path().read_text() + (
        '\n[deviations.B]\nzero_offset = { value = [1.0, 0.0, -2.0], unit = "um", source = "test" }\n'
        'axis_tilt_passive = { value = [100.0, 0.0], unit = "urad", source = "test" }\n'
    )
    p = tmp_path / "dev.toml"
    p.write_text(text)
    g = Geometry.from_file(p)
    np.testing.assert_allclose(g.deviations[1].zero_offset, [1e-6, 0, -2e-6], atol=1e-21)
    assert g.deviations[1].axis_tilt[2] == pytest.approx((1e-4, 0.0))
    assert g.deviations[0].is_zero and g.deviations[2].is_zero
    for bad, needle in [
        ("\n[deviations.D]\n", "unknown legs"),
        ('\n[deviations.A]\nwobble = { value = 1.0, unit = "", source = "" }\n', "unknown keys"),
        ('\n[deviations.A]\nscale = { value = [0.1], unit = "", source = "" }\n', "list of 2"),
        ('\n[deviations.A]\nzero_offset = { value = [0, 0, 0], unit = "deg", source = "" }\n', "unit"),
    ]:
        p.write_text(nominal_geometry_path().read_text() + bad)
        with pytest.raises(GeometryFileError, match=needle):
            Geometry.from_file(p)
