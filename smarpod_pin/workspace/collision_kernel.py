r"""Compiled kernel (numba) of the collision checker's batch verdicts.

The tests of :mod:`smarpod_pin.workspace.collision_shapes`, written as one loop over the
poses and, per pose, over the checked pairs: the placements of the geometry objects
[m], the broad phase (bounding spheres and axis-aligned boxes), then the exact pair test
(box-box separating axes, box-sphere and sphere-sphere signed distances, box-cylinder
axis gap), each pair ending :data:`~smarpod_pin.workspace.collision_shapes.FREE`,
:data:`~smarpod_pin.workspace.collision_shapes.COLLIDES` or
:data:`~smarpod_pin.workspace.collision_shapes.UNDECIDED` (within its band; coal decides).
One call judges a whole batch: about 1 us per pose on the sweeps of
``benchmarks/bench_collisions.py``, against 10 us for a coal pass.

Compiled without fast-math (IEEE operations, no reassociation) and cached on disk
(``cache=True``); ``nogil=True``, so threads of one process run it in parallel. The
operations are those of the numpy path in another order (numpy's matrix products sum
in their own order), so a margin may differ from it by rounding (about 1e-18 m): a pair
within that of the band's edge may be decided by one path and handed to coal by the
other, and the verdict is the same (outside the band coal and the exact tests agree).

The integer codes (states, kinds) are compiled in as constants; the tunables (bands,
:data:`~smarpod_pin.workspace.collision_shapes.ILL_CONDITIONED`) are arguments, so a
change to them in :mod:`~smarpod_pin.workspace.collision_shapes` reaches the cached code.

Importing this module requires numba (``ImportError`` otherwise); the checker then uses
the numpy path (:func:`smarpod_pin.workspace.collision_shapes.pair_states`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .collision_shapes import (
    COLLIDES,
    FREE,
    JOINT_PRISMATIC,
    KIND_BOX,
    KIND_CYLINDER,
    PAIR_BOX_BOX,
    PAIR_BOX_CYLINDER,
    PAIR_BOX_SPHERE,
    PAIR_SPHERE_SPHERE,
    UNDECIDED,
)


@njit(cache=True, nogil=True)
def _state(free: bool, collides: bool) -> int:
    if free:
        return FREE
    if collides:
        return COLLIDES
    return UNDECIDED


@njit(cache=True, nogil=True)
def _quaternion(q: NDArray, k: int, out: NDArray) -> None:
    """Rotation of the unit quaternion ``q[k + 3 : k + 7]`` = (x, y, z, w), Eigen's formula."""
    x, y, z, w = q[k + 3], q[k + 4], q[k + 5], q[k + 6]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    out[0, 0], out[0, 1], out[0, 2] = 1.0 - (tyy + tzz), txy - twz, txz + twy
    out[1, 0], out[1, 1], out[1, 2] = txy + twz, 1.0 - (txx + tzz), tyz - twx
    out[2, 0], out[2, 1], out[2, 2] = txz - twy, tyz + twx, 1.0 - (txx + tyy)


