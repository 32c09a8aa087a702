r"""Experiment design: which poses to measure, and how many, for a wanted precision.

Candidates are poses inside the workspace (every joint travel and the rotule tilt:
:func:`~.synthetic.random_poses`, i.e. :meth:`Limits.within` on
:meth:`SmarPod.igm_batch`). A candidate :math:`k` contributes the rows
:math:`B_k` (m, r) of the whitened, scaled identification Jacobian (the identifiable
columns only), evaluated on the current model with exact simulated data, so its Fisher
information is :math:`B_k^\top B_k`.

D-optimal greedy selection: from :math:`F_0 = \varepsilon I` (a vanishing ridge,
:math:`\varepsilon = 10^{-9}` times the mean diagonal information of one candidate),
pick at each step the candidate maximising

.. math:: \log\det(F + B_k^\top B_k) - \log\det F = \log\det(I_m + B_k F^{-1} B_k^\top)

(the matrix determinant lemma, all candidates at once), then update :math:`F^{-1}` by
the Woodbury identity. Candidates are taken at most once (``distinct``).

Precision: after :math:`n` picks the covariance of the estimated parameters is
:math:`C_n = S F_n^{-1} S` (:math:`S` the typical magnitudes), and a pose predicted by
the calibrated model has the covariance :math:`G C_n G^\top`
(:math:`G = \partial\xi/\partial\theta`, :func:`~.models.twist_parameter_jacobian`).
:func:`measurements_needed` returns the smallest :math:`n` whose metric meets a target;
beyond the candidates it repeats the design, whose covariance falls as :math:`1/k`
for :math:`k` repetitions, so :math:`n \approx n_{max}\, (m(n_{max})/\text{target})^2`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, flag, integer, length_array, positive
from ..exceptions import ArgumentTypeError, CalibrationError, OutOfRangeError, ShapeError
from ..pose import poses_in_range, rigid_motions
from ..progress import tqdm
from ..robot import SmarPod
from ._checks import fraction, function, instance, strings
from .identifiability import RANK_RTOL, Identifiability, analyse
from .identification import nominal_sensitivity
from .measurements import MeasurementSet
from .models import Forward, ModelState, models_for, twist_parameter_jacobian
from .parameters import ParameterSet
from .synthetic import (
    THESIS_JOINTS,
    interferometer_rows,
    simulate_distances,
    simulate_joint_displacements,
    simulate_poses,
)


@dataclass(frozen=True)
class CandidateSet:
    """Candidate measurements, one block of Jacobian rows per candidate pose.

    Attributes:
        kind: Measurement kind (``"poses"``, ``"joint_displacements"``, ``"distances"``).
        poses: Candidate poses (K, 6) [m, rad].
        blocks: Whitened Jacobian rows (K, m, n) in the columns of ``parameters``, scaled by
            their typical magnitudes (dimensionless).
        parameters: The candidate parameters.
        robot: The model they were evaluated on.
    """

    kind: str
    poses: NDArray
    blocks: NDArray
    parameters: ParameterSet
    robot: SmarPod

    def __len__(self) -> int:
        return int(self.poses.shape[0])


def _blocks(robot: SmarPod, params: ParameterSet, mset: MeasurementSet, k: int) -> NDArray:
    state = ModelState.of(robot, nominal_sensitivity(params.base, robot.urdf_path))
    (model,) = models_for(mset)
    model.prepare(state)
    J = model.evaluate(state).jacobian[:, params.index] * params.typical  # type: ignore[index]
    return J.reshape(k, -1, len(params))


def _current(params: ParameterSet, robot: SmarPod | None) -> SmarPod:
    instance("params", params, ParameterSet, "a ParameterSet")
    instance("robot", robot, SmarPod, "a SmarPod", optional=True)
    return SmarPod(params.base) if robot is None else robot


def _poses(poses: ArrayLike) -> NDArray:
    """Candidate poses (K, 6) [m, rad], K >= 1."""
    P = poses_in_range(poses, "poses")
    if not len(P):
        raise ShapeError("poses", "(K, 6) [m, rad], K >= 1", P.shape)
    return P


def _picks(design: Design, n: int | None) -> int:
    """``n`` (default every pick) checked against the design's picks."""
    return len(design.order) if n is None else integer("n", n, lo=1, hi=len(design.order))


