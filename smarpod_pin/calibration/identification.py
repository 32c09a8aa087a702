r"""Identification: weighted nonlinear least squares of the parameters, covariance, report.

Given measurements (:mod:`.measurements`) and candidate parameters
(:class:`~.parameters.ParameterSet`: leg deviations, sensor-model coefficients,
measurement-model parameters), :func:`identify`

1. builds the measurement models (:mod:`.models`), the references of their own parameters
   (an instrument's registration by the closed form of :mod:`.registration` on the base
   geometry's predictions; the given target points; zero cosine errors), and fixes their
   weights on the base robot;
2. holds the **gauge** (below), takes the whitened Jacobian on the nominal assembly (every
   deviation and sensor coefficient removed, where the error model's invariances are exact)
   and keeps the identifiable subset (:func:`~.identifiability.analyse`), holding the others
   at their base values;
3. solves :math:`\min_\theta \tfrac12 \sum |L^{-1}(y - h(\theta))|^2` by
   Levenberg-Marquardt (:mod:`smarpod_pin.calibration.solver`) in the scaled variables
   :math:`z = (\theta - \theta_0)/s`, each evaluation on the Pinocchio model at
   :math:`\theta` (a copy of one assembly's model with the deviations written in,
   :class:`~.kinematics.KinematicsEvaluator`: the prediction is the Pinocchio model's,
   and no robot is rebuilt); with a robust ``loss`` it first minimises
   :math:`\tfrac12\sum\rho(\tilde r_i^2)`, flags the **outliers** and repeats the least squares
   without them (below);
4. returns the calibrated geometry (deviations and sensor model), the measurement models'
   calibrated quantities (:attr:`CalibrationResult.nuisance`), the covariance
   :math:`C = (\tilde J^\top \tilde J)^{-1}` of the estimated parameters (a priori:
   the stated sigmas; :attr:`CalibrationResult.variance_factor` =
   :math:`\chi^2/(m - r)` tells whether they were right), the residuals before
   and after, and :meth:`CalibrationResult.validate` for held-out data.

Gauge
-----
Instrument-frame poses (:mod:`.models`) see the robot through :math:`{}^B M_I` and
:math:`{}^P M_T`, each a rigid placement that a rigid motion of the whole base structure
(the three legs' mounts and axes together) or of the platform frame relative to its rotule
points would change without changing any prediction: 12 directions of the
parameters that no data can see. They are fixed explicitly by holding, at their base
values, parameters that only those directions move within the rest (:func:`gauge_holds`):

- **base** (held when a pose block is in the instrument frame and no distance ends on a base
  point, which would define ``B`` instead): ``A.zero_offset.x|y|z`` and ``C.zero_offset.x``
  (the translations: leg A's rotule at zero readings stays where the base geometry puts it,
  and the translation along A's passive slide, which A's offsets cannot see, is fixed by C's
  offset across C's own slide), ``A.axis_tilt.passive.n1|n2`` and ``B.axis_tilt.passive.n2``
  (the rotations: leg A's passive slide keeps its direction, and the rotation about it is
  fixed by B's slide). ``B`` is then the base geometry's frame as the legs realise it, and
  :math:`{}^B M_I` carries every rigid error of the mounting. None of these is in an invariance
  of the pose data but A's offset along its slide (invisible anyway), so what the analysis
  then finds unidentifiable is the geometry's own, free of the registration. (The components
  are chosen from the nominal axes: C's offset component least along C's slide, B's tilt
  most moved by a rotation about A's slide; ``x`` and ``n2`` for the SmarPod 115.25.)
- **platform** (held when the poses are in the instrument frame or distance targets are
  estimated, and no pose block is in the robot frame, which would see ``P`` directly):
  ``A.platform_point.x|y|z``, ``B.platform_point.<x or y>`` (the component of leg B's point
  across the line from A's, the nearer axis) and ``.z``, and ``C.platform_point.z``: ``P``
  is attached to its rotule triangle as the base geometry draws it, and the target's offset
  (:math:`{}^P M_T`, the estimated target points) carries the rest.

What else the data cannot see (e.g. the passive-slide invariances of pose data) is found by
the identifiability analysis, which includes every registration, target and cosine
parameter, and held as before.

Robust estimation and outliers
------------------------------
With ``loss="huber"`` or ``"cauchy"`` (:class:`~.solver.Loss`) the fit first minimises the robust
cost with each block's **residual scale** :math:`\hat s_b` estimated from the residuals
(1.4826 MAD of the whitened residuals, refreshed as the fit goes: :mod:`smarpod_pin.calibration.robust`;
with ``robust_scale="stated"``, :math:`\hat s_b = 1`, the stated sigmas), the loss's scale counted
in :math:`\hat s_b`. A row :math:`k` (one pose, one displacement, one distance) of block
:math:`b` is an outlier when its squared whitened residual norm at the robust solution exceeds
:math:`\hat s_b^2` times the :math:`1 - \alpha/N` quantile of :math:`\chi^2_m` (:math:`m`
residuals per row, :math:`N` rows, :math:`\alpha` = ``outlier_alpha`` = 0.01: on residuals
normal of scale :math:`\hat s_b`, a 1 % chance that any row at all is flagged). The fit is
then repeated by least squares without them (from the robust solution), and the result
(covariance, residuals, variance factor) is that of the repeated fit; the outliers are listed by
block and row (:attr:`CalibrationResult.outliers`), the scales beside the stated sigmas
(:attr:`CalibrationResult.residual_scales`). A scale outside its 99 % range when the stated sigmas
are right says that the model misses something most rows see (a :class:`CalibrationWarning`:
a sensor non-linearity, geometry the error model cannot absorb) or that the sigmas are wrong;
more than half a block flagged is refused (:func:`~.robust.check_breakdown`).

Sensor-model selection
----------------------
With ``sensor_model`` (e.g. ``"poly:3+periodic:1.0"``, :class:`~smarpod_pin.sensors.SensorSpec`)
each actuator gets those terms. With ``sensor_selection`` ``"bic"`` (default), ``"aic"`` or
``"cv"`` the nested models (:meth:`SensorSpec.nested <smarpod_pin.sensors.SensorSpec.nested>`:
each polynomial degree, each periodic term in or out) are fitted to the same rows (the
outliers of the full model removed) and the one of the lowest score kept:
:math:`\mathrm{BIC} = \chi^2 + r \ln m`, :math:`\mathrm{AIC} = \chi^2 + 2r` (:math:`\chi^2`
the whitened residuals' sum of squares, i.e. :math:`-2\ln L` up to a constant with the stated
sigmas; :math:`r` estimated parameters, :math:`m` residuals), or the ``cv_folds``-fold
cross-validated :math:`\chi^2` of the held-out rows. ``"none"`` fits the model as given.
The table is :attr:`CalibrationResult.sensor_selection`.

What it refuses
---------------
- Fewer residuals than estimated parameters plus one (:math:`m - r < 1`, no redundancy: the
  fit would reproduce every measurement exactly whatever the noise, and its covariance
  would mean nothing): :class:`~smarpod_pin.exceptions.CalibrationError` naming the
  shortfall; nothing is estimated.
- With ``auto_fix=False``, candidates the data cannot identify (rank below the number of
  candidates): :class:`~smarpod_pin.exceptions.CalibrationError` naming them, instead of
  holding them at their base values.
- A robust fit flagging more than half the rows of a block: no minority of gross errors does
  that; :class:`~smarpod_pin.exceptions.CalibrationError` saying the model misses something.
- A bad argument (a file path for ``measurements``, a string for a flag, a tolerance that is not
  a finite positive number...): a typed error naming it (the package's rule for every public
  function).

A variance factor :math:`\hat\sigma^2 = \chi^2/(m - r)` outside the two-sided 99 % range of
:math:`\chi^2_{m-r}/(m - r)` is reported as a
:class:`~smarpod_pin.exceptions.CalibrationWarning`: above it, the model does not explain the
data to the stated sigmas (geometry the error model cannot absorb, sensor non-linearity,
outliers) or the sigmas are too small; below it, the sigmas are too large. Fewer than two
residuals per estimated parameter is also a warning (weak redundancy).
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import gammaincinv

from .._validate import finite_array, flag, integer, option, path_arg, positive
from ..assembly import urdf_files
from ..atomic import write_text
from ..blas import blas_threads as _blas_threads
from ..exceptions import ArgumentTypeError, CalibrationError, CalibrationWarning, ShapeError
from ..geometry import Geometry
from ..robot import SmarPod
from ..rotations import angles
from ..sensors import SensorModel, SensorModelError, SensorSpec
from ._checks import fraction, instance, strings, text
from ._checks import seed as check_seed
from .identifiability import RANK_RTOL, Identifiability, analyse
from .kinematics import KinematicsEvaluator
from .measurements import MeasurementSet, measurement_set
from .models import Evaluation, Model, ModelState, models_for
from .parameters import PER_LEG, Nuisance, ParameterSet, Placement, with_deviation_vector
from .robust import SCALES, ResidualScale, check_breakdown, outlier_threshold, robust_fit, stated_sigmas
from .sensitivity import GeometrySensitivity
from .solver import TOL, LMResult, Loss, levenberg_marquardt

if TYPE_CHECKING:
    from .validation import Validation

#: Display units of each kind of parameter: (unit, factor from SI).
DISPLAY: dict[str, tuple[str, float]] = {"m": ("um", 1e6), "rad": ("urad", 1e6), "-": ("ppm", 1e6)}
#: Default family-wise false-alarm probability of the outlier rule on clean data.
OUTLIER_ALPHA: float = 0.01
#: Largest iteration cap of a fit.
MAX_ITER: int = 100_000
#: Sensor-model selection criteria.
SELECTIONS: tuple[str, ...] = ("bic", "aic", "cv", "none")
_NO_SENSOR_TERMS = SensorSpec()


@dataclass(frozen=True)
class BlockResiduals:
    """Residual statistics of one kind of measurement.

    Attributes:
        kind: ``"poses"``, ``"joint_displacements"`` or ``"distances"``.
        rows: Number of measurements (those the fit used).
        columns: Residual components and their SI units, e.g. ``(("x", "m"), ...)``.
        rms: Root mean square per component (len(columns),) [SI].
        max_abs: Largest magnitude per component [SI].
        chi2: Sum of the squared whitened residuals [-].
        size: Number of residuals.
        values: The residuals, measured minus predicted (rows, len(columns)) [SI].
        whitened: The whitened residuals (size,) [-].
        row_index: The rows of the block these are (rows,) (all but the outliers).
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
    row_index: NDArray | None = field(default=None, repr=False)

    def row_chi2(self) -> NDArray:
        """Squared whitened residual norm of each row (rows,) [-]."""
        return np.sum(self.whitened.reshape(self.rows, -1) ** 2, axis=1)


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


