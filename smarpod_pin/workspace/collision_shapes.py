r"""Exact pair tests of the collision checker, vectorised with numpy, and the tables they read.

The batch verdicts of :class:`~smarpod_pin.workspace.collisions.CollisionChecker` are
decided here, or by the same tests in C (``csrc/collision.c``,
:data:`smarpod_pin.compiled.COLLISION`); only the pairs these tests leave
undecided (within a band of contact, :data:`BAND` or :func:`curved_band`) go to coal.

**Placements.** The Pinocchio tree is evaluated as Pinocchio does it, in the base frame
``B`` [m]: :math:`{}^B M_i = {}^B M_{\lambda(i)}\, ({}^{\lambda(i)} M_i^0\, M_J(q))` with
:math:`M_J = (I, a\, q)` for a prismatic joint (unit axis :math:`a`, any direction) and
:math:`M_J = (R(\mathbf q), t)` for a free flyer (the quaternion :math:`(x, y, z, w)` read
with Eigen's formula), then :math:`{}^B M_g = {}^B M_{j(g)}\, {}^{j(g)} M_g` for each
geometry object. Other joint types have no tables (the checker then keeps coal).

**Exact tests** (box: centre :math:`t`, axes :math:`R = [A_1 A_2 A_3]`, half-sides
:math:`h`; sphere: centre :math:`c`, radius :math:`r`; cylinder: centre :math:`c`, axis
:math:`n`, radius :math:`r`, half-length :math:`\ell`; all lengths in m):

- sphere-sphere: the signed distance :math:`m = \lVert c_2 - c_1\rVert - r_1 - r_2`;
- box-sphere: with :math:`p = R^\top (c - t)`, the signed distance
  :math:`m = \lVert p - \mathrm{clamp}(p, -h, h)\rVert - r` outside the box,
  :math:`m = -\min_k (h_k - |p_k|) - r` inside;
- box-box: the separating-axis theorem. Along a unit axis :math:`u` the projections are
  apart by :math:`m(u) = |u \cdot T| - \sum_k h_{A,k} |u \cdot A_k| - \sum_k h_{B,k}
  |u \cdot B_k|` (:math:`T = t_B - t_A`), and :math:`m` is its largest value over the face
  normals (3 + 3) and the normalised edge products :math:`A_i \times B_j` (9). For
  :math:`m > 0` it is a lower bound of the distance (any axis is); for :math:`m < 0`,
  :math:`-m` is the exact penetration depth (the facets of the Minkowski difference of
  two boxes have these 15 normals; an exactly zero product, parallel edges, is no facet
  normal). An edge product of norm :math:`0 < s <` :data:`ILL_CONDITIONED` is left out
  (normalising it costs an angular error of about :math:`\epsilon / s`) and forbids the
  collision claim;
- box-cylinder: the box meets the cylinder iff the polygon
  :math:`\Pi(B \cap S)` (:math:`S` the slab :math:`|n \cdot (x - c)| \le \ell`,
  :math:`\Pi` the projection along :math:`n`) comes within :math:`r` of the axis:
  :math:`\rho^\star = \min_{x \in B \cap S} \lVert (x - c) - (n \cdot (x - c))\, n\rVert
  \le r`. :math:`\rho^\star = 0` when the axis segment crosses the box; otherwise the
  closest point lies on an edge of :math:`B \cap S`: a box edge clipped to the slab, or
  the section of a box face by a slab plane (the segment between the points, two at most,
  where that plane cuts the face's edges), and the minimum over these segments is exact.

**States.** With the pair's band :math:`b` a pair is :data:`FREE` when its shapes are
provably more than :math:`b` apart (bounding spheres or axis-aligned boxes apart by more
than :math:`b`, :math:`m > b`, or for a cylinder :math:`B \cap C_{+b} = \emptyset` with
:math:`C_{+b}` of radius :math:`r + b` and half-length :math:`\ell + b`, which holds the
cylinder's :math:`b`-neighbourhood), :data:`COLLIDES` when they provably penetrate by more
than :math:`b` (:math:`m < -b`, or :math:`B_{-b} \cap C_{-b} \ne \emptyset` for the shapes
eroded by :math:`b`: a common point of the eroded shapes has its ball of radius :math:`b`
in both), else :data:`UNDECIDED`.

**Bands.** Outside its band a pair's verdict is the geometry's, and it must be coal's
(the checker's reference, through Pinocchio) there. Coal's GJK reports a collision when it
encloses the origin or its distance estimate is at most its threshold (1e-12 m; it resolves
gaps down to about 1e-10 times the shapes' size: measured, 2 cm boxes 2e-12 m apart are
reported colliding), and never estimates shapes closer than they are. It stops early once
its simplex passes within its tolerance (:data:`GJK_TOLERANCE`, 1e-10 m for the checker)
of the origin and then reports that distance, no collision: a miss, for overlaps, as rare as
the tolerance over the shapes' size (about 1e-8 per test; with coal's default 1e-6 m it
missed overlaps of up to 1 mm in 5 of 1e4 poses of a wide sweep). A smaller tolerance is
past GJK's arithmetic: at 1e-12 m it reported faces 1 to 2.4 nm apart as colliding (6 of 1e5
poses of the tests' sweep, parallel faces).

- Boxes and spheres: :data:`BAND` = 1e-9 m, ten times the tolerance. Coal's box and
  sphere supports are exact (its box-sphere and sphere-sphere distances analytic); the
  tests' rounding errors are about 1e-16 m (coordinates of 1e-1 m, a few products with unit
  vectors) and a well-conditioned edge axis moves :math:`m` by at most
  :math:`0.2\ \mathrm{m} \times \epsilon /` :data:`ILL_CONDITIONED` :math:`\approx` 4e-13 m.
- A cylinder (or any other curved shape): :func:`curved_band`, 1.8e-6 m for the 22 mm disc.
  Coal's cylinder support zeroes the components of GJK's direction below 1e-12 in absolute
  value while that direction's length is GJK's current distance, so near contact its
  verdict is off (measured: pairs 2.6e-8 m deep reported 2.5e-8 m apart at every tolerance).

Pairs inside the bands (mostly stages of two legs sliding on each other's faces at an
exactly zero gap) are rare and go to coal.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

# -- codes shared with the compiled kernel --------------------------------------------------
FREE, COLLIDES, UNDECIDED = 0, 1, 2  #: pair states (int8)
KIND_BOX, KIND_SPHERE, KIND_CYLINDER, KIND_OTHER = 0, 1, 2, 3  #: geometry kinds
JOINT_FIXED, JOINT_PRISMATIC, JOINT_FREE_FLYER = 0, 1, 2  #: joint types (0: the universe)
PAIR_BOX_BOX, PAIR_BOX_SPHERE, PAIR_SPHERE_SPHERE, PAIR_BOX_CYLINDER, PAIR_OTHER = 0, 1, 2, 3, 4

#: GJK tolerance [m] of the checker's collision requests (module docstring; coal's default is 1e-6 m).
GJK_TOLERANCE = 1e-10
#: Band [m] around contact inside which coal decides a pair of boxes and spheres (module docstring).
BAND = 10.0 * GJK_TOLERANCE
#: Eigen's ``dummy_precision`` (double), the absolute threshold coal's cylinder support applies
#: to the components of GJK's (unnormalised) direction.
COAL_PRECISION = 1e-12
#: Norm of an edge product below which it cannot support a box-box collision claim.
ILL_CONDITIONED = 1e-4
#: Poses per block of the numpy path (bounds its memory to a few MB).
CHUNK = 4096

_PRISMATIC_AXES = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
_NEXT, _NEXT2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # i + 1, i + 2 (mod 3)


def _box_edges() -> tuple[NDArray, NDArray, NDArray]:
    """The unit box's 12 edges (start and end signs, (12, 3) each) and the 4 edges of each of its 6 faces."""
    start, end = [], []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for si in (-1.0, 1.0):
            for sj in (-1.0, 1.0):
                s = np.zeros(3)
                s[i], s[j] = si, sj
                s0, s1 = s.copy(), s.copy()
                s0[k], s1[k] = -1.0, 1.0
                start.append(s0)
                end.append(s1)
    S0, S1 = np.array(start), np.array(end)
    faces = [[e for e in range(12) if S0[e, f] == sign and S1[e, f] == sign]
             for f in range(3) for sign in (-1.0, 1.0)]
    return S0, S1, np.array(faces, dtype=np.int64)


