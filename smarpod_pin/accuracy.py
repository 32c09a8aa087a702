r"""Transmission performance: actuator errors -> platform pose error, and platform speed limits.

Both follow from the direct Jacobian :math:`J^{-1}` (:mod:`smarpod_pin.velocity`):
a small actuator error :math:`\delta q_a` (6,) [m] moves the platform by the small
twist :math:`\delta\nu = J^{-1} \delta q_a`: the displacement of the reference point
(the pivot) [m] then a small rotation vector [rad], both in ``B``.

Error propagation
-----------------
Each source (:class:`ErrorSource`) bounds every actuator's error by a half width
:math:`b`, independent between actuators and uniform on :math:`[-b, b]`
(variance :math:`b^2/3`).

- Worst case (interval arithmetic, exact for the linear map):
  :math:`|\delta\nu_k| \le \sum_j |J^{-1}_{kj}|\, b_j`, attained at
  :math:`\delta q_j = b_j\,\mathrm{sign}(J^{-1}_{kj})`.
- Covariance: :math:`\Sigma_\nu = J^{-1} \Sigma_q J^{-\top}`,
  :math:`\Sigma_q = \mathrm{diag}(b_j^2/3)`.

Sources combine by adding the bounds (worst case) and the covariances (independent
sources). The default sources (:func:`default_sources`) are the actuator sensor
resolution (quantisation: half a count, :math:`b = 0.5` nm), the smallest step width
(stepping granularity, open loop: half a step, :math:`b = 25` nm) and an encoder
accuracy (:math:`b = 1\ \mu m` by default, an argument: the geometry file has no value
for it).

Speed limits
------------
With every actuator limited to :math:`|\dot q_j| \le v_{max}`, the twist
:math:`s\,d` along a direction :math:`d` is reachable for
:math:`s \le v_{max} / \|J d\|_\infty`. The speed guaranteed in every translation
direction (pure translation of the pivot) is
:math:`\min_{\|u\|=1} v_{max}/\|J_v u\|_\infty = v_{max}/\max_j \|J_{v,j}\|_2`, with
:math:`J_v` the first three columns of :math:`J` (rows :math:`J_{v,j}`); likewise for
rotations about the pivot with the last three columns.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array, positive, real
from .exceptions import ArgumentTypeError, InvalidInputError
from .geometry import Geometry

#: Default encoder accuracy: the actuator position error bound [m] (+-1 um).
ENCODER_ACCURACY: float = 1e-6

#: Names of the pose-error / twist components.
COMPONENTS: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class ErrorSource:
    """An actuator error source: every actuator's error within ``+-half_width``, uniform, independent.

    Attributes:
        name: Short name (``"sensor_resolution"``...).
        half_width: Bound ``b`` [m] of each actuator's error.
        description: What it models and where the value comes from.
    """

    name: str
    half_width: float
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ArgumentTypeError("ErrorSource.name", self.name, "a string")
        b = real(f"half_width of error source {self.name!r}", self.half_width, "m", lo=0.0, hi=1e-3)
        object.__setattr__(self, "half_width", b)

    @property
    def variance(self) -> float:
        """Variance of one actuator's error, :math:`b^2/3` [m^2] (uniform on ``[-b, b]``)."""
        return self.half_width**2 / 3.0


def default_sources(
    geometry: Geometry, encoder_accuracy: float = ENCODER_ACCURACY
) -> tuple[ErrorSource, ...]:
    """The three default sources, values from the geometry file's datasheet section.

    Args:
        geometry: Supplies ``datasheet.actuator_sensor_resolution`` and the smallest
            ``datasheet.actuator_step_width``.
        encoder_accuracy: Encoder accuracy bound [m] (default +-1 um).
    """
    encoder_accuracy = real("encoder_accuracy", encoder_accuracy, "m", lo=0.0, hi=1e-3)
    res = float(geometry.value("datasheet.actuator_sensor_resolution"))
    step = float(min(geometry.value("datasheet.actuator_step_width")))
    return (
        ErrorSource(
            "sensor_resolution",
            res / 2.0,
            f"quantisation of the {res * 1e9:g} nm actuator sensor: half a count",
        ),
        ErrorSource(
            "step_width",
            step / 2.0,
            f"stepping granularity (open loop): a target between two {step * 1e9:g} nm steps "
            "is missed by up to half a step",
        ),
        ErrorSource("encoder_accuracy", float(encoder_accuracy), "encoder accuracy, per actuator"),
    )


