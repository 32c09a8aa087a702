r"""Identification: weighted nonlinear least squares of the deviations, covariance, report.

Given measurements (:mod:`.measurements`) and candidate parameters
(:class:`~.parameters.ParameterSet`), :func:`identify`

1. builds the measurement models (:mod:`.models`) and fixes their weights on the base robot;
2. takes the whitened Jacobian on the nominal assembly (every deviation removed, where the
   error model's invariances are exact) and keeps the identifiable subset
   (:func:`~.identifiability.analyse`), holding the others at their base values;
3. solves :math:`\min_\theta \tfrac12 \sum |L^{-1}(y - h(\theta))|^2` by
   Levenberg-Marquardt (:mod:`.solver`) in the scaled variables
   :math:`z = (\theta - \theta_0)/s`, each evaluation on the Pinocchio model at
   :math:`\theta` (a copy of one assembly's model with the deviations written in,
   :class:`~.kinematics.KinematicsEvaluator`: the prediction is the Pinocchio model's,
   and no robot is rebuilt);
4. returns the calibrated geometry, the covariance
   :math:`C = (\tilde J^\top \tilde J)^{-1}` of the estimated parameters (a priori:
   the stated sigmas; :attr:`CalibrationResult.variance_factor` =
   :math:`\chi^2/(m - r)` tells whether they were right) and the residuals before
   and after.

What it refuses
---------------
- Fewer residuals than estimated parameters plus one (:math:`m - r < 1`, no redundancy: the
  fit would reproduce every measurement exactly whatever the noise, and its covariance
  would mean nothing): :class:`~smarpod_pin.exceptions.CalibrationError` naming the
  shortfall; nothing is estimated.
- With ``auto_fix=False``, candidates the data cannot identify (rank below the number of
  candidates): :class:`~smarpod_pin.exceptions.CalibrationError` naming them, instead of
  holding them at their base values.

A variance factor :math:`\hat\sigma^2 = \chi^2/(m - r)` outside the two-sided 99 % range of
:math:`\chi^2_{m-r}/(m - r)` is reported as a
:class:`~smarpod_pin.exceptions.CalibrationWarning`: above it, the model does not explain the
data to the stated sigmas (geometry the error model cannot absorb, sensor non-linearity,
outliers) or the sigmas are too small; below it, the sigmas are too large. Fewer than two
residuals per estimated parameter is also a warning (weak redundancy).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.special import gammaincinv

from .._validate import option
from ..atomic import write_text
from ..blas import blas_threads as _blas_threads
from ..exceptions import CalibrationError, CalibrationWarning
from ..geometry import Geometry
from ..robot import SmarPod
from .identifiability import RANK_RTOL, Identifiability, analyse
from .kinematics import KinematicsEvaluator
from .measurements import MeasurementSet
from .models import Model, ModelState, models_for
from .parameters import PER_LEG, ParameterSet, with_deviation_vector
from .sensitivity import GeometrySensitivity
from .solver import TOL, LMResult, levenberg_marquardt

#: Display units of each kind of parameter: (unit, factor from SI).
DISPLAY: dict[str, tuple[str, float]] = {"m": ("um", 1e6), "rad": ("urad", 1e6), "-": ("ppm", 1e6)}


@dataclass(frozen=True)
class BlockResiduals:
    """Residual statistics of one kind of measurement.

    Attributes:
        kind: ``"poses"``, ``"joint_displacements"`` or ``"distances"``.
        rows: Number of measurements.
        columns: Residual components and their SI units, e.g. ``(("x", "m"), ...)``.
        rms: Root mean square per component (len(columns),) [SI].
        max_abs: Largest magnitude per component [SI].
        chi2: Sum of the squared whitened residuals [-].
        size: Number of residuals.
        values: The residuals, measured minus predicted (rows, len(columns)) [SI].
        whitened: The whitened residuals (size,) [-].
    """

    kind: str
    rows: int
    columns: tuple[tuple[str, str], ...]
    rms: NDArray
    max_abs: NDArray
    chi2: float
    size: int
    values: NDArray = field(repr=False)
    whitened: NDArray = field(repr=False)


@dataclass(frozen=True)
class ResidualReport:
    """Residuals of every block at one parameter value."""

    blocks: tuple[BlockResiduals, ...]

    @property
    def chi2(self) -> float:
        """Total sum of squared whitened residuals [-]."""
        return float(sum(b.chi2 for b in self.blocks))

    @property
    def size(self) -> int:
        """Total number of residuals."""
        return int(sum(b.size for b in self.blocks))

    def lines(self) -> list[str]:
        """One line per block: RMS and max per component in um / urad."""
        out = []
        for b in self.blocks:
            parts = []
            for (name, unit), rms, mx in zip(b.columns, b.rms, b.max_abs):
                _du, f = DISPLAY[unit]
                parts.append(f"{name} {rms * f:.4g}/{mx * f:.4g}")
            unit = "um, urad" if any(u == "rad" for _, u in b.columns) else "um"
            out.append(f"  {b.kind:<20} {b.rows:>5} rows  rms/max [{unit}]: " + ", ".join(parts)
                       + f"  chi2/n {b.chi2 / b.size:.4g}")
        return out


def _stack(
    models: list[Model], state: ModelState, jacobian: bool = True
) -> tuple[NDArray, NDArray | None, list]:
    evs = [m.evaluate(state, jacobian) for m in models]
    r = np.concatenate([e.whitened for e in evs])
    J = np.concatenate([e.jacobian for e in evs]) if jacobian else None  # type: ignore[misc]
    return r, J, evs


def _report(models: list[Model], evs: list) -> ResidualReport:
    blocks = []
    for m, e in zip(models, evs):
        res = e.residual
        blocks.append(BlockResiduals(
            kind=m.kind, rows=len(m), columns=m.columns,
            rms=np.sqrt(np.mean(res**2, axis=0)), max_abs=np.abs(res).max(axis=0),
            chi2=float(e.whitened @ e.whitened), size=int(e.whitened.size),
            values=res, whitened=e.whitened,
        ))
    return ResidualReport(tuple(blocks))


def nominal_sensitivity(base: Geometry, urdf: object = None) -> GeometrySensitivity:
    """Axis derivatives for ``base``'s assembly (its kinematics with every deviation removed)."""
    return KinematicsEvaluator(base, urdf).nominal_sensitivity  # type: ignore[arg-type]