def _rows(e: Evaluation, m: int, keep: NDArray | None) -> NDArray | None:
    """Indices of the stacked entries of the kept rows (``None``: all)."""
    if keep is None or keep.all():
        return None
    return (np.flatnonzero(keep)[:, None] * m + np.arange(m)).ravel()


def _report(models: list[Model], evs: list[Evaluation], masks: list[NDArray]) -> ResidualReport:
    blocks = []
    for mdl, e, keep in zip(models, evs, masks):
        idx = np.flatnonzero(keep)
        res = e.residual[idx]
        sel = _rows(e, mdl.residual_size, keep)
        w = e.whitened if sel is None else e.whitened[sel]
        if not len(idx):
            continue
        blocks.append(BlockResiduals(
            kind=mdl.kind, rows=len(idx), columns=mdl.columns,
            rms=np.sqrt(np.mean(res**2, axis=0)), max_abs=np.abs(res).max(axis=0),
            chi2=float(w @ w), size=int(w.size), values=res, whitened=w, row_index=idx,
        ))
    return ResidualReport(tuple(blocks))


def nominal_sensitivity(base: Geometry, urdf: object = None) -> GeometrySensitivity:
    """Axis derivatives for ``base``'s assembly (its kinematics with every deviation removed)."""
    return KinematicsEvaluator(base, urdf).nominal_sensitivity  # type: ignore[arg-type]


def _model_keys(model: Model) -> tuple[tuple[str, str], ...]:
    """The measurement-model parameters a model has (without computing their references)."""
    m = model.meas
    if model.kind == "poses":
        return (("instrument", ""), ("target", "")) if m.frame == "instrument" else ()  # type: ignore[union-attr]
    if model.kind == "joint_displacements":
        return tuple(("beam", r) for r in dict.fromkeys(m.run)) if m.estimate_cosine_error else ()  # type: ignore
    return tuple(("point", t) for t in m.targets()) if m.estimate_targets else ()  # type: ignore[union-attr]