@dataclass(frozen=True)
class PoseError:
    """Platform pose error at one pose (shapes as below) or N poses (a leading axis N).

    Attributes:
        worst_case: Bound on each component of :math:`|\\delta\\nu|` (6,) [m, m, m, rad, rad, rad].
        covariance: :math:`\\Sigma_\\nu` (6, 6) [m^2, m rad, rad^2].
    """

    worst_case: NDArray
    covariance: NDArray

    @property
    def std(self) -> NDArray:
        """Standard deviation of each component (6,) [m, rad]."""
        return np.sqrt(np.diagonal(self.covariance, axis1=-2, axis2=-1))

    @property
    def worst_translation(self) -> NDArray:
        """Largest worst-case translation component (scalar or (N,)) [m]."""
        return self.worst_case[..., :3].max(axis=-1)

    @property
    def worst_rotation(self) -> NDArray:
        """Largest worst-case rotation component (scalar or (N,)) [rad]."""
        return self.worst_case[..., 3:].max(axis=-1)


def propagate(direct: NDArray, half_widths: ArrayLike, variances: ArrayLike | None = None) -> PoseError:
    """Worst case and covariance of :math:`\\delta\\nu = J^{-1} \\delta q_a`.

    Args:
        direct: Direct Jacobian(s) (..., 6, 6).
        half_widths: Bounds of the six actuator errors (6,) [m] (or a scalar for all).
        variances: Their variances (6,) [m^2]; default uniform, :math:`b^2/3`.
    """
    b = np.broadcast_to(np.asarray(half_widths, dtype=float), (6,))
    var = b**2 / 3.0 if variances is None else np.broadcast_to(np.asarray(variances, dtype=float), (6,))
    worst = np.abs(direct) @ b
    cov = np.einsum("...ij,j,...kj->...ik", direct, var, direct)
    return PoseError(worst_case=worst, covariance=cov)


@dataclass(frozen=True)
class AccuracyReport:
    """Pose error from each source and from all of them.

    Attributes:
        sources: The sources.
        per_source: :class:`PoseError` of each source, by name.
        total: All sources together (bounds added, covariances added).
    """

    sources: tuple[ErrorSource, ...]
    per_source: dict[str, PoseError]
    total: PoseError

    def combined(self, names: tuple[str, ...]) -> PoseError:
        """Pose error of the named sources together."""
        unknown = [n for n in names if n not in self.per_source]
        if unknown:
            raise InvalidInputError(f"unknown error sources {unknown!r}; valid: {list(self.per_source)!r}")
        return PoseError(
            worst_case=sum(self.per_source[n].worst_case for n in names),  # type: ignore[arg-type]
            covariance=sum(self.per_source[n].covariance for n in names),  # type: ignore[arg-type]
        )


def accuracy(direct: NDArray, sources: Sequence[ErrorSource]) -> AccuracyReport:
    """Propagate every source through the direct Jacobian(s) ``direct`` (..., 6, 6)."""
    if not isinstance(sources, (list, tuple)) or not all(isinstance(x, ErrorSource) for x in sources):
        raise ArgumentTypeError("sources", sources, "a sequence (list or tuple) of ErrorSource")
    sources = tuple(sources)
    if not sources:
        raise InvalidInputError("at least one error source is needed")
    names = [s.name for s in sources]
    if len(set(names)) != len(names):
        raise InvalidInputError(f"error source names must be distinct, got {names!r}")
    per = {s.name: propagate(direct, s.half_width, s.variance) for s in sources}
    total = PoseError(
        worst_case=sum(e.worst_case for e in per.values()),  # type: ignore[arg-type]
        covariance=sum(e.covariance for e in per.values()),  # type: ignore[arg-type]
    )
    return AccuracyReport(sources=tuple(sources), per_source=per, total=total)


@dataclass(frozen=True)
class DatasheetComparison:
    """One datasheet figure beside the model's worst case.

    Attributes:
        quantity: Datasheet key (``"resolution_translation"``...).
        datasheet: Datasheet value [m or rad].
        model: Largest worst-case component over the poses given [m or rad].
        unit: ``"m"`` or ``"rad"``.
        sources: Sources the model figure includes.
    """

    quantity: str
    datasheet: float
    model: float
    unit: str
    sources: tuple[str, ...]

    @property
    def ratio(self) -> float:
        """``model / datasheet``."""
        return self.model / self.datasheet

    @property
    def within(self) -> bool:
        """The model's worst case is within the datasheet figure."""
        return self.model <= self.datasheet


#: Which sources each datasheet figure is compared with: resolution with the sensor
#: quantisation alone; repeatability with the non-systematic sources (the encoder's
#: accuracy error is systematic: it repeats and does not spoil repeatability).
COMPARED_SOURCES: dict[str, tuple[str, ...]] = {
    "resolution": ("sensor_resolution",),
    "repeatability": ("sensor_resolution", "step_width"),
}