class Problem:
    """Measurements bound to candidate parameters: residuals and Jacobians at any deviations.

    The URDF is parsed and the assembly built once (:attr:`kinematics`); each evaluation
    writes its deviations into a copy of that Pinocchio model
    (:meth:`~.kinematics.KinematicsEvaluator.at`): no robot is rebuilt.

    Args:
        measurements: The measurements.
        parameters: Candidate parameters (base geometry and names).
        urdf: One-leg URDF (default: the packaged one).

    Attributes:
        kinematics: The evaluator of the base geometry's assembly at any deviations.
        sensitivity: Axis derivatives of that assembly.
    """

    def __init__(self, measurements: MeasurementSet, parameters: ParameterSet, urdf: object = None) -> None:
        if not len(measurements):
            raise CalibrationError("no measurements")
        self.measurements = measurements
        self.parameters = parameters
        self.urdf = urdf
        self.kinematics = KinematicsEvaluator(parameters.base, urdf)  # type: ignore[arg-type]
        self.sensitivity = self.kinematics.nominal_sensitivity
        self.models = models_for(measurements)
        self._prepared = False

    def state(self, theta: NDArray, params: ParameterSet | None = None) -> ModelState:
        """The robot at estimated values ``theta`` of ``params`` (default: the candidates).

        Raises:
            CalibrationError: ``params`` on another assembly than the candidates' (a base
                geometry differing in more than its deviations).
        """
        ps = self.parameters if params is None else params
        if not self.kinematics.compatible(ps.base):
            raise CalibrationError(
                f"parameters on geometry {ps.base.name!r}, not the problem's assembly "
                f"{self.parameters.base.name!r} with other deviations")
        full = ps.full_vector(theta)
        return ModelState(self.kinematics.at(full), self.sensitivity.at_vector(full))

    def prepare(self) -> None:
        """Fix every model's weights on the base robot."""
        if not self._prepared:
            st = self.state(self.parameters.values())
            for m in self.models:
                m.prepare(st)
            self._prepared = True

    def evaluate(
        self, theta: NDArray, params: ParameterSet | None = None, jacobian: bool = True
    ) -> tuple[NDArray, NDArray | None, ResidualReport]:
        """Whitened residuals (m,), Jacobian (m, len(params)) [1/unit] and the residual report."""
        self.prepare()
        ps = self.parameters if params is None else params
        r, J, evs = _stack(self.models, self.state(theta, ps), jacobian)
        return r, None if J is None else J[:, ps.index], _report(self.models, evs)

    def nominal_parameters(self) -> ParameterSet:
        """The candidates on the base geometry with every deviation removed (the nominal assembly)."""
        bare = with_deviation_vector(self.parameters.base, np.zeros(3 * PER_LEG))
        typical = dict(zip(self.parameters.units, self.parameters.typical.tolist()))
        return ParameterSet.from_names(bare, self.parameters.names, typical)

    def identifiability(self, rtol: float = RANK_RTOL, at: str = "nominal") -> Identifiability:
        r""":func:`~.identifiability.analyse` of the candidates.

        Args:
            rtol: Rank threshold.
            at: ``"nominal"`` (default): on the assembly with every deviation removed, where
                the error model's invariances are exact; ``"base"``: at the base values.
                At deviated geometries some invariances turn visible to second order only
                (singular values about :math:`|\theta|\, s_1`), as weak as they are misleading.
        """
        option("at", at, ("nominal", "base"))
        ps = self.nominal_parameters() if at == "nominal" else self.parameters
        _, J, _ = self.evaluate(ps.values(), ps)
        return analyse(J, self.parameters, rtol)  # type: ignore[arg-type]


