r"""Reachability of platform poses: the vendor's ``IsPoseReachable``, with the reasons.

A pose is reachable when

1. every joint value of its exact IGM is within travel,
   :math:`q_{lo} \le q(R, p) \le q_{hi}` (nine joints, 18 limits) [m];
2. the rotule tilt :math:`\theta = \arccos(R_{zz})` is at most ``rotule_tilt_max`` [rad];
3. no checked pair of bodies collides (:mod:`smarpod_pin.workspace.collisions`).

The limits are judged with the tolerance every check shares
(:data:`~smarpod_pin.limits.LIMIT_TOL` [m], :data:`~smarpod_pin.limits.TILT_TOL` [rad]:
a value beyond its limit by at most that is within), so the verdicts are those of
:meth:`Limits.check <smarpod_pin.limits.Limits.check>` and of the DGM's feasibility.

The SmarAct controller's ``Smarpod_IsPoseReachable`` answers yes or no; here every
violated limit (:class:`~smarpod_pin.exceptions.LimitViolation`: leg, joint, value,
limit, side, unit) and every colliding pair
(:class:`~smarpod_pin.workspace.collisions.Collision`: names, penetration [m]) is
returned.

Batches are vectorised over ``N`` for the limits (one matrix product for the IGM) and
for the collision verdicts (the checker's exact tests, in C when a compiler is there:
:meth:`CollisionChecker.penetrations_batch
<smarpod_pin.workspace.collisions.CollisionChecker.penetrations_batch>`); coal runs only
for the poses found colliding (their penetration depths) and for the pairs within their
band of contact (1e-9 m for boxes and spheres, 1.8e-6 m with the platform disc), so the
results are those of one coal pass per pose.
The result's columns (:attr:`BatchReachability.labels`) are the 18 travel limits
(``"A radial lower"``, ``"A radial upper"``, ...), the rotule tilt
(``"rotule_tilt upper"``) and one per checked pair (``"collision first | second"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, option
from ..assembly import Assembly
from ..compiled import for_chunks, native_rows
from ..exceptions import LimitViolation
from ..leg_maps import LegAffineMaps
from ..limits import Limits
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions, poses_array, rigid_motions
from ..rotations import quaternion_entries, quaternions
from .collision_shapes import FREE
from .collisions import Collision, CollisionChecker, pair_collision

#: How collisions are checked in a batch: every pose, only those within every
#: limit (the others' collision reasons are then not known), or none.
COLLISION_MODES: tuple[str, ...] = ("all", "feasible", "none")
TILT_LABEL = "rotule_tilt upper"



@dataclass(frozen=True)
class ClearanceViolation:
    """A scene pair closer than the clearance asked for (a reason a pose is refused).

    Attributes:
        first, second: The pair's names (the scene body first).
        distance: Its signed distance [m] (negative: penetration).
        margin: The clearance asked for [m].
        unit: ``"m"``.
    """

    first: str
    second: str
    distance: float
    margin: float
    unit: str = "m"

    def __str__(self) -> str:
        return (f"clearance of {self.first} to {self.second} is {self.distance:.6g} {self.unit}, "
                f"below the {self.margin:.6g} {self.unit} asked for")


Reason = LimitViolation | Collision | ClearanceViolation


@dataclass(frozen=True)
class Reachability:
    """Whether one pose is reachable, and why not.

    Attributes:
        ok: ``True`` when every limit holds and no checked pair collides.
        reasons: Every violated limit (:class:`~smarpod_pin.exceptions.LimitViolation`,
            value and limit in ``m`` or ``rad``) and every colliding pair
            (:class:`~smarpod_pin.workspace.collisions.Collision`, penetration in ``m``).
        q: Joint values of the exact IGM (3, 3) [m].
        tilt: Rotule tilt [rad].
        collisions_checked: Whether collisions were checked.
    """

    ok: bool
    reasons: tuple[Reason, ...]
    q: NDArray = field(repr=False, compare=False)
    tilt: float = 0.0
    collisions_checked: bool = True

    def __bool__(self) -> bool:
        return self.ok

    @property
    def limit_violations(self) -> tuple[LimitViolation, ...]:
        """The violated limits."""
        return tuple(r for r in self.reasons if isinstance(r, LimitViolation))

    @property
    def collisions(self) -> tuple[Collision, ...]:
        """The colliding pairs."""
        return tuple(r for r in self.reasons if isinstance(r, Collision))

    @property
    def basis(self) -> tuple[tuple[str, str], ...]:
        """The named dimensions (with their status) the refusal rests on: those of every violated
        passive travel or tilt limit and of every colliding pair's shapes, in order, each once
        (empty when reachable, or refused by the actuators' travels or the scene alone)."""
        return tuple(dict.fromkeys(b for r in self.reasons for b in getattr(r, "basis", ())))

    @property
    def assumed(self) -> tuple[str, ...]:
        """The assumed dimensions the refusal rests on (:attr:`basis` with status ``"assumed"``)."""
        return tuple(k for k, s in self.basis if s == "assumed")

    def __str__(self) -> str:
        if self.ok:
            return "reachable" + ("" if self.collisions_checked else " (collisions not checked)")
        return "not reachable: " + "; ".join(str(r) for r in self.reasons)


def limit_labels(limits: Limits) -> tuple[str, ...]:
    """Labels of the 18 travel-limit columns then the tilt column."""
    out = [
        f"{leg} {joint} {side}"
        for leg in limits.leg_names
        for joint in limits.joint_names
        for side in ("lower", "upper")
    ]
    return (*out, TILT_LABEL)


@dataclass(frozen=True, eq=False)
class BatchReachability:
    """Reachability of ``N`` poses, with every reason.

    The memory follows the answer: the colliding pairs are kept as a list of entries
    (pose, pair, depth), a few where poses collide and none elsewhere, and the clearance
    only where it was asked for; :attr:`penetration`, :attr:`colliding` and
    :attr:`violated` build their (N, P) arrays when read.

    Attributes:
        q: Joint values (N, 3, 3) [m].
        tilt: Rotule tilts (N,) [rad].
        limit_violated: (N, 19) bool: columns the 18 travel limits then the tilt.
        collision_checked: (N,) bool: where collisions were checked.
        limits: The robot's limits.
        pair_names: ``(first, second)`` of each checked pair (P).
        collision_rows: (K,) pose index of each colliding pair, in increasing order.
        collision_pairs: (K,) its pair index (into ``pair_names``), increasing within a pose.
        collision_depths: (K,) its penetration depth [m] (coal's).
        pair_basis: What each pair rests on (:attr:`CollisionChecker.pair_basis
            <smarpod_pin.workspace.collisions.CollisionChecker.pair_basis>`; empty: not known).
        clearance: (N,) [m] the scene's clearance where it was asked for (``min_clearance``
            > 0 and collisions checked), ``nan`` elsewhere; ``None`` when not asked for.
        clearance_pair: (N,) index into ``pair_names`` of the closest scene pair (``-1``:
            none); ``None`` when not asked for.
        min_clearance: The clearance asked for [m] (0: none).
    """

    q: NDArray
    tilt: NDArray
    limit_violated: NDArray
    collision_checked: NDArray
    limits: Limits = field(repr=False)
    pair_names: tuple[tuple[str, str], ...] = field(repr=False)
    collision_rows: NDArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    collision_pairs: NDArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    collision_depths: NDArray = field(default_factory=lambda: np.zeros(0), repr=False)
    clearance: NDArray | None = field(default=None, repr=False)
    clearance_pair: NDArray | None = field(default=None, repr=False)
    min_clearance: float = 0.0
    pair_basis: tuple[tuple[tuple[str, str], ...], ...] = field(default=(), repr=False)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def penetration(self) -> NDArray:
        """(N, P) [m] penetration of each checked pair; ``nan`` where it does not collide or was
        not checked (built when read: N x P floats)."""
        out = np.full((len(self), len(self.pair_names)), np.nan)
        out[self.collision_rows, self.collision_pairs] = self.collision_depths
        return out

    @property
    def colliding(self) -> NDArray:
        """(N, P) bool: the pairs found colliding (built when read)."""
        out = np.zeros((len(self), len(self.pair_names)), dtype=bool)
        out[self.collision_rows, self.collision_pairs] = True
        return out

    @property
    def within_limits(self) -> NDArray:
        """(N,) bool: every travel and the tilt limit hold."""
        return ~self.limit_violated.any(axis=1)

    @property
    def collision_free(self) -> NDArray:
        """(N,) bool: no checked pair collides (``True`` where not checked)."""
        out = np.ones(len(self), dtype=bool)
        out[self.collision_rows] = False
        return out

    @property
    def too_close(self) -> NDArray:
        """(N,) bool: the scene's clearance is below ``min_clearance`` (``False`` where not asked)."""
        if self.clearance is None:
            return np.zeros(len(self), dtype=bool)
        with np.errstate(invalid="ignore"):
            return self.clearance < self.min_clearance

    @property
    def ok(self) -> NDArray:
        """(N,) bool: reachable (within every limit, collision-free where checked, with the clearance)."""
        out = self.within_limits & self.collision_free
        if self.clearance is not None:
            out &= ~self.too_close
        return out

    @property
    def labels(self) -> tuple[str, ...]:
        """Column labels of :attr:`violated` (a last ``"clearance"`` column when one was asked for)."""
        pairs = tuple(f"collision {a} | {b}" for a, b in self.pair_names)
        return (*limit_labels(self.limits), *pairs, *(("clearance",) if self.min_clearance > 0 else ()))

    @property
    def violated(self) -> NDArray:
        """(N, 19 + P [+ 1]) bool: every reason of exclusion, columns :attr:`labels` (built when read)."""
        cols = [self.limit_violated, self.colliding]
        if self.min_clearance > 0:
            cols.append(self.too_close[:, None])
        return np.concatenate(cols, axis=1)

    def counts(self) -> dict[str, int]:
        """Number of poses excluded by each reason (a pose may count under several)."""
        c = [*self.limit_violated.sum(axis=0).tolist(),
             *np.bincount(self.collision_pairs, minlength=len(self.pair_names)).tolist()]
        if self.min_clearance > 0:
            c.append(int(self.too_close.sum()))
        return {lab: int(n) for lab, n in zip(self.labels, c) if n}

    def reasons(self, k: int) -> Reachability:
        """The :class:`Reachability` of pose ``k``, each reason with its value and limit."""
        n = len(self)
        if not -n <= k < n:
            from ..exceptions import InvalidInputError

            raise InvalidInputError(f"pose index {k} out of range for {n} poses")
        k = k % n
        lim = self.limits
        out: list[Reason] = []
        flags = self.limit_violated[k]
        for i in range(len(lim.leg_names)):
            for j in range(len(lim.joint_names)):
                if flags[6 * i + 2 * j]:
                    out.append(_travel_violation(lim, i, j, float(self.q[k, i, j]), "lower"))
                if flags[6 * i + 2 * j + 1]:
                    out.append(_travel_violation(lim, i, j, float(self.q[k, i, j]), "upper"))
        if flags[18]:
            out.append(_tilt_violation(lim, float(self.tilt[k])))
        lo, hi = np.searchsorted(self.collision_rows, [k, k + 1]).tolist()
        hit = set()
        for e in range(lo, hi):
            p = int(self.collision_pairs[e])
            hit.add(p)
            out.append(pair_collision(self.pair_names, self.pair_basis, p, float(self.collision_depths[e])))
        ok = not out
        if self.clearance is not None:
            c = int(self.clearance_pair[k])
            close = bool(self.clearance[k] < self.min_clearance)
            ok = ok and not close
            if close and c not in hit:
                a, b = self.pair_names[c]
                out.append(ClearanceViolation(a, b, float(self.clearance[k]), self.min_clearance))
        return Reachability(
            ok=ok,
            reasons=tuple(out),
            q=self.q[k].copy(),
            tilt=float(self.tilt[k]),
            collisions_checked=bool(self.collision_checked[k]),
        )

    @classmethod
    def concatenate(cls, parts: Sequence[BatchReachability]) -> BatchReachability:
        """One batch from several (same robot), in order."""
        if not parts:
            from ..exceptions import InvalidInputError

            raise InvalidInputError("cannot concatenate an empty list of batches")
        first = parts[0]
        offsets = np.cumsum([0, *(len(p) for p in parts[:-1])])
        asked = [p.clearance is not None for p in parts]

        def clear(p: BatchReachability, name: str, fill: float) -> NDArray:
            v = getattr(p, name)
            return np.full(len(p), fill, dtype=np.int64 if fill == -1 else float) if v is None else v

        return cls(
            q=np.concatenate([p.q for p in parts]),
            tilt=np.concatenate([p.tilt for p in parts]),
            limit_violated=np.concatenate([p.limit_violated for p in parts]),
            collision_checked=np.concatenate([p.collision_checked for p in parts]),
            limits=first.limits,
            pair_names=first.pair_names,
            collision_rows=np.concatenate([p.collision_rows + o for p, o in zip(parts, offsets.tolist())]),
            collision_pairs=np.concatenate([p.collision_pairs for p in parts]),
            collision_depths=np.concatenate([p.collision_depths for p in parts]),
            clearance=np.concatenate([clear(p, "clearance", np.nan) for p in parts]) if any(asked) else None,
            clearance_pair=(np.concatenate([clear(p, "clearance_pair", -1) for p in parts])
                            if any(asked) else None),
            min_clearance=first.min_clearance,
            pair_basis=first.pair_basis,
        )


#: Poses per chunk of :meth:`PoseEvaluator.clearances` (its temporaries a few MB).
CLEARANCE_CHUNK = 256

#: The limits' comparison bounds in plain floats, row-major (:func:`limit_bounds`).
LimitBounds = tuple[list[float], list[float]]


def limit_bounds(limits: Limits) -> LimitBounds:
    """The bounds the limit checks compare with (:attr:`Limits.accept_lower`, ``accept_upper``),
    row-major plain floats."""
    return limits.accept_lower.ravel().tolist(), limits.accept_upper.ravel().tolist()


def _travel_violation(limits: Limits, leg: int, joint: int, value: float, side: str) -> LimitViolation:
    """The violation of the travel of joint ``joint`` of leg ``leg`` at ``value`` [m], beyond its
    ``side`` (``"lower"``, ``"upper"``) limit: the true limit, and what the travel rests on."""
    bound = limits.lower if side == "lower" else limits.upper
    return LimitViolation(limits.leg_names[leg], limits.joint_names[joint], value, float(bound[leg, joint]),
                          side, "m", limits.basis_of(joint))


def _tilt_violation(limits: Limits, tilt: float) -> LimitViolation:
    """The violation of the rotule tilt limit at ``tilt`` [rad] (the true limit, what it rests on)."""
    return LimitViolation("", "rotule_tilt", tilt, limits.rotule_tilt_max, "upper", "rad", limits.tilt_basis)


def judge_limits(limits: Limits, bounds: LimitBounds, q: NDArray, R: NDArray) -> tuple[list[Reason], float]:
    """The violated limits of one pose (joints ``q`` (3, 3) [m], rotation ``R``) and its tilt [rad], in
    plain floats: the batch's comparisons (:meth:`PoseEvaluator.evaluate_rigid`), the same floats,
    and the batch's reasons (:meth:`BatchReachability.reasons`)."""
    alo, ahi = bounds
    n = len(limits.joint_names)
    reasons: list[Reason] = []
    for k, v in enumerate(q.ravel().tolist()):
        if v < alo[k]:
            reasons.append(_travel_violation(limits, k // n, k % n, v, "lower"))
        elif v > ahi[k]:
            reasons.append(_travel_violation(limits, k // n, k % n, v, "upper"))
    tilt = math.acos(max(-1.0, min(1.0, float(R[2, 2]))))  # the batch's arccos(clip(R_zz)), in floats
    if tilt > limits.accept_tilt:
        reasons.append(_tilt_violation(limits, tilt))
    return reasons, tilt


def limits_only(limits: Limits, bounds: LimitBounds, q: NDArray, R: NDArray) -> Reachability:
    """The :class:`Reachability` of one pose judged on its limits only (``collisions="none"``)."""
    reasons, tilt = judge_limits(limits, bounds, q, R)
    return Reachability(ok=not reasons, reasons=tuple(reasons), q=q, tilt=tilt, collisions_checked=False)


class PoseEvaluator:
    """Everything needed to judge poses, without the robot object (so it pickles for Dask).

    Args:
        maps: The legs' affine maps (the exact IGM).
        limits: Travel and tilt limits.
        home_position: ``E`` at home in ``B`` (3,) [m].
        home_rotation: Rotation of ``P`` in ``B`` at home (3, 3).
        leg_idx_q: Indices (3, 3) of each leg's joints in ``q_pin``.
        platform_idx_q: First index of the platform free-flyer in ``q_pin``.
        checker: The collision checker.
    """

    def __init__(
        self,
        maps: LegAffineMaps,
        limits: Limits,
        home_position: NDArray,
        home_rotation: NDArray,
        leg_idx_q: NDArray,
        platform_idx_q: int,
        checker: CollisionChecker,
    ) -> None:
        self.maps = maps
        self.limits = limits
        self.E0 = np.array(home_position, dtype=float)
        self.H = np.array(home_rotation, dtype=float)
        self.leg_idx_q = np.asarray(leg_idx_q, dtype=int)
        self.platform_idx_q = int(platform_idx_q)
        self.checker = checker
        self.nq = checker.model.nq

    @property
    def home_position(self) -> NDArray:
        """``E`` at home in ``B`` (3,) [m]."""
        return self.E0.copy()

    @classmethod
    def from_assembly(
        cls, assembly: Assembly, maps: LegAffineMaps, limits: Limits, checker: CollisionChecker
    ) -> PoseEvaluator:
        """Build from a robot's parts: its assembly (home, layout), maps, limits and collision checker."""
        asm = assembly
        return cls(
            maps,
            limits,
            asm.home_placement.translation,
            asm.home_placement.rotation,
            np.array([leg.idx_q for leg in asm.legs]),
            asm.platform_idx_q,
            checker,
        )

    def configurations(self, Q: NDArray, R: NDArray, p: NDArray) -> NDArray:
        """Full configurations (N, nq) from joints ``Q`` (N, 3, 3) [m] and motions ``v -> R v + p``.

        The platform free-flyer is the placement of ``P`` relative to its home placement
        :math:`H`: :math:`H^{-1} (R, R E_0 + p)`.
        Elementwise, each entry summed left to right (no BLAS), so :meth:`configuration_one`
        gives a pose's row bit for bit.
        """
        n = Q.shape[0]
        q_pin = np.zeros((n, self.nq))
        q_pin[:, self.leg_idx_q.ravel()] = Q.reshape(n, 9)
        k = self.platform_idx_q
        r = R.reshape(n, 9)
        h = self.H.ravel().tolist()
        e = self.E0.tolist()
        t = [((r[:, 3 * i] * e[0] + r[:, 3 * i + 1] * e[1]) + r[:, 3 * i + 2] * e[2]) + p[:, i] - e[i]
             for i in range(3)]  # R E0 + p - E0
        for j in range(3):  # t H
            q_pin[:, k + j] = (t[0] * h[j] + t[1] * h[3 + j]) + t[2] * h[6 + j]
        Rrel = np.empty((n, 3, 3))  # H^T R
        for i in range(3):
            for c in range(3):
                Rrel[:, i, c] = (h[i] * r[:, c] + h[3 + i] * r[:, 3 + c]) + h[6 + i] * r[:, 6 + c]
        q_pin[:, k + 3 : k + 7] = quaternions(Rrel)  # (x, y, z, w) as Pinocchio
        return q_pin

    def configuration_one(self, q: NDArray, R: NDArray, p: NDArray) -> NDArray:
        """:meth:`configurations` of one pose (joints ``q`` (3, 3), motion ``R``, ``p``), in plain floats."""
        q_pin = np.zeros(self.nq)
        q_pin[self.leg_idx_q.ravel()] = q.ravel()
        k = self.platform_idx_q
        r = R.ravel().tolist()
        pf = p.tolist()
        h = self.H.ravel().tolist()
        e = self.E0.tolist()
        t = [((r[3 * i] * e[0] + r[3 * i + 1] * e[1]) + r[3 * i + 2] * e[2]) + pf[i] - e[i] for i in range(3)]
        q_pin[k : k + 3] = [(t[0] * h[j] + t[1] * h[3 + j]) + t[2] * h[6 + j] for j in range(3)]
        m = [(h[i] * r[c] + h[3 + i] * r[3 + c]) + h[6 + i] * r[6 + c] for i in range(3) for c in range(3)]
        q_pin[k + 3 : k + 7] = quaternion_entries(m)
        return q_pin

    def evaluate_rigid(
        self, R: NDArray, p: NDArray, collisions: str = "all", min_clearance: float = 0.0,
        workers: int | None = None,
    ) -> BatchReachability:
        """Judge the rigid motions ``v -> R v + p``: ``R`` (N, 3, 3), ``p`` (N, 3) [m].

        A limit is violated beyond its tolerance (:data:`~smarpod_pin.limits.LIMIT_TOL`,
        :data:`~smarpod_pin.limits.TILT_TOL`); :meth:`BatchReachability.reasons` reports
        the true value and limit. A chunk of rows at a time (:data:`~smarpod_pin.compiled.CHUNK_ROWS`)
        on ``workers`` threads; the results do not depend on either.
        """
        R, p = np.asarray(R), np.asarray(p)
        return self._judge(R.shape[0], lambda a, b: (native_rows(R[a:b]), native_rows(p[a:b])), collisions,
                           min_clearance, workers)

    def evaluate(
        self,
        poses: ArrayLike,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        collisions: str = "all",
        min_clearance: float = 0.0,
        workers: int | None = None,
    ) -> BatchReachability:
        """Judge poses (N, 6) [m, rad] read in ``options`` (convention and pivot, as in ``Pose``).

        ``min_clearance`` [m]: a pose whose scene clearance is below it is refused
        (:class:`ClearanceViolation`); 0: only contacts count (as collisions). The poses are
        read a chunk of rows at a time (a memory-mapped or strided array is never copied
        whole); ``workers``: threads over row ranges.
        """
        P = poses_array(poses)
        return self._judge(P.shape[0], lambda a, b: rigid_motions(native_rows(P[a:b]), self.E0, options),
                           collisions, min_clearance, workers)

    def _judge(
        self, n: int, motions: Callable[[int, int], tuple[NDArray, NDArray]], collisions: str,
        min_clearance: float, workers: int | None,
    ) -> BatchReachability:
        """:meth:`evaluate_rigid` of the motions ``motions(a, b)`` of rows ``a:b``, chunk by chunk."""
        option("collisions", collisions, COLLISION_MODES)
        lim = self.limits
        ch = self.checker
        q = np.empty((n, 3, 3))
        tilt = np.empty(n)
        viol = np.empty((n, 19), dtype=bool)
        checked = np.empty(n, dtype=bool)
        asked = min_clearance > 0.0
        clear = np.full(n, np.nan) if asked else None
        pair = np.full(n, -1, dtype=np.int64) if asked else None
        entries: dict[int, tuple[NDArray, ...]] = {}

        def one(s: int, e: int) -> None:
            R, p = motions(s, e)
            m = e - s
            qj = q[s:e]
            qj[:] = self.maps.joints_batch(R, p)
            # Within the shared tolerance: violated beyond lower - LIMIT_TOL, upper + LIMIT_TOL [m].
            v = viol[s:e]
            v[:, :18] = np.stack([qj < lim.accept_lower, qj > lim.accept_upper], axis=-1).reshape(m, 18)
            tilt[s:e] = np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0))
            v[:, 18] = tilt[s:e] > lim.accept_tilt  # rotule_tilt_max + TILT_TOL [rad]
            c = checked[s:e]
            c[:] = ~v.any(axis=1) if collisions == "feasible" else collisions == "all"
            if not c.any():
                return
            rows = np.flatnonzero(c)
            # the batch verdicts first, coal's depths for the colliding poses only
            qp = self.configurations(qj[rows], R[rows], p[rows])
            r, k, d = ch.penetration_entries(qp)
            entries[s] = (rows[r] + s, k, d)
            if asked and ch.scene_pairs:
                clear[s + rows], pair[s + rows] = ch.clearance_batch(qp)  # type: ignore[index]

        for_chunks(n, workers, one)
        parts = [entries[k] for k in sorted(entries)]

        def cat(i: int, dtype: Any) -> NDArray:
            return np.concatenate([x[i] for x in parts]) if parts else np.zeros(0, dtype=dtype)

        return BatchReachability(
            q=q,
            tilt=tilt,
            limit_violated=viol,
            collision_checked=checked,
            limits=lim,
            pair_names=ch.pair_names,
            collision_rows=cat(0, np.int64),
            collision_pairs=cat(1, np.int64),
            collision_depths=cat(2, float),
            clearance=clear,
            clearance_pair=pair,
            min_clearance=float(min_clearance),
            pair_basis=ch.pair_basis,
        )

    def clearances(
        self, poses: ArrayLike, options: PoseOptions = DEFAULT_POSE_OPTIONS, workers: int | None = None
    ) -> NDArray:
        """Clearances (N,) [m] of poses (N, 6) [m, rad] to the scene
        (:meth:`CollisionChecker.clearance_batch`), a chunk of rows at a time on ``workers`` threads."""
        P = poses_array(poses)
        out = np.empty(P.shape[0])

        def one(s: int, e: int) -> None:
            R, p = rigid_motions(native_rows(P[s:e]), self.E0, options)
            qp = self.configurations(self.maps.joints_batch(R, p), R, p)
            out[s:e] = self.checker.clearance_batch(qp)[0]

        # Small chunks: the pairs' bounds of a chunk are (rows, scene pairs) arrays, its answer
        # one float per pose, and coal's loop over the poses sets the pace anyway.
        for_chunks(P.shape[0], workers, one, CLEARANCE_CHUNK)
        return out

    def evaluate_one(
        self, R: NDArray, p: NDArray, collisions: str = "all", min_clearance: float = 0.0
    ) -> Reachability:
        """The :class:`Reachability` of one rigid motion ``R`` (3, 3), ``p`` (3,) [m]."""
        R = finite_array("R", R, (3, 3), "(3, 3)")
        p = finite_array("p", p, (3,), "(3,) [m]")
        return self.judge_one(self.maps.joints(R, p), R, p, collisions, min_clearance)

    @cached_property
    def _accept(self) -> LimitBounds:
        return limit_bounds(self.limits)

    def judge_one(
        self, q: NDArray, R: NDArray, p: NDArray, collisions: str = "all", min_clearance: float = 0.0
    ) -> Reachability:
        """:meth:`evaluate_one` of joints ``q`` (3, 3) [m] (the exact IGM of ``R``, ``p``), checked
        values: the single-pose path, in plain floats for the limits (:func:`judge_limits`) and
        with one call of the collision kernel (coal only for pairs it leaves undecided or finds
        colliding); the batch path (:meth:`evaluate_rigid`) without the kernel or with a
        clearance asked for. The same verdicts and values as the batch path.
        """
        option("collisions", collisions, COLLISION_MODES)
        reasons, tilt = judge_limits(self.limits, self._accept, q, R)
        checked = collisions == "all" or (collisions == "feasible" and not reasons)
        if checked:
            ch = self.checker
            kern = ch._path(1)[1]
            if kern is None or min_clearance > 0.0:
                return self.evaluate_rigid(R[None], p[None], collisions, min_clearance).reasons(0)
            qp = self.configuration_one(q, R, p)[None]
            states = ch._states(qp, np.ones(1, dtype=bool), False, kern)
            if (states != FREE).any():  # coal: the undecided pairs' verdicts, the colliding ones' depths
                reasons += ch.collisions_of(ch.penetrations_batch(qp)[0])
        ok = not reasons
        return Reachability(ok=ok, reasons=tuple(reasons), q=q, tilt=tilt, collisions_checked=checked)
