"""The thesis' SA-IGM and A-IGM next to our model (chapters 2-4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import Pose
from smarpod_pin import thesis as th
from smarpod_pin.units import MM


def test_sa_igm_with_rotule_displacements_is_our_model(robot):
    """Table 3.1's substitution makes the SA-IGM exact for rotations too, on the nominal geometry."""
    for P in random_poses_within_travel(robot, 300, seed=11):
        pose = Pose.from_array(P)
        # both are the same linear map of the rotule displacements: agreement to rounding
        np.testing.assert_allclose(th.sa_igm(robot, pose), robot.igm(pose), atol=1e-16)


def test_table_4_3_and_4_8(robot):
    q = th.to_thesis_signs(robot.igm(Pose.from_mm_deg(z=-2.0)))
    np.testing.assert_allclose(np.abs(q) / MM, np.array(th.TABLE_4_3.values), atol=5e-4)
    cmp = th.interferometer_comparison(robot)
    # model column of Table 4.8 (0.8358) vs ours e sin(3 deg) = 0.8353 mm: 0.5 um apart
    assert cmp["q2 (A tangential)"][0] == pytest.approx(0.8358, abs=1e-3)
    # Table 4.9's 263 um error on q1 is model - measured
    assert cmp["q1 (A radial)"][2] * 1e3 == pytest.approx(263.0, abs=0.5)
    assert cmp["q4 (B radial)"][2] * 1e3 == pytest.approx(24.0, abs=0.5)


def test_a_igm_leg_c_matches_and_legs_a_b_leave_the_travel(robot):
    home = th.a_igm(robot, Pose())
    np.testing.assert_allclose(home[2], 0.0, atol=1e-17)  # leg C: c, a chosen for it
    assert np.abs(home[:2, :2]).max() > 6 * MM  # legs A, B: out of the +-6 mm travel at home
    e, radius = robot.geometry.rotule_circumradius, th.leg_mount_radius(robot)
    np.testing.assert_allclose(home[0, 1], (e - radius) * np.cos(np.radians(30)), atol=1e-17)
    # for a z translation the A-IGM's increments have the Table 4.3 magnitudes on every leg
    dz = th.a_igm(robot, Pose.from_mm_deg(z=-2.0)) - home
    np.testing.assert_allclose(np.abs(dz) / MM, np.array(th.TABLE_4_3.values), atol=5e-4)


def test_plot_is_reachable_from_the_library(robot):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    fig = th.plot_interferometer_comparison(robot)
    assert len(fig.axes) == 2 and len(fig.axes[0].patches) == 10