#: Edges of the box [-h, h]^3: start and end corners as signs of h, and the 4 edges of each face.
EDGE_START, EDGE_END, FACE_EDGES = _box_edges()


@dataclass(frozen=True, eq=False)
class CollisionTables:
    r"""The model's joints, shapes and checked pairs as arrays (the kernels' input).

    Attributes:
        joint_parent: (J,) parent joint of each joint (the universe first).
        joint_type: (J,) :data:`JOINT_FIXED`, :data:`JOINT_PRISMATIC` or :data:`JOINT_FREE_FLYER`.
        joint_axis: (J, 3) prismatic axis in the parent joint frame, :math:`R^0 a`.
        joint_idx_q: (J,) first index of the joint in ``q_pin``.
        joint_rotation: (J, 3, 3) rotation of the joint placement :math:`{}^{\lambda}M^0_i`.
        joint_translation: (J, 3) its translation [m].
        geom_joint: (G,) parent joint of each geometry object.
        geom_rotation: (G, 3, 3) rotation of its placement in the joint frame.
        geom_translation: (G, 3) its translation [m].
        geom_kind: (G,) :data:`KIND_BOX` ... :data:`KIND_OTHER`.
        geom_size: (G, 3) [m]: box half-sides; sphere ``(r, 0, 0)``; cylinder ``(r, l, 0)``.
        geom_radius: (G,) [m] radius of the bounding sphere.
        geom_centre: (G, 3) [m] its centre in the geometry frame.
        pair_first: (P,) geometry index of each pair's first shape, the box in a box-sphere
            or box-cylinder pair (so not always the collision pair's order).
        pair_second: (P,) the other shape.
        pair_kind: (P,) :data:`PAIR_BOX_BOX` ... :data:`PAIR_OTHER`.
        pair_band: (P,) [m] band of each pair: :data:`BAND`, or :func:`curved_band` of its
            curved shape's bounding radius (a cylinder, or a shape only coal tests).
    """

    joint_parent: NDArray
    joint_type: NDArray
    joint_axis: NDArray
    joint_idx_q: NDArray
    joint_rotation: NDArray
    joint_translation: NDArray
    geom_joint: NDArray
    geom_rotation: NDArray
    geom_translation: NDArray
    geom_kind: NDArray
    geom_size: NDArray
    geom_radius: NDArray
    geom_centre: NDArray
    pair_first: NDArray
    pair_second: NDArray
    pair_kind: NDArray
    pair_band: NDArray

    @property
    def n_pairs(self) -> int:
        """Number of checked pairs."""
        return int(self.pair_kind.shape[0])


