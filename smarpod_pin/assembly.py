r"""Closed-chain SmarPod in Pinocchio: one leg URDF placed three times, a platform, three closures.

Tree (an open kinematic tree, as Pinocchio wants it):

- the universe carries the base plate;
- three copies of the leg URDF, its names prefixed ``A_``, ``B_``, ``C_``; the copy of
  leg :math:`i` has its root frame ``L_i`` at :math:`{}^B M_{L_i} = (R_z(\varphi_i), m_i)`;
- the platform: a free-flyer joint ``platform`` placed at :math:`E_0 = (0, 0, h_E)`,
  so its configuration is the identity at home (``pin.neutral`` is home).

The mount :math:`m_i` is computed, not written: with :math:`\rho` the leg's rotule
centre in ``L`` at :math:`q = 0` (read from the URDF),
:math:`m_i = E_0 + e\, r_i - R_z(\varphi_i)\, \rho`, so that every rotule is at home
on the platform's rotule point :math:`E_0 + e\, r_i`.

Shapes and the passive travel come from the geometry file's ``[dimensions]``
(:mod:`smarpod_pin.dimensions`), never from the URDF (which may not have ``<visual>`` or
``<collision>`` elements, nor bounds on the passive joint): :func:`dressed_leg` gives the URDF's
leg its passive limits and its parts, each placed on its joint from the layout frame ``K``
(origin the rotule centre at home), so the URDF's joint origins place frames only; the base
plate, the platform disc and the three sockets are added here. Each part is one geometry object
in both the collision and the visual model (what is drawn is what is checked), and
:attr:`Assembly.basis` records the dimensions (and their status) each part and each limit rests on.

Geometric errors (:class:`~smarpod_pin.geometry.LegDeviation`, from the geometry file's
``[deviations.<leg>]``) are applied to the model itself: the mount shifts by the zero
offset, each joint becomes a ``JointModelPrismaticUnaligned`` with its tilted axis
(actuators: of length :math:`1 + k`, so a sensor value :math:`q` moves
:math:`(1 + k)\, q`), and the platform's rotule point shifts. So every algorithm
that reads the model sees the calibrated geometry.

Loop closure :math:`i` is a :class:`pinocchio.PointAnchorConstraintModel` between the
leg's rotule frame (joint ``X_passive``) and the platform point :math:`e\, r_i` (joint
``platform``), wrapped in :class:`pinocchio.ConstraintModel`. Its residual
``constraint_position_error`` (3,) [m] is zero when the chain is closed and its
Jacobian from :func:`pinocchio.getConstraintsJacobian` is ``+d(residual)/dv``.

Configuration layout: ``q_pin = [A_radial, A_tangential, A_passive, B_..., C_...,
x, y, z, qx, qy, qz, qw]`` (nq = 16, nv = 15); the platform's part is the
free-flyer relative to its home placement.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import dimensions as dims
from . import resources
from ._validate import length_array, path_arg
from .atomic import write_text
from .exceptions import GeometryFileError, OutOfRangeError
from .geometry import Geometry, LegDeviation, did_you_mean, utf8_reason
from .rotations import rot_z

JOINTS: tuple[str, ...] = ("radial", "tangential", "passive")
PASSIVE_JOINT = "passive"
ROTULE_FRAME = "rotule"
LEG_ROOT_FRAME = "leg_mount"
PLATFORM = "platform"
BASE_PLATE = "base_plate"
PLATFORM_DISC = "platform_disc"
#: A leg's socket (on the platform): ``<leg>_socket_0``.
SOCKET = "socket_0"
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


@dataclass(frozen=True)
class LegIndices:
    """Where one leg sits in the assembled Pinocchio model.

    Attributes:
        name: Leg name (``"A"``...).
        joint_ids: Joint indices of radial, tangential, passive.
        idx_q: Their indices in ``q_pin`` (prismatic: also in the tangent space).
        idx_v: Their indices in the velocity vector.
        rotule_frame_id: Frame ``<name>_rotule``.
        mount_frame_id: Frame ``<name>_leg_mount`` (the leg frame ``L``).
        platform_point_frame_id: Frame ``platform_rotule_<name>`` on the platform.
    """

    name: str
    joint_ids: tuple[int, int, int]
    idx_q: tuple[int, int, int]
    idx_v: tuple[int, int, int]
    rotule_frame_id: int
    mount_frame_id: int
    platform_point_frame_id: int


@dataclass
class Assembly:
    """The Pinocchio side of a SmarPod: models, names and constraints.

    Attributes:
        model: Kinematic tree (legs and free-flyer platform).
        collision_model: Collision geometry (coal shapes, from the dimensions).
        visual_model: Visual geometry (the same shapes, coloured).
        constraint_models: Three loop closures, rows A, B, C (``pin.ConstraintModel``).
        legs: Indices of each leg.
        platform_joint_id: The free-flyer joint of the platform.
        platform_frame_id: Frame ``platform`` (the platform frame ``P``, origin ``E``).
        platform_idx_q: First index of the free-flyer in ``q_pin``.
        platform_idx_v: First index of the free-flyer in the velocity vector.
        home_placement: SE3 of ``P`` in ``B`` at home.
        name: Name of the geometry it was built from.
    """

    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    constraint_models: list[pin.ConstraintModel]
    legs: tuple[LegIndices, LegIndices, LegIndices]
    platform_joint_id: int
    platform_frame_id: int
    platform_idx_q: int
    platform_idx_v: int
    home_placement: pin.SE3
    name: str = "smarpod"
    #: What it was built from, ``(geometry, urdf path, urdf text)``: it pickles as that and
    #: is rebuilt on unpickling (Pinocchio's constraint models do not pickle).
    source: tuple[Geometry, str, str] | None = field(default=None, repr=False, compare=False)
    #: What each shape and limit rests on: geometry object name (and the limits ``"passive"``,
    #: ``"rotule_tilt"``) -> ``(dimension, status)`` pairs (:mod:`smarpod_pin.dimensions`).
    basis: dict[str, tuple[tuple[str, str], ...]] = field(default_factory=dict, repr=False, compare=False)

    def input_files(self) -> tuple[Path, ...]:
        """The files it was built from (:mod:`smarpod_pin.inputs`): its geometry file, the URDF and
        nothing else (the shapes are made from the geometry's dimensions, not read from meshes)."""
        if self.source is None:
            return ()
        geometry, urdf, _ = self.source
        return (*geometry.input_files(), *urdf_files(urdf))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        if self.source is None:
            raise TypeError("this Assembly does not know what it was built from, so it cannot be pickled")
        return _rebuild_assembly, self.source

    # -- the configuration layout ------------------------------------------------------------
    def checked_configuration(self, q_pin: Any, name: str = "q_pin") -> NDArray:
        """``q_pin`` as a configuration (nq,): finite, its platform quaternion of unit norm (to 1e-6).

        Raises:
            ShapeError, NonFiniteInputError, ArgumentTypeError: not a finite (nq,) array.
            OutOfRangeError: the quaternion's norm is not 1 (a zero quaternion, say).
        """
        nq = self.model.nq
        qp = length_array(name, q_pin, (nq,), f"({nq},) full configuration [m; quaternion -]")
        k = self.platform_idx_q
        norm = float(np.linalg.norm(qp[k + 3 : k + 7]))
        if abs(norm - 1.0) > 1e-6:
            raise OutOfRangeError(
                f"|{name}[{k + 3}:{k + 7}]| (the platform quaternion's norm)", norm, "[1 - 1e-6, 1 + 1e-6]"
            )
        return qp

    def configuration(self, q: NDArray, placement: pin.SE3) -> NDArray:
        """Full configuration (nq,) from joint values ``q`` (3, 3) [m] and the SE3 of ``P`` in ``B``."""
        q_pin = np.zeros(self.model.nq)
        for i, leg in enumerate(self.legs):
            q_pin[list(leg.idx_q)] = q[i]
        k = self.platform_idx_q
        q_pin[k : k + 7] = pin.SE3ToXYZQUAT(self.home_placement.actInv(placement))
        return q_pin

    def joints_of(self, q_pin: NDArray) -> NDArray:
        """Joint values (3, 3) [m] of a full configuration (nq,)."""
        return np.array([q_pin[list(leg.idx_q)] for leg in self.legs])

    def platform_placement(self, q_pin: NDArray) -> pin.SE3:
        """SE3 of ``P`` in ``B`` in a full configuration (nq,)."""
        k = self.platform_idx_q
        return self.home_placement * pin.XYZQUATToSE3(q_pin[k : k + 7])


_SHAPES = ("box", "cylinder", "sphere", "mesh", "capsule")
#: The URDF schema (the elements urdfdom reads): tag -> (attributes, required attributes, child
#: elements). An attribute holds text (``"text"``), ``n`` space-separated finite numbers (an int) or
#: one of a tuple of words.
_URDF_SCHEMA: dict[str, tuple[dict[str, Any], tuple[str, ...], tuple[str, ...]]] = {
    "robot": ({"name": "text", "version": "text"}, ("name",),
              ("link", "joint", "material", "transmission", "gazebo")),
    "link": ({"name": "text"}, ("name",), ("inertial", "visual", "collision")),
    "inertial": ({}, (), ("origin", "mass", "inertia")),
    "mass": ({"value": 1}, ("value",), ()),
    "inertia": (dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
                ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), ()),
    "visual": ({"name": "text"}, (), ("origin", "geometry", "material")),
    "collision": ({"name": "text"}, (), ("origin", "geometry")),
    "origin": ({"xyz": 3, "rpy": 3}, (), ()),
    "geometry": ({}, (), _SHAPES),
    "box": ({"size": 3}, ("size",), ()),
    "cylinder": ({"radius": 1, "length": 1}, ("radius", "length"), ()),
    "capsule": ({"radius": 1, "length": 1}, ("radius", "length"), ()),
    "sphere": ({"radius": 1}, ("radius",), ()),
    "mesh": ({"filename": "text", "scale": 3}, ("filename",), ()),
    "material": ({"name": "text"}, (), ("color", "texture")),
    "color": ({"rgba": 4}, ("rgba",), ()),
    "texture": ({"filename": "text"}, (), ()),
    "joint": ({"name": "text",
               "type": ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")},
              ("name", "type"),
              ("origin", "parent", "child", "axis", "calibration", "dynamics", "limit", "mimic",
               "safety_controller")),
    "parent": ({"link": "text"}, ("link",), ()),
    "child": ({"link": "text"}, ("link",), ()),
    "axis": ({"xyz": 3}, ("xyz",), ()),
    "calibration": ({"rising": 1, "falling": 1, "reference_position": 1}, (), ()),
    "dynamics": ({"damping": 1, "friction": 1}, (), ()),
    "limit": ({"lower": 1, "upper": 1, "effort": 1, "velocity": 1}, ("effort", "velocity"), ()),
    "mimic": ({"joint": "text", "multiplier": 1, "offset": 1}, ("joint",), ()),
    "safety_controller": (
        {"soft_lower_limit": 1, "soft_upper_limit": 1, "k_position": 1, "k_velocity": 1}, ("k_velocity",), ()
    ),
}
#: Extensions of ``<robot>`` the package does not read: allowed, their content unchecked (but its depth).
_URDF_OPAQUE = ("transmission", "gazebo")
#: Deepest element nesting accepted (``<robot>`` is 1). The URDF's own elements nest 5 deep
#: (robot > link > visual > geometry > box); the extensions may use a few more.
URDF_MAX_DEPTH = 10
_URDF_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
#: Below this, the three unit joint axes (``|det|``) or two of them (``|a x b|``) are dependent.
AXIS_DEPENDENCE_TOLERANCE = 1e-6


def _urdf_numbers(path: Path, where: str, text: str, n: int) -> NDArray:
    """``n`` finite numbers separated by spaces (URDF attribute syntax)."""
    parts = text.split()
    if len(parts) != n or not all(_URDF_NUMBER.fullmatch(t) for t in parts):
        what = "a finite number" if n == 1 else f"{n} finite numbers separated by spaces"
        raise GeometryFileError(path, where, f"must be {what}, got {text!r}")
    vals = np.array([float(t) for t in parts])
    if not np.isfinite(vals).all():
        raise GeometryFileError(path, where, f"must be finite, got {text!r}")
    return vals


def _check_urdf_xml(path: Path, raw: bytes) -> None:
    """Check the URDF file before Pinocchio reads it (so a bad file gives only our error).

    Checked: UTF-8 (else the byte offset of the first bad byte); well-formed XML (line and
    column); root ``<robot>``; every element, child and attribute known to the URDF schema
    (nearest valid name suggested), single elements not repeated, required attributes
    present, numbers where numbers go (count, syntax, finite); nesting at most
    :data:`URDF_MAX_DEPTH`; every ``<geometry>`` with one shape; joints naming existing
    links, with a non-zero axis, ``<limit>`` on prismatic and revolute joints with explicit
    ``lower <= upper`` (urdfdom takes a missing bound as 0).
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise GeometryFileError(path, f"byte {exc.start}", utf8_reason(raw, exc, "a URDF (XML)")) from exc
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        msg = re.sub(r": line \d+, column \d+$", "", str(exc))
        raise GeometryFileError(
            path, f"line {line}, column {col}", f"URDF does not parse: not well-formed XML ({msg})"
        ) from exc
    if root.tag != "robot":
        raise GeometryFileError(path, str(root.tag), f"root element must be <robot>, got <{root.tag}>")
    stack: list[tuple[ET.Element, str, int, bool]] = [(root, "robot", 1, False)]
    while stack:
        el, label, depth, opaque = stack.pop()
        if depth > URDF_MAX_DEPTH:
            raise GeometryFileError(
                path, label, f"elements nested {depth} deep; expected at most {URDF_MAX_DEPTH} "
                "(URDF elements nest 5 deep: robot > link > visual > geometry > box)"
            )
        children: tuple[str, ...] = ()
        if not opaque:
            attrs, required, children = _URDF_SCHEMA[el.tag]
            for a, v in el.attrib.items():
                where = f"{label} @{a}"
                if a not in attrs:
                    raise GeometryFileError(
                        path, where, f"unknown attribute {a!r} of <{el.tag}>{did_you_mean(a, list(attrs))}; "
                        f"expected one of: {', '.join(attrs) or 'none'}"
                    )
                kind = attrs[a]
                if isinstance(kind, int):
                    _urdf_numbers(path, where, v, kind)
                elif isinstance(kind, tuple) and v not in kind:
                    raise GeometryFileError(
                        path, where, f"must be one of {', '.join(kind)}, got {v!r}{did_you_mean(v, kind)}"
                    )
            for a in required:
                if a not in el.attrib:
                    raise GeometryFileError(path, f"{label} @{a}", f"missing attribute {a!r} of <{el.tag}>")
            if el.tag == "geometry" and len(el) != 1:
                raise GeometryFileError(
                    path, label, f"must hold exactly one shape ({', '.join(_SHAPES)}), holds {len(el)}"
                )
        tags = [str(c.tag) for c in el]
        seen: dict[str, int] = {}
        pending = []
        for child, tag in zip(el, tags):
            if not opaque and tag not in children:
                raise GeometryFileError(
                    path, tag if el.tag == "robot" else f"{label} {tag}",
                    f"unknown element <{tag}> in <{el.tag}>{did_you_mean(tag, children)}; "
                    f"expected one of: {', '.join(children) or 'none'}",
                )
            k = seen[tag] = seen.get(tag, -1) + 1
            name = child.get("name")
            if el.tag == "robot" and name and tag in ("link", "joint", "material"):
                clabel = f"{tag} {name}"
            else:
                clabel = (tag if el.tag == "robot" else f"{label} {tag}") + (
                    f"[{k}]" if tags.count(tag) > 1 else "")
            repeatable = el.tag == "robot" or (el.tag == "link" and tag in ("visual", "collision"))
            if not opaque and k == 1 and not repeatable:
                raise GeometryFileError(
                    path, clabel, f"<{tag}> given twice in <{el.tag}> (urdfdom reads only the first); "
                    "expected one",
                )
            pending.append((child, clabel, depth + 1, opaque or tag in _URDF_OPAQUE))
        stack.extend(reversed(pending))  # depth first, in document order
    links = [str(link.get("name")) for link in root.findall("link")]
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            if link.find(tag) is not None:
                raise GeometryFileError(
                    path, f"link {link.get('name')} {tag}", "a leg's shapes are derived from the geometry "
                    "file's [dimensions] (smarpod_pin.dimensions); remove the URDF's <visual> and "
                    "<collision> elements (one place for every size)"
                )
    for joint in root.findall("joint"):
        label = f"joint {joint.get('name')}"
        kind = joint.get("type")
        for end in ("parent", "child"):
            e = joint.find(end)
            if e is None:
                raise GeometryFileError(path, f"{label} {end}", f'missing <{end} link="..."/>')
            if e.get("link") not in links:
                raise GeometryFileError(
                    path, f"{label} {end} @link", f"no link named {e.get('link')!r}"
                    f"{did_you_mean(e.get('link'), links)}; links are {', '.join(links)}"
                )
        axis = joint.find("axis")
        if axis is not None and kind not in ("fixed", "floating"):
            xyz = _urdf_numbers(path, f"{label} axis @xyz", axis.get("xyz", ""), 3)
            if np.linalg.norm(xyz) < 1e-12:
                raise GeometryFileError(
                    path, f"{label} axis", f"xyz = {axis.get('xyz')!r} is a zero vector; expected a non-zero "
                    "direction (3 numbers)"
                )
        limit = joint.find("limit")
        unit = "m" if kind == "prismatic" else "rad"
        if kind in ("prismatic", "revolute"):
            if limit is None:
                raise GeometryFileError(
                    path, f"{label} limit", f"missing <limit>; a {kind} joint needs lower, upper [{unit}], "
                    "effort and velocity"
                )
            for a in ("lower", "upper"):
                if joint.get("name") == PASSIVE_JOINT and a in limit.attrib:
                    raise GeometryFileError(
                        path, f"{label} limit @{a}", "the passive slide's travel is the geometry file's "
                        "dimensions.passive_travel; remove lower and upper here (one place for it)"
                    )
                if joint.get("name") != PASSIVE_JOINT and a not in limit.attrib:
                    raise GeometryFileError(
                        path, f"{label} limit @{a}", f"missing; expected the {a} bound [{unit}] (urdfdom "
                        "would silently take 0)"
                    )
        if limit is not None and "lower" in limit.attrib and "upper" in limit.attrib:
            lo = float(_urdf_numbers(path, f"{label} limit @lower", limit.attrib["lower"], 1)[0])
            hi = float(_urdf_numbers(path, f"{label} limit @upper", limit.attrib["upper"], 1)[0])
            if lo > hi:
                raise GeometryFileError(
                    path, f"{label} limit", f"lower = {lo!r} {unit} is above upper = {hi!r} {unit}; "
                    "expected lower <= upper"
                )


def _check_leg_axes(path: Path, model: pin.Model) -> None:
    """The three joint axes, in the leg frame, must be linearly independent (relative to their norms)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    axes = []
    for j in range(1, len(JOINTS) + 1):
        a = data.oMi[j].rotation @ prismatic_axis(model.joints[j])
        n = float(np.linalg.norm(a))
        if n < 1e-12:
            raise GeometryFileError(
                path, f"joint {JOINTS[j - 1]} axis", "is a zero vector; expected a non-zero direction"
            )
        axes.append(a / n)
    for i in range(len(axes)):
        for j in range(i + 1, len(axes)):
            s = float(np.linalg.norm(np.cross(axes[i], axes[j])))
            if s < AXIS_DEPENDENCE_TOLERANCE:
                raise GeometryFileError(
                    path, f"joint {JOINTS[j]} axis", f"is parallel to the joint {JOINTS[i]} axis "
                    f"(|a x b| = {s:.3g} for unit axes in the leg frame); expected linearly independent axes "
                    f"(|a x b| >= {AXIS_DEPENDENCE_TOLERANCE:g})"
                )
    det = float(np.linalg.det(np.array(axes)))
    if abs(det) < AXIS_DEPENDENCE_TOLERANCE:
        raise GeometryFileError(
            path, f"joint {JOINTS[-1]} axis", f"is coplanar with the {JOINTS[0]} and {JOINTS[1]} axes "
            f"(|det| = {abs(det):.3g} for unit axes in the leg frame); expected three linearly independent "
            f"axes (|det| >= {AXIS_DEPENDENCE_TOLERANCE:g})"
        )


def urdf_files(urdf: str | Path | None) -> tuple[Path, ...]:
    """The files a one-leg URDF makes a robot read (:mod:`smarpod_pin.inputs`): the URDF itself,
    which names no other file (its shapes come from the geometry file's dimensions); ``None``:
    the packaged URDF."""
    from .inputs import existing_files

    return existing_files([resources.leg_urdf_path() if urdf is None else urdf])


def load_leg(urdf: str | Path) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Parse and check the one-leg URDF.

    Checked: everything :func:`_check_urdf_xml` checks (UTF-8, well-formed XML, the URDF
    schema, nesting, links, axes, limits), before Pinocchio reads the file; then, on the
    Pinocchio model, the prismatic chain ``radial -> tangential -> passive``, the ``rotule``
    frame on ``passive``, and three linearly independent joint axes.

    Raises:
        GeometryFileError: naming the file, the element or attribute (e.g. ``joint radial
            axis``, ``joint passive limit``) and what was expected.
    """
    path = path_arg("urdf", urdf)
    if not path.is_file():
        raise GeometryFileError(path, "", "URDF file not found")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise GeometryFileError(path, "", f"cannot read file: {exc.strerror or exc}") from exc
    _check_urdf_xml(path, raw)
    try:
        model, collision, visual = pin.buildModelsFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise GeometryFileError(path, "", f"URDF does not parse: {exc}") from exc
    names = list(model.names)[1:]
    if names != list(JOINTS):
        raise GeometryFileError(
            path, "joint", f"expected the joint chain {list(JOINTS)}, found {names}"
        )
    for j, name in enumerate(JOINTS, start=1):
        kind = model.joints[j].shortname()
        if kind not in _PRISMATIC:
            raise GeometryFileError(path, f"joint {name}", f"must be prismatic, is {kind}")
        if model.parents[j] != j - 1:
            raise GeometryFileError(
                path, f"joint {name}", "joints must form the chain radial -> tangential -> passive"
            )
    if not model.existFrame(ROTULE_FRAME, pin.BODY):
        raise GeometryFileError(path, "link rotule", "missing link 'rotule' (the rotule centre)")
    fid = model.getFrameId(ROTULE_FRAME, pin.BODY)
    if model.frames[fid].parentJoint != len(JOINTS):
        raise GeometryFileError(path, "link rotule", "the rotule must be carried by the passive slide")
    _check_leg_axes(path, model)
    return model, collision, visual


def _prefixed(
    model: pin.Model, collision: pin.GeometryModel, visual: pin.GeometryModel, prefix: str
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Copies of a leg with every joint, frame and geometry name prefixed."""
    m = model.copy()
    for j in range(1, m.njoints):
        m.names[j] = prefix + m.names[j]
    for i in range(1, m.nframes):
        f = m.frames[i]
        f.name = prefix + f.name
        m.frames[i] = f
    out = []
    for geom in (collision, visual):
        g = geom.copy()
        for k in range(g.ngeoms):
            g.geometryObjects[k].name = prefix + g.geometryObjects[k].name
        out.append(g)
    return m, out[0], out[1]


def prismatic_axis(jm: pin.JointModel) -> NDArray:
    """Axis of a prismatic joint model, in its joint frame."""
    kind = jm.shortname()
    if kind == "JointModelPrismaticUnaligned":
        return np.array(jm.extract().axis, dtype=float)
    return np.eye(3)["XYZ".index(kind[-1])]


def tilt_basis(a: NDArray, up: NDArray) -> tuple[NDArray, NDArray]:
    r"""The tilt directions :math:`(n_1, n_2)` of the unit axis ``a`` about ``up`` (:func:`tilted_axis`)."""
    n1 = np.cross(up, a)
    if np.linalg.norm(n1) < 1e-9:  # axis along up: use the joint frame's x
        n1 = np.cross(a, np.cross(np.array([1.0, 0.0, 0.0]), a))
    n1 /= np.linalg.norm(n1)
    return n1, np.cross(a, n1)


def tilted_axis(
    a: NDArray, up: NDArray, tilt: NDArray, basis: tuple[NDArray, NDArray] | None = None
) -> NDArray:
    r"""Axis ``a`` (unit) tilted by ``tilt = (theta_1, theta_2)`` [rad] (see :class:`LegDeviation`).

    :math:`n_1 = up \times a / |up \times a|`, :math:`n_2 = a \times n_1`,
    :math:`a' = \cos|\theta|\, a + \sin|\theta|\, (\theta_1 n_1 + \theta_2 n_2) / |\theta|`.
    ``basis``: :func:`tilt_basis` of ``a`` and ``up`` when already computed (the same floats).
    """
    n1, n2 = tilt_basis(a, up) if basis is None else basis
    th = float(np.hypot(tilt[0], tilt[1]))
    if th == 0.0:
        return a.copy()
    return np.cos(th) * a + np.sin(th) * (tilt[0] * n1 + tilt[1] * n2) / th


def _deviated(model: pin.Model, dev: LegDeviation) -> pin.Model:
    """The leg model with its axes tilted and its actuators scaled (non-unit axes)."""
    if dev.is_zero:
        return model
    m = model.copy()
    d = m.createData()
    pin.forwardKinematics(m, d, pin.neutral(m))
    for j in range(1, m.njoints):
        a = prismatic_axis(m.joints[j])
        up = d.oMi[j].rotation.T @ np.array([0.0, 0.0, 1.0])  # leg z in the joint frame
        axis = tilted_axis(a / np.linalg.norm(a), up, np.asarray(dev.axis_tilt[j - 1]))
        if j - 1 < len(dev.scale):
            axis = axis * (np.linalg.norm(a) * (1.0 + dev.scale[j - 1]))
        jm = pin.JointModelPrismaticUnaligned(axis)
        jm.setIndexes(j, m.joints[j].idx_q, m.joints[j].idx_v)
        m.joints[j] = jm
    return m


def _rebuild_assembly(geometry: Geometry, urdf_path: str, urdf_text: str) -> Assembly:
    """Unpickle an :class:`Assembly`: rebuild it from its geometry and URDF (the file, or its text)."""
    path = Path(urdf_path)
    try:
        same = path.is_file() and path.read_text(encoding="utf-8") == urdf_text
    except OSError:
        same = False
    if not same:  # not on this machine: rebuild from the text it had
        import tempfile  # start-up: only to rebuild from a URDF text

        path = Path(tempfile.mkdtemp(prefix="smarpod_pin_urdf_")) / path.name
        write_text(path, urdf_text)
    return build_assembly(geometry, path)


#: Body of a part (:data:`smarpod_pin.dimensions.BODIES`) -> its joint in the leg model.
_LEG_BODY_JOINT = {"mount": 0, "radial": 1, "tangential": 2, "passive": 3}


def _coal_shape(part: dims.Part) -> coal.ShapeBase:
    """The coal shape of a part (box: full sides; sphere: radius; cylinder: radius, length) [m]."""
    if part.shape == "box":
        return coal.Box(*part.size)
    if part.shape == "sphere":
        return coal.Sphere(part.size[0])
    return coal.Cylinder(part.size[0], part.size[1])


def _append_part(collision: pin.GeometryModel, visual: pin.GeometryModel, part: dims.Part, name: str,
                 joint: int, frame: int, placement: pin.SE3) -> None:
    """The part as a geometry object of both models (drawn and checked alike)."""
    for gm in (collision, visual):
        go = pin.GeometryObject(name, joint, frame, placement, _coal_shape(part))
        go.meshColor = np.array(part.rgba)
        gm.addGeometryObject(go)


def _leg_home(model: pin.Model) -> tuple[pin.Data, NDArray, NDArray]:
    r"""The leg at ``q = 0``: its data, the rotule centre :math:`\rho` in ``L`` (3,) [m] and the unit
    joint axes in ``L`` (3, 3), rows radial, tangential, passive."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    rho = data.oMf[model.getFrameId(ROTULE_FRAME, pin.BODY)].translation.copy()
    axes = np.array([data.oMi[j].rotation @ prismatic_axis(model.joints[j])
                     for j in range(1, len(JOINTS) + 1)])
    return data, rho, axes / np.linalg.norm(axes, axis=1)[:, None]


def dressed_leg(
    geometry: Geometry, leg: tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """The URDF's leg (:func:`load_leg`) with its passive travel and shapes from the geometry's dimensions.

    A copy of the model with the passive joint's limits ``dimensions.passive_travel``, and the
    collision and visual models of the leg's parts (:func:`smarpod_pin.dimensions.leg_parts`,
    the socket excepted: it is the platform's), each placed on its joint so that at ``q = 0`` it
    is where the layout frame ``K`` (origin the rotule centre, axes of ``L``) puts it.
    """
    return _dress(geometry, leg)[0]


def _dress(
    geometry: Geometry, leg: tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]
) -> tuple[tuple[pin.Model, pin.GeometryModel, pin.GeometryModel], NDArray, tuple[dims.Part, ...]]:
    r""":func:`dressed_leg`, and what it derived on the way: the rotule centre :math:`\rho` in ``L``
    (3,) [m] and the leg's parts (:func:`smarpod_pin.dimensions.leg_parts`, the socket included)."""
    model = leg[0].copy()
    d = geometry.dimensions
    idx = model.joints[len(JOINTS)].idx_q
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    lower[idx], upper[idx] = d["passive_travel"]
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    data, rho, axes = _leg_home(model)
    frames = {j: next(i for i, f in enumerate(model.frames) if f.parentJoint == j and f.type == pin.BODY)
              for j in _LEG_BODY_JOINT.values()}
    collision, visual = pin.GeometryModel(), pin.GeometryModel()
    parts = dims.leg_parts(d, geometry.home_height, axes)
    for part in parts:
        if part.body == "platform":
            continue
        j = _LEG_BODY_JOINT[part.body]
        placement = data.oMi[j].actInv(pin.SE3(part.rotation, rho + part.centre))
        _append_part(collision, visual, part, part.name, j, frames[j], placement)
    return (model, collision, visual), rho, parts


def _basis(geometry: Geometry, collision: pin.GeometryModel, parts: Sequence[dims.Part]
           ) -> dict[str, tuple[tuple[str, str], ...]]:
    """Geometry object name -> ``(dimension, status)`` of the dimensions that size it (``parts``: a
    leg's, the platform disc and the base plate); the limits ``"passive"`` and ``"rotule_tilt"`` ->
    theirs (:data:`smarpod_pin.dimensions.LIMIT_KEYS`)."""
    keys = {p.name: p.keys for p in parts}
    out = {}
    for go in collision.geometryObjects:
        own = next((go.name[len(leg) + 1:] for leg in geometry.leg_names if go.name.startswith(f"{leg}_")
                    and go.name[len(leg) + 1:] in keys), go.name)
        if own in keys:
            out[go.name] = geometry.basis(keys[own])
    out.update({k: geometry.basis(v) for k, v in dims.LIMIT_KEYS.items()})
    return out


def build_assembly(
    geometry: Geometry,
    urdf: str | Path,
    leg: tuple[pin.Model, pin.GeometryModel, pin.GeometryModel] | None = None,
) -> Assembly:
    """Assemble the closed-chain SmarPod from a geometry and the one-leg URDF.

    ``leg``: :func:`dressed_leg` of the geometry and of :func:`load_leg` of ``urdf``, when the
    caller already has it (not modified).
    """
    if leg is None:  # dressed here: its rotule centre and parts as derived on the way
        (leg_model, leg_collision, leg_visual), rho, parts = _dress(geometry, load_leg(urdf))
    else:
        leg_model, leg_collision, leg_visual = leg
        _, rho, axes = _leg_home(leg_model)
        parts = dims.leg_parts(geometry.dimensions, geometry.home_height, axes)

    E0 = geometry.home_position
    e = geometry.rotule_circumradius
    radial = geometry.radial_units()
    d = geometry.dimensions

    model = pin.Model()
    model.name = "smarpod"
    collision = pin.GeometryModel()
    visual = pin.GeometryModel()
    disc, base = dims.platform_parts(d, tuple(geometry.value("datasheet.footprint"))[:2])
    _append_part(collision, visual, base, BASE_PLATE, 0, 0, pin.SE3(base.rotation, base.centre))

    for name, phi, r, dev in zip(geometry.leg_names, geometry.leg_azimuths, radial, geometry.deviations):
        Rz = rot_z(float(phi))
        mount = pin.SE3(Rz, E0 + e * r - Rz @ rho + np.asarray(dev.zero_offset))
        m, c, v = _prefixed(_deviated(leg_model, dev), leg_collision, leg_visual, f"{name}_")
        # appendModel returns a new model each call; both calls build the same tree.
        _, visual = pin.appendModel(model, m, visual, v, 0, mount)
        model, collision = pin.appendModel(model, m, collision, c, 0, mount)

    home = pin.SE3(np.eye(3), E0.copy())
    jp = model.addJoint(0, pin.JointModelFreeFlyer(), home, PLATFORM)
    mass = float(geometry.value("datasheet.mass")) * 0.1  # platform: a tenth of the robot (assumed)
    inertia = pin.Inertia.FromCylinder(mass, disc.size[0], disc.size[1])
    model.appendBodyToJoint(jp, inertia.se3Action(pin.SE3(np.eye(3), disc.centre)), pin.SE3.Identity())
    fp = model.addBodyFrame(PLATFORM, jp, pin.SE3.Identity(), 0)
    point_frames = []
    for name, r, dev in zip(geometry.leg_names, radial, geometry.deviations):
        point = e * r + np.asarray(dev.platform_point)
        point_frames.append(
            model.addFrame(
                pin.Frame(f"platform_rotule_{name}", jp, fp, pin.SE3(np.eye(3), point), pin.OP_FRAME), False
            )
        )
    _append_part(collision, visual, disc, PLATFORM_DISC, jp, fp, pin.SE3(disc.rotation, disc.centre))
    # the sockets, on the platform at the rotule points (without their deviations: micrometres)
    sock = next(p for p in parts if p.name == SOCKET)
    for name, phi, r in zip(geometry.leg_names, geometry.leg_azimuths, radial):
        Rz = rot_z(float(phi))
        _append_part(collision, visual, sock, f"{name}_{SOCKET}", jp, fp,
                     pin.SE3(Rz @ sock.rotation, e * r + Rz @ sock.centre))

    legs = []
    constraints = []
    for name, fpt in zip(geometry.leg_names, point_frames):
        jids = tuple(model.getJointId(f"{name}_{j}") for j in JOINTS)
        fr = model.getFrameId(f"{name}_{ROTULE_FRAME}", pin.BODY)
        fm = model.getFrameId(f"{name}_{LEG_ROOT_FRAME}", pin.BODY)
        legs.append(
            LegIndices(
                name=name,
                joint_ids=jids,  # type: ignore[arg-type]
                idx_q=tuple(model.joints[j].idx_q for j in jids),  # type: ignore[arg-type]
                idx_v=tuple(model.joints[j].idx_v for j in jids),  # type: ignore[arg-type]
                rotule_frame_id=fr,
                mount_frame_id=fm,
                platform_point_frame_id=fpt,
            )
        )
        anchor = pin.PointAnchorConstraintModel(
            model, jids[2], model.frames[fr].placement, jp, model.frames[fpt].placement
        )
        anchor.name = f"closure_{name}"
        constraints.append(pin.ConstraintModel(anchor))

    return Assembly(
        model=model,
        collision_model=collision,
        visual_model=visual,
        constraint_models=constraints,
        legs=tuple(legs),  # type: ignore[arg-type]
        platform_joint_id=jp,
        platform_frame_id=fp,
        platform_idx_q=model.joints[jp].idx_q,
        platform_idx_v=model.joints[jp].idx_v,
        home_placement=home,
        name=geometry.name,
        source=(geometry, str(urdf), Path(urdf).read_text(encoding="utf-8")),
        basis=_basis(geometry, collision, (*parts, disc, base)),
    )