def pose_candidates(
    params: ParameterSet,
    poses: ArrayLike,
    sigma_translation: float = 1e-6,
    sigma_rotation: float = 20e-6,
    sigma_actuator: float = 1e-9,
    robot: SmarPod | None = None,
) -> CandidateSet:
    """(a) Pose measurements at ``poses`` (K, 6) [m, rad]: 6 rows each.

    The model is ``robot`` (default: the base geometry's).

    Raises:
        ArgumentTypeError, ShapeError, NonFiniteInputError, OutOfRangeError: a bad argument.
    """
    rob = _current(params, robot)
    P = _poses(poses)
    sigma_translation = positive("sigma_translation", sigma_translation, "m")
    sigma_rotation = positive("sigma_rotation", sigma_rotation, "rad")
    sigma_actuator = positive("sigma_actuator", sigma_actuator, "m")
    m = simulate_poses(rob, P, sigma_translation, sigma_rotation, sigma_actuator, noise=False)
    return CandidateSet("poses", P, _blocks(rob, params, MeasurementSet(poses=m), len(P)), params, rob)


def interferometer_candidates(
    params: ParameterSet,
    poses: ArrayLike,
    sigma: float = 0.1e-6,
    joints: Sequence[tuple[int, int]] = THESIS_JOINTS,
    reference: ArrayLike | None = None,
    robot: SmarPod | None = None,
) -> CandidateSet:
    """(b) Stage displacements of ``joints`` from ``reference`` (default home) to each pose.

    ``len(joints)`` rows per pose (default the thesis' q1, q2, q4, q5, q7).

    Raises:
        ArgumentTypeError, ShapeError, NonFiniteInputError, OutOfRangeError: a bad argument.
    """
    rob = _current(params, robot)
    P = _poses(poses)
    sigma = positive("sigma", sigma, "m")
    rows = interferometer_rows(P, joints, reference)
    m = simulate_joint_displacements(rob, *rows, sigma=sigma, noise=False)
    return CandidateSet("joint_displacements", P, _blocks(rob, params, MeasurementSet(joint_displacements=m),
                                                          len(P)), params, rob)


def distance_candidates(
    params: ParameterSet,
    poses: ArrayLike,
    target: ArrayLike,
    base_point: ArrayLike,
    sigma: float = 1e-6,
    sigma_actuator: float = 1e-9,
    robot: SmarPod | None = None,
) -> CandidateSet:
    """(c) Distances from a platform ``target`` (3,) in ``P`` [m] to a ``base_point`` (3,) in ``B`` [m].

    One row per pose (a ball bar).

    Raises:
        ArgumentTypeError, ShapeError, NonFiniteInputError, OutOfRangeError: a bad argument.
    """
    rob = _current(params, robot)
    P = _poses(poses)
    sigma = positive("sigma", sigma, "m")
    sigma_actuator = positive("sigma_actuator", sigma_actuator, "m")
    t = np.tile(length_array("target", target, (3,), "(3,) [m]"), (len(P), 1))
    b = np.tile(length_array("base_point", base_point, (3,), "(3,) [m]"), (len(P), 1))
    m = simulate_distances(rob, P, t, b, sigma=sigma, sigma_actuator=sigma_actuator, noise=False)
    blocks = _blocks(rob, params, MeasurementSet(distances=m), len(P))
    return CandidateSet("distances", P, blocks, params, rob)


@dataclass(frozen=True)
class Design:
    """A greedy D-optimal selection.

    Attributes:
        candidates: The candidates.
        identifiability: Identifiability from all candidates together.
        columns: Indices (in ``candidates.parameters``) of the parameters designed for
            (by default the identifiable ones).
        order: Chosen candidates, in the order picked (n,).
        logdet: :math:`\\log\\det(F_k + \\varepsilon I)` after each pick (n,) [-], scaled units.
    """

    candidates: CandidateSet
    identifiability: Identifiability
    columns: NDArray
    order: NDArray
    logdet: NDArray

    @property
    def estimated(self) -> ParameterSet:
        """The parameters the design is for (its ``columns``)."""
        ps = self.candidates.parameters
        return ps.subset([ps.names[c] for c in self.columns])

    def poses(self, n: int | None = None) -> NDArray:
        """Poses (n, 6) [m, rad] of the first ``n`` picks (default all)."""
        return self.candidates.poses[self.order[: _picks(self, n)]]

    def information(self, n: int | None = None) -> NDArray:
        """Fisher information (r, r) of the first ``n`` picks, scaled units."""
        B = self.candidates.blocks[self.order[: _picks(self, n)]][:, :, self.columns]
        return np.einsum("kmi,kmj->ij", B, B)

    def covariance(self, n: int | None = None) -> NDArray:
        """Covariance (r, r) [SI^2] of the identifiable parameters after the first ``n`` picks.

        Raises:
            CalibrationError: ``n`` picks do not determine every identifiable parameter.
        """
        F = self.information(n)
        s = self.candidates.parameters.typical[self.columns]
        w, _ = np.linalg.eigh(F)
        if w[0] <= 1e-12 * w[-1]:
            raise CalibrationError(f"{n} measurements do not determine the {len(s)} identifiable parameters")
        return np.linalg.inv(F) * np.outer(s, s)