def _joint_rows(model: pin.Model) -> tuple[NDArray, NDArray] | None:
    """``(type, axis in the joint frame)`` of every joint, or ``None`` if one has no table."""
    types = np.zeros(model.njoints, dtype=np.int64)
    axes = np.zeros((model.njoints, 3))
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind = jm.shortname()
        if kind in _PRISMATIC_AXES:
            types[j] = JOINT_PRISMATIC
            axes[j, _PRISMATIC_AXES[kind]] = 1.0
        elif kind == "JointModelPrismaticUnaligned":
            types[j] = JOINT_PRISMATIC
            axes[j] = np.asarray(jm.extract().axis, dtype=float)
        elif kind == "JointModelFreeFlyer":
            types[j] = JOINT_FREE_FLYER
        else:
            return None
    return types, axes


def _shape_row(geometry: Any, other: bool = False) -> tuple[int, NDArray, float, NDArray]:
    """``(kind, size, bounding radius, bounding centre)`` [m] of a coal geometry (``other``: KIND_OTHER)."""
    node = str(geometry.getNodeType())
    swept = getattr(geometry, "getSweptSphereRadius", None)  # shapes have it, meshes (BVH) not
    plain = not other and swept is not None and float(swept()) == 0.0
    if node == "GEOM_BOX" and plain:
        h = np.array(geometry.halfSide, dtype=float)
        return KIND_BOX, h, float(np.linalg.norm(h)), np.zeros(3)
    if node == "GEOM_SPHERE" and plain:
        r = float(geometry.radius)
        return KIND_SPHERE, np.array([r, 0.0, 0.0]), r, np.zeros(3)
    if node == "GEOM_CYLINDER" and plain:
        r, ell = float(geometry.radius), float(geometry.halfLength)
        return KIND_CYLINDER, np.array([r, ell, 0.0]), float(np.hypot(r, ell)), np.zeros(3)
    geometry.computeLocalAABB()
    return KIND_OTHER, np.zeros(3), float(geometry.aabb_radius), np.array(geometry.aabb_center, dtype=float)


def _pair_row(ka: int, kb: int) -> tuple[int, bool]:
    """``(pair kind, swap)`` of geometry kinds ``ka``, ``kb``: ``swap`` puts the box first."""
    kinds = {ka, kb}
    if kinds == {KIND_BOX}:
        return PAIR_BOX_BOX, False
    if kinds == {KIND_SPHERE}:
        return PAIR_SPHERE_SPHERE, False
    if kinds == {KIND_BOX, KIND_SPHERE}:
        return PAIR_BOX_SPHERE, ka != KIND_BOX
    if kinds == {KIND_BOX, KIND_CYLINDER}:
        return PAIR_BOX_CYLINDER, ka != KIND_BOX
    return PAIR_OTHER, False