@njit(cache=True, nogil=True)
def _placements(
    q: NDArray, parent: NDArray, jtype: NDArray, axis: NDArray, idx_q: NDArray, jR: NDArray, jt: NDArray,
    gjoint: NDArray, gR: NDArray, gt: NDArray, R: NDArray, t: NDArray, Rg: NDArray, tg: NDArray,
    Rl: NDArray, tl: NDArray, Rq: NDArray,
) -> None:
    r"""Joint placements ``R, t`` and geometry placements ``Rg, tg`` in ``B`` at ``q`` (as Pinocchio).

    :math:`{}^B M_j = {}^B M_{\lambda(j)} M_l` with the joint's local placement :math:`M_l = (R_l, t_l)`,
    then :math:`{}^B M_g = {}^B M_{j(g)}\, {}^{j(g)} M_g`.
    """
    for i in range(3):
        t[0, i] = 0.0
        for m in range(3):
            R[0, i, m] = 1.0 if i == m else 0.0
    for j in range(1, parent.shape[0]):
        k, p = idx_q[j], parent[j]
        if jtype[j] == JOINT_PRISMATIC:
            for i in range(3):
                tl[i] = jt[j, i] + axis[j, i] * q[k]
                for m in range(3):
                    Rl[i, m] = jR[j, i, m]
        else:  # free flyer: (R0 Rq, t0 + R0 tq)
            _quaternion(q, k, Rq)
            for i in range(3):
                tl[i] = jt[j, i] + (jR[j, i, 0] * q[k] + jR[j, i, 1] * q[k + 1] + jR[j, i, 2] * q[k + 2])
                for m in range(3):
                    Rl[i, m] = jR[j, i, 0] * Rq[0, m] + jR[j, i, 1] * Rq[1, m] + jR[j, i, 2] * Rq[2, m]
        for i in range(3):
            t[j, i] = t[p, i] + (R[p, i, 0] * tl[0] + R[p, i, 1] * tl[1] + R[p, i, 2] * tl[2])
            for m in range(3):
                R[j, i, m] = R[p, i, 0] * Rl[0, m] + R[p, i, 1] * Rl[1, m] + R[p, i, 2] * Rl[2, m]
    for g in range(gjoint.shape[0]):
        j = gjoint[g]
        for i in range(3):
            tg[g, i] = t[j, i] + (R[j, i, 0] * gt[g, 0] + R[j, i, 1] * gt[g, 1] + R[j, i, 2] * gt[g, 2])
            for m in range(3):
                Rg[g, i, m] = R[j, i, 0] * gR[g, 0, m] + R[j, i, 1] * gR[g, 1, m] + R[j, i, 2] * gR[g, 2, m]


@njit(cache=True, nogil=True)
def _extent(Rg: NDArray, kind: int, size: NDArray, radius: float, k: int) -> float:
    """Half-extent [m] of a shape along the axis ``e_k`` of ``B`` (as ``collision_shapes.extents``)."""
    if kind == KIND_BOX:
        return abs(Rg[k, 0]) * size[0] + abs(Rg[k, 1]) * size[1] + abs(Rg[k, 2]) * size[2]
    if kind == KIND_CYLINDER:
        i, j = (k + 1) % 3, (k + 2) % 3
        return size[1] * abs(Rg[k, 2]) + size[0] * math.sqrt(Rg[i, 2] * Rg[i, 2] + Rg[j, 2] * Rg[j, 2])
    return radius


@njit(cache=True, nogil=True)
def _broad(c: NDArray, ext: NDArray, radius: NDArray, a: int, b: int) -> float:
    """Lower bound [m] of the distance of shapes ``a``, ``b``: bounding spheres and axis-aligned boxes."""
    squared = 0.0
    boxes = -math.inf
    for k in range(3):
        gap = c[a, k] - c[b, k]
        squared += gap * gap
        boxes = max(boxes, abs(gap) - ext[a, k] - ext[b, k])
    return max(math.sqrt(squared) - radius[a] - radius[b], boxes)


