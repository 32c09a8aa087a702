r"""Collisions of the SmarPod's bodies, with coal through Pinocchio's geometry model.

Every geometry object of ``robot.collision_model`` belongs to one of: the base plate,
a leg (its fixed mount or a moving stage), or the platform. The checker keeps its own
copy of the geometry model whose collision pairs are exactly the pairs that can
meet in use:

- a leg against another leg (mounts included, against the other leg's moving stages);
- a leg against the platform (mount, radial and tangential stages);
- the platform against the base plate, and a leg's moving stages against the base plate.

Pairs that are joined by construction, or can never move relative to each other, are
excluded and listed with the reason (:attr:`CollisionChecker.excluded`):

- both fixed to the base (the base plate and the three leg mounts): their relative
  placement never changes;
- two bodies of the same leg: the stages are stacked on each other's guides (their
  rough shapes overlap at home) and a leg cannot reach itself within its travels;
- the rotule and the slide carriage of leg ``L`` against the platform: they are the
  rigid body joined to the platform by the rotule ``L`` (spherical joint), so they
  never separate. The rough shapes do not model the joint's socket: the rotule ball
  (URDF sphere, radius :math:`r_b`) sits :math:`c - r_b` below the platform's
  underside at home, with :math:`c` the geometry file's ``platform_clearance``. Their
  contact is what the rotule tilt limit (:mod:`smarpod_pin.limits`) stands for.

A pair collides when coal's collision test says so; its penetration depth [m] is
:math:`-d` with :math:`d` the signed distance of :func:`pinocchio.computeDistance`
(coal's GJK/EPA, ``gjk_tolerance`` and ``epa_tolerance`` 1e-6 m by default), floored at 0.

The Pinocchio ``Data`` and ``GeometryData`` are created once per thread and reused
by every call (the checker can be shared by the threads of a Dask worker); coal's
GJK starts from its default guess at every call, so an answer does not depend on the
configurations checked before it.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array
from ..assembly import BASE_PLATE, Assembly

#: Categories of the checked pairs.
ACTIVE_CATEGORIES: tuple[str, ...] = ("leg-leg", "leg-platform", "platform-base", "leg-base")


@dataclass(frozen=True)
class Collision:
    """One colliding pair of geometry objects (a reason for a pose being unreachable).

    Attributes:
        first: Name of the first geometry object.
        second: Name of the second geometry object.
        penetration: Penetration depth [m] (0 when the shapes only touch).
        unit: ``"m"``.
    """

    first: str
    second: str
    penetration: float
    unit: str = "m"

    def __str__(self) -> str:
        return f"{self.first} collides with {self.second}: penetration {self.penetration:.6g} {self.unit}"


@dataclass(frozen=True)
class CollisionPairInfo:
    """A pair of geometry objects and why it is checked or excluded.

    Attributes:
        first: Name of the first geometry object.
        second: Name of the second geometry object.
        category: One of :data:`ACTIVE_CATEGORIES` for a checked pair, ``"excluded"`` otherwise.
        reason: Why the pair is checked or excluded.
        home_distance: Signed distance [m] of the pair at home (negative: overlap).
    """

    first: str
    second: str
    category: str
    reason: str
    home_distance: float


def _owners(asm: Assembly, gm: pin.GeometryModel) -> list[tuple[str, str]]:
    """``(kind, leg)`` of each geometry object: kind in base, mount, stage, rotule_body, platform."""
    joint_leg: dict[int, tuple[str, bool]] = {}
    for leg in asm.legs:
        for k, j in enumerate(leg.joint_ids):
            joint_leg[j] = (leg.name, k == 2)
    out = []
    for go in gm.geometryObjects:
        j = go.parentJoint
        if j == asm.platform_joint_id:
            out.append(("platform", ""))
        elif j in joint_leg:
            name, on_passive = joint_leg[j]
            out.append(("rotule_body" if on_passive else "stage", name))
        elif j == 0 and go.name.startswith(BASE_PLATE):
            out.append(("base", ""))
        elif j == 0:
            leg = next((lg.name for lg in asm.legs if go.name.startswith(f"{lg.name}_")), "")
            out.append(("mount", leg))
        else:  # pragma: no cover - the assembly builds no other body
            out.append(("other", ""))
    return out


def classify_pair(a: tuple[str, str], b: tuple[str, str]) -> tuple[str, str]:
    """``(category, reason)`` of a pair of owners ``(kind, leg)``; category ``"excluded"`` if not checked."""
    (ka, la), (kb, lb) = a, b
    fixed = {"base", "mount"}
    if ka in fixed and kb in fixed:
        return "excluded", "both fixed to the base: their relative placement never changes"
    if la and la == lb:
        return "excluded", (
            f"same leg {la}: its stages are stacked on each other's guides (the rough shapes "
            "overlap at home) and a leg cannot reach itself within its travels"
        )
    kinds = {ka, kb}
    if "platform" in kinds and "rotule_body" in kinds:
        leg = la or lb
        return "excluded", (
            f"the rigid body of rotule {leg} is joined to the platform by the rotule (spherical "
            "joint, its socket not modelled): they never separate; their contact is the rotule "
            "tilt limit"
        )
    if "platform" in kinds and "base" in kinds:
        return "platform-base", "the platform against the base plate"
    if "platform" in kinds:
        return "leg-platform", f"leg {la or lb} against the platform"
    if "base" in kinds:
        return "leg-base", f"leg {la or lb} against the base plate"
    return "leg-leg", f"leg {la} against leg {lb}"


def _history_free(gdata: pin.GeometryData) -> pin.GeometryData:
    """Make every GJK start from coal's default guess, not from the previous call's result.

    ``pin.GeometryData`` enables coal's cached GJK guess, so a penetration depth (and, at
    the tolerance level, a verdict) would depend on which configuration was checked
    before; with the default guess a configuration gives the same answer whatever the
    order of the calls, the chunking of a sweep or the Dask worker that runs it.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the flag is deprecated in coal 3
        for req in (*gdata.collisionRequests, *gdata.distanceRequests):
            req.enable_cached_gjk_guess = False
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
    return gdata


