r"""Named dimensions: the shapes and limits the model does not know, one value each, and what they make.

The kinematics of the SmarPod (leg azimuths, rotule circumradius :math:`e`, home height
:math:`h_E`, the joint axes; the parameters a calibration identifies) do not say how big its
parts are. Collisions, previews and two limits need sizes: they are the **dimensions** of the
geometry file's ``[dimensions]`` section, each a value with its unit, its source and its
**status**: ``"assumed"`` (a placeholder), ``"measured"`` (on the robot: a caliper, the CAD) or
``"datasheet"`` (a vendor document). Every drawn and collision shape and the two limits that
are not the actuators' (the passive travel, the rotule tilt) are derived here from these
values and nothing else, so they cannot disagree; :data:`SPECS` lists them, with a plausible
range each (checked when the file is read) and the values the sensitivity study tries
(:mod:`smarpod_pin.workspace.sensitivity`).

Frames and the layout of a leg
------------------------------
A leg's parts are placed in its **layout frame** ``K``: origin at the rotule centre at home
(:math:`E_0 + e\, r_i` in ``B``), axes those of the leg frame ``L`` (:math:`x = r`, :math:`z`
up, :math:`y = z \times r`). With :math:`a_r, a_t, a_p` the unit joint axes in ``L`` (read
from the URDF: radial, tangential, passive :math:`u`), :math:`z` up, a box *along* :math:`a`
has the axes :math:`(a,\ z \times a / |z \times a|,\ a \times (z \times a) / |z \times a|)`;
sizes are full side lengths [m]. With :math:`h_E` the home height, :math:`(L, W, H)` =
``stage_size``, :math:`h_s` = ``stage_stator_height``, :math:`x_s` = ``rotule_inset``:

- the two actuator stages stand on the base plate's top (:math:`z = -h_E` in ``K``), their
  common vertical axis at :math:`x = x_s` (outward of the rotule): the radial stage's stator
  (``leg_mount``, fixed) and slider (``radial_carriage``) are boxes along :math:`a_r` of
  :math:`(L, W)` and heights :math:`h_s`, :math:`H - h_s`; on the radial slider the tangential
  stage's stator (``tangential_stator``) and slider (``tangential_carriage``), the same boxes
  turned 90 deg (the radial boxes' axes, :math:`W` along :math:`a_r` and :math:`L` along
  :math:`a_t`), from :math:`z = -h_E + H` up to :math:`-h_E + 2H`;
- the ball (``rotule``, a sphere of radius :math:`r_b` = ``rotule_radius``) at the origin, on a
  vertical neck (``rotule_neck``, a cylinder of radius :math:`r_n` = ``rotule_neck_radius``)
  down to the axis of the passive slide's rail at :math:`-h_r z` (:math:`h_r` = ``rotule_height``);
- the rail (``slide_rail``, a box along :math:`u` of section ``slide_rail_section``
  :math:`(w_r, t_r)`, the section turned by :data:`RAIL_TURN` = 30 deg about :math:`u`) moves with
  the ball; its **length** is
  :math:`\ell_r = \ell_b + q_{hi} - q_{lo}` and at home its centre is :math:`(q_{lo} + q_{hi})/2`
  below the neck along :math:`u`, so that it lies on its block over the whole travel
  ``passive_travel`` :math:`[q_{lo}, q_{hi}]` (the passive joint's limits) and just covers it at
  both ends;
- the block (``slide_block``, a box along :math:`u` of ``slide_block_size``
  :math:`(\ell_b, w_b, t_b)`, on the tangential slider) under the rail at the neck's foot: its centre
  :math:`(w_r \sin 30° + t_r \cos 30°)/2 + t_b/2` below the rail's axis along the slide's normal
  :math:`n = u \times (z \times u)/|z \times u|`;
- the socket (``socket``, on the platform, one per leg) holds the ball; its contact is the
  rotule tilt limit (below). It is a cylinder of radius ``socket_radius`` about the
  platform's :math:`z` through the ball centre, from the platform's underside (``platform_clearance``
  :math:`c` above the ball centre) down to its rim.

The rail's section is turned so that no face of it is parallel to another part's: aligned with
the slide's normal, leg C's rail has edges parallel to the base plate's (up to rounding), where the
exact box-box test cannot claim a collision and hands the pair to coal (a fifth of a wide sweep's
poses); turned by 45 deg, coal's GJK without contact points (Pinocchio's collision requests)
missed a 0.12 mm overlap of a rail and another leg's stage (measured).

The rail moves with the rotule (not the block): a rail fixed to the stage would have to reach
:math:`(q_{hi} + \ell_b/2) \cos\alpha` inward of the rotule, and the three would meet at the
centre as soon as the stages move inward (down in :math:`z`). The rail still passes through its own
stages' outline; contacts within a leg are not modelled (:mod:`smarpod_pin.workspace.collisions`).

The platform disc (``platform_disc``: radius ``platform_radius``, thickness
``platform_thickness``, its underside :math:`c` above the rotule centres) is placed in ``P``; the
base plate (``base_plate``: the datasheet footprint, thickness ``base_thickness``, its top at
:math:`z = 0` of ``B``) in ``B``.

The socket and the tilt limit
-----------------------------
The leg's bodies only translate, so the neck keeps the direction :math:`-z` of ``B``; the
socket turns with the platform, its axis :math:`R z`. The rim is the circle of the ball's
sphere at the angle :math:`\varphi_0` from :math:`-R z`: radius :math:`a = r_b \sin\varphi_0`
(the opening), at :math:`d = r_b \cos\varphi_0` below the ball centre along :math:`R z`. A
rim point seen from the ball centre is at least :math:`\varphi_0 - \theta` away from the neck's
direction, :math:`\theta = \arccos(R_{zz})` the tilt, so the rim's distance to the neck's axis
is :math:`r_b \sin(\varphi_0 - \theta)` and it touches the neck (radius :math:`r_n`) exactly at

.. math:: \theta = \theta_{max} = \varphi_0 - \arcsin(r_n / r_b).

The opening is derived from the named tilt limit ``rotule_tilt_max``:
:math:`\varphi_0 = \theta_{max} + \arcsin(r_n / r_b)`, which must stay below 90 deg (an opening
narrower than the ball, which the socket then holds).

Guides
------
:func:`guides` names each moving part and what guides it: the slide's block must lie entirely on
its rail at every travel (``"contained"``: the shorter part within the longer); an actuator's
slider, as long as its stator (the datasheet stage), overhangs it at the ends of its travel by
design and must keep its centre over it (``"supported"``); the ball stays seated while the tilt
is within its limit (``"seated"``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .units import DEG as _DEG
from .units import MM as _MM

#: The statuses a dimension may have: a placeholder, a measurement on the robot, a vendor document.
STATUSES: tuple[str, ...] = ("assumed", "measured", "datasheet")


@dataclass(frozen=True)
class DimensionSpec:
    """One named dimension of the ``[dimensions]`` section.

    Attributes:
        key: Its name (``dimensions.<key>`` in the file).
        kind: ``"length"`` or ``"angle"`` (the units it may be written in).
        count: Number of values (``None``: a scalar).
        plausible: Range ``(lo, hi)`` [m or rad] each value must lie in (checked on reading).
        study: Values [m or rad] the sensitivity study tries instead of the file's, each of the
            key's shape (empty: not varied, e.g. a datasheet value).
        sizes: The parts or limits it sizes or places.
        meaning: What it is.
    """

    key: str
    kind: str
    count: int | None
    plausible: tuple[float, float]
    study: tuple[Any, ...]
    sizes: tuple[str, ...]
    meaning: str


def _mm(*v: float) -> tuple[float, ...] | float:
    return v[0] * _MM if len(v) == 1 else tuple(x * _MM for x in v)


#: Every named dimension, in the file's order.
SPECS: tuple[DimensionSpec, ...] = (
    DimensionSpec("platform_radius", "length", None, (5 * _MM, 60 * _MM), (_mm(20), _mm(24)),
                  ("platform_disc",), "radius of the platform disc"),
    DimensionSpec("platform_thickness", "length", None, (0.5 * _MM, 20 * _MM), (_mm(2), _mm(4)),
                  ("platform_disc",), "thickness of the platform disc"),
    DimensionSpec("platform_clearance", "length", None, (0.5 * _MM, 20 * _MM), (_mm(4), _mm(6)),
                  ("platform_disc", "socket"),
                  "height of the platform's underside above the rotule centres"),
    DimensionSpec("base_thickness", "length", None, (0.5 * _MM, 20 * _MM), (_mm(2), _mm(4)),
                  ("base_plate",), "thickness of the base plate (its footprint is the datasheet's)"),
    DimensionSpec("stage_size", "length", 3, (1 * _MM, 100 * _MM), (),
                  ("leg_mount", "radial_carriage", "tangential_stator", "tangential_carriage"),
                  "an actuator stage: length along its axis, width, height (stator and slider)"),
    DimensionSpec("stage_stator_height", "length", None, (0.1 * _MM, 50 * _MM), (_mm(3), _mm(5)),
                  ("leg_mount", "radial_carriage", "tangential_stator", "tangential_carriage"),
                  "height of a stage's stator (the slider has the rest of the stage's height)"),
    DimensionSpec("rotule_inset", "length", None, (0.0, 60 * _MM), (_mm(12), _mm(16)),
                  ("leg_mount", "radial_carriage", "tangential_stator", "tangential_carriage", "slide_block"),
                  "horizontal distance from the stages' vertical axis inward to the rotule centre at home"),
    DimensionSpec("passive_travel", "length", 2, (-50 * _MM, 50 * _MM), (_mm(-7, 7), _mm(-12, 12)),
                  ("passive travel", "slide_rail"), "travel of the passive slide from home: lower, upper"),
    DimensionSpec("slide_block_size", "length", 3, (0.1 * _MM, 50 * _MM), (_mm(5, 5, 3), _mm(9, 5, 3)),
                  ("slide_block", "slide_rail"),
                  "the passive slide's guide block (on the tangential slider): length along the slide, "
                  "width, thickness"),
    DimensionSpec("slide_rail_section", "length", 2, (0.1 * _MM, 20 * _MM), (_mm(1, 1), _mm(1.5, 1.5)),
                  ("slide_rail", "slide_block"),
                  "section of the passive slide's rail (a V-rail moving with the rotule): width, height"),
    DimensionSpec("rotule_height", "length", None, (0.1 * _MM, 50 * _MM), (_mm(4.7), _mm(5.7)),
                  ("rotule_neck", "slide_rail", "slide_block"),
                  "height of the rotule centre above the rail's centre line (the neck's length)"),
    DimensionSpec("rotule_radius", "length", None, (0.1 * _MM, 20 * _MM), (_mm(1), _mm(2)),
                  ("rotule", "socket"), "radius of the rotule's ball"),
    DimensionSpec("rotule_neck_radius", "length", None, (0.01 * _MM, 20 * _MM), (_mm(0.5), _mm(1)),
                  ("rotule_neck", "socket"), "radius of the neck holding the ball"),
    DimensionSpec("socket_radius", "length", None, (0.1 * _MM, 20 * _MM), (_mm(2), _mm(3)),
                  ("socket",), "outer radius of the rotule's socket"),
    DimensionSpec("rotule_tilt_max", "angle", None, (0.1 * _DEG, 89 * _DEG), (15 * _DEG, 45 * _DEG),
                  ("rotule tilt", "socket"),
                  "largest angle between the platform normal and the base z the sockets allow"),
)
#: The specs by key.
SPEC: dict[str, DimensionSpec] = {s.key: s for s in SPECS}
#: The keys, in the file's order.
KEYS: tuple[str, ...] = tuple(SPEC)
#: Angle [rad] the rail's section is turned by about the slide (module docstring: 30 deg).
RAIL_TURN = math.radians(30.0)
#: The parts of a rotule's body joined to the platform by the rotule (the socket holds them; their
#: contact with it is the tilt limit), by name without the leg's prefix.
ROTULE_PARTS: tuple[str, ...] = ("rotule_0", "rotule_neck_0")
#: The limits that rest on dimensions (the names :class:`~smarpod_pin.limits.Limits` reports them by).
LIMIT_KEYS: dict[str, tuple[str, ...]] = {"passive": ("passive_travel",), "rotule_tilt": ("rotule_tilt_max",)}


#: The unit a report shows a dimension of each kind in, and its factor [SI per unit].
SHOWN_UNITS: dict[str, tuple[str, float]] = {"length": ("mm", _MM), "angle": ("deg", _DEG)}


def value_text(key: str, value: float | tuple[float, ...]) -> str:
    """The SI ``value`` of dimension ``key`` as reports show it, in mm or deg (:data:`SHOWN_UNITS`,
    ``:g``): ``"4.62 mm"``, ``"[-7, 7] mm"``."""
    unit, f = SHOWN_UNITS[SPEC[key].kind]
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v / f:g}" for v in value) + f"] {unit}"
    return f"{value / f:g} {unit}"


# -- derived values --------------------------------------------------------------------------
@dataclass(frozen=True)
class Socket:
    """The socket derived from the ball, the neck and the tilt limit (module docstring) [m, rad].

    Attributes:
        opening_angle: :math:`\\varphi_0 = \\theta_{max} + \\arcsin(r_n / r_b)` [rad].
        opening_radius: :math:`a = r_b \\sin\\varphi_0` [m].
        rim_depth: :math:`d = r_b \\cos\\varphi_0` [m], the rim below the ball centre.
        height: :math:`c + d` [m], from the rim up to the platform's underside.
        radius: Its outer radius [m].
    """

    opening_angle: float
    opening_radius: float
    rim_depth: float
    height: float
    radius: float


def socket(d: Mapping[str, Any]) -> Socket:
    """The :class:`Socket` of the dimensions ``d`` (key -> SI value)."""
    rb, rn = float(d["rotule_radius"]), float(d["rotule_neck_radius"])
    phi0 = float(d["rotule_tilt_max"]) + math.asin(min(1.0, rn / rb))
    depth = rb * math.cos(phi0)
    return Socket(phi0, rb * math.sin(phi0), depth, float(d["platform_clearance"]) + depth,
                  float(d["socket_radius"]))


def tilt_from_socket(rotule_radius: float, neck_radius: float, opening_radius: float) -> float:
    r"""The tilt [rad] at which a socket of opening ``opening_radius`` [m] meets the neck:
    :math:`\arcsin(a / r_b) - \arcsin(r_n / r_b)` (the inverse of :func:`socket`)."""
    return math.asin(opening_radius / rotule_radius) - math.asin(neck_radius / rotule_radius)


def rail_length(d: Mapping[str, Any]) -> float:
    r""":math:`\ell_b + q_{hi} - q_{lo}` [m]: the shortest rail that stays on its block over the travel."""
    lo, hi = d["passive_travel"]
    return float(d["slide_block_size"][0]) + float(hi) - float(lo)


def problems(d: Mapping[str, Any]) -> list[tuple[str, str]]:
    """What makes the dimensions ``d`` (key -> SI value) inconsistent, as ``(key, reason)``; empty if none.

    Checked: a stator lower than its stage; a passive travel with ``lower < 0 < upper``; a neck
    thinner than the ball; a socket that holds the ball (opening angle below 90 deg) and is wider
    than it; a neck longer than the ball's radius.
    """
    out = []
    height = float(d["stage_size"][2])
    if not float(d["stage_stator_height"]) < height:
        out.append(("stage_stator_height", f"{d['stage_stator_height'] / _MM:g} mm is not below the stage's "
                    f"height {height / _MM:g} mm (dimensions.stage_size[2]): the slider would have no "
                    "height"))
    lo, hi = (float(v) for v in d["passive_travel"])
    if not lo < 0.0 < hi:
        out.append(("passive_travel", f"[{lo / _MM:g}, {hi / _MM:g}] mm does not hold home (0): expected "
                    "lower < 0 < upper"))
    rb, rn = float(d["rotule_radius"]), float(d["rotule_neck_radius"])
    if not rn < rb:
        out.append(("rotule_neck_radius", f"{rn / _MM:g} mm is not below the ball's radius {rb / _MM:g} mm "
                    "(dimensions.rotule_radius)"))
    else:
        s = socket(d)
        if not s.opening_angle < math.pi / 2:
            limit = (math.pi / 2 - math.asin(rn / rb)) / _DEG
            out.append(("rotule_tilt_max", f"{d['rotule_tilt_max'] / _DEG:g} deg needs a socket opening "
                        f"wider than the ball (opening angle {s.opening_angle / _DEG:.4g} deg >= 90 deg): "
                        f"with a ball of {rb / _MM:g} mm and a neck of {rn / _MM:g} mm the tilt limit must "
                        f"be below {limit:.4g} deg"))
        if not float(d["socket_radius"]) > rb:
            out.append(("socket_radius", f"{d['socket_radius'] / _MM:g} mm does not enclose the ball "
                        f"(dimensions.rotule_radius = {rb / _MM:g} mm)"))
    if not float(d["rotule_height"]) > rb:
        out.append(("rotule_height", f"{d['rotule_height'] / _MM:g} mm puts the rail inside the ball (radius "
                    f"{rb / _MM:g} mm): expected more than the ball's radius"))
    return out


# -- parts ------------------------------------------------------------------------------------
#: Bodies a part is fixed to: the base, a leg's mount (both fixed), a leg joint, the platform.
BODIES: tuple[str, ...] = ("base", "mount", "radial", "tangential", "passive", "platform")
_STEEL = (0.62, 0.64, 0.68, 1.0)
_ALU = (0.80, 0.80, 0.83, 1.0)
_BLUE = (0.20, 0.40, 0.75, 1.0)
_RUBY = (0.75, 0.15, 0.20, 1.0)
_SOCKET = (0.85, 0.70, 0.25, 0.45)
_BASE = (0.35, 0.36, 0.40, 1.0)
_DISC = (0.85, 0.70, 0.25, 1.0)


@dataclass(frozen=True, eq=False)
class Part:
    """One drawn and collision shape, derived from the dimensions.

    Attributes:
        name: Its name (a leg's parts are prefixed with the leg's name in the model).
        body: One of :data:`BODIES`.
        shape: ``"box"`` (``size`` the three full sides along its axes), ``"sphere"``
            (``(radius,)``) or ``"cylinder"`` (``(radius, length)``, axis its third axis).
        size: [m].
        rotation: (3, 3) its axes (columns) in its frame: ``K`` for a leg's parts (and the
            sockets), ``P`` for the platform disc, ``B`` for the base plate.
        centre: (3,) [m] its centre in that frame.
        rgba: Colour in [0, 1].
        keys: The dimensions that size or place it.
    """

    name: str
    body: str
    shape: str
    size: tuple[float, ...]
    rotation: NDArray
    centre: NDArray
    rgba: tuple[float, float, float, float]
    keys: tuple[str, ...]


def box_axes(a: NDArray) -> NDArray:
    r"""Axes (3, 3) (columns) of a box along the unit direction ``a``:
    :math:`(a,\ \hat y,\ a \times \hat y)` with :math:`\hat y = z \times a / |z \times a|`
    (:math:`\hat y = y` for a vertical ``a``)."""
    a = np.asarray(a, dtype=float)
    a = a / np.linalg.norm(a)
    y = np.cross([0.0, 0.0, 1.0], a)
    n = float(np.linalg.norm(y))
    y = np.array([0.0, 1.0, 0.0]) if n < 1e-9 else y / n
    return np.column_stack([a, y, np.cross(a, y)])


def leg_parts(d: Mapping[str, Any], home_height: float, axes: NDArray) -> tuple[Part, ...]:
    """A leg's parts in its layout frame ``K`` (module docstring), and its socket.

    Args:
        d: The dimensions, key -> SI value.
        home_height: :math:`h_E` [m], the rotule centre's height above the base plate's top.
        axes: (3, 3) the unit joint axes in ``L``, rows radial, tangential, passive.
    """
    L, W, H = (float(v) for v in d["stage_size"])
    hs = float(d["stage_stator_height"])
    xs = float(d["rotule_inset"])
    base = -float(home_height)
    ar, _, u = (np.asarray(a, dtype=float) / np.linalg.norm(a) for a in axes)
    Rr, Ru = box_axes(ar), box_axes(u)
    n = Ru[:, 2]  # the slide's normal, up
    ax = np.array([xs, 0.0, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    stage = ("stage_size", "stage_stator_height", "rotule_inset")
    out = [
        Part("leg_mount_0", "mount", "box", (L, W, hs), Rr, ax + (base + hs / 2) * z, _STEEL, stage),
        Part("radial_carriage_0", "radial", "box", (L, W, H - hs), Rr, ax + (base + (hs + H) / 2) * z, _ALU,
             stage),
        Part("tangential_stator_0", "radial", "box", (W, L, hs), Rr, ax + (base + H + hs / 2) * z, _STEEL,
             stage),
        Part("tangential_carriage_0", "tangential", "box", (W, L, H - hs), Rr,
             ax + (base + H + (hs + H) / 2) * z, _ALU, stage),
    ]
    lb, wb, tb = (float(v) for v in d["slide_block_size"])
    wr, tr = (float(v) for v in d["slide_rail_section"])
    lo, hi = (float(v) for v in d["passive_travel"])
    hr = float(d["rotule_height"])
    c, s_ = math.cos(RAIL_TURN), math.sin(RAIL_TURN)
    Rv = Ru @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])  # the section turned about u
    rail_centre = -hr * z - 0.5 * (lo + hi) * u  # at home; it moves with the rotule
    below = 0.5 * (s_ * wr + c * tr)  # the rail's half extent along n
    block_centre = -hr * z - (below + 0.5 * tb) * n  # under the rail, on the tangential slider
    rb, rn = float(d["rotule_radius"]), float(d["rotule_neck_radius"])
    s = socket(d)
    slide = ("passive_travel", "slide_block_size", "slide_rail_section", "rotule_height")
    out += [
        Part("slide_block_0", "tangential", "box", (lb, wb, tb), Ru, block_centre, _ALU, slide),
        Part("slide_rail_0", "passive", "box", (rail_length(d), wr, tr), Rv, rail_centre, _BLUE, slide),
        Part("rotule_neck_0", "passive", "cylinder", (rn, hr), np.eye(3), -0.5 * hr * z, _RUBY,
             ("rotule_neck_radius", "rotule_height")),
        Part("rotule_0", "passive", "sphere", (rb,), np.eye(3), np.zeros(3), _RUBY, ("rotule_radius",)),
        Part("socket_0", "platform", "cylinder", (s.radius, s.height), np.eye(3),
             0.5 * (float(d["platform_clearance"]) - s.rim_depth) * z, _SOCKET,
             ("socket_radius", "rotule_radius", "rotule_neck_radius", "rotule_tilt_max",
              "platform_clearance")),
    ]
    return tuple(out)


def platform_parts(d: Mapping[str, Any], footprint: tuple[float, float]) -> tuple[Part, Part]:
    """The platform disc (in ``P``) and the base plate (in ``B``) from the dimensions and the
    datasheet ``footprint`` (x, y) [m]."""
    c, t = float(d["platform_clearance"]), float(d["platform_thickness"])
    b = float(d["base_thickness"])
    return (
        Part("platform_disc", "platform", "cylinder", (float(d["platform_radius"]), t), np.eye(3),
             np.array([0.0, 0.0, c + t / 2]), _DISC,
             ("platform_radius", "platform_thickness", "platform_clearance")),
        Part("base_plate", "base", "box", (float(footprint[0]), float(footprint[1]), b), np.eye(3),
             np.array([0.0, 0.0, -b / 2]), _BASE, ("base_thickness",)),
    )


@dataclass(frozen=True)
class Guide:
    """A guided part and its guide (module docstring).

    Attributes:
        carriage: The part the joint moves relative to the guide (``rotule_0`` for the ball).
        guide: The part it runs on or in (``socket_0`` for the ball).
        joint: The joint between them (``""`` for the ball and its socket).
        rule: ``"contained"``, ``"supported"`` or ``"seated"``.
    """

    carriage: str
    guide: str
    joint: str
    rule: str


def guides() -> tuple[Guide, ...]:
    """The guides of one leg (names without the leg's prefix)."""
    return (
        Guide("radial_carriage_0", "leg_mount_0", "radial", "supported"),
        Guide("tangential_carriage_0", "tangential_stator_0", "tangential", "supported"),
        Guide("slide_rail_0", "slide_block_0", "passive", "contained"),
        Guide("rotule_0", "socket_0", "", "seated"),
    )


__all__ = [
    "BODIES",
    "KEYS",
    "LIMIT_KEYS",
    "RAIL_TURN",
    "ROTULE_PARTS",
    "SHOWN_UNITS",
    "SPEC",
    "SPECS",
    "STATUSES",
    "DimensionSpec",
    "Guide",
    "Part",
    "Socket",
    "box_axes",
    "guides",
    "leg_parts",
    "platform_parts",
    "problems",
    "rail_length",
    "socket",
    "tilt_from_socket",
    "value_text",
]
