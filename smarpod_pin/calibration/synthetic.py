r"""Synthetic calibration data: a perturbed "true" robot and noisy measurements of it.

Used by the tests, the notebook and the benchmark, and to rehearse a calibration
campaign before running it. The true robot is any :class:`~smarpod_pin.robot.SmarPod`
(e.g. :func:`perturbed_geometry` of the nominal one, :func:`with_sensor_errors` for its
sensors); data are generated **without the DGM**: a true pose :math:`P` gives the true
joints :math:`q = \mathrm{IGM}_{true}(P)` (the geometric IGM of the robot's maps), the
readings :math:`f^{-1}(q_a) + n_a` (:math:`f` the true sensor model of the robot's geometry,
:mod:`smarpod_pin.sensors`) and the measured pose :math:`P \oplus n` (rotation noise
:math:`\exp(n_R) R`), in the robot's frame or, given the instrument's and the target's true
placements, as the target's placement in the instrument frame with the noise added there.
:func:`with_outliers` replaces some rows by gross errors.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, flag, integer, length_array, positive, real
from ..exceptions import ArgumentTypeError, InvalidInputError, OutOfRangeError
from ..geometry import Geometry, LegDeviation
from ..igm import closed_form_batch
from ..limits import rotule_tilt
from ..pose import PoseOptions, poses_in_range, rigid_motions
from ..robot import SmarPod
from ..rotations import angles, check_convention, exp3
from ..sensors import SensorSpec
from ._checks import indices, instance, text
from ._checks import seed as check_seed
from .measurements import DistanceMeasurements, JointDisplacementMeasurements, PoseMeasurements
from .parameters import Placement

#: The thesis' interferometer joints (section 4.2): q1, q2, q4, q5, q7 as (leg, joint).
THESIS_JOINTS: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 0))

#: Default sampling box of the poses: half the datasheet full travels,
#: (x, y, z) [m] and (rx, ry, rz) [rad].
DEFAULT_HALF_RANGES: tuple[float, ...] = (5e-3, 5e-3, 2.5e-3, *np.radians([8.5, 10.0, 17.5]).tolist())


def perturbed_geometry(
    base: Geometry,
    seed: int = 0,
    offset: float = 50e-6,
    tilt: float = 2e-3,
    scale: float = 1e-2,
    point: float = 50e-6,
    name: str = "perturbed",
) -> Geometry:
    """``base`` with random deviations, normal with these standard deviations.

    Args:
        base: Geometry to perturb (its deviations are replaced).
        seed: Random seed.
        offset: Zero offsets [m]; ``tilt`` axis tilts [rad]; ``scale`` actuator
            scales [-]; ``point`` platform points [m] (each >= 0).
        name: The geometry's name.
    """
    instance("base", base, Geometry, "a Geometry")
    offset, point = real("offset", offset, "m", lo=0.0), real("point", point, "m", lo=0.0)
    tilt, scale = real("tilt", tilt, "rad", lo=0.0), real("scale", scale, "(dimensionless)", lo=0.0)
    text("name", name)
    rng = np.random.default_rng(check_seed("seed", seed))
    devs = tuple(
        LegDeviation.from_vector(np.concatenate([
            rng.normal(0, offset, 3), rng.normal(0, tilt, 6), rng.normal(0, scale, 2),
            rng.normal(0, point, 3),
        ]))
        for _ in range(3)
    )
    return base.with_deviations(devs, name=name)


def with_sensor_errors(
    geometry: Geometry,
    spec: str = "poly:2+periodic:1.0",
    amplitude: tuple[float, float] = (1e-6, 3e-6),
    seed: int = 0,
    length: float = 6e-3,
) -> Geometry:
    """``geometry`` with a random sensor model on every actuator: the terms of ``spec``
    (:class:`~smarpod_pin.sensors.SensorSpec`), each term's amplitude uniform in ``amplitude``
    [m] with a random sign (a periodic term: that amplitude at a random phase), polynomial
    length ``length`` [m] (the SmarPod 115.25's half travel)."""
    instance("geometry", geometry, Geometry, "a Geometry")
    text("spec", spec)
    amp = finite_array("amplitude", amplitude, (2,), "(2,) [m] (lowest, highest)")
    if not 0.0 <= amp[0] <= amp[1]:
        raise OutOfRangeError("amplitude", tuple(amplitude), "0 <= lowest <= highest [m]")
    length = positive("length", length, "m")
    rng = np.random.default_rng(check_seed("seed", seed))
    tpl = SensorSpec.parse(spec).template(np.full((3, 2), length), geometry.leg_names)
    out = []
    for a in tpl.actuators:
        c = list(rng.uniform(*amplitude, len(a.poly)) * rng.choice([-1.0, 1.0], len(a.poly)))
        for _ in a.periods:
            amp, phase = rng.uniform(*amplitude), rng.uniform(0.0, 2.0 * np.pi)
            c += [amp * np.cos(phase), amp * np.sin(phase)]
        out.append(a.with_coefficients(c))
    return geometry.with_sensors(type(tpl)(tuple(out)))


def true_joints(robot: SmarPod, poses: ArrayLike, convention: str = "thesis") -> NDArray:
    """The robot's true joint values (N, 3, 3) [m] at ``poses`` (N, 6): the geometric IGM of its maps
    (what :meth:`SmarPod.igm_batch` computes, without any sensor model)."""
    _robot(robot)
    return _true_joints(robot, poses_in_range(poses, "poses"), convention)


def _true_joints(robot: SmarPod, P: NDArray, convention: str) -> NDArray:
    """:func:`true_joints` of poses already checked (the simulations check theirs first)."""
    return closed_form_batch(robot.maps, P, robot.home_position, PoseOptions.make(convention))


def readings(robot: SmarPod, q: NDArray) -> NDArray:
    """The sensor readings (N, 3, 2) [m] of true joint values ``q`` (N, 3, 3): :math:`f^{-1}(q_a)`."""
    _robot(robot)
    q = finite_array("q", q, (None, 3, 3), "(N, 3, 3) [m]")
    sensors = robot.geometry.sensors
    qa = q[:, :, :2]
    return qa if sensors.is_identity else sensors.readings(qa)


def random_poses(
    robot: SmarPod,
    n: int,
    seed: int = 0,
    half_ranges: ArrayLike = DEFAULT_HALF_RANGES,
    convention: str = "thesis",
) -> NDArray:
    """``n`` random poses (n, 6) [m, rad], uniform in ``half_ranges`` (6,), kept if within every limit.

    Within every joint travel of ``robot`` (:meth:`Limits.within` on :meth:`SmarPod.igm_batch`)
    and its rotule tilt limit. Vectorised: batches of candidates, rejection.

    Raises:
        InvalidInputError: fewer than 1 % of the candidates are within the limits.
    """
    _robot(robot)
    n = integer("n", n, lo=0, hi=10**8)
    h = finite_array("half_ranges", half_ranges, (6,), "(6,) [m, m, m, rad, rad, rad]")
    if (h < 0).any():
        k = int(np.argmax(h < 0))
        raise OutOfRangeError(f"half_ranges[{k}]", float(h[k]), "[0, inf) [m or rad]")
    check_convention(convention)
    rng = np.random.default_rng(check_seed("seed", seed))
    out: list[NDArray] = [np.zeros((0, 6))]
    got, tried = 0, 0
    while got < n:
        m = max(64, 4 * (n - got))
        P = rng.uniform(-1.0, 1.0, (m, 6)) * h
        Q = true_joints(robot, P, convention)
        R, _ = rigid_motions(P, robot.home_position, PoseOptions.make(convention))
        ok = robot.limits.within(Q) & (rotule_tilt(R) <= robot.limits.accept_tilt)
        out.append(P[ok])
        got += int(ok.sum())
        tried += m
        if tried > 100 * max(n, 64) and got < 0.01 * tried:
            raise InvalidInputError(
                f"only {got} of {tried} poses in half_ranges {h.tolist()} are within limits")
    return np.concatenate(out)[:n]


class _NoNoise:
    """A stand-in generator whose normal draws are zeros (exact synthetic data)."""

    def normal(self, loc: float = 0.0, scale: float = 1.0, size: object = None) -> NDArray:
        return np.zeros(size) + loc  # type: ignore[arg-type]


def _rng(seed: int, noise: bool) -> np.random.Generator:
    seed, noise = check_seed("seed", seed), flag("noise", noise)
    return np.random.default_rng(seed) if noise else _NoNoise()  # type: ignore[return-value]


def _robot(robot: SmarPod) -> SmarPod:
    return instance("robot", robot, SmarPod, "a SmarPod")


def _noisy_rotation(R: NDArray, sigma: NDArray, rng: np.random.Generator) -> NDArray:
    return exp3(rng.normal(size=(len(R), 3)) * sigma[:, None]) @ R


def simulate_poses(
    robot: SmarPod,
    poses: ArrayLike,
    sigma_translation: float = 1e-6,
    sigma_rotation: float = 20e-6,
    sigma_actuator: float = 1e-9,
    seed: int = 0,
    convention: str = "thesis",
    noise: bool = True,
    instrument: Placement | None = None,
    target: Placement | None = None,
) -> PoseMeasurements:
    """(a) Pose measurements of the true ``robot`` at its true ``poses`` (N, 6) [m, rad].

    Readings :math:`q_r = f^{-1}(\\mathrm{IGM}(P)_a) + n_a`; measured ``E`` with
    :math:`\\sigma_t` per coordinate [m], rotation :math:`\\exp(n_R) R`, :math:`\\sigma_R` [rad].
    With ``instrument`` (:math:`{}^B M_I`) the rows are in the instrument frame: the target
    ``T`` (``target`` = :math:`{}^P M_T`, default ``P`` itself) as the instrument sees it,
    :math:`{}^I M_T = {}^B M_I^{-1}\\, {}^B M_P\\, {}^P M_T`, its origin with :math:`\\sigma_t` per
    coordinate of ``I``, its rotation :math:`\\exp(n_R)\\, {}^I R_T`.
    With ``noise=False`` the data are exact (the sigmas are still stated).
    """
    _robot(robot)
    P = poses_in_range(poses, "poses")
    sigma_translation = positive("sigma_translation", sigma_translation, "m")
    sigma_rotation = positive("sigma_rotation", sigma_rotation, "rad")
    sigma_actuator = positive("sigma_actuator", sigma_actuator, "m")
    instance("instrument", instrument, Placement, "a Placement (B <- I)", optional=True)
    instance("target", target, Placement, "a Placement (P <- T)", optional=True)
    check_convention(convention)
    rng = _rng(seed, noise)
    n = len(P)
    q = readings(robot, _true_joints(robot, P, convention)) + rng.normal(0.0, sigma_actuator, (n, 3, 2))
    R, p = rigid_motions(P, robot.home_position, PoseOptions.make(convention))
    if instrument is None:
        E = p + R @ robot.home_position + rng.normal(0.0, sigma_translation, (n, 3))
        Rm = _noisy_rotation(R, np.full(n, sigma_rotation), rng)
        meas = np.concatenate([E - robot.home_position, angles(Rm, convention)], axis=1)
        frame = "robot"
    else:
        Y = Placement() if target is None else target
        X = instrument
        E = p + R @ robot.home_position
        xT = E + np.einsum("nij,j->ni", R, Y.t)
        t = (xT - X.t) @ X.R + rng.normal(0.0, sigma_translation, (n, 3))  # R_X^T (x - t_X)
        Rm = _noisy_rotation(X.R.T @ R @ Y.R, np.full(n, sigma_rotation), rng)
        meas = np.concatenate([t, angles(Rm, convention)], axis=1)
        frame = "instrument"
    return PoseMeasurements(q, meas, np.full(n, sigma_translation), np.full(n, sigma_rotation),
                            np.full(n, sigma_actuator), convention, frame)


def interferometer_rows(
    poses: ArrayLike,
    joints: Sequence[tuple[int, int]] = THESIS_JOINTS,
    reference: ArrayLike | None = None,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Rows measuring ``joints`` (leg, joint) from ``reference`` (default home) to each pose.

    Returns:
        ``(pose_from, pose_to, leg, joint)`` for :class:`JointDisplacementMeasurements`,
        ``len(poses) * len(joints)`` rows, pose-major.
    """
    P = poses_in_range(poses, "poses")
    ref = np.zeros(6) if reference is None else poses_in_range(
        np.reshape(finite_array("reference", reference, (6,), "(6,) [m, rad]"), (1, 6)), "reference")[0]
    J = _joints("joints", joints)
    k = len(J)
    return (np.tile(ref, (len(P) * k, 1)), np.repeat(P, k, axis=0), np.tile(J[:, 0], len(P)),
            np.tile(J[:, 1], len(P)))


def thesis_protocol_rows() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The thesis' protocol (section 4.2) as rows: q1, q4, q7 from home to z = -2 mm;
    q2, q5 from z = -2 mm to (z = -2 mm, rz = 3 deg)."""
    z2 = np.array([0.0, 0.0, -2e-3, 0.0, 0.0, 0.0])
    rz3 = z2 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.radians(3.0)])
    a = interferometer_rows(z2[None], ((0, 0), (1, 0), (2, 0)))
    b = interferometer_rows(rz3[None], ((0, 1), (1, 1)), reference=z2)
    return tuple(np.concatenate([x, y]) for x, y in zip(a, b))  # type: ignore[return-value]


