r"""The robot at any deviations without rebuilding it: one parse, one assembly, a model copy per call.

The fit (:func:`~.identification.identify`), the identifiability analysis and the
experiment design evaluate the measurement models (:mod:`.models`) at many deviation
vectors :math:`\theta` (42,) of one assembly (:mod:`.parameters`). Building a
:class:`~smarpod_pin.robot.SmarPod` for each costs about 5 ms (the URDF parsed and
checked, three leg copies appended, the closures built). :class:`KinematicsEvaluator`
parses the one-leg URDF once and builds the assembly of its base geometry once
(:func:`~smarpod_pin.assembly.build_assembly`); :meth:`KinematicsEvaluator.at` then puts
the deviations :math:`\theta` into a copy of that Pinocchio model, exactly where
:func:`~smarpod_pin.assembly.build_assembly` puts them (leg :math:`i`: azimuth
:math:`\varphi_i`, radial unit :math:`r_i`; :math:`E_0` the home position of ``E``,
:math:`e` the rotule circumradius, :math:`\rho` the rotule centre in ``L`` at
:math:`q = 0`):

- the leg's mount :math:`{}^B M_{L_i} = (R_z(\varphi_i),\ E_0 + e\, r_i - R_z(\varphi_i)\,\rho
  + \delta_i)` (:math:`\delta_i` the zero offset [m]), composed as
  :func:`pinocchio.appendModel` composes it into the placements of the leg's joints,
  frames and geometries attached to the base, and into the base body's inertia;
- the joints of a deviated leg: ``JointModelPrismaticUnaligned`` along the URDF axis
  :math:`a` tilted in its joint frame by :func:`~smarpod_pin.assembly.tilted_axis`
  (:math:`\theta_1 n_1 + \theta_2 n_2` [rad]), of length :math:`|a|\,(1 + k)` for the
  two actuators (:math:`k` the scale error [-]); a leg without deviation keeps the URDF's
  joints;
- the platform's rotule point :math:`e\, r_i + \pi_i` in ``P`` [m] (:math:`\pi_i` the
  platform-point deviation): its frame and the closure anchor.

The same floats go through the same operations as in a rebuild, so the copy is the model
``build_assembly(geometry)`` builds, bit for bit (tested: joints, placements, frames,
inertias, geometries, anchors), and the maps read from it
(:meth:`~smarpod_pin.leg_maps.LegAffineMaps.from_assembly`) are ``SmarPod(geometry).maps``:
the Pinocchio model stays the source of truth of every prediction.

State: the evaluator is read-only after construction (its template model is only
copied), so any number of threads may call :meth:`~KinematicsEvaluator.at`; each call
owns its copy, inside the :class:`Kinematics` it returns. Both pickle: the evaluator as
its base geometry and URDF (rebuilt), a :class:`Kinematics` as its geometry and the URDF
text (:class:`~smarpod_pin.assembly.Assembly`).
"""

from __future__ import annotations

import dataclasses
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .. import resources
from .._validate import finite_array, path_arg
from ..assembly import (
    ROTULE_FRAME,
    Assembly,
    build_assembly,
    dressed_leg,
    load_leg,
    prismatic_axis,
    tilt_basis,
    tilted_axis,
)
from ..dgm import DGMSolver, ModeSolver
from ..exceptions import CalibrationError
from ..geometry import Geometry
from ..leg_maps import LegAffineMaps
from ..limits import Limits
from ..robot import SmarPod
from ..rotations import rot_z
from .parameters import PER_LEG, with_deviation_vector
from .sensitivity import GeometrySensitivity

_Z = np.array([0.0, 0.0, 1.0])