@njit(cache=True, nogil=True)
def _box_box(Ra: NDArray, ta: NDArray, ha: NDArray, Rb: NDArray, tb: NDArray, hb: NDArray, band: float,
             ill_conditioned: float, C: NDArray, T: NDArray) -> int:
    """State of a box pair by the separating-axis theorem (``collision_shapes.box_box``)."""
    for i in range(3):
        T[i] = Ra[0, i] * (tb[0] - ta[0]) + Ra[1, i] * (tb[1] - ta[1]) + Ra[2, i] * (tb[2] - ta[2])
        for j in range(3):
            C[i, j] = Ra[0, i] * Rb[0, j] + Ra[1, i] * Rb[1, j] + Ra[2, i] * Rb[2, j]
    margin = -math.inf
    for i in range(3):
        m = abs(T[i]) - ha[i] - (abs(C[i, 0]) * hb[0] + abs(C[i, 1]) * hb[1] + abs(C[i, 2]) * hb[2])
        margin = max(margin, m)
    for j in range(3):
        tj = T[0] * C[0, j] + T[1] * C[1, j] + T[2] * C[2, j]
        m = abs(tj) - (ha[0] * abs(C[0, j]) + ha[1] * abs(C[1, j]) + ha[2] * abs(C[2, j])) - hb[j]
        margin = max(margin, m)
    if margin > band:
        return FREE
    ill = False
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            s = math.sqrt(C[i1, j] * C[i1, j] + C[i2, j] * C[i2, j])
            if s >= ill_conditioned:
                tl = T[i2] * C[i1, j] - T[i1] * C[i2, j]
                width = (ha[i1] * abs(C[i2, j]) + ha[i2] * abs(C[i1, j])
                         + hb[j1] * abs(C[i, j2]) + hb[j2] * abs(C[i, j1]))
                margin = max(margin, (abs(tl) - width) / s)
            elif s > 0.0:
                ill = True
    return _state(margin > band, margin < -band and not ill)


@njit(cache=True, nogil=True)
def _box_sphere(Ra: NDArray, ta: NDArray, ha: NDArray, c: NDArray, r: float) -> float:
    """Signed distance [m] of a box and a sphere (``collision_shapes.box_sphere``)."""
    outside = 0.0
    inside = True
    depth = math.inf
    for i in range(3):
        p = Ra[0, i] * (c[0] - ta[0]) + Ra[1, i] * (c[1] - ta[1]) + Ra[2, i] * (c[2] - ta[2])
        e = p - min(max(p, -ha[i]), ha[i])
        outside += e * e
        inside = inside and abs(p) <= ha[i]
        depth = min(depth, ha[i] - abs(p))
    return (-depth if inside else math.sqrt(outside)) - r


@njit(cache=True, nogil=True)
def _segment_distance(P: NDArray, Q: NDArray) -> float:
    """Distance from the origin to the segment ``[P, Q]``."""
    ee = 0.0
    pe = 0.0
    for i in range(3):
        e = Q[i] - P[i]
        ee += e * e
        pe += P[i] * e
    tau = min(max(-pe / (ee if ee > 0.0 else 1.0), 0.0), 1.0)
    d = 0.0
    for i in range(3):
        x = P[i] + tau * (Q[i] - P[i])
        d += x * x
    return math.sqrt(d)


