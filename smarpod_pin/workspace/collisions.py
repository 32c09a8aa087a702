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

- both fixed to the base (the base plate and the three leg mounts), or both on the platform
  (the disc and the sockets): their relative placement never changes;
- two parts of the same leg (the socket of its rotule included): they ride on each other
  (stage on stage, rail on block, ball in socket), and contacts within one leg are not
  modelled: the assumed layout (:mod:`smarpod_pin.dimensions`, the limits page of the
  documentation) runs the slide's rail through its own stages' outline;
- the rotule of leg ``L`` (its ball and neck) against the platform: joined to it by the
  rotule (spherical joint), they never separate; the socket's contact with the neck is the
  rotule tilt limit (:mod:`smarpod_pin.limits`), which the socket's opening is derived from
  (:func:`smarpod_pin.dimensions.socket`). The slide's rail, on the same body, is checked
  against the platform like a stage.

Each checked pair knows what it rests on (:attr:`CollisionChecker.pair_basis`): the named
dimensions that size its two shapes, with their status (:attr:`Assembly.basis
<smarpod_pin.assembly.Assembly.basis>`); a :class:`Collision` carries them and says which were
assumed or measured.

A pair collides when coal's collision test (through Pinocchio) says so, with the GJK
tolerance :data:`GJK_TOLERANCE` (1e-10 m): coal then reports a collision when the shapes
touch or overlap, to coal's precision (about 1e-10 m for boxes and spheres, 1e-7 m for the
platform disc; :mod:`~smarpod_pin.workspace.collision_shapes` gives the measurements).
Coal's default tolerance, 1e-6 m, lets GJK stop early and report no collision: it missed
overlaps of up to 1 mm in 5 to 8 of 1e4 poses of the workspace sweeps
(tests/test_collision_verdicts.py, benchmarks/bench_collisions.py). A pair's penetration
depth [m] is :math:`-d` with :math:`d` the signed distance of
:func:`pinocchio.computeDistance` (coal's GJK/EPA, ``gjk_tolerance`` and ``epa_tolerance``
1e-6 m by default), floored at 0.

**Batches** (:meth:`CollisionChecker.in_collision_batch`, :meth:`~CollisionChecker.colliding_batch`,
:meth:`~CollisionChecker.penetrations_batch`, behind every reachability sweep) decide
each pair first by exact tests (:mod:`smarpod_pin.workspace.collision_shapes`: a broad
phase of bounding spheres and axis-aligned boxes, then separating axes for two boxes,
closest points for a box and a sphere, distances of spheres, the axis gap of a box and a
cylinder), in C (``csrc/collision.c``, :data:`smarpod_pin.compiled.COLLISION`) or
vectorised with numpy without a C compiler; a pair within its band of contact goes to
coal (1e-9 m for boxes and spheres, 1.8e-6 m with the platform disc: coal's own precision,
:mod:`~smarpod_pin.workspace.collision_shapes`). Outside the bands the exact tests and coal
agree, so the verdicts are coal's: the single-pose methods
(:meth:`~CollisionChecker.in_collision`, :meth:`~CollisionChecker.penetrations`, one coal
pass over every pair) are their reference, tested equal on 1e5 poses. Penetration
depths are computed, by coal as above, only for the pairs found colliding.

The Pinocchio ``Data`` and ``GeometryData`` are created once per thread and reused
by every call (the checker can be shared by the threads of a Dask worker); coal's
GJK starts from its default guess at every call, so an answer does not depend on the
configurations checked before it. The batch kernels work on arrays made by each call.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array
from ..assembly import BASE_PLATE, SOCKET, Assembly
from ..compiled import COLLISION, Kernels, kernels
from ..dimensions import ROTULE_PARTS
from ..exceptions import ArgumentTypeError, basis_note
from ..scene import SCENE_CATEGORIES, Scene, robot_object_kinds, scene_pairs
from . import collision_shapes as shapes
from .collision_shapes import COLLIDES, FREE, GJK_TOLERANCE, UNDECIDED, CollisionTables, collision_tables

