"""The SmarPod: a closed-chain Pinocchio model and its geometric models.

:class:`SmarPod` is the entry point. It owns the Pinocchio model (legs + platform),
its geometry models and the loop-closure constraint models, all exposed for direct
use with Pinocchio, and answers the kinematic questions on them.

Joint values ``q`` are arrays (3, 3) [m]: rows legs A, B, C; columns radial,
tangential, passive; each a displacement from home along ``r``, ``t``, ``u``
(``../shared/conventions.md``). The six actuated values are ``q[:, :2]``.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import accuracy as _accuracy
from . import dgm as _dgm_module
from . import resources, singularity, velocity
from ._validate import finite_array
from .assembly import JOINTS, Assembly, build_assembly
from .closure import ClosureEquations
from .exceptions import InvalidInputError
from .geometry import Geometry
from .igm import LegAffineMaps, ProjectionResult, ProjectionSolver
from .limits import Limits
from .pose import Pose, rigid_motions

if TYPE_CHECKING:
    from .dgm import DGMBatchResult, DGMResult, DGMSolver, PoseOptions  # issue 3
    from .dgm_casadi import CasadiDGM
    from .dgm_projection import DGMProjection
    from .preview import Preview
    from .workspace import (  # issue 5
        BatchReachability,
        CollisionChecker,
        ConstantOrientationWorkspace,
        IntegratedVolume,
        PoseEvaluator,
        Reachability,
        SingleAxisRanges,
        WorkspaceSample,
    )


class SmarPod:
    """A SmarPod built from a geometry file and the one-leg URDF.

    Args:
        geometry: The assembly geometry.
        urdf: Path of the one-leg URDF (default: the packaged one).

    Attributes:
        geometry: The :class:`~smarpod_pin.geometry.Geometry` it was built from.
        urdf_path: The URDF used.
        assembly: The Pinocchio side (:class:`~smarpod_pin.assembly.Assembly`).
    """

    def __init__(self, geometry: Geometry, urdf: str | Path | None = None) -> None:
        self.geometry = geometry
        self.urdf_path = Path(urdf) if urdf is not None else resources.leg_urdf_path()
        self.assembly: Assembly = build_assembly(geometry, self.urdf_path)
        self.data: pin.Data = self.model.createData()
        self.maps = LegAffineMaps.from_assembly(self.assembly)
        self._E0 = self.assembly.home_placement.translation.copy()

    # -- construction ------------------------------------------------------------------
    @classmethod
    def nominal(cls) -> SmarPod:
        """The SmarPod 115.25 with its packaged nominal geometry."""
        return cls(Geometry.nominal())

    @classmethod
    def from_files(cls, geometry_toml: str | Path, urdf: str | Path | None = None) -> SmarPod:
        """Build from a geometry TOML file and optionally another one-leg URDF."""
        return cls(Geometry.from_file(geometry_toml), urdf)

    def __repr__(self) -> str:
        return f"SmarPod({self.geometry.name!r}, urdf={str(self.urdf_path)!r})"

    # -- Pinocchio objects -------------------------------------------------------------
    @property
    def model(self) -> pin.Model:
        """Pinocchio model of the open tree (legs and free-flyer platform)."""
        return self.assembly.model

    @property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry model (coal shapes)."""
        return self.assembly.collision_model

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry model."""
        return self.assembly.visual_model

    @property
    def constraint_models(self) -> list[pin.ConstraintModel]:
        """The three loop closures (``pin.ConstraintModel``), rows A, B, C."""
        return self.assembly.constraint_models

    @property
    def leg_names(self) -> tuple[str, ...]:
        """Leg names, rows of ``q``."""
        return self.geometry.leg_names

    @property
    def home_position(self) -> NDArray:
        """Platform centre ``E`` at home in ``B`` [m]."""
        return self._E0.copy()

    @property
    def home_placement(self) -> pin.SE3:
        """SE3 of the platform frame ``P`` in ``B`` at home."""
        return self.assembly.home_placement.copy()

    @cached_property
    def limits(self) -> Limits:
        """Joint travels (from the model) and the rotule tilt limit (from the geometry file)."""
        lo = self.model.lowerPositionLimit
        hi = self.model.upperPositionLimit
        lower = np.array([[lo[i] for i in leg.idx_q] for leg in self.assembly.legs])
        upper = np.array([[hi[i] for i in leg.idx_q] for leg in self.assembly.legs])
        return Limits(lower, upper, self.geometry.rotule_tilt_max, self.leg_names, JOINTS)

    @cached_property
    def slide_inclination(self) -> NDArray:
        """Inclination ``alpha`` of each passive slide from the horizontal (3,) [rad], read from the model."""
        a = self.maps.axes[:, :, 2]
        return np.arcsin(a[:, 2] / np.linalg.norm(a, axis=1))

    # -- poses -------------------------------------------------------------------------
    def pose_to_se3(self, pose: Pose) -> pin.SE3:
        """SE3 of ``P`` in ``B`` for ``pose`` on this robot."""
        return pose.to_se3(self._E0)

    def pose_from_se3(self, placement: pin.SE3, **kwargs: object) -> Pose:
        """Pose of this robot whose platform frame is at ``placement`` (kwargs as :meth:`Pose.from_se3`)."""
        return Pose.from_se3(placement, self._E0, **kwargs)  # type: ignore[arg-type]

    def rotule_points(self, pose: Pose) -> NDArray:
        """Rotule centres (3, 3) [m] in ``B`` at ``pose``, rows legs."""
        R, p = pose.rigid_motion(self._E0)
        return self.maps.v @ R.T + p

    # -- inverse geometric model -------------------------------------------------------
    def igm(self, pose: Pose, strict: bool = False) -> NDArray:
        """Exact closed-form IGM: joint values (3, 3) [m] that place the platform at ``pose``.

        Args:
            pose: Platform pose.
            strict: Raise :class:`~smarpod_pin.exceptions.LimitError` naming every
                violated limit (travel, rotule tilt) instead of returning.
        """
        if not isinstance(pose, Pose):
            raise InvalidInputError(f"pose must be a smarpod_pin.Pose, got {type(pose).__name__}")
        R, p = pose._motion(self._E0)
        q = self.maps.joints(R, p)
        if strict:
            self.limits.check(q, R, strict=True, context=f"IGM of {pose}")
        return q

    def igm_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> NDArray:
        """Vectorised closed-form IGM over ``poses`` (N, 6) [m, rad]; returns (N, 3, 3) [m].

        ``convention``, ``pivot``, ``pivot_mode`` apply to every pose (see :class:`Pose`).
        """
        R, p = rigid_motions(poses, self._E0, convention, pivot, pivot_mode)
        return self.maps.joints_batch(R, p)

    @cached_property
    def _closure(self) -> ClosureEquations:
        return ClosureEquations(self.assembly)

    @cached_property
    def _projection(self) -> ProjectionSolver:
        return ProjectionSolver(self.assembly)

    def igm_projection(self, pose: Pose, q0: ArrayLike | None = None, tol: float = 1e-14) -> ProjectionResult:
        """IGM by projection on the Pinocchio model (the general path that checks :meth:`igm`).

        Gauss-Newton on the closures plus a platform-pose constraint from ``q0``
        (a full configuration, default home) until the residual max-norm is at most
        ``tol`` [m, rad].
        """
        q_init = None if q0 is None else finite_array("q0", q0, (self.model.nq,), f"({self.model.nq},)")
        return self._projection.solve(self.pose_to_se3(pose), q_init, tol=tol)

    def configuration(self, pose: Pose) -> NDArray:
        """Full Pinocchio configuration (nq,) at ``pose``: legs from the IGM, platform free-flyer."""
        return self.configuration_from(self.igm(pose), self.pose_to_se3(pose))

    def configuration_from(self, q: ArrayLike, placement: pin.SE3) -> NDArray:
        """Full configuration from joint values ``q`` (3, 3) [m] and the platform ``placement`` in ``B``."""
        qj = finite_array("q", q, (3, 3), "(3, 3) [m]")
        q_pin = np.zeros(self.model.nq)
        for i, leg in enumerate(self.assembly.legs):
            q_pin[list(leg.idx_q)] = qj[i]
        k = self.assembly.platform_idx_q
        q_pin[k : k + 7] = pin.SE3ToXYZQUAT(self.assembly.home_placement.actInv(placement))
        return q_pin

    def joints_of(self, q_pin: ArrayLike) -> NDArray:
        """Joint values (3, 3) [m] of a full configuration."""
        qp = finite_array("q_pin", q_pin, (self.model.nq,), f"({self.model.nq},)")
        return np.array([qp[list(leg.idx_q)] for leg in self.assembly.legs])

    def platform_placement(self, q_pin: ArrayLike) -> pin.SE3:
        """SE3 of ``P`` in ``B`` in a full configuration."""
        qp = finite_array("q_pin", q_pin, (self.model.nq,), f"({self.model.nq},)")
        k = self.assembly.platform_idx_q
        return self.assembly.home_placement * pin.XYZQUATToSE3(qp[k : k + 7])

    def closure_residual(self, q_pin: ArrayLike) -> NDArray:
        """Loop-closure residuals (3, 3) [m] of a full configuration, rows legs."""
        qp = finite_array("q_pin", q_pin, (self.model.nq,), f"({self.model.nq},)")
        return self._closure.residual(qp).reshape(3, 3)

    def check_limits(self, q: ArrayLike, pose: Pose | None = None, strict: bool = False) -> list:
        """Every violated limit of joint values ``q`` (3, 3) [m] (and the rotule tilt at ``pose``).

        Returns a list of :class:`~smarpod_pin.exceptions.LimitViolation` (leg, joint,
        value, limit, side, unit); with ``strict`` raises
        :class:`~smarpod_pin.exceptions.LimitError` instead when it is not empty.
        """
        qj = finite_array("q", q, (3, 3), "(3, 3) [m]")
        R = None if pose is None else pose.rotation
        return self.limits.check(qj, R, strict=strict)

    # -- direct geometric model (issue 3: smarpod_pin/dgm*.py) ------------------------
    @cached_property
    def _dgm(self) -> DGMSolver:
        from .dgm import DGMSolver

        return DGMSolver(self)

    @cached_property
    def _dgm_projection(self) -> DGMProjection:
        from .dgm_projection import DGMProjection

        return DGMProjection(self)

    @staticmethod
    def _dgm_options(convention: str, pivot: ArrayLike | None, pivot_mode: str) -> PoseOptions:
        if convention == "thesis" and pivot is None and pivot_mode == "relative":
            return _dgm_module.DEFAULT_POSE_OPTIONS
        return _dgm_module.PoseOptions.make(convention, pivot, pivot_mode)

    def dgm(
        self,
        q_active: ArrayLike,
        guess: object = None,
        *,
        select: str | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        tol: float = 1e-15,
        check_travel: bool = True,
    ) -> DGMResult:
        """Direct geometric model: platform pose from the six actuator values (:mod:`smarpod_pin.dgm`).

        Args:
            q_active: Actuator values (3, 2) [m] (rows A, B, C; radial, tangential) or (6,).
            guess: A previous :class:`~smarpod_pin.dgm.DGMResult` or :class:`Pose`, or joint
                values (3, 3) / passive values (3,) [m].
            select: ``"track"`` (Newton from the guess; default with a guess),
                ``"feasible"`` (the mode inside the limits nearest the guess or home;
                default without), ``"nearest"`` (the mode nearest the guess).
            convention, pivot, pivot_mode: How the result's pose is expressed.
            tol: Newton stopping tolerance on the distance errors [m].
            check_travel: Raise for actuator values out of travel.

        Returns:
            :class:`~smarpod_pin.dgm.DGMResult` (pose, q, residual, iterations, feasible, mode).
        """
        options = self._dgm_options(convention, pivot, pivot_mode)
        return _dgm_module.solve(self._dgm, q_active, guess, select, options, tol, check_travel)

    def dgm_projection(
        self,
        q_active: ArrayLike,
        guess: object = None,
        *,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        tol: float = 1e-15,
        max_iter: int = 50,
        check_travel: bool = True,
    ) -> DGMResult:
        """DGM by Newton on the Pinocchio closure Jacobians (:mod:`smarpod_pin.dgm_projection`).

        Starts from ``guess`` (a :class:`Pose`, a DGM result, a full configuration, or home)
        and converges to the assembly mode of that start.
        """
        return self._dgm_projection.solve(
            q_active, guess, tol, max_iter, self._dgm_options(convention, pivot, pivot_mode), check_travel
        )

    def dgm_all(
        self,
        q_active: ArrayLike,
        *,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        tol: float = 1e-15,
        check_travel: bool = True,
    ) -> list[DGMResult]:
        """Every real assembly mode (:mod:`smarpod_pin.dgm_modes`), feasible first, then by |s|."""
        options = self._dgm_options(convention, pivot, pivot_mode)
        return self._dgm.modes.solve(q_active, options, tol, check_travel)

    def dgm_batch(
        self,
        Q: ArrayLike,
        guess: object = None,
        *,
        warm_start: bool = False,
        select: str | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        tol: float = 1e-15,
        check_travel: bool = True,
    ) -> DGMBatchResult:
        """Vectorised DGM over ``Q`` (N, 3, 2) or (N, 6) [m] (:func:`smarpod_pin.dgm.solve_batch`).

        ``warm_start=True`` follows a trajectory: each sample takes the mode nearest its
        predecessor's. Returns a :class:`~smarpod_pin.dgm.DGMBatchResult`.
        """
        return _dgm_module.solve_batch(
            self._dgm, Q, guess, warm_start, select, self._dgm_options(convention, pivot, pivot_mode), tol,
            check_travel,
        )

    def dgm_casadi(self) -> CasadiDGM:
        """The CasADi closure equations and solvers (:class:`smarpod_pin.dgm_casadi.CasadiDGM`), cached."""
        if "_dgm_casadi" not in self.__dict__:
            from .dgm_casadi import CasadiDGM

            self.__dict__["_dgm_casadi"] = CasadiDGM(self)
        return self.__dict__["_dgm_casadi"]

    # -- velocity kinematics, singularities, accuracy (issue 4) -----------------------
    @staticmethod
    def _pose_arg(pose: Pose) -> Pose:
        if not isinstance(pose, Pose):
            raise InvalidInputError(f"pose must be a smarpod_pin.Pose, got {type(pose).__name__}")
        return pose

    @property
    def characteristic_length(self) -> float:
        """Characteristic length ``L`` [m] of the scale-consistent measures: the rotule circumradius ``e``."""
        return self.geometry.rotule_circumradius

    @cached_property
    def _closure_velocity(self) -> velocity.ClosureVelocity:
        return velocity.ClosureVelocity(self.assembly, self.characteristic_length)

    def twist_reference_point(self, pose: Pose) -> NDArray:
        """Reference point ``c`` (3,) [m] in ``B`` of the twist at ``pose``: the pivot where it is now.

        Relative pivot ``c0`` (default ``E``): ``c = c0 + (x, y, z)``; fixed pivot: ``c = c0``.
        """
        return velocity.reference_point(self._pose_arg(pose), self._E0)

    def velocity_kinematics(self, pose: Pose) -> velocity.VelocityKinematics:
        """Closed-form inverse, direct and passive Jacobians at ``pose`` (see :meth:`jacobian`).

        Raises:
            SingularPoseError: ``pose`` is a type II singularity (no direct Jacobian).
        """
        J, Jp = velocity.closed_form(self.maps, self._pose_arg(pose), self._E0)
        direct = velocity.invert(J[None], self.characteristic_length)[0]
        return velocity.VelocityKinematics(J, direct, Jp, self.twist_reference_point(pose))

    def velocity_kinematics_pinocchio(self, pose: Pose) -> velocity.VelocityKinematics:
        """The same maps by the general path: Pinocchio closure Jacobians on the closed chain.

        Raises:
            SingularPoseError: a type I or type II singularity.
        """
        pose = self._pose_arg(pose)
        return self._closure_velocity.solve(self.configuration(pose), self.twist_reference_point(pose))

    def jacobian(self, pose: Pose) -> NDArray:
        r"""Inverse kinematic Jacobian (6, 6) at ``pose``: :math:`\dot q_a = J \nu`.

        Rows: actuator rates [m/s] A radial, A tangential, B radial, B tangential, C radial,
        C tangential. Columns: the platform twist :math:`\nu = (v_c, \omega)`, the linear
        velocity [m/s] of the platform point at the reference point ``c`` (the pose's pivot
        where it is now, :meth:`twist_reference_point`; default the platform centre ``E``),
        then the angular velocity [rad/s], both in the base frame ``B``.
        """
        return velocity.closed_form(self.maps, self._pose_arg(pose), self._E0)[0]

    def jacobian_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> NDArray:
        """Vectorised :meth:`jacobian` over ``poses`` (N, 6) [m, rad]; returns (N, 6, 6)."""
        return velocity.closed_form_batch(self.maps, poses, self._E0, convention, pivot, pivot_mode)[0]

    def direct_jacobian(self, pose: Pose) -> NDArray:
        r"""Direct kinematic Jacobian (6, 6): :math:`\nu = J^{-1} \dot q_a` (twist as :meth:`jacobian`).

        Raises:
            SingularPoseError: ``pose`` is a type II singularity.
        """
        return velocity.invert(self.jacobian(pose)[None], self.characteristic_length)[0]

    def direct_jacobian_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> NDArray:
        """Vectorised :meth:`direct_jacobian` over ``poses`` (N, 6) [m, rad]; returns (N, 6, 6)."""
        J = self.jacobian_batch(poses, convention, pivot, pivot_mode)
        return velocity.invert(J, self.characteristic_length)

    def passive_jacobian(self, pose: Pose) -> NDArray:
        """Passive-slide rates per twist component (3, 6) [m/s], rows legs A, B, C."""
        return velocity.closed_form(self.maps, self._pose_arg(pose), self._E0)[1]

    def singularity_measures(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        length: float | None = None,
    ) -> singularity.SingularityMeasure:
        """Scale-consistent type I / type II measures over ``poses`` (N, 6) [m, rad], vectorised.

        ``length``: characteristic length [m], default :attr:`characteristic_length`.
        """
        L = self.characteristic_length if length is None else length
        return singularity.measures_batch(self.maps, poses, self._E0, L, convention, pivot, pivot_mode)

    def classify_singularity(
        self, pose: Pose, tol: float = 1e-9, length: float | None = None
    ) -> singularity.SingularityClass:
        """Type I / type II classification of ``pose`` (measures at most ``tol`` [-] are singular)."""
        pose = self._pose_arg(pose)
        m = self.singularity_measures(
            pose.as_array()[None], pose.convention, pose.pivot, pose.pivot_mode, length
        )
        return singularity.classify(m, 0, tol)

    @property
    def datasheet_half_ranges(self) -> NDArray:
        """Half the datasheet full travels (6,) [m, m, m, rad, rad, rad]: the datasheet box about home."""
        g = self.geometry
        return singularity.datasheet_half_ranges(
            g.value("datasheet.full_travel_translation"), g.value("datasheet.full_travel_rotation")
        )

    def find_singularities(self, convention: str = "thesis", **kwargs: Any) -> singularity.SingularitySearch:
        """Search type II singular poses and their distance from the datasheet box.

        Keyword arguments as :func:`smarpod_pin.singularity.search` (``n_rays``, ``s_max``,
        ``n_steps``, ``xtol``, ``refine_rounds``, ``seed``, ``check_travel``, ``progress``,
        ``length``).
        """
        kwargs.setdefault("length", self.characteristic_length)
        return singularity.search(
            self.maps, self._E0, self.datasheet_half_ranges, limits=self.limits, convention=convention,
            **kwargs,
        )

    def error_sources(
        self, encoder_accuracy: float = _accuracy.ENCODER_ACCURACY
    ) -> tuple[_accuracy.ErrorSource, ...]:
        """Default actuator error sources (sensor resolution, step width, encoder accuracy [m])."""
        return _accuracy.default_sources(self.geometry, encoder_accuracy)

    def accuracy(
        self,
        pose: Pose,
        encoder_accuracy: float = _accuracy.ENCODER_ACCURACY,
        sources: tuple[_accuracy.ErrorSource, ...] | None = None,
    ) -> _accuracy.AccuracyReport:
        """Platform pose error at ``pose`` from actuator errors: worst case and covariance.

        The error is a small twist about the reference point (:meth:`jacobian`): [m] then [rad].
        ``sources`` default to :meth:`error_sources` with ``encoder_accuracy`` [m].
        """
        src = self.error_sources(encoder_accuracy) if sources is None else tuple(sources)
        return _accuracy.accuracy(self.direct_jacobian(pose), src)

    def accuracy_map(
        self,
        poses: ArrayLike,
        encoder_accuracy: float = _accuracy.ENCODER_ACCURACY,
        sources: tuple[_accuracy.ErrorSource, ...] | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> _accuracy.AccuracyReport:
        """Vectorised :meth:`accuracy` over ``poses`` (N, 6) [m, rad]: arrays with a leading axis N."""
        src = self.error_sources(encoder_accuracy) if sources is None else tuple(sources)
        return _accuracy.accuracy(self.direct_jacobian_batch(poses, convention, pivot, pivot_mode), src)

    def compare_with_datasheet(
        self, report: _accuracy.AccuracyReport
    ) -> tuple[_accuracy.DatasheetComparison, ...]:
        """Datasheet resolution and repeatability beside the worst case of ``report``."""
        return _accuracy.compare_with_datasheet(report, self.geometry)

    @property
    def actuator_max_speed(self) -> float:
        """Actuator speed limit [m/s] (``datasheet.actuator_max_speed``)."""
        return float(self.geometry.value("datasheet.actuator_max_speed"))

    def velocity_limits(self, pose: Pose, vmax: float | None = None) -> _accuracy.VelocityLimits:
        """Platform speeds reachable with every actuator within ``vmax`` [m/s] (default datasheet)."""
        v = self.actuator_max_speed if vmax is None else vmax
        return _accuracy.velocity_limits(self.jacobian(pose), v)

    def velocity_limits_batch(
        self,
        poses: ArrayLike,
        vmax: float | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> _accuracy.VelocityLimits:
        """Vectorised :meth:`velocity_limits` over ``poses`` (N, 6) [m, rad]."""
        v = self.actuator_max_speed if vmax is None else vmax
        return _accuracy.velocity_limits(self.jacobian_batch(poses, convention, pivot, pivot_mode), v)

    def max_speeds(self, pose: Pose, directions: ArrayLike, vmax: float | None = None) -> NDArray:
        """Largest ``s`` per twist direction (M, 6) with every actuator rate within ``vmax`` [m/s]."""
        v = self.actuator_max_speed if vmax is None else vmax
        return _accuracy.max_speeds(self.jacobian(pose), directions, v)

    # -- workspace, collisions, reachability (issue 5) --------------------------------
    @cached_property
    def collision_checker(self) -> CollisionChecker:
        """Collision checks of the bodies with coal (:mod:`smarpod_pin.workspace.collisions`).

        Its ``pairs`` are checked, its ``excluded`` pairs (touching by construction) are listed
        with the reason; it owns its Pinocchio datas (one per thread).
        """
        from .workspace.collisions import CollisionChecker

        return CollisionChecker(self.assembly)

    @cached_property
    def pose_evaluator(self) -> PoseEvaluator:
        """Judge of poses (limits, tilt, collisions) that pickles, for sweeps and Dask workers."""
        from .workspace.reachability import PoseEvaluator

        return PoseEvaluator.from_robot(self)

    def constant_orientation_workspace(
        self,
        rx: float,
        ry: float,
        rz: float,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        box: ArrayLike | None = None,
    ) -> ConstantOrientationWorkspace:
        """Exact travel-limit polytope of pose translations [m] at orientation ``(rx, ry, rz)`` [rad].

        Half-spaces, vertices, ``.volume`` [m^3], ``.contains(points)``, extents; the rotule
        tilt (``.tilt_ok``) and collisions (``.check(points)``) on top. ``box`` (3, 2) [m]
        clips it. See :mod:`smarpod_pin.workspace.polytope`.
        """
        from .workspace.polytope import constant_orientation_workspace

        return constant_orientation_workspace(self, rx, ry, rz, convention, pivot, pivot_mode, box)

    def reachable(self, pose: Pose, collisions: str = "all") -> Reachability:
        """Whether ``pose`` is reachable (the vendor's ``IsPoseReachable``), with every reason.

        ``.ok`` is ``True`` when every joint travel and the rotule tilt hold and no checked
        pair collides (``collisions="none"``: limits only); ``.reasons`` lists each violated
        limit and colliding pair with values and units.
        """
        if not isinstance(pose, Pose):
            raise InvalidInputError(f"pose must be a smarpod_pin.Pose, got {type(pose).__name__}")
        R, p = pose.rigid_motion(self._E0)
        return self.pose_evaluator.evaluate_one(R, p, collisions)

    def reachable_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        collisions: str = "all",
    ) -> BatchReachability:
        """Vectorised :meth:`reachable` over ``poses`` (N, 6) [m, rad]: ``.ok`` (N,), reasons per pose.

        ``collisions``: ``"all"``, ``"feasible"`` (only poses within every limit) or ``"none"``.
        """
        return self.pose_evaluator.evaluate(poses, convention, pivot, pivot_mode, collisions)

    def orientation_workspace(self, position: ArrayLike = (0.0, 0.0, 0.0), **kwargs: Any) -> WorkspaceSample:
        """Sampled orientation workspace at pose translation ``position`` (3,) [m], volume [rad^3].

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.orientation_workspace`
        (``angle_box``, ``n``, ``method``, ``collisions``, ``client``...).
        """
        from .workspace.sampling import orientation_workspace

        return orientation_workspace(self.pose_evaluator, position, **kwargs)

    def workspace_6d(self, box: ArrayLike | None = None, **kwargs: Any) -> WorkspaceSample:
        """Sampled 6-D workspace in ``box`` (6, 2) [m, rad], volume [m^3 rad^3].

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.workspace_6d`.
        """
        from .workspace.sampling import workspace_6d

        return workspace_6d(self.pose_evaluator, box, **kwargs)

    def integrated_workspace_volume(
        self, angle_box: ArrayLike | None = None, **kwargs: Any
    ) -> IntegratedVolume:
        """6-D volume [m^3 rad^3] from exact position volumes integrated over orientation samples.

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.integrated_volume`.
        """
        from .workspace.sampling import integrated_volume

        return integrated_volume(self.pose_evaluator, angle_box, **kwargs)

    def single_axis_ranges(self, **kwargs: Any) -> SingleAxisRanges:
        """The model's maximal single-axis ranges beside the datasheet's full travels (+- half).

        Keyword arguments as :func:`smarpod_pin.workspace.ranges.single_axis_ranges`.
        """
        from .workspace.ranges import single_axis_ranges

        full = np.concatenate([
            np.asarray(self.geometry.value("datasheet.full_travel_translation"), dtype=float),
            np.asarray(self.geometry.value("datasheet.full_travel_rotation"), dtype=float),
        ])
        return single_axis_ranges(self.pose_evaluator, full, **kwargs)


    # -- previews (issue 6) ------------------------------------------------------------
    def preview(
        self, target: Any = None, *, opacity: float = 1.0, collisions: bool = False, tol: float = 1e-6
    ) -> Preview:
        """A meshcat preview of the robot at ``target`` (see :mod:`smarpod_pin.preview`).

        Args:
            target: ``None`` (home), a :class:`Pose`, joint values (3, 3) [m], actuator
                values (3, 2) [m] (through :meth:`dgm`), or a full configuration (nq,).
            opacity: Opacity of the robot's bodies in [0, 1] (lower it to see overlays inside).
            collisions: Show the collision model instead of the visual model.
            tol: Largest rotule residual [m] accepted for joint values (3, 3).

        Returns:
            A :class:`~smarpod_pin.preview.Preview`: add overlays, then ``.save_html(path)``.
        """
        from .preview import Preview, configuration_of

        q_pin = configuration_of(self, target, tol)
        return Preview(self, q_pin[None], collisions=collisions, opacity=opacity)

    def preview_trajectory(
        self,
        trajectory: Any,
        fps: float = 30.0,
        *,
        loop: bool = True,
        trace: bool = True,
        opacity: float = 1.0,
        collisions: bool = False,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        tol: float = 1e-6,
    ) -> Preview:
        """An animated meshcat preview along ``trajectory``, ``fps`` frames per second.

        Args:
            trajectory: Poses (F, 6) [m, rad] or a sequence of :class:`Pose`, joint values
                (F, 3, 3) [m], actuator values (F, 3, 2) [m], or configurations (F, nq).
            fps: Frames per second [1/s].
            loop: Repeat forever (else play once).
            trace: Draw the path of the centre of the platform's top face (overlay
                ``"platform_path"``).
            opacity: Opacity of the robot's bodies in [0, 1].
            collisions: Show the collision model instead of the visual model.
            convention, pivot, pivot_mode: How to read (F, 6) poses (as :class:`Pose`).
            tol: Largest rotule residual [m] accepted for joint values.
        """
        from .preview import Preview, trajectory_configurations

        Q = trajectory_configurations(self, trajectory, tol, convention, pivot, pivot_mode)
        p = Preview(self, Q, fps=fps, loop=loop, collisions=collisions, opacity=opacity)
        if trace and len(Q) > 1:
            # 0.1 mm above the centre of the platform's top face, in P [m]: on it, not in it.
            top = np.array([0.0, 0.0, float(self.geometry.value("body.platform_clearance"))
                            + float(self.geometry.value("body.platform_thickness")) + 1e-4])
            p.add_path([self.platform_placement(q).act(top) for q in Q], name="platform_path")
        return p