def d_optimal(
    candidates: CandidateSet,
    n: int,
    rtol: float = RANK_RTOL,
    distinct: bool = True,
    progress: bool = True,
    identifiable: Sequence[str] | None = None,
) -> Design:
    """Pick ``n`` candidates greedily for the largest log-determinant of the information.

    Args:
        candidates: The candidates.
        n: Number of picks.
        rtol: Rank threshold of the identifiability analysis of all candidates together.
        distinct: Take each candidate at most once.
        progress: Show a tqdm progress bar.
        identifiable: The parameters to design for (default: the analysis' identifiable
            subset). On a deviated model pass the nominal subset (e.g. a previous
            :attr:`CalibrationResult.estimated.names <.identification.CalibrationResult>`):
            there, invariances of the nominal assembly are weakly visible to second order,
            and a log-determinant would chase them.

    Raises:
        ArgumentTypeError: an argument of the wrong type. OutOfRangeError: ``n`` not positive, or
            more than the candidates with ``distinct``; ``rtol`` not in (0, 1).
        CalibrationError: an ``identifiable`` name that is not a candidate parameter.
    """
    instance("candidates", candidates, CandidateSet, "a CandidateSet")
    K = len(candidates)
    distinct = flag("distinct", distinct)
    progress = flag("progress", progress)
    n = integer("n", n, lo=1, hi=K if distinct else None)
    rtol = fraction("rtol", rtol)
    if identifiable is not None:
        identifiable = strings("identifiable", identifiable, "parameter names")
        if not identifiable:
            raise ArgumentTypeError("identifiable", identifiable, "at least one parameter name, or None")
    names = candidates.parameters.names
    flat = candidates.blocks.reshape(-1, candidates.blocks.shape[2])
    ident = analyse(flat / candidates.parameters.typical, candidates.parameters, rtol)
    chosen = ident.identifiable if identifiable is None else tuple(identifiable)
    bad = [p for p in chosen if p not in names]
    if bad:
        raise CalibrationError(f"{bad} are not candidate parameters; names are {', '.join(names)}")
    cols = np.array(sorted(names.index(p) for p in chosen))
    B = candidates.blocks[:, :, cols]  # (K, m, r)
    r = B.shape[2]
    eps = 1e-9 * float(np.mean(np.einsum("kmi,kmi->i", B, B))) / K
    Finv = np.eye(r) / eps
    logdet = r * math.log(eps)
    taken = np.zeros(K, dtype=bool)
    order, history = [], []
    eye_m = np.eye(B.shape[1])
    for _ in tqdm(range(n), desc=f"D-optimal ({candidates.kind})", disable=not progress, leave=False):
        BF = B @ Finv  # (K, m, r)
        M = eye_m + BF @ np.swapaxes(B, 1, 2)  # (K, m, m)
        gain = np.linalg.slogdet(M)[1]
        if distinct:
            gain[taken] = -np.inf
        k = int(np.argmax(gain))
        taken[k] = True
        order.append(k)
        logdet += float(gain[k])
        history.append(logdet)
        Bk = B[k]
        S = eye_m + Bk @ Finv @ Bk.T
        Finv -= (Finv @ Bk.T) @ np.linalg.solve(S, Bk @ Finv)
    return Design(candidates, ident, cols, np.array(order), np.array(history))


def logdet_information(candidates: CandidateSet, indices: ArrayLike, columns: ArrayLike) -> float:
    """:math:`\\log\\det` of the information (scaled units) of the candidates ``indices`` in ``columns``."""
    B = candidates.blocks[np.asarray(indices)][:, :, np.asarray(columns)]
    sign, ld = np.linalg.slogdet(np.einsum("kmi,kmj->ij", B, B))
    return float(ld) if sign > 0 else -np.inf


