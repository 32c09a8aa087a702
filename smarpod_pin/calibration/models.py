r"""Measurement models: predictions, whitened residuals and their Jacobians in the parameters.

Each model binds one block of measurements (:mod:`.measurements`) and evaluates, on the
robot at the current deviations (:class:`~.kinematics.Kinematics`: its Pinocchio model holds
them, written by :class:`~.kinematics.KinematicsEvaluator` without a rebuild), the residuals
*measured - predicted* and their Jacobians with respect to

- the full deviation vector :math:`\theta` (42,) (:mod:`.sensitivity`): ``jacobian``;
- the true actuated values :math:`q = f(q_r)` of each set of readings (``actuators``), from
  which :class:`~.identification.Problem` forms the columns of the sensor-model coefficients
  (:math:`\partial q/\partial c` is :meth:`SensorModel.basis <smarpod_pin.sensors.SensorModel.basis>`);
- the model's own measurement-model parameters (``nuisance``: corrections to the references
  of :class:`~.parameters.Nuisance`).

Readings enter through the robot's sensor model (:func:`forward`: :math:`q = f(q_r)`, then
the DGM). Residuals are whitened, :math:`\tilde r = L^{-1} r` with :math:`L L^\top = \Sigma`
the residual covariance, so the weighted least-squares cost is :math:`\tfrac12 |\tilde r|^2`.

(a) Poses at actuator readings (:class:`PoseModel`)
    Prediction by the package's DGM (:func:`forward`, vectorised), warm-started from
    the last solution (first: the passive values of the measured poses). With
    :math:`g(\xi, \theta) = q_a` the actuated rows of the IGM at the platform twist
    :math:`\xi = (\delta E, \delta\omega)`, the implicit function theorem gives
    :math:`\partial\xi/\partial\theta = -J^{-1}\, \partial g/\partial\theta` and
    :math:`\partial\xi/\partial q = J^{-1}` (:math:`J` the 6 x 6 inverse kinematic Jacobian).

    - ``frame="robot"``: residual (6,) :math:`E_m - E` [m] and :math:`\log(R_m R^\top)` [rad]
      in ``B``, whose derivative along :math:`R \to \exp(\delta\omega) R` is
      :math:`-J_{\log}(R_m R^\top)\, \delta\omega`.
    - ``frame="instrument"``: with :math:`X = {}^B M_I = (R_X, t_X)` and :math:`Y = {}^P M_T
      = (R_Y, t_Y)`, the prediction is :math:`{}^I M_T = X^{-1} B\, Y`: target origin
      :math:`p = R_X^\top (E + R\, t_Y - t_X)`, rotation :math:`R_X^\top R R_Y`, both in ``I``;
      residual :math:`p_m - p` [m], :math:`\log(R_m (R_X^\top R R_Y)^\top)` [rad]. A twist
      :math:`(\delta E, \delta\omega)` of ``P`` in ``B`` moves them by
      :math:`R_X^\top(\delta E - [R t_Y]_\times \delta\omega)` and
      :math:`R_X^\top \delta\omega`; the corrections (:class:`~.parameters.Placement`:
      :math:`t_X + \tau_X`, :math:`\exp([\phi_X]_\times) R_X`, likewise for :math:`Y`, the rotation
      derivatives through the left Jacobian :math:`J_l(\phi)` of :math:`SO(3)`) by
      :math:`-R_X^\top \tau_X`, :math:`(R_X^\top [E + R t_Y - t_X]_\times,\ -R_X^\top)\, J_l \delta\phi_X`,
      :math:`R_X^\top R\, \tau_Y`, :math:`(0,\ R_X^\top R)\, J_l \delta\phi_Y`.

    Covariance: :math:`\mathrm{diag}(\sigma_t^2 I, \sigma_R^2 I) + \sigma_a^2 K K^\top`,
    :math:`K = M J^{-1} \mathrm{diag}(f'(q_r))` with :math:`M` the twist-to-residual map above
    (``robot``: :math:`\mathrm{diag}(I, J_{\log})`): the sensor noise carried to the pose.
(b) Joint displacements between commanded poses (:class:`JointDisplacementModel`)
    The controller reaches the commanded poses; the stage moves by
    :math:`|a_{ik}|\,(q_{ik}(P_2) - q_{ik}(P_1))` along its axis (the IGM, closed form), and the
    interferometer reads :math:`(1 - \varepsilon)` times that, :math:`\varepsilon = 1 - \cos\alpha`
    the cosine error of its run's beam (estimated per run with ``estimate_cosine_error``; else 0).
    Zero offsets cancel in the difference, and actuator scales cancel in
    :math:`|a|\, q`: neither is observable this way; nor are the sensor models.
(c) Distances (:class:`DistanceModel`)
    Target :math:`x = E + R\, t` (:math:`t` in ``P``, with ``estimate_targets`` the labelled
    target's point plus its correction) at each actuator reading (DGM),
    :math:`d = |x_a - x_b|`, :math:`\partial d = n^\top (\delta x_a - \delta x_b)`,
    :math:`\delta x = \delta E + \delta\omega \times R t + R\,\delta t`; the sensor noise adds
    :math:`\sigma_a^2 |n^\top K_x \mathrm{diag}(f')|^2` per platform end.

The weights (covariances) are computed once, by :meth:`prepare` on the starting robot,
and then held fixed, so the cost is one fixed quadratic form of the residuals.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..dgm import TOL, solve
from ..exceptions import CalibrationError, SmarPodError
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions, rigid_motions
from ..robot import SmarPod
from ..rotations import hat, jlog3, log3, matrices
from .kinematics import Kinematics
from .measurements import (
    DistanceMeasurements,
    JointDisplacementMeasurements,
    MeasurementSet,
    PoseMeasurements,
)
from .parameters import PER_LEG, Nuisance, NuisanceItem, Placement
from .registration import hand_eye
from .sensitivity import GeometrySensitivity, LegSensitivity, joint_parameter_jacobian, joint_twist_jacobian

NP = 3 * PER_LEG

#: A robot the models predict with: a built :class:`~smarpod_pin.robot.SmarPod`, or the
#: :class:`~.kinematics.Kinematics` of one at some deviations.
RobotLike = SmarPod | Kinematics

Key = tuple[str, str]


def left_jacobian(phi: NDArray) -> NDArray:
    r"""Left Jacobian (3, 3) of :math:`SO(3)` at the rotation vector ``phi`` (3,) [rad]:
    :math:`\exp([\phi + \delta]_\times) = \exp([J_l \delta]_\times) \exp([\phi]_\times)` to first order,
    :math:`J_l = I + \frac{1 - \cos\theta}{\theta^2} K + \frac{\theta - \sin\theta}{\theta^3} K^2`
    (:math:`K = [\phi]_\times`, series below :math:`\theta = 10^{-4}`: truncation :math:`\theta^4/720`)."""
    th = float(np.linalg.norm(phi))
    K = hat(np.asarray(phi, dtype=float))
    if th < 1e-4:
        a, b = 0.5 - th**2 / 24.0, 1.0 / 6.0 - th**2 / 120.0
    else:
        a, b = (1.0 - np.cos(th)) / th**2, (th - np.sin(th)) / th**3
    return np.eye(3) + a * K + b * (K @ K)


@dataclass(frozen=True)
class ModelState:
    """A robot at some parameters, with the derivatives the models need (one evaluation's).

    Attributes:
        kinematics: The robot's kinematics (its Pinocchio model holds the deviations, its
            geometry the sensor model).
        sens: Axis derivatives at those deviations.
        nuisance: The measurement-model quantities' references (:class:`~.parameters.Nuisance`).
        corrections: Their corrections (nuisance.size,) (default zeros).
        sensor_columns: Whether the models return the actuator derivatives (sensor-model columns).
    """

    kinematics: Kinematics
    sens: LegSensitivity
    nuisance: Nuisance = field(default_factory=Nuisance)
    corrections: NDArray | None = None
    sensor_columns: bool = False

    def __post_init__(self) -> None:
        c = np.zeros(self.nuisance.size) if self.corrections is None else np.asarray(self.corrections, float)
        object.__setattr__(self, "corrections", c)
        object.__setattr__(self, "_slices", self.nuisance.slices())

    @classmethod
    def of(cls, robot: RobotLike, sensitivity: GeometrySensitivity, nuisance: Nuisance | None = None,
           corrections: NDArray | None = None, sensor_columns: bool = False) -> ModelState:
        """The state of a robot at its own deviations, with ``sensitivity``'s derivatives there."""
        kin = Kinematics.of(robot)
        return cls(kin, sensitivity.at(kin.geometry), Nuisance() if nuisance is None else nuisance,
                   corrections, sensor_columns)

    def item(self, kind: str, label: str = "") -> tuple[NuisanceItem, NDArray] | None:
        """The item ``(kind, label)`` at its current value, and its correction; ``None`` if absent."""
        it = self.nuisance.get(kind, label)
        if it is None:
            return None
        c = self.corrections[self._slices[it.key]]  # type: ignore[attr-defined, index]
        return it.corrected(c), c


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

    The readings go through the robot's sensor model first (:math:`q = f(q_r)`,
    :attr:`Geometry.sensors <smarpod_pin.geometry.Geometry.sensors>`; nothing for ideal sensors).
    Then the package's DGM (:mod:`smarpod_pin.dgm`, the solver behind :meth:`SmarPod.dgm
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
    sensors = kin.geometry.sensors
    if not sensors.is_identity:
        Qa = sensors.true(Qa)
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
                f"DGM failed at actuator reading {k} {np.asarray(q_active)[k].ravel().tolist()} m: {exc}"
            ) from exc
        S[k] = res.q[:, 2]
    res = solver.result_batch(Qa, S, it, DEFAULT_POSE_OPTIONS)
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