def curved_band(size: float) -> float:
    r"""Band [m] of a pair with a curved shape of largest dimension ``size`` [m] (radius, half-length).

    Coal's cylinder support treats a component of GJK's direction below
    :data:`COAL_PRECISION` (absolute) as zero (the support's height then 0 instead of
    :math:`\pm\ell`, or its radial part 0 instead of :math:`r`), while that direction's norm
    is GJK's current distance estimate :math:`\rho`: the support is off by up to
    :math:`e(\rho) = \sqrt 2\, \mathrm{size}\, 10^{-12} / \rho`, and coal's answers near
    contact are its geometry's only where :math:`e(\rho) \ll \rho`, i.e.
    :math:`\rho \gg \sqrt{\sqrt 2\, \mathrm{size}\, 10^{-12}}` (1.8e-7 m for the 22 mm disc).
    Ten times that (:math:`e` is then 1 % of it), and at least :data:`BAND`.
    """
    return max(BAND, 10.0 * float(np.sqrt(np.sqrt(2.0) * size * COAL_PRECISION)))


def collision_tables(
    model: pin.Model, geometry_model: pin.GeometryModel, coal_only: Collection[int] = ()
) -> CollisionTables | None:
    """The tables of ``model`` and the pairs of ``geometry_model``; ``None`` if a joint type has none.

    ``coal_only``: geometry indices whose pairs coal decides (after the broad phase), whatever
    their shape.
    """
    rows = _joint_rows(model)
    if rows is None:
        return None
    types, axes_local = rows
    R0 = np.array([m.rotation for m in model.jointPlacements], dtype=float)
    t0 = np.array([m.translation for m in model.jointPlacements], dtype=float)
    gos = geometry_model.geometryObjects
    shapes = [_shape_row(go.geometry, g in coal_only) for g, go in enumerate(gos)]
    first, second, kind, band = [], [], [], []
    for cp in geometry_model.collisionPairs:
        a, b = int(cp.first), int(cp.second)
        pk, swap = _pair_row(shapes[a][0], shapes[b][0])
        first.append(b if swap else a)
        second.append(a if swap else b)
        kind.append(pk)
        curved = [shapes[g][2] for g in (a, b) if shapes[g][0] not in (KIND_BOX, KIND_SPHERE)]
        band.append(curved_band(max(curved)) if curved else BAND)
    return CollisionTables(
        joint_parent=np.array(model.parents, dtype=np.int64),
        joint_type=types,
        joint_axis=np.einsum("jik,jk->ji", R0, axes_local),
        joint_idx_q=np.array([max(jm.idx_q, 0) for jm in model.joints], dtype=np.int64),
        joint_rotation=R0,
        joint_translation=t0,
        geom_joint=np.array([go.parentJoint for go in gos], dtype=np.int64),
        geom_rotation=np.array([go.placement.rotation for go in gos], dtype=float).reshape(-1, 3, 3),
        geom_translation=np.array([go.placement.translation for go in gos], dtype=float).reshape(-1, 3),
        geom_kind=np.array([s[0] for s in shapes], dtype=np.int64),
        geom_size=np.array([s[1] for s in shapes], dtype=float).reshape(-1, 3),
        geom_radius=np.array([s[2] for s in shapes], dtype=float),
        geom_centre=np.array([s[3] for s in shapes], dtype=float).reshape(-1, 3),
        pair_first=np.array(first, dtype=np.int64),
        pair_second=np.array(second, dtype=np.int64),
        pair_kind=np.array(kind, dtype=np.int64),
        pair_band=np.array(band, dtype=float),
    )