#: Precision [m] of the scene pairs' distances (coal's GJK and EPA tolerances on those pairs;
#: the robot's own pairs keep coal's defaults for their penetration depths).
CLEARANCE_TOLERANCE: float = 1e-9
#: Categories of the robot's own checked pairs.
ROBOT_CATEGORIES: tuple[str, ...] = ("leg-leg", "leg-platform", "platform-base", "leg-base")
#: Categories of every checked pair: the robot's, then the scene's (:mod:`smarpod_pin.scene`).
ACTIVE_CATEGORIES: tuple[str, ...] = (*ROBOT_CATEGORIES, *SCENE_CATEGORIES)
#: Without the compiled kernels, batches of fewer poses go through coal pose by pose: the
#: numpy path's fixed cost (about 1 ms) is not worth it for them; the verdicts are the same.
SMALL_BATCH = 128


def kernel_module() -> Kernels | None:
    """The compiled collision kernels (:data:`smarpod_pin.compiled.COLLISION`), or ``None`` without a
    C compiler (loaded on the first call)."""
    return kernels(COLLISION)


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
    #: The named dimensions of both shapes with their status (``(("platform_radius", "assumed"), ...)``).
    basis: tuple[tuple[str, str], ...] = ()

    def __str__(self) -> str:
        return (f"{self.first} collides with {self.second}: penetration {self.penetration:.6g} {self.unit}"
                f"{basis_note(self.basis)}")


def pair_collision(
    names: tuple[tuple[str, str], ...], basis: tuple[tuple[tuple[str, str], ...], ...], k: int, depth: float
) -> Collision:
    """The :class:`Collision` of pair ``k`` (``names[k]``) at penetration ``depth`` [m], carrying
    what the pair rests on (``basis[k]``, :attr:`CollisionChecker.pair_basis`; none if ``basis``
    is empty): the reason of the single-pose and the batch paths alike."""
    a, b = names[k]
    return Collision(a, b, depth, basis=basis[k] if basis else ())


@dataclass(frozen=True)
class PairDistance:
    """The signed distance of one scene pair (negative: penetration depth).

    Attributes:
        first, second: The pair's geometry names (the scene body first).
        distance: Signed distance [m] (coal's GJK/EPA to :data:`CLEARANCE_TOLERANCE`).
        unit: ``"m"``.
    """

    first: str
    second: str
    distance: float
    unit: str = "m"

    def __str__(self) -> str:
        return f"{self.first} | {self.second}: {self.distance:.6g} {self.unit}"


@dataclass(frozen=True)
class Clearance:
    """The clearance of a pose: the smallest signed distance over the scene's pairs.

    Attributes:
        distance: The smallest signed distance [m]; negative: the deepest penetration;
            ``inf`` when the scene has no pair (no scene, or nothing that can meet).
        first, second: The closest pair's names (``None`` without a pair).
        pairs: Every scene pair with its distance (:class:`PairDistance`), in the
            checker's pair order.
        unit: ``"m"``.
    """

    distance: float
    first: str | None
    second: str | None
    pairs: tuple[PairDistance, ...] = ()
    unit: str = "m"

    def __str__(self) -> str:
        if self.first is None:
            return "clearance: no scene pair"
        return f"clearance {self.distance:.6g} {self.unit} ({self.first} | {self.second})"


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
    """``(kind, leg)`` of each geometry object: kind in base, mount, stage, rotule_body, platform, socket
    (a leg's socket, on the platform)."""
    joint_leg: dict[int, tuple[str, bool]] = {}
    for leg in asm.legs:
        for k, j in enumerate(leg.joint_ids):
            joint_leg[j] = (leg.name, k == 2)
    out = []
    for go in gm.geometryObjects:
        j = go.parentJoint
        if j == asm.platform_joint_id:
            leg = next((lg.name for lg in asm.legs if go.name == f"{lg.name}_{SOCKET}"), "")
            out.append(("socket", leg) if leg else ("platform", ""))
        elif j in joint_leg:
            name, on_passive = joint_leg[j]
            rotule = on_passive and go.name[len(name) + 1:] in ROTULE_PARTS
            out.append(("rotule_body" if rotule else "stage", name))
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
    on_platform = {"platform", "socket"}
    if ka in on_platform and kb in on_platform:
        return "excluded", "both on the platform: their relative placement never changes"
    kinds = {ka, kb}
    if la and la == lb:
        if kinds == {"socket", "rotule_body"}:
            return "excluded", (
                f"the socket of rotule {la} holds its ball: its contact with the neck is the rotule tilt "
                "limit (the socket's opening is derived from it)"
            )
        return "excluded", (
            f"same leg {la}: its parts ride on each other (stage on stage, rail on block, ball in "
            "socket); contacts within a leg are not modelled (the assumed layout runs the slide's "
            "rail through its stages' outline)"
        )
    if "platform" in kinds and "rotule_body" in kinds:
        leg = la or lb
        return "excluded", (
            f"the rigid body of rotule {leg} is joined to the platform by the rotule (spherical "
            "joint, the ball held by its socket): they never separate; the socket's contact with "
            "the neck is the rotule tilt limit"
        )
    if kinds & on_platform and "base" in kinds:
        return "platform-base", "the platform against the base plate"
    if kinds & on_platform:
        return "leg-platform", f"leg {la if ka not in on_platform else lb} against the platform"
    if "base" in kinds:
        return "leg-base", f"leg {la or lb} against the base plate"
    return "leg-leg", f"leg {la} against leg {lb}"


