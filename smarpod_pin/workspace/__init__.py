r"""Workspace analysis of the SmarPod with every limit: travel, rotule tilt, collisions.

The maths:

- **Constant orientation** (:mod:`.polytope`). At a fixed orientation :math:`R` every
  joint value is affine in the pose translation :math:`t` [m]:
  :math:`q = A(R)\, t + b(R)` with :math:`A = [M_i^{-1} S]_i`, :math:`S = I` (relative
  pivot) or :math:`R` (fixed pivot). The travel limits
  :math:`q_{lo} \le q \le q_{hi}` are then 18 half-spaces and the workspace is exactly
  a convex polytope: vertices, exact volume [m^3], membership and extents follow.
  The rotule tilt :math:`\arccos R_{zz} \le \theta_{max}` depends on :math:`R` only,
  collisions are checked on top.
- **Sampled workspaces** (:mod:`.sampling`). Orientations at a fixed position and full
  6-D poses sampled on grids, uniformly or by scrambled Sobol sequences; every sample
  keeps its reasons of exclusion; volumes :math:`|B| \hat p` with their statistical
  error; the 6-D volume also as exact polytope volumes integrated over orientation
  samples, :math:`\int V_t(\theta)\, \mathbf 1[\mathrm{tilt} \le \theta_{max}]\, d\theta`.
  Chunked, with tqdm progress, optionally on a ``dask.distributed`` cluster.
- **Collisions** (:mod:`.collisions`) with coal through Pinocchio's geometry model:
  legs against each other and the platform, platform against the base; pairs joined
  by construction (a rotule and the platform) or fixed to each other excluded and listed.
- **Reachability** (:mod:`.reachability`): the vendor's ``IsPoseReachable`` with the
  reasons, single and batched over (N, 6) poses.
- **Single-axis ranges** (:mod:`.ranges`) beside the datasheet's full travels.
- **Paths** (:mod:`.paths`): a move as the controller makes it (linear in the six pose
  coordinates) checked continuously by conservative advancement, its first violation
  located to a tolerance of body motion; **tilt ranges** (:mod:`.tilt`) about an axis
  through a pivot, exact to 1e-6 rad, and tilt maps over the horizontal axes.
- **Plots** (:mod:`.plots`): slices and 3-D views returning matplotlib Figures.

Units: metres and radians inside; plots and tables say mm and deg where they use them.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # the names, for type checkers and readers; imported on first use at run time
    from .collisions import Collision, CollisionChecker, CollisionPairInfo
    from .paths import (
        LinearMove,
        MismatchedPosesError,
        MoveChecks,
        PathCheck,
        PathChecker,
        PathViolation,
        SingularityCrossing,
        check_moves,
        check_path,
    )
    from .polytope import (
        ConstantOrientationWorkspace,
        constant_orientation_workspace,
        from_rotation,
        polygon_area,
        volumes_batch,
        volumes_from_halfspaces,
    )
    from .ranges import AxisRange, SingleAxisRanges, axis_range, single_axis_ranges
    from .reachability import BatchReachability, PoseEvaluator, Reachability, limit_labels
    from .sampling import (
        IntegratedVolume,
        VolumeEstimate,
        WorkspaceSample,
        estimate_volume,
        integrated_volume,
        orientation_workspace,
        sample_box,
        workspace_6d,
    )
    from .tilt import AxisRotation, TiltMap, TiltRange, tilt_map, tilt_range

#: Public name -> the module that defines it (imported on first use: start-up).
_EXPORTS = {
    "Collision": ".collisions",
    "CollisionChecker": ".collisions",
    "CollisionPairInfo": ".collisions",
    "LinearMove": ".paths",
    "MismatchedPosesError": ".paths",
    "MoveChecks": ".paths",
    "PathCheck": ".paths",
    "PathChecker": ".paths",
    "PathViolation": ".paths",
    "SingularityCrossing": ".paths",
    "check_moves": ".paths",
    "check_path": ".paths",
    "ConstantOrientationWorkspace": ".polytope",
    "constant_orientation_workspace": ".polytope",
    "from_rotation": ".polytope",
    "polygon_area": ".polytope",
    "volumes_batch": ".polytope",
    "volumes_from_halfspaces": ".polytope",
    "AxisRange": ".ranges",
    "SingleAxisRanges": ".ranges",
    "axis_range": ".ranges",
    "single_axis_ranges": ".ranges",
    "BatchReachability": ".reachability",
    "PoseEvaluator": ".reachability",
    "Reachability": ".reachability",
    "limit_labels": ".reachability",
    "IntegratedVolume": ".sampling",
    "VolumeEstimate": ".sampling",
    "WorkspaceSample": ".sampling",
    "estimate_volume": ".sampling",
    "integrated_volume": ".sampling",
    "orientation_workspace": ".sampling",
    "sample_box": ".sampling",
    "workspace_6d": ".sampling",
    "AxisRotation": ".tilt",
    "TiltMap": ".tilt",
    "TiltRange": ".tilt",
    "tilt_map": ".tilt",
    "tilt_range": ".tilt",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "AxisRange",
    "AxisRotation",
    "BatchReachability",
    "Collision",
    "CollisionChecker",
    "CollisionPairInfo",
    "ConstantOrientationWorkspace",
    "IntegratedVolume",
    "LinearMove",
    "MismatchedPosesError",
    "MoveChecks",
    "PathCheck",
    "PathChecker",
    "PathViolation",
    "PoseEvaluator",
    "Reachability",
    "SingleAxisRanges",
    "SingularityCrossing",
    "TiltMap",
    "TiltRange",
    "VolumeEstimate",
    "WorkspaceSample",
    "axis_range",
    "check_moves",
    "check_path",
    "constant_orientation_workspace",
    "estimate_volume",
    "from_rotation",
    "integrated_volume",
    "limit_labels",
    "orientation_workspace",
    "polygon_area",
    "sample_box",
    "single_axis_ranges",
    "tilt_map",
    "tilt_range",
    "volumes_batch",
    "volumes_from_halfspaces",
    "workspace_6d",
]