# -- placements -----------------------------------------------------------------------------
def quaternion_matrix(x: NDArray, y: NDArray, z: NDArray, w: NDArray) -> NDArray:
    """Rotation matrices (N, 3, 3) of unit quaternions ``(x, y, z, w)``, Eigen's formula."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    rows = (
        (1.0 - (tyy + tzz), txy - twz, txz + twy),
        (txy + twz, 1.0 - (txx + tzz), tyz - twx),
        (txz - twy, tyz + twx, 1.0 - (txx + tyy)),
    )
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def placements(Q: NDArray, tables: CollisionTables) -> tuple[NDArray, NDArray]:
    """Placements of every geometry object in ``B``: rotations (N, G, 3, 3), translations (N, G, 3) [m]."""
    Rg, tg, _ = _placements(Q, tables)
    return Rg, tg


def _placements(Q: NDArray, tables: CollisionTables) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`placements` and (G,) bool: the geometry objects whose rotation is the same in every pose.

    A joint whose ancestors are all prismatic keeps a constant rotation (one (3, 3) matrix
    for the block, no product per pose).
    """
    tb = tables
    n, nj = Q.shape[0], tb.joint_parent.shape[0]
    R: list[NDArray] = [np.eye(3)]  # (3, 3) when constant, else (N, 3, 3)
    t: list[NDArray] = [np.zeros((n, 3))]
    for j in range(1, nj):
        Rp, tp, k = R[tb.joint_parent[j]], t[tb.joint_parent[j]], tb.joint_idx_q[j]
        if tb.joint_type[j] == JOINT_PRISMATIC:
            R.append(Rp @ tb.joint_rotation[j])
            t_loc = tb.joint_translation[j] + tb.joint_axis[j] * Q[:, k, None]
        else:  # free flyer
            Rq = quaternion_matrix(Q[:, k + 3], Q[:, k + 4], Q[:, k + 5], Q[:, k + 6])
            R.append(Rp @ (tb.joint_rotation[j] @ Rq))
            t_loc = tb.joint_translation[j] + Q[:, k : k + 3] @ tb.joint_rotation[j].T
        t.append(tp + (t_loc @ Rp.T if Rp.ndim == 2 else (Rp @ t_loc[:, :, None])[:, :, 0]))
    G = tb.geom_joint.shape[0]
    Rg, tg = np.empty((n, G, 3, 3)), np.empty((n, G, 3))
    const = np.array([R[j].ndim == 2 for j in tb.geom_joint], dtype=bool)
    for g in range(G):
        Rj, tj = R[tb.geom_joint[g]], t[tb.geom_joint[g]]
        Rg[:, g] = Rj @ tb.geom_rotation[g]
        tg[:, g] = tj + Rj @ tb.geom_translation[g]
    return Rg, tg, const


def extents(Rg: NDArray, tables: CollisionTables, geoms: NDArray | None = None) -> NDArray:
    r"""Half-extents (..., K, 3) [m] of shapes along the axes of ``B`` (their axis-aligned boxes).

    ``Rg`` (..., K, 3, 3): the rotations of the geometry objects ``geoms`` (K,) (default:
    all of them). Box: :math:`|R|\, h`; sphere: :math:`r`; cylinder along :math:`e_k`:
    :math:`\ell |n_k| + r \sqrt{n_i^2 + n_j^2}` (:math:`n` its axis, :math:`i, j \ne k`); other
    shapes: the bounding sphere's radius.
    """
    tb = tables
    g = np.arange(tb.geom_joint.shape[0]) if geoms is None else geoms
    A, h = np.abs(Rg), tb.geom_size[g][:, None, :]
    out = A[..., 0] * h[..., 0] + A[..., 1] * h[..., 1] + A[..., 2] * h[..., 2]
    for i in np.flatnonzero(tb.geom_kind[g] != KIND_BOX):
        if tb.geom_kind[g[i]] == KIND_CYLINDER:
            n = Rg[..., i, :, 2]
            n2 = n * n
            r, ell = tb.geom_size[g[i], 0], tb.geom_size[g[i], 1]
            radial = np.sqrt(np.roll(n2, -1, axis=-1) + np.roll(n2, -2, axis=-1))  # sqrt(n_i^2 + n_j^2)
            out[..., i, :] = ell * np.abs(n) + r * radial
        else:
            out[..., i, :] = tb.geom_radius[g[i]]
    return out


# -- exact tests on flat arrays of M candidate pairs ------------------------------------------
def distance_lower_bounds(
    Q: NDArray, tables: CollisionTables, first: NDArray, second: NDArray, precision: float
) -> NDArray:
    """Lower bounds (N, P) [m] of the signed distances of the pairs ``(first, second)`` (P,) of
    geometry indices at configurations ``Q`` (N, nq): their axis-aligned boxes' and bounding
    spheres' separations, less ``precision`` (that of the distances they bound).

    The shapes lie in both, so a penetration is at most theirs: the bounds hold for negative
    distances too.
    """
    Rg, tg = placements(Q, tables)
    c = tg + np.einsum("ngij,gj->ngi", Rg, tables.geom_centre)
    ext = extents(Rg, tables)
    d = c[:, first] - c[:, second]
    boxes = (np.abs(d) - ext[:, first] - ext[:, second]).max(axis=2)
    spheres = np.linalg.norm(d, axis=2) - tables.geom_radius[first] - tables.geom_radius[second]
    return np.maximum(boxes, spheres) - precision


def _dot(a: NDArray, b: NDArray) -> NDArray:
    return np.einsum("...i,...i->...", a, b)


def _norm(a: NDArray) -> NDArray:
    return np.sqrt(_dot(a, a))


def _local(R: NDArray, v: NDArray) -> NDArray:
    """``R^T v`` for rotations (M, 3, 3) and vectors (M, 3)."""
    return (v[:, None, :] @ R)[:, 0]


