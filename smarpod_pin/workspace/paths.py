r"""Paths: whether a move, as the controller makes it, stays reachable all along.

The move
--------
The controller is assumed to move the platform along a straight line **in the six pose
coordinates**: from ``start`` to ``end`` (two :class:`~smarpod_pin.pose.Pose` of the same
convention and pivot), the pose at fraction :math:`s \in [0, 1]` is

.. math:: x(s) = (1 - s)\, x_0 + s\, x_1, \qquad x = (x, y, z, r_x, r_y, r_z)\ [m, rad].

(This interpolation is an assumption about the SmarAct controller, not read from it: a
controller that interpolates otherwise, e.g. along a geodesic of :math:`SO(3)`, makes
other intermediate poses.) The same machinery checks any path of rigid motions whose
point speeds it can bound; :mod:`smarpod_pin.workspace.tilt` uses it for rotations about
an axis through a pivot.

What is checked
---------------
Every pose of the path must be reachable as :meth:`PoseEvaluator.evaluate_rigid
<smarpod_pin.workspace.reachability.PoseEvaluator.evaluate_rigid>` judges it (the 18 joint
travels and the rotule tilt with their shared tolerances, every checked collision pair;
with ``min_clearance`` > 0 the scene clearance too, as
:meth:`~smarpod_pin.robot.SmarPod.reachable`), and the path must not meet a type II
singularity (:class:`SingularityCrossing`). The first pose that fails is reported with its
reasons (:class:`PathViolation`); the check stops there.

Method: conservative advancement, batched
-----------------------------------------
Why: poses sampled at a fixed count say nothing about the poses between them (a thin
obstacle, a joint that leaves its travel and comes back, a singularity crossed between two
samples go unseen), and a count fine enough everywhere is wasted far from every limit.
Bounding how fast each condition can change along the path turns two checked samples into
a proof for the whole interval between them; the joint values are exact and cheap (the
closed-form IGM, vectorised), the distances come from coal only where cheap bounds do not
suffice, so the poses are placed where the margins are small, and the check is batched
(every interval of a round at once).

Each condition is a *gap* that is positive where the condition holds, and each gap has a
bound :math:`L` on its rate of change per unit of :math:`s` along the whole path:

- **Body motion.** A platform point :math:`v` (in ``B`` at home) is at
  :math:`R(s) v + p(s)`. For the controller's move with a relative pivot :math:`c`,
  :math:`\dot x = \omega \times R (v - c) + \Delta t`, so
  :math:`|\dot x| \le |\Delta t| + \omega_{max} |v - c|`; with a fixed pivot,
  :math:`\dot x = \omega \times R (v - c + t) + R \Delta t`, and :math:`|v - c + t(s)|` is
  largest at an end. :math:`\omega = E(r)\, \Delta r` (:func:`~smarpod_pin.velocity.euler_rate_matrices`);
  the columns of :math:`E` are unit vectors of which only the first and last are not
  orthogonal (their product is :math:`\pm \sin r_y`), so
  :math:`|\omega|^2 \le |\Delta r|^2 + 2 |\Delta r_x \Delta r_z| \max_s |\sin r_y(s)|`
  (:math:`\omega_{max}`, exact for a rotation about one axis). A body of bounding sphere
  (centre :math:`v`, radius :math:`r`) moves at most at that speed with :math:`|v - c| + r`.
  Every sample and the platform move so. A leg's bodies translate with its joints: the
  rotule :math:`i` is a platform point (speed bound :math:`V_i`), the joint rates are
  :math:`\dot q_i = M_i^{-1} \dot p_i` (:mod:`smarpod_pin.leg_maps`), so
  :math:`|\dot q_{ik}| \le |m_{ik}| V_i` (:math:`m_{ik}` the row :math:`k` of :math:`M_i^{-1}`)
  and the body on joint :math:`k` (moved by :math:`\sum_{j \le k} a_j q_j`) moves at most at
  :math:`\| A_{ik} B_{ik} \|_2\, V_i`, :math:`A_{ik}` the first :math:`k + 1` columns of
  :math:`M_i` and :math:`B_{ik}` the first :math:`k + 1` rows of :math:`M_i^{-1}` (2, 2, 1 for
  the nominal legs). Bodies fixed to the base: 0.
- **Joint travels**: gap :math:`\min(q - q_{lo}, q_{hi} - q)` [m], rate :math:`|m_{ik}| V_i`;
  the q are the exact closed-form IGM at every sample (cheap, vectorised).
- **Rotule tilt**: gap :math:`\theta_{max} - \arccos R_{zz}` [rad], rate :math:`\omega_{max}`
  (the platform normal turns at :math:`|\omega|` at most).
- **Collisions**: for each checked pair, its signed distance [m] (minus ``min_clearance`` for a
  scene pair), rate the sum of the two bodies' speed bounds. Lower bounds of the
  distances (axis-aligned boxes and bounding spheres, vectorised) are used first, coal's
  exact distance (:data:`~smarpod_pin.workspace.collisions.CLEARANCE_TOLERANCE`, computed
  only where the bounds do not suffice) next.
- **Type II singularity**: :math:`\sigma_{min}(A_L)` of the Gosselin-Angeles matrix at the
  orientation (:mod:`smarpod_pin.singularity`, rotule offsets :math:`\rho_i = R (v_i - E_0)`;
  :math:`\det A_L` does not depend on the translation or the reference point).
  :math:`\sigma_{min}` is 1-Lipschitz in the matrix and :math:`|\dot \rho_i| \le \omega |\rho_i|`, so
  its rate is at most :math:`\omega_{max} \sqrt{2 \sum_i |v_i - E_0|^2} / L`.

A gap :math:`g` with rate bound :math:`L` known at two samples :math:`s_k < s_{k+1}`
satisfies :math:`g(s) \ge (g_k + g_{k+1} - L\,(s_{k+1} - s_k)) / 2` between them, so the
interval is **certified** when :math:`g_k + g_{k+1} \ge L\,\Delta s` for every gap: no
crossing, no contact, no singularity inside, by construction (a gap of :math:`d` cannot
close in a step that moves the pair's points by less than :math:`d`). The checks' own
tolerances are granted: :data:`~smarpod_pin.limits.LIMIT_TOL` [m] and
:data:`~smarpod_pin.limits.TILT_TOL` [rad] for the limits, coal's precision
:data:`~smarpod_pin.workspace.collisions.CLEARANCE_TOLERANCE` for the distances (a pair's
gap is its lower bound or coal's distance less that precision, and may come within 2e-9 m
of contact between samples unseen). Rounds evaluate, all at once (vectorised), the
points that cut each interval not yet certified (before the first failing sample) into
2 to 16 parts, from its deficit :math:`L \Delta s / (g_k + g_{k+1})`, until each is
certified or moves no body by more than ``tolerance`` (the resolution). So the step is
chosen from the motion bounds and the gaps, not from a fixed count: large far from every
limit and obstacle, small near them.

The interval holding the first failing sample (after the last safe one, :math:`a`) is
then narrowed: by conservative advancement, every gap stays positive up to
:math:`c = a + \min_j g_j(a) / L_j` (the contact itself when the bound is tight, as for a
translation toward a face), so each round adds :math:`c`, :math:`c` plus one resolution
step (which brackets a contact at :math:`c` at once), the first failing sample less one
step, and the cuts of :math:`[c, b]` in :data:`_BRACKET_SPLIT` parts, until no body
moves more than ``tolerance`` across it (and, with ``resolution``, until it is at most
that long in :math:`s`). The samples after a failing one are only judged on the limits
(the check stops at the first failure).

Guarantees
----------
- Every pose between two checked samples is certified, or lies in an interval over which
  no body moves more than ``tolerance``: a violation can go unseen only there, and only
  by less than ``tolerance / 2`` (a joint beyond its travel, a penetration or a clearance
  deficit of less than that: the first-order bound above), or by the checks' own
  tolerances (1e-12 m and rad for the limits, 2e-9 m for coal's distances). A type II
  singularity crossed between two samples changes the sign of :math:`\det A_L`
  and is reported even there (:class:`SingularityCrossing`); a touch without crossing
  is certified away, or seen where :math:`\sigma_{min} \le` :data:`SINGULAR_TOL`, except
  within an interval that moves no body more than ``tolerance``.
- The reported first violation is the first failing sample; the true first violation
  lies between the last safe sample (:attr:`PathViolation.last_safe`) and it, an
  interval across which no body moves more than ``tolerance`` [m].
- The samples' verdicts are the evaluator's (those of
  :meth:`~smarpod_pin.robot.SmarPod.reachable_batch`, with ``min_clearance``), the
  joint values the closed-form IGM's, the distances coal's.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .._validate import option, positive, real
from ..exceptions import ArgumentTypeError, InvalidInputError, LimitViolation, MismatchedPosesError
from ..limits import LIMIT_TOL, TILT_TOL
from ..pose import Pose, PoseOptions, rigid_motions
from ..singularity import gosselin_angeles
from ..velocity import length_scaled
from . import collision_shapes as shapes
from .collisions import CLEARANCE_TOLERANCE, Collision, history_free, kernel_module
from .reachability import ClearanceViolation, PoseEvaluator

#: Default resolution of a path check [m]: the largest motion of any body point between the
#: reported first violation and the true one (and across an interval left uncertified).
DEFAULT_TOLERANCE: float = 1e-6
#: Largest ``tolerance`` accepted [m] (a coarser check says little about a micropositioner).
MAX_TOLERANCE: float = 1e-3
#: A sample whose type II measure :math:`\sigma_{min}(A_L)` [-] is at most this is singular.
SINGULAR_TOL: float = 1e-9
#: Path collision modes: every checked pair, or none (limits and singularities only).
PATH_COLLISION_MODES: tuple[str, ...] = ("all", "none")
#: Parts the interval holding the first failing sample is cut into per round.
_BRACKET_SPLIT = 32
#: Most parts an uncertified interval is cut into per round.
_MAX_SPLIT = 16
#: Intervals of the first grid at most (and at least 4), one per mm of the largest motion.
_GRID_MAX = 64


# -- results --------------------------------------------------------------------------------
@dataclass(frozen=True)
class SingularityCrossing:
    """A type II singularity met by a path (a reason a path is refused).

    Attributes:
        fraction: Fraction of the path of the first sample at or past it.
        measure: The type II measure :math:`\\sigma_{min}(A_L)` [-] there (of the sample
            nearer the singularity when it is crossed between two samples).
        crossed: ``True`` when :math:`\\det A_L` changes sign between the last two samples
            (a crossing); ``False`` when the sample itself is singular
            (:math:`\\sigma_{min} \\le` :data:`SINGULAR_TOL`).
        unit: ``"-"`` (dimensionless).
    """

    fraction: float
    measure: float
    crossed: bool = True
    unit: str = "-"

    def __str__(self) -> str:
        how = "crosses" if self.crossed else "reaches"
        return (f"path {how} a type II singularity at fraction {self.fraction:.9g} "
                f"(sigma_min(A_L) = {self.measure:.3g}, dimensionless)")


PathReason = LimitViolation | Collision | ClearanceViolation | SingularityCrossing


@dataclass(frozen=True)
class PathViolation:
    """The first pose of a path that is not reachable (or meets a singularity).

    Attributes:
        fraction: Its fraction of the path, in [0, 1].
        pose: The pose there (the path's convention and pivot).
        reasons: Every reason, as :meth:`~smarpod_pin.robot.SmarPod.reachable` gives them
            (:class:`~smarpod_pin.exceptions.LimitViolation`,
            :class:`~smarpod_pin.workspace.collisions.Collision`,
            :class:`~smarpod_pin.workspace.reachability.ClearanceViolation`), and
            :class:`SingularityCrossing`.
        last_safe: Fraction of the last checked safe pose before it (``None`` when the
            path's first pose fails); no body moves more than the check's tolerance
            between the two.
    """

    fraction: float
    pose: Pose
    reasons: tuple[PathReason, ...]
    last_safe: float | None = None

    def __str__(self) -> str:
        return f"at fraction {self.fraction:.9g}: " + "; ".join(str(r) for r in self.reasons)


@dataclass(frozen=True, eq=False)
class PathCheck:
    """The check of one path (:func:`check_path`): a plain record, no solver (it pickles).

    Attributes:
        ok: ``True`` when every pose of the path is reachable and no singularity is met.
        first_violation: ``None``, or the first failing pose (:class:`PathViolation`).
        min_clearance: The smallest clearance [m] to the scene over the checked poses
            (negative: a penetration depth; ``inf`` without a scene pair).
        min_clearance_pair: Its pair ``(first, second)`` (``None`` without a scene pair).
        min_clearance_fraction: Where it occurs (``None`` without a scene pair).
        poses: The checked poses (K, 6) [m, rad], in path order, up to the first violation.
        q: Their joint values (K, 3, 3) [m].
        fractions: Their fractions (K,) in [0, 1], increasing.
        start, end: The path's ends.
        tolerance: The check's resolution [m] (module docstring).
        motion_bound: Largest motion [m] of any body point over the whole path (a bound:
            the rate bound of the fastest body, per unit of fraction).
    """

    ok: bool
    first_violation: PathViolation | None
    min_clearance: float
    min_clearance_pair: tuple[str, str] | None
    min_clearance_fraction: float | None
    poses: NDArray = field(repr=False)
    q: NDArray = field(repr=False)
    fractions: NDArray = field(repr=False)
    start: Pose = field(repr=False)
    end: Pose = field(repr=False)
    tolerance: float = DEFAULT_TOLERANCE
    motion_bound: float = 0.0

    def __bool__(self) -> bool:
        return self.ok

    @property
    def n_checked(self) -> int:
        """Number of poses checked."""
        return int(self.fractions.shape[0])

    def __str__(self) -> str:
        head = "path ok" if self.ok else f"path refused {self.first_violation}"
        clear = "" if self.min_clearance_pair is None else (
            f"; min clearance {self.min_clearance:.6g} m ({' | '.join(self.min_clearance_pair)}) "
            f"at fraction {self.min_clearance_fraction:.6g}")
        return f"{head} ({self.n_checked} poses checked{clear})"


@dataclass(frozen=True, eq=False)
class MoveChecks:
    """The checks of a sequence of moves (:func:`check_moves`): move ``k`` goes from pose ``k`` to ``k + 1``.

    Attributes:
        checks: One :class:`PathCheck` per move.
        first_failure: Index of the first failing move (``None`` when all are ok).
    """

    checks: tuple[PathCheck, ...]
    first_failure: int | None

    @property
    def ok(self) -> bool:
        """Every move is ok."""
        return self.first_failure is None

    def __bool__(self) -> bool:
        return self.ok

    def __len__(self) -> int:
        return len(self.checks)

    def __getitem__(self, k: int) -> PathCheck:
        return self.checks[k]

    @property
    def failing(self) -> PathCheck | None:
        """The first failing move's check (``None`` when all are ok)."""
        return None if self.first_failure is None else self.checks[self.first_failure]


class RigidPath(Protocol):
    """A path of rigid motions :math:`v \\mapsto R(s) v + p(s)`, :math:`s \\in [0, 1]`, with speed bounds."""

    #: Bound of the platform's angular speed :math:`|\omega|` per unit of ``s`` [rad].
    omega: float
    #: How the poses are reported.
    options: PoseOptions

    def motions(self, s: NDArray) -> tuple[NDArray, NDArray]:
        """Rotations (K, 3, 3) and translations (K, 3) [m] at fractions ``s`` (K,)."""
        ...

    def poses(self, s: NDArray) -> NDArray:
        """Pose coordinates (K, 6) [m, rad] at fractions ``s`` (K,), read in :attr:`options`."""
        ...

    def speeds(self, centres: NDArray, radii: NDArray) -> NDArray:
        """Speed bounds (M,) [m per unit s] of platform bodies: spheres (``centres`` (M, 3) in ``B`` at
        home, ``radii`` (M,)) [m]."""
        ...


def _max_abs_sin(a: float, b: float) -> float:
    """:math:`\\max |\\sin|` over the interval between ``a`` and ``b`` [rad]."""
    lo, hi = min(a, b), max(a, b)
    k = math.ceil((lo - math.pi / 2) / math.pi)  # first pi/2 + k pi at or above lo
    if math.pi / 2 + k * math.pi <= hi:
        return 1.0
    return max(abs(math.sin(a)), abs(math.sin(b)))


@dataclass(frozen=True, eq=False)
class LinearMove:
    """The controller's move: the six pose coordinates interpolated linearly (module docstring).

    Args:
        start, end: Pose coordinates (6,) [m, rad] of the ends.
        options: Their convention and pivot.
        e_home: ``E`` at home in ``B`` (3,) [m] (the default pivot).
    """

    start: NDArray
    end: NDArray
    options: PoseOptions
    e_home: NDArray

    @property
    def omega(self) -> float:
        """Bound of :math:`|\\omega|` [rad per unit s] (module docstring):
        :math:`\\sqrt{|\\Delta r|^2 + 2 |\\Delta r_x \\Delta r_z| \\max |\\sin r_y|}`."""
        d = self.end[3:] - self.start[3:]
        s = _max_abs_sin(float(self.start[4]), float(self.end[4]))
        return math.sqrt(float(d @ d) + 2.0 * abs(float(d[0] * d[2])) * s)

    def poses(self, s: NDArray) -> NDArray:
        """:math:`(1 - s) x_0 + s x_1` (K, 6): the ends exactly at 0 and 1."""
        s = np.asarray(s, dtype=float)[:, None]
        return (1.0 - s) * self.start + s * self.end

    def motions(self, s: NDArray) -> tuple[NDArray, NDArray]:
        return rigid_motions(self.poses(s), self.e_home, self.options)

    def speeds(self, centres: NDArray, radii: NDArray) -> NDArray:
        c = self.options.pivot_point(self.e_home)
        dt = float(np.linalg.norm(self.end[:3] - self.start[:3]))
        u = centres - c
        if self.options.pivot_mode == "relative":
            arm = np.linalg.norm(u, axis=1)
        else:
            arm = np.maximum(np.linalg.norm(u + self.start[:3], axis=1),
                             np.linalg.norm(u + self.end[:3], axis=1))
        return dt + self.omega * (arm + radii)


# -- the checker ------------------------------------------------------------------------------
@dataclass
class _Samples:
    """The checked samples of one path, sorted by fraction (arrays with a leading axis K)."""

    s: NDArray
    R: NDArray
    p: NDArray
    q: NDArray
    q_pin: NDArray
    ok: NDArray  # the evaluator's verdict (and the clearance asked for)
    joint_gap: NDArray  # (K, 9) [m]
    tilt_gap: NDArray  # (K,) [rad]
    sigma: NDArray  # (K,) [-]
    det_sign: NDArray  # (K,)
    lower: NDArray  # (K, P) lower bounds of the pairs' gaps [m]
    exact: NDArray  # (K, P) coal's gaps [m], nan where not computed
    clearance: NDArray  # (K,) [m]
    clearance_pair: NDArray  # (K,)

    def merged(self, other: _Samples) -> _Samples:
        cat = {k: np.concatenate([getattr(self, k), getattr(other, k)]) for k in self.__dataclass_fields__}
        order = np.argsort(cat["s"], kind="stable")
        return _Samples(**{k: v[order] for k, v in cat.items()})


@dataclass(frozen=True)
class _Rates:
    """Rate bounds of a path's gaps, per unit of fraction."""

    joints: NDArray  # (9,) [m]
    tilt: float  # [rad]
    sigma: float  # [-]
    pairs: NDArray  # (P,) [m]
    motion: float  # the fastest body [m]


class PathChecker:
    """Checks paths of rigid motions against every limit, the collision pairs and singularities.

    Built from a robot's parts (``SmarPod.path_checker`` builds it): its pose evaluator
    (maps, limits, home, collision checker) and the characteristic length of the type II
    measure. It reads the bodies' bounding spheres at home and the legs' maps once; it
    keeps one Pinocchio ``Data`` and ``GeometryData`` per thread for coal's distances (all
    pairs to :data:`~smarpod_pin.workspace.collisions.CLEARANCE_TOLERANCE`), so it can be
    shared by threads, and it pickles (the datas are rebuilt where it lands).

    Args:
        evaluator: The robot's :class:`~smarpod_pin.workspace.reachability.PoseEvaluator`.
        length: Characteristic length ``L`` [m] of the type II measure (the rotule circumradius).
    """

    def __init__(self, evaluator: PoseEvaluator, length: float) -> None:
        if not isinstance(evaluator, PoseEvaluator):
            raise ArgumentTypeError("evaluator", evaluator, "a PoseEvaluator (robot.pose_evaluator)")
        self.evaluator = evaluator
        self.length = positive("length", length, "m")
        ck = evaluator.checker
        self.checker = ck
        maps = evaluator.maps
        self.E0 = evaluator.home_position
        model, gm = ck.model, ck.geometry_model
        # joints of the model -> (leg, joint) or the platform
        where: dict[int, tuple[int, int]] = {}
        for j in range(1, model.njoints):
            iq = model.joints[j].idx_q
            hit = np.argwhere(evaluator.leg_idx_q == iq)
            if hit.size:
                where[j] = (int(hit[0, 0]), int(hit[0, 1]))
            elif iq == evaluator.platform_idx_q:
                where[j] = (-1, -1)
        # bounding spheres at home, in B [m]
        home = np.zeros((1, 3))
        q_home = evaluator.configurations(maps.joints(np.eye(3), home[0])[None], np.eye(3)[None], home)[0]
        data, gdata = model.createData(), pin.GeometryData(gm)
        pin.updateGeometryPlacements(model, data, gm, gdata, q_home)
        G = gm.ngeoms
        self.centres = np.empty((G, 3))
        self.radii = np.empty(G)
        self.kind = np.zeros(G, dtype=np.int64)  # 0 fixed, 1 platform, 2 leg
        self.leg = np.full((G, 2), -1, dtype=np.int64)
        for g, go in enumerate(gm.geometryObjects):
            geo = go.geometry
            geo.computeLocalAABB()
            self.centres[g] = gdata.oMg[g].act(np.asarray(geo.aabb_center, dtype=float))
            self.radii[g] = float(geo.aabb_radius)
            loc = where.get(int(go.parentJoint))
            if loc is None:
                if go.parentJoint != 0:  # pragma: no cover - the assembly has legs and a platform only
                    raise NotImplementedError(f"no speed bound for {go.name!r} on joint {go.parentJoint}")
                continue
            if loc == (-1, -1):
                self.kind[g] = 1
            else:
                self.kind[g] = 2
                self.leg[g] = loc
        # legs: the joint rates and the stages' speeds per unit rotule speed
        M, Minv = maps.axes, maps.axes_inv
        self.rate_factor = np.linalg.norm(Minv, axis=2)  # (3, 3): |m_ik|
        self.stage_factor = np.array([[np.linalg.norm(M[i][:, : k + 1] @ Minv[i][: k + 1, :], 2)
                                       for k in range(3)] for i in range(3)])
        self.rotules = np.array(maps.v, dtype=float)
        arm = np.linalg.norm(self.rotules - self.E0, axis=1)
        self.sigma_factor = math.sqrt(2.0 * float(arm @ arm)) / self.length
        # pairs
        pairs = gm.collisionPairs
        self.pair_first = np.array([int(cp.first) for cp in pairs], dtype=np.int64)
        self.pair_second = np.array([int(cp.second) for cp in pairs], dtype=np.int64)
        self.scene_pair = np.zeros(len(pairs), dtype=bool)
        self.scene_pair[list(ck.scene_pairs)] = True
        self._local = threading.local()

    # -- pickling: the per-thread datas are rebuilt where the checker lands -----------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_local"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    def _datas(self) -> tuple[pin.Data, pin.GeometryData]:
        loc = self._local
        if not hasattr(loc, "data"):
            gm = self.checker.geometry_model
            gdata = history_free(pin.GeometryData(gm))  # answers independent of the calls before
            for req in gdata.distanceRequests:
                req.gjk_tolerance = CLEARANCE_TOLERANCE
                req.epa_tolerance = CLEARANCE_TOLERANCE
            loc.data, loc.gdata = self.checker.model.createData(), gdata
        return loc.data, loc.gdata

    @property
    def n_pairs(self) -> int:
        """Number of checked collision pairs."""
        return int(self.pair_first.shape[0])

    # -- rate bounds -------------------------------------------------------------------------
    def rates(self, path: RigidPath) -> _Rates:
        """Rate bounds of every gap along ``path``, per unit of fraction (module docstring)."""
        speed = np.zeros(self.centres.shape[0])
        plat = self.kind == 1
        if plat.any():
            speed[plat] = path.speeds(self.centres[plat], self.radii[plat])
        V = path.speeds(self.rotules, np.zeros(3))  # the rotules' speeds (3,)
        legs = np.flatnonzero(self.kind == 2)
        speed[legs] = self.stage_factor[self.leg[legs, 0], self.leg[legs, 1]] * V[self.leg[legs, 0]]
        joints = (self.rate_factor * V[:, None]).ravel()
        pairs = speed[self.pair_first] + speed[self.pair_second]
        motion = float(max(speed.max(initial=0.0), joints.max(initial=0.0), V.max(initial=0.0)))
        return _Rates(joints, path.omega, path.omega * self.sigma_factor, pairs, motion)

    # -- samples ----------------------------------------------------------------------------
    def _type_ii(self, R: NDArray) -> tuple[NDArray, NDArray]:
        """:math:`\\sigma_{min}(A_L)` (K,) and the sign of :math:`\\det A_L` (K,) at rotations ``R``."""
        rho = np.einsum("nij,kj->nki", R, self.rotules - self.E0)
        A = length_scaled(gosselin_angeles(self.evaluator.maps, rho)[0], self.length)
        return np.linalg.svd(A, compute_uv=False)[:, -1], np.sign(np.linalg.det(A))

    def _lower_bounds(self, q_pin: NDArray) -> NDArray:
        """Lower bounds (K, P) [m] of the pairs' signed distances: axis-aligned boxes and bounding spheres.

        The shapes lie in both, so a penetration is at most theirs: bounds of the signed
        distance (negative too), less the precision of coal's distances.
        """
        tb = self.checker.tables
        n, P = q_pin.shape[0], self.n_pairs
        if tb is None or P == 0:
            return np.full((n, P), -np.inf)
        return shapes.distance_lower_bounds(q_pin, tb, tb.pair_first, tb.pair_second, CLEARANCE_TOLERANCE)

    def _exact(self, q_pin: NDArray, pairs: NDArray) -> NDArray:
        """Coal's signed distances [m] of ``pairs`` at one configuration ``q_pin`` (nq,)."""
        data, gdata = self._datas()
        gm = self.checker.geometry_model
        pin.updateGeometryPlacements(self.checker.model, data, gm, gdata, q_pin)
        return np.array([pin.computeDistance(gm, gdata, int(k)).min_distance for k in pairs])

    def _evaluate(
        self, path: RigidPath, s: NDArray, collisions: str, min_clearance: float, cut: float = math.inf
    ) -> _Samples:
        """The samples at fractions ``s`` (K,), increasing.

        Limits and the type II measure everywhere; collisions, clearances and the pairs'
        bounds only before ``cut`` and the first sample out of the limits: a sample after a
        failing one is never used (the check stops at the first), it is marked failing.
        """
        ev = self.evaluator
        R, p = path.motions(s)
        res = ev.evaluate_rigid(R, p, "none", 0.0)  # the limits: cheap, every sample
        n, P = s.shape[0], self.n_pairs if collisions == "all" else 0
        bad = np.flatnonzero(~res.ok)
        if bad.size:
            cut = min(cut, float(s[bad[0]]))
        ok = res.ok & (s < cut)
        q_pin = ev.configurations(res.q, R, p)
        clear, pair = np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
        lower = np.full((n, P), np.inf)
        rows = np.flatnonzero(ok)
        if collisions == "all" and rows.size:
            ok[rows] = ev.evaluate_rigid(R[rows], p[rows], "all", 0.0).ok
            if self.checker.scene_pairs:
                clear[rows], pair[rows] = self.checker.clearance_batch(q_pin[rows])
                if min_clearance > 0.0:
                    ok[rows] &= ~(clear[rows] < min_clearance)
            lower[rows] = self._lower_bounds(q_pin[rows])
        lim = ev.limits
        gap = np.minimum(res.q - lim.lower, lim.upper - res.q).reshape(n, 9)
        sigma, sign = self._type_ii(R)
        return _Samples(
            s=s, R=R, p=p, q=res.q, q_pin=q_pin, ok=ok, joint_gap=gap,
            tilt_gap=lim.rotule_tilt_max - res.tilt, sigma=sigma, det_sign=sign, lower=lower,
            exact=np.full(lower.shape, np.nan), clearance=clear, clearance_pair=pair,
        )

    def reasons(self, path: RigidPath, S: _Samples, k: int, collisions: str, min_clearance: float,
                crossed: bool) -> tuple[PathReason, ...]:
        """Every reason why sample ``k`` of ``S`` fails."""
        ev = self.evaluator
        res = ev.evaluate_rigid(S.R[k : k + 1], S.p[k : k + 1], collisions, 0.0)
        if min_clearance > 0.0 and collisions == "all" and self.checker.scene_pairs:
            res = replace(res, clearance=S.clearance[k : k + 1].copy(),
                          clearance_pair=S.clearance_pair[k : k + 1].copy(), min_clearance=min_clearance)
        out: list[PathReason] = list(res.reasons(0).reasons)
        if crossed:
            out.append(SingularityCrossing(float(S.s[k]), float(min(S.sigma[k - 1], S.sigma[k])), True))
        elif S.sigma[k] <= SINGULAR_TOL:
            out.append(SingularityCrossing(float(S.s[k]), float(S.sigma[k]), False))
        return tuple(out)

    # -- the scan ----------------------------------------------------------------------------
    def scan(
        self,
        path: RigidPath,
        min_clearance: float = 0.0,
        tolerance: float = DEFAULT_TOLERANCE,
        collisions: str = "all",
        resolution: float = 0.0,
    ) -> tuple[_Samples, int | None, bool, _Rates]:
        """Samples of ``path`` up to its first failing one (module docstring).

        ``resolution``: the interval holding the first failing sample is also cut until it is
        at most this long in fraction. Returns the samples (sorted, up to the first failing
        one included), its index (``None``: none fails), whether it fails by a singularity
        crossed from its predecessor, and the rate bounds.
        """
        option("collisions", collisions, PATH_COLLISION_MODES)
        if collisions == "all" and self.checker.tables is not None:
            kernel_module()  # the compiled collision kernel for the rounds' small batches (once)
        rates = self.rates(path)
        margin = np.where(self.scene_pair, min_clearance, 0.0) if collisions == "all" else np.zeros(0)
        pair_rates = rates.pairs if collisions == "all" else np.zeros(0)
        V = rates.motion
        n0 = int(min(_GRID_MAX, max(4, math.ceil(V / 1e-3)))) if V > 0.0 else 1
        S = self._evaluate(path, np.linspace(0.0, 1.0, n0 + 1), collisions, min_clearance)
        while True:
            K = S.s.shape[0]
            cross = np.zeros(K, dtype=bool)
            cross[1:] = S.det_sign[1:] != S.det_sign[:-1]
            bad = ~S.ok | (S.sigma <= SINGULAR_TOL) | cross
            hits = np.flatnonzero(bad)
            f = int(hits[0]) if hits.size else None
            n_safe = (K - 1) if f is None else max(f - 1, 0)  # intervals 0..n_safe-1 between safe samples
            ds = np.diff(S.s[: n_safe + 1])
            todo = np.zeros(0, dtype=np.int64)
            parts = np.zeros(0, dtype=np.int64)
            if n_safe:
                todo, parts = self._uncertified(S, n_safe, ds, rates, margin, pair_rates, tolerance)
            new = [a + w * np.arange(1, k) / k for a, w, k in zip(S.s[todo], ds[todo], parts)]
            if f is not None and f > 0:
                new.append(self._bracket(S, f, rates, margin, pair_rates, tolerance, resolution))
            cut = 1.0 if f is None else float(S.s[f])  # nothing after the first failing sample
            new = np.concatenate([np.zeros(0), *new])
            new = np.setdiff1d(new[(new > 0.0) & (new < cut)], S.s)  # none below the float resolution
            if new.size == 0:
                end = K if f is None else f + 1
                keep = _Samples(**{k: getattr(S, k)[:end] for k in S.__dataclass_fields__})
                return keep, f, bool(f is not None and cross[f]), rates
            S = S.merged(self._evaluate(path, new, collisions, min_clearance, cut))

    def _bracket(
        self, S: _Samples, f: int, rates: _Rates, margin: NDArray, pair_rates: NDArray, tolerance: float,
        resolution: float,
    ) -> NDArray:
        """New samples in the interval of the first failing sample ``f`` (none once it is short enough).

        From the last safe sample ``a``, every gap :math:`g_j` stays positive up to
        :math:`a + \\min_j g_j(a) / L_j` (conservative advancement): that point ``c`` (the
        contact itself when a bound is tight, as for a translation), ``c`` plus a step of the
        resolution (so a contact at ``c`` is bracketed at once), and the cuts of ``[c, f]`` in
        :data:`_BRACKET_SPLIT` parts.
        """
        a, b = float(S.s[f - 1]), float(S.s[f])
        V = rates.motion
        step = tolerance / V if V > 0.0 else math.inf
        if resolution > 0.0:
            step = min(step, resolution)
        if b - a <= step:
            return np.zeros(0)
        k = f - 1

        def reach(gap: NDArray, rate: NDArray) -> float:
            """How far (in fraction) the gaps stay positive: 0 if one is closed, inf if none moves."""
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.maximum(gap, 0.0) / rate
            return float(np.min(np.where(np.isnan(r), np.inf, r), initial=np.inf))

        adv = min(reach(S.joint_gap[k], rates.joints), reach(S.tilt_gap[k : k + 1], np.array([rates.tilt])),
                  reach(S.sigma[k : k + 1], np.array([rates.sigma])), b - a)
        if pair_rates.size and adv > 0.0:
            def pair_gap() -> NDArray:
                return np.where(np.isnan(S.exact[k]), S.lower[k], S.exact[k] - CLEARANCE_TOLERANCE) - margin

            with np.errstate(divide="ignore", invalid="ignore"):
                js = np.flatnonzero((pair_gap() < adv * pair_rates) & np.isnan(S.exact[k]))
            if js.size:  # coal's distances where the bounds would stop the advancement short
                S.exact[k, js] = self._exact(S.q_pin[k], js)
            adv = min(adv, reach(pair_gap(), pair_rates))
        c = a + adv if 0.0 < adv < b - a else a
        cuts = c + (b - c) * np.arange(1, _BRACKET_SPLIT) / _BRACKET_SPLIT
        return np.concatenate([[c, c + 0.9 * step, b - 0.9 * step], cuts])

    def _uncertified(
        self, S: _Samples, n: int, ds: NDArray, rates: _Rates, margin: NDArray, pair_rates: NDArray,
        tolerance: float,
    ) -> tuple[NDArray, NDArray]:
        """Intervals ``i < n`` (between safe samples ``i``, ``i + 1``) not certified, and their parts."""
        a, b = slice(0, n), slice(1, n + 1)
        floor = rates.motion * ds <= tolerance
        need = [
            (S.joint_gap[a] + S.joint_gap[b] + 2.0 * LIMIT_TOL, rates.joints[None, :] * ds[:, None]),
            ((S.tilt_gap[a] + S.tilt_gap[b] + 2.0 * TILT_TOL)[:, None], (rates.tilt * ds)[:, None]),
            ((S.sigma[a] + S.sigma[b])[:, None], (rates.sigma * ds)[:, None]),
        ]
        short = np.ones(n, dtype=bool)
        for have, want in need:
            short &= (have >= want).all(axis=1)
        if pair_rates.size:
            want = pair_rates[None, :] * ds[:, None]

            def pair_gaps() -> NDArray:  # lower bounds, and coal's distances to its precision
                g = np.where(np.isnan(S.exact), S.lower, S.exact - CLEARANCE_TOLERANCE) - margin
                return g[a] + g[b] + 2.0 * CLEARANCE_TOLERANCE

            have = pair_gaps()
            fail = (have < want) & (short & ~floor)[:, None]
            if fail.any():  # coal's distances where the bounds do not suffice
                rows, cols = np.nonzero(fail)
                for k in np.unique(np.concatenate([rows, rows + 1])):
                    js = np.unique(np.concatenate([cols[rows == k], cols[rows == k - 1]]))
                    js = js[np.isnan(S.exact[k, js])]
                    if js.size:
                        S.exact[k, js] = self._exact(S.q_pin[k], js)
                have = pair_gaps()
            need.append((have, want))
            short &= (have >= want).all(axis=1)
        todo = np.flatnonzero(~(floor | short))
        if todo.size == 0:
            return todo, todo
        ratio = np.ones(todo.size)
        for have, want in need:
            h, w = have[todo], want[todo]
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(h >= w, 1.0, w / np.maximum(h, 1e-300))
            ratio = np.maximum(ratio, np.where(np.isfinite(r), r, np.inf).max(axis=1))
        to_floor = np.maximum(2.0, np.ceil(rates.motion * ds[todo] / tolerance))
        parts = np.minimum(np.minimum(np.ceil(ratio), _MAX_SPLIT), to_floor)
        return todo, np.maximum(parts, 2).astype(np.int64)

    # -- a checked path ----------------------------------------------------------------------
    def check(
        self,
        path: RigidPath,
        start: Pose,
        end: Pose,
        min_clearance: float = 0.0,
        tolerance: float = DEFAULT_TOLERANCE,
        collisions: str = "all",
        resolution: float = 0.0,
    ) -> PathCheck:
        """The :class:`PathCheck` of ``path`` (its ends ``start``, ``end`` for the record)."""
        S, f, crossed, rates = self.scan(path, min_clearance, tolerance, collisions, resolution)
        poses = path.poses(S.s)
        opts = path.options
        violation = None
        if f is not None:
            why = self.reasons(path, S, f, collisions, min_clearance, crossed)
            pose = Pose.from_array(poses[f], convention=opts.convention, pivot=opts.pivot,
                                   pivot_mode=opts.pivot_mode)
            violation = PathViolation(float(S.s[f]), pose, why, float(S.s[f - 1]) if f > 0 else None)
        best, pair, where = float("inf"), None, None
        if np.isfinite(S.clearance).any():
            k = int(np.argmin(S.clearance))
            best, where = float(S.clearance[k]), float(S.s[k])
            pair = self.checker.pair_names[int(S.clearance_pair[k])]
        return PathCheck(
            ok=f is None, first_violation=violation, min_clearance=best, min_clearance_pair=pair,
            min_clearance_fraction=where, poses=poses, q=S.q.copy(), fractions=S.s.copy(), start=start,
            end=end, tolerance=tolerance, motion_bound=rates.motion,
        )


# -- inputs and the public functions ----------------------------------------------------------
def check_tolerance(tolerance: Any) -> float:
    """``tolerance`` [m] in (0, :data:`MAX_TOLERANCE`]."""
    return positive("tolerance", tolerance, "m", hi=MAX_TOLERANCE)


def check_margin(min_clearance: Any) -> float:
    """``min_clearance`` [m] in [0, 1]."""
    return real("min_clearance", min_clearance, "m", lo=0.0, hi=1.0)


def _pose(name: str, pose: Any) -> Pose:
    if not isinstance(pose, Pose):
        raise ArgumentTypeError(name, pose, "a smarpod_pin.Pose (Pose.from_array(values) builds one)")
    return pose


def same_options(a: Pose, b: Pose, where: str = "start and end") -> PoseOptions:
    """The common options of ``a`` and ``b``, or :class:`MismatchedPosesError`."""
    for name in ("convention", "pivot", "pivot_mode"):
        if getattr(a, name) != getattr(b, name):
            raise MismatchedPosesError(name, getattr(a, name), getattr(b, name), where)
    return a.options


def check_path(
    checker: PathChecker,
    start: Pose,
    end: Pose,
    *,
    min_clearance: float = 0.0,
    tolerance: float = DEFAULT_TOLERANCE,
    collisions: str = "all",
) -> PathCheck:
    """Check the controller's move from ``start`` to ``end`` (linear in the six pose coordinates).

    Args:
        checker: The robot's :class:`PathChecker`.
        start, end: The ends (:class:`~smarpod_pin.pose.Pose`, same convention, pivot and pivot mode).
        min_clearance: Clearance [m] to the scene required all along (0: contacts only).
        tolerance: Resolution [m] (module docstring), in (0, :data:`MAX_TOLERANCE`].
        collisions: ``"all"`` or ``"none"`` (limits and singularities only).

    Raises:
        ArgumentTypeError: an end that is not a ``Pose``.
        MismatchedPosesError: the ends differ in convention, pivot or pivot mode.
        OutOfRangeError, NonFiniteInputError: a bad ``tolerance`` or ``min_clearance``.
    """
    a, b = _pose("start", start), _pose("end", end)
    opts = same_options(a, b)
    tol, margin = check_tolerance(tolerance), check_margin(min_clearance)
    option("collisions", collisions, PATH_COLLISION_MODES)
    path = LinearMove(a.as_array(), b.as_array(), opts, checker.E0)
    return checker.check(path, a, b, margin, tol, collisions)


def check_moves(
    checker: PathChecker,
    poses: Sequence[Pose],
    *,
    min_clearance: float = 0.0,
    tolerance: float = DEFAULT_TOLERANCE,
    collisions: str = "all",
    stop_at_first: bool = False,
) -> MoveChecks:
    """Check the moves between consecutive ``poses`` (a sequence of at least two :class:`Pose`).

    Every move is checked (``stop_at_first``: none after the first failing one); arguments
    as :func:`check_path`. Returns a :class:`MoveChecks`.

    Raises:
        ArgumentTypeError: ``poses`` is not a sequence of ``Pose``.
        InvalidInputError: fewer than two poses.
        MismatchedPosesError: two poses differ in convention, pivot or pivot mode.
    """
    if isinstance(poses, (str, bytes, Pose)) or not isinstance(poses, Sequence):
        raise ArgumentTypeError("poses", poses, "a sequence (list, tuple) of at least two smarpod_pin.Pose")
    seq = [_pose(f"poses[{k}]", p) for k, p in enumerate(poses)]
    if len(seq) < 2:
        raise InvalidInputError(f"poses must hold at least two poses (one move), got {len(seq)}")
    for k in range(len(seq) - 1):
        same_options(seq[k], seq[k + 1], f"poses[{k}] and poses[{k + 1}]")
    tol, margin = check_tolerance(tolerance), check_margin(min_clearance)
    option("collisions", collisions, PATH_COLLISION_MODES)
    out: list[PathCheck] = []
    first = None
    for k in range(len(seq) - 1):
        c = check_path(checker, seq[k], seq[k + 1], min_clearance=margin, tolerance=tol,
                       collisions=collisions)
        out.append(c)
        if not c.ok and first is None:
            first = k
            if stop_at_first:
                break
    return MoveChecks(tuple(out), first)