class CollisionChecker:
    """Collision checks of the SmarPod's bodies (coal, through Pinocchio).

    Args:
        assembly: The robot's :class:`~smarpod_pin.assembly.Assembly`. Its collision
            model is copied; the robot's own is not modified.

    Attributes:
        model: The Pinocchio model (shared with the robot).
        geometry_model: The checker's copy of the collision model, holding exactly
            the checked pairs.
        pairs: Every checked pair (:class:`CollisionPairInfo`), in the order of
            ``geometry_model.collisionPairs``.
        excluded: Every excluded pair with its reason.
    """

    def __init__(self, assembly: Assembly) -> None:
        self.model = assembly.model
        gm = assembly.collision_model.copy()
        gm.removeAllCollisionPairs()
        owners = _owners(assembly, gm)
        names = [go.name for go in gm.geometryObjects]
        active: list[tuple[int, int, str, str]] = []
        excluded: list[tuple[int, int, str]] = []
        for i in range(gm.ngeoms):
            for j in range(i + 1, gm.ngeoms):
                cat, reason = classify_pair(owners[i], owners[j])
                if cat == "excluded":
                    excluded.append((i, j, reason))
                else:
                    active.append((i, j, cat, reason))
        for i, j, _, _ in active:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry_model = gm
        self._local = threading.local()
        every = [(i, j) for i, j, *_ in active] + [(i, j) for i, j, _ in excluded]
        home_d = self._home_distances(assembly, every)
        na = len(active)
        self.pairs: tuple[CollisionPairInfo, ...] = tuple(
            CollisionPairInfo(names[i], names[j], cat, reason, float(home_d[k]))
            for k, (i, j, cat, reason) in enumerate(active)
        )
        self.excluded: tuple[CollisionPairInfo, ...] = tuple(
            CollisionPairInfo(names[i], names[j], "excluded", reason, float(home_d[na + k]))
            for k, (i, j, reason) in enumerate(excluded)
        )
        self._first = np.array([i for i, *_ in active], dtype=int)
        self._second = np.array([j for _, j, *_ in active], dtype=int)

    def _home_distances(self, asm: Assembly, pairs: list[tuple[int, int]]) -> NDArray:
        gm = self.geometry_model.copy()
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = _history_free(pin.GeometryData(gm))
        data = self.model.createData()
        pin.updateGeometryPlacements(self.model, data, gm, gd, pin.neutral(self.model))
        return np.array([pin.computeDistance(gm, gd, k).min_distance for k in range(len(pairs))])

    # -- pickling (Dask): the per-thread Pinocchio datas are rebuilt where the checker lands
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_local"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    @property
    def thread_datas(self) -> tuple[pin.Data, pin.GeometryData]:
        """The calling thread's Pinocchio ``Data`` and ``GeometryData`` (made on first use, then reused)."""
        loc = self._local
        if not hasattr(loc, "data"):
            loc.data = self.model.createData()
            loc.gdata = _history_free(pin.GeometryData(self.geometry_model))
        return loc.data, loc.gdata

    @property
    def pair_names(self) -> tuple[tuple[str, str], ...]:
        """``(first, second)`` geometry names of each checked pair."""
        return tuple((p.first, p.second) for p in self.pairs)

    @property
    def n_pairs(self) -> int:
        """Number of checked pairs."""
        return len(self.pairs)

    def _q(self, q_pin: ArrayLike) -> NDArray:
        return finite_array("q_pin", q_pin, (self.model.nq,), f"({self.model.nq},)")

    def in_collision(self, q_pin: ArrayLike) -> bool:
        """Whether any checked pair collides in configuration ``q_pin`` (nq,); stops at the first."""
        data, gdata = self.thread_datas
        return bool(pin.computeCollisions(self.model, data, self.geometry_model, gdata, self._q(q_pin), True))

    def penetrations(self, q_pin: ArrayLike) -> NDArray:
        """Penetration depth (P,) [m] of each checked pair in ``q_pin``; ``nan`` where it does not collide."""
        return self._penetrations(self._q(q_pin))

    def _penetrations(self, q_pin: NDArray) -> NDArray:
        data, gdata = self.thread_datas
        out = np.full(self.n_pairs, np.nan)
        if not pin.computeCollisions(self.model, data, self.geometry_model, gdata, q_pin, False):
            return out
        for k, res in enumerate(gdata.collisionResults):
            if res.isCollision():
                d = pin.computeDistance(self.geometry_model, gdata, k).min_distance
                out[k] = max(0.0, -d)
        return out

    def collisions(self, q_pin: ArrayLike) -> list[Collision]:
        """Every colliding checked pair in configuration ``q_pin`` (nq,), with its penetration [m]."""
        pen = self.penetrations(q_pin)
        return [
            Collision(self.pairs[k].first, self.pairs[k].second, float(pen[k]))
            for k in np.flatnonzero(~np.isnan(pen))
        ]

    def penetrations_batch(self, q_pins: ArrayLike, mask: NDArray | None = None) -> NDArray:
        """Penetrations (N, P) [m] of configurations ``q_pins`` (N, nq); ``nan`` where free.

        One Pinocchio collision pass per configuration (``mask``: only where ``True``;
        the others stay ``nan``), reusing this thread's datas.
        """
        Q = finite_array("q_pins", q_pins, (None, self.model.nq), f"(N, {self.model.nq})")
        out = np.full((Q.shape[0], self.n_pairs), np.nan)
        idx = range(Q.shape[0]) if mask is None else np.flatnonzero(mask)
        for n in idx:
            out[n] = self._penetrations(Q[n])
        return out