def simulate_joint_displacements(
    robot: SmarPod,
    pose_from: ArrayLike,
    pose_to: ArrayLike,
    leg: ArrayLike,
    joint: ArrayLike,
    sigma: float = 0.1e-6,
    seed: int = 0,
    convention: str = "thesis",
    noise: bool = True,
    cosine_error: dict[str, float] | None = None,
) -> JointDisplacementMeasurements:
    """(b) Interferometer displacements [m] of the true ``robot``'s stages between commanded poses
    (``noise=False``: exact data, sigmas still stated). ``cosine_error``: per run (``"A.radial"``...,
    one per stage) the beam's true cosine error :math:`\\varepsilon` (the reading is
    :math:`(1 - \\varepsilon)` times the displacement); given, the rows ask for its estimation."""
    _robot(robot)
    A = poses_in_range(pose_from, "pose_from")
    B = poses_in_range(pose_to, "pose_to", rows=len(A))
    sigma = positive("sigma", sigma, "m")
    check_convention(convention)
    if cosine_error is not None:
        instance("cosine_error", cosine_error, dict, "a dict of run -> cosine error [-]")
        cosine_error = {text("cosine_error key", k): real(f"cosine_error[{k!r}]", v, "(dimensionless)",
                                                          lo=-1.0, hi=1.0) for k, v in cosine_error.items()}
    legs, joints = indices("leg", leg, len(A), 3), indices("joint", joint, len(A), 3)
    rng = _rng(seed, noise)
    n = np.arange(len(A))
    dq = (_true_joints(robot, B, convention) - _true_joints(robot, A, convention))[n, legs, joints]
    d = np.linalg.norm(robot.maps.axes[legs, :, joints], axis=1) * dq
    out = JointDisplacementMeasurements(A, B, legs, joints, d, np.full(len(A), sigma), convention,
                                        estimate_cosine_error=cosine_error is not None)
    if cosine_error is not None:
        d = d * (1.0 - np.array([cosine_error.get(r, 0.0) for r in out.run]))  # type: ignore[union-attr]
    return dataclasses.replace(out, displacement=d + rng.normal(0.0, sigma, len(A)))