@dataclass(frozen=True)
class CalibrationResult:
    """Result of :func:`identify`.

    Attributes:
        geometry: The calibrated geometry (write it with :meth:`save`).
        parameters: The candidate parameters.
        estimated: The estimated (identifiable) subset.
        theta: Estimated values (len(estimated),) [m, rad, -].
        start: Their starting (base) values.
        covariance: Covariance of ``theta`` (r, r) [SI^2], from the stated sigmas.
        identifiability: Identifiability of the candidates (decided on the nominal assembly by default).
        rank_at_solution: Rank of the candidates' Jacobian at the solution (same ``rtol``).
        before: Residuals on the base geometry.
        after: Residuals on the calibrated geometry.
        solver: The Levenberg-Marquardt result (scaled variables).
    """

    geometry: Geometry
    parameters: ParameterSet
    estimated: ParameterSet
    theta: NDArray
    start: NDArray
    covariance: NDArray
    identifiability: Identifiability
    rank_at_solution: int
    before: ResidualReport
    after: ResidualReport
    solver: LMResult

    @property
    def std(self) -> NDArray:
        """Standard deviations of ``theta`` [m, rad, -]."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def dof(self) -> int:
        """Residuals minus estimated parameters."""
        return self.after.size - len(self.estimated)

    @property
    def variance_factor(self) -> float:
        """A-posteriori variance factor :math:`\\chi^2 / (m - r)` (about 1 when the sigmas are right)."""
        return self.after.chi2 / max(1, self.dof)

    @property
    def variance_factor_range(self) -> tuple[float, float]:
        """Two-sided 99 % range of the variance factor when model and sigmas are right [-].

        :math:`[\\chi^2_{\\nu}(0.005), \\chi^2_{\\nu}(0.995)] / \\nu` with :math:`\\nu` = :attr:`dof`.
        """
        nu = max(1, self.dof)
        # chi2 quantile: F^-1(p; nu) = 2 P^-1(nu / 2, p), P the regularised lower incomplete gamma.
        return float(2.0 * gammaincinv(nu / 2, 0.005) / nu), float(2.0 * gammaincinv(nu / 2, 0.995) / nu)

    def variance_factor_note(self) -> str | None:
        """What a variance factor outside :attr:`variance_factor_range` means, or ``None`` inside it."""
        lo, hi = self.variance_factor_range
        v = self.variance_factor
        where = f"its 99 % range [{lo:.3g}, {hi:.3g}] for {self.dof} degrees of freedom"
        if v > hi:
            return (f"variance factor {v:.3g} above {where}: the model does not explain the data to the "
                    "stated sigmas (model mismatch: geometry the error model cannot absorb, sensor "
                    "non-linearity, outliers) or the sigmas are too small")
        if v < lo:
            return (f"variance factor {v:.3g} below {where}: the stated sigmas are too large "
                    "(the covariance is pessimistic)")
        return None

    def value(self, name: str) -> tuple[float, float]:
        """``(estimate, std)`` of one estimated parameter [SI]."""
        if name not in self.estimated.names:
            raise CalibrationError(
                f"{name!r} was not estimated; estimated: {', '.join(self.estimated.names)}")
        k = self.estimated.names.index(name)
        return float(self.theta[k]), float(self.std[k])

    def robot(self) -> SmarPod:
        """The calibrated SmarPod."""
        return SmarPod(self.geometry)

    def save(self, path: str | Path) -> Path:
        """Write the calibrated geometry (TOML, SI, exact round trip); returns the path.

        Written atomically (:func:`smarpod_pin.atomic.write_text`): the file holds either its
        old content or the whole new one, and an existing file keeps its permissions.

        Raises:
            OutputFileError: ``path`` is a folder, its folder does not exist, or the write failed.
        """
        return write_text(path, self.geometry.to_toml())

    def parameter_lines(self) -> list[str]:
        """One line per estimated parameter: value and std in um / urad / ppm."""
        out = [f"  {'parameter':<28}{'estimate':>14}{'std':>12}  unit"]
        for n, u, v, s in zip(self.estimated.names, self.estimated.units, self.theta, self.std):
            du, f = DISPLAY[u]
            out.append(f"  {n:<28}{v * f:>14.4f}{s * f:>12.4f}  {du}")
        return out

    def _rank_note(self) -> str:
        r0, r1 = self.identifiability.rank, self.rank_at_solution
        if r1 == r0:
            return f"rank at the solution: {r1} (unchanged)"
        return (f"rank at the solution: {r1}: {r1 - r0} direction(s) invisible to first order on the "
                "nominal assembly are "
                f"weakly visible through second-order effects of the deviations; they stay held")

    def report(self) -> str:
        """The calibration report: data, identifiability, estimates, residuals."""
        sol = self.solver
        lines = [
            f"calibration of {self.parameters.base.name!r}: {len(self.parameters)} candidate parameters, "
            f"{self.after.size} residuals",
            self.identifiability.summary(),
            self._rank_note(),
            f"Levenberg-Marquardt: {sol.iterations} iterations, last Gauss-Newton step "
            f"{sol.step_sigma:.2e} standard deviations",
            f"chi2 {self.after.chi2:.6g} for {self.dof} degrees of freedom: variance factor "
            f"{self.variance_factor:.4g} (99 % range {self.variance_factor_range[0]:.3g} to "
            f"{self.variance_factor_range[1]:.3g})",
            *([f"warning: {note}"] if (note := self.variance_factor_note()) else []),
            "estimated parameters (std from the stated sigmas):",
            *self.parameter_lines(),
            "residuals before (base geometry):",
            *self.before.lines(),
            "residuals after (calibrated geometry):",
            *self.after.lines(),
        ]
        return "\n".join(lines)


def identify(
    measurements: MeasurementSet,
    base: Geometry | None = None,
    estimate: tuple[str, ...] = ("*",),
    fix: tuple[str, ...] = (),
    parameters: ParameterSet | None = None,
    rtol: float = RANK_RTOL,
    tol: float = TOL,
    max_iter: int = 50,
    progress: bool = True,
    name: str | None = None,
    urdf: object = None,
    analyse_at: str = "nominal",
    auto_fix: bool = True,
    blas_threads: int | None = 1,
) -> CalibrationResult:
    """Calibrate: estimate the identifiable deviations from ``measurements``.

    Args:
        measurements: The measurements (any mix of the three kinds).
        base: Starting geometry (default nominal); ignored when ``parameters`` is given.
        estimate: Glob patterns of the candidate parameters (default all 42).
        fix: Glob patterns of parameters held at their base values.
        parameters: The candidates directly (instead of ``base``, ``estimate``, ``fix``).
        rtol: Rank threshold (:func:`~.identifiability.analyse`).
        tol: Stopping tolerance: Mahalanobis length of the last Gauss-Newton step
            [standard deviations] (:mod:`.solver`).
        max_iter: Iteration cap.
        progress: Show a tqdm progress bar.
        name: Name of the calibrated geometry (default ``"<base> calibrated"``).
        urdf: One-leg URDF (default: the packaged one).
        analyse_at: Where the identifiable subset is decided (:meth:`Problem.identifiability`):
            ``"nominal"`` (default) or ``"base"``.
        auto_fix: Hold the candidates the data cannot identify at their base values (the
            default); ``False`` refuses them instead.
        blas_threads: BLAS threads during the fit (default 1: faster on these small
            matrices, :mod:`smarpod_pin.blas`); ``None`` leaves the pool as it is.

    Raises:
        CalibrationError: no measurements, no redundancy (residuals <= estimated
            parameters), nothing identifiable, or (``auto_fix=False``) unidentifiable
            candidates. Nothing is estimated then.

    Warns:
        CalibrationWarning: a variance factor outside its 99 % range, or fewer than two
            residuals per estimated parameter.
        IdentificationConvergenceError: the tolerance not reached.
    """
    with _blas_threads(blas_threads):
        return _identify(measurements, base, estimate, fix, parameters, rtol, tol, max_iter, progress, name,
                         urdf, analyse_at, auto_fix)


def _identify(
    measurements: MeasurementSet,
    base: Geometry | None,
    estimate: tuple[str, ...],
    fix: tuple[str, ...],
    parameters: ParameterSet | None,
    rtol: float,
    tol: float,
    max_iter: int,
    progress: bool,
    name: str | None,
    urdf: object,
    analyse_at: str,
    auto_fix: bool,
) -> CalibrationResult:
    """:func:`identify` in the caller's BLAS pool."""
    if parameters is None:
        parameters = ParameterSet.make(Geometry.nominal() if base is None else base, estimate, fix)
    prob = Problem(measurements, parameters, urdf)
    theta_c = parameters.values()
    r0, _, before = prob.evaluate(theta_c, jacobian=False)
    ident = prob.identifiability(rtol, analyse_at)
    if not auto_fix and ident.unidentifiable:
        raise CalibrationError(
            f"{len(ident.unidentifiable)} of the {len(parameters)} candidate parameters are not identifiable "
            f"from these measurements (rank {ident.rank}): {', '.join(ident.unidentifiable)}; fix them "
            "(--fix) or let them be held automatically"
        )
    est = parameters.subset(ident.identifiable)
    if r0.size <= len(est):
        raise CalibrationError(
            f"{r0.size} residuals for {len(est)} identifiable parameters: no redundancy (a fit would "
            f"reproduce every measurement exactly); at least {len(est) + 1 - r0.size} more residual(s) "
            "needed, or fewer parameters (--estimate/--fix)"
        )
    if r0.size < 2 * len(est):
        warnings.warn(
            f"only {r0.size} residuals for {len(est)} estimated parameters (fewer than two per parameter): "
            "weak redundancy, the estimates follow the noise", CalibrationWarning, stacklevel=3,
        )
    theta0 = est.values()
    s = est.typical

    def fun(z: NDArray) -> tuple[NDArray, NDArray]:
        r, J, _ = prob.evaluate(theta0 + s * z, est)
        return r, J * s  # type: ignore[operator]

    sol = levenberg_marquardt(fun, np.zeros(len(est)), tol=tol, max_iter=max_iter, progress=progress)
    theta = theta0 + s * sol.z
    cov_z = np.linalg.inv(sol.jacobian.T @ sol.jacobian)
    cov = cov_z * np.outer(s, s)
    _, J_all, after = prob.evaluate(est.full_vector(theta)[parameters.index])
    rank_sol = analyse(J_all, parameters, rtol).rank  # type: ignore[arg-type]
    gname = name if name is not None else f"{parameters.base.name} calibrated"
    result = CalibrationResult(
        geometry=est.geometry(theta, name=gname),
        parameters=parameters,
        estimated=est,
        theta=theta,
        start=theta0,
        covariance=cov,
        identifiability=ident,
        rank_at_solution=rank_sol,
        before=before,
        after=after,
        solver=sol,
    )
    note = result.variance_factor_note()
    if note is not None:
        warnings.warn(note, CalibrationWarning, stacklevel=3)
    return result
