r"""Whether every drawn part stays on its guide: margins measured on the placed shapes.

The dimensions make each guided part long enough for its joint's travel
(:mod:`smarpod_pin.dimensions`); this module checks it on the Pinocchio model itself, from the
geometry objects' placements in ``B`` at any configurations (not from the formulas that sized
them). For each leg and each guide of :func:`smarpod_pin.dimensions.guides`, with :math:`a` the
unit axis of the joint between the two parts (in ``B``), a box's extent along :math:`a` is
:math:`[c \cdot a - s, c \cdot a + s]`, :math:`s = \sum_k h_k |R_k \cdot a|` (centre :math:`c`,
half-sides :math:`h_k`, axes :math:`R_k`), and the margin [m] is

- ``"contained"``: how far the shorter part's extent lies inside the longer's,
  :math:`\min(l_s - l_l,\ u_l - u_s)`;
- ``"supported"``: how far the moving part's centre lies inside its guide's extent,
  :math:`\min(c \cdot a - l_g,\ u_g - c \cdot a)`;
- ``"seated"``: the distance from the socket's rim (a circle of the opening radius
  :math:`a_s` around the socket's axis, at the socket's lower face) to the neck's axis, less the
  neck's radius: sampled at :data:`RIM_POINTS` points of the rim (an error below
  :math:`a_s (1 - \cos(\pi / n))`, 1.3e-9 m for the nominal socket).

A margin is positive when the part is on its guide, zero when it just reaches its end.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import dimensions as dims
from ._validate import finite_array
from .assembly import JOINTS, SOCKET, Assembly, prismatic_axis
from .geometry import Geometry

#: Points of the socket's rim sampled by the ``"seated"`` margin.
RIM_POINTS = 720


def _extent(go: pin.GeometryObject, M: pin.SE3, a: NDArray) -> tuple[float, float, float]:
    """``(lower, centre, upper)`` [m] of a box's extent along the unit ``a``, at placement ``M`` in ``B``."""
    c = float(M.translation @ a)
    s = float(np.abs(M.rotation.T @ a) @ np.asarray(go.geometry.halfSide))
    return c - s, c, c + s


def guide_margins(assembly: Assembly, geometry: Geometry, q_pins: ArrayLike) -> dict[str, NDArray]:
    """The margin of every guide of every leg at configurations ``q_pins`` (N, nq) (module docstring).

    Args:
        assembly: The robot's assembly (its collision model holds the parts).
        geometry: Its geometry (the socket's opening radius, :func:`smarpod_pin.dimensions.socket`).
        q_pins: Full configurations (N, nq).

    Returns:
        ``"<leg> <part> on <guide>"`` -> margins (N,) [m].
    """
    model, gm = assembly.model, assembly.collision_model
    Q = finite_array("q_pins", q_pins, (None, model.nq), f"(N, {model.nq})")
    data, gdata = model.createData(), pin.GeometryData(gm)
    opening = dims.socket(geometry.dimensions).opening_radius
    ring = np.linspace(0.0, 2.0 * math.pi, RIM_POINTS, endpoint=False)
    circle = np.stack([np.cos(ring), np.sin(ring), np.zeros_like(ring)], axis=1) * opening
    # per leg and guide, once: its key, rule, the two geometry objects (for the ball: its socket and
    # its neck) and the joint between them
    checks = []
    for leg in assembly.legs:
        for g in dims.guides():
            if g.rule == "seated":
                first, second, axis = SOCKET, "rotule_neck_0", None
            else:
                j = leg.joint_ids[JOINTS.index(g.joint)]
                first, second, axis = g.carriage, g.guide, (j, prismatic_axis(model.joints[j]))
            ids = tuple(gm.getGeometryId(f"{leg.name}_{part}") for part in (first, second))
            checks.append((f"{leg.name} {g.carriage} on {g.guide}", g.rule, ids, axis))
    out = {key: np.empty(len(Q)) for key, _, _, _ in checks}
    for n, q in enumerate(Q):
        pin.updateGeometryPlacements(model, data, gm, gdata, q)
        for key, rule, (i1, i2), axis in checks:
            go1, M1 = gm.geometryObjects[i1], gdata.oMg[i1]
            go2, M2 = gm.geometryObjects[i2], gdata.oMg[i2]
            if axis is None:  # seated: go1 the socket, go2 the neck
                rim = M1.translation + M1.rotation @ np.array([0.0, 0.0, -go1.geometry.halfLength])
                pts = rim + circle @ M1.rotation.T
                n_axis = M2.rotation[:, 2]
                rel = pts - M2.translation
                dist = np.linalg.norm(rel - np.outer(rel @ n_axis, n_axis), axis=1)
                out[key][n] = float(dist.min() - go2.geometry.radius)
                continue
            j, local = axis
            a = data.oMi[j].rotation @ local
            a = a / np.linalg.norm(a)
            lp, cp, up = _extent(go1, M1, a)  # the moving part
            lg, _, ug = _extent(go2, M2, a)  # its guide
            if rule == "supported":
                out[key][n] = min(cp - lg, ug - cp)
            else:  # contained: the shorter within the longer
                (ls, us), (ll, ul) = sorted(((lp, up), (lg, ug)), key=lambda e: e[1] - e[0])
                out[key][n] = min(ls - ll, ul - us)
    return out


__all__ = ["RIM_POINTS", "guide_margins"]
