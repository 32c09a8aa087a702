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

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import resources
from ._validate import finite_array
from .assembly import JOINTS, Assembly, build_assembly
from .exceptions import InvalidInputError
from .geometry import Geometry
from .igm import LegAffineMaps, ProjectionResult, ProjectionSolver
from .limits import Limits
from .pose import Pose, rigid_motions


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
        return self._projection.residual(qp)[:9].reshape(3, 3)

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

    # -- velocity kinematics, singularities, accuracy (issue 4) -----------------------

    # -- workspace, collisions, reachability (issue 5) --------------------------------

    # -- previews (issue 6) ------------------------------------------------------------
