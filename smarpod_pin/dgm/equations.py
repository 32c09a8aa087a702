r"""The DGM's closure equations in the three passive values, read from the Pinocchio model.

With the actuators fixed, leg :math:`i` is one passive slide: its rotule centre lies
on the line

.. math:: P_i(s_i) = b_i + s_i\, u_i, \qquad
          b_i = p_{0,i} + a_{r,i}\, q_{r,i} + a_{t,i}\, q_{t,i},

where :math:`p_{0,i}` is the rotule at home, :math:`a_{r,i}, a_{t,i}, u_i` the radial,
tangential and passive joint axes in ``B`` (all read from the Pinocchio model, see
:class:`~smarpod_pin.leg_maps.LegAffineMaps`) and :math:`s_i` the passive value [m]. The
platform is rigid, so the three rotules keep the mutual distances :math:`d_{ij}` of
the platform's rotule points (read from the closure anchors of the model). The DGM is
the three quadratic equations, pairs :math:`(i, j) \in \{(A,B), (B,C), (C,A)\}`,

.. math:: F_{ij}(s) = \lVert P_i(s_i) - P_j(s_j) \rVert^2 - d_{ij}^2 = 0 ,

in the three unknowns :math:`s = (s_A, s_B, s_C)`: by Bezout up to 8 solutions, the
*assembly modes* (:mod:`smarpod_pin.dgm.modes` finds them all). They are solved as the
distance errors :math:`e_{ij} = F_{ij} / (2 d_{ij})` [m] (the error of each distance to
first order), whose Jacobian has one zero per row:

.. math:: \frac{\partial e_{ij}}{\partial s_i} = \frac{v_{ij}\cdot u_i}{d_{ij}}, \quad
          \frac{\partial e_{ij}}{\partial s_j} = -\frac{v_{ij}\cdot u_j}{d_{ij}}, \quad
          v_{ij} = P_i - P_j .

:class:`DGMEquations` holds the constants (arrays, and the same values as plain floats
for the hot path) and evaluates the equations; it is immutable after construction, so
one instance serves any number of threads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import length_array, real_array, within
from ..assembly import BASE_PLATE, Assembly
from ..bounds import MAX_LENGTH
from ..exceptions import (
    ActuatorLimitError,
    ArgumentTypeError,
    InvalidInputError,
    LimitViolation,
    NonFiniteInputError,
    ShapeError,
)
from ..leg_maps import LegAffineMaps
from ..limits import LIMIT_TOL, TILT_TOL, Limits
from ..pose import Pose
from ..rotations import triangle_frame
from . import kernel_layout as lay
from .result import DGMResult, ResultFrame

#: Default stopping tolerance of the Newton solvers on the distance errors [m].
TOL: float = 1e-15
#: Default iteration cap of the Newton solvers.
MAX_ITER: int = 50
#: Pairs of legs of the three distance equations, rows of the residual.
PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (1, 2), (2, 0))
_EPS = float(np.finfo(float).eps)


class DGMEquations:
    """Closure equations in the passive values of one robot, and its input checks.

    Args:
        assembly: The Pinocchio side (closure anchors, platform frame, base plate).
        maps: The legs' affine maps (rotules at home, joint axes).
        limits: Joint travels and rotule tilt limit.

    Attributes:
        p0: Rotule centres at home (3, 3) [m] in ``B``.
        axes: Joint axes (3, 3, 3) in ``B``, ``axes[i][:, k]`` joint ``k`` of leg ``i``.
        u: Passive slide axes (3, 3) in ``B``, rows legs.
        v_platform: Platform rotule points (3, 3) [m] in the platform joint frame.
        d: Distances (3,) [m] between platform rotule points, pairs :data:`PAIRS`.
        scale: Mean of ``d`` [m], the length scale of the tolerances.
        e_home: ``E`` at home in ``B`` [m].
        passive_lower, passive_upper: Passive travel (3,) [m].
        actuator_lower, actuator_upper: Actuator travel (3, 2) [m].
        tilt_max: Rotule tilt limit [rad].
        base_top: Height of the base plate's top face in ``B`` [m].
        frame: The :class:`~smarpod_pin.dgm.result.ResultFrame` its results read.
    """

    def __init__(self, assembly: Assembly, maps: LegAffineMaps, limits: Limits) -> None:
        asm = assembly
        model = asm.model
        self.leg_names: tuple[str, ...] = tuple(leg.name for leg in asm.legs)
        self.p0 = np.array(maps.p0, dtype=float)
        self.v_home = np.array(maps.v, dtype=float)  # platform points in B at home
        self.axes = np.array(maps.axes, dtype=float)
        self.u = self.axes[:, :, 2].copy()
        # Platform points: the closure anchors on the platform joint (what Pinocchio closes).
        v = []
        for cm in asm.constraint_models:
            anchor = cm.extract()
            if anchor.joint2_id != asm.platform_joint_id:
                raise InvalidInputError("closure constraints must anchor on the platform joint")
            v.append(np.array(anchor.joint2_placement.translation))
        self.v_platform = np.array(v)
        self.d = np.array([np.linalg.norm(self.v_platform[i] - self.v_platform[j]) for i, j in PAIRS])
        self.scale = float(self.d.mean())
        jMP = model.frames[asm.platform_frame_id].placement
        self._jRP = np.array(jMP.rotation)
        self._jtP = np.array(jMP.translation)
        self._jRPf: list[float] = self._jRP.ravel().tolist()  # the same, plain floats row-major
        self._jtPf: list[float] = self._jtP.tolist()
        home = asm.home_placement
        self._hR = np.array(home.rotation)
        self.e_home = np.array(home.translation)
        self.passive_lower = np.array(limits.lower[:, 2])
        self.passive_upper = np.array(limits.upper[:, 2])
        self.actuator_lower = np.array(limits.lower[:, :2])
        self.actuator_upper = np.array(limits.upper[:, :2])
        self.tilt_max = float(limits.rotule_tilt_max)
        #: What the passive travel and the tilt limit rest on (the violations say it).
        self.limit_basis = (limits.passive_basis, limits.tilt_basis)
        self.base_top = 0.0
        cmod = asm.collision_model
        if cmod.existGeometryName(BASE_PLATE):
            go = cmod.geometryObjects[cmod.getGeometryId(BASE_PLATE)]
            half = getattr(go.geometry, "halfSide", None)
            if half is not None:
                self.base_top = float(go.placement.translation[2] + half[2])
        self._prepare()

    # -- constants in plain floats --------------------------------------------------------
    def _prepare(self) -> None:
        u = self.u
        self._p0f = self.p0.ravel().tolist()
        self._vhf = self.v_home.ravel().tolist()
        self._arf = self.axes[:, :, 0].ravel().tolist()
        self._atf = self.axes[:, :, 1].ravel().tolist()
        self._uf = u.ravel().tolist()
        self._d2 = (self.d**2).tolist()
        self._inv2d = (0.5 / self.d).tolist()
        self._uu = [float(u[i] @ u[i]) for i in range(3)]
        self._uij = [float(u[i] @ u[j]) for i, j in PAIRS]
        # The bounds every check compares with (Python path and compiled kernel alike): the
        # travels widened by LIMIT_TOL [m] and the tilt limit by TILT_TOL [rad]
        # (smarpod_pin.limits), so a value beyond its limit by at most the tolerance is within;
        # the violations report the true limits (actuator_lower, ..., tilt_max).
        self._lo = (self.actuator_lower - LIMIT_TOL).ravel().tolist()
        self._hi = (self.actuator_upper + LIMIT_TOL).ravel().tolist()
        self._plo = (self.passive_lower - LIMIT_TOL).tolist()
        self._phi = (self.passive_upper + LIMIT_TOL).tolist()
        # Feasible when R_zz >= cos(tilt_max + TILT_TOL), i.e. tilt <= tilt_max + TILT_TOL.
        self._cos_tilt = math.cos(self.tilt_max + TILT_TOL)
        self._step_floor = 8.0 * _EPS * self.scale
        # Lipschitz constant of the Newton Jacobian [1/m] (the nearest-root certificate).
        self._lipschitz = lipschitz(self)
        # Home triangle frame of the platform points (joint frame) and its centroid.
        vp = self.v_platform
        self._vf = vp.ravel().tolist()
        self._Fh = np.array(triangle_frame(vp[0], vp[1], vp[2])).reshape(3, 3)
        self._cJ = vp.mean(axis=0)
        self._jP_identity = bool(np.array_equal(self._jRP, np.eye(3)) and not self._jtP.any())
        self._home_identity = bool(np.array_equal(self._hR, np.eye(3)))
        self._hRf = self._hR.ravel().tolist()
        self._Fhf = self._Fh.ravel().tolist()
        self._cJf = self._cJ.tolist()
        self._e0f = self.e_home.tolist()
        # Rows of inv(axes[i]) giving the passive value of a rotule displacement (guesses).
        self._pinv = [np.linalg.inv(self.axes[i])[2].tolist() for i in range(3)]
        #: The constants every result reads (pose, violations): shared by all results.
        self.frame = ResultFrame(
            home_rotation=tuple(self._hRf),
            e_home=(self._e0f[0], self._e0f[1], self._e0f[2]),
            leg_names=self.leg_names,
            p0=tuple(self._p0f),
            axis_radial=tuple(self._arf),
            axis_tangential=tuple(self._atf),
            axis_passive=tuple(self._uf),
            passive_lower=tuple(self.passive_lower.tolist()),
            passive_upper=tuple(self.passive_upper.tolist()),
            cos_tilt=self._cos_tilt,
            tilt_max=self.tilt_max,
            base_top=self.base_top,
            passive_basis=self.limit_basis[0],
            tilt_basis=self.limit_basis[1],
        )

    # -- inputs ---------------------------------------------------------------------------
    def actuators(self, q_active: ArrayLike, check_travel: bool = True) -> list[float]:
        """Checked actuator values as 6 floats [m], order A radial, A tangential, B ..., C ...

        Raises:
            ShapeError: not (3, 2) or (6,).
            NonFiniteInputError: NaN or infinity (its index and value).
            ActuatorLimitError: a value out of travel by more than
                :data:`~smarpod_pin.limits.LIMIT_TOL` (every one named, with its true
                limit), if ``check_travel``.
        """
        arr = real_array("q_active", q_active, "(3, 2) or (6,) [m]")
        if arr.shape != (3, 2) and arr.shape != (6,):
            raise ShapeError("q_active", "(3, 2) or (6,) [m]", arr.shape)
        qa = arr.ravel().tolist()
        for k, x in enumerate(qa):
            if not math.isfinite(x):
                raise NonFiniteInputError(f"q_active[{k // 2}, {k % 2}]", x)
            if abs(x) > MAX_LENGTH:  # checked before any arithmetic (check_travel or not)
                within("q_active", arr.reshape(3, 2), MAX_LENGTH, "m")
        if check_travel:
            lo, hi = self._lo, self._hi
            for k, x in enumerate(qa):
                if x < lo[k] or x > hi[k]:
                    self._raise_travel(qa)
        return qa

    def _raise_travel(self, qa: list[float], sample: int | None = None) -> None:
        """Raise the :class:`ActuatorLimitError` naming each actuator beyond its widened bound.

        Compared with the bounds of :meth:`actuators` (travel -+ ``LIMIT_TOL``); each
        violation reports the value and the true limit [m].
        """
        out = []
        lo, hi = self.actuator_lower.ravel().tolist(), self.actuator_upper.ravel().tolist()
        for k, x in enumerate(qa):
            leg, joint = self.leg_names[k // 2], ("radial", "tangential")[k % 2]
            if x < self._lo[k]:
                out.append(LimitViolation(leg, joint, x, lo[k], "lower", "m"))
            elif x > self._hi[k]:
                out.append(LimitViolation(leg, joint, x, hi[k], "upper", "m"))
        raise ActuatorLimitError(out, np.array(qa).reshape(3, 2), sample)

    def actuators_batch(self, Q: ArrayLike, check_travel: bool = True) -> NDArray:
        """Checked actuator values (N, 3, 2) [m] from (N, 3, 2) or (N, 6).

        Raises:
            ShapeError, NonFiniteInputError, ActuatorLimitError: as :meth:`actuators`, with the
                first offending sample (out of travel by more than
                :data:`~smarpod_pin.limits.LIMIT_TOL`).
        """
        arr = real_array("Q", Q, "(N, 3, 2) or (N, 6) [m]")
        if arr.ndim == 2 and arr.shape[1] == 6:
            arr = arr.reshape(-1, 3, 2)
        if arr.ndim != 3 or arr.shape[1:] != (3, 2):
            raise ShapeError("Q", "(N, 3, 2) or (N, 6) [m]", arr.shape)
        if not np.isfinite(arr).all():
            n, i, j = np.argwhere(~np.isfinite(arr))[0]
            raise NonFiniteInputError(f"Q[{n}, {i}, {j}]", float(arr[n, i, j]))
        within("Q", arr, MAX_LENGTH, "m")  # checked before any arithmetic (check_travel or not)
        if check_travel:
            lo = self.actuator_lower - LIMIT_TOL  # the same floats as self._lo, self._hi
            hi = self.actuator_upper + LIMIT_TOL
            bad = np.any((arr < lo) | (arr > hi), axis=(1, 2))
            if bad.any():
                n = int(np.argmax(bad))
                self._raise_travel(arr[n].ravel().tolist(), n)
        return arr

    def lines(self, qa: Sequence[float]) -> list[float]:
        """Line origins :math:`b_i` (9 floats, row-major (3, 3)) [m] for actuators ``qa`` (6 floats)."""
        p, ar, at = self._p0f, self._arf, self._atf
        q0, q1, q2, q3, q4, q5 = qa
        return [
            p[0] + ar[0] * q0 + at[0] * q1, p[1] + ar[1] * q0 + at[1] * q1, p[2] + ar[2] * q0 + at[2] * q1,
            p[3] + ar[3] * q2 + at[3] * q3, p[4] + ar[4] * q2 + at[4] * q3, p[5] + ar[5] * q2 + at[5] * q3,
            p[6] + ar[6] * q4 + at[6] * q5, p[7] + ar[7] * q4 + at[7] * q5, p[8] + ar[8] * q4 + at[8] * q5,
        ]

    def lines_batch(self, Qa: NDArray) -> NDArray:
        """Line origins (N, 3, 3) [m] for actuators (N, 3, 2)."""
        return self.p0 + self.axes[:, :, 0] * Qa[:, :, 0:1] + self.axes[:, :, 1] * Qa[:, :, 1:2]

    def passive_of_pose(self, pose: Pose) -> tuple[float, float, float]:
        """Passive values [m] the IGM gives at ``pose`` (a guess for Newton)."""
        # The pose's rigid motion v -> R v + p (Pose.rigid_motion, in floats): with the
        # pivot c (E at home if none), p = c + t - R c ("relative") or R (t - c) + c ("fixed").
        r = pose.rotation.ravel().tolist()
        c0, c1, c2 = self._e0f if pose.pivot is None else pose.pivot
        if pose.pivot_mode == "relative":
            a0, a1, a2 = c0 + pose.x, c1 + pose.y, c2 + pose.z
            t = (
                a0 - (r[0] * c0 + r[1] * c1 + r[2] * c2),
                a1 - (r[3] * c0 + r[4] * c1 + r[5] * c2),
                a2 - (r[6] * c0 + r[7] * c1 + r[8] * c2),
            )
        else:
            a0, a1, a2 = pose.x - c0, pose.y - c1, pose.z - c2
            t = (
                r[0] * a0 + r[1] * a1 + r[2] * a2 + c0,
                r[3] * a0 + r[4] * a1 + r[5] * a2 + c1,
                r[6] * a0 + r[7] * a1 + r[8] * a2 + c2,
            )
        p0, vh = self._p0f, self._vhf
        out = []
        for i in range(3):
            x, y, z = vh[3 * i], vh[3 * i + 1], vh[3 * i + 2]
            w = self._pinv[i]  # s_i = inv(axes_i)[2] . (R v_i + p - p0_i)  (smarpod_pin.leg_maps)
            out.append(
                w[0] * (r[0] * x + r[1] * y + r[2] * z + t[0] - p0[3 * i])
                + w[1] * (r[3] * x + r[4] * y + r[5] * z + t[1] - p0[3 * i + 1])
                + w[2] * (r[6] * x + r[7] * y + r[8] * z + t[2] - p0[3 * i + 2])
            )
        return out[0], out[1], out[2]

    def guess_passive(self, guess: object) -> tuple[float, float, float]:
        """Passive values [m] from a guess: a :class:`DGMResult`, a :class:`Pose`, ``q`` (3, 3) or (3,)."""
        if isinstance(guess, DGMResult):
            j = guess.joints
            return j[2], j[5], j[8]
        if isinstance(guess, Pose):
            return self.passive_of_pose(guess)
        expected = "a DGMResult, a Pose, joint values (3, 3) [m] or passive values (3,) [m]"
        if not isinstance(guess, (list, tuple, np.ndarray)):
            raise ArgumentTypeError("guess", guess, expected)
        arr = real_array("guess", guess, "(3, 3) or (3,) [m]")
        if arr.shape not in ((3, 3), (3,)):
            raise ShapeError("guess", "(3, 3) or (3,) [m]", arr.shape)
        s = length_array("guess", arr, arr.shape, "(3, 3) or (3,) [m]")
        s = s[:, 2] if s.ndim == 2 else s
        return float(s[0]), float(s[1]), float(s[2])

    # -- equations ------------------------------------------------------------------------
    def coefficients(self, b: Sequence[float]) -> list[float]:
        r"""Per pair ``(|w|^2 - d^2, w.u_i, w.u_j)`` with :math:`w = b_i - b_j` (9 floats)."""
        u0, u1, u2, u3, u4, u5, u6, u7, u8 = self._uf
        d2 = self._d2
        b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
        w0, w1, w2 = b0 - b3, b1 - b4, b2 - b5  # (A, B)
        v0, v1, v2 = b3 - b6, b4 - b7, b5 - b8  # (B, C)
        x0, x1, x2 = b6 - b0, b7 - b1, b8 - b2  # (C, A)
        return [
            w0 * w0 + w1 * w1 + w2 * w2 - d2[0], w0 * u0 + w1 * u1 + w2 * u2, w0 * u3 + w1 * u4 + w2 * u5,
            v0 * v0 + v1 * v1 + v2 * v2 - d2[1], v0 * u3 + v1 * u4 + v2 * u5, v0 * u6 + v1 * u7 + v2 * u8,
            x0 * x0 + x1 * x1 + x2 * x2 - d2[2], x0 * u6 + x1 * u7 + x2 * u8, x0 * u0 + x1 * u1 + x2 * u2,
        ]

    def residual(self, s: Sequence[float], b: Sequence[float]) -> NDArray:
        """Distance errors :math:`e_{ij} = F_{ij}/(2 d_{ij})` (3,) [m] at passive values ``s``."""
        c = self.coefficients(b)
        uu, uij, inv2d = self._uu, self._uij, self._inv2d
        out = np.empty(3)
        for k, (i, j) in enumerate(PAIRS):
            si, sj = s[i], s[j]
            F = (
                c[3 * k] + 2.0 * (si * c[3 * k + 1] - sj * c[3 * k + 2])
                + si * si * uu[i] + sj * sj * uu[j] - 2.0 * si * sj * uij[k]
            )
            out[k] = F * inv2d[k]
        return out

    def jacobian(self, s: Sequence[float], b: Sequence[float]) -> NDArray:
        """``d e / d s`` (3, 3) at passive values ``s`` (rows pairs, columns legs)."""
        c = self.coefficients(b)
        uu, uij, inv2d = self._uu, self._uij, self._inv2d
        J = np.zeros((3, 3))
        for k, (i, j) in enumerate(PAIRS):
            J[k, i] = 2.0 * (c[3 * k + 1] + s[i] * uu[i] - s[j] * uij[k]) * inv2d[k]
            J[k, j] = 2.0 * (-c[3 * k + 2] + s[j] * uu[j] - s[i] * uij[k]) * inv2d[k]
        return J

    def rotules(self, b: Sequence[float], s: Sequence[float]) -> list[float]:
        """Rotule centres (9 floats, row-major (3, 3)) [m] in ``B`` at passive values ``s``."""
        uf = self._uf
        return [b[k] + s[k // 3] * uf[k] for k in range(9)]

    def errors_batch(self, S: NDArray, Bl: NDArray) -> NDArray:
        """Distance errors (N, 3) [m] at passive values ``S`` (N, 3) for lines ``Bl`` (N, 3, 3)."""
        P = Bl + S[:, :, None] * self.u
        out = np.empty_like(S)
        for k, (i, j) in enumerate(PAIRS):
            v = P[:, i] - P[:, j]
            out[:, k] = (np.einsum("nk,nk->n", v, v) - self._d2[k]) * self._inv2d[k]
        return out

    def jacobian_batch(self, S: NDArray, Bl: NDArray) -> NDArray:
        """``d e / d s`` (N, 3, 3)."""
        P = Bl + S[:, :, None] * self.u
        J = np.zeros((S.shape[0], 3, 3))
        for k, (i, j) in enumerate(PAIRS):
            v = P[:, i] - P[:, j]
            J[:, k, i] = 2.0 * self._inv2d[k] * (v @ self.u[i])
            J[:, k, j] = -2.0 * self._inv2d[k] * (v @ self.u[j])
        return J


def kernel_constants(dgm: DGMEquations) -> np.ndarray:
    """The constants vector ``K`` (:data:`lay.K_SIZE`,) of a robot's DGM equations.

    ``dgm``: a :class:`~smarpod_pin.dgm.equations.DGMEquations`. The limits are its
    comparison bounds, already widened by the shared tolerance
    (:data:`~smarpod_pin.limits.LIMIT_TOL`, :data:`~smarpod_pin.limits.TILT_TOL`), so the
    kernel's feasibility and travel check are those of the Python path, float for float.
    """
    K = np.zeros(lay.K_SIZE)
    d = dgm
    K[lay.K_P0 : lay.K_P0 + 9] = d._p0f
    K[lay.K_AR : lay.K_AR + 9] = d._arf
    K[lay.K_AT : lay.K_AT + 9] = d._atf
    K[lay.K_U : lay.K_U + 9] = d._uf
    K[lay.K_D2 : lay.K_D2 + 3] = d._d2
    K[lay.K_INV2D : lay.K_INV2D + 3] = d._inv2d
    K[lay.K_UU : lay.K_UU + 3] = d._uu
    K[lay.K_UIJ : lay.K_UIJ + 3] = d._uij
    K[lay.K_FLOOR] = d._step_floor
    K[lay.K_FH : lay.K_FH + 9] = d._Fhf
    K[lay.K_CJ : lay.K_CJ + 3] = d._cJf
    K[lay.K_V : lay.K_V + 9] = d._vf
    K[lay.K_PLO : lay.K_PLO + 3] = d._plo
    K[lay.K_PHI : lay.K_PHI + 3] = d._phi
    K[lay.K_COS_TILT] = d._cos_tilt
    K[lay.K_TOP] = d.base_top
    K[lay.K_HR : lay.K_HR + 9] = d._hRf
    K[lay.K_E0 : lay.K_E0 + 3] = d._e0f
    K[lay.K_JRP : lay.K_JRP + 9] = np.asarray(d._jRP).ravel()
    K[lay.K_JTP : lay.K_JTP + 3] = np.asarray(d._jtP).ravel()
    K[lay.K_LO : lay.K_LO + 6] = d._lo
    K[lay.K_HI : lay.K_HI + 6] = d._hi
    K[lay.K_JP_ID] = 1.0 if d._jP_identity else 0.0
    K[lay.K_HOME_ID] = 1.0 if d._home_identity else 0.0
    K[lay.K_LIP] = d._lipschitz
    return K


def lipschitz(dgm: DGMEquations) -> float:
    r"""Lipschitz constant :math:`L` [1/m] of the Jacobian of the distance errors.

    :math:`e_{ij}` is quadratic in :math:`(s_i, s_j)` with constant Hessian
    :math:`2 \cdot \frac{1}{2 d_{ij}} G_{ij}`, :math:`G_{ij} = \begin{pmatrix}
    u_i\cdot u_i & -u_i\cdot u_j \\ -u_i\cdot u_j & u_j\cdot u_j\end{pmatrix}`
    (positive semi-definite), so row :math:`ij` of :math:`J(s) - J(s')` has norm at most
    :math:`\lambda_{ij} \lVert s - s'\rVert` with :math:`\lambda_{ij}` the largest
    eigenvalue of that Hessian, and :math:`\lVert J(s) - J(s')\rVert_2 \le
    (\sum \lambda_{ij}^2)^{1/2} \lVert s - s'\rVert`. Rounded up by one part in 1e12.
    """
    total = 0.0
    for k, (i, j) in enumerate(((0, 1), (1, 2), (2, 0))):
        a, c, kij = dgm._uu[i], dgm._uu[j], dgm._uij[k]
        lam = 2.0 * dgm._inv2d[k] * ((a + c) / 2.0 + math.sqrt(((a - c) / 2.0) ** 2 + kij * kij))
        total += lam * lam
    return math.sqrt(total) * (1.0 + 1e-12)