def _states(free: NDArray, collides: NDArray) -> NDArray:
    """:data:`FREE`, :data:`COLLIDES` or :data:`UNDECIDED` (M,) int8 from the two claims."""
    out = np.full(free.shape, UNDECIDED, dtype=np.int8)
    out[collides] = COLLIDES
    out[free] = FREE
    return out


def sphere_sphere(c1: NDArray, r1: NDArray, c2: NDArray, r2: NDArray) -> NDArray:
    """Signed distances (M,) [m] of spheres ``(c1, r1)`` and ``(c2, r2)``."""
    return _norm(c2 - c1) - r1 - r2


def box_sphere(R: NDArray, t: NDArray, h: NDArray, c: NDArray, r: NDArray) -> NDArray:
    """Signed distances (M,) [m] of boxes ``(R, t, h)`` and spheres ``(c, r)``."""
    p = _local(R, c - t)
    outside = _norm(p - np.clip(p, -h, h))
    inside = (np.abs(p) <= h).all(axis=1)
    return np.where(inside, -(h - np.abs(p)).min(axis=1), outside) - r


def box_box(RA: NDArray, tA: NDArray, hA: NDArray, RB: NDArray, tB: NDArray, hB: NDArray,
            band: NDArray | float = BAND) -> NDArray:
    r"""States (M,) of box pairs by the separating-axis theorem, with their ``band`` [m] (module docstring).

    In ``A``'s frame: :math:`C = R_A^\top R_B` (column :math:`j` is :math:`B_j`), :math:`T = R_A^\top
    (t_B - t_A)`. For :math:`A_i \times B_j = e_i \times C_j` (:math:`i_1, i_2` and :math:`j_1, j_2`
    the next indices, cyclically): :math:`T \cdot L = T_{i_2} C_{i_1 j} - T_{i_1} C_{i_2 j}`, the
    half-widths :math:`h_{A,i_1} |C_{i_2 j}| + h_{A,i_2} |C_{i_1 j}|` and
    :math:`h_{B,j_1} |C_{i j_2}| + h_{B,j_2} |C_{i j_1}|` (:math:`B_k \cdot (e_i \times B_j) = \pm
    C_{il}`), the norm :math:`\sqrt{C_{i_1 j}^2 + C_{i_2 j}^2}` (no cancellation). Edge axes of norm
    below :data:`ILL_CONDITIONED` are not used (their margin's rounding error grows as
    :math:`\epsilon / s`) and forbid the collision claim unless exactly zero (parallel edges).
    """
    C = RA.transpose(0, 2, 1) @ RB
    Ca = np.abs(C)
    T = _local(RA, tB - tA)
    face_a = np.abs(T) - hA - (Ca @ hB[:, :, None])[..., 0]
    face_b = np.abs((T[:, None, :] @ C)[:, 0]) - (hA[:, None, :] @ Ca)[:, 0] - hB
    i1, i2 = _NEXT, _NEXT2
    C1, C2, Ca1, Ca2 = C[:, i1, :], C[:, i2, :], Ca[:, i1, :], Ca[:, i2, :]  # rows i+1, i+2
    TL = T[:, i2, None] * C1 - T[:, i1, None] * C2
    width = (hA[:, i1, None] * Ca2 + hA[:, i2, None] * Ca1
             + hB[:, None, i1] * Ca[:, :, i2] + hB[:, None, i2] * Ca[:, :, i1])
    s = np.sqrt(C1 * C1 + C2 * C2)
    usable = s >= ILL_CONDITIONED
    edge = np.where(usable, (np.abs(TL) - width) / np.where(usable, s, 1.0), -np.inf)
    margin = np.maximum(np.maximum(face_a.max(axis=1), face_b.max(axis=1)), edge.max(axis=(1, 2)))
    ill = ((s > 0.0) & ~usable).any(axis=(1, 2))
    return _states(margin > band, (margin < -band) & ~ill)


def _segment_distance(P: NDArray, Q: NDArray) -> NDArray:
    """Distances (...,) from the origin to the segments ``[P, Q]`` (..., 3)."""
    e = Q - P
    ee = _dot(e, e)
    tau = np.clip(-_dot(P, e) / np.where(ee > 0.0, ee, 1.0), 0.0, 1.0)
    return _norm(P + tau[..., None] * e)


