"""The SmarPod: a closed-chain Pinocchio model and its geometric models.

:class:`SmarPod` is the entry point, a facade: it builds the robot's parts once (the
Pinocchio :class:`~smarpod_pin.assembly.Assembly`, the legs' affine maps, the limits, the
home placement) and the solvers made from them, owns them, and delegates every question
to them. No module below this one takes a :class:`SmarPod`; each takes the parts it needs.

Joint values ``q`` are arrays (3, 3) [m]: rows legs A, B, C; columns radial, tangential,
passive; each a displacement from home along ``r``, ``t``, ``u`` (see the conventions in
the documentation). The six actuated values are ``q[:, :2]``.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from . import resources
from ._lazy import lazy_module
from ._validate import flag, integer, length_array, path_arg, positive, real
from ._validate import length as length_arg
from .assembly import PLATFORM_DISC, Assembly, build_assembly
from .closure import ClosureEquations
from .exceptions import ArgumentTypeError, InvalidInputError
from .geometry import Geometry
from .igm import ProjectionResult, ProjectionSolver, closed_form, closed_form_batch, closed_form_joints
from .leg_maps import LegAffineMaps
from .limits import Limits
from .pose import Pose, PoseOptions, poses_in_range, rigid_motions
from .sensors import SensorModel, joints_from_readings, readings_from_joints, true_joints_of
from .workers import check_workers

if TYPE_CHECKING:
    from . import accuracy as _accuracy
    from . import singularity, velocity
    from .dgm import selection as _selection
    from .dgm.casadi_model import CasadiDGM
    from .dgm.modes import ModeSolver
    from .dgm.projection import DGMProjection
    from .dgm.result import DGMBatchResult, DGMResult
    from .dgm.solver import DGMSolver
    from .preview.scene import Preview
    from .scene import Scene
    from .workspace import reachability as _reach
    from .workspace.collisions import Clearance, CollisionChecker
    from .workspace.paths import MoveChecks, PathCheck, PathChecker
    from .workspace.polytope import ConstantOrientationWorkspace
    from .workspace.ranges import SingleAxisRanges
    from .workspace.reachability import BatchReachability, PoseEvaluator, Reachability
    from .workspace.sampling import IntegratedVolume, WorkspaceSample
    from .workspace.tilt import TiltMap, TiltRange
else:  # start-up: loaded on first attribute access (the IGM needs none of them)
    _accuracy = lazy_module("smarpod_pin.accuracy")
    _selection = lazy_module("smarpod_pin.dgm.selection")
    _reach = lazy_module("smarpod_pin.workspace.reachability")
    singularity = lazy_module("smarpod_pin.singularity")
    velocity = lazy_module("smarpod_pin.velocity")

# Start-up: the DGM, the workspace and collision modules, CasADi (``dgm_casadi``), meshcat and
# trimesh (previews) and scipy.stats (sampled workspaces) are imported by the methods that
# need them, on first use, not with the package: ``smarpod-pin igm`` loads the IGM's modules only.


def _scene_arg(scene: Any) -> Scene | None:
    """``scene`` checked; ``None`` for none (start-up: the scene module loads with a scene)."""
    if scene is None:
        return None
    from .scene import Scene

    if not isinstance(scene, Scene):
        raise ArgumentTypeError("scene", scene, "a smarpod_pin.Scene (Scene.from_file reads one)")
    return scene


def _margin(min_clearance: Any) -> float:
    if type(min_clearance) is float and 0.0 <= min_clearance <= 1.0:  # the common case, checked in full
        return min_clearance
    return real("min_clearance", min_clearance, "m", lo=0.0, hi=1.0)


def _pose_arg(pose: Pose, name: str = "pose") -> Pose:
    """``pose`` if it is a :class:`Pose`; anything else (a tuple, an array) is refused."""
    if not isinstance(pose, Pose):
        raise ArgumentTypeError(name, pose, "a smarpod_pin.Pose (Pose.from_array(values) builds one)")
    return pose


#: Largest stopping tolerance [m] the solvers accept: above it a "converged" answer means nothing.
TOL_MAX: float = 1e-6
#: The defaults of :meth:`SmarPod.dgm` (its warm fast path compares its arguments with these objects).
_THESIS, _RELATIVE, _DGM_TOL = "thesis", "relative", 1e-15


def _tol(value: Any, name: str = "tol") -> float:
    return positive(name, value, "m", hi=TOL_MAX)


def _options_from(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with ``convention``, ``pivot``, ``pivot_mode`` replaced by ``options`` (PoseOptions)."""
    conv = kwargs.pop("convention", "thesis")
    pivot = kwargs.pop("pivot", None)
    mode = kwargs.pop("pivot_mode", "relative")
    kwargs["options"] = PoseOptions.make(conv, pivot, mode)
    return kwargs


def _rebuild(geometry: Geometry, assembly: Assembly, urdf_given: bool, scene: Scene | None = None) -> SmarPod:
    """Unpickle a :class:`SmarPod` around its rebuilt assembly (see :class:`Assembly`)."""
    robot = SmarPod.__new__(SmarPod)
    path = Path(assembly.source[1]) if assembly.source else None
    robot._setup(geometry, path, urdf_given, assembly, scene)
    return robot


