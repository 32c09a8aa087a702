r"""Which deviations the measurements determine: rank, identifiable subset, named null space.

Let :math:`\tilde J` (m, n) be the whitened identification Jacobian and
:math:`S = \mathrm{diag}(s)` the typical magnitudes of the parameters
(:data:`~smarpod_pin.calibration.parameters.TYPICAL`), so that :math:`\tilde J S` has
dimensionless columns of comparable size.

- **Rank**: the number of singular values of :math:`\tilde J S` above
  ``rtol`` times the largest (default :data:`RANK_RTOL` = 1e-8; the structural zeros
  of the SmarPod's error model are at the rounding level, below 1e-12, and the
  weakest identifiable directions of a poor design well above 1e-6).
- **Identifiable subset**: column-pivoted QR :math:`\tilde J S \Pi = Q R`; the first
  ``rank`` pivots are estimated (the *base parameters*), the others held at their
  base values. The measurement models' own parameters (registrations, target points,
  cosine errors: :class:`~.parameters.Nuisance`) are pivoted after the robot's (their columns
  weighed by :data:`NUISANCE_PIVOT` in the pivoting only): in a combination of both, the
  robot's parameter is estimated and the measurement model's held (e.g. a radial stage's
  beam cosine error, which stage displacements cannot tell from that stage's vertical tilt).
- **Unidentifiable combinations**: with :math:`R_{11}` the leading block and
  :math:`\beta = R_{11}^{-1} R_{12}` (computed as the least-squares fit of the dependent
  columns by the identifiable ones, which is the same), each dependent column :math:`j` is
  :math:`\tilde J S e_j = \tilde J S \sum_i \beta_{ij} e_i`, so the direction
  :math:`e_j - \sum_i \beta_{ij} e_i` (scaled) changes no prediction. In physical units,
  normalised to 1 on the dependent parameter, it is printed as
  ``A.zero_offset.x + 0.5774 A.zero_offset.y - 0.6667 A.zero_offset.z`` (pose data: leg A's
  zero offset along its passive slide): moving the parameters along it (1 m of ``x`` with
  0.5774 m of ``y`` and -0.6667 m of ``z``) is invisible, and the
  estimated base parameters stand for :math:`\theta_i + \beta_{ij} (s_i/s_j)\,\theta_j`.
  The SVD's null space (:attr:`Identifiability.null_space`) spans the same directions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validate import finite_array
from ..exceptions import CalibrationError
from ._checks import fraction, instance
from .parameters import ParameterSet

#: Default relative threshold on the singular values of the scaled Jacobian.
RANK_RTOL: float = 1e-8
#: Coefficients below this (in scaled units) are left out of a combination's text.
_SHOW_MIN: float = 1e-6
#: Weight of the measurement models' columns in the QR pivoting (not in the rank): independent
#: ones (at least ``RANK_RTOL`` of the largest) still pivot far above the dependent ones (rounding, 1e-16).
NUISANCE_PIVOT: float = 1e-4


@dataclass(frozen=True)
class Combination:
    """A direction of the parameters that no measurement sees.

    Attributes:
        parameter: The dependent (unidentifiable, held) parameter.
        names: Every parameter of the direction (``parameter`` first).
        coefficients: The direction in physical units (coefficient 1 on ``parameter``):
            moving ``names[k]`` by ``coefficients[k] * t`` changes no prediction.
    """

    parameter: str
    names: tuple[str, ...]
    coefficients: NDArray

    def __str__(self) -> str:
        parts = [self.names[0]]
        for n, c in zip(self.names[1:], self.coefficients[1:]):
            parts.append(f"{'-' if c < 0 else '+'} {abs(c):.4g} {n}")
        return " ".join(parts)


@dataclass(frozen=True)
class Identifiability:
    """Identifiability of a parameter set from a Jacobian.

    Attributes:
        names: The candidate parameters (columns).
        typical: Their typical magnitudes [m, rad, -] (column scales).
        singular_values: Singular values of the scaled whitened Jacobian, decreasing [-].
        rank: Numerical rank (``rtol``).
        rtol: The relative threshold used.
        identifiable: The estimated base parameters (QR pivots), in ``names`` order.
        unidentifiable: The held (dependent) parameters, in ``names`` order.
        combinations: One :class:`Combination` per unidentifiable parameter.
        null_space: Orthonormal (in scaled units) basis of the null space from the SVD,
            in physical units (n, n - rank).
    """

    names: tuple[str, ...]
    typical: NDArray
    singular_values: NDArray
    rank: int
    rtol: float
    identifiable: tuple[str, ...]
    unidentifiable: tuple[str, ...]
    combinations: tuple[Combination, ...]
    null_space: NDArray

    @property
    def condition(self) -> float:
        """Condition number of the identifiable part: largest over ``rank``-th singular value."""
        s = self.singular_values
        return float(s[0] / s[self.rank - 1]) if self.rank else float("inf")

    def summary(self) -> str:
        """A few lines: rank, condition, every unidentifiable combination."""
        n = len(self.names)
        lines = [f"identifiable: rank {self.rank} of {n} parameters (rtol {self.rtol:.0e}, "
                 f"condition {self.condition:.3g} in typical units)"]
        if self.combinations:
            lines.append(f"unidentifiable ({n - self.rank}), held at their base values; "
                         "invisible directions:")
            lines += [f"  {c}" for c in self.combinations]
        return "\n".join(lines)


def analyse(jacobian: NDArray, params: ParameterSet, rtol: float = RANK_RTOL) -> Identifiability:
    """Rank, identifiable subset and unidentifiable combinations of ``params`` from ``jacobian``.

    Args:
        jacobian: Whitened identification Jacobian (m, len(params)) [1/unit of each parameter].
        params: The candidate parameters.
        rtol: Relative singular-value threshold.

    Raises:
        ArgumentTypeError: ``params`` not a :class:`~.parameters.ParameterSet`, ``rtol`` not a number,
            ``jacobian`` not real numbers. ShapeError: ``jacobian`` not (m, len(params)).
        NonFiniteInputError: NaN or infinity in ``jacobian``. OutOfRangeError: ``rtol`` not in (0, 1).
        CalibrationError: nothing identifiable.
    """
    instance("params", params, ParameterSet, "a ParameterSet")
    rtol = fraction("rtol", rtol)
    n = len(params)
    J = finite_array("jacobian", jacobian, (None, n), f"(m, {n}) [1/unit of each parameter]")
    Js = J * params.typical
    s = np.linalg.svd(Js, compute_uv=False) if J.shape[0] else np.zeros(0)
    s_full = np.zeros(n)
    s_full[: len(s)] = s
    rank = int(np.sum(s_full > rtol * s_full[0])) if s_full[0] > 0 else 0
    if rank == 0:
        raise CalibrationError("the measurements determine none of the parameters (rank 0)")
    import scipy.linalg  # start-up: loads with the first analysis, not with the calibrate CLI

    nuisance = set(getattr(getattr(params, "nuisance", None), "names", ()))
    weigh = np.array([NUISANCE_PIVOT if n in nuisance else 1.0 for n in params.names])
    _, _R, piv = scipy.linalg.qr(Js * weigh if nuisance else Js, mode="economic", pivoting=True)
    ident = np.sort(piv[:rank])
    dep = np.sort(piv[rank:])
    # Dependent columns as combinations of the identifiable ones (least squares on Js).
    beta = np.linalg.lstsq(Js[:, ident], Js[:, dep], rcond=None)[0] if dep.size else np.zeros((rank, 0))
    combos = []
    for k, j in enumerate(dep):
        z = np.zeros(n)
        z[j] = 1.0
        z[ident] = -beta[:, k]
        keep = [j] + [i for i in ident if abs(z[i]) > _SHOW_MIN]
        phys = z * params.typical / params.typical[j]
        combos.append(Combination(params.names[j], tuple(params.names[i] for i in keep), phys[keep]))
    # Economic SVD: only Vt (n, n) is needed (rows padded to n when m < n); the full one built
    # an unused (m, m) U, 5760 x 5760 for 960 poses.
    _, _, Vt = np.linalg.svd(np.vstack([Js, np.zeros((max(0, n - Js.shape[0]), n))]), full_matrices=False)
    null = Vt[rank:].T * params.typical[:, None]
    return Identifiability(
        names=params.names,
        typical=params.typical.copy(),
        singular_values=s_full,
        rank=rank,
        rtol=rtol,
        identifiable=tuple(params.names[i] for i in ident),
        unidentifiable=tuple(params.names[i] for i in dep),
        combinations=tuple(combos),
        null_space=null,
    )