def axis_gap(h: NDArray, n: NDArray, c: NDArray, ell: NDArray) -> NDArray:
    r""":math:`\rho^\star` (M,) [m]: distance from the axis to the box [-h, h]^3 within the slab.

    In the box frame: cylinder centre ``c`` (M, 3), unit axis ``n`` (M, 3), half-length
    ``ell`` (M,); ``inf`` when the slab misses the box (module docstring).
    """
    D0 = EDGE_START * h[:, None, :] - c[:, None, :]  # edge ends relative to the centre (M, 12, 3)
    D1 = EDGE_END * h[:, None, :] - c[:, None, :]
    a0, a1 = _dot(D0, n[:, None, :]), _dot(D1, n[:, None, :])  # axial coordinates (M, 12)
    W0, W1 = D0 - a0[..., None] * n[:, None, :], D1 - a1[..., None] * n[:, None, :]  # radial parts
    da = a1 - a0
    safe = np.where(da != 0.0, da, 1.0)
    L = ell[:, None]
    ta, tb = (-L - a0) / safe, (L - a0) / safe
    inside = np.abs(a0) <= L  # the whole edge is in the slab when it is parallel to it
    lo = np.maximum(np.where(da != 0.0, np.minimum(ta, tb), np.where(inside, 0.0, np.inf)), 0.0)
    hi = np.minimum(np.where(da != 0.0, np.maximum(ta, tb), np.where(inside, 1.0, -np.inf)), 1.0)
    E = W1 - W0
    clipped = lo <= hi
    lo, hi = np.where(clipped, lo, 0.0), np.where(clipped, hi, 0.0)
    d_edges = _segment_distance(W0 + lo[..., None] * E, W0 + hi[..., None] * E)
    best = np.where(clipped, d_edges, np.inf).min(axis=1)
    rows = np.arange(h.shape[0])[:, None]
    for plane in (-1.0, 1.0):  # sections of the faces by the slab's planes
        tp = (plane * L - a0) / safe
        ok = (da != 0.0) & (tp >= 0.0) & (tp <= 1.0)
        X = W0 + np.where(ok, tp, 0.0)[..., None] * E
        # a face's section is the segment between the points where the plane cuts its edges
        # (two distinct points at most): the first and the last of its edges that are cut
        okf = ok[:, FACE_EDGES]  # (M, 6, 4)
        first = FACE_EDGES[np.arange(6), okf.argmax(axis=2)]
        last = FACE_EDGES[np.arange(6), 3 - okf[:, :, ::-1].argmax(axis=2)]
        d_sec = _segment_distance(X[rows, first], X[rows, last])
        best = np.minimum(best, np.where(okf.any(axis=2), d_sec, np.inf).min(axis=1))
    # the axis segment c + s n, |s| <= ell, through the box: s within every slab of the box
    safe_n = np.where(n != 0.0, n, 1.0)
    s1, s2 = (-h - c) / safe_n, (h - c) / safe_n
    through = np.abs(c) <= h
    s_lo = np.where(n != 0.0, np.minimum(s1, s2), np.where(through, -np.inf, np.inf)).max(axis=1)
    s_hi = np.where(n != 0.0, np.maximum(s1, s2), np.where(through, np.inf, -np.inf)).min(axis=1)
    crosses = np.maximum(s_lo, -ell) <= np.minimum(s_hi, ell)
    return np.where(crosses, 0.0, best)


def box_cylinder(RA: NDArray, tA: NDArray, hA: NDArray, RC: NDArray, tC: NDArray, size: NDArray,
                 band: NDArray) -> NDArray:
    """States (M,) of box-cylinder pairs: the exact test on the shapes grown and eroded by ``band`` (M,)."""
    n = _local(RA, RC[:, :, 2])
    c = _local(RA, tC - tA)
    r, ell = size[:, 0], size[:, 1]
    free = slab_margin(hA, n, c, r, ell) > band
    g = ~free
    free[g] = axis_gap(hA[g], n[g], c[g], ell[g] + band[g]) > r[g] + band[g]
    he = hA - band[:, None]
    todo = ~free & (he > 0.0).all(axis=1) & (r > band) & (ell > band)
    collides = np.zeros(free.shape, dtype=bool)
    collides[todo] = axis_gap(he[todo], n[todo], c[todo], ell[todo] - band[todo]) <= r[todo] - band[todo]
    return _states(free, collides)


def slab_margin(h: NDArray, n: NDArray, c: NDArray, r: NDArray, ell: NDArray) -> NDArray:
    r"""Separating-axis lower bound (M,) [m] of the box-cylinder distance over :math:`n` and the box axes.

    In the box frame; the cylinder's half-width along a unit :math:`u` is
    :math:`\ell |n \cdot u| + r \lVert u - (n \cdot u) n\rVert`. A quick filter before :func:`axis_gap`.
    """
    along_n = np.abs(_dot(c, n)) - _dot(np.abs(n), h) - ell
    n2 = n * n
    # |e_k - n_k n| = sqrt(n_i^2 + n_j^2) (i, j the other two): no cancellation when n is near e_k
    radial = np.sqrt(np.roll(n2, -1, axis=1) + np.roll(n2, -2, axis=1))
    along_e = np.abs(c) - h - ell[:, None] * np.abs(n) - r[:, None] * radial
    return np.maximum(along_n, along_e.max(axis=1))