class SmarPod:
    """A SmarPod built from a geometry file and the one-leg URDF.

    Args:
        geometry: The assembly geometry.
        urdf: Path of the one-leg URDF (default: the packaged one).
        scene: Samples on the platform and obstacles in the chamber
            (:class:`~smarpod_pin.scene.Scene`, default none): every collision check
            (:meth:`reachable`, :meth:`reachable_batch`, workspace sampling, previews)
            includes them; :meth:`with_scene` gives the same robot with another scene.

    Attributes:
        geometry: The :class:`~smarpod_pin.geometry.Geometry` it was built from.
        urdf_path: The URDF used.
        assembly: The Pinocchio side (:class:`~smarpod_pin.assembly.Assembly`).
        maps: The legs' affine maps (:class:`~smarpod_pin.leg_maps.LegAffineMaps`).

    Threads and processes:
        Every method (and every object a method returns: results, workspaces,
        previews) may be called from any number of threads at once on one shared robot,
        and gives bit-identical results to serial calls. The solvers hold no mutable
        scratch: Pinocchio ``Data`` and constraint datas are per thread
        (:class:`~smarpod_pin.closure.ClosureEquations`, the collision checker), work
        arrays are per call, and the CasADi solvers (which keep their last call's
        statistics) are per thread. Not shared-safe: :attr:`data`, the one Pinocchio
        ``Data`` handed to users for their own calls, and the Pinocchio models
        (:attr:`model`, :attr:`collision_model`, :attr:`visual_model`,
        :attr:`constraint_models`) if a user modifies them. A robot pickles and
        deep-copies: it is rebuilt from its geometry and URDF (the file, or its text when
        the file is not there), so a calibrated robot stays calibrated in a
        ``ProcessPoolExecutor``, Dask or joblib worker.
    """

    def __init__(
        self, geometry: Geometry, urdf: str | Path | None = None, scene: Scene | None = None
    ) -> None:
        if not isinstance(geometry, Geometry):
            raise ArgumentTypeError("geometry", geometry, "a smarpod_pin.Geometry (from Geometry.from_file)")
        scene = _scene_arg(scene)
        path = path_arg("urdf", urdf) if urdf is not None else resources.leg_urdf_path()
        self._setup(geometry, path, urdf is not None, build_assembly(geometry, path), scene)

    def _setup(
        self,
        geometry: Geometry,
        urdf_path: Path | None,
        urdf_given: bool,
        assembly: Assembly,
        scene: Scene | None,
    ) -> None:
        self.geometry = geometry
        self._scene = scene
        self._urdf_given = urdf_given
        self.urdf_path = urdf_path if urdf_path is not None else resources.leg_urdf_path()
        self.assembly: Assembly = assembly
        self.data: pin.Data = self.model.createData()
        self.maps = LegAffineMaps.from_assembly(self.assembly)
        self._E0 = np.array(self.assembly.home_placement.translation)
        self._E0.flags.writeable = False
        # Decided once (the geometry is immutable): ideal sensors make the readings the joints,
        # so the hot single calls skip the sensor maps (which would return their input).
        self._ideal_sensors = geometry.sensors.is_identity

    # -- construction ------------------------------------------------------------------
    @classmethod
    def nominal(cls) -> SmarPod:
        """The SmarPod 115.25 with its packaged nominal geometry."""
        return cls(Geometry.nominal())

    @property
    def scene(self) -> Scene:
        """The robot's :class:`~smarpod_pin.scene.Scene` (samples and obstacles; empty by default)."""
        if self._scene is None:
            from .scene import Scene

            self._scene = Scene()
        return self._scene

    def with_scene(self, scene: Scene) -> SmarPod:
        """This robot with ``scene`` (its samples and obstacles): a new :class:`SmarPod`.

        The new robot shares this one's Pinocchio model and maps (read-only) and builds its
        own collision checker, with the scene's pairs (sample-obstacle, sample-leg,
        sample-base, platform-obstacle, leg-obstacle; never a sample against the platform it
        sits on). This robot is unchanged.
        """
        robot = SmarPod.__new__(SmarPod)
        robot._setup(self.geometry, self.urdf_path, self._urdf_given, self.assembly, _scene_arg(scene))
        return robot

    @classmethod
    def from_files(cls, geometry_toml: str | Path, urdf: str | Path | None = None) -> SmarPod:
        """Build from a geometry TOML file and optionally another one-leg URDF."""
        return cls(Geometry.from_file(geometry_toml), urdf)

    def __repr__(self) -> str:
        # The packaged URDF by its name: a repr (notebook outputs, logs) names no machine's folders.
        urdf = str(self.urdf_path) if self._urdf_given else f"<packaged {self.urdf_path.name}>"
        n = 0 if self._scene is None else len(self._scene)
        scene = f", scene={n} bodies" if n else ""
        return f"SmarPod({self.geometry.name!r}, urdf={urdf!r}{scene})"

    def input_files(self) -> tuple[Path, ...]:
        """The files this robot was built from (:mod:`smarpod_pin.inputs`): its geometry file, the
        URDF and its meshes, the scene's meshes. A writer refuses to replace any of them."""
        from .inputs import files_read

        return files_read(self.assembly, self._scene)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle as the geometry, the URDF (path and text) and the scene; the Pinocchio side is rebuilt."""
        return _rebuild, (self.geometry, self.assembly, self._urdf_given, self._scene)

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
    def platform_top(self) -> float:
        """Height [m] of the platform's top face in ``P`` (where a sample holder sits: ``z`` of its base).

        Read from the platform's collision disc (the geometry file's ``platform_thickness`` and
        ``platform_clearance``).
        """
        gm = self.collision_model
        go = gm.geometryObjects[gm.getGeometryId(PLATFORM_DISC)]
        jMp = self.model.frames[self.assembly.platform_frame_id].placement
        top = jMp.actInv(go.placement.act(np.array([0.0, 0.0, go.geometry.halfLength])))
        return float(top[2])

    @cached_property
    def limits(self) -> Limits:
        """Joint travels (from the model) and the rotule tilt limit (from the geometry file)."""
        return Limits.from_model(self.assembly, self.geometry.rotule_tilt_max)

    @property
    def sensors(self) -> SensorModel:
        """The actuators' sensor models (:mod:`smarpod_pin.sensors`, the geometry's; ideal by default):
        :meth:`igm` and :meth:`igm_batch` return readings, the DGMs take readings."""
        return self.geometry.sensors

    @cached_property
    def slide_inclination(self) -> NDArray:
        """Inclination ``alpha`` of each passive slide from the horizontal (3,) [rad], read from the model."""
        a = self.maps.axes[:, :, 2]
        return np.arcsin(a[:, 2] / np.linalg.norm(a, axis=1))

    # -- the solvers it owns (built on first use) --------------------------------------
    @cached_property
    def _closure(self) -> ClosureEquations:
        return ClosureEquations(self.assembly)

    @cached_property
    def _igm_projection(self) -> ProjectionSolver:
        return ProjectionSolver(self.assembly)

    @cached_property
    def _dgm(self) -> DGMSolver:
        from .dgm.solver import DGMSolver

        return DGMSolver(self.assembly, self.maps, self.limits)

    @cached_property
    def _dgm_modes(self) -> ModeSolver:
        from .dgm.modes import ModeSolver

        return ModeSolver(self._dgm)

    @cached_property
    def _dgm_projection(self) -> DGMProjection:
        from .dgm.projection import DGMProjection

        return DGMProjection(self.assembly, self.maps, self._dgm)

    @cached_property
    def _dgm_casadi(self) -> CasadiDGM:
        from .dgm.casadi_model import CasadiDGM

        return CasadiDGM(self.assembly, self._dgm)

    @cached_property
    def _closure_velocity(self) -> velocity.ClosureVelocity:
        return velocity.ClosureVelocity(self.assembly, self.characteristic_length)

    # -- poses -------------------------------------------------------------------------
    def pose_to_se3(self, pose: Pose) -> pin.SE3:
        """SE3 of ``P`` in ``B`` for ``pose`` on this robot (its own ``E`` at home)."""
        return _pose_arg(pose).to_se3(self._E0)

    def pose_from_se3(
        self, placement: pin.SE3, convention: str = "thesis", pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> Pose:
        """Pose of this robot whose platform frame is at ``placement`` (as :meth:`Pose.from_se3`)."""
        if not isinstance(placement, pin.SE3):
            raise InvalidInputError(f"placement must be a pinocchio.SE3, got {type(placement).__name__}")
        return Pose.from_se3(placement, self._E0, convention, pivot, pivot_mode)

    def rotule_points(self, pose: Pose) -> NDArray:
        """Rotule centres (3, 3) [m] in ``B`` at ``pose``, rows legs."""
        R, p = _pose_arg(pose).rigid_motion(self._E0)
        return self.maps.v @ R.T + p

    def rigid_motions(
        self, poses: ArrayLike, convention: str = "thesis", pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
    ) -> tuple[NDArray, NDArray]:
        """Rigid motions ``v -> R v + p`` of ``poses`` (N, 6) [m, rad] on this robot.

        Returns ``R`` (N, 3, 3) and ``p`` (N, 3) [m] (see :func:`smarpod_pin.pose.rigid_motions`).
        """
        poses = poses_in_range(poses)
        return rigid_motions(poses, self._E0, PoseOptions.make(convention, pivot, pivot_mode))

    # -- inverse geometric model -------------------------------------------------------
    def igm(self, pose: Pose, strict: bool = False) -> NDArray:
        """Exact closed-form IGM: joint values (3, 3) [m] that place the platform at ``pose``.

        Args:
            pose: Platform pose.
            strict: Raise :class:`~smarpod_pin.exceptions.LimitError` naming every
                violated limit (travel, rotule tilt) instead of returning.
        """
        pose = _pose_arg(pose)
        strict = flag("strict", strict)
        q = closed_form_joints(self.maps, pose, self._E0)
        if strict:  # the rotation closed_form returns: the pose's own (made on first use)
            self.limits.check(q, pose._R, strict=True, context=f"IGM of {pose}")
        if self._ideal_sensors:
            return q
        return readings_from_joints(self.geometry.sensors, q)  # the sensors' readings

    def igm_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        *,
        workers: int | None = None,
    ) -> NDArray:
        """Vectorised closed-form IGM over ``poses`` (N, 6) [m, rad]; returns (N, 3, 3) [m].

        ``convention``, ``pivot``, ``pivot_mode`` apply to every pose (see :class:`Pose`).
        One fused C loop (:mod:`smarpod_pin.compiled`), vectorised numpy
        without a C compiler: the same floats, those of :meth:`igm` per pose. ``workers``: threads
        over row ranges (the compiled loop releases the GIL); results do not depend on it.
        """
        poses = poses_in_range(poses)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        Q = closed_form_batch(self.maps, poses, self._E0, options, check_workers(workers))
        return readings_from_joints(self.geometry.sensors, Q)  # the sensors' readings; Q itself if ideal

    def igm_projection(self, pose: Pose, q0: ArrayLike | None = None, tol: float = 1e-14) -> ProjectionResult:
        """IGM by projection on the Pinocchio model (the general path that checks :meth:`igm`).

        Gauss-Newton on the closures plus a platform-pose constraint from ``q0``
        (a full configuration, default home) until the residual max-norm is at most
        ``tol`` [m, rad].
        """
        target = self.pose_to_se3(pose)
        q_init = None if q0 is None else self._q_pin(q0, "q0")
        return self._igm_projection.solve(target, q_init, tol=_tol(tol))

    def configuration(self, pose: Pose) -> NDArray:
        """Full Pinocchio configuration (nq,) at ``pose``: legs from the IGM, platform free-flyer."""
        q = closed_form_joints(self.maps, _pose_arg(pose), self._E0)  # the model's joints, not the readings
        return self.assembly.configuration(q, self.pose_to_se3(pose))

    def configuration_from(self, q: ArrayLike, placement: pin.SE3) -> NDArray:
        """Full configuration from joint values ``q`` (3, 3) [m] and the platform ``placement`` in ``B``."""
        qj = length_array("q", q, (3, 3), "(3, 3) [m]")
        if not isinstance(placement, pin.SE3):
            raise InvalidInputError(f"placement must be a pinocchio.SE3, got {type(placement).__name__}")
        return self.assembly.configuration(qj, placement)

    def _q_pin(self, q_pin: ArrayLike, name: str = "q_pin") -> NDArray:
        """A checked configuration (:meth:`Assembly.checked_configuration`)."""
        return self.assembly.checked_configuration(q_pin, name)

    def joints_of(self, q_pin: ArrayLike) -> NDArray:
        """Joint values (3, 3) [m] of a full configuration."""
        return self.assembly.joints_of(self._q_pin(q_pin))

    def platform_placement(self, q_pin: ArrayLike) -> pin.SE3:
        """SE3 of ``P`` in ``B`` in a full configuration (its platform quaternion of unit norm)."""
        return self.assembly.platform_placement(self._q_pin(q_pin))

    def closure_residual(self, q_pin: ArrayLike) -> NDArray:
        """Loop-closure residuals (3, 3) [m] of a full configuration, rows legs."""
        return self._closure.residual(self._q_pin(q_pin)).reshape(3, 3)

    def check_limits(self, q: ArrayLike, pose: Pose | None = None, strict: bool = False) -> list:
        """Every violated limit of joint values ``q`` (3, 3) [m] (and the rotule tilt at ``pose``).

        Returns a list of :class:`~smarpod_pin.exceptions.LimitViolation` (leg, joint,
        value, limit, side, unit); with ``strict`` raises
        :class:`~smarpod_pin.exceptions.LimitError` instead when it is not empty.
        """
        qj = true_joints_of(self.geometry.sensors, length_array("q", q, (3, 3), "(3, 3) [m]"))
        R = None if pose is None else _pose_arg(pose).rotation
        return self.limits.check(qj, R, strict=flag("strict", strict))

    # -- direct geometric model (smarpod_pin.dgm) --------------------------------------
    def dgm(
        self,
        q_active: ArrayLike,
        guess: object = None,
        *,
        select: str | None = None,
        convention: str = _THESIS,
        pivot: ArrayLike | None = None,
        pivot_mode: str = _RELATIVE,
        tol: float = _DGM_TOL,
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
        if (  # the warm call with every default (a control loop's): one compiled call, if it serves
            select is None and pivot is None and check_travel is True and tol is _DGM_TOL
            and convention is _THESIS and pivot_mode is _RELATIVE and self._ideal_sensors
        ):  # (identity with the defaults: any other object, even an equal one, takes the checked path)
            res = self._dgm.warm(q_active, guess)
            if res is not None:
                return res
        options = PoseOptions.make(convention, pivot, pivot_mode)
        ct = flag("check_travel", check_travel)
        if not self._ideal_sensors:
            q_active = joints_from_readings(self.geometry.sensors, q_active)  # readings -> the model's joints
        return _selection.solve(self._dgm, self._modes, q_active, guess, select, options, _tol(tol), ct)

    def _modes(self) -> ModeSolver:
        """The mode solver, built when a DGM call needs the modes (most calls do not)."""
        return self._dgm_modes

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
        """DGM by Newton on the Pinocchio closure Jacobians (:mod:`smarpod_pin.dgm.projection`).

        Starts from ``guess`` (a :class:`Pose`, a DGM result, a full configuration, or home)
        and converges to the assembly mode of that start.
        """
        options = PoseOptions.make(convention, pivot, pivot_mode)
        n = integer("max_iter", max_iter, lo=1, hi=10_000)
        ct = flag("check_travel", check_travel)
        q_active = joints_from_readings(self.geometry.sensors, q_active)
        return self._dgm_projection.solve(q_active, guess, _tol(tol), n, options, ct)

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
        """Every real assembly mode (:mod:`smarpod_pin.dgm.modes`): feasible first, then by norm of ``s``."""
        options = PoseOptions.make(convention, pivot, pivot_mode)
        q_active = joints_from_readings(self.geometry.sensors, q_active)
        return self._dgm_modes.solve(q_active, options, _tol(tol), flag("check_travel", check_travel))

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
        workers: int | None = None,
    ) -> DGMBatchResult:
        """Vectorised DGM over ``Q`` (N, 3, 2) or (N, 6) [m] (:func:`smarpod_pin.dgm.solve_batch`).

        Each sample gets what :meth:`dgm` gives it with the same ``guess`` and ``select``,
        from one fused loop (in C, :mod:`smarpod_pin.compiled`; vectorised numpy
        without a C compiler). ``warm_start=True`` follows a trajectory: each sample takes the mode
        nearest its predecessor's. ``workers``: threads over row ranges (the compiled
        loop releases the GIL); results do not depend on it. Returns a
        :class:`~smarpod_pin.dgm.DGMBatchResult`.
        """
        options = PoseOptions.make(convention, pivot, pivot_mode)
        Q = joints_from_readings(self.geometry.sensors, Q)
        return _selection.solve_batch(
            self._dgm, self._dgm_modes, Q, guess, flag("warm_start", warm_start), select, options, _tol(tol),
            flag("check_travel", check_travel), check_workers(workers),
        )

    def dgm_casadi(self) -> CasadiDGM:
        """The CasADi closure equations and solvers (:class:`smarpod_pin.dgm.CasadiDGM`), cached."""
        return self._dgm_casadi

    # -- velocity kinematics, singularities, accuracy --------------------------------
    @property
    def characteristic_length(self) -> float:
        """Characteristic length ``L`` [m] of the scale-consistent measures: the rotule circumradius ``e``."""
        return self.geometry.rotule_circumradius

    def twist_reference_point(self, pose: Pose) -> NDArray:
        """Reference point ``c`` (3,) [m] in ``B`` of the twist at ``pose``: the pivot where it is now.

        Relative pivot ``c0`` (default ``E``): ``c = c0 + (x, y, z)``; fixed pivot: ``c = c0``.
        """
        return velocity.reference_point(_pose_arg(pose), self._E0)

    def velocity_kinematics(self, pose: Pose) -> velocity.VelocityKinematics:
        """Closed-form inverse, direct and passive Jacobians at ``pose`` (see :meth:`jacobian`).

        Raises:
            SingularPoseError: ``pose`` is a type II singularity (no direct Jacobian).
        """
        J, Jp = velocity.closed_form(self.maps, _pose_arg(pose), self._E0)
        direct = velocity.invert(J[None], self.characteristic_length)[0]
        return velocity.VelocityKinematics(J, direct, Jp, self.twist_reference_point(pose))

    def velocity_kinematics_pinocchio(self, pose: Pose) -> velocity.VelocityKinematics:
        """The same maps by the general path: Pinocchio closure Jacobians on the closed chain.

        Raises:
            SingularPoseError: a type I or type II singularity.
        """
        pose = _pose_arg(pose)
        return self._closure_velocity.solve(self.configuration(pose), self.twist_reference_point(pose))

    def jacobian(self, pose: Pose) -> NDArray:
        r"""Inverse kinematic Jacobian (6, 6) at ``pose``: :math:`\dot q_a = J \nu`.

        Rows: actuator rates [m/s] A radial, A tangential, B radial, B tangential, C radial,
        C tangential. Columns: the platform twist :math:`\nu = (v_c, \omega)`, the linear
        velocity [m/s] of the platform point at the reference point ``c`` (the pose's pivot
        where it is now, :meth:`twist_reference_point`; default the platform centre ``E``),
        then the angular velocity [rad/s], both in the base frame ``B``.
        """
        return velocity.closed_form(self.maps, _pose_arg(pose), self._E0, passive=False)[0]

    def jacobian_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        *,
        workers: int | None = None,
    ) -> NDArray:
        """Vectorised :meth:`jacobian` over ``poses`` (N, 6) [m, rad]; returns (N, 6, 6).

        One fused C loop, vectorised numpy without a C compiler (the same floats);
        ``workers`` as in :meth:`igm_batch`.
        """
        poses = poses_in_range(poses)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        return velocity.inverse_batch(self.maps, poses, self._E0, options, check_workers(workers))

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
        *,
        workers: int | None = None,
    ) -> NDArray:
        """Vectorised :meth:`direct_jacobian` over ``poses`` (N, 6) [m, rad]; returns (N, 6, 6).

        A chunk of poses at a time (:func:`smarpod_pin.velocity.direct_batch`); ``workers`` as in
        :meth:`igm_batch`.
        """
        poses = poses_in_range(poses)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        L = self.characteristic_length
        return velocity.direct_batch(self.maps, poses, self._E0, L, options, check_workers(workers))

    def passive_jacobian(self, pose: Pose) -> NDArray:
        """Passive-slide rates per twist component (3, 6) [m/s], rows legs A, B, C."""
        return velocity.closed_form(self.maps, _pose_arg(pose), self._E0)[1]

    def singularity_measures(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        length: float | None = None,
        *,
        workers: int | None = None,
    ) -> singularity.SingularityMeasure:
        """Scale-consistent type I / type II measures over ``poses`` (N, 6) [m, rad], vectorised.

        ``length``: characteristic length [m], default :attr:`characteristic_length`;
        ``workers`` as in :meth:`igm_batch`.
        """
        poses = poses_in_range(poses)
        # The functions below the facade are unit-agnostic; here lengths are metres, within MAX_LENGTH.
        L = self.characteristic_length if length is None else length_arg(
            "length (characteristic length)", length, positive=True)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        return singularity.measures_batch(self.maps, poses, self._E0, L, options, check_workers(workers))

    def classify_singularity(
        self, pose: Pose, tol: float = 1e-9, length: float | None = None
    ) -> singularity.SingularityClass:
        """Type I / type II classification of ``pose`` (measures at most ``tol`` [-] are singular)."""
        pose = _pose_arg(pose)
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
        self, encoder_accuracy: float | None = None
    ) -> tuple[_accuracy.ErrorSource, ...]:
        """Default actuator error sources (sensor resolution, step width, encoder accuracy [m]).

        ``encoder_accuracy`` [m]: default :data:`smarpod_pin.accuracy.ENCODER_ACCURACY` (1 um).
        """
        e = _accuracy.ENCODER_ACCURACY if encoder_accuracy is None else encoder_accuracy
        return _accuracy.default_sources(self.geometry, e)

    def accuracy(
        self,
        pose: Pose,
        encoder_accuracy: float | None = None,
        sources: tuple[_accuracy.ErrorSource, ...] | None = None,
    ) -> _accuracy.AccuracyReport:
        """Platform pose error at ``pose`` from actuator errors: worst case and covariance.

        The error is a small twist about the reference point (:meth:`jacobian`): [m] then [rad].
        ``sources`` default to :meth:`error_sources` with ``encoder_accuracy`` [m].
        """
        src = self.error_sources(encoder_accuracy) if sources is None else sources
        return _accuracy.accuracy(self.direct_jacobian(pose), src)

    def accuracy_map(
        self,
        poses: ArrayLike,
        encoder_accuracy: float | None = None,
        sources: tuple[_accuracy.ErrorSource, ...] | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        *,
        workers: int | None = None,
    ) -> _accuracy.AccuracyReport:
        """Vectorised :meth:`accuracy` over ``poses`` (N, 6) [m, rad]: arrays with a leading axis N
        (``workers`` as in :meth:`igm_batch`)."""
        poses = poses_in_range(poses)
        src = self.error_sources(encoder_accuracy) if sources is None else sources
        direct = self.direct_jacobian_batch(poses, convention, pivot, pivot_mode, workers=workers)
        return _accuracy.accuracy(direct, src)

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
        v = self.actuator_max_speed if vmax is None else vmax  # checked by the accuracy module
        return _accuracy.velocity_limits(self.jacobian(pose), v)

    def velocity_limits_batch(
        self,
        poses: ArrayLike,
        vmax: float | None = None,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        *,
        workers: int | None = None,
    ) -> _accuracy.VelocityLimits:
        """Vectorised :meth:`velocity_limits` over ``poses`` (N, 6) [m, rad] (a chunk of poses at a
        time); ``workers`` as in :meth:`igm_batch`."""
        poses = poses_in_range(poses)
        v = self.actuator_max_speed if vmax is None else vmax  # checked by the accuracy module
        options = PoseOptions.make(convention, pivot, pivot_mode)
        w = check_workers(workers)

        def chunks(fn: Any) -> None:
            velocity.each_chunk(self.maps, poses, self._E0, options, w, fn)

        return _accuracy.velocity_limits_batch(poses.shape[0], chunks, v)

    def max_speeds(self, pose: Pose, directions: ArrayLike, vmax: float | None = None) -> NDArray:
        """Largest ``s`` per twist direction (M, 6) with every actuator rate within ``vmax`` [m/s]."""
        v = self.actuator_max_speed if vmax is None else vmax  # checked by the accuracy module
        return _accuracy.max_speeds(self.jacobian(pose), directions, v)

    # -- workspace, collisions, reachability -------------------------------------------
    @cached_property
    def collision_checker(self) -> CollisionChecker:
        """Collision checks of the bodies with coal (:mod:`smarpod_pin.workspace.collisions`).

        Its ``pairs`` are checked, its ``excluded`` pairs (touching by construction) are listed
        with the reason; it owns its Pinocchio datas (one per thread).
        """
        from .workspace.collisions import CollisionChecker

        return CollisionChecker(self.assembly, scene=self.scene)

    @cached_property
    def pose_evaluator(self) -> PoseEvaluator:
        """Judge of poses (limits, tilt, collisions) that pickles, for sweeps and Dask workers."""
        from .workspace.reachability import PoseEvaluator

        return PoseEvaluator.from_assembly(self.assembly, self.maps, self.limits, self.collision_checker)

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
        options = PoseOptions.make(convention, pivot, pivot_mode)
        from .workspace.polytope import constant_orientation_workspace

        return constant_orientation_workspace(self.pose_evaluator, rx, ry, rz, options, box)

    def reachable(self, pose: Pose, collisions: str = "all", min_clearance: float = 0.0) -> Reachability:
        """Whether ``pose`` is reachable (the vendor's ``IsPoseReachable``), with every reason.

        ``.ok`` is ``True`` when every joint travel and the rotule tilt hold and no checked
        pair collides (``collisions="none"``: limits only); ``.reasons`` lists each violated
        limit and colliding pair with values and units. ``min_clearance`` [m]: also refuse
        a pose whose :meth:`clearance` to the scene is below it, naming the pair
        (:class:`~smarpod_pin.workspace.reachability.ClearanceViolation`).
        """
        pose = _pose_arg(pose)
        margin = _margin(min_clearance)
        q, R = closed_form(self.maps, pose, self._E0)  # the exact IGM (its floats: maps.joints(R, p))
        if type(collisions) is str and collisions == "none" and margin == 0.0:  # limits only: no checker
            return _reach.limits_only(self.limits, self._limit_bounds, q, R)
        return self.pose_evaluator.judge_one(q, R, pose._motion(self._E0)[1], collisions, margin)

    @cached_property
    def _limit_bounds(self) -> Any:
        return _reach.limit_bounds(self.limits)

    def reachable_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        collisions: str = "all",
        min_clearance: float = 0.0,
        *,
        workers: int | None = None,
    ) -> BatchReachability:
        """Vectorised :meth:`reachable` over ``poses`` (N, 6) [m, rad]: ``.ok`` (N,), reasons per pose.

        ``collisions``: ``"all"``, ``"feasible"`` (only poses within every limit) or ``"none"``;
        ``min_clearance`` [m] as in :meth:`reachable`; ``workers`` as in :meth:`igm_batch`. The
        result holds what was asked for: the colliding pairs as entries, the clearance only
        with ``min_clearance``.
        """
        poses = poses_in_range(poses)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        ev = self.pose_evaluator
        return ev.evaluate(poses, options, collisions, _margin(min_clearance), check_workers(workers))

    def clearance(self, pose: Pose) -> Clearance:
        """Clearance of ``pose`` to the scene: the smallest signed distance over the scene's pairs.

        Returns a :class:`~smarpod_pin.workspace.collisions.Clearance`: ``.distance`` [m]
        (negative: penetration depth; ``inf`` without a scene), ``.first``, ``.second``
        (the closest pair) and ``.pairs`` (every scene pair with its distance), from coal's
        distance queries (to :data:`~smarpod_pin.workspace.collisions.CLEARANCE_TOLERANCE`).
        """
        R, p = _pose_arg(pose).rigid_motion(self._E0)
        q_pin = self.pose_evaluator.configurations(self.maps.joints(R, p)[None], R[None], p[None])[0]
        return self.collision_checker.clearance(q_pin)  # the configuration clearance_batch builds

    def clearance_batch(
        self,
        poses: ArrayLike,
        convention: str = "thesis",
        pivot: ArrayLike | None = None,
        pivot_mode: str = "relative",
        *,
        workers: int | None = None,
    ) -> NDArray:
        """Clearances (N,) [m] of ``poses`` (N, 6) [m, rad] to the scene (:meth:`clearance`'s distance).

        Exact minima (a bounding-sphere bound orders and prunes the pairs; coal decides);
        ``workers`` as in :meth:`igm_batch`.
        """
        poses = poses_in_range(poses)
        options = PoseOptions.make(convention, pivot, pivot_mode)
        return self.pose_evaluator.clearances(poses, options, check_workers(workers))

    def orientation_workspace(self, position: ArrayLike = (0.0, 0.0, 0.0), **kwargs: Any) -> WorkspaceSample:
        """Sampled orientation workspace at pose translation ``position`` (3,) [m], volume [rad^3].

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.orientation_workspace`
        (``angle_box``, ``n``, ``method``, ``collisions``, ``client``...), and ``convention``,
        ``pivot``, ``pivot_mode`` as :class:`Pose`.
        """
        from .workspace.sampling import orientation_workspace

        return orientation_workspace(self.pose_evaluator, position, **_options_from(kwargs))

    def workspace_6d(self, box: ArrayLike | None = None, **kwargs: Any) -> WorkspaceSample:
        """Sampled 6-D workspace in ``box`` (6, 2) [m, rad], volume [m^3 rad^3].

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.workspace_6d`.
        """
        from .workspace.sampling import workspace_6d

        return workspace_6d(self.pose_evaluator, box, **_options_from(kwargs))

    def integrated_workspace_volume(
        self, angle_box: ArrayLike | None = None, **kwargs: Any
    ) -> IntegratedVolume:
        """6-D volume [m^3 rad^3] from exact position volumes integrated over orientation samples.

        Keyword arguments as :func:`smarpod_pin.workspace.sampling.integrated_volume`.
        """
        from .workspace.sampling import integrated_volume

        return integrated_volume(self.pose_evaluator, angle_box, **_options_from(kwargs))

    def single_axis_ranges(self, **kwargs: Any) -> SingleAxisRanges:
        """The model's maximal single-axis ranges beside the datasheet's full travels (+- half).

        Keyword arguments as :func:`smarpod_pin.workspace.ranges.single_axis_ranges`.
        """
        full = np.concatenate([
            np.asarray(self.geometry.value("datasheet.full_travel_translation"), dtype=float),
            np.asarray(self.geometry.value("datasheet.full_travel_rotation"), dtype=float),
        ])
        from .workspace.ranges import single_axis_ranges

        return single_axis_ranges(self.pose_evaluator, full, **kwargs)

    # -- paths and tilt ranges ---------------------------------------------------------
    @cached_property
    def path_checker(self) -> PathChecker:
        """Checker of continuous paths (:class:`~smarpod_pin.workspace.paths.PathChecker`): the pose
        evaluator's limits and collision pairs, the bodies' bounding spheres, the type II measure."""
        from .workspace.paths import PathChecker

        return PathChecker(self.pose_evaluator, self.characteristic_length)

    def check_path(
        self, start: Pose, end: Pose, *, min_clearance: float = 0.0, tolerance: float = 1e-6,
        collisions: str = "all",
    ) -> PathCheck:
        """Check the move from ``start`` to ``end`` as the controller makes it.

        See :mod:`smarpod_pin.workspace.paths` (method and guarantees). The controller's
        interpolation is **assumed**: a straight line in the six pose coordinates,
        ``(1 - s) start + s end``, ``s`` in [0, 1] (the two poses must share convention, pivot
        and pivot mode). Every pose of it must be reachable as :meth:`reachable` judges it
        (with ``min_clearance`` [m] to the scene) and no type II singularity may be met.
        Conservative advancement from the motion bounds and the gaps: no crossing of a limit,
        no contact and no singularity between the checked poses is missed, beyond what moves
        every body by less than ``tolerance`` [m]; the first violation reported is within
        ``tolerance`` of any body's motion from the true one.

        Returns:
            A :class:`~smarpod_pin.workspace.paths.PathCheck` (``.ok``, ``.first_violation``,
            ``.min_clearance`` and its pair, the checked ``.poses``, ``.q``, ``.fractions``).

        Raises:
            MismatchedPosesError: the poses differ in convention, pivot or pivot mode.
            OutOfRangeError, NonFiniteInputError: ``tolerance`` not in (0, 1e-3] m,
                ``min_clearance`` not in [0, 1] m.
        """
        from .workspace.paths import check_path

        return check_path(self.path_checker, start, end, min_clearance=min_clearance, tolerance=tolerance,
                          collisions=collisions)

    def check_moves(
        self, poses: list[Pose] | tuple[Pose, ...], *, min_clearance: float = 0.0, tolerance: float = 1e-6,
        collisions: str = "all", stop_at_first: bool = False,
    ) -> MoveChecks:
        """Check the moves between consecutive ``poses`` (:meth:`check_path` for each pair).

        Returns a :class:`~smarpod_pin.workspace.paths.MoveChecks`: ``.checks`` (one per move),
        ``.first_failure`` (the index of the first failing move, or ``None``), ``.ok``.
        """
        from .workspace.paths import check_moves

        return check_moves(self.path_checker, poses, min_clearance=min_clearance, tolerance=tolerance,
                           collisions=collisions, stop_at_first=flag("stop_at_first", stop_at_first))

    def tilt_range(
        self, axis: ArrayLike, pivot: ArrayLike | None, *, base: Pose | None = None,
        min_clearance: float = 0.0, tolerance: float = 1e-6, max_angle: float = np.pi,
        collisions: str = "all",
    ) -> TiltRange:
        """Range [rad] of rotation about the unit ``axis`` (3,) through ``pivot`` (3,) [m].

        See :mod:`smarpod_pin.workspace.tilt`. ``pivot`` is a point given in ``B`` at home (as
        a :class:`Pose`'s pivot; ``None``: ``E``); the rotation :math:`\\exp(\\theta [a]_\\times)`
        about it follows ``base`` (default home), so the poses have the fixed pivot ``pivot``
        and a constant translation. Every pose of the interval is reachable with
        ``min_clearance`` [m]; the bounds are exact to ``tolerance`` [rad], by bisection on the
        continuous path (the path check), each side up to ``max_angle`` [rad].

        Returns:
            A :class:`~smarpod_pin.workspace.tilt.TiltRange`: ``.lower``, ``.upper`` [rad],
            ``.limited_by`` (the reasons at each end), the poses at the bounds.

        Raises:
            UnreachablePoseError: ``base`` is not reachable.
        """
        from .workspace.tilt import tilt_range

        return tilt_range(self.path_checker, axis, pivot, base=base, min_clearance=min_clearance,
                          tolerance=tolerance, max_angle=max_angle, collisions=collisions)

    def tilt_map(
        self, pivot: ArrayLike | None, azimuths: ArrayLike, *, base: Pose | None = None,
        min_clearance: float = 0.0, tolerance: float = 1e-6, max_angle: float = np.pi,
        collisions: str = "all",
    ) -> TiltMap:
        """:meth:`tilt_range` about each horizontal axis :math:`(\\cos a, \\sin a, 0)`, ``azimuths`` [rad].

        Returns a :class:`~smarpod_pin.workspace.tilt.TiltMap` (``.azimuths``, ``.lower``,
        ``.upper``, ``.ranges``); :func:`smarpod_pin.workspace.plots.plot_tilt_map` draws it.
        """
        from .workspace.tilt import tilt_map

        return tilt_map(self.path_checker, pivot, azimuths, base=base, min_clearance=min_clearance,
                        tolerance=tolerance, max_angle=max_angle, collisions=collisions)

    # -- previews ----------------------------------------------------------------------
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

        q_pin = configuration_of(self.assembly, self.maps, target, tol, self._dgm_for_preview)
        return Preview(self.assembly, q_pin[None], collisions=collisions, opacity=opacity, scene=self.scene)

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

        options = PoseOptions.make(convention, pivot, pivot_mode)
        trace = flag("trace", trace)
        Q = trajectory_configurations(
            self.assembly, self.maps, trajectory, tol, options, self._dgm_for_preview
        )
        p = Preview(
            self.assembly, Q, fps=fps, loop=loop, collisions=collisions, opacity=opacity, scene=self.scene
        )
        if trace and len(Q) > 1:
            # 0.1 mm above the centre of the platform's top face, in P [m]: on it, not in it.
            top = np.array([0.0, 0.0, self.platform_top + 1e-4])
            p.add_path([self.platform_placement(q).act(top) for q in Q], name="platform_path")
        return p

    def preview_path(
        self,
        check: Any,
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
        """An animated meshcat preview of a checked path, its first violation highlighted red.

        The frames are the samples' joint values ``check.q`` (K, 3, 3) [m]; the first violation
        (``check.first_violation``) is highlighted (the pair or the joint its reasons name, drawn
        red where they are at that pose), the traced path is green up to it and red after it
        (see :func:`smarpod_pin.preview.preview_path`). The scene is drawn.

        Args:
            check: A path check (``.q``, ``.fractions``, ``.first_violation``).
            fps, loop, trace, opacity, collisions, tol: As :meth:`preview_trajectory`.
            convention, pivot, pivot_mode: How to read a violation pose given as an array (6,).
        """
        from .preview import preview_path

        options = PoseOptions.make(convention, pivot, pivot_mode)
        return preview_path(
            self.assembly, self.maps, check, scene=self.scene, fps=fps, loop=loop, trace=trace,
            opacity=opacity, collisions=collisions, tol=tol, options=options,
        )

    def _dgm_for_preview(self, q_active: NDArray, guess: Any) -> DGMResult:
        """The DGM a preview of actuator values uses (warm-started from the previous frame)."""
        return self.dgm(q_active, guess=guess)
