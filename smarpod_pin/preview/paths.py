r"""The preview of a checked path: the robot animated along it, its first violation highlighted.

A path check (``PathCheck``, from the path checker) samples a platform path and says
whether every sample is reachable; :func:`preview_path` turns one into a :class:`Preview`:

- the frames are the samples' joint values ``check.q`` (K, 3, 3) [m], through
  :func:`~smarpod_pin.preview.targets.trajectory_configurations` (the platform fitted to
  the rotules: no pose convention to agree on);
- the first violation (``check.first_violation``: ``.fraction`` of the path in [0, 1],
  ``.pose``, ``.reasons``) is the frame whose fraction it is; when the checker refined it
  between two samples (a fraction that is no sample's), its pose is inserted as a frame
  there, between the samples around it;
- that frame is highlighted (:meth:`Preview.highlight`): the bodies its reasons name
  (:func:`~smarpod_pin.preview.bodies.names_of_reasons`: the colliding or too-close pair,
  the stages of a joint beyond its travel), or the platform and the samples when the
  reasons name none, drawn red where they are at that pose;
- with ``trace``, the path of the centre of the platform's top face (0.1 mm above it) is
  drawn green up to the violation (``"platform_path"``), red after it
  (``"platform_path_violating"``), and the point of the violation as a red square
  (``"first_violation"``); all in ``B`` [m].

The function takes the robot's parts (assembly, maps, scene) and the check's plain
attributes, so the facade adds ``robot.preview_path(check)`` in one line.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .._validate import finite_array, flag
from ..assembly import PLATFORM_DISC, Assembly
from ..exceptions import ArgumentTypeError, InvalidInputError, ShapeError
from ..leg_maps import LegAffineMaps
from ..pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions
from ..scene import Scene
from . import bodies
from .scene import Preview
from .targets import CLOSURE_TOL, configuration_of, trajectory_configurations

#: Colours (RGB in [0, 1]) of the traced path before the first violation, after it, and of its point.
CLEAR_RGB: tuple[float, float, float] = (0.10, 0.60, 0.20)
VIOLATING_RGB: tuple[float, float, float] = (0.90, 0.05, 0.05)
#: Side [m] of the square marking the first violation on the trace.
MARK_SIZE = 1e-3
#: Height [m] of the trace above the platform's top face (on it, not in it).
TRACE_LIFT = 1e-4
#: Largest difference [-] between the violation's fraction and a sample's for them to be one frame.
FRACTION_TOL = 1e-12


class PathViolationLike(Protocol):
    """What :func:`preview_path` reads of a path's first violation (``PathViolation``)."""

    fraction: float
    pose: Any
    reasons: Sequence[Any]


class PathCheckLike(Protocol):
    """What :func:`preview_path` reads of a path check (``PathCheck``)."""

    ok: bool
    first_violation: PathViolationLike | None
    q: NDArray
    fractions: NDArray


def platform_top(assembly: Assembly) -> float:
    """Height [m] of the platform's top face in ``P`` (the top of the collision disc
    :data:`~smarpod_pin.assembly.PLATFORM_DISC`, as ``robot.platform_top``)."""
    gm = assembly.collision_model
    go = gm.geometryObjects[gm.getGeometryId(PLATFORM_DISC)]
    jMp = assembly.model.frames[assembly.platform_frame_id].placement
    top = jMp.actInv(go.placement.act(np.array([0.0, 0.0, go.geometry.halfLength])))
    return float(top[2])


def trace_points(assembly: Assembly, configurations: NDArray) -> NDArray:
    """Points (F, 3) [m] in ``B``: :data:`TRACE_LIFT` above the centre of the platform's top face
    in each configuration (F, nq)."""
    top = np.array([0.0, 0.0, platform_top(assembly) + TRACE_LIFT])
    return np.array([assembly.platform_placement(q).act(top) for q in configurations])


def violation_frame(fractions: NDArray, fraction: float) -> tuple[int, bool]:
    """``(k, inserted)``: the frame of a violation at ``fraction`` among samples at ``fractions`` (K,).

    The first sample within :data:`FRACTION_TOL` of ``fraction`` (``inserted`` False); else
    the index where a frame for it goes to keep the fractions sorted (``inserted`` True).
    """
    close = np.flatnonzero(np.abs(fractions - fraction) <= FRACTION_TOL)
    if close.size:
        return int(close[0]), False
    return int(np.searchsorted(fractions, fraction, side="right")), True


def _violation_configuration(
    asm: Assembly, maps: LegAffineMaps, pose: Any, options: PoseOptions
) -> NDArray:
    """Configuration (nq,) of the violation's pose: a :class:`Pose`, or (6,) [m, rad] read in ``options``."""
    if not isinstance(pose, Pose):
        v = finite_array("first_violation.pose", pose, (6,), "a Pose or (6,) [m, m, m, rad, rad, rad]")
        pose = Pose.from_array(v, convention=options.convention, pivot=options.pivot,
                               pivot_mode=options.pivot_mode)
    return configuration_of(asm, maps, pose)


