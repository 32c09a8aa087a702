r"""Measurement models: predictions, whitened residuals and their Jacobians in the deviations.

Each model binds one block of measurements (:mod:`.measurements`) and evaluates, on the
robot at the current deviations (:class:`~.kinematics.Kinematics`: its Pinocchio model holds
them, written by :class:`~.kinematics.KinematicsEvaluator` without a rebuild), the residuals
*measured - predicted* and their
Jacobian with respect to the full deviation vector :math:`\theta` (42,)
(:mod:`.sensitivity`). Residuals are whitened, :math:`\tilde r = L^{-1} r` with
:math:`L L^\top = \Sigma` the residual covariance, so the weighted least-squares cost
is :math:`\tfrac12 |\tilde r|^2`.

(a) Poses at actuator readings (:class:`PoseModel`)
    Prediction by the package's DGM (:func:`forward`, vectorised), warm-started from
    the last solution (first: the passive values of the measured poses). With
    :math:`g(\xi, \theta) = q_a` the actuated rows of the IGM at the platform twist
    :math:`\xi = (\delta E, \delta\omega)`, the implicit function theorem gives
    :math:`\partial\xi/\partial\theta = -J^{-1}\, \partial g/\partial\theta` (:math:`J` the
    6 x 6 inverse kinematic Jacobian). Residual (6,): :math:`E_m - E` [m] and
    :math:`\log(R_m R^\top)` [rad], whose derivative along :math:`R \to \exp(\delta\omega) R`
    is :math:`-J_{\log}(R_m R^\top)\, \delta\omega`. Covariance:
    :math:`\mathrm{diag}(\sigma_t^2 I, \sigma_R^2 I) + K \sigma_a^2 K^\top`,
    :math:`K = \mathrm{diag}(I, J_{\log}) J^{-1}` (the sensor noise carried to the pose).
(b) Joint displacements between commanded poses (:class:`JointDisplacementModel`)
    The controller reaches the commanded poses; the stage moves by
    :math:`|a_{ik}|\,(q_{ik}(P_2) - q_{ik}(P_1))` along its axis (the IGM, closed form).
    Zero offsets cancel in the difference, and actuator scales cancel in
    :math:`|a|\, q`: neither is observable this way.
(c) Distances (:class:`DistanceModel`)
    Target :math:`x = E + R\, t` (:math:`t` in ``P``) at each actuator reading (DGM),
    :math:`d = |x_a - x_b|`, :math:`\partial d = n^\top (\delta x_a - \delta x_b)`,
    :math:`\delta x = \delta E + \delta\omega \times R t`; the sensor noise adds
    :math:`\sigma_a^2 |n^\top K_x|^2` per platform end.

The weights (covariances) are computed once, by :meth:`prepare` on the starting robot,
and then held fixed, so the cost is one fixed quadratic form of the residuals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..dgm import TOL, solve
from ..exceptions import CalibrationError, SmarPodError
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions, rigid_motions
from ..robot import SmarPod
from ..rotations import hat, jlog3, log3
from .kinematics import Kinematics
from .measurements import (
    DistanceMeasurements,
    JointDisplacementMeasurements,
    MeasurementSet,
    PoseMeasurements,
)
from .parameters import PER_LEG
from .sensitivity import GeometrySensitivity, LegSensitivity, joint_parameter_jacobian, joint_twist_jacobian

NP = 3 * PER_LEG

#: A robot the models predict with: a built :class:`~smarpod_pin.robot.SmarPod`, or the
#: :class:`~.kinematics.Kinematics` of one at some deviations.
RobotLike = SmarPod | Kinematics


@dataclass(frozen=True)
class ModelState:
    """A robot at some deviations, with the derivatives the models need (one evaluation's).

    Attributes:
        kinematics: The robot's kinematics (its Pinocchio model holds the deviations).
        sens: Axis derivatives at those deviations.
    """

    kinematics: Kinematics
    sens: LegSensitivity

    @classmethod
    def of(cls, robot: RobotLike, sensitivity: GeometrySensitivity) -> ModelState:
        """The state of a robot at its own deviations, with ``sensitivity``'s derivatives there."""
        kin = Kinematics.of(robot)
        return cls(kin, sensitivity.at(kin.geometry))


@dataclass(frozen=True)
class Forward:
    """Platform placements from actuator readings (the DGM), batched.

    Attributes:
        R: Rotations of ``P`` in ``B`` (N, 3, 3) (= the rigid motions' ``R``: home is unrotated).
        E: Origins of ``P`` in ``B`` (N, 3) [m].
        p: Rigid-motion translations ``E - R E0`` (N, 3) [m].
        passive: Passive values (N, 3) [m] (the next warm start).
    """

    R: NDArray
    E: NDArray
    p: NDArray
    passive: NDArray


def forward(robot: RobotLike, q_active: NDArray, guess: NDArray | None = None) -> Forward:
    """DGM of ``robot`` at actuator readings (N, 3, 2) [m], warm-started from passive values (N, 3).

    The package's DGM (:mod:`smarpod_pin.dgm`, the solver behind :meth:`SmarPod.dgm
    <smarpod_pin.robot.SmarPod.dgm>`, on the robot's model: :attr:`Kinematics.dgm
    <.kinematics.Kinematics.dgm>`): one vectorised Newton from each sample's own guess
    (tracking its assembly mode; default: the passive values 0 of home), stopped at
    1e-15 m on the rotule distances. A sample where it fails goes through
    :func:`smarpod_pin.dgm.solve` with that guess (what ``SmarPod.dgm`` runs: the nearest
    real mode). Readings are not checked against the travels: a measured reading is
    what it is.

    Raises:
        CalibrationError: the DGM fails on a reading (which one, and why).
    """
    kin = Kinematics.of(robot)
    solver = kin.dgm
    Qa = np.asarray(q_active, dtype=float)
    n = Qa.shape[0]
    S0 = np.zeros((n, 3)) if guess is None else np.asarray(guess, dtype=float)
    Bl = solver.lines_batch(Qa)
    S, it, ok = solver.newton_batch(Bl, S0)
    for k in np.flatnonzero(~ok):
        try:
            res = solve(solver, kin.modes, Qa[k], np.concatenate([Qa[k], S0[k][:, None]], axis=1), None,
                        DEFAULT_POSE_OPTIONS, TOL, check_travel=False)
        except SmarPodError as exc:
            raise CalibrationError(
                f"DGM failed at actuator reading {k} {Qa[k].ravel().tolist()} m: {exc}") from exc
        S[k] = res.q[:, 2]
    res = solver.result_batch(Qa, Bl, S, it, DEFAULT_POSE_OPTIONS)
    R = np.asarray(res.rotation)
    E = np.asarray(res.translation)
    return Forward(R=R, E=E, p=E - R @ kin.home_position, passive=S)


def _actuated_jacobians(state: ModelState, f: Forward) -> tuple[NDArray, NDArray]:
    """Inverse kinematic Jacobian (N, 6, 6) and actuated IGM sensitivity (N, 6, 42) at placements ``f``."""
    maps = state.kinematics.maps
    q = maps.joints_batch(f.R, f.p)
    Jt = joint_twist_jacobian(maps, f.R, f.p, f.E)[:, :, :2, :].reshape(-1, 6, 6)
    Jq = joint_parameter_jacobian(maps, state.sens, f.R, q)[:, :, :2, :].reshape(-1, 6, NP)
    return Jt, Jq


def twist_parameter_jacobian(state: ModelState, f: Forward) -> NDArray:
    r"""Sensitivity of the DGM's platform twist to the deviations, (N, 6, 42).

    :math:`\partial\xi/\partial\theta = -J^{-1}\, \partial q_a/\partial\theta` at the
    placements ``f`` (rows :math:`\delta E` [m], :math:`\delta\omega` [rad], in ``B``).
    """
    Jt, Jq = _actuated_jacobians(state, f)
    return -np.linalg.solve(Jt, Jq)


def _whitening(cov: NDArray) -> NDArray:
    """``L^{-1}`` (N, m, m) of covariances (N, m, m)."""
    L = np.linalg.cholesky(cov)
    return np.linalg.inv(L)


@dataclass(frozen=True)
class Evaluation:
    """Residuals of one block.

    Attributes:
        residual: Measured minus predicted (N, m) in SI ([m] or [rad] per column).
        whitened: Whitened residuals (N * m,) [-].
        jacobian: ``d whitened / d theta`` (N * m, 42), or ``None`` if not asked.
    """

    residual: NDArray
    whitened: NDArray
    jacobian: NDArray | None


class PoseModel:
    """(a) Platform poses at actuator readings.

    Args:
        meas: The pose measurements.
    """

    kind = "poses"
    columns: tuple[tuple[str, str], ...] = (
        ("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad"))

    def __init__(self, meas: PoseMeasurements) -> None:
        self.meas = meas
        self._guess: NDArray | None = None
        self._W: NDArray | None = None

    def __len__(self) -> int:
        return len(self.meas)

    def measured(self, robot: RobotLike) -> tuple[NDArray, NDArray]:
        """Measured rotations (N, 3, 3) and platform origins ``E`` (N, 3) [m] in ``B``."""
        E0 = robot.home_position
        R, p = rigid_motions(self.meas.poses, E0, PoseOptions.make(self.meas.convention))
        return R, p + R @ E0

    def _initial_guess(self, robot: RobotLike) -> NDArray:
        Rm, Em = self.measured(robot)
        q = robot.maps.joints_batch(Rm, Em - Rm @ robot.home_position)
        return q[:, :, 2]

    def predict(self, robot: RobotLike) -> Forward:
        """Predicted placements at the actuator readings (DGM, warm-started from the last call,
        first from the passive values of the measured poses)."""
        kin = Kinematics.of(robot)
        if self._guess is None:
            self._guess = self._initial_guess(kin)
        f = forward(kin, self.meas.q_active, self._guess)
        self._guess = f.passive
        return f

    def _parts(self, state: ModelState) -> tuple[Forward, NDArray, NDArray, NDArray, NDArray]:
        f = self.predict(state.kinematics)
        Rm, Em = self.measured(state.kinematics)
        A = Rm @ np.swapaxes(f.R, 1, 2)
        r = np.concatenate([Em - f.E, log3(A)], axis=1)  # (N, 6)
        Jl = jlog3(A)
        return f, r, Jl, Rm, Em

    def prepare(self, state: ModelState) -> None:
        """Fix the weights at ``state``: pose noise plus the actuator noise carried through the DGM."""
        f, _, Jl, _, _ = self._parts(state)
        Jt, _ = _actuated_jacobians(state, f)
        K = np.linalg.inv(Jt)  # (N, 6, 6): twist per actuator
        K[:, 3:, :] = Jl @ K[:, 3:, :]
        cov = np.einsum("nij,nkj->nik", K, K) * (self.meas.sigma_actuator**2)[:, None, None]
        d = np.concatenate([np.repeat(self.meas.sigma_translation[:, None] ** 2, 3, 1),
                            np.repeat(self.meas.sigma_rotation[:, None] ** 2, 3, 1)], axis=1)
        cov[:, np.arange(6), np.arange(6)] += d
        self._W = _whitening(cov)

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (6 per row: E [m], rotation [rad]) and their Jacobian."""
        if self._W is None:
            self.prepare(state)
        f, r, Jl, _, _ = self._parts(state)
        W = self._W
        rw = np.einsum("nij,nj->ni", W, r).ravel()
        if not jacobian:
            return Evaluation(r, rw, None)
        dxi = twist_parameter_jacobian(state, f)  # (N, 6, 42): d twist / d theta
        dr = -dxi
        dr[:, 3:, :] = -Jl @ dxi[:, 3:, :]
        return Evaluation(r, rw, np.einsum("nij,njc->nic", W, dr).reshape(-1, NP))


class JointDisplacementModel:
    """(b) Stage displacements along their axes between two commanded poses.

    Args:
        meas: The joint-displacement measurements.
    """

    kind = "joint_displacements"
    columns: tuple[tuple[str, str], ...] = (("displacement", "m"),)

    def __init__(self, meas: JointDisplacementMeasurements) -> None:
        self.meas = meas

    def __len__(self) -> int:
        return len(self.meas)

    def prepare(self, state: ModelState) -> None:
        """Nothing to fix: the weights are the interferometer's sigmas."""

    def _motions(self, robot: RobotLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        m = self.meas
        E0 = robot.home_position
        R1, p1 = rigid_motions(m.pose_from, E0, PoseOptions.make(m.convention))
        R2, p2 = rigid_motions(m.pose_to, E0, PoseOptions.make(m.convention))
        return R1, p1, R2, p2

    def predict(self, robot: RobotLike) -> NDArray:
        """Predicted displacements (N,) [m]."""
        maps = robot.maps
        R1, p1, R2, p2 = self._motions(robot)
        n = np.arange(len(self))
        dq = (maps.joints_batch(R2, p2) - maps.joints_batch(R1, p1))[n, self.meas.leg, self.meas.joint]
        return np.linalg.norm(maps.axes[self.meas.leg, :, self.meas.joint], axis=1) * dq

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (one per row) and their Jacobian."""
        m = self.meas
        maps = state.kinematics.maps
        R1, p1, R2, p2 = self._motions(state.kinematics)
        n = np.arange(len(self))
        q1, q2 = maps.joints_batch(R1, p1), maps.joints_batch(R2, p2)
        dq = (q2 - q1)[n, m.leg, m.joint]
        a = maps.axes[m.leg, :, m.joint]  # (N, 3)
        na = np.linalg.norm(a, axis=1)
        r = m.displacement - na * dq
        rw = r / m.sigma
        if not jacobian:
            return Evaluation(r[:, None], rw, None)
        J1 = joint_parameter_jacobian(maps, state.sens, R1, q1)[n, m.leg, m.joint]  # (N, 42)
        J2 = joint_parameter_jacobian(maps, state.sens, R2, q2)[n, m.leg, m.joint]
        # d|a|/dtheta = a . da/dtheta / |a| (only the leg's own block)
        da = np.zeros((len(self), NP))
        for i in range(3):
            sel = m.leg == i
            if sel.any():
                dA = state.sens.daxes[i][:, m.joint[sel], :]  # (3, n_i, 14)
                da[sel, i * PER_LEG : (i + 1) * PER_LEG] = np.einsum("nx,xnc->nc", a[sel], dA) / na[sel, None]
        dpred = da * dq[:, None] + na[:, None] * (J2 - J1)
        return Evaluation(r[:, None], rw, -dpred / m.sigma[:, None])


class DistanceModel:
    """(c) Distances from platform targets to platform targets or base points.

    Args:
        meas: The distance measurements.
    """

    kind = "distances"
    columns: tuple[tuple[str, str], ...] = (("distance", "m"),)

    def __init__(self, meas: DistanceMeasurements) -> None:
        self.meas = meas
        self._guess: dict[str, NDArray] = {}
        self._w: NDArray | None = None
        self._onb = np.flatnonzero(meas.b_on_platform)

    def __len__(self) -> int:
        return len(self.meas)

    def _forward(self, robot: RobotLike, key: str, qa: NDArray) -> Forward:
        f = forward(robot, qa, self._guess.get(key))
        self._guess[key] = f.passive
        return f

    def _points(self, robot: RobotLike) -> tuple[NDArray, NDArray, Forward, Forward | None]:
        kin = Kinematics.of(robot)  # one DGM solver for both ends
        m = self.meas
        fa = self._forward(kin, "a", m.q_active_a)
        xa = fa.E + np.einsum("nij,nj->ni", fa.R, m.point_a)
        xb = m.point_b.copy()
        fb = None
        if self._onb.size:
            fb = self._forward(kin, "b", m.q_active_b[self._onb])
            xb[self._onb] = fb.E + np.einsum("nij,nj->ni", fb.R, m.point_b[self._onb])
        return xa, xb, fa, fb

    def _point_jacobians(self, state: ModelState, f: Forward, t: NDArray) -> tuple[NDArray, NDArray]:
        """``dx/dtheta`` (N, 3, 42) and ``dx/dq_a`` (N, 3, 6) of targets ``t`` (N, 3) in ``P``."""
        Jt, Jq = _actuated_jacobians(state, f)
        Rt = np.einsum("nij,nj->ni", f.R, t)
        X = np.concatenate([np.broadcast_to(np.eye(3), (len(t), 3, 3)), -hat(Rt)], axis=2)  # dx/dxi
        Jinv = np.linalg.inv(Jt)
        return -X @ (Jinv @ Jq), X @ Jinv

    def predict(self, robot: RobotLike) -> NDArray:
        """Predicted distances (N,) [m]."""
        xa, xb, _, _ = self._points(robot)
        return np.linalg.norm(xa - xb, axis=1)

    def prepare(self, state: ModelState) -> None:
        """Fix the weights: the distance sigma plus the actuator noise of each platform end."""
        m = self.meas
        xa, xb, fa, fb = self._points(state.kinematics)
        nvec = (xa - xb) / np.linalg.norm(xa - xb, axis=1, keepdims=True)
        _, Ka = self._point_jacobians(state, fa, m.point_a)
        var = m.sigma**2 + m.sigma_actuator**2 * np.sum(np.einsum("ni,nij->nj", nvec, Ka) ** 2, axis=1)
        if fb is not None:
            _, Kb = self._point_jacobians(state, fb, m.point_b[self._onb])
            nb = nvec[self._onb]
            gain = np.sum(np.einsum("ni,nij->nj", nb, Kb) ** 2, axis=1)
            var[self._onb] += m.sigma_actuator[self._onb] ** 2 * gain
        self._w = 1.0 / np.sqrt(var)

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (one per row) and their Jacobian."""
        if self._w is None:
            self.prepare(state)
        m = self.meas
        xa, xb, fa, fb = self._points(state.kinematics)
        d = np.linalg.norm(xa - xb, axis=1)
        r = m.distance - d
        rw = r * self._w
        if not jacobian:
            return Evaluation(r[:, None], rw, None)
        nvec = (xa - xb) / d[:, None]
        Ja, _ = self._point_jacobians(state, fa, m.point_a)
        dd = np.einsum("ni,nic->nc", nvec, Ja)
        if fb is not None:
            Jb, _ = self._point_jacobians(state, fb, m.point_b[self._onb])
            dd[self._onb] -= np.einsum("ni,nic->nc", nvec[self._onb], Jb)
        return Evaluation(r[:, None], rw, -dd * self._w[:, None])


Model = PoseModel | JointDisplacementModel | DistanceModel


def models_for(mset: MeasurementSet) -> list[Model]:
    """One model per non-empty block of ``mset``."""
    out: list[Model] = []
    for b in mset.blocks():
        if isinstance(b, PoseMeasurements):
            out.append(PoseModel(b))
        elif isinstance(b, JointDisplacementMeasurements):
            out.append(JointDisplacementModel(b))
        else:
            out.append(DistanceModel(b))
    return out
