r"""Closed-form registration of an instrument to the robot: the fit's start for :math:`{}^B M_I, {}^P M_T`.

An instrument (laser tracker, vision system) reports, per row :math:`k`, the placement
:math:`A_k = {}^I M_T` of its target frame ``T`` in its own frame ``I``. The robot's model
predicts the platform's placement :math:`B_k = {}^B M_P` at the row's readings (the DGM of
the base geometry). With :math:`X = {}^B M_I` and :math:`Y = {}^P M_T` unknown and constant,

.. math:: X A_k = B_k Y \qquad (k = 1 \dots K),

the robot-world / hand-eye equation. :func:`hand_eye` solves it in closed form, with no
starting guess, so that any misalignment of the instrument (any rotation, any offset) and
any target offset start the fit near its solution:

1. **rotations**: :math:`R_X R_{A_k} = R_{B_k} R_Y` is linear in the entries of
   :math:`(R_X, R_Y)`; row-major, :math:`\mathrm{vec}(R_X R_A) = (I \otimes R_A^\top)\,\mathrm{vec}(R_X)`
   and :math:`\mathrm{vec}(R_B R_Y) = (R_B \otimes I)\,\mathrm{vec}(R_Y)`, so
   :math:`[\,I \otimes R_{A_k}^\top \;\; -R_{B_k} \otimes I\,]` stacked over the rows (9K, 18) has
   the pair as its null vector: the right singular vector of the smallest singular value, its
   sign fixed by :math:`\det R_X > 0`, each half projected on :math:`SO(3)` by the SVD (the
   Kabsch / Horn step: the nearest rotation in the Frobenius norm);
2. **translations**: :math:`R_X t_{A_k} + t_X = R_{B_k} t_Y + t_{B_k}` is linear in
   :math:`(t_X, t_Y)`: least squares on :math:`[\,I \;\; -R_{B_k}\,]` (3K, 6).

Both need rotations about two independent axes among the rows (else a rotation about the
one axis, and a translation along it, trade between :math:`X` and :math:`Y`): refused with
:class:`~smarpod_pin.exceptions.CalibrationError` otherwise (a second-smallest singular value
less than ten times the smallest, or a rank-deficient translation system).

The start is exact on exact data of the base geometry; on real data its error is that of the
base geometry's predictions (tens of um, mrad), which the fit then removes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..exceptions import CalibrationError
from .parameters import Placement

#: A determined rotation pair: the second-smallest singular value at least this many times the smallest.
GAP: float = 10.0


def nearest_rotation(M: NDArray) -> NDArray:
    """The rotation nearest ``M`` (3, 3) in the Frobenius norm (SVD, reflection removed)."""
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def hand_eye(RA: NDArray, tA: NDArray, RB: NDArray, tB: NDArray) -> tuple[Placement, Placement]:
    """``X = B <- I`` and ``Y = P <- T`` from ``X A_k = B_k Y`` (module docstring).

    Args:
        RA, tA: The instrument's target placements in ``I`` (K, 3, 3), (K, 3) [m].
        RB, tB: The model's platform placements in ``B`` (K, 3, 3), (K, 3) [m].

    Raises:
        CalibrationError: fewer than two rows, or rotations about fewer than two axes.
    """
    K = len(RA)
    if K < 2:
        raise CalibrationError(f"instrument registration needs at least 2 pose rows, got {K}")
    eye = np.eye(3)
    M = np.concatenate([np.hstack([np.kron(eye, RA[k].T), -np.kron(RB[k], eye)]) for k in range(K)])
    _, s, Vt = np.linalg.svd(M)
    if not (s[-2] >= GAP * s[-1] and s[-2] > 1e-12 * s[0]):
        raise CalibrationError(
            "the pose rows' rotations do not determine the instrument's registration (rotations about two "
            f"independent axes needed; singular values {s[-2]:.3g} and {s[-1]:.3g} of the rotation system "
            f"are less than {GAP:g} times apart)")
    v = Vt[-1]
    x, y = v[:9].reshape(3, 3), v[9:].reshape(3, 3)
    if np.linalg.det(x) < 0:
        x, y = -x, -y
    RX, RY = nearest_rotation(x), nearest_rotation(y)
    T = np.concatenate([np.hstack([eye, -RB[k]]) for k in range(K)])
    rhs = np.concatenate([tB[k] - RX @ tA[k] for k in range(K)])
    sv = np.linalg.svd(T, compute_uv=False)
    if sv[-1] <= 1e-9 * sv[0]:
        raise CalibrationError("the pose rows' rotations do not determine the instrument's and the target's "
                               "translations (rotations about two independent axes needed)")
    tt = np.linalg.lstsq(T, rhs, rcond=None)[0]
    return Placement.of(RX, tt[:3]), Placement.of(RY, tt[3:])