class Problem:
    """Measurements bound to candidate parameters: residuals and Jacobians at any parameters.

    The URDF is parsed and the assembly built once (:attr:`kinematics`); each evaluation
    writes its deviations into a copy of that Pinocchio model
    (:meth:`~.kinematics.KinematicsEvaluator.at`): no robot is rebuilt.

    Args:
        measurements: The measurements.
        parameters: Candidate parameters (base geometry, names, sensor terms, nuisance references).
        urdf: One-leg URDF (default: the packaged one).
        kinematics: An evaluator of the same assembly to share (default: a new one).

    Attributes:
        kinematics: The evaluator of the base geometry's assembly at any deviations.
        sensitivity: Axis derivatives of that assembly.
        nuisance: The measurement models' references: the candidates', then what the data need
            beyond them (from the data's closed form on the base geometry, held there).
        masks: Per model, the rows used (all by default; :meth:`use_rows`).
    """

    def __init__(self, measurements: MeasurementSet, parameters: ParameterSet, urdf: object = None,
                 kinematics: KinematicsEvaluator | None = None) -> None:
        measurements = measurement_set("measurements", measurements)
        instance("parameters", parameters, ParameterSet, "a ParameterSet")
        urdf = None if urdf is None else path_arg("urdf", urdf)
        instance("kinematics", kinematics, KinematicsEvaluator, "a KinematicsEvaluator", optional=True)
        if not len(measurements):
            raise CalibrationError("no measurements")
        self.measurements = measurements
        self.parameters = parameters
        self.urdf = urdf
        if kinematics is None:
            kinematics = KinematicsEvaluator(parameters.base, urdf)  # type: ignore[arg-type]
        self.kinematics = kinematics
        self.sensitivity = self.kinematics.nominal_sensitivity
        self.models = models_for(measurements)
        have = {i.key for i in parameters.nuisance.items}
        extra = []
        for mdl in self.models:
            if any(k not in have for k in _model_keys(mdl)):
                extra += list(mdl.nuisance_items(self.kinematics.of(parameters.base)))
        self.nuisance = parameters.nuisance.with_items(extra)
        self.masks = [np.ones(len(m), dtype=bool) for m in self.models]
        self._prepared = False

    def use_rows(self, masks: Sequence[NDArray] | None = None) -> None:
        """Use only the rows ``masks`` (per model, booleans; ``None``: all rows).

        Raises:
            ArgumentTypeError: not one mask per model (:attr:`models`), or one not booleans.
            ShapeError: a mask not of its model's rows.
        """
        if masks is None:
            self.masks = [np.ones(len(m), dtype=bool) for m in self.models]
            return
        if isinstance(masks, (str, bytes)) or not isinstance(masks, (Sequence, np.ndarray)) \
                or len(masks) != len(self.models):
            raise ArgumentTypeError("masks", masks, f"a list of {len(self.models)} boolean masks (one per "
                                    f"block: {', '.join(m.kind for m in self.models)}) or None")
        out = []
        for k, (mask, mdl) in enumerate(zip(masks, self.models)):
            a = np.asarray(mask)
            if a.dtype != bool:
                raise ArgumentTypeError(f"masks[{k}]", mask, f"a mask of {len(mdl)} booleans")
            if a.shape != (len(mdl),):
                raise ShapeError(f"masks[{k}]", f"({len(mdl)},) (the {mdl.kind} rows)", a.shape)
            out.append(a.copy())
        self.masks = out

    def state(self, theta: NDArray, params: ParameterSet | None = None) -> ModelState:
        """The robot at estimated values ``theta`` of ``params`` (default: the candidates).

        Raises:
            CalibrationError: ``params`` on another assembly than the candidates' (a base
                geometry differing in more than its deviations).
        """
        ps = self.parameters if params is None else instance("params", params, ParameterSet, "a ParameterSet")
        if not self.kinematics.compatible(ps.base):
            raise CalibrationError(
                f"parameters on geometry {ps.base.name!r}, not the problem's assembly "
                f"{self.parameters.base.name!r} with other deviations")
        full = ps.full_vector(theta)
        n0 = 3 * PER_LEG
        if not ps.sensors.size and ps.base.sensors.is_identity and not self.nuisance.size:
            kin = self.kinematics.at(full)  # the deviations only: the path of every campaign before
        else:
            kin = self.kinematics.of(ps.geometry_of_full(full))
        corr = np.zeros(self.nuisance.size)
        own = full[n0 + ps.sensors.size :]
        sl = self.nuisance.slices()
        for item, s in zip(ps.nuisance.items, ps.nuisance.slices().values()):
            corr[sl[item.key]] = own[s]
        return ModelState(kin, self.sensitivity.at_vector(full[:n0]), self.nuisance, corr,
                          sensor_columns=ps.sensors.size > 0)

    def prepare(self) -> None:
        """Fix every model's weights on the base robot."""
        if not self._prepared:
            st = self.state(self.parameters.values())
            for m in self.models:
                m.prepare(st)
            self._prepared = True

    def _jacobian(self, ps: ParameterSet, evs: list[Evaluation]) -> NDArray:
        """The full Jacobian (m, ps.full_size) of the stacked whitened residuals (all rows)."""
        n0, ns = 3 * PER_LEG, ps.sensors.size
        sl = ps.nuisance.slices()
        out = []
        for mdl, e in zip(self.models, evs):
            J = np.zeros((e.whitened.size, ps.full_size))
            J[:, :n0] = e.jacobian  # type: ignore[assignment]
            k = mdl.residual_size
            for Q, D in e.actuators:
                basis = ps.sensors.basis(Q)  # per actuator (N, n_a)
                D3 = D.reshape(len(Q), k, 6)
                c = n0
                for a, B in enumerate(basis):
                    na = B.shape[1]
                    if na:
                        J[:, c : c + na] += (D3[:, :, a, None] * B[:, None, :]).reshape(-1, na)
                    c += na
            for key, Jn in e.nuisance:
                if key in sl:
                    s = sl[key]
                    J[:, n0 + ns + s.start : n0 + ns + s.stop] = Jn
            out.append(J)
        return np.concatenate(out)

    def evaluate(
        self, theta: NDArray, params: ParameterSet | None = None, jacobian: bool = True
    ) -> tuple[NDArray, NDArray | None, ResidualReport]:
        """Whitened residuals (m,) of the rows used, Jacobian (m, len(params)) [1/unit], residual report."""
        ps = self.parameters if params is None else instance("params", params, ParameterSet, "a ParameterSet")
        jacobian = flag("jacobian", jacobian)
        self.prepare()
        state = self.state(theta, ps)
        evs = [m.evaluate(state, jacobian) for m in self.models]
        keep = [_rows(e, m.residual_size, k) for m, e, k in zip(self.models, evs, self.masks)]
        r = np.concatenate([e.whitened if s is None else e.whitened[s] for e, s in zip(evs, keep)])
        J = None
        if jacobian:
            if not ps.sensors.size and not ps.nuisance.size:
                Jf = np.concatenate([e.jacobian for e in evs])  # type: ignore[misc]
            else:
                Jf = self._jacobian(ps, evs)
            if any(s is not None for s in keep):
                offs = np.cumsum([0] + [e.whitened.size for e in evs])
                Jf = Jf[np.concatenate([o + (np.arange(e.whitened.size) if s is None else s)
                                        for o, e, s in zip(offs, evs, keep)])]
            J = Jf[:, ps.index]
        return r, J, _report(self.models, evs, self.masks)

    def nominal_parameters(self, params: ParameterSet | None = None) -> ParameterSet:
        """The candidates on the base geometry with every deviation and sensor coefficient removed."""
        ps = self.parameters if params is None else instance("params", params, ParameterSet, "a ParameterSet")
        bare = with_deviation_vector(ps.base, np.zeros(3 * PER_LEG))
        if ps.base.sensors.has_terms:
            bare = bare.with_sensors(ps.base.sensors.zeroed())
        return ps.with_base(bare, ps.sensors.zeroed())

    def identifiability(self, rtol: float = RANK_RTOL, at: str = "nominal",
                        params: ParameterSet | None = None) -> Identifiability:
        r""":func:`~.identifiability.analyse` of the candidates (or of ``params``).

        Args:
            rtol: Rank threshold.
            at: ``"nominal"`` (default): on the assembly with every deviation and sensor
                coefficient removed (the measurement models at their references), where the
                error model's invariances are exact; ``"base"``: at the base values.
                At deviated geometries some invariances turn visible to second order only
                (singular values about :math:`|\theta|\, s_1`), as weak as they are misleading.
            params: Candidates other than the problem's (same base and references).
        """
        rtol = fraction("rtol", rtol)
        option("at", at, ("nominal", "base"))
        ps = self.parameters if params is None else instance("params", params, ParameterSet, "a ParameterSet")
        use = self.nominal_parameters(ps) if at == "nominal" else ps
        _, J, _ = self.evaluate(use.values(), use)
        return analyse(J, ps, rtol)  # type: ignore[arg-type]

    def nuisance_at(self, theta: NDArray, params: ParameterSet | None = None) -> Nuisance:
        """Every measurement-model quantity of the problem at ``theta`` of ``params`` (those not in
        ``params`` at their references)."""
        return self.nuisance.corrected(self.state(theta, params).corrections)

    def residual_blocks(self) -> tuple[tuple[str, ...], NDArray]:
        """The kinds of the blocks with rows used, and the block (an index into them) of each stacked
        residual of :meth:`evaluate` (m,)."""
        kinds, groups = [], []
        for mdl, keep in zip(self.models, self.masks):
            n = int(np.count_nonzero(keep)) * mdl.residual_size
            if n:
                groups.append(np.full(n, len(kinds)))
                kinds.append(mdl.kind)
        return tuple(kinds), np.concatenate(groups) if groups else np.zeros(0, dtype=int)

    def row_labels(self) -> list[tuple[str, int]]:
        """``(kind, row)`` of every row used, in the order of the stacked residuals."""
        return [(m.kind, int(k)) for m, keep in zip(self.models, self.masks) for k in np.flatnonzero(keep)]