def _title(check: PathCheckLike, names: Sequence[str]) -> str:
    v = check.first_violation
    if v is None:
        return f"path check: every one of {len(check.fractions)} poses reachable"
    reasons = "; ".join(str(r) for r in list(v.reasons)[:3])
    more = f" (+{len(v.reasons) - 3} more)" if len(v.reasons) > 3 else ""
    shown = f" [highlighted: {', '.join(names)}]" if names else ""
    at = f"{100 * float(v.fraction):.4g} %"
    return f"path check: first violation at {at} of the path: {reasons}{more}{shown}"


def preview_path(
    assembly: Assembly,
    maps: LegAffineMaps,
    check: PathCheckLike,
    *,
    scene: Scene | None = None,
    fps: float = 30.0,
    loop: bool = True,
    trace: bool = True,
    opacity: float = 1.0,
    collisions: bool = False,
    tol: float = CLOSURE_TOL,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
) -> Preview:
    """An animated preview of a checked path, its first violation highlighted (module docstring).

    Args:
        assembly: The robot's Pinocchio side.
        maps: The legs' affine maps (the platform from the joint values).
        check: The path check: ``.q`` (K, 3, 3) [m], ``.fractions`` (K,) in [0, 1], sorted,
            ``.first_violation`` (``None`` when the path is clear) with ``.fraction``,
            ``.pose`` (a :class:`Pose`, or (6,) [m, rad] read in ``options``) and ``.reasons``.
        scene: The scene drawn (the one the path was checked with).
        fps: Frames per second [1/s].
        loop: Repeat forever (else play once).
        trace: Draw the traced path and the violation's point.
        opacity: Opacity of the robot's bodies in [0, 1].
        collisions: Show the collision model instead of the visual model.
        tol: Largest rotule residual [m] accepted for the joint values.
        options: How to read a violation pose given as an array.

    Returns:
        A :class:`Preview` (``.title`` says the verdict); its highlight is
        ``preview.highlights`` (empty when the path is clear).

    Raises:
        ArgumentTypeError: ``check`` lacks ``q``, ``fractions`` or ``first_violation``.
        ShapeError, NonFiniteInputError: ``q`` not (K, 3, 3), ``fractions`` not (K,).
        InvalidInputError: fractions outside [0, 1] or not sorted.
    """
    for attr in ("q", "fractions", "first_violation"):
        if not hasattr(check, attr):
            raise ArgumentTypeError("check", check, f"a path check (with .q, .fractions, .first_violation); "
                                                    f"no attribute {attr!r}")
    trace = flag("trace", trace)
    q = finite_array("check.q", check.q, (None, 3, 3), "(K, 3, 3) [m]")
    K = len(q)
    f = finite_array("check.fractions", check.fractions, (None,), f"({K},)")
    if len(f) != K or K == 0:
        raise ShapeError("check.fractions", f"({K},), one per sample of check.q (at least one)", f.shape)
    if f.min() < 0.0 or f.max() > 1.0 or np.any(np.diff(f) < 0.0):
        raise InvalidInputError("check.fractions must be sorted and within [0, 1] (fractions of the path)")
    Q = trajectory_configurations(assembly, maps, q, tol)
    v = check.first_violation
    k: int | None = None
    if v is not None:
        fraction = float(v.fraction)
        k, inserted = violation_frame(f, fraction)
        if inserted:
            Q = np.insert(Q, k, _violation_configuration(assembly, maps, v.pose, options), axis=0)
    p = Preview(assembly, Q, fps=fps, loop=loop, collisions=collisions, opacity=opacity, scene=scene)
    names: tuple[str, ...] = ()
    if k is not None and v is not None:
        names = bodies.names_of_reasons(assembly, list(v.reasons), p.scene)
        p.highlight(k, names or None)
        names = p.highlights[k].names
    p.title = _title(check, names)
    if trace:
        pts = trace_points(assembly, Q)
        end = len(pts) if k is None else k + 1
        if end >= 2:
            p.add_path(pts[:end], colour=CLEAR_RGB, name="platform_path")
        if k is not None:
            if len(pts) - k >= 2:
                p.add_path(pts[k:], colour=VIOLATING_RGB, name="platform_path_violating")
            p.add_points(pts[k:k + 1], VIOLATING_RGB, size=MARK_SIZE, name="first_violation")
    return p


__all__ = [
    "CLEAR_RGB",
    "FRACTION_TOL",
    "MARK_SIZE",
    "TRACE_LIFT",
    "VIOLATING_RGB",
    "PathCheckLike",
    "PathViolationLike",
    "platform_top",
    "preview_path",
    "trace_points",
    "violation_frame",
]