def _narrow(
    kind: int, Ra: NDArray, ta: NDArray, sa: NDArray, Rb: NDArray, tb: NDArray, sb: NDArray, band: NDArray
) -> NDArray:
    """States (M,) of candidate pairs of one ``kind`` (first shape ``a``, second ``b``, bands (M,))."""
    if kind == PAIR_BOX_BOX:
        return box_box(Ra, ta, sa, Rb, tb, sb, band)
    if kind == PAIR_BOX_CYLINDER:
        return box_cylinder(Ra, ta, sa, Rb, tb, sb, band)
    if kind == PAIR_BOX_SPHERE:
        d = box_sphere(Ra, ta, sa, tb, sb[:, 0])
    elif kind == PAIR_SPHERE_SPHERE:
        d = sphere_sphere(ta, sa[:, 0], tb, sb[:, 0])
    else:
        return np.full(ta.shape[0], UNDECIDED, dtype=np.int8)
    return _states(d > band, d < -band)


def near_pairs(Rg: NDArray, tg: NDArray, const: NDArray, tables: CollisionTables) -> NDArray:
    """(P, N) bool: the pairs the broad phase cannot prove apart by more than their band.

    Apart: axis-aligned boxes (all pairs) or bounding spheres (the pairs the boxes leave),
    the larger of the two lower bounds of the distance above the band. Pairs first (the
    gathers along the first axis are the fast ones).
    """
    tb = tables
    n = tg.shape[0]
    centres = tg + (Rg @ tb.geom_centre[:, :, None])[..., 0] if tb.geom_centre.any() else tg
    centres = np.ascontiguousarray(centres.transpose(2, 1, 0))  # (3, G, N)
    ext = np.empty((3, tb.geom_joint.shape[0], n))
    fixed, moving = np.flatnonzero(const), np.flatnonzero(~const)  # constant rotations: constant extents
    ext[:, fixed] = extents(Rg[0, fixed], tb, fixed).T[:, :, None]
    ext[:, moving] = extents(Rg[:, moving], tb, moving).transpose(2, 1, 0)
    a, b = tb.pair_first, tb.pair_second
    boxes = np.full((a.shape[0], n), -np.inf)
    for k in range(3):
        gap = centres[k, a] - centres[k, b]  # (P, N)
        boxes = np.maximum(boxes, np.abs(gap) - ext[k, a] - ext[k, b])
    near = boxes <= tb.pair_band[:, None]
    p, rows = np.nonzero(near)
    gap = centres[:, a[p], rows] - centres[:, b[p], rows]  # (3, M)
    spheres = np.sqrt((gap * gap).sum(axis=0)) - tb.geom_radius[a[p]] - tb.geom_radius[b[p]]
    near[p, rows] = spheres <= tb.pair_band[p]
    return near


def _block_states(Q: NDArray, tables: CollisionTables) -> NDArray:
    """States (N, P) of one block of configurations: the broad phase, then the exact tests."""
    tb = tables
    Rg, tg, const = _placements(Q, tb)
    near = near_pairs(Rg, tg, const, tb)  # (P, N)
    out = np.zeros((Q.shape[0], tb.n_pairs), dtype=np.int8)
    a, b = tb.pair_first, tb.pair_second
    for kind in np.unique(tb.pair_kind):
        cols = np.flatnonzero(tb.pair_kind == kind)
        k, rows = np.nonzero(near[cols])
        if rows.size:
            pa, pb = a[cols[k]], b[cols[k]]
            out[rows, cols[k]] = _narrow(int(kind), Rg[rows, pa], tg[rows, pa], tb.geom_size[pa],
                                         Rg[rows, pb], tg[rows, pb], tb.geom_size[pb], tb.pair_band[cols[k]])
    return out


def pair_states(Q: NDArray, tables: CollisionTables) -> NDArray:
    """States (N, P) int8 (:data:`FREE`, :data:`COLLIDES`, :data:`UNDECIDED`) of configurations ``Q`` (N, nq).

    Blocks of :data:`CHUNK` poses; every array is made by the call (thread safe).
    """
    out = np.empty((Q.shape[0], tables.n_pairs), dtype=np.int8)
    for start in range(0, Q.shape[0], CHUNK):
        out[start : start + CHUNK] = _block_states(Q[start : start + CHUNK], tables)
    return out