@dataclasses.dataclass(frozen=True, eq=False)
class Kinematics:
    """What the measurement models read of a robot: its assembly, maps, limits and DGM.

    One evaluation's: from :meth:`KinematicsEvaluator.at`, its assembly holds a model copy
    no other object holds; from :meth:`of`, the built robot's own (read, never written).
    The DGM solvers are built on first use and belong to this object.

    Attributes:
        geometry: The geometry (base values and the deviations evaluated; its sensor model is the
            one the measurement models apply to readings, :func:`~.models.forward`).
        assembly: Its Pinocchio side.
        maps: The legs' affine maps read from that model.
        limits: Joint travels and rotule tilt limit.
    """

    geometry: Geometry
    assembly: Assembly
    maps: LegAffineMaps
    limits: Limits

    @classmethod
    def of(cls, robot: SmarPod | Kinematics) -> Kinematics:
        """The kinematics of a built robot (its own assembly, maps and limits), or ``robot`` itself."""
        if isinstance(robot, Kinematics):
            return robot
        return cls(robot.geometry, robot.assembly, robot.maps, robot.limits)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle as the four fields (the solvers are rebuilt on first use)."""
        return Kinematics, (self.geometry, self.assembly, self.maps, self.limits)

    @property
    def home_position(self) -> NDArray:
        """Platform centre ``E`` at home in ``B`` (3,) [m]."""
        return np.array(self.assembly.home_placement.translation)

    @cached_property
    def dgm(self) -> DGMSolver:
        """The DGM solver of this model (:class:`~smarpod_pin.dgm.DGMSolver`, built on first use)."""
        return DGMSolver(self.assembly, self.maps, self.limits)

    @cached_property
    def modes(self) -> ModeSolver:
        """Every assembly mode (:class:`~smarpod_pin.dgm.ModeSolver`, on first use: the DGM's fallback)."""
        return ModeSolver(self.dgm)


@dataclasses.dataclass(frozen=True)
class _Leg:
    """What :meth:`KinematicsEvaluator.at` writes for one leg, and the constants it writes it from.

    Attributes:
        mount_rotation: :math:`R_z(\\varphi_i)`.
        mount_translation: :math:`E_0 + e\\, r_i - R_z(\\varphi_i)\\, \\rho` [m] (no zero offset).
        point: :math:`e\\, r_i` [m], the platform's rotule point in ``P`` without deviation.
        joint_ids, idx_q, idx_v: The leg's joints in the assembled model.
        urdf_joints: The URDF's joint models, indexed for the assembled model (undeviated leg).
        unit_axes: The URDF's unit joint axes in their joint frames (3, 3), rows joints.
        axis_norms: Their norms :math:`|a|` (3,).
        ups: The leg's vertical in each joint frame (3, 3), rows joints.
        bases: Their tilt directions ``(n1, n2)`` per joint (:func:`~smarpod_pin.assembly.tilt_basis`).
        root_joints: ``(assembled joint id, leg joint placement)`` of the joints on the leg's root.
        root_frames: ``(assembled frame id, leg frame placement)`` of the frames on the leg's root.
        root_collisions, root_visuals: ``(assembled geometry id, leg geometry placement)``.
        rotule_frame_id, point_frame_id: The rotule frame and the platform point frame.
    """

    mount_rotation: NDArray
    mount_translation: NDArray
    point: NDArray
    joint_ids: tuple[int, int, int]
    idx_q: tuple[int, int, int]
    idx_v: tuple[int, int, int]
    urdf_joints: tuple[pin.JointModel, ...]
    unit_axes: NDArray
    axis_norms: NDArray
    ups: NDArray
    bases: tuple[tuple[NDArray, NDArray], ...]
    root_joints: tuple[tuple[int, pin.SE3], ...]
    root_frames: tuple[tuple[int, pin.SE3], ...]
    root_collisions: tuple[tuple[int, pin.SE3], ...]
    root_visuals: tuple[tuple[int, pin.SE3], ...]
    rotule_frame_id: int
    point_frame_id: int


class KinematicsEvaluator:
    """The kinematics of one assembly at any deviations, from one URDF parse and one build.

    Args:
        base: The geometry (its values other than the deviations are the assembly's).
        urdf: Path of the one-leg URDF (default: the packaged one).

    Attributes:
        base: The base geometry.
        urdf_path: The URDF read.
        template: The assembly of ``base`` (read-only: every call copies its model).
    """

    def __init__(self, base: Geometry, urdf: str | Path | None = None) -> None:
        self.base = base
        self._urdf = urdf
        self.urdf_path = path_arg("urdf", urdf) if urdf is not None else resources.leg_urdf_path()
        leg = dressed_leg(base, load_leg(self.urdf_path))  # the one parse; the shapes of base's dimensions
        self.template: Assembly = build_assembly(base, self.urdf_path, leg)
        self._urdf_text = self.template.source[2] if self.template.source else ""
        self.limits = Limits.from_model(self.template, base.rotule_tilt_max)
        self._legs = self._leg_constants(leg)
        self._leg_inertia = leg[0].inertias[0].copy()
        self._leg_inertia_defined = not np.isnan(self._leg_inertia.toDynamicParameters()).any()
        nominal = self.at(np.zeros(3 * PER_LEG)).maps
        #: Axis derivatives for this assembly (from its kinematics with every deviation removed).
        self.nominal_sensitivity = GeometrySensitivity(nominal)
        #: The joint axes in ``B`` (3, 3, 3) of this assembly with every deviation removed.
        self.nominal_axes = np.array(nominal.axes)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle as the base geometry and the URDF path; rebuilt on unpickling."""
        return KinematicsEvaluator, (self.base, self._urdf)

    def __repr__(self) -> str:
        return f"KinematicsEvaluator({self.base.name!r}, urdf={self.urdf_path.name!r})"

    def _leg_constants(self, leg: tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]) -> tuple[_Leg, ...]:
        """Per leg: the constants of :func:`build_assembly`'s placements, and where they go."""
        lm, lc, lv = leg
        ld = lm.createData()
        pin.framesForwardKinematics(lm, ld, pin.neutral(lm))
        rho = ld.oMf[lm.getFrameId(ROTULE_FRAME, pin.BODY)].translation.copy()
        raw = [prismatic_axis(lm.joints[j]) for j in range(1, lm.njoints)]
        norms = np.array([np.linalg.norm(a) for a in raw])
        unit = np.array([a / np.linalg.norm(a) for a in raw])
        ups = np.array([ld.oMi[j].rotation.T @ _Z for j in range(1, lm.njoints)])  # leg z in joint frames
        bases = tuple(tilt_basis(a, u) for a, u in zip(unit, ups))
        g, asm = self.base, self.template
        model, cm, vm = asm.model, asm.collision_model, asm.visual_model
        E0, e = g.home_position, g.rotule_circumradius
        out = []
        for name, phi, r, idx in zip(g.leg_names, g.leg_azimuths, g.radial_units(), asm.legs):
            Rz = rot_z(float(phi))
            pre = f"{name}_"
            urdf_joints = []
            for k, jid in enumerate(idx.joint_ids):
                jm = pin.JointModel(lm.joints[k + 1])
                jm.setIndexes(jid, idx.idx_q[k], idx.idx_v[k])
                urdf_joints.append(jm)
            root_j = tuple((model.getJointId(pre + lm.names[j]), lm.jointPlacements[j].copy())
                           for j in range(1, lm.njoints) if lm.parents[j] == 0)
            root_f = tuple((model.getFrameId(pre + f.name, f.type), f.placement.copy())
                           for f in list(lm.frames)[1:] if f.parentJoint == 0)
            root_c = tuple((cm.getGeometryId(pre + o.name), o.placement.copy())
                           for o in lc.geometryObjects if o.parentJoint == 0)
            root_v = tuple((vm.getGeometryId(pre + o.name), o.placement.copy())
                           for o in lv.geometryObjects if o.parentJoint == 0)
            out.append(_Leg(
                mount_rotation=Rz, mount_translation=E0 + e * r - Rz @ rho, point=e * r,
                joint_ids=idx.joint_ids, idx_q=idx.idx_q, idx_v=idx.idx_v, urdf_joints=tuple(urdf_joints),
                unit_axes=unit, axis_norms=norms, ups=ups, bases=bases, root_joints=root_j,
                root_frames=root_f, root_collisions=root_c, root_visuals=root_v,
                rotule_frame_id=idx.rotule_frame_id, point_frame_id=idx.platform_point_frame_id,
            ))
        return tuple(out)

    # -- evaluation -------------------------------------------------------------------------
    def compatible(self, geometry: Geometry) -> bool:
        """``True`` when ``geometry`` is the base up to its deviations (same legs, same values)."""
        b = self.base
        return geometry.leg_names == b.leg_names and (
            geometry.quantities is b.quantities or geometry.quantities == b.quantities)

    def of(self, geometry: Geometry) -> Kinematics:
        """:meth:`at` the deviations of ``geometry`` (which must be the base up to them).

        Raises:
            CalibrationError: ``geometry`` differs from the base beyond its deviations.
        """
        if not self.compatible(geometry):
            raise CalibrationError(
                f"geometry {geometry.name!r} is not the assembly {self.base.name!r} with other deviations "
                "(its values or legs differ)")
        return self._at(geometry)

    def at(self, theta: ArrayLike) -> Kinematics:
        """The kinematics at the full deviation vector ``theta`` (42,) [m, rad, -] (:mod:`.parameters`)."""
        t = finite_array("theta", theta, (3 * PER_LEG,), f"({3 * PER_LEG},) [m, rad, -]")
        return self._at(with_deviation_vector(self.base, t))

    def _at(self, geometry: Geometry) -> Kinematics:
        """The kinematics of ``geometry`` (the base with other deviations): a model copy, written."""
        asm = self.template
        model = asm.model.copy()
        collision = asm.collision_model.copy()
        visual = asm.visual_model.copy()
        base_inertia = pin.Model().inertias[0]
        for leg, d in zip(self._legs, geometry.deviations):  # the floats build_assembly reads
            mount = pin.SE3(leg.mount_rotation, leg.mount_translation + np.asarray(d.zero_offset))
            for jid, placement in leg.root_joints:
                model.jointPlacements[jid] = mount * placement
            for fid, placement in leg.root_frames:
                f = model.frames[fid]
                f.placement = mount * placement
                model.frames[fid] = f
            for gm, objects in ((collision, leg.root_collisions), (visual, leg.root_visuals)):
                for gid, placement in objects:
                    gm.geometryObjects[gid].placement = mount * placement
            # as pinocchio.appendModel: the base body so far, then this leg's (unless NaN) at its mount
            acc = pin.Model()
            acc.appendBodyToJoint(0, base_inertia, pin.SE3.Identity() * pin.SE3.Identity())
            if self._leg_inertia_defined:
                acc.appendBodyToJoint(0, self._leg_inertia, pin.SE3.Identity() * mount)
            base_inertia = acc.inertias[0]
            if d.is_zero:
                for jid, jm in zip(leg.joint_ids, leg.urdf_joints):
                    model.joints[jid] = jm
            else:
                for k, jid in enumerate(leg.joint_ids):
                    axis = tilted_axis(leg.unit_axes[k], leg.ups[k], np.asarray(d.axis_tilt[k]), leg.bases[k])
                    if k < len(d.scale):
                        axis = axis * (leg.axis_norms[k] * (1.0 + d.scale[k]))
                    jm = pin.JointModelPrismaticUnaligned(axis)
                    jm.setIndexes(jid, leg.idx_q[k], leg.idx_v[k])
                    model.joints[jid] = jm
            f = model.frames[leg.point_frame_id]
            f.placement = pin.SE3(np.eye(3), leg.point + np.asarray(d.platform_point))
            model.frames[leg.point_frame_id] = f
        model.inertias[0] = base_inertia
        constraints = []
        for leg, idx in zip(self._legs, asm.legs):
            anchor = pin.PointAnchorConstraintModel(
                model, leg.joint_ids[2], model.frames[leg.rotule_frame_id].placement, asm.platform_joint_id,
                model.frames[leg.point_frame_id].placement,
            )
            anchor.name = f"closure_{idx.name}"
            constraints.append(pin.ConstraintModel(anchor))
        out = dataclasses.replace(
            asm, model=model, collision_model=collision, visual_model=visual, constraint_models=constraints,
            name=geometry.name, source=(geometry, str(self.urdf_path), self._urdf_text),
        )
        return Kinematics(geometry, out, LegAffineMaps.from_assembly(out), self.limits)