@njit(cache=True, nogil=True)
def _axis_gap(h: NDArray, n: NDArray, c: NDArray, ell: float, edge_start: NDArray, edge_end: NDArray,
              face_edges: NDArray, W0: NDArray, E: NDArray, a0: NDArray, da: NDArray, X: NDArray,
              ok: NDArray, P: NDArray, Q: NDArray) -> float:
    """Distance [m] from the axis to the box [-h, h]^3 within the slab (``collision_shapes.axis_gap``)."""
    best = math.inf
    for e in range(12):
        s0 = 0.0
        s1 = 0.0
        for i in range(3):
            s0 += (edge_start[e, i] * h[i] - c[i]) * n[i]
            s1 += (edge_end[e, i] * h[i] - c[i]) * n[i]
        a0[e] = s0
        da[e] = s1 - s0
        for i in range(3):
            d0 = edge_start[e, i] * h[i] - c[i]
            d1 = edge_end[e, i] * h[i] - c[i]
            W0[e, i] = d0 - s0 * n[i]
            E[e, i] = (d1 - s1 * n[i]) - W0[e, i]
        if da[e] != 0.0:
            ta = (-ell - s0) / da[e]
            tb = (ell - s0) / da[e]
            lo, hi = max(min(ta, tb), 0.0), min(max(ta, tb), 1.0)
        elif abs(s0) <= ell:
            lo, hi = 0.0, 1.0
        else:
            lo, hi = math.inf, -math.inf
        if lo <= hi:
            for i in range(3):
                P[i] = W0[e, i] + lo * E[e, i]
                Q[i] = W0[e, i] + hi * E[e, i]
            best = min(best, _segment_distance(P, Q))
    for side in range(2):  # sections of the faces by the slab's planes
        plane = -ell if side == 0 else ell
        for e in range(12):
            tp = (plane - a0[e]) / (da[e] if da[e] != 0.0 else 1.0)
            ok[e] = da[e] != 0.0 and tp >= 0.0 and tp <= 1.0
            if not ok[e]:
                tp = 0.0
            for i in range(3):
                X[e, i] = W0[e, i] + tp * E[e, i]
        for f in range(6):  # the segment between the first and the last cut edge of each face
            e1 = -1
            e2 = -1
            for m in range(4):
                if ok[face_edges[f, m]]:
                    e2 = face_edges[f, m]
                    if e1 < 0:
                        e1 = e2
            if e1 >= 0:
                best = min(best, _segment_distance(X[e1], X[e2]))
    s_lo, s_hi = -math.inf, math.inf  # the axis segment through the box
    for i in range(3):
        if n[i] != 0.0:
            u, v = (-h[i] - c[i]) / n[i], (h[i] - c[i]) / n[i]
            s_lo, s_hi = max(s_lo, min(u, v)), min(s_hi, max(u, v))
        elif abs(c[i]) > h[i]:
            s_lo, s_hi = math.inf, -math.inf
    if max(s_lo, -ell) <= min(s_hi, ell):
        return 0.0
    return best


@njit(cache=True, nogil=True)
def _box_cylinder(Ra: NDArray, ta: NDArray, ha: NDArray, Rc: NDArray, tc: NDArray, size: NDArray,
                  band: float, edge_start: NDArray, edge_end: NDArray, face_edges: NDArray, n: NDArray,
                  c: NDArray, he: NDArray, W0: NDArray, E: NDArray, a0: NDArray, da: NDArray, X: NDArray,
                  ok: NDArray, P: NDArray, Q: NDArray) -> int:
    """State of a box-cylinder pair with its ``band`` [m] (``collision_shapes.box_cylinder``)."""
    r, ell = size[0], size[1]
    for i in range(3):
        n[i] = Ra[0, i] * Rc[0, 2] + Ra[1, i] * Rc[1, 2] + Ra[2, i] * Rc[2, 2]
        c[i] = Ra[0, i] * (tc[0] - ta[0]) + Ra[1, i] * (tc[1] - ta[1]) + Ra[2, i] * (tc[2] - ta[2])
    # quick separating axes: n and the box axes (collision_shapes.slab_margin)
    margin = abs(c[0] * n[0] + c[1] * n[1] + c[2] * n[2]) - (
        abs(n[0]) * ha[0] + abs(n[1]) * ha[1] + abs(n[2]) * ha[2]) - ell
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        radial = math.sqrt(n[i] * n[i] + n[j] * n[j])
        margin = max(margin, abs(c[k]) - ha[k] - ell * abs(n[k]) - r * radial)
    if margin > band:
        return FREE
    gap = _axis_gap(ha, n, c, ell + band, edge_start, edge_end, face_edges, W0, E, a0, da, X, ok, P, Q)
    if gap > r + band:
        return FREE
    for i in range(3):
        he[i] = ha[i] - band
    if min(he[0], he[1], he[2]) > 0.0 and r > band and ell > band and _axis_gap(
        he, n, c, ell - band, edge_start, edge_end, face_edges, W0, E, a0, da, X, ok, P, Q
    ) <= r - band:
        return COLLIDES
    return UNDECIDED