def compare_with_datasheet(report: AccuracyReport, geometry: Geometry) -> tuple[DatasheetComparison, ...]:
    """Datasheet resolution and repeatability against the model's worst case (max over poses).

    Sources named in :data:`COMPARED_SOURCES` that ``report`` lacks are left out of the sum.
    """
    out = []
    for figure, wanted in COMPARED_SOURCES.items():
        names = tuple(n for n in wanted if n in report.per_source)
        if not names:
            continue
        err = report.combined(names)
        for part, unit, value in (
            ("translation", "m", err.worst_translation),
            ("rotation", "rad", err.worst_rotation),
        ):
            key = f"{figure}_{part}"
            out.append(
                DatasheetComparison(
                    quantity=key,
                    datasheet=float(geometry.value(f"datasheet.{key}")),
                    model=float(np.max(value)),
                    unit=unit,
                    sources=names,
                )
            )
    return tuple(out)


# -- speed limits ---------------------------------------------------------------------------
@dataclass(frozen=True)
class VelocityLimits:
    """Platform speeds reachable with every actuator at most ``vmax`` (one pose, or a leading axis N).

    Attributes:
        vmax: Actuator speed limit [m/s].
        axes: Largest speed along ``x, y, z`` [m/s] (pivot translation) and about
            ``x, y, z`` [rad/s] (rotation about the pivot) (6,).
        limiting: Index of the actuator that limits each of ``axes`` (6,)
            (0 A radial, 1 A tangential, 2 B radial, ...).
        linear_isotropic: Speed reachable in every translation direction [m/s].
        angular_isotropic: Angular speed reachable about every axis through the pivot [rad/s].
    """

    vmax: float
    axes: NDArray
    limiting: NDArray
    linear_isotropic: NDArray
    angular_isotropic: NDArray


def max_speeds(inverse: NDArray, directions: ArrayLike, vmax: float) -> NDArray:
    """Largest ``s`` with :math:`|J (s\\,d)| \\le v_{max}` componentwise, per direction.

    Args:
        inverse: Inverse Jacobian(s) (..., 6, 6).
        directions: Twist directions (M, 6) [m/s, rad/s], non-zero; for a unit
            direction ``s`` is the speed along it.
        vmax: Actuator speed limit [m/s].

    Returns:
        (..., M) [units of ``s``: 1 per unit of ``d``]; ``inf`` where no actuator moves, or where
        ``s`` is beyond the float range (a direction of subnormal size).
    """
    D = finite_array("directions", directions, (None, 6), "(M, 6) [m/s, rad/s]")
    if np.any(np.all(D == 0.0, axis=1)):
        raise InvalidInputError("twist directions must be non-zero")
    v = _vmax(vmax)
    rates = np.abs(np.einsum("...ij,mj->...mi", inverse, D)).max(axis=-1)
    with np.errstate(divide="ignore", over="ignore"):  # beyond the float range (a tiny d): inf
        return np.where(rates > 0, v / rates, np.inf)


def velocity_limits(inverse: NDArray, vmax: float) -> VelocityLimits:
    """Speed limits along the twist axes and in every direction, at each Jacobian (..., 6, 6)."""
    v = _vmax(vmax)
    col = np.abs(inverse)  # (..., 6 actuators, 6 twist components)
    peak = col.max(axis=-2)
    with np.errstate(divide="ignore"):
        axes = np.where(peak > 0, v / peak, np.inf)
    lin = np.linalg.norm(inverse[..., :3], axis=-1).max(axis=-1)
    ang = np.linalg.norm(inverse[..., 3:], axis=-1).max(axis=-1)
    return VelocityLimits(
        vmax=v,
        axes=axes,
        limiting=col.argmax(axis=-2),
        linear_isotropic=v / lin,
        angular_isotropic=v / ang,
    )


def velocity_limits_batch(
    n: int, chunks: Callable[[Callable[[NDArray, int, int], None]], None], vmax: float
) -> VelocityLimits:
    """:func:`velocity_limits` of N inverse Jacobians handed over a chunk at a time:
    ``chunks(fn)`` calls ``fn(J, a, b)`` for the Jacobians of rows ``a:b``
    (:func:`smarpod_pin.velocity.each_chunk`); only the limits (N rows) are kept."""
    v = _vmax(vmax)
    out = VelocityLimits(v, np.empty((n, 6)), np.empty((n, 6), dtype=np.int64), np.empty(n), np.empty(n))

    def put(J: NDArray, a: int, b: int) -> None:
        r = velocity_limits(J, v)
        out.axes[a:b], out.limiting[a:b] = r.axes, r.limiting
        out.linear_isotropic[a:b], out.angular_isotropic[a:b] = r.linear_isotropic, r.angular_isotropic

    chunks(put)
    return out


def _vmax(vmax: float) -> float:
    return positive("vmax (actuator speed limit)", vmax, "m/s", hi=10.0)
