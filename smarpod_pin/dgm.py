r"""Direct geometric model (DGM): the six actuator values -> the platform pose.

Equations
---------
With the actuators fixed, leg :math:`i` is one passive slide: its rotule centre lies
on the line

.. math:: P_i(s_i) = b_i + s_i\, u_i, \qquad
          b_i = p_{0,i} + a_{r,i}\, q_{r,i} + a_{t,i}\, q_{t,i},

where :math:`p_{0,i}` is the rotule at home, :math:`a_{r,i}, a_{t,i}, u_i` the radial,
tangential and passive joint axes in ``B`` (all read from the Pinocchio model, see
:class:`~smarpod_pin.igm.LegAffineMaps`) and :math:`s_i` the passive value [m]. The
platform is rigid, so the three rotules keep the mutual distances :math:`d_{ij}` of
the platform's rotule points (read from the closure anchors of the model). The DGM is
the three quadratic equations, pairs :math:`(i, j) \in \{(A,B), (B,C), (C,A)\}`,

.. math:: F_{ij}(s) = \lVert P_i(s_i) - P_j(s_j) \rVert^2 - d_{ij}^2 = 0 ,

in the three unknowns :math:`s = (s_A, s_B, s_C)`: by Bezout up to 8 solutions, the
*assembly modes* (:mod:`smarpod_pin.dgm_modes` finds them all).

Newton (the fast path)
----------------------
Newton on :math:`e_{ij} = F_{ij} / (2 d_{ij})` [m] (the error of each distance, to
first order). The Jacobian has one zero per row,

.. math:: \frac{\partial F_{ij}}{\partial s_i} = 2\, v_{ij}\cdot u_i, \quad
          \frac{\partial F_{ij}}{\partial s_j} = -2\, v_{ij}\cdot u_j, \quad
          v_{ij} = P_i - P_j ,

and the 3 x 3 step is solved by Cramer's rule in plain floats (no array per call).
It stops when :math:`\max |e_{ij}| \le` ``tol`` (default :data:`TOL` = 1e-15 m, about
500 times the rounding floor :math:`\epsilon\,\lVert v\rVert^2 / (2d) \approx 2\cdot
10^{-18}` m of the nominal robot) or when the step is below the rounding level
:math:`8 \epsilon \ell` (``ell`` the mean :math:`d_{ij}`); a backtracking halving keeps
the merit :math:`\sum e^2` decreasing from far guesses.

Pose from the three rotules
---------------------------
The platform joint frame maps the platform points :math:`v_i` (in that frame) to the
rotules: :math:`P_i = R_J v_i + t_J`. With orthonormal triangle frames
:math:`F(a, b, c) = [e_1\ e_2\ n]`, :math:`e_1 = (b - a)/|b - a|`,
:math:`n \propto e_1 \times (c - a)`, :math:`e_2 = n \times e_1`,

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
:mod:`smarpod_pin.dgm_modes` gives what was measured over the workspace.

Feasibility
-----------
``feasible`` means: every passive value within its travel, rotule tilt
:math:`\arccos R_{zz}` at most ``rotule_tilt_max``, and every rotule centre above the
base top (:math:`z > 0` in ``B``, the base plate's top face). The actuators are
checked on input (out of travel raises
:class:`~smarpod_pin.exceptions.ActuatorLimitError`).

Speed
-----
The warm call (:meth:`DGMSolver.track`: checks, lines, Newton, placement, residual,
feasibility, mode and pose) is a few hundred float operations. When numba imports,
they run in one compiled call of :func:`smarpod_pin._dgm_kernel.track` (the same
operations in the same order, cached on disk after the first compilation), and
:meth:`DGMSolver.newton` and :meth:`DGMSolver.result` (used for every assembly mode)
call the kernel's ``newton`` and ``result``; otherwise the plain-float methods below
run. Both paths give the same results (tested to 1e-15 m; bitwise equal on the
nominal robot; ``DGMSolver(robot, kernel=False)`` forces the Python path). Results
and poses of the hot path are built without re-validating what the solver computed
itself. ``benchmarks/bench_dgm.py`` prints the figures of both paths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import rotations
from ._validate import finite_array, option
from .exceptions import (
    ActuatorLimitError,
    ConvergenceError,
    InvalidInputError,
    LimitViolation,
    NonFiniteInputError,
    ShapeError,
    SmarPodError,
)
from .pose import PIVOT_MODES, Pose

if TYPE_CHECKING:
    from types import ModuleType

    from .dgm_modes import ModeSolver

#: Default stopping tolerance of the Newton solvers on the distance errors [m].
TOL: float = 1e-15
#: Default iteration cap of the Newton solvers.
MAX_ITER: int = 50
#: Pairs of legs of the three distance equations, rows of the residual.
PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (1, 2), (2, 0))
_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class PoseOptions:
    """How a DGM result reports its pose: convention and pivot (see :class:`Pose`)."""

    convention: str = "thesis"
    pivot: tuple[float, float, float] | None = None
    pivot_mode: str = "relative"

    @classmethod
    def make(
        cls, convention: str = "thesis", pivot: ArrayLike | None = None, pivot_mode: str = "relative"
    ) -> PoseOptions:
        """Checked options (typed errors for an unknown convention, pivot mode or bad pivot)."""
        rotations.check_convention(convention)
        option("pivot_mode", pivot_mode, PIVOT_MODES)
        if pivot is None:
            return cls(convention, None, pivot_mode)
        c = finite_array("pivot", pivot, (3,), "(3,) [m]")
        return cls(convention, (float(c[0]), float(c[1]), float(c[2])), pivot_mode)


DEFAULT_POSE_OPTIONS = PoseOptions()


@dataclass(frozen=True, eq=False)
class DGMResult:
    """One solution of the direct geometric model.

    The solution is stored as floats (``joints``: the 9 joint values row-major;
    ``platform``: the 9 entries of the rotation of ``P`` in ``B`` row-major, then ``E``
    in ``B`` [m]); the arrays, the :class:`Pose` and the violations are built on first
    access (then cached), so that listing every assembly mode does not pay for poses
    nobody reads.

    Attributes:
        q: Joint values (3, 3) [m]: the given actuators, the passive column solved.
        residual: Closure residual [m]: the largest distance between a rotule centre
            and its platform point at the recovered placement.
        iterations: Newton iterations done.
        feasible: ``True`` when inside every limit (passive travel, rotule tilt,
            rotules above the base).
        mode: Assembly-mode code 0..7 (bit ``i`` set: rotule ``i`` past the platform
            centre along its slide; 0 is the robot's mode at home).
        rotation: Rotation (3, 3) of the platform frame ``P`` in ``B``.
        translation: Position of ``E`` (origin of ``P``) in ``B`` [m].
        pose: Platform pose in ``options`` (convention and pivot).
        violations: The violated limits (empty when ``feasible``).
        options: Convention and pivot of ``pose``.
    """

    residual: float
    iterations: int
    feasible: bool
    mode: int
    joints: tuple[float, ...] = field(repr=False)
    platform: tuple[float, ...] = field(repr=False)
    options: PoseOptions = field(default=DEFAULT_POSE_OPTIONS, repr=False)
    solver: DGMSolver | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return (
            f"DGMResult(pose={self.pose!r}, mode={self.mode}, feasible={self.feasible}, "
            f"residual={self.residual:.3e}, iterations={self.iterations})"
        )

    @cached_property
    def q(self) -> NDArray:
        """Joint values (3, 3) [m]."""
        return np.array(self.joints).reshape(3, 3)

    @cached_property
    def rotation(self) -> NDArray:
        """Rotation (3, 3) of ``P`` in ``B``."""
        return np.array(self.platform[:9]).reshape(3, 3)

    @cached_property
    def translation(self) -> NDArray:
        """Position (3,) of ``E`` in ``B`` [m]."""
        return np.array(self.platform[9:])

    @cached_property
    def pose(self) -> Pose:
        """Platform pose (convention and pivot of ``options``)."""
        if self.solver is None:
            raise InvalidInputError("this DGMResult has no solver to express its pose")
        return self.solver.pose_of(self.platform[:9], self.platform[9:], self.options)

    @cached_property
    def violations(self) -> tuple[LimitViolation, ...]:
        """The violated limits (empty when ``feasible``)."""
        if self.feasible or self.solver is None:
            return ()
        return self.solver.violations_of(self.q, float(self.rotation_from_home[2, 2]))

    @property
    def rotation_from_home(self) -> NDArray:
        """Rotation (3, 3) of the platform from home (the pose's :math:`R`)."""
        hR = np.eye(3) if self.solver is None else self.solver._hR
        return self.rotation @ hR.T

    @property
    def passive(self) -> NDArray:
        """Passive values (3,) [m], legs A, B, C."""
        j = self.joints
        return np.array([j[2], j[5], j[8]])

    @property
    def placement(self) -> pin.SE3:
        """SE3 of ``P`` in ``B``."""
        return pin.SE3(self.rotation.copy(), self.translation.copy())

    @property
    def folded(self) -> tuple[bool, bool, bool]:
        """Per leg: has the rotule passed the platform centre along its slide (bits of ``mode``)."""
        return (bool(self.mode & 1), bool(self.mode & 2), bool(self.mode & 4))

    @property
    def mode_name(self) -> str:
        """``"working"`` for mode 0, else the folded legs, e.g. ``"folded A+C"``."""
        legs = [n for n, f in zip("ABC", self.folded) if f]
        return "working" if not legs else "folded " + "+".join(legs)


@dataclass(frozen=True)
class DGMBatchResult:
    """Solutions of :meth:`DGMSolver.solve_batch` for N actuator vectors.

    Attributes:
        poses: Poses (N, 6) ``(x, y, z, rx, ry, rz)`` [m, rad] in ``options``.
        q: Joint values (N, 3, 3) [m].
        residual: Closure residuals (N,) [m].
        iterations: Newton iterations (N,).
        feasible: Inside every limit (N,).
        mode: Assembly-mode codes (N,).
        rotation: Rotations (N, 3, 3) of ``P`` in ``B``.
        translation: Positions (N, 3) of ``E`` in ``B`` [m].
        options: Convention and pivot of ``poses``.
    """

    poses: NDArray
    q: NDArray
    residual: NDArray
    iterations: NDArray
    feasible: NDArray
    mode: NDArray
    rotation: NDArray = field(repr=False)
    translation: NDArray = field(repr=False)
    options: PoseOptions = DEFAULT_POSE_OPTIONS

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def pose(self, n: int) -> Pose:
        """Pose of sample ``n`` as a :class:`Pose`."""
        o = self.options
        return Pose(*self.poses[n].tolist(), o.convention, o.pivot, o.pivot_mode)  # type: ignore[arg-type]


# -- trusted constructors of the hot path ------------------------------------------------
# The solver builds its results from floats it computed itself: the dataclass __init__
# (frozen: one object.__setattr__ per field) and Pose.__post_init__ (float and finite
# checks of every value, option checks, rotation matrix) are skipped. The objects are
# the same as the checked constructors give (tests/test_dgm.py compares them).
_POSE_FIELDS = ("x", "y", "z", "rx", "ry", "rz", "convention", "pivot", "pivot_mode", "_R")
_FAST_POSE = tuple(f.name for f in fields(Pose)) == _POSE_FIELDS


def _new_result(
    residual: float,
    iterations: int,
    feasible: bool,
    mode: int,
    joints: tuple[float, ...],
    platform: tuple[float, ...],
    options: PoseOptions,
    solver: DGMSolver,
) -> DGMResult:
    """``DGMResult(...)`` without the frozen dataclass's per-field ``__setattr__``."""
    r = object.__new__(DGMResult)
    r.__dict__.update(
        residual=residual, iterations=iterations, feasible=feasible, mode=mode, joints=joints,
        platform=platform, options=options, solver=solver,
    )
    return r


def _new_pose(
    x: float, y: float, z: float, rx: float, ry: float, rz: float, options: PoseOptions, R: NDArray
) -> Pose:
    """``Pose(x, ..., rz, *options)`` from floats and its rotation ``R`` (3, 3), owned by the pose.

    ``R`` must be :func:`smarpod_pin.rotations.matrix` of the angles (what
    ``Pose.__post_init__`` would compute). Falls back to the checked constructor for
    non-finite values (which raises) or if :class:`Pose` has other fields than expected.
    """
    if not _FAST_POSE or not math.isfinite(x + y + z + rx + ry + rz):
        return Pose(x, y, z, rx, ry, rz, options.convention, options.pivot, options.pivot_mode)
    p = object.__new__(Pose)
    p.__dict__.update(
        x=x, y=y, z=z, rx=rx, ry=ry, rz=rz, convention=options.convention, pivot=options.pivot,
        pivot_mode=options.pivot_mode, _R=R,
    )
    return p


def _matrix_entries(rx: float, ry: float, rz: float, convention: str) -> list[float]:
    """:func:`smarpod_pin.rotations.matrix` in floats, row-major (the same operations)."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    if convention == "thesis":
        return [
            cy * cz, -cy * sz, sy,
            cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy,
            sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy,
        ]
    return [
        cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
        sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
        -sy, cy * sx, cy * cx,
    ]


def _load_kernel(kernel: bool | None) -> ModuleType | None:
    """The compiled kernel module, or ``None`` (``kernel=False``, or numba missing and ``kernel=None``)."""
    if kernel is False:
        return None
    try:
        from . import _dgm_kernel
    except ImportError:
        if kernel:
            raise
        return None
    return _dgm_kernel


#: ConvergenceError names of the kernel's Newton failure codes.
_KERNEL_FAILURES = {3: "DGM Newton", 4: "DGM Newton (singular Jacobian)", 5: "DGM Newton (line search)"}


def _frame(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> list[float]:
    """Orthonormal frame [e1 e2 n] of triangle ``abc``, row-major 3 x 3 (columns e1, e2, n)."""
    x0, x1, x2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    y0, y1, y2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    k = 1.0 / math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * k, x1 * k, x2 * k
    n0, n1, n2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    k = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 * k, n1 * k, n2 * k
    m0, m1, m2 = n1 * x2 - n2 * x1, n2 * x0 - n0 * x2, n0 * x1 - n1 * x0
    return [x0, m0, n0, x1, m1, n1, x2, m2, n2]


def _frames_batch(a: NDArray, b: NDArray, c: NDArray) -> NDArray:
    """Vectorised :func:`_frame`: (N, 3) points -> (N, 3, 3) frames (columns e1, e2, n)."""
    x = b - a
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    n = np.cross(x, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.stack([x, np.cross(n, x), n], axis=2)


def _angles(R: Sequence[float], convention: str) -> tuple[float, float, float]:
    """:func:`smarpod_pin.rotations.angles` for one row-major rotation, in floats."""
    if convention == "thesis":
        return (
            math.atan2(-R[5], R[8]),
            math.asin(max(-1.0, min(1.0, R[2]))),
            math.atan2(-R[1], R[0]),
        )
    return (
        math.atan2(R[7], R[8]),
        math.asin(max(-1.0, min(1.0, -R[6]))),
        math.atan2(R[3], R[0]),
    )


class DGMSolver:
    """Closure equations in the passive values, their Newton solver and the pose recovery.

    Built once from a :class:`~smarpod_pin.robot.SmarPod` (everything read from its
    Pinocchio model); the hot calls use plain floats (or the compiled kernel) and
    allocate no Pinocchio data.

    Args:
        robot: The robot whose model is read.
        kernel: Use the compiled kernel (:mod:`smarpod_pin._dgm_kernel`, numba) in
            :meth:`track`, :meth:`newton` and :meth:`result`: ``None`` when numba
            imports, ``True`` always (``ImportError`` without numba), ``False`` never.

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
        uses_kernel: ``True`` when the compiled kernel is used.
    """

    def __init__(self, robot: object, kernel: bool | None = None) -> None:
        from .assembly import BASE_PLATE

        asm = robot.assembly  # type: ignore[attr-defined]
        maps = robot.maps  # type: ignore[attr-defined]
        limits = robot.limits  # type: ignore[attr-defined]
        model = asm.model
        self.leg_names: tuple[str, ...] = tuple(robot.leg_names)  # type: ignore[attr-defined]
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
        home = asm.home_placement
        self._hR = np.array(home.rotation)
        self.e_home = np.array(home.translation)
        self.passive_lower = np.array(limits.lower[:, 2])
        self.passive_upper = np.array(limits.upper[:, 2])
        self.actuator_lower = np.array(limits.lower[:, :2])
        self.actuator_upper = np.array(limits.upper[:, :2])
        self.tilt_max = float(limits.rotule_tilt_max)
        self.base_top = 0.0
        cmod = asm.collision_model
        if cmod.existGeometryName(BASE_PLATE):
            go = cmod.geometryObjects[cmod.getGeometryId(BASE_PLATE)]
            half = getattr(go.geometry, "halfSide", None)
            if half is not None:
                self.base_top = float(go.placement.translation[2] + half[2])
        self._kernel: ModuleType | None = _load_kernel(kernel)
        self._prepare()

    @property
    def uses_kernel(self) -> bool:
        """``True`` when :meth:`track`, :meth:`newton` and :meth:`result` run the compiled kernel."""
        return self._kernel is not None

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
        self._lo = self.actuator_lower.ravel().tolist()
        self._hi = self.actuator_upper.ravel().tolist()
        self._plo = self.passive_lower.tolist()
        self._phi = self.passive_upper.tolist()
        self._cos_tilt = math.cos(self.tilt_max)
        self._step_floor = 8.0 * _EPS * self.scale
        # Home triangle frame of the platform points (joint frame) and its centroid.
        vp = self.v_platform
        self._vf = vp.ravel().tolist()
        self._Fh = np.array(_frame(vp[0], vp[1], vp[2])).reshape(3, 3)
        self._cJ = vp.mean(axis=0)
        self._jP_identity = bool(np.array_equal(self._jRP, np.eye(3)) and not self._jtP.any())
        self._home_identity = bool(np.array_equal(self._hR, np.eye(3)))
        self._hRf = self._hR.ravel().tolist()
        self._Fhf = self._Fh.ravel().tolist()
        self._cJf = self._cJ.tolist()
        self._e0f = self.e_home.tolist()
        # Rows of inv(axes[i]) giving the passive value of a rotule displacement (guesses).
        self._pinv = [np.linalg.inv(self.axes[i])[2].tolist() for i in range(3)]
        # The same constants packed for the compiled kernel.
        self._K = None if self._kernel is None else self._kernel.constants(self)

    @cached_property
    def modes(self) -> ModeSolver:
        """The :class:`~smarpod_pin.dgm_modes.ModeSolver` of these equations (built on first use)."""
        from .dgm_modes import ModeSolver

        return ModeSolver(self)

    # -- inputs ---------------------------------------------------------------------------
    def actuators(self, q_active: ArrayLike, check_travel: bool = True) -> list[float]:
        """Checked actuator values as 6 floats [m], order A radial, A tangential, B ..., C ...

        Raises:
            ShapeError: not (3, 2) or (6,).
            NonFiniteInputError: NaN or infinity (its index and value).
            ActuatorLimitError: a value out of travel (every one named), if ``check_travel``.
        """
        try:
            arr = np.asarray(q_active, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError("q_active", "(3, 2) or (6,) [m]", np.shape(q_active)) from exc
        if arr.shape != (3, 2) and arr.shape != (6,):
            raise ShapeError("q_active", "(3, 2) or (6,) [m]", arr.shape)
        qa = arr.ravel().tolist()
        for k, x in enumerate(qa):
            if not math.isfinite(x):
                raise NonFiniteInputError(f"q_active[{k // 2}, {k % 2}]", x)
        if check_travel:
            lo, hi = self._lo, self._hi
            for k, x in enumerate(qa):
                if x < lo[k] or x > hi[k]:
                    self._raise_travel(qa)
        return qa

    def _raise_travel(self, qa: list[float], sample: int | None = None) -> None:
        out = []
        for k, x in enumerate(qa):
            leg, joint = self.leg_names[k // 2], ("radial", "tangential")[k % 2]
            if x < self._lo[k]:
                out.append(LimitViolation(leg, joint, x, self._lo[k], "lower", "m"))
            elif x > self._hi[k]:
                out.append(LimitViolation(leg, joint, x, self._hi[k], "upper", "m"))
        raise ActuatorLimitError(out, np.array(qa).reshape(3, 2), sample)

    def lines(self, qa: Sequence[float]) -> list[float]:
        """Line origins :math:`b_i` (9 floats, row-major (3, 3)) [m] for actuators ``qa`` (6 floats)."""
        p, ar, at = self._p0f, self._arf, self._atf
        q0, q1, q2, q3, q4, q5 = qa
        return [
            p[0] + ar[0] * q0 + at[0] * q1, p[1] + ar[1] * q0 + at[1] * q1, p[2] + ar[2] * q0 + at[2] * q1,
            p[3] + ar[3] * q2 + at[3] * q3, p[4] + ar[4] * q2 + at[4] * q3, p[5] + ar[5] * q2 + at[5] * q3,
            p[6] + ar[6] * q4 + at[6] * q5, p[7] + ar[7] * q4 + at[7] * q5, p[8] + ar[8] * q4 + at[8] * q5,
        ]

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
            w = self._pinv[i]  # s_i = inv(axes_i)[2] . (R v_i + p - p0_i)  (smarpod_pin.igm)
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
        try:
            arr = np.asarray(guess, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                "guess must be a DGMResult, a Pose, joint values (3, 3) [m] or passive values (3,) [m], "
                f"got {type(guess).__name__}"
            ) from exc
        if arr.shape not in ((3, 3), (3,)):
            raise ShapeError("guess", "(3, 3) or (3,) [m]", arr.shape)
        s = finite_array("guess", arr, arr.shape, "(3, 3) or (3,) [m]")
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

    def newton(
        self,
        b: Sequence[float],
        s: Sequence[float],
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        cf: Sequence[float] | None = None,
    ) -> tuple[float, float, float, int, float]:
        """Newton on the distance errors from passive values ``s`` [m].

        ``cf`` may pass :meth:`coefficients` of ``b`` when already computed (the
        compiled kernel recomputes them from ``b``, the same values).

        Returns:
            ``(s_A, s_B, s_C, iterations, max |e|)``.

        Raises:
            ConvergenceError: ``tol`` not reached (nor the rounding floor) in ``max_iter``
                iterations, or a singular Jacobian.
        """
        if self._kernel is not None:
            knewton = self._kernel.newton
            try:  # numba converts ints and numpy scalars itself
                x, y, z, it, err, status = knewton(self._K, *b, s[0], s[1], s[2], tol, max_iter)
            except TypeError:  # anything else float() takes (0-d arrays, ...)
                x, y, z, it, err, status = knewton(
                    self._K, *[float(v) for v in b], float(s[0]), float(s[1]), float(s[2]), float(tol),
                    int(max_iter),
                )
            if status:
                raise ConvergenceError(_KERNEL_FAILURES[status], err, tol, it)
            return x, y, z, it, err
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = self.coefficients(b) if cf is None else cf
        uA, uB, uC = self._uu
        kAB, kBC, kCA = self._uij
        iAB, iBC, iCA = self._inv2d
        floor = self._step_floor
        x, y, z = float(s[0]), float(s[1]), float(s[2])
        # The errors e_k (inlined: a local function call per evaluation costs as much).
        e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
        e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
        e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
        err = max(abs(e0), abs(e1), abs(e2))
        it = 0
        while err > tol:
            if it >= max_iter:
                raise ConvergenceError("DGM Newton", err, tol, it)
            it += 1
            # Row k: de_k/ds_i = a_k, de_k/ds_j = b_k for the pair (i, j) = PAIRS[k].
            a0 = 2.0 * (c1 + x * uA - y * kAB) * iAB
            b0 = 2.0 * (-c2 + y * uB - x * kAB) * iAB
            a1 = 2.0 * (c4 + y * uB - z * kBC) * iBC
            b1 = 2.0 * (-c5 + z * uC - y * kBC) * iBC
            a2 = 2.0 * (c7 + z * uC - x * kCA) * iCA
            b2 = 2.0 * (-c8 + x * uA - z * kCA) * iCA
            det = a0 * a1 * a2 + b0 * b1 * b2
            if det == 0.0 or not math.isfinite(det):
                raise ConvergenceError("DGM Newton (singular Jacobian)", err, tol, it)
            r0, r1, r2 = -e0, -e1, -e2
            t = r1 * a2 - b1 * r2
            dx = (r0 * a1 * a2 - b0 * t) / det
            dy = (a0 * t + r0 * b1 * b2) / det
            dz = (a0 * a1 * r2 + b0 * b2 * r1 - r0 * a1 * b2) / det
            if max(abs(dx), abs(dy), abs(dz)) <= floor:
                # The step is at the rounding level: converged as far as floats go.
                x, y, z = x + dx, y + dy, z + dz
                e0 = (c0 + 2.0 * (x * c1 - y * c2) + x * x * uA + y * y * uB - 2.0 * x * y * kAB) * iAB
                e1 = (c3 + 2.0 * (y * c4 - z * c5) + y * y * uB + z * z * uC - 2.0 * y * z * kBC) * iBC
                e2 = (c6 + 2.0 * (z * c7 - x * c8) + z * z * uC + x * x * uA - 2.0 * z * x * kCA) * iCA
                err = max(abs(e0), abs(e1), abs(e2))
                break
            merit = e0 * e0 + e1 * e1 + e2 * e2
            lam = 1.0
            for _ in range(30):
                X, Y, Z = x + lam * dx, y + lam * dy, z + lam * dz
                f0 = (c0 + 2.0 * (X * c1 - Y * c2) + X * X * uA + Y * Y * uB - 2.0 * X * Y * kAB) * iAB
                f1 = (c3 + 2.0 * (Y * c4 - Z * c5) + Y * Y * uB + Z * Z * uC - 2.0 * Y * Z * kBC) * iBC
                f2 = (c6 + 2.0 * (Z * c7 - X * c8) + Z * Z * uC + X * X * uA - 2.0 * Z * X * kCA) * iCA
                if f0 * f0 + f1 * f1 + f2 * f2 <= merit:
                    break
                lam *= 0.5
            else:
                raise ConvergenceError("DGM Newton (line search)", err, tol, it)
            x, y, z, e0, e1, e2 = X, Y, Z, f0, f1, f2
            err = max(abs(e0), abs(e1), abs(e2))
        return x, y, z, it, err

    # -- results --------------------------------------------------------------------------
    def rotules(self, b: Sequence[float], s: Sequence[float]) -> list[float]:
        """Rotule centres (9 floats, row-major (3, 3)) [m] in ``B`` at passive values ``s``."""
        uf = self._uf
        return [b[k] + s[k // 3] * uf[k] for k in range(9)]

    def result(
        self,
        qa: Sequence[float],
        b: Sequence[float],
        s: Sequence[float],
        iterations: int,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
    ) -> DGMResult:
        """DGM result at passive values ``s``: pose from the three rotules, feasibility, mode."""
        sA, sB, sC = s
        kern = self._kernel
        if kern is not None:
            out = np.empty(kern.OUT_SIZE)
            kern.result(self._K, *b, float(sA), float(sB), float(sC), out)
            o = out.tolist()
            return _new_result(
                o[21], iterations, o[23] != 0.0, int(o[24]),
                (qa[0], qa[1], sA, qa[2], qa[3], sB, qa[4], qa[5], sC), tuple(o[9:21]), options, self,
            )
        u = self._uf
        a0, a1, a2 = b[0] + sA * u[0], b[1] + sA * u[1], b[2] + sA * u[2]
        b0, b1, b2 = b[3] + sB * u[3], b[4] + sB * u[4], b[5] + sB * u[5]
        c0, c1, c2 = b[6] + sC * u[6], b[7] + sC * u[7], b[8] + sC * u[8]
        P = (a0, a1, a2, b0, b1, b2, c0, c1, c2)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = _frame((a0, a1, a2), (b0, b1, b2), (c0, c1, c2))
        h00, h01, h02, h10, h11, h12, h20, h21, h22 = self._Fhf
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
        g0, g1, g2 = self._cJf
        t0 = (a0 + b0 + c0) / 3.0 - (r00 * g0 + r01 * g1 + r02 * g2)
        t1 = (a1 + b1 + c1) / 3.0 - (r10 * g0 + r11 * g1 + r12 * g2)
        t2 = (a2 + b2 + c2) / 3.0 - (r20 * g0 + r21 * g1 + r22 * g2)
        res = 0.0
        vf = self._vf
        for i in (0, 3, 6):
            x, y, z = vf[i], vf[i + 1], vf[i + 2]
            e0 = r00 * x + r01 * y + r02 * z + t0 - P[i]
            e1 = r10 * x + r11 * y + r12 * z + t1 - P[i + 1]
            e2 = r20 * x + r21 * y + r22 * z + t2 - P[i + 2]
            sq = e0 * e0 + e1 * e1 + e2 * e2
            if sq > res:
                res = sq
        RJ = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
        return self._finish(qa, s, P, RJ, (t0, t1, t2), math.sqrt(res), iterations, options)

    def result_from_placement(
        self,
        qa: Sequence[float],
        s: Sequence[float],
        oMj: pin.SE3,
        residual: float,
        iterations: int,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
    ) -> DGMResult:
        """DGM result from a platform-joint placement found elsewhere (the projection path)."""
        b = self.lines(qa)
        P = self.rotules(b, s)
        RJ = np.asarray(oMj.rotation).ravel().tolist()
        tJ = np.asarray(oMj.translation).tolist()
        return self._finish(qa, s, P, RJ, tJ, residual, iterations, options)

    def _finish(
        self,
        qa: Sequence[float],
        s: Sequence[float],
        P: Sequence[float],
        RJ: Sequence[float],
        tJ: Sequence[float],
        residual: float,
        iterations: int,
        options: PoseOptions,
    ) -> DGMResult:
        # Platform frame P in B: oMP = oMj * jMP.
        if self._jP_identity:
            RP, tP = RJ, tJ
        else:
            RJa = np.array(RJ).reshape(3, 3)
            RP = (RJa @ self._jRP).ravel().tolist()
            tP = (RJa @ self._jtP + np.array(tJ)).tolist()
        # R_zz of the motion from home R = R_P R_h^T (the tilt).
        h = self._hRf
        Rzz = RP[6] * h[6] + RP[7] * h[7] + RP[8] * h[8]
        sA, sB, sC = s
        plo, phi, top = self._plo, self._phi, self.base_top
        feasible = (
            plo[0] <= sA <= phi[0] and plo[1] <= sB <= phi[1] and plo[2] <= sC <= phi[2]
            and Rzz >= self._cos_tilt and P[2] > top and P[5] > top and P[8] > top
        )
        # Mode code: bit i when (P_i - E) . u_i > 0.
        u = self._uf
        q0, q1, q2 = tP
        mode = (
            ((P[0] - q0) * u[0] + (P[1] - q1) * u[1] + (P[2] - q2) * u[2] > 0.0)
            + 2 * ((P[3] - q0) * u[3] + (P[4] - q1) * u[4] + (P[5] - q2) * u[5] > 0.0)
            + 4 * ((P[6] - q0) * u[6] + (P[7] - q1) * u[7] + (P[8] - q2) * u[8] > 0.0)
        )
        return _new_result(
            residual,
            iterations,
            bool(feasible),
            mode,
            (qa[0], qa[1], sA, qa[2], qa[3], sB, qa[4], qa[5], sC),
            (*RP, *tP),
            options,
            self,
        )

    def pose_of(self, RP: Sequence[float], tP: Sequence[float], options: PoseOptions) -> Pose:
        """Pose (in ``options``) of the platform at rotation ``RP`` (row-major) with ``E`` at ``tP`` [m]."""
        # Rigid motion of the platform from home: R = R_P R_h^T, p = t_P - R t_h.
        R = RP if self._home_identity else (np.array(RP).reshape(3, 3) @ self._hR.T).ravel().tolist()
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = R
        e0, e1, e2 = self._e0f
        p0 = tP[0] - (m00 * e0 + m01 * e1 + m02 * e2)
        p1 = tP[1] - (m10 * e0 + m11 * e1 + m12 * e2)
        p2 = tP[2] - (m20 * e0 + m21 * e1 + m22 * e2)
        k0, k1, k2 = self._e0f if options.pivot is None else options.pivot
        if options.pivot_mode == "relative":  # t = p - c + R c
            x = p0 - k0 + m00 * k0 + m01 * k1 + m02 * k2
            y = p1 - k1 + m10 * k0 + m11 * k1 + m12 * k2
            z = p2 - k2 + m20 * k0 + m21 * k1 + m22 * k2
        else:  # t = R^T (p - c) + c
            d0, d1, d2 = p0 - k0, p1 - k1, p2 - k2
            x = m00 * d0 + m10 * d1 + m20 * d2 + k0
            y = m01 * d0 + m11 * d1 + m21 * d2 + k1
            z = m02 * d0 + m12 * d1 + m22 * d2 + k2
        rx, ry, rz = _angles(R, options.convention)
        Rm = np.array(_matrix_entries(rx, ry, rz, options.convention)).reshape(3, 3)
        return _new_pose(x, y, z, rx, ry, rz, options, Rm)

    def violations_of(self, q: NDArray, Rzz: float) -> tuple[LimitViolation, ...]:
        """Violated limits of joint values ``q`` (3, 3) [m] with motion ``R_zz`` (passive, tilt, height)."""
        qa = q[:, :2].ravel().tolist()
        s = q[:, 2].tolist()
        P = self.rotules(self.lines(qa), s)
        viol: list[LimitViolation] = []
        names = self.leg_names
        for i in range(3):
            if s[i] < self._plo[i]:
                viol.append(LimitViolation(names[i], "passive", s[i], self._plo[i], "lower", "m"))
            elif s[i] > self._phi[i]:
                viol.append(LimitViolation(names[i], "passive", s[i], self._phi[i], "upper", "m"))
        if Rzz < self._cos_tilt:
            tilt = math.acos(max(-1.0, min(1.0, Rzz)))
            viol.append(LimitViolation("", "rotule_tilt", tilt, self.tilt_max, "upper", "rad"))
        for i in range(3):
            z = float(P[3 * i + 2])
            if z <= self.base_top:
                viol.append(LimitViolation(names[i], "rotule_height", z, self.base_top, "lower", "m"))
        return tuple(viol)

    def solve(
        self,
        q_active: ArrayLike,
        s0: Sequence[float] = (0.0, 0.0, 0.0),
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        check_travel: bool = True,
    ) -> DGMResult:
        """Newton from passive values ``s0`` [m] and the pose of the mode it reaches."""
        qa = self.actuators(q_active, check_travel)
        b = self.lines(qa)
        x, y, z, it, _ = self.newton(b, s0, tol, max_iter)
        return self.result(qa, b, (x, y, z), it, options)

    def track(
        self,
        q_active: ArrayLike,
        s0: Sequence[float] = (0.0, 0.0, 0.0),
        tol: float = TOL,
        max_iter: int = MAX_ITER,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        check_travel: bool = True,
    ) -> DGMResult | None:
        """The warm DGM: :meth:`solve` with its pose built, ``None`` when Newton fails.

        One call of the compiled kernel (:func:`smarpod_pin._dgm_kernel.track`) when
        :attr:`uses_kernel`, else :meth:`actuators`, :meth:`lines`, :meth:`newton`,
        :meth:`result` and :meth:`pose_of` in Python.

        Raises:
            ShapeError, NonFiniteInputError, ActuatorLimitError: bad actuator values
                (as :meth:`actuators`).
        """
        kern = self._kernel
        if kern is None:
            qa = self.actuators(q_active, check_travel)
            b = self.lines(qa)
            try:
                x, y, z, it, _ = self.newton(b, s0, tol, max_iter)
            except ConvergenceError:
                return None
            res = self.result(qa, b, (x, y, z), it, options)
            # One result the caller will read: build its pose now (cached_property slot).
            res.__dict__["pose"] = self.pose_of(res.platform[:9], res.platform[9:], options)
            return res
        try:
            arr = np.asarray(q_active, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or (arr.shape != (3, 2) and arr.shape != (6,)):
            self.actuators(q_active, check_travel)  # raises the ShapeError
        k = self._e0f if options.pivot is None else options.pivot
        out = np.empty(kern.OUT_SIZE)  # per call (thread safety); indices below: kern.OUT_*
        status = kern.track(
            self._K, arr.reshape(6), float(s0[0]), float(s0[1]), float(s0[2]), tol, max_iter, check_travel,
            kern.CONVENTIONS[options.convention], options.pivot_mode == "fixed", k[0], k[1], k[2], out,
        )
        if status != kern.OK:
            if status == kern.NON_FINITE or status == kern.OUT_OF_TRAVEL:
                # The same checks as actuators(), which raises the typed error with the values.
                self.actuators(q_active, check_travel)
                raise InvalidInputError(f"DGM kernel rejected q_active (status {status})")  # unreachable
            return None
        o = out.tolist()
        res = _new_result(
            o[21], int(o[22]), o[23] != 0.0, int(o[24]), tuple(o[0:9]), tuple(o[9:21]), options, self
        )
        # The pose's rotation is a view of this call's own buffer (never written again).
        R = out[31:40].reshape(3, 3)
        res.__dict__["pose"] = _new_pose(o[25], o[26], o[27], o[28], o[29], o[30], options, R)
        return res

    # -- batch ----------------------------------------------------------------------------
    def actuators_batch(self, Q: ArrayLike, check_travel: bool = True) -> NDArray:
        """Checked actuator values (N, 3, 2) [m] from (N, 3, 2) or (N, 6).

        Raises:
            ShapeError, NonFiniteInputError, ActuatorLimitError (with the first offending sample).
        """
        try:
            arr = np.asarray(Q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError("Q", "(N, 3, 2) or (N, 6) [m]", np.shape(Q)) from exc
        if arr.ndim == 2 and arr.shape[1] == 6:
            arr = arr.reshape(-1, 3, 2)
        if arr.ndim != 3 or arr.shape[1:] != (3, 2):
            raise ShapeError("Q", "(N, 3, 2) or (N, 6) [m]", arr.shape)
        if not np.isfinite(arr).all():
            n, i, j = np.argwhere(~np.isfinite(arr))[0]
            raise NonFiniteInputError(f"Q[{n}, {i}, {j}]", float(arr[n, i, j]))
        if check_travel:
            bad = np.any((arr < self.actuator_lower) | (arr > self.actuator_upper), axis=(1, 2))
            if bad.any():
                n = int(np.argmax(bad))
                self._raise_travel(arr[n].ravel().tolist(), n)
        return arr

    def lines_batch(self, Qa: NDArray) -> NDArray:
        """Line origins (N, 3, 3) [m] for actuators (N, 3, 2)."""
        return self.p0 + self.axes[:, :, 0] * Qa[:, :, 0:1] + self.axes[:, :, 1] * Qa[:, :, 1:2]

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

    def newton_batch(
        self, Bl: NDArray, S0: NDArray, tol: float = TOL, max_iter: int = MAX_ITER
    ) -> tuple[NDArray, NDArray, NDArray]:
        """Vectorised Newton from ``S0`` (N, 3) [m]: returns ``(S, iterations, converged)``.

        Same stopping rule and backtracking as :meth:`newton`, per sample.
        """
        S = np.array(S0, dtype=float, copy=True)
        n = S.shape[0]
        it = np.zeros(n, dtype=int)
        e = self.errors_batch(S, Bl)
        err = np.abs(e).max(axis=1)
        active = err > tol
        done = ~active
        for _ in range(max_iter):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            Sa, Ba, ea = S[idx], Bl[idx], e[idx]
            J = self.jacobian_batch(Sa, Ba)
            det = np.linalg.det(J)
            ok = np.isfinite(det) & (det != 0.0)
            J[~ok] = np.eye(3)
            dS = -np.linalg.solve(J, ea[:, :, None])[:, :, 0]
            merit = np.einsum("nk,nk->n", ea, ea)
            lam = np.ones(idx.size)
            trial = Sa + dS
            et = self.errors_batch(trial, Ba)
            for _ in range(30):
                worse = np.einsum("nk,nk->n", et, et) > merit
                if not worse.any():
                    break
                lam[worse] *= 0.5
                trial[worse] = Sa[worse] + lam[worse, None] * dS[worse]
                et[worse] = self.errors_batch(trial[worse], Ba[worse])
            bad = ~ok | (np.einsum("nk,nk->n", et, et) > merit)
            S[idx] = np.where(bad[:, None], Sa, trial)
            e[idx] = np.where(bad[:, None], ea, et)
            it[idx] += 1
            err_a = np.abs(e[idx]).max(axis=1)
            fin = (err_a <= tol) | ((lam == 1.0) & (np.abs(dS).max(axis=1) <= self._step_floor))
            done[idx] = fin & ~bad
            active[idx] = ~fin & ~bad
        return S, it, done

    def result_batch(
        self, Qa: NDArray, Bl: NDArray, s_pass: NDArray, iterations: NDArray, options: PoseOptions
    ) -> DGMBatchResult:
        """Vectorised :meth:`result`."""
        P = Bl + s_pass[:, :, None] * self.u  # (N, 3, 3) rotules
        Fc = _frames_batch(P[:, 0], P[:, 1], P[:, 2])
        RJ = Fc @ self._Fh.T
        tJ = P.mean(axis=1) - RJ @ self._cJ
        closure = np.einsum("nij,kj->nki", RJ, self.v_platform) + tJ[:, None, :] - P
        residual = np.linalg.norm(closure, axis=2).max(axis=1)
        RP = RJ @ self._jRP
        tP = RJ @ self._jtP + tJ
        R = RP @ self._hR.T
        p = tP - R @ self.e_home
        c = self.e_home if options.pivot is None else np.array(options.pivot)
        # relative: t = p - c + R c; fixed: t = R^T (p - c) + c.
        t = p - c + R @ c if options.pivot_mode == "relative" else np.einsum("nji,nj->ni", R, p - c) + c
        poses = np.concatenate([t, rotations.angles(R, options.convention)], axis=1)
        feasible = (
            np.all((s_pass >= self.passive_lower) & (s_pass <= self.passive_upper), axis=1)
            & (R[:, 2, 2] >= self._cos_tilt)
            & np.all(P[:, :, 2] > self.base_top, axis=1)
        )
        side = np.einsum("nik,ik->ni", P - tP[:, None, :], self.u) > 0.0
        mode = side @ np.array([1, 2, 4])
        q = np.concatenate([Qa, s_pass[:, :, None]], axis=2)
        return DGMBatchResult(
            poses=poses, q=q, residual=residual, iterations=iterations, feasible=feasible,
            mode=mode, rotation=RP, translation=tP, options=options,
        )


# -- selection of the mode: single and batch --------------------------------------------------
#: Two solutions closer than this (passive values) are the same mode [m] (as ``dgm_modes.DEDUP``).
DEDUP_SAME: float = 1e-9
#: Rules for choosing the assembly mode (see :func:`solve`).
SELECT: tuple[str, ...] = ("track", "nearest", "feasible")


def _rule(select: str | None, guess: object) -> str:
    if select is None:
        return "track" if guess is not None else "feasible"
    return option("select", select, SELECT)


def solve(
    dgm: DGMSolver,
    q_active: ArrayLike,
    guess: object = None,
    select: str | None = None,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    tol: float = TOL,
    check_travel: bool = True,
) -> DGMResult:
    """The DGM with a mode-selection rule.

    Rules (``select``; default ``"track"`` with a guess, ``"feasible"`` without):

    - ``"track"``: Newton from the guess's passive values (home ``s = 0`` without a
      guess): the mode the robot continues into from a nearby previous pose, the fast
      path. If Newton fails, falls back to ``"nearest"``.
    - ``"nearest"``: every real mode (:class:`~smarpod_pin.dgm_modes.ModeSolver`), the
      one nearest the guess in passive values (2-norm), home without a guess.
    - ``"feasible"``: every real mode, the nearest to the guess (or home) among those
      inside the limits.

    Raises:
        NoAssemblyError: no real mode. NoFeasibleAssemblyError: ``"feasible"`` and no
        mode inside the limits. ActuatorLimitError, NonFiniteInputError, ShapeError:
        bad actuator values. UnknownOptionError: unknown rule.
    """
    rule = _rule(select, guess)
    if rule == "track":
        try:
            s0 = (0.0, 0.0, 0.0) if guess is None else dgm.guess_passive(guess)
        except SmarPodError:
            dgm.actuators(q_active, check_travel)  # a bad q_active is reported first
            raise
        res = dgm.track(q_active, s0, tol, MAX_ITER, options, check_travel)
        if res is not None:
            return res
        rule = "nearest"  # Newton failed: the real mode nearest the guess
    qa = dgm.actuators(q_active, check_travel)
    s0 = (0.0, 0.0, 0.0) if guess is None else dgm.guess_passive(guess)
    from .dgm_modes import select as pick

    found = dgm.modes.solve(qa, options, tol, check_travel=False)
    return pick(found, rule, s0)


def solve_batch(
    dgm: DGMSolver,
    Q: ArrayLike,
    guess: object = None,
    warm_start: bool = False,
    select: str | None = None,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    tol: float = TOL,
    check_travel: bool = True,
) -> DGMBatchResult:
    """Vectorised DGM over actuator values ``Q`` (N, 3, 2) or (N, 6) [m].

    - ``warm_start=False``: each sample as :func:`solve` with the same ``guess`` and
      ``select``: ``"track"`` is one vectorised Newton from the guess (fallback to the
      nearest mode where it fails), ``"nearest"`` and ``"feasible"`` enumerate every
      mode of every sample at once (batched eigenvalue method).
    - ``warm_start=True`` (trajectories): sample 0 as :func:`solve`; then each sample
      takes the real mode nearest (passive values, 2-norm) to its predecessor's. All
      modes of all samples are enumerated at once and the chain of nearest-mode maps
      :math:`c_k = M_k(c_{k-1})` is composed by a parallel prefix scan (log2 N
      vectorised steps), so there is no Python loop over samples.

    Raises:
        NoAssemblyError: a sample with no real mode (its actuator values in the error).
        Same input errors as :func:`solve` (the first offending sample in the message).
    """
    rule = _rule(select, guess)
    modes = dgm.modes
    Qa = dgm.actuators_batch(Q, check_travel)
    n = Qa.shape[0]
    Bl = dgm.lines_batch(Qa)
    s0 = np.zeros(3) if guess is None else np.array(dgm.guess_passive(guess))
    if n == 0:
        return dgm.result_batch(Qa, Bl, np.zeros((0, 3)), np.zeros(0, dtype=int), options)
    if warm_start:
        first = solve(dgm, Qa[0], guess, rule, options, tol, check_travel=False)
        S_all, it_all, valid = modes.solve_batch(Bl, tol)
        _require_real(valid, Qa)
        ref = first.passive
        d0 = np.linalg.norm(np.nan_to_num(S_all[0] - ref, nan=np.inf), axis=1)
        c0 = int(np.argmin(d0))
        if not d0[c0] <= 1e3 * DEDUP_SAME:
            raise ConvergenceError(
                "DGM warm-start batch (sample 0 not among the modes)", float(d0[c0]), DEDUP_SAME, 0
            )
        # Nearest-mode maps M_k[j] = argmin_j' |S_k[j'] - S_{k-1}[j]|, composed by a scan.
        D = np.linalg.norm(S_all[1:, None, :, :] - S_all[:-1, :, None, :], axis=3)  # (N-1, 8, 8)
        T = np.empty((n, 8), dtype=int)
        T[0] = np.arange(8)
        T[1:] = np.argmin(np.nan_to_num(D, nan=np.inf), axis=2)
        step = 1
        while step < n:
            T[step:] = np.take_along_axis(T[step:], T[:-step], axis=1)
            step *= 2
        chosen = T[:, c0]
        rows = np.arange(n)
        S, it = S_all[rows, chosen], it_all[rows, chosen]
        S[0] = ref  # the exact solution of sample 0 (same mode, equal to DEDUP)
        return dgm.result_batch(Qa, Bl, S, it, options)
    if rule == "track":
        S, it, ok = dgm.newton_batch(Bl, np.broadcast_to(s0, (n, 3)), tol)
        if not ok.all():
            bad = np.flatnonzero(~ok)
            Sb, itb = _select_batch(dgm, Qa[bad], Bl[bad], "nearest", s0, tol)
            S[bad], it[bad] = Sb, itb
        return dgm.result_batch(Qa, Bl, S, it, options)
    S, it = _select_batch(dgm, Qa, Bl, rule, s0, tol)
    return dgm.result_batch(Qa, Bl, S, it, options)


def _require_real(valid: NDArray, Qa: NDArray) -> None:
    from .exceptions import NoAssemblyError

    none = ~valid.any(axis=1)
    if none.any():
        k = int(np.argmax(none))
        raise NoAssemblyError(Qa[k].copy(), f"sample {k}: the 8 complex roots are all non-real")


def _select_batch(
    dgm: DGMSolver, Qa: NDArray, Bl: NDArray, rule: str, s0: NDArray, tol: float
) -> tuple[NDArray, NDArray]:
    """Per sample, the mode nearest ``s0`` (among the feasible ones for ``"feasible"``)."""
    from .exceptions import NoFeasibleAssemblyError

    n = Qa.shape[0]
    modes = dgm.modes
    S_all, it_all, valid = modes.solve_batch(Bl, tol)
    _require_real(valid, Qa)
    dist = np.linalg.norm(np.nan_to_num(S_all - s0, nan=np.inf), axis=2)
    dist[~valid] = np.inf
    if rule == "feasible":
        rows, cols = np.nonzero(valid)
        res = dgm.result_batch(
            Qa[rows], Bl[rows], S_all[rows, cols], it_all[rows, cols], DEFAULT_POSE_OPTIONS
        )
        feas = np.zeros((n, 8), dtype=bool)
        feas[rows, cols] = res.feasible
        dist[~feas] = np.inf
        none = ~feas.any(axis=1)
        if none.any():
            k = int(np.argmax(none))
            found = modes.solve(Qa[k], tol=tol, check_travel=False)
            raise NoFeasibleAssemblyError(Qa[k].copy(), found)
    chosen = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return S_all[rows, chosen], it_all[rows, chosen]