@njit(cache=True, nogil=True)
def pair_states(
    Q: NDArray, mask: NDArray, stop_at_first: bool, ill_conditioned: float, edge_start: NDArray,
    edge_end: NDArray, face_edges: NDArray, joint_parent: NDArray, joint_type: NDArray,
    joint_axis: NDArray, joint_idx_q: NDArray, joint_rotation: NDArray, joint_translation: NDArray,
    geom_joint: NDArray, geom_rotation: NDArray, geom_translation: NDArray, geom_kind: NDArray,
    geom_size: NDArray, geom_radius: NDArray, geom_centre: NDArray, pair_first: NDArray,
    pair_second: NDArray, pair_kind: NDArray, pair_band: NDArray, out: NDArray,
) -> None:
    """States ``out`` (N, P) int8 of configurations ``Q`` (N, nq) where ``mask``; the others ``FREE``.

    ``stop_at_first``: a pose's remaining pairs stay ``FREE`` after its first ``COLLIDES``
    (enough for a yes/no verdict). ``ill_conditioned``:
    :data:`~smarpod_pin.workspace.collision_shapes.ILL_CONDITIONED`; then
    :meth:`CollisionTables.kernel_arguments
    <smarpod_pin.workspace.collision_shapes.CollisionTables.kernel_arguments>` (the bands
    among them). The scratch arrays are made by the call (thread safe).
    """
    J, G = joint_parent.shape[0], geom_joint.shape[0]
    R, t = np.empty((J, 3, 3)), np.empty((J, 3))
    Rg, tg = np.empty((G, 3, 3)), np.empty((G, 3))
    centre, ext = np.empty((G, 3)), np.empty((G, 3))
    Rl, tl, Rq = np.empty((3, 3)), np.empty(3), np.empty((3, 3))
    C, T = np.empty((3, 3)), np.empty(3)
    n, c, he, P, Qs = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    W0, E, X = np.empty((12, 3)), np.empty((12, 3)), np.empty((12, 3))
    a0, da, ok = np.empty(12), np.empty(12), np.empty(12, dtype=np.bool_)
    for row in range(Q.shape[0]):
        out[row, :] = FREE
        if not mask[row]:
            continue
        _placements(Q[row], joint_parent, joint_type, joint_axis, joint_idx_q, joint_rotation,
                    joint_translation, geom_joint, geom_rotation, geom_translation, R, t, Rg, tg, Rl, tl, Rq)
        for g in range(G):
            for k in range(3):
                centre[g, k] = tg[g, k] + (Rg[g, k, 0] * geom_centre[g, 0] + Rg[g, k, 1] * geom_centre[g, 1]
                                           + Rg[g, k, 2] * geom_centre[g, 2])
                ext[g, k] = _extent(Rg[g], geom_kind[g], geom_size[g], geom_radius[g], k)
        for p in range(pair_kind.shape[0]):
            a, b = pair_first[p], pair_second[p]
            if _broad(centre, ext, geom_radius, a, b) > pair_band[p]:
                continue
            kind = pair_kind[p]
            band = pair_band[p]
            if kind == PAIR_BOX_BOX:
                s = _box_box(Rg[a], tg[a], geom_size[a], Rg[b], tg[b], geom_size[b], band, ill_conditioned,
                             C, T)
            elif kind == PAIR_BOX_CYLINDER:
                s = _box_cylinder(Rg[a], tg[a], geom_size[a], Rg[b], tg[b], geom_size[b], band,
                                  edge_start, edge_end, face_edges, n, c, he, W0, E, a0, da, X, ok, P, Qs)
            elif kind == PAIR_BOX_SPHERE:
                d = _box_sphere(Rg[a], tg[a], geom_size[a], tg[b], geom_size[b, 0])
                s = _state(d > band, d < -band)
            elif kind == PAIR_SPHERE_SPHERE:
                d = 0.0
                for k in range(3):
                    d += (tg[b, k] - tg[a, k]) * (tg[b, k] - tg[a, k])
                d = math.sqrt(d) - geom_size[a, 0] - geom_size[b, 0]
                s = _state(d > band, d < -band)
            else:
                s = UNDECIDED
            out[row, p] = s
            if stop_at_first and s == COLLIDES:
                break