def _sensor_gain(kin: Kinematics, readings: NDArray) -> NDArray | None:
    """:math:`f'(q_r)` (N, 6) of the robot's sensor model, or ``None`` for ideal sensors."""
    sensors = kin.geometry.sensors
    return None if sensors.is_identity else sensors.derivative(readings).reshape(len(readings), 6)


@dataclass(frozen=True)
class Evaluation:
    """Residuals of one block.

    Attributes:
        residual: Measured minus predicted (N, m) in SI ([m] or [rad] per column).
        whitened: Whitened residuals (N * m,) [-].
        jacobian: ``d whitened / d theta`` (N * m, 42), or ``None`` if not asked.
        actuators: Per set of readings, ``(readings (N, 3, 2) [m], d whitened / d q (N * m, 6))``
            with ``q = f(readings)`` the true actuated values (leg-major); only when the state
            asks for sensor columns.
        nuisance: Per measurement-model item of the model, ``(key, d whitened / d corrections
            (N * m, size))``.
    """

    residual: NDArray
    whitened: NDArray
    jacobian: NDArray | None
    actuators: tuple[tuple[NDArray, NDArray], ...] = ()
    nuisance: tuple[tuple[Key, NDArray], ...] = ()


class PoseModel:
    """(a) Platform poses at actuator readings, in the robot's frame or an instrument's.

    Args:
        meas: The pose measurements.
    """

    kind = "poses"

    def __init__(self, meas: PoseMeasurements) -> None:
        self.meas = meas
        self._guess: NDArray | None = None
        self._W: NDArray | None = None
        self.instrument = meas.frame == "instrument"
        where = "I" if self.instrument else "B"
        self.columns: tuple[tuple[str, str], ...] = tuple(
            (f"{c} in {where}" if self.instrument else c, u)
            for c, u in (("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad")))

    def __len__(self) -> int:
        return len(self.meas)

    @property
    def residual_size(self) -> int:
        """Residuals per row."""
        return 6

    # -- what is measured ----------------------------------------------------------------
    def measured(self, robot: RobotLike) -> tuple[NDArray, NDArray]:
        """Measured rotations (N, 3, 3) and origins (N, 3) [m]: of ``P`` in ``B`` (``robot`` frame), or of
        ``T`` in ``I`` (``instrument`` frame)."""
        if self.instrument:
            return matrices(self.meas.poses[:, 3:], self.meas.convention), self.meas.poses[:, :3].copy()
        E0 = robot.home_position
        R, p = rigid_motions(self.meas.poses, E0, PoseOptions.make(self.meas.convention))
        return R, p + R @ E0

    def nuisance_items(self, robot: RobotLike) -> tuple[NuisanceItem, ...]:
        """The registrations ``instrument`` (``B <- I``) and ``target`` (``P <- T``) in the instrument frame,
        their references from the closed form on ``robot``'s predictions (:func:`.registration.hand_eye`)."""
        if not self.instrument:
            return ()
        RA, tA = self.measured(robot)
        f = forward(robot, self.meas.q_active)
        X, Y = hand_eye(RA, tA, f.R, f.E)
        return NuisanceItem("instrument", "", X), NuisanceItem("target", "", Y)

    def _registration(self, state: ModelState) -> tuple[Placement, NDArray, Placement, NDArray]:
        x, y = state.item("instrument"), state.item("target")
        if x is None or y is None:
            raise CalibrationError("instrument-frame poses need the instrument's registration (B <- I, "
                                   "P <- T): evaluate them through identify or Problem, which estimate it")
        return x[0].reference, x[1], y[0].reference, y[1]  # type: ignore[return-value]

    def _initial_guess(self, state: ModelState) -> NDArray | None:
        kin = state.kinematics
        Rm, tm = self.measured(kin)
        if self.instrument:
            X, _, Y, _ = self._registration(state)
            R = X.R @ Rm @ Y.R.T  # P in B: X A Y^-1
            E = (tm @ X.R.T + X.t) - np.einsum("nij,j->ni", R, Y.t)
        else:
            R, E = Rm, tm
        q = kin.maps.joints_batch(R, E - R @ kin.home_position)
        return q[:, :, 2]

    def predict(self, robot: RobotLike | ModelState) -> Forward:
        """Predicted placements of ``P`` in ``B`` at the actuator readings (DGM, warm-started from the last
        call, first from the passive values of the measured poses)."""
        state = robot if isinstance(robot, ModelState) else None
        kin = state.kinematics if state is not None else Kinematics.of(robot)  # type: ignore[arg-type]
        if self._guess is None and (state is not None or not self.instrument):
            self._guess = self._initial_guess(state if state is not None else
                                              ModelState(kin, None))  # type: ignore[arg-type]
        f = forward(kin, self.meas.q_active, self._guess)
        self._guess = f.passive
        return f

    # -- residuals ---------------------------------------------------------------------
    def _parts(self, state: ModelState) -> tuple[Forward, NDArray, NDArray, NDArray]:
        """Placements, residual (N, 6), J_log (N, 3, 3), twist-to-residual map M (N, 6, 6) (None: robot)."""
        f = self.predict(state)
        Rm, tm = self.measured(state.kinematics)
        if not self.instrument:
            A = Rm @ np.swapaxes(f.R, 1, 2)
            r = np.concatenate([tm - f.E, log3(A)], axis=1)  # (N, 6)
            return f, r, jlog3(A), None  # type: ignore[return-value]
        X, _, Y, _ = self._registration(state)
        RXt = X.R.T
        Rt = np.einsum("nij,j->ni", f.R, Y.t)  # R t_Y (N, 3)
        p = (f.E + Rt - X.t) @ RXt.T
        Rp = RXt @ f.R @ Y.R
        A = Rm @ np.swapaxes(Rp, 1, 2)
        r = np.concatenate([tm - p, log3(A)], axis=1)
        Jl = jlog3(A)
        n = len(f.R)
        M = np.zeros((n, 6, 6))
        M[:, :3, :3] = RXt
        M[:, :3, 3:] = -RXt @ hat(Rt)
        M[:, 3:, 3:] = Jl @ RXt
        return f, r, Jl, M

    def prepare(self, state: ModelState) -> None:
        """Fix the weights at ``state``: pose noise plus the actuator noise carried through the DGM."""
        f, _, Jl, M = self._parts(state)
        Jt, _ = _actuated_jacobians(state, f)
        K = np.linalg.inv(Jt)  # (N, 6, 6): twist per actuator
        if M is None:
            K[:, 3:, :] = Jl @ K[:, 3:, :]
        else:
            K = M @ K
        gain = _sensor_gain(state.kinematics, self.meas.q_active)
        if gain is not None:
            K = K * gain[:, None, :]
        cov = np.einsum("nij,nkj->nik", K, K) * (self.meas.sigma_actuator**2)[:, None, None]
        d = np.concatenate([np.repeat(self.meas.sigma_translation[:, None] ** 2, 3, 1),
                            np.repeat(self.meas.sigma_rotation[:, None] ** 2, 3, 1)], axis=1)
        cov[:, np.arange(6), np.arange(6)] += d
        self._W = _whitening(cov)

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (6 per row: position [m], rotation [rad]) and their Jacobians."""
        if self._W is None:
            self.prepare(state)
        f, r, Jl, M = self._parts(state)
        W = self._W
        rw = np.einsum("nij,nj->ni", W, r).ravel()
        if not jacobian:
            return Evaluation(r, rw, None)
        n = len(r)
        if M is None:
            dxi = twist_parameter_jacobian(state, f)  # (N, 6, 42): d twist / d theta
            dr = -dxi
            dr[:, 3:, :] = -Jl @ dxi[:, 3:, :]
            J = np.einsum("nij,njc->nic", W, dr).reshape(-1, NP)
            acts: tuple[tuple[NDArray, NDArray], ...] = ()
            if state.sensor_columns:
                Jt, _ = _actuated_jacobians(state, f)
                D = -np.linalg.inv(Jt)
                D[:, 3:, :] = Jl @ D[:, 3:, :]
                acts = ((self.meas.q_active, np.einsum("nij,njc->nic", W, D).reshape(-1, 6)),)
            return Evaluation(r, rw, J, acts)
        Jt, Jq = _actuated_jacobians(state, f)
        Jinv = np.linalg.inv(Jt)
        WM = W @ M
        J = -np.einsum("nij,njc->nic", WM, -Jinv @ Jq).reshape(-1, NP)
        acts = ((self.meas.q_active, (-WM @ Jinv).reshape(-1, 6)),) if state.sensor_columns else ()
        X, cx, Y, cy = self._registration(state)
        RXt = X.R.T
        d = (f.E + np.einsum("nij,j->ni", f.R, Y.t) - X.t)  # target origin - t_X, in B
        dX = np.zeros((n, 6, 6))
        dX[:, :3, :3] = RXt
        dX[:, :3, 3:] = -(RXt @ hat(d)) @ left_jacobian(cx[3:])
        dX[:, 3:, 3:] = (Jl @ RXt) @ left_jacobian(cx[3:])
        RXtR = RXt @ f.R  # (N, 3, 3)
        dY = np.zeros((n, 6, 6))
        dY[:, :3, :3] = -RXtR
        dY[:, 3:, 3:] = -(Jl @ RXtR) @ left_jacobian(cy[3:])
        nu = ((("instrument", ""), (W @ dX).reshape(-1, 6)), (("target", ""), (W @ dY).reshape(-1, 6)))
        return Evaluation(r, rw, J, acts, nu)


class JointDisplacementModel:
    """(b) Stage displacements along their axes between two commanded poses.

    Args:
        meas: The joint-displacement measurements.
    """

    kind = "joint_displacements"
    columns: tuple[tuple[str, str], ...] = (("displacement", "m"),)

    def __init__(self, meas: JointDisplacementMeasurements) -> None:
        self.meas = meas
        self.runs = tuple(dict.fromkeys(meas.run))  # type: ignore[arg-type]

    def __len__(self) -> int:
        return len(self.meas)

    @property
    def residual_size(self) -> int:
        """Residuals per row."""
        return 1

    def nuisance_items(self, robot: RobotLike) -> tuple[NuisanceItem, ...]:
        """One cosine error per run (reference 0) with ``estimate_cosine_error``."""
        if not self.meas.estimate_cosine_error:
            return ()
        return tuple(NuisanceItem("beam", r, (0.0,)) for r in self.runs)

    def prepare(self, state: ModelState) -> None:
        """Nothing to fix: the weights are the interferometer's sigmas."""

    def _motions(self, robot: RobotLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        m = self.meas
        E0 = robot.home_position
        R1, p1 = rigid_motions(m.pose_from, E0, PoseOptions.make(m.convention))
        R2, p2 = rigid_motions(m.pose_to, E0, PoseOptions.make(m.convention))
        return R1, p1, R2, p2

    def _cosine(self, state: ModelState | None) -> NDArray | None:
        """Each row's cosine error (N,), or ``None`` when none is estimated."""
        if not self.meas.estimate_cosine_error or state is None:
            return None
        eps = {}
        for r in self.runs:
            it = state.item("beam", r)
            eps[r] = 0.0 if it is None else float(it[0].reference[0])  # type: ignore[index]
        return np.array([eps[r] for r in self.meas.run])  # type: ignore[union-attr]

    def predict(self, robot: RobotLike | ModelState) -> NDArray:
        """Predicted interferometer readings (N,) [m] (cosine errors of a state's runs applied)."""
        state = robot if isinstance(robot, ModelState) else None
        kin = state.kinematics if state is not None else robot
        maps = kin.maps  # type: ignore[union-attr]
        R1, p1, R2, p2 = self._motions(kin)  # type: ignore[arg-type]
        n = np.arange(len(self))
        dq = (maps.joints_batch(R2, p2) - maps.joints_batch(R1, p1))[n, self.meas.leg, self.meas.joint]
        d = np.linalg.norm(maps.axes[self.meas.leg, :, self.meas.joint], axis=1) * dq
        eps = self._cosine(state)
        return d if eps is None else (1.0 - eps) * d

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (one per row) and their Jacobians."""
        m = self.meas
        maps = state.kinematics.maps
        R1, p1, R2, p2 = self._motions(state.kinematics)
        n = np.arange(len(self))
        q1, q2 = maps.joints_batch(R1, p1), maps.joints_batch(R2, p2)
        dq = (q2 - q1)[n, m.leg, m.joint]
        a = maps.axes[m.leg, :, m.joint]  # (N, 3)
        na = np.linalg.norm(a, axis=1)
        eps = self._cosine(state)
        r = m.displacement - na * dq if eps is None else m.displacement - (1.0 - eps) * (na * dq)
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
        if eps is None:
            return Evaluation(r[:, None], rw, -dpred / m.sigma[:, None])
        J = -(1.0 - eps)[:, None] * dpred / m.sigma[:, None]
        run = np.asarray(m.run, dtype=object)
        nu = tuple((("beam", lab), ((run == lab) * (na * dq) / m.sigma)[:, None]) for lab in self.runs)
        return Evaluation(r[:, None], rw, J, (), nu)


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
        self.labels = tuple(meas.targets())

    def __len__(self) -> int:
        return len(self.meas)

    @property
    def residual_size(self) -> int:
        """Residuals per row."""
        return 1

    def nuisance_items(self, robot: RobotLike) -> tuple[NuisanceItem, ...]:
        """One point per target label (reference: the given coordinates) with ``estimate_targets``."""
        if not self.meas.estimate_targets:
            return ()
        pts = self.meas.targets().items()
        return tuple(NuisanceItem("point", lab, tuple(pt.tolist())) for lab, pt in pts)

    def _targets(self, state: ModelState | None) -> tuple[NDArray, NDArray]:
        """Points ``a`` (N, 3) and ``b`` (N, 3) [m] with the state's target points where estimated."""
        m = self.meas
        if not m.estimate_targets or state is None:
            return m.point_a, m.point_b
        pts = {}
        for lab in self.labels:
            it = state.item("point", lab)
            if it is not None:
                pts[lab] = np.array(it[0].reference)
        ta = np.array([pts.get(lab, p) for lab, p in zip(m.target_a, m.point_a)])  # type: ignore[arg-type]
        tb = m.point_b.copy()
        for k in self._onb:
            tb[k] = pts.get(m.target_b[k], tb[k])  # type: ignore[index]
        return ta, tb

    def _forward(self, robot: RobotLike, key: str, qa: NDArray) -> Forward:
        f = forward(robot, qa, self._guess.get(key))
        self._guess[key] = f.passive
        return f

    def _points(self, robot: RobotLike | ModelState) -> tuple[NDArray, NDArray, Forward, Forward | None,
                                                             NDArray, NDArray]:
        state = robot if isinstance(robot, ModelState) else None
        kin = state.kinematics if state is not None else Kinematics.of(robot)  # one DGM solver for both ends
        m = self.meas
        ta, tb = self._targets(state)
        fa = self._forward(kin, "a", m.q_active_a)
        xa = fa.E + np.einsum("nij,nj->ni", fa.R, ta)
        xb = tb.copy()
        fb = None
        if self._onb.size:
            fb = self._forward(kin, "b", m.q_active_b[self._onb])
            xb[self._onb] = fb.E + np.einsum("nij,nj->ni", fb.R, tb[self._onb])
        return xa, xb, fa, fb, ta, tb

    def _point_jacobians(self, state: ModelState, f: Forward, t: NDArray) -> tuple[NDArray, NDArray]:
        """``dx/dtheta`` (N, 3, 42) and ``dx/dq_a`` (N, 3, 6) of targets ``t`` (N, 3) in ``P``."""
        Jt, Jq = _actuated_jacobians(state, f)
        Rt = np.einsum("nij,nj->ni", f.R, t)
        X = np.concatenate([np.broadcast_to(np.eye(3), (len(t), 3, 3)), -hat(Rt)], axis=2)  # dx/dxi
        Jinv = np.linalg.inv(Jt)
        return -X @ (Jinv @ Jq), X @ Jinv

    def predict(self, robot: RobotLike | ModelState) -> NDArray:
        """Predicted distances (N,) [m] (a state's target points where estimated)."""
        xa, xb, _, _, _, _ = self._points(robot)
        return np.linalg.norm(xa - xb, axis=1)

    def prepare(self, state: ModelState) -> None:
        """Fix the weights: the distance sigma plus the actuator noise of each platform end."""
        m = self.meas
        xa, xb, fa, fb, ta, tb = self._points(state)
        nvec = (xa - xb) / np.linalg.norm(xa - xb, axis=1, keepdims=True)
        _, Ka = self._point_jacobians(state, fa, ta)
        ga = _sensor_gain(state.kinematics, m.q_active_a)
        if ga is not None:
            Ka = Ka * ga[:, None, :]
        var = m.sigma**2 + m.sigma_actuator**2 * np.sum(np.einsum("ni,nij->nj", nvec, Ka) ** 2, axis=1)
        if fb is not None:
            _, Kb = self._point_jacobians(state, fb, tb[self._onb])
            gb = _sensor_gain(state.kinematics, m.q_active_b[self._onb])
            if gb is not None:
                Kb = Kb * gb[:, None, :]
            nb = nvec[self._onb]
            gain = np.sum(np.einsum("ni,nij->nj", nb, Kb) ** 2, axis=1)
            var[self._onb] += m.sigma_actuator[self._onb] ** 2 * gain
        self._w = 1.0 / np.sqrt(var)

    def evaluate(self, state: ModelState, jacobian: bool = True) -> Evaluation:
        """Whitened residuals (one per row) and their Jacobians."""
        if self._w is None:
            self.prepare(state)
        m = self.meas
        xa, xb, fa, fb, ta, tb = self._points(state)
        d = np.linalg.norm(xa - xb, axis=1)
        r = m.distance - d
        rw = r * self._w
        if not jacobian:
            return Evaluation(r[:, None], rw, None)
        nvec = (xa - xb) / d[:, None]
        w = self._w
        Ja, Ka = self._point_jacobians(state, fa, ta)
        dd = np.einsum("ni,nic->nc", nvec, Ja)
        acts = []
        if state.sensor_columns:
            acts.append((m.q_active_a, -np.einsum("ni,nij->nj", nvec, Ka) * w[:, None]))
        if fb is not None:
            Jb, Kb = self._point_jacobians(state, fb, tb[self._onb])
            dd[self._onb] -= np.einsum("ni,nic->nc", nvec[self._onb], Jb)
            if state.sensor_columns:
                Db = np.zeros((len(self), 6))
                Db[self._onb] = np.einsum("ni,nij->nj", nvec[self._onb], Kb) * w[self._onb, None]
                acts.append((m.q_active_b, Db))
        nu: list[tuple[Key, NDArray]] = []
        if m.estimate_targets:
            ga = np.einsum("ni,nij->nj", nvec, fa.R)  # d d / d t_a = n^T R_a (N, 3)
            gb = np.zeros((len(self), 3))
            if fb is not None:
                gb[self._onb] = -np.einsum("ni,nij->nj", nvec[self._onb], fb.R)
            for lab in self.labels:
                if state.item("point", lab) is None:
                    continue
                sa = np.array([t == lab for t in m.target_a])  # type: ignore[union-attr]
                sb = np.array([t == lab for t in m.target_b])  # type: ignore[union-attr]
                g = ga * sa[:, None] + gb * sb[:, None]
                nu.append((("point", lab), -g * w[:, None]))
        return Evaluation(r[:, None], rw, -dd * w[:, None], tuple(acts), tuple(nu))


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