def simulate_distances(
    robot: SmarPod,
    poses_a: ArrayLike,
    points_a: ArrayLike,
    points_b: ArrayLike,
    poses_b: ArrayLike | None = None,
    sigma: float = 1e-6,
    sigma_actuator: float = 1e-9,
    seed: int = 0,
    convention: str = "thesis",
    noise: bool = True,
) -> DistanceMeasurements:
    """(c) Distances [m] of the true ``robot``: platform targets ``points_a`` (N, 3) in ``P`` at
    ``poses_a`` to platform targets ``points_b`` at ``poses_b``, or, with ``poses_b=None``,
    to base points ``points_b`` (N, 3) in ``B`` (``noise=False``: exact data, sigmas still stated)."""
    _robot(robot)
    Pa = poses_in_range(poses_a, "poses_a")
    sigma = positive("sigma", sigma, "m")
    sigma_actuator = positive("sigma_actuator", sigma_actuator, "m")
    check_convention(convention)
    n = len(Pa)
    ta = length_array("points_a", points_a, (n, 3), f"({n}, 3) [m]")
    tb = length_array("points_b", points_b, (n, 3), f"({n}, 3) [m]")
    rng = _rng(seed, noise)
    E0 = robot.home_position

    def target(P: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        R, p = rigid_motions(P, E0, PoseOptions.make(convention))
        x = p + R @ E0 + np.einsum("nij,nj->ni", R, t)
        qa = readings(robot, _true_joints(robot, P, convention))
        return x, qa + rng.normal(0.0, sigma_actuator, (n, 3, 2))

    xa, qa = target(Pa, ta)
    if poses_b is None:
        xb, qb, on = tb, np.zeros((n, 3, 2)), np.zeros(n, dtype=bool)
    else:
        Pb = poses_in_range(poses_b, "poses_b", rows=n)
        xb, qb = target(Pb, tb)
        on = np.ones(n, dtype=bool)
    d = np.linalg.norm(xa - xb, axis=1) + rng.normal(0.0, sigma, n)
    return DistanceMeasurements(ta, qa, tb, qb, on, d, np.full(n, sigma), np.full(n, sigma_actuator))


def with_outliers(
    meas: PoseMeasurements | JointDisplacementMeasurements | DistanceMeasurements,
    fraction: float = 0.02,
    size: float = 0.5e-3,
    seed: int = 0,
) -> tuple[PoseMeasurements | JointDisplacementMeasurements | DistanceMeasurements, NDArray]:
    """``meas`` with ``round(fraction * N)`` random rows made gross errors of ``size`` [m]: a pose's
    measured position moved by ``size`` in a random direction, a displacement or distance changed by
    ``+-size``. Returns the measurements and the sorted rows changed."""
    instance("meas", meas, (PoseMeasurements, JointDisplacementMeasurements, DistanceMeasurements),
             "a PoseMeasurements, JointDisplacementMeasurements or DistanceMeasurements")
    fraction = real("fraction", fraction, "(dimensionless)", lo=0.0, hi=1.0)
    size = positive("size", size, "m")
    rng = np.random.default_rng(check_seed("seed", seed))
    n = len(meas)
    if not n:
        raise InvalidInputError("meas has no rows to make outliers of")
    rows = np.sort(rng.choice(n, max(1, round(fraction * n)), replace=False))
    if isinstance(meas, PoseMeasurements):
        u = rng.normal(size=(len(rows), 3))
        P = meas.poses.copy()
        P[rows, :3] += size * u / np.linalg.norm(u, axis=1, keepdims=True)
        return dataclasses.replace(meas, poses=P), rows
    field_name = "displacement" if isinstance(meas, JointDisplacementMeasurements) else "distance"
    v = getattr(meas, field_name).copy()
    v[rows] += size * rng.choice([-1.0, 1.0], len(rows))
    return dataclasses.replace(meas, **{field_name: v}), rows


def _joints(name: str, value: object) -> NDArray:
    """``(leg, joint)`` pairs (K, 2), each index 0, 1 or 2."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ArgumentTypeError(name, value, "a sequence of (leg, joint) pairs, each 0, 1 or 2")
    out = []
    for k, pair in enumerate(value):
        if isinstance(pair, (str, bytes)) or not isinstance(pair, (Sequence, np.ndarray)) or len(pair) != 2:
            raise ArgumentTypeError(f"{name}[{k}]", pair, "a (leg, joint) pair, each 0, 1 or 2")
        out.append([integer(f"{name}[{k}][{i}]", v, lo=0, hi=2) for i, v in enumerate(pair)])
    if not out:
        raise ArgumentTypeError(name, value, "at least one (leg, joint) pair, each 0, 1 or 2")
    return np.array(out, dtype=int).reshape(-1, 2)
