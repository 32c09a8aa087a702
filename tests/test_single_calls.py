"""The single-pose fast paths give the batch paths' values, bit for bit.

``robot.reachable`` judges one pose in plain floats with one call of the collision kernel
(``PoseEvaluator.judge_one``, ``configuration_one``, ``rotations.quaternion_entries``); the
batches (``reachable_batch``, ``configurations``, ``quaternions``) do the same IEEE
operations elementwise, so the results are compared exactly, on poses that cover the four
branches of Shepperd's method and poses that collide.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_poses_within_travel

from smarpod_pin import Pose
from smarpod_pin.pose import rigid_motions
from smarpod_pin.rotations import matrices, quaternion_entries, quaternions


@pytest.fixture(scope="module")
def poses(robot):
    P = random_poses_within_travel(robot, 3000, seed=11)
    P[:1500, 3:] *= 12.0  # large rotations: every branch of Shepperd's method
    return P


def test_quaternion_entries_are_the_batch_rows():
    A = np.random.default_rng(5).uniform(-np.pi, np.pi, (4000, 3))
    R = matrices(A)
    Q = quaternions(R)
    one = np.array([quaternion_entries(m) for m in R.reshape(-1, 9).tolist()])
    np.testing.assert_array_equal(one, Q)
    tr = np.trace(R, axis1=1, axis2=2)
    cases = np.argmax(np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]]), axis=0)
    assert set(cases.tolist()) == {0, 1, 2, 3}  # every branch was taken
    # a unit quaternion of the same rotation (Pinocchio's (x, y, z, w), w >= 0)
    import pinocchio as pin

    for m, q in zip(R[:50], Q[:50]):
        np.testing.assert_allclose(pin.Quaternion(q[3], *q[:3]).toRotationMatrix(), m, atol=1e-15)
        assert q[3] >= 0.0


def test_configuration_one_is_the_batch_row(robot, poses):
    ev = robot.pose_evaluator
    R, p = rigid_motions(poses, robot.home_position)
    Q = robot.maps.joints_batch(R, p)
    batch = ev.configurations(Q, R, p)
    one = np.array([ev.configuration_one(Q[k], R[k], p[k]) for k in range(len(poses))])
    np.testing.assert_array_equal(one, batch)


@pytest.mark.parametrize("collisions", ["all", "feasible", "none"])
def test_reachable_is_the_batch_row(robot, poses, collisions):
    some = poses[1200:1800]  # large and small rotations
    res = robot.reachable_batch(some, collisions=collisions)
    if collisions == "all":
        assert res.colliding.any() and res.within_limits.any()  # both kinds are compared
    for k, p in enumerate(some.tolist()):
        one, many = robot.reachable(Pose(*p), collisions=collisions), res.reasons(k)
        assert one.ok == many.ok and one.reasons == many.reasons
        assert one.tilt == many.tilt and one.collisions_checked == many.collisions_checked
        np.testing.assert_array_equal(one.q, many.q)