class PositionStd:
    """Metric: RMS over validation poses of the 3-D standard deviation of the predicted ``E`` [m].

    Args:
        design: The design (its model and identifiable columns).
        poses: Validation poses (V, 6) [m, rad].

    Attributes:
        G: Twist sensitivities (V, 6, r) at the validation poses.
    """

    def __init__(self, design: Design, poses: ArrayLike) -> None:
        instance("design", design, Design, "a Design")
        rob = design.candidates.robot
        params = design.candidates.parameters
        P = poses_in_range(poses, "poses")
        R, p = rigid_motions(P, rob.home_position)
        f = Forward(R=R, E=p + R @ rob.home_position, p=p, passive=np.zeros((len(P), 3)))
        G = twist_parameter_jacobian(ModelState.of(rob, nominal_sensitivity(params.base, rob.urdf_path)), f)
        self.G = G[:, :, params.index[design.columns]]

    def covariances(self, cov: NDArray) -> NDArray:
        """Predicted twist covariances (V, 6, 6) for a parameter covariance (r, r)."""
        r = self.G.shape[2]
        cov = finite_array("cov", cov, (r, r), f"({r}, {r}) [SI^2] (the design's parameters)")
        return self.G @ cov @ np.swapaxes(self.G, 1, 2)

    def __call__(self, cov: NDArray) -> float:
        P = self.covariances(cov)
        return float(np.sqrt(np.mean(np.trace(P[:, :3, :3], axis1=1, axis2=2))))

    def rotation(self, cov: NDArray) -> float:
        """RMS 3-D standard deviation of the predicted rotation [rad]."""
        P = self.covariances(cov)
        return float(np.sqrt(np.mean(np.trace(P[:, 3:, 3:], axis1=1, axis2=2))))


def parameter_std(design: Design) -> Callable[[NDArray], float]:
    """Metric: the largest standard deviation in typical units, :math:`\\max_k \\sigma_k / s_k` [-]."""
    instance("design", design, Design, "a Design")
    s = design.candidates.parameters.typical[design.columns]
    r = len(s)

    def metric(cov: NDArray) -> float:
        c = finite_array("cov", cov, (r, r), f"({r}, {r}) [SI^2] (the design's parameters)")
        return float(np.max(np.sqrt(np.diag(c)) / s))

    return metric


@dataclass(frozen=True)
class MeasurementCount:
    """How many measurements a precision needs.

    Attributes:
        n: Number of candidate measurements (each ``m`` rows) to take.
        extrapolated: ``True`` when ``n`` exceeds the designed picks (the design repeated).
        curve: The metric after each pick (n_max,) (``inf`` while not every parameter is determined).
        target: The target value of the metric.
    """

    n: int
    extrapolated: bool
    curve: NDArray
    target: float


def precision_curve(design: Design, metric: Callable[[NDArray], float]) -> NDArray:
    """``metric(covariance(k))`` for k = 1..n_max (``inf`` where undetermined)."""
    out = np.full(len(design.order), np.inf)
    for k in range(1, len(design.order) + 1):
        try:
            out[k - 1] = metric(design.covariance(k))
        except CalibrationError:
            continue
    return out


def measurements_needed(
    design: Design, target: float, metric: Callable[[NDArray], float]
) -> MeasurementCount:
    """Smallest number of measurements whose ``metric`` is at most ``target``.

    Raises:
        ArgumentTypeError: ``design`` not a :class:`Design`, ``metric`` not callable, ``target`` not
            a number. OutOfRangeError: ``target`` not positive, or so small that the repeats it needs
            overflow a float. CalibrationError: the design never determines every parameter.
    """
    instance("design", design, Design, "a Design")
    target = positive("target", target, "(the metric's unit)")
    function("metric", metric, "a function of a covariance matrix, e.g. PositionStd(design, poses)")
    curve = precision_curve(design, metric)
    ok = np.flatnonzero(curve <= target)
    if ok.size:
        return MeasurementCount(int(ok[0]) + 1, False, curve, float(target))
    n_max = len(curve)
    if not math.isfinite(curve[-1]):
        raise CalibrationError(
            f"the metric is still {curve[-1]} after all the design's {n_max} picks (parameters left "
            "undetermined): no number of repeats reaches a target"
        )
    # n = n_max (c / target)^2 (the standard deviation falls as 1/sqrt(repeats)); it stays a finite
    # float only for target >= c sqrt(n_max / float max)
    smallest = float(curve[-1]) * math.sqrt(n_max / sys.float_info.max)
    if target < smallest:
        raise OutOfRangeError(
            "target", float(target),
            f"[{smallest:.6g}, inf) (the metric's unit; a smaller target needs more repeats of the "
            "design than a float counts)",
        )
    n = math.ceil(n_max * (curve[-1] / target) ** 2)
    return MeasurementCount(max(n, n_max + 1), True, curve, float(target))