def _box_or_sphere(geometry: Any) -> bool:
    return isinstance(geometry, (coal.Box, coal.Sphere))


def history_free(gdata: pin.GeometryData) -> pin.GeometryData:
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


def _exact_verdicts(gdata: pin.GeometryData) -> pin.GeometryData:
    """Collision requests with :data:`GJK_TOLERANCE`: a verdict is the geometry's (module docstring).

    The distance requests keep coal's defaults (penetration depths as before, to 1e-6 m).
    """
    for req in gdata.collisionRequests:
        req.gjk_tolerance = GJK_TOLERANCE
    return gdata


class CollisionChecker:
    """Collision checks of the SmarPod's bodies (coal, through Pinocchio; exact tests in batches).

    Args:
        assembly: The robot's :class:`~smarpod_pin.assembly.Assembly`. Its collision
            model is copied; the robot's own is not modified.
        kernel: Batches through the compiled C kernel: ``None`` (default) when it builds or is
            in the cache, ``True`` always (``ImportError`` without a C compiler), ``False``
            never (the numpy path; coal pose by pose below :data:`SMALL_BATCH` poses). Same
            verdicts either way (module docstring).

    Attributes:
        model: The Pinocchio model (shared with the robot).
        geometry_model: The checker's copy of the collision model, holding exactly
            the checked pairs.
        pairs: Every checked pair (:class:`CollisionPairInfo`), in the order of
            ``geometry_model.collisionPairs``.
        excluded: Every excluded pair with its reason.
        tables: The exact tests' arrays (``None`` when a joint type has none: coal for every pose).
    """

    def __init__(self, assembly: Assembly, kernel: bool | None = None, scene: Scene | None = None) -> None:
        if kernel is True:
            kernels(COLLISION, True)  # ImportError without a C compiler
        if scene is not None and not isinstance(scene, Scene):
            raise ArgumentTypeError("scene", scene, "a smarpod_pin.Scene")
        self._kernel_choice = kernel
        self.model = assembly.model
        self.scene: Scene = Scene() if scene is None else scene
        gm = assembly.collision_model.copy()
        gm.removeAllCollisionPairs()
        owners = _owners(assembly, gm)
        active: list[tuple[int, int, str, str]] = []
        excluded: list[tuple[int, int, str]] = []
        for i in range(gm.ngeoms):
            for j in range(i + 1, gm.ngeoms):
                cat, reason = classify_pair(owners[i], owners[j])
                if cat == "excluded":
                    excluded.append((i, j, reason))
                else:
                    active.append((i, j, cat, reason))
        # The scene's bodies (samples on the platform joint, obstacles on the universe) and
        # their pairs (smarpod_pin.scene.scene_pairs: never a sample against the platform).
        robot_objects = robot_object_kinds(assembly, gm)
        jMp = self.model.frames[assembly.platform_frame_id].placement
        for go in self.scene.geometry_objects(assembly.platform_joint_id, jMp, assembly.platform_frame_id):
            gm.addGeometryObject(go)
        n_robot = len(owners)
        for sp in scene_pairs(self.scene, robot_objects):
            active.append((gm.getGeometryId(sp.first), gm.getGeometryId(sp.second), sp.category, sp.reason))
        names = [go.name for go in gm.geometryObjects]
        #: Indices (in the checker's geometry model) of the scene's bodies.
        self.scene_geometries: tuple[int, ...] = tuple(range(n_robot, gm.ngeoms))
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
        # The exact tests are verified on boxes, spheres and the platform disc; a scene's
        # cylinders, cones and meshes go to coal (broad phase first).
        coal_only = {g for g in self.scene_geometries if not _box_or_sphere(gm.geometryObjects[g].geometry)}
        self.tables: CollisionTables | None = collision_tables(self.model, gm, coal_only)
        basis = assembly.basis
        #: What each checked pair rests on: the named dimensions of its two shapes and their status
        #: (:attr:`Assembly.basis <smarpod_pin.assembly.Assembly.basis>`; a scene body's are none).
        self.pair_basis: tuple[tuple[tuple[str, str], ...], ...] = tuple(
            tuple(dict.fromkeys((*basis.get(p.first, ()), *basis.get(p.second, ())))) for p in self.pairs
        )
        #: Indices (in :attr:`pairs`) of the pairs with a scene body (the clearance's pairs).
        self.scene_pairs: tuple[int, ...] = tuple(
            k for k, p in enumerate(self.pairs) if p.category in SCENE_CATEGORIES
        )

    def _home_distances(self, asm: Assembly, pairs: list[tuple[int, int]]) -> NDArray:
        gm = self.geometry_model.copy()
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = history_free(pin.GeometryData(gm))
        data = self.model.createData()
        pin.updateGeometryPlacements(self.model, data, gm, gd, pin.neutral(self.model))
        return np.array([pin.computeDistance(gm, gd, k).min_distance for k in range(len(pairs))])

    # -- pickling (Dask): the per-thread Pinocchio datas are rebuilt where the checker lands
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_local"]
        state.pop("_ctables", None)  # C pointers: rebuilt where the checker lands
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
            gdata = _exact_verdicts(history_free(pin.GeometryData(self.geometry_model)))
            for k in self.scene_pairs:
                req = gdata.distanceRequests[k]
                req.gjk_tolerance = CLEARANCE_TOLERANCE
                req.epa_tolerance = CLEARANCE_TOLERANCE
            loc.gdata = gdata
        return loc.data, loc.gdata

    @cached_property
    def pair_names(self) -> tuple[tuple[str, str], ...]:
        """``(first, second)`` geometry names of each checked pair."""
        return tuple((p.first, p.second) for p in self.pairs)

    @property
    def n_pairs(self) -> int:
        """Number of checked pairs."""
        return len(self.pairs)

    def _q(self, q_pin: ArrayLike) -> NDArray:
        return finite_array("q_pin", q_pin, (self.model.nq,), f"({self.model.nq},)")

    # -- one pose: one coal pass over every pair (the reference of the batches) ---------------
    def in_collision(self, q_pin: ArrayLike) -> bool:
        """Whether any checked pair collides in configuration ``q_pin`` (nq,); stops at the first."""
        data, gdata = self.thread_datas
        return bool(pin.computeCollisions(self.model, data, self.geometry_model, gdata, self._q(q_pin), True))

    def penetrations(self, q_pin: ArrayLike) -> NDArray:
        """Penetration depth (P,) [m] of each checked pair in ``q_pin``; ``nan`` where it does not collide."""
        return self._penetrations(self._q(q_pin))

    def _colliding(self, q_pin: NDArray) -> NDArray:
        """(P,) bool: coal's verdict on every checked pair."""
        data, gdata = self.thread_datas
        pin.computeCollisions(self.model, data, self.geometry_model, gdata, q_pin, False)
        return np.array([res.isCollision() for res in gdata.collisionResults], dtype=bool)

    def _penetrations(self, q_pin: NDArray) -> NDArray:
        data, gdata = self.thread_datas
        out = np.full(self.n_pairs, np.nan)
        if not pin.computeCollisions(self.model, data, self.geometry_model, gdata, q_pin, False):
            return out
        for k, res in enumerate(gdata.collisionResults):
            if res.isCollision():
                out[k] = self._depth(gdata, k)
        return out

    def _depth(self, gdata: pin.GeometryData, k: int) -> float:
        """Penetration depth [m] of colliding pair ``k`` at the placements in ``gdata``: ``max(0, -d)``."""
        return max(0.0, -pin.computeDistance(self.geometry_model, gdata, k).min_distance)

    def collisions(self, q_pin: ArrayLike) -> list[Collision]:
        """Every colliding checked pair in configuration ``q_pin`` (nq,), with its penetration [m]."""
        return self.collisions_of(self.penetrations(q_pin))

    def collisions_of(self, penetrations: NDArray) -> list[Collision]:
        """The :class:`Collision` of every pair with a depth in ``penetrations`` (P,) [m] (``nan``: none)."""
        return [pair_collision(self.pair_names, self.pair_basis, k, float(penetrations[k]))
                for k in np.flatnonzero(~np.isnan(penetrations)).tolist()]

    # -- clearance: signed distances of the scene's pairs -----------------------------------
    def clearance(self, q_pin: ArrayLike) -> Clearance:
        """The :class:`Clearance` of configuration ``q_pin`` (nq,): every scene pair's distance."""
        q = self._q(q_pin)
        if not self.scene_pairs:
            return Clearance(float("inf"), None, None, ())
        data, gdata = self.thread_datas
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, gdata, q)
        gm = self.geometry_model
        d = [pin.computeDistance(gm, gdata, k).min_distance for k in self.scene_pairs]
        pairs = tuple(
            PairDistance(self.pairs[k].first, self.pairs[k].second, float(v))
            for k, v in zip(self.scene_pairs, d)
        )
        best = int(np.argmin(d))
        return Clearance(float(d[best]), pairs[best].first, pairs[best].second, pairs)

    def clearance_batch(self, q_pins: ArrayLike) -> tuple[NDArray, NDArray]:
        """Clearances (N,) [m] of configurations ``q_pins`` (N, nq) and their closest pair (N,).

        The pair is an index into :attr:`pairs` (``-1`` without scene pairs, the clearance
        then ``inf``). Per pose, the pairs are taken in the order of a lower bound of their
        distance (their bounding spheres, placed for every pose at once) and coal's distance
        is computed until the next lower bound exceeds the smallest distance found: the
        minimum is exact (coal's, to :data:`CLEARANCE_TOLERANCE`), not approximated.
        """
        Q, _ = self._batch(q_pins, None)
        n = Q.shape[0]
        dist = np.full(n, np.inf)
        which = np.full(n, -1, dtype=np.int64)
        sp = np.array(self.scene_pairs, dtype=np.int64)
        if sp.size == 0 or n == 0:
            return dist, which
        lower = self._distance_bounds(Q, sp)  # (N, S) lower bounds [m]
        order = np.argsort(lower, axis=1)
        data, gdata = self.thread_datas
        gm = self.geometry_model
        for i in range(n):  # coal answers one pair at a time: a loop over the poses
            pin.updateGeometryPlacements(self.model, data, gm, gdata, Q[i])
            best, arg = np.inf, -1
            for s in order[i]:
                if lower[i, s] > best:
                    break
                d = pin.computeDistance(gm, gdata, int(sp[s])).min_distance
                if d < best:
                    best, arg = d, int(sp[s])
            dist[i], which[i] = best, arg
        return dist, which

    def _distance_bounds(self, Q: NDArray, sp: NDArray) -> NDArray:
        """Lower bounds (N, S) [m] of the scene pairs' distances (boxes and bounding spheres)."""
        tb = self.tables
        if tb is None:
            return np.full((Q.shape[0], sp.size), -np.inf)
        return shapes.distance_lower_bounds(Q, tb, self._first[sp], self._second[sp], CLEARANCE_TOLERANCE)

    # -- batches: the exact tests first, coal within the band -------------------------------
    @property
    def uses_kernel(self) -> bool:
        """``True`` when batches use the compiled kernel (``kernel=None``: whenever it loads)."""
        return self.tables is not None and self._kernel_choice is not False and kernel_module() is not None

    def _path(self, n: int) -> tuple[str, Kernels | None]:
        """How ``n`` poses are judged: ``("kernel", kernels)``, ``("numpy", None)`` or ``("coal", None)``."""
        if self.tables is None:
            return "coal", None
        kern = None if self._kernel_choice is False else kernels(COLLISION, self._kernel_choice)
        if kern is not None:
            return "kernel", kern
        return ("numpy" if n >= SMALL_BATCH else "coal"), None

    def _c_tables(self, kern: Kernels) -> tuple[Any, ...]:
        """The tables' arguments of the C ``pair_states`` (pointers and sizes; made once, not pickled)."""
        got = self.__dict__.get("_ctables")
        if got is None:
            tb = self.tables
            assert tb is not None  # the callers check
            p = kern.ptr
            i64 = "int64_t[]"
            got = (
                p(shapes.EDGE_START), p(shapes.EDGE_END), p(shapes.FACE_EDGES, i64), tb.joint_parent.shape[0],
                p(tb.joint_parent, i64), p(tb.joint_type, i64), p(tb.joint_axis), p(tb.joint_idx_q, i64),
                p(tb.joint_rotation), p(tb.joint_translation), tb.geom_joint.shape[0], p(tb.geom_joint, i64),
                p(tb.geom_rotation), p(tb.geom_translation), p(tb.geom_kind, i64), p(tb.geom_size),
                p(tb.geom_radius), p(tb.geom_centre), tb.n_pairs, p(tb.pair_first, i64),
                p(tb.pair_second, i64), p(tb.pair_kind, i64), p(tb.pair_band),
            )
            self.__dict__["_ctables"] = got
        return got

    def _batch(self, q_pins: ArrayLike, mask: ArrayLike | None) -> tuple[NDArray, NDArray]:
        """Checked configurations (N, nq) and the mask (N,) bool of those to judge."""
        nq = self.model.nq
        Q = np.ascontiguousarray(finite_array("q_pins", q_pins, (None, nq), f"(N, {nq})"))
        if mask is None:
            return Q, np.ones(Q.shape[0], dtype=bool)
        m = np.asarray(mask)
        if m.shape != (Q.shape[0],):
            from ..exceptions import ShapeError

            raise ShapeError("mask", f"({Q.shape[0]},) bool", m.shape)
        return Q, m.astype(bool)

    def pair_states(self, q_pins: ArrayLike, mask: ArrayLike | None = None, stop_at_first: bool = False,
                    kernel: bool | None = None) -> NDArray:
        """States (N, P) int8 of the exact tests (:mod:`~smarpod_pin.workspace.collision_shapes`).

        :data:`~smarpod_pin.workspace.collision_shapes.FREE` (0),
        :data:`~smarpod_pin.workspace.collision_shapes.COLLIDES` (1) or
        :data:`~smarpod_pin.workspace.collision_shapes.UNDECIDED` (2, coal decides) per pair;
        rows outside ``mask`` are ``FREE``. ``stop_at_first``: the compiled kernel leaves a
        pose's pairs after its first ``COLLIDES`` ``FREE`` (enough for a verdict).
        ``kernel``: ``None`` the checker's choice, ``True`` the compiled kernel, ``False``
        the numpy path (whatever the batch size).
        """
        if self.tables is None:
            raise NotImplementedError("this model has a joint type the exact tests do not cover")
        Q, m = self._batch(q_pins, mask)
        if kernel is None:
            kern = self._path(int(m.sum()))[1]  # a small batch: the numpy path (same states)
        elif kernel:
            kern = kernels(COLLISION, True)
        else:
            kern = None
        return self._states(Q, m, stop_at_first, kern)

    def _states(self, Q: NDArray, mask: NDArray, stop_at_first: bool, kern: Kernels | None) -> NDArray:
        tables = self.tables
        if tables is None:  # pragma: no cover - the callers check
            raise NotImplementedError("this model has a joint type the exact tests do not cover")
        if kern is not None:
            n, nq = Q.shape
            out = np.empty((n, self.n_pairs), dtype=np.int8)
            Qc = np.ascontiguousarray(Q, dtype=np.float64)
            m = np.ascontiguousarray(mask, dtype=np.bool_)
            if kern.lib.pair_states(
                kern.ptr(Qc), n, nq, kern.ptr(m, "uint8_t[]"), bool(stop_at_first), shapes.ILL_CONDITIONED,
                *self._c_tables(kern), kern.ptr(out, "int8_t[]"),
            ):
                raise MemoryError("the collision kernel's scratch (a few KB) could not be allocated")
            return out
        out = np.zeros((Q.shape[0], self.n_pairs), dtype=np.int8)
        out[mask] = shapes.pair_states(Q[mask], tables)
        return out

    def _judge(self, Q: NDArray, mask: NDArray, stop_at_first: bool) -> NDArray | None:
        """The states of ``Q`` by the chosen path, or ``None`` when coal judges pose by pose."""
        path, kern = self._path(int(mask.sum()))
        return None if path == "coal" else self._states(Q, mask, stop_at_first, kern)

    def _placed(self, q_pin: NDArray) -> pin.GeometryData:
        """This thread's ``GeometryData`` placed at ``q_pin`` (Pinocchio's forward kinematics)."""
        data, gdata = self.thread_datas
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, gdata, q_pin)
        return gdata

    def in_collision_batch(self, q_pins: ArrayLike, mask: ArrayLike | None = None) -> NDArray:
        """(N,) bool: whether any checked pair collides in each configuration ``q_pins`` (N, nq).

        The exact tests, stopping at a pose's first certain collision; coal for the poses
        left with pairs within the band only. ``mask``: only where ``True`` (the others ``False``).
        """
        Q, m = self._batch(q_pins, mask)
        out = np.zeros(Q.shape[0], dtype=bool)
        states = self._judge(Q, m, True)
        if states is None:
            for n in np.flatnonzero(m):
                out[n] = self.in_collision(Q[n])
            return out
        out[:] = (states == COLLIDES).any(axis=1)
        for n in np.flatnonzero(~out & (states == UNDECIDED).any(axis=1)):
            gdata = self._placed(Q[n])
            out[n] = any(pin.computeCollision(self.geometry_model, gdata, int(k))
                         for k in np.flatnonzero(states[n] == UNDECIDED))
        return out

    def colliding_batch(self, q_pins: ArrayLike, mask: ArrayLike | None = None) -> NDArray:
        """(N, P) bool: coal's verdict on each checked pair of configurations ``q_pins`` (N, nq).

        The exact tests; coal for the pairs within the band only. ``mask``: only where ``True``.
        """
        Q, m = self._batch(q_pins, mask)
        states = self._judge(Q, m, False)
        out = np.zeros((Q.shape[0], self.n_pairs), dtype=bool)
        if states is None:
            for n in np.flatnonzero(m):
                out[n] = self._colliding(Q[n])
            return out
        out[:] = states == COLLIDES
        for n in np.flatnonzero((states == UNDECIDED).any(axis=1)):
            gdata = self._placed(Q[n])
            for k in map(int, np.flatnonzero(states[n] == UNDECIDED)):
                out[n, k] = pin.computeCollision(self.geometry_model, gdata, k)
        return out

    def penetrations_batch(self, q_pins: ArrayLike, mask: ArrayLike | None = None) -> NDArray:
        """Penetrations (N, P) [m] of configurations ``q_pins`` (N, nq); ``nan`` where free.

        The exact tests first; then, for the poses with a colliding or undecided pair only,
        Pinocchio's placements, coal's verdict on the undecided pairs and coal's distance
        on the colliding ones: the values of :meth:`penetrations`, pose by pose
        (``mask``: only where ``True``; the others stay ``nan``).
        """
        Q, m = self._batch(q_pins, mask)
        out = np.full((Q.shape[0], self.n_pairs), np.nan)
        rows, pairs, depths = self.penetration_entries(Q, m)
        out[rows, pairs] = depths
        return out

    def penetration_entries(self, q_pins: ArrayLike, mask: ArrayLike | None = None) -> tuple[NDArray, ...]:
        """The colliding pairs of configurations ``q_pins`` (N, nq): ``(rows, pairs, depths)``.

        :meth:`penetrations_batch` without its (N, P) array: each colliding pair's pose
        index (N,), pair index and penetration depth [m], sorted by pose then pair (the
        memory follows the answer: a few entries where poses collide, nothing else).
        """
        Q, m = self._batch(q_pins, mask)
        rows_out: list[int] = []
        pairs_out: list[int] = []
        depths: list[float] = []
        states = self._judge(Q, m, False)
        if states is None:
            for n in np.flatnonzero(m).tolist():
                pen = self._penetrations(Q[n])
                for k in np.flatnonzero(~np.isnan(pen)).tolist():
                    rows_out.append(n)
                    pairs_out.append(k)
                    depths.append(float(pen[k]))
        else:
            rows, cols = np.nonzero(states != FREE)  # row by row
            certain = (states[rows, cols] == COLLIDES).tolist()
            placed = -1
            for n, k, sure in zip(rows.tolist(), cols.tolist(), certain):
                if n != placed:
                    gdata, placed = self._placed(Q[n]), n
                if sure or pin.computeCollision(self.geometry_model, gdata, k):
                    rows_out.append(n)
                    pairs_out.append(k)
                    depths.append(self._depth(gdata, k))
        return (np.array(rows_out, dtype=np.int64), np.array(pairs_out, dtype=np.int64),
                np.array(depths, dtype=float))