# -- gauge ----------------------------------------------------------------------------------
def gauge_holds(measurements: MeasurementSet, geometry: Geometry, axes: NDArray
                ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The parameters held to fix the gauge (module docstring): ``(names, reasons)``, one reason per rule.

    Args:
        measurements: The measurements (which blocks, which frames).
        geometry: The base geometry (leg names, the platform points' layout).
        axes: The nominal joint axes in ``B`` (3, 3, 3), ``axes[i][:, k]`` (:attr:`LegAffineMaps.axes
            <smarpod_pin.leg_maps.LegAffineMaps.axes>`): they pick the components held.

    Raises:
        ArgumentTypeError, ShapeError, NonFiniteInputError: an argument of the wrong type or shape.
    """
    measurements = measurement_set("measurements", measurements)
    instance("geometry", geometry, Geometry, "a Geometry")
    axes = finite_array("axes", axes, (3, 3, 3), "(3, 3, 3) [m/m]")
    from .sensitivity import tilt_directions

    p = measurements.poses
    instrument = p is not None and p.frame == "instrument"
    robot_poses = p is not None and p.frame == "robot"
    d = measurements.distances
    base_points = d is not None and bool((~d.b_on_platform).any())
    targets = d is not None and d.estimate_targets
    A, B, C = geometry.leg_names
    xyz = ("x", "y", "z")
    names: list[str] = []
    reasons: list[str] = []
    if instrument and not base_points:
        ap = np.array([axes[i][:, 2] / np.linalg.norm(axes[i][:, 2]) for i in range(3)])  # passive slides
        c = xyz[int(np.argmin(np.abs(ap[2]) - 1e-9 * np.abs(ap[0])))]  # across C's slide, along A's
        nB = tilt_directions(ap[1], np.array([0.0, 0.0, 1.0]))  # (3, 2): B's n1, n2
        k = int(np.argmax(np.abs(np.cross(ap[0], ap[1]) @ nB)))  # the rotation about A's slide tilts B's
        names += [f"{A}.zero_offset.x", f"{A}.zero_offset.y", f"{A}.zero_offset.z", f"{C}.zero_offset.{c}",
                  f"{A}.axis_tilt.passive.n1", f"{A}.axis_tilt.passive.n2", f"{B}.axis_tilt.passive.n{k + 1}"]
        reasons.append(f"base: a rigid motion of the legs' mounts moves B <- I only: held {A}'s rotule at "
                       f"zero readings, {C}'s across its slide (the translation along {A}'s slide), {A}'s "
                       f"passive slide and {B}'s tilt (the rotation about {A}'s slide) at the base "
                       "geometry's")
    if (instrument or targets) and not robot_poses:
        r = geometry.radial_units() * geometry.rotule_circumradius
        ab = r[1] - r[0]
        across = "x" if abs(ab[1]) >= abs(ab[0]) else "y"  # the axis nearer the normal to A -> B
        names += [f"{A}.platform_point.x", f"{A}.platform_point.y", f"{A}.platform_point.z",
                  f"{B}.platform_point.{across}", f"{B}.platform_point.z", f"{C}.platform_point.z"]
        what = "P <- T" if instrument else "the target points"
        reasons.append(f"platform: a rigid motion of P against its rotule points moves {what} only: held "
                       f"{A}'s point, {B}'s across {A}-{B} and in z, {C}'s in z at the base geometry's")
    return tuple(names), tuple(reasons)


# -- results --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Outlier:
    """A row the robust fit flagged (and the final fit left out).

    Attributes:
        kind: Its block (``"poses"``...).
        row: Its index in the block (of the measurement set: merged files in their order).
        chi2: Its squared whitened residual norm at the robust solution [-].
        threshold: The :math:`\\chi^2_m` quantile it exceeded [-].
        residual: Its residual there, measured minus predicted [SI] (m,).
    """

    kind: str
    row: int
    chi2: float
    threshold: float
    residual: NDArray = field(repr=False)

    def __str__(self) -> str:
        return f"{self.kind} row {self.row}: chi2 {self.chi2:.4g} > {self.threshold:.4g}"


@dataclass(frozen=True)
class SensorCandidate:
    """One sensor model of a selection.

    Attributes:
        model: Its specification (``"poly:2+periodic:1"``).
        parameters: Estimated parameters :math:`r`.
        chi2: Whitened sum of squares of its fit [-] (``"cv"``: of the held-out rows).
        residuals: Residuals :math:`m`.
        score: Its criterion value (lowest is kept).
    """

    model: str
    parameters: int
    chi2: float
    residuals: int
    score: float


@dataclass(frozen=True)
class SensorSelection:
    """A sensor-model selection (module docstring).

    Attributes:
        criterion: ``"bic"``, ``"aic"`` or ``"cv"``.
        candidates: Every nested model, simplest first.
        selected: The kept model's specification.
    """

    criterion: str
    candidates: tuple[SensorCandidate, ...]
    selected: str

    def lines(self) -> list[str]:
        """The table."""
        head = "cross-validated chi2" if self.criterion == "cv" else "chi2"
        out = [f"  {'model':<28}{'params':>8}{head:>22}{self.criterion.upper():>16}"]
        for c in self.candidates:
            mark = "  <- selected" if c.model == self.selected else ""
            out.append(f"  {c.model:<28}{c.parameters:>8}{c.chi2:>22.6g}{c.score:>16.6g}{mark}")
        return out


@dataclass(frozen=True)
class CalibrationResult:
    """Result of :func:`identify`.

    Attributes:
        geometry: The calibrated geometry (write it with :meth:`save`): deviations and sensor model.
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
        nuisance: The measurement models' calibrated quantities (registrations, target points,
            cosine errors); the references they started from are ``parameters.nuisance``.
        gauge: Parameters held to fix the gauge (:func:`gauge_holds`).
        gauge_reasons: Why, one line per rule.
        loss: ``"none"``, ``"huber"`` or ``"cauchy"``; ``loss_scale`` its scale [standard deviations].
        robust: The robust fit's solver result (``None`` without a loss): its last run, with the
            iterations and cost history of every run (:func:`~.robust.robust_fit`).
        outliers: The rows flagged by the robust fit and left out of the final one.
        outlier_alpha: The rule's family-wise probability :math:`\\alpha`.
        residual_scales: With a robust loss, each block's robust residual scale at the robust
            solution [stated sigmas] (:class:`~.robust.ResidualScale`; 1 when the stated sigmas are
            right; outside its 99 % range the model misses something, :meth:`~.robust.ResidualScale.note`).
        robust_scale: ``"mad"`` (the weights and the outlier rule used :attr:`residual_scales`) or
            ``"stated"`` (they used the stated sigmas).
        scale_refreshes: Residual-scale refreshes of the robust fit after the first.
        sensor_selection: The sensor-model selection (``None`` without one).
        urdf: The one-leg URDF of the fit (``None``: the packaged one), for :meth:`validate`.
        measurement_files: The files the measurements were read from (``MeasurementSet.source``),
            which :meth:`save` refuses to replace.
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
    nuisance: Nuisance = field(default_factory=Nuisance)
    gauge: tuple[str, ...] = ()
    gauge_reasons: tuple[str, ...] = ()
    loss: str = "none"
    loss_scale: float = 0.0
    robust: LMResult | None = None
    outliers: tuple[Outlier, ...] = ()
    outlier_alpha: float = OUTLIER_ALPHA
    residual_scales: tuple[ResidualScale, ...] = ()
    robust_scale: str = "mad"
    scale_refreshes: int = 0
    sensor_selection: SensorSelection | None = None
    urdf: Any = None
    measurement_files: tuple[str, ...] = ()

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
        text("name", name)
        if name not in self.estimated.names:
            raise CalibrationError(
                f"{name!r} was not estimated; estimated: {', '.join(self.estimated.names)}")
        k = self.estimated.names.index(name)
        return float(self.theta[k]), float(self.std[k])

    @property
    def sensors(self) -> SensorModel:
        """The calibrated sensor model (the geometry's)."""
        return self.geometry.sensors

    def registration(self) -> tuple[Placement, Placement] | None:
        """``(B <- I, P <- T)`` as calibrated, or ``None`` without instrument-frame poses."""
        x, y = self.nuisance.get("instrument"), self.nuisance.get("target")
        return None if x is None or y is None else (x.reference, y.reference)  # type: ignore[return-value]

    def robot(self) -> SmarPod:
        """The calibrated SmarPod (its geometry holds the calibrated sensor model, which the facade
        applies to the readings it takes and returns)."""
        return SmarPod(self.geometry)

    def save(self, path: str | Path) -> Path:
        """Write the calibrated geometry and sensor model (TOML, SI, exact round trip); returns the path.

        Written atomically (:func:`smarpod_pin.atomic.write_text`): the file holds either its
        old content or the whole new one, and an existing file keeps its permissions.

        Raises:
            ArgumentTypeError: ``path`` not a path (a ``str`` or ``os.PathLike``).
            OutputFileError: ``path`` is a folder, its folder does not exist, the write failed, or it
                is a file the fit read (the base geometry, the URDF and its meshes:
                :meth:`input_files`).
            InvalidInputError: the geometry cannot be written as a file that loads
                (:meth:`Geometry.to_toml <smarpod_pin.geometry.Geometry.to_toml>`); nothing is written.
        """
        from ..inputs import check_output

        target = check_output(path_arg("path", path), "path", self)
        return write_text(target, self.geometry.to_toml())

    def input_files(self) -> tuple[Path, ...]:
        """The files the fit read (:mod:`smarpod_pin.inputs`): the measurement files, the base
        geometry's file and the URDF."""
        from ..inputs import existing_files, files_read

        return (*existing_files(self.measurement_files),
                *files_read(self.parameters.base, self.geometry, urdf_files(self.urdf)))

    def validate(self, measurements: MeasurementSet, robust: bool = False,
                 outlier_alpha: float | None = None) -> Validation:
        """Prediction errors of the calibrated and of the base model on held-out ``measurements``.

        Per kind, root mean squares over every coordinate of every row (:mod:`.validation`), in
        the measurements' own frame: instrument-frame poses through the calibrated registration
        (the base geometry through the closed-form one it started from; the rows must come from
        the fit's instrument set-up), distance targets and interferometer runs matched by label
        (new ones at their given values, cosine 0). The rows are weighed as in the fit (their
        stated sigmas, the actuator noise carried through the base geometry), at the calibrated
        values :attr:`theta` and at the base values :attr:`start`.

        Args:
            measurements: The held-out rows.
            robust: Also the robust figures (:class:`~.validation.RobustValidation`): robust RMS,
                residual scale, the rows flagged by the fit's outlier rule on that scale, the RMS
                without them.
            outlier_alpha: The flagging rule's family-wise false-alarm probability (default the fit's,
                :attr:`outlier_alpha`).

        Raises:
            CalibrationError: no measurements.
        """
        from .validation import validation_of

        measurements = measurement_set("measurements", measurements)
        robust = flag("robust", robust)
        alpha = self.outlier_alpha if outlier_alpha is None else fraction("outlier_alpha", outlier_alpha)
        if not len(measurements):
            raise CalibrationError("no validation measurements")
        # the fit's references, and its held quantities (those of the data beyond the candidates)
        ps = replace(self.estimated, nuisance=self.estimated.nuisance.with_items(self.nuisance.items))
        prob = Problem(measurements, ps, self.urdf)
        _, J, cal = prob.evaluate(self.theta, ps, jacobian=True)
        _, _, base = prob.evaluate(self.start, ps, jacobian=False)
        inflation = np.einsum("ij,ij->i", J @ self.covariance, J)  # diag(J C J^T) per residual
        stated = {m.kind: stated_sigmas(m.meas) for m in prob.models} if robust else None
        return validation_of(cal, base, inflation, measurements.source, robust, alpha, stated)

    def parameter_lines(self) -> list[str]:
        """One line per estimated parameter: value and std in um / urad / ppm."""
        w = max([28, *(len(n) + 2 for n in self.estimated.names)])
        out = [f"  {'parameter':<{w}}{'estimate':>14}{'std':>12}  unit"]
        for n, u, v, s in zip(self.estimated.names, self.estimated.units, self.theta, self.std):
            du, f = DISPLAY[u]
            out.append(f"  {n:<{w}}{v * f:>14.4f}{s * f:>12.4f}  {du}")
        return out

    def nuisance_lines(self) -> list[str]:
        """The measurement models' calibrated quantities: registrations (mm, deg), points (mm), cosines."""
        out = []
        conv = "thesis"
        for item in self.nuisance.items:
            if isinstance(item.reference, Placement):
                what = "B <- I (instrument in B)" if item.kind == "instrument" else "P <- T (target in P)"
                a = np.degrees(angles(item.reference.R, conv))
                t = item.reference.t * 1e3
                out.append(f"  {what}: translation [{t[0]:.6f}, {t[1]:.6f}, {t[2]:.6f}] mm, rotation "
                           f"({conv}) [{a[0]:.6f}, {a[1]:.6f}, {a[2]:.6f}] deg")
            elif item.kind == "point":
                pt = np.array(item.reference) * 1e3
                out.append(f"  target {item.label}: [{pt[0]:.6f}, {pt[1]:.6f}, {pt[2]:.6f}] mm in P")
            else:
                eps = float(item.reference[0])  # type: ignore[index]
                ang = (f", beam angle {math.degrees(math.acos(1 - eps)) * 60:.3g} arcmin" if 0 <= eps <= 1
                       else "")
                out.append(f"  beam {item.label}: cosine error {eps * 1e6:.4g} ppm{ang}")
        return out

    def _rank_note(self) -> str:
        r0, r1 = self.identifiability.rank, self.rank_at_solution
        if r1 == r0:
            return f"rank at the solution: {r1} (unchanged)"
        return (f"rank at the solution: {r1}: {r1 - r0} direction(s) invisible to first order on the "
                "nominal assembly are "
                f"weakly visible through second-order effects of the deviations; they stay held")

    def outlier_lines(self) -> list[str]:
        """The robust fit: its residual scales beside the stated sigmas, their notes, its outliers."""
        if self.loss == "none":
            return []
        n = len(self.outliers)
        sol = self.robust
        runs = (f", {self.scale_refreshes} scale refresh(es), {sol.iterations} iterations" if sol is not None
                else "")
        mad = self.robust_scale == "mad"
        used = "the residual scale" if mad else "the stated sigmas (robust_scale 'stated')"
        c = "x the residual scale" if mad else "sigma"
        out = [f"robust fit ({self.loss}, scale {self.loss_scale:g} {c}{runs}); residual scale "
               "(1.4826 MAD of the whitened residuals, per block) beside the stated sigmas:"]
        out += [sc.line() for sc in self.residual_scales]
        out += [f"warning: {note}" for sc in self.residual_scales if (note := sc.note())]
        thr = "the residual scale squared times " if mad else ""
        out.append(f"{n} outlier row(s) flagged (squared whitened residual above {thr}the chi2 quantile "
                   f"1 - {self.outlier_alpha:g}/rows; weights and threshold from {used}), the fit repeated "
                   "without them" + (":" if n else ""))
        out += [f"  {o}" for o in self.outliers]
        return out

    def report(self) -> str:
        """The calibration report: data, gauge, identifiability, estimates, residuals, outliers."""
        sol = self.solver
        lines = [
            f"calibration of {self.parameters.base.name!r}: {len(self.parameters)} candidate parameters, "
            f"{self.after.size} residuals",
        ]
        if self.gauge:
            lines += [f"gauge held ({len(self.gauge)}): {', '.join(self.gauge)}",
                      *[f"  {r}" for r in self.gauge_reasons]]
        lines += [
            self.identifiability.summary(),
            self._rank_note(),
            f"Levenberg-Marquardt: {sol.iterations} iterations, last Gauss-Newton step "
            f"{sol.step_sigma:.2e} standard deviations",
            f"chi2 {self.after.chi2:.6g} for {self.dof} degrees of freedom: variance factor "
            f"{self.variance_factor:.4g} (99 % range {self.variance_factor_range[0]:.3g} to "
            f"{self.variance_factor_range[1]:.3g})",
            *([f"warning: {note}"] if (note := self.variance_factor_note()) else []),
            *self.outlier_lines(),
        ]
        if self.sensor_selection is not None:
            lines += [f"sensor model selected by {self.sensor_selection.criterion.upper()}: "
                      f"{self.sensor_selection.selected}", *self.sensor_selection.lines()]
        lines += ["estimated parameters (std from the stated sigmas):", *self.parameter_lines()]
        if self.nuisance.items:
            lines += ["measurement models (calibrated):", *self.nuisance_lines()]
        lines += [
            "residuals before (base geometry):",
            *self.before.lines(),
            "residuals after (calibrated geometry):",
            *self.after.lines(),
        ]
        return "\n".join(lines)


# -- the fit ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Fit:
    """One least-squares (or robust) fit on a problem's rows."""

    params: ParameterSet
    est: ParameterSet
    ident: Identifiability
    theta: NDArray
    theta0: NDArray
    covariance: NDArray
    before: ResidualReport
    after: ResidualReport
    solver: LMResult
    rank: int
    notes: tuple[str, ...]
    scales: tuple[ResidualScale, ...] = ()
    refreshes: int = 0

    @property
    def full(self) -> NDArray:
        """The full vector at the solution."""
        return self.est.full_vector(self.theta)


def _fit(prob: Problem, params: ParameterSet, rtol: float, tol: float, max_iter: int, progress: bool,
         analyse_at: str, auto_fix: bool, loss: Loss | None = None, start: NDArray | None = None,
         robust_scale: str = "mad") -> _Fit:
    """Identifiability, redundancy checks, Levenberg-Marquardt from the base values (or the full vector
    ``start``), covariance and residuals, on the rows ``prob`` uses. With a ``loss``, the robust fit
    of :func:`~.robust.robust_fit` (the residual scales estimated, or the stated ones)."""
    theta_c = params.values()
    r0, _, before = prob.evaluate(theta_c, params, jacobian=False)
    ident = prob.identifiability(rtol, analyse_at, params)
    if not auto_fix and ident.unidentifiable:
        raise CalibrationError(
            f"{len(ident.unidentifiable)} of the {len(params)} candidate parameters are not identifiable "
            f"from these measurements (rank {ident.rank}): {', '.join(ident.unidentifiable)}; fix them "
            "(--fix) or let them be held automatically"
        )
    est = params.subset(ident.identifiable)
    if r0.size <= len(est):
        raise CalibrationError(
            f"{r0.size} residuals for {len(est)} identifiable parameters: no redundancy (a fit would "
            f"reproduce every measurement exactly); at least {len(est) + 1 - r0.size} more residual(s) "
            "needed, or fewer parameters (--estimate/--fix)"
        )
    notes = []
    if r0.size < 2 * len(est):
        notes.append(f"only {r0.size} residuals for {len(est)} estimated parameters (fewer than two per "
                     "parameter): weak redundancy, the estimates follow the noise")
    theta0 = est.values()
    s = est.typical
    z0 = np.zeros(len(est)) if start is None else (start[est.index] - theta0) / s

    def fun(z: NDArray) -> tuple[NDArray, NDArray]:
        try:
            r, J, _ = prob.evaluate(theta0 + s * z, est)
        except SensorModelError:  # a trial step past an invertible sensor model: an infinite cost, refused
            return np.full(r0.size, np.inf), np.zeros((r0.size, len(est)))
        return r, J * s  # type: ignore[operator]

    scales: tuple[ResidualScale, ...] = ()
    refreshes = 0
    if loss is None:
        sol = levenberg_marquardt(fun, z0, tol=tol, max_iter=max_iter, progress=progress)
    else:
        kinds, groups = prob.residual_blocks()
        stated = [stated_sigmas(m.meas) for m in prob.models if m.kind in kinds]
        rob = robust_fit(fun, z0, loss, groups, kinds, len(est), tol, max_iter, progress,
                         estimate_scale=robust_scale == "mad", stated=stated)
        sol, scales, refreshes = rob.solution, rob.scales, rob.refreshes
    theta = theta0 + s * sol.z
    cov_z = np.linalg.inv(sol.jacobian.T @ sol.jacobian)
    cov = cov_z * np.outer(s, s)
    _, J_all, after = prob.evaluate(est.full_vector(theta)[params.index], params)
    rank_sol = analyse(J_all, params, rtol).rank  # type: ignore[arg-type]
    return _Fit(params, est, ident, theta, theta0, cov, before, after, sol, rank_sol, tuple(notes), scales,
                refreshes)


def _outliers(report: ResidualReport, alpha: float, scales: Sequence[ResidualScale] = ()
              ) -> tuple[Outlier, ...]:
    """Rows whose squared whitened residual norm exceeds the block's scale squared (1 for a block
    without one in ``scales``) times the chi2_m quantile 1 - alpha / rows
    (:func:`~.robust.outlier_threshold`)."""
    n_rows = sum(b.rows for b in report.blocks)
    by_kind = {sc.kind: sc.scale for sc in scales}
    out = []
    for b in report.blocks:
        thr = outlier_threshold(b.size // b.rows, n_rows, alpha, by_kind.get(b.kind, 1.0))
        c = b.row_chi2()
        for k in np.flatnonzero(c > thr):
            out.append(Outlier(b.kind, int(b.row_index[k]), float(c[k]), thr, b.values[k].copy()))  # type: ignore[index]
    return tuple(out)


def _masks(prob: Problem, outliers: Sequence[Outlier]) -> list[NDArray]:
    masks = [np.ones(len(m), dtype=bool) for m in prob.models]
    kinds = [m.kind for m in prob.models]
    for o in outliers:
        masks[kinds.index(o.kind)][o.row] = False
    return masks


def _robust_fit(prob: Problem, params: ParameterSet, loss: Loss | None, alpha: float, kw: dict[str, Any],
                robust_scale: str = "mad") -> tuple[_Fit, _Fit | None, tuple[Outlier, ...]]:
    """The fit (with ``loss``: robust, outliers flagged, repeated by least squares without them).

    Raises:
        CalibrationError: more than half the rows of a block flagged (:func:`~.robust.check_breakdown`).
    """
    if loss is None:
        return _fit(prob, params, **kw), None, ()
    first = _fit(prob, params, loss=loss, robust_scale=robust_scale, **kw)
    outliers = _outliers(first.after, alpha, first.scales if robust_scale == "mad" else ())
    check_breakdown(Counter(o.kind for o in outliers), {b.kind: b.rows for b in first.after.blocks},
                    first.scales, stated=robust_scale == "stated")
    prob.use_rows(_masks(prob, outliers))
    final = _fit(prob, params, start=first.full, **kw)
    return final, first, outliers


def _ic(fit: _Fit, criterion: str) -> float:
    r, m = len(fit.est), fit.after.size
    return fit.after.chi2 + (r * math.log(m) if criterion == "bic" else 2.0 * r)


def _folds(prob: Problem, k: int, seed: int) -> list[list[NDArray]]:
    """``k`` folds of the rows used: per fold, per model, the held-out rows (booleans)."""
    rng = np.random.default_rng(seed)
    out = [[np.zeros(len(m), dtype=bool) for m in prob.models] for _ in range(k)]
    for j, keep in enumerate(prob.masks):
        rows = rng.permutation(np.flatnonzero(keep))
        for f in range(k):
            out[f][j][rows[f::k]] = True
    return out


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
    *,
    sensor_model: str | Sequence[str] | None = None,
    sensor_selection: str = "bic",
    loss: str = "none",
    loss_scale: float | None = None,
    outlier_alpha: float = OUTLIER_ALPHA,
    gauge: str = "auto",
    cv_folds: int = 5,
    seed: int = 0,
    robust_scale: str = "mad",
) -> CalibrationResult:
    """Calibrate: estimate the identifiable parameters from ``measurements`` (module docstring).

    Args:
        measurements: The measurements (any mix of the three kinds, any frame).
        base: Starting geometry (default nominal); ignored when ``parameters`` is given.
        estimate: Glob patterns of the candidate parameters (default all: the 42 deviations, the
            sensor-model coefficients, the measurement models' parameters).
        fix: Glob patterns of parameters held at their base values.
        parameters: The candidates directly (instead of ``base``, ``estimate``, ``fix``,
            ``sensor_model``; no gauge is added to them and no selection is made).
        rtol: Rank threshold (:func:`~.identifiability.analyse`).
        tol: Stopping tolerance: Mahalanobis length of the last Gauss-Newton step
            [standard deviations] (:mod:`smarpod_pin.calibration.solver`).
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
        sensor_model: Sensor terms added to every actuator (``"poly:3"``, ``"periodic:1.0"``
            (mm), joined by ``+``, or a sequence of them; :class:`~smarpod_pin.sensors.SensorSpec`);
            the polynomial's length is the actuator's half travel.
        sensor_selection: ``"bic"`` (default), ``"aic"``, ``"cv"`` (``cv_folds``-fold) or ``"none"``.
        loss: ``"none"`` (least squares), ``"huber"`` or ``"cauchy"``.
        loss_scale: The loss's scale [standard deviations] (default :data:`~.solver.LOSSES`).
        outlier_alpha: Family-wise false-alarm probability of the outlier rule.
        robust_scale: With a robust ``loss``, the residuals' scale its weights and the outlier rule
            use: ``"mad"`` (default: estimated from the residuals, per block, refreshed as the fit
            goes, :mod:`smarpod_pin.calibration.robust`) or ``"stated"`` (the stated sigmas). Either
            way the estimated scale is reported (:attr:`CalibrationResult.residual_scales`).
        gauge: ``"auto"`` (hold :func:`gauge_holds`) or ``"none"``.
        cv_folds: Folds of the cross-validation.
        seed: Seed of the folds' random split.

    Raises:
        CalibrationError: no measurements, no redundancy (residuals <= estimated
            parameters), nothing identifiable, or (``auto_fix=False``) unidentifiable
            candidates; an instrument registration the poses' rotations do not determine.
            Nothing is estimated then.

    Warns:
        CalibrationWarning: a variance factor outside its 99 % range, fewer than two
            residuals per estimated parameter (of the final fit), or (robust fits) a residual scale
            outside its 99 % range (:meth:`~.robust.ResidualScale.note`: the model misses something).
        IdentificationConvergenceError: the tolerance not reached.
    """
    measurements = measurement_set("measurements", measurements)
    base = instance("base", base, Geometry, "a Geometry", optional=True)
    estimate = strings("estimate", estimate, "glob patterns of parameter names")
    fix = strings("fix", fix, "glob patterns of parameter names")
    parameters = instance("parameters", parameters, ParameterSet, "a ParameterSet", optional=True)
    rtol = fraction("rtol", rtol)
    tol = positive("tol", tol, "standard deviations")
    max_iter = integer("max_iter", max_iter, lo=1, hi=MAX_ITER)
    progress = flag("progress", progress)
    name = text("name", name, optional=True)
    urdf = None if urdf is None else path_arg("urdf", urdf)
    option("analyse_at", analyse_at, ("nominal", "base"))
    auto_fix = flag("auto_fix", auto_fix)
    if sensor_model is not None and not isinstance(sensor_model, str):
        sensor_model = strings("sensor_model", sensor_model, "sensor terms like 'poly:3'")
    loss = "none" if loss is None else loss
    option("loss", loss, ("none", "huber", "cauchy"))
    option("sensor_selection", sensor_selection, SELECTIONS)
    option("gauge", gauge, ("auto", "none"))
    option("robust_scale", robust_scale, SCALES)
    alpha = fraction("outlier_alpha", outlier_alpha)
    folds = integer("cv_folds", cv_folds, lo=2, hi=1000)
    seed = check_seed("seed", seed)
    if loss_scale is not None:  # checked even without a loss: a bad value is a bad request
        loss_scale = positive("loss_scale", loss_scale, "standard deviations")
    lossf = None if loss == "none" else Loss.make(loss, loss_scale)
    spec = SensorSpec.parse(sensor_model) if sensor_model is not None else SensorSpec()
    with _blas_threads(blas_threads):  # which checks blas_threads (an integer in [1, 4096])
        return _identify(measurements, base, estimate, fix, parameters, rtol, tol, max_iter, progress, name,
                         urdf, analyse_at, auto_fix, spec, sensor_selection, lossf, alpha, gauge, folds,
                         seed, robust_scale)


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
    spec: SensorSpec = _NO_SENSOR_TERMS,
    selection: str = "none",
    loss: Loss | None = None,
    alpha: float = OUTLIER_ALPHA,
    gauge: str = "auto",
    folds: int = 5,
    seed: int = 0,
    robust_scale: str = "mad",
) -> CalibrationResult:
    """:func:`identify` in the caller's BLAS pool."""
    kw = {"rtol": rtol, "tol": tol, "max_iter": max_iter, "progress": progress, "analyse_at": analyse_at,
          "auto_fix": auto_fix}
    held: tuple[str, ...] = ()
    reasons: tuple[str, ...] = ()
    candidates: list[ParameterSet] = []
    if parameters is None:
        g = Geometry.nominal() if base is None else base
        ev = KinematicsEvaluator(g, urdf)  # type: ignore[arg-type]
        probe = Problem(measurements, ParameterSet.make(g, ("*",)), urdf, ev)  # the references
        template = g.sensors
        if not spec.is_none:
            half = (ev.limits.upper[:, :2] - ev.limits.lower[:, :2]) / 2.0
            template = g.sensors.union(spec.template(half, g.leg_names))
        held, reasons = gauge_holds(measurements, g, ev.nominal_axes) if gauge == "auto" else ((), ())
        full = ParameterSet.make(g, ("*",), (), sensors=template, nuisance=probe.nuisance).all_names
        held = tuple(h for h in held if h in full)

        def make(sensors: SensorModel) -> ParameterSet:
            return ParameterSet.make(g, estimate, (*fix, *held), sensors=sensors, nuisance=probe.nuisance)

        parameters = make(template)
        if selection != "none" and not spec.is_none:
            candidates = [make(g.sensors.union(s.template(half, g.leg_names))) for s in spec.nested()]
            labels = [str(s) for s in spec.nested()]
        prob = Problem(measurements, parameters, urdf, ev)
    else:
        prob = Problem(measurements, parameters, urdf)
    fit, robust, outliers = _robust_fit(prob, parameters, loss, alpha, kw, robust_scale)
    chosen: SensorSelection | None = None
    if candidates:
        masks = prob.masks
        rows = []
        fits = []
        for lab, ps in zip(labels, candidates):
            prob.use_rows(masks)
            f = fit if lab == str(spec) else _fit(prob, ps, **kw)
            if selection == "cv":
                chi2, size = 0.0, 0
                for held_out in _folds(prob, folds, seed):
                    prob.use_rows([m & ~h for m, h in zip(masks, held_out)])
                    fk = _fit(prob, ps, **{**kw, "progress": False})
                    prob.use_rows([m & h for m, h in zip(masks, held_out)])
                    r, _, _ = prob.evaluate(fk.theta, fk.est, jacobian=False)
                    chi2, size = chi2 + float(r @ r), size + int(r.size)
                rows.append(SensorCandidate(lab, len(f.est), chi2, size, chi2))
            else:
                rows.append(SensorCandidate(lab, len(f.est), f.after.chi2, f.after.size, _ic(f, selection)))
            fits.append(f)
        best = int(np.argmin([c.score for c in rows]))
        chosen = SensorSelection(selection, tuple(rows), rows[best].model)
        fit, parameters = fits[best], candidates[best]
        prob.use_rows(masks)
    for note in fit.notes:
        warnings.warn(note, CalibrationWarning, stacklevel=3)
    gname = name if name is not None else f"{parameters.base.name} calibrated"
    result = CalibrationResult(
        geometry=fit.est.geometry(fit.theta, name=gname),
        parameters=parameters,
        estimated=fit.est,
        theta=fit.theta,
        start=fit.theta0,
        covariance=fit.covariance,
        identifiability=fit.ident,
        rank_at_solution=fit.rank,
        before=fit.before,
        after=fit.after,
        solver=fit.solver,
        nuisance=prob.nuisance_at(fit.theta, fit.est),
        gauge=held,
        gauge_reasons=reasons if held else (),
        loss="none" if loss is None else loss.kind,
        loss_scale=0.0 if loss is None else loss.scale,
        robust=None if robust is None else robust.solver,
        outliers=outliers,
        outlier_alpha=alpha,
        residual_scales=() if robust is None else robust.scales,
        robust_scale=robust_scale,
        scale_refreshes=0 if robust is None else robust.refreshes,
        sensor_selection=chosen,
        urdf=urdf,
        # the files the measurements were read from: save() never replaces one (smarpod_pin.inputs)
        measurement_files=tuple(str(f) for f in measurements.input_files()),
    )
    for note in (*(sc.note() for sc in result.residual_scales), result.variance_factor_note()):
        if note is not None:
            warnings.warn(note, CalibrationWarning, stacklevel=3)
    return result


__all__ = [
    "DISPLAY",
    "BlockResiduals",
    "CalibrationResult",
    "Outlier",
    "Problem",
    "ResidualReport",
    "SensorCandidate",
    "SensorSelection",
    "gauge_holds",
    "identify",
    "nominal_sensitivity",
]
