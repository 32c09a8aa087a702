r"""The platform from its three rotules: placement, pose, closure residual, feasibility, mode.

Pose from the three rotules
---------------------------
The platform joint frame maps the platform points :math:`v_i` (in that frame) to the
rotules: :math:`P_i = R_J v_i + t_J`. With orthonormal triangle frames
:math:`F(a, b, c) = [e_1\ e_2\ n]` (:func:`smarpod_pin.rotations.triangle_frame`),

.. math:: R_J = F(P_A, P_B, P_C)\, F(v_A, v_B, v_C)^\top, \qquad
          t_J = \bar P - R_J \bar v

(bars: centroids); the platform frame ``P`` and the :class:`~smarpod_pin.pose.Pose`
in the requested convention and pivot follow. The reported ``residual`` is the
closure residual of that placement, :math:`\max_i \lVert R_J v_i + t_J - P_i\rVert`
[m], the norm of Pinocchio's point-anchor residual.

Assembly mode label
-------------------
``mode`` is a 3-bit code: bit :math:`i` (A = 1, B = 2, C = 4) is set when rotule
:math:`i` has passed the platform centre along its slide, :math:`(P_i - E)\cdot u_i
> 0` (``E`` the platform origin). At home the robot's own mode is ``0`` (every
:math:`(P_i - E)\cdot u_i = -e\cos\alpha < 0`) and the 8 modes carry the 8 codes.
The code is a function of the solution, so reproducible, and it can only change on a
continuous motion where some :math:`(P_i - E)\cdot u_i` crosses zero;
:mod:`smarpod_pin.dgm.modes` gives what was measured over the workspace.

Feasibility
-----------
``feasible`` means: every passive value within its travel, rotule tilt
:math:`\arccos R_{zz}` at most ``rotule_tilt_max``, and every rotule centre above the
base top (:math:`z > 0` in ``B``, the base plate's top face). The actuators are
checked on input (out of travel raises
:class:`~smarpod_pin.exceptions.ActuatorLimitError`). The travels and the tilt are
judged with the tolerance every limit check shares (:mod:`smarpod_pin.limits`):

.. math:: s_{lo} - \varepsilon_q \le s \le s_{hi} + \varepsilon_q, \qquad
          R_{zz} \ge \cos(\theta_{max} + \varepsilon_\theta),

:math:`\varepsilon_q` = :data:`~smarpod_pin.limits.LIMIT_TOL` [m],
:math:`\varepsilon_\theta` = :data:`~smarpod_pin.limits.TILT_TOL` [rad] (the bounds
:class:`~smarpod_pin.dgm.equations.DGMEquations` prepares, which the compiled kernel
reads too), so a pose :meth:`Limits.check <smarpod_pin.limits.Limits.check>` accepts
has a feasible mode. The base height is a strict test (no tolerance: it is not a
travel limit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from ..rotations import triangle_frame
from .equations import DGMEquations
from .result import DGMResult, new_result


def result(
    eq: DGMEquations,
    qa: Sequence[float],
    b: Sequence[float],
    s: Sequence[float],
    iterations: int,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
) -> DGMResult:
    """DGM result at passive values ``s``: pose from the three rotules, feasibility, mode."""
    sA, sB, sC = s
    u = eq._uf
    a0, a1, a2 = b[0] + sA * u[0], b[1] + sA * u[1], b[2] + sA * u[2]
    b0, b1, b2 = b[3] + sB * u[3], b[4] + sB * u[4], b[5] + sB * u[5]
    c0, c1, c2 = b[6] + sC * u[6], b[7] + sC * u[7], b[8] + sC * u[8]
    P = (a0, a1, a2, b0, b1, b2, c0, c1, c2)
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = triangle_frame((a0, a1, a2), (b0, b1, b2), (c0, c1, c2))
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = eq._Fhf
    # R_J = Fc Fh^T (row-major), then t_J = centroid(P) - R_J centroid(v).
    r00 = f00 * h00 + f01 * h01 + f02 * h02
    r01 = f00 * h10 + f01 * h11 + f02 * h12
    r02 = f00 * h20 + f01 * h21 + f02 * h22
    r10 = f10 * h00 + f11 * h01 + f12 * h02
    r11 = f10 * h10 + f11 * h11 + f12 * h12
    r12 = f10 * h20 + f11 * h21 + f12 * h22
    r20 = f20 * h00 + f21 * h01 + f22 * h02
    r21 = f20 * h10 + f21 * h11 + f22 * h12
    r22 = f20 * h20 + f21 * h21 + f22 * h22
    g0, g1, g2 = eq._cJf
    t0 = (a0 + b0 + c0) / 3.0 - (r00 * g0 + r01 * g1 + r02 * g2)
    t1 = (a1 + b1 + c1) / 3.0 - (r10 * g0 + r11 * g1 + r12 * g2)
    t2 = (a2 + b2 + c2) / 3.0 - (r20 * g0 + r21 * g1 + r22 * g2)
    res = 0.0
    vf = eq._vf
    for i in (0, 3, 6):
        x, y, z = vf[i], vf[i + 1], vf[i + 2]
        e0 = r00 * x + r01 * y + r02 * z + t0 - P[i]
        e1 = r10 * x + r11 * y + r12 * z + t1 - P[i + 1]
        e2 = r20 * x + r21 * y + r22 * z + t2 - P[i + 2]
        sq = e0 * e0 + e1 * e1 + e2 * e2
        if sq > res:
            res = sq
    RJ = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    return finish(eq, qa, s, P, RJ, (t0, t1, t2), math.sqrt(res), iterations, options)


def result_from_placement(
    eq: DGMEquations,
    qa: Sequence[float],
    s: Sequence[float],
    oMj: pin.SE3,
    residual: float,
    iterations: int,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
) -> DGMResult:
    """DGM result from a platform-joint placement found elsewhere (the projection path)."""
    b = eq.lines(qa)
    P = eq.rotules(b, s)
    RJ = np.asarray(oMj.rotation).ravel().tolist()
    tJ = np.asarray(oMj.translation).tolist()
    return finish(eq, qa, s, P, RJ, tJ, residual, iterations, options)


def finish(
    eq: DGMEquations,
    qa: Sequence[float],
    s: Sequence[float],
    P: Sequence[float],
    RJ: Sequence[float],
    tJ: Sequence[float],
    residual: float,
    iterations: int,
    options: PoseOptions,
) -> DGMResult:
    """The result from the rotules ``P`` and the platform-joint placement ``(RJ, tJ)``."""
    # Platform frame P in B: oMP = oMj * jMP.
    if eq._jP_identity:
        RP, tP = RJ, tJ
    else:  # in plain floats, the kernel's order (``_result`` of csrc/dgm.c)
        jR, jt = eq._jRPf, eq._jtPf
        RP = [
            RJ[3 * i] * jR[j] + RJ[3 * i + 1] * jR[3 + j] + RJ[3 * i + 2] * jR[6 + j]
            for i in range(3)
            for j in range(3)
        ]
        tP = [RJ[3 * i] * jt[0] + RJ[3 * i + 1] * jt[1] + RJ[3 * i + 2] * jt[2] + tJ[i] for i in range(3)]
    # R_zz of the motion from home R = R_P R_h^T (the tilt).
    h = eq._hRf
    Rzz = RP[6] * h[6] + RP[7] * h[7] + RP[8] * h[8]
    sA, sB, sC = s
    plo, phi, top = eq._plo, eq._phi, eq.base_top  # travels widened by LIMIT_TOL, _cos_tilt by TILT_TOL
    feasible = (
        plo[0] <= sA <= phi[0] and plo[1] <= sB <= phi[1] and plo[2] <= sC <= phi[2]
        and Rzz >= eq._cos_tilt and P[2] > top and P[5] > top and P[8] > top
    )
    # Mode code: bit i when (P_i - E) . u_i > 0.
    u = eq._uf
    q0, q1, q2 = tP
    mode = (
        ((P[0] - q0) * u[0] + (P[1] - q1) * u[1] + (P[2] - q2) * u[2] > 0.0)
        + 2 * ((P[3] - q0) * u[3] + (P[4] - q1) * u[4] + (P[5] - q2) * u[5] > 0.0)
        + 4 * ((P[6] - q0) * u[6] + (P[7] - q1) * u[7] + (P[8] - q2) * u[8] > 0.0)
    )
    return new_result(
        residual,
        iterations,
        bool(feasible),
        mode,
        (qa[0], qa[1], sA, qa[2], qa[3], sB, qa[4], qa[5], sC),
        (*RP, *tP),
        options,
        eq.frame,
    )
