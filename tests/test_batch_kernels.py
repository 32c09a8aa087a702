"""The C loops (IGM, Jacobians, rotule offsets) against their numpy forms and the single calls (C and Python).

Both paths do each pose's IEEE operations in the same order (no BLAS products, no FMA),
so they are compared bitwise. The one input they do not share is the trigonometry of
the angles: the compiled loop and the single calls call the C library's ``sin``/``cos``,
the numpy path numpy's. Where numpy's equal the C library's on this machine (checked
first, on 10^5 angles) the comparison is bitwise; elsewhere (SIMD builds may differ by
an ulp) it is to 4 ulp of the joint values (|q| < 0.02 m: 4 * 3.5e-18 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_poses_within_travel
from test_deviations import perturbed_geometry

from smarpod_pin import Pose, SmarPod
from smarpod_pin.compiled import pose_kernels
from smarpod_pin.igm import closed_form, closed_form_batch
from smarpod_pin.pose import PoseOptions
from smarpod_pin.singularity import measures_batch
from smarpod_pin.velocity import closed_form as jacobian_one
from smarpod_pin.velocity import closed_form_batch as jacobians_batch
from smarpod_pin.velocity import offsets_batch

OPTIONS = [
    PoseOptions.make(),
    PoseOptions.make("smaract"),
    PoseOptions.make("thesis", (1e-3, -2e-3, 0.01), "fixed"),
    PoseOptions.make("smaract", (2e-3, 1e-3, 0.03), "relative"),
]


def _numpy_trig_is_libm() -> bool:
    x = np.random.default_rng(0).uniform(-0.5, 0.5, 100_000)
    return bool(
        np.array_equal(np.cos(x), [math.cos(v) for v in x.tolist()])
        and np.array_equal(np.sin(x), [math.sin(v) for v in x.tolist()])
    )


SAME_TRIG = _numpy_trig_is_libm()


def _assert_equal(a: np.ndarray, b: np.ndarray, scale: float) -> None:
    if SAME_TRIG:
        np.testing.assert_array_equal(a, b)
    else:  # pragma: no cover - machines whose numpy sin/cos differ from the C library's
        np.testing.assert_allclose(a, b, rtol=0, atol=4 * np.spacing(scale))


@pytest.fixture(scope="module", params=["nominal", "perturbed"])
def bot(request, robot):
    return robot if request.param == "nominal" else SmarPod(perturbed_geometry(3))


@pytest.fixture(scope="module")
def poses(bot):
    return random_poses_within_travel(bot, 2000, seed=4)


@pytest.fixture(scope="module", autouse=True)
def _needs_compiler():
    if pose_kernels() is None:
        pytest.skip("no C compiler: only the numpy and Python paths run")


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: f"{o.convention}-{o.pivot_mode}-{o.pivot is None}")
def test_igm_compiled_numpy_and_single_agree(bot, poses, options):
    a = closed_form_batch(bot.maps, poses, bot.home_position, options, compiled=True)
    b = closed_form_batch(bot.maps, poses, bot.home_position, options, compiled=False)
    _assert_equal(a, b, 0.02)
    o = options
    some = [Pose(*p, o.convention, o.pivot, o.pivot_mode) for p in poses[:300].tolist()]
    single = np.array([bot.igm(p) for p in some])
    np.testing.assert_array_equal(single, a[:300])  # both the C library's trigonometry
    python = np.array([closed_form(bot.maps, p, bot.home_position, compiled=False)[0] for p in some])
    np.testing.assert_array_equal(python, a[:300])  # Python's math is the C library's too
    facade = bot.igm_batch(poses, o.convention, o.pivot, o.pivot_mode)
    np.testing.assert_array_equal(facade, a)


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: f"{o.convention}-{o.pivot_mode}-{o.pivot is None}")
def test_jacobians_and_offsets_compiled_and_numpy_agree(bot, poses, options):
    J1, Jp1 = jacobians_batch(bot.maps, poses, bot.home_position, options, compiled=True)
    J2, Jp2 = jacobians_batch(bot.maps, poses, bot.home_position, options, compiled=False)
    _assert_equal(J1, J2, 0.1)
    _assert_equal(Jp1, Jp2, 0.1)
    o = options
    for n, p in enumerate(poses[:200].tolist()):
        pose = Pose(*p, o.convention, o.pivot, o.pivot_mode)
        np.testing.assert_array_equal(bot.jacobian(pose), J1[n])
        J, Jp = jacobian_one(bot.maps, pose, bot.home_position)
        Jpy, Jppy = jacobian_one(bot.maps, pose, bot.home_position, compiled=False)
        np.testing.assert_array_equal(J, J1[n])
        np.testing.assert_array_equal(Jp, Jp1[n])
        np.testing.assert_array_equal(Jpy, J1[n])
        np.testing.assert_array_equal(Jppy, Jp1[n])
    r1 = offsets_batch(bot.maps, poses, bot.home_position, options, compiled=True)
    r2 = offsets_batch(bot.maps, poses, bot.home_position, options, compiled=False)
    _assert_equal(r1, r2, 0.02)
    L = bot.characteristic_length
    m1 = measures_batch(bot.maps, poses, bot.home_position, L, options, compiled=True)
    m2 = measures_batch(bot.maps, poses, bot.home_position, L, options, compiled=False)
    # One-sided Jacobi (compiled) against LAPACK's gesdd (numpy): gesdd's error bound is
    # p(n) eps sigma_max with p(n) a modest function of n; measured here up to 23 eps
    # (sigma_max(A_L) = sqrt(3)), where Jacobi was within 1 ulp of a 40-digit reference
    # (mpmath, checked once): 64 eps * sigma_max. The condition number's relative error is
    # that over sigma_min: 64 eps * condition.
    eps = np.finfo(float).eps
    np.testing.assert_allclose(m1.parallel, m2.parallel, rtol=0, atol=64 * eps * np.sqrt(3.0))
    assert np.all(np.abs(m1.condition - m2.condition) <= 64 * eps * m2.condition**2)


def test_workers_give_the_same_floats(robot):
    P = random_poses_within_travel(robot, 20_000, seed=8)
    np.testing.assert_array_equal(robot.igm_batch(P, workers=2), robot.igm_batch(P))
    np.testing.assert_array_equal(robot.jacobian_batch(P, workers=2), robot.jacobian_batch(P))
    a, b = robot.singularity_measures(P, workers=2), robot.singularity_measures(P)
    np.testing.assert_array_equal(a.parallel, b.parallel)
    np.testing.assert_array_equal(a.condition, b.condition)


def test_workers_give_the_same_results_on_every_batch(robot):
    """workers= on the other batch methods (threads over row ranges): the same results."""
    import pinocchio as pin

    from smarpod_pin import Box, Cylinder, Scene

    P = random_poses_within_travel(robot, 9000, seed=9)
    P[:3000, 3:] *= 6.0  # some out of limits and colliding
    a, b = robot.reachable_batch(P, workers=2), robot.reachable_batch(P)
    assert a.colliding.any()
    for name in ("q", "tilt", "limit_violated", "collision_checked", "collision_rows", "collision_pairs",
                 "collision_depths"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    within = P[3000:]
    np.testing.assert_array_equal(robot.direct_jacobian_batch(within, workers=2),
                                  robot.direct_jacobian_batch(within))
    va, vb = robot.velocity_limits_batch(within, workers=2), robot.velocity_limits_batch(within)
    for name in ("axes", "limiting", "linear_isotropic", "angular_isotropic"):
        np.testing.assert_array_equal(getattr(va, name), getattr(vb, name))
    top, z = robot.platform_top, robot.home_position[2]
    at = [pin.SE3(np.eye(3), np.array([0.0, 0.0, h])) for h in (top + 1e-3, z + top + 7e-3)]
    scene = Scene().add_sample("holder", Box((10e-3, 10e-3, 2e-3)), at[0])
    scene = scene.add_obstacle("pole", Cylinder(5e-3, 4e-3), at[1])
    sem = robot.with_scene(scene)
    Q = within[:8200]
    np.testing.assert_array_equal(sem.clearance_batch(Q, workers=2), sem.clearance_batch(Q))


def test_results_hold_what_was_asked_for(robot):
    """No (N, pairs) array in a reachability result: the colliding pairs are entries, the
    clearance is absent unless asked for; the dense views are built when read."""
    P = random_poses_within_travel(robot, 2000, seed=10)
    P[:500, 3:] *= 6.0
    for collisions in ("none", "all"):
        res = robot.reachable_batch(P, collisions=collisions)
        arrays = [v for v in vars(res).values() if isinstance(v, np.ndarray)]
        assert max(a.size for a in arrays) <= 19 * len(P)  # limit_violated (N, 19) is the largest
        assert res.clearance is None and res.clearance_pair is None
        assert res.penetration.shape == (len(P), robot.collision_checker.n_pairs)
        assert (np.isnan(res.penetration).all() if collisions == "none"
                else np.array_equal(~np.isnan(res.penetration), res.colliding))
