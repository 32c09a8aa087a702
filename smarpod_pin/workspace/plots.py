"""Plots of the workspace (matplotlib): 3-D views, slices, tilt maps; every function returns a Figure.

The figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot state):
show one in a notebook by leaving it as the cell's value, or save it with
``fig.savefig(path)``. Lengths are drawn in [mm], angles in [deg].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array
from ..exceptions import InvalidInputError
from ..pose import PoseOptions
from ..units import DEG, MM
from .polytope import AXIS_NAMES, ConstantOrientationWorkspace
from .ranges import AXES, SingleAxisRanges
from .reachability import BatchReachability, PoseEvaluator
from .sampling import WorkspaceSample
from .tilt import TiltMap

#: Display factors: SI value times these gives mm and deg.
_TO_MM = 1.0 / MM
_TO_DEG = 1.0 / DEG

#: Categories of :func:`reason_categories`, in drawing order.
CATEGORIES: tuple[str, ...] = ("reachable", "travel limit", "rotule tilt", "collision")
_COLOURS = ("#3a9e5c", "#d95f02", "#7570b3", "#e7298a")


def _scale(axis: int) -> tuple[float, str]:
    return (_TO_MM, "mm") if axis < 3 else (_TO_DEG, "deg")


def reason_categories(result: BatchReachability) -> NDArray:
    """First reason of each pose (N,) int: 0 reachable, 1 travel, 2 tilt, 3 collision (:data:`CATEGORIES`)."""
    lv = result.limit_violated
    cat = np.zeros(len(result), dtype=int)
    cat[result.colliding.any(axis=1)] = 3
    cat[lv[:, 18]] = 2
    cat[lv[:, :18].any(axis=1)] = 1
    return cat


def plot_polytope(
    ws: ConstantOrientationWorkspace, ax: Any = None, colour: str = "#3a7bd5", alpha: float = 0.35
) -> Figure:
    """3-D view of a constant-orientation workspace (its travel-limit polytope) [mm]."""
    fig, ax = _axes3d(ax)
    F = ws.facets * _TO_MM
    if len(F):
        ax.add_collection3d(Poly3DCollection(F, facecolor=colour, edgecolor="k", linewidth=0.2, alpha=alpha))
        V = ws.vertices * _TO_MM
        ax.scatter(*V.T, s=6, c="k")
        lo, hi = V.min(axis=0), V.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ang = ""
    if ws.angles is not None:
        ang = " at (rx, ry, rz) = (" + ", ".join(f"{a:.3g}" for a in ws.angles * _TO_DEG) + ") deg"
    ax.set_title(f"travel-limit workspace{ang}\nvolume {ws.volume * 1e9:.4g} mm^3, tilt ok: {ws.tilt_ok}")
    return fig


def plot_polytope_slices(
    ws: ConstantOrientationWorkspace, axis: int | str = "z", values: ArrayLike | None = None, n: int = 5
) -> Figure:
    """Sections of a constant-orientation workspace at ``t[axis] = value`` [m], overlaid [mm].

    Default: ``n`` values evenly inside the polytope's extent along ``axis``.
    """
    k = AXIS_NAMES.index(axis) if isinstance(axis, str) and axis in AXIS_NAMES else axis
    if k not in (0, 1, 2):
        raise InvalidInputError(f"axis must be 0, 1, 2 or one of {AXIS_NAMES}, got {axis!r}")
    if values is None:
        lo, hi = ws.axis_extents()[k]
        vals = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    else:
        vals = np.atleast_1d(finite_array("values", values, (None,), "(K,) [m]"))
    others = [i for i in range(3) if i != k]
    fig = Figure(figsize=(5.5, 5))
    ax = fig.add_subplot()
    cmap = ListedColormap(["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02"])
    for j, v in enumerate(vals):
        poly = ws.slice(k, float(v))
        if len(poly):
            ax.add_patch(Polygon(poly * _TO_MM, closed=True, fill=False, edgecolor=cmap(j % 6),
                                 label=f"{AXIS_NAMES[k]} = {v * _TO_MM:.3f} mm"))
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel(f"{AXIS_NAMES[others[0]]} [mm]")
    ax.set_ylabel(f"{AXIS_NAMES[others[1]]} [mm]")
    ax.legend(fontsize="small")
    ax.set_title("sections of the travel-limit workspace")
    return fig


def plot_samples(sample: WorkspaceSample, dims: tuple[int, int, int] | None = None, max_points: int = 20000,
                 show_excluded: bool = False) -> Figure:
    """3-D scatter of the samples of a sampled workspace, coloured by first reason.

    Args:
        sample: An orientation or 6-D sample.
        dims: Three pose coordinates to draw (0..5 = x, y, z, rx, ry, rz); default the
            angles.
        max_points: Draw at most this many (evenly thinned).
        show_excluded: Also draw the excluded samples (coloured by reason).
    """
    d = (3, 4, 5) if dims is None else tuple(dims)
    if len(d) != 3 or any(not 0 <= i < 6 for i in d):
        raise InvalidInputError(f"dims must be three pose coordinates in 0..5, got {dims!r}")
    fig, ax = _axes3d(None)
    cat = reason_categories(sample.result)
    keep = np.ones(len(cat), dtype=bool) if show_excluded else cat == 0
    idx = np.flatnonzero(keep)
    if len(idx) > max_points:
        idx = idx[:: math.ceil(len(idx) / max_points)]
    P = sample.poses[idx]
    for c, name in enumerate(CATEGORIES):
        sel = cat[idx] == c
        if sel.any():
            xyz = [P[sel, i] * _scale(i)[0] for i in d]
            ax.scatter(*xyz, s=2, c=_COLOURS[c], label=name, alpha=0.6 if c else 0.8)
    ax.set_xlabel(f"{AXES[d[0]]} [{_scale(d[0])[1]}]")
    ax.set_ylabel(f"{AXES[d[1]]} [{_scale(d[1])[1]}]")
    ax.set_zlabel(f"{AXES[d[2]]} [{_scale(d[2])[1]}]")
    ax.legend(fontsize="small", markerscale=4)
    v = sample.volume
    ax.set_title(f"{sample.kind} workspace ({sample.method}, n = {len(cat)})\n"
                 f"volume {v.value:.4g} +- {v.error:.2g} {v.unit}")
    return fig


def plot_reason_map(
    evaluator: PoseEvaluator,
    base_pose: ArrayLike = (0, 0, 0, 0, 0, 0),
    axes: tuple[int | str, int | str] = ("x", "z"),
    ranges: ArrayLike | None = None,
    n: int = 121,
    collisions: str = "all",
    convention: str = "thesis",
) -> Figure:
    """A planar slice of the 6-D workspace through ``base_pose`` (6,) [m, rad], coloured by reason.

    Args:
        evaluator: The robot's pose evaluator (``robot.pose_evaluator``).
        base_pose: The pose whose two coordinates ``axes`` are swept.
        axes: The two swept coordinates (names or 0..5).
        ranges: Their ranges (2, 2) [m or rad]; default +-8 mm or +-30 deg.
        n: Grid points per axis.
        collisions: As :meth:`~smarpod_pin.robot.SmarPod.reachable_batch`.
        convention: Orientation convention.
    """
    base = finite_array("base_pose", base_pose, (6,), "(6,) [m, m, m, rad, rad, rad]")
    ij = [AXES.index(a) if isinstance(a, str) and a in AXES else a for a in axes]
    if len(ij) != 2 or any(not isinstance(i, int) or not 0 <= i < 6 for i in ij) or ij[0] == ij[1]:
        raise InvalidInputError(f"axes must be two different pose coordinates, got {axes!r}")
    default = [(-8e-3, 8e-3) if i < 3 else (-math.radians(30), math.radians(30)) for i in ij]
    rg = finite_array("ranges", default if ranges is None else ranges, (2, 2), "(2, 2)")
    u = np.linspace(rg[0, 0], rg[0, 1], n)
    v = np.linspace(rg[1, 0], rg[1, 1], n)
    U, V = np.meshgrid(u, v, indexing="xy")
    P = np.tile(base, (U.size, 1))
    P[:, ij[0]] = U.ravel()
    P[:, ij[1]] = V.ravel()
    result = evaluator.evaluate(P, PoseOptions.make(convention), collisions=collisions)
    cat = reason_categories(result).reshape(U.shape)
    fig = Figure(figsize=(6, 5))
    ax = fig.add_subplot()
    (s0, n0), (s1, n1) = _scale(ij[0]), _scale(ij[1])
    ax.imshow(cat, origin="lower", cmap=ListedColormap(_COLOURS), vmin=-0.5, vmax=3.5,
              extent=(u[0] * s0, u[-1] * s0, v[0] * s1, v[-1] * s1), aspect="auto", interpolation="nearest")
    ax.set_xlabel(f"{AXES[ij[0]]} [{n0}]")
    ax.set_ylabel(f"{AXES[ij[1]]} [{n1}]")
    ax.legend(handles=[Patch(color=c, label=lab) for c, lab in zip(_COLOURS, CATEGORIES)], fontsize="small")
    ax.set_title(f"workspace slice through {np.round(base, 6).tolist()} (first reason)")
    return fig


def plot_single_axis_ranges(ranges: SingleAxisRanges) -> Figure:
    """Bars of the model's single-axis ranges beside the datasheet's [mm, deg]."""
    fig = Figure(figsize=(8, 4))
    axs = fig.subplots(1, 2)
    for ax, rows, unit in ((axs[0], ranges.rows[:3], "mm"), (axs[1], ranges.rows[3:], "deg")):
        f = _TO_MM if unit == "mm" else _TO_DEG
        for j, r in enumerate(rows):
            for off, (lo, hi), c, lab in (
                (-0.25, r.datasheet, "#999999", "datasheet"),
                (0.0, r.travel, "#d95f02", "travel + tilt"),
                (0.25, r.reachable, "#3a9e5c", "reachable"),
            ):
                ax.barh(j + off, (hi - lo) * f, left=lo * f, height=0.22, color=c,
                        label=lab if j == 0 else None)
        ax.set_yticks(range(len(rows)), [r.axis for r in rows])
        ax.set_xlabel(f"[{unit}]")
        ax.axvline(0.0, color="k", linewidth=0.5)
    axs[0].legend(fontsize="small")
    fig.suptitle("single-axis ranges from home")
    return fig


#: What ends a tilt range (:func:`plot_tilt_map`'s marker colours), in order of precedence.
TILT_LIMITS: tuple[str, ...] = ("travel limit", "rotule tilt", "collision", "clearance", "singularity",
                                "scan bound")
_TILT_COLOURS = ("#d95f02", "#7570b3", "#e7298a", "#e6ab02", "#000000", "#999999")


def tilt_limit_category(reasons: tuple[Any, ...]) -> int:
    """Index in :data:`TILT_LIMITS` of what ends a tilt range (its first reason's kind; none: scan bound)."""
    from ..exceptions import LimitViolation
    from .collisions import Collision
    from .paths import SingularityCrossing
    from .reachability import ClearanceViolation

    for r in reasons:
        if isinstance(r, LimitViolation):
            return 1 if r.joint == "rotule_tilt" else 0
        if isinstance(r, Collision):
            return 2
        if isinstance(r, ClearanceViolation):
            return 3
        if isinstance(r, SingularityCrossing):
            return 4
    return 5


def plot_tilt_map(tilt_map: TiltMap, ax: Any = None) -> Figure:
    """Polar plot of a tilt map: the largest tilt [deg] about each horizontal axis direction.

    A positive rotation about the axis :math:`(\\cos a, \\sin a, 0)` is drawn at polar angle
    ``a``, a negative one (a positive rotation about the opposite axis) at ``a + 180 deg``, each
    at the radius of its bound [deg]; the markers' colours say what ends the range
    (:data:`TILT_LIMITS`). Save it with :func:`smarpod_pin.atomic.save_figure`.

    Args:
        tilt_map: A :class:`~smarpod_pin.workspace.tilt.TiltMap` (``robot.tilt_map(...)``).
        ax: A polar matplotlib axes to draw in (default: a new figure's).
    """
    if not isinstance(tilt_map, TiltMap):
        from ..exceptions import ArgumentTypeError

        raise ArgumentTypeError("tilt_map", tilt_map, "a smarpod_pin.workspace.TiltMap (robot.tilt_map)")
    if ax is None:
        fig = Figure(figsize=(6.5, 7.0))
        ax = fig.add_subplot(projection="polar")
        fig.subplots_adjust(top=0.86, bottom=0.2)
    else:
        fig = ax.figure
    az = np.asarray(tilt_map.azimuths, dtype=float)
    for side, sign, offset, style in (("upper", 1.0, 0.0, "-"), ("lower", -1.0, math.pi, "--")):
        theta = np.mod(az + offset, 2.0 * math.pi)
        radius = sign * getattr(tilt_map, side) * _TO_DEG
        order = np.argsort(theta, kind="stable")
        t, r = theta[order], radius[order]
        if len(t) > 2:  # closed when the azimuths go round
            t, r = np.r_[t, t[0] + 2.0 * math.pi], np.r_[r, r[0]]
        label = "positive rotation (at a)" if sign > 0 else "negative rotation (at a + 180 deg)"
        ax.plot(t, r, style, color="#1b5e9e" if sign > 0 else "#3a9e5c", linewidth=1.2, label=label)
        k = 0 if sign < 0 else 1
        cats = np.array([tilt_limit_category(rg.limited_by[k]) for rg in tilt_map.ranges], dtype=int)
        colours = [_TILT_COLOURS[c] for c in cats] if len(cats) else []
        ax.scatter(theta, radius, s=14, c=colours, zorder=3)
    present = sorted({tilt_limit_category(rg.limited_by[k]) for rg in tilt_map.ranges for k in (0, 1)})
    handles = [Patch(color=_TILT_COLOURS[c], label=f"limited by: {TILT_LIMITS[c]}") for c in present]
    ax.legend(handles=[*ax.get_legend_handles_labels()[0], *handles], fontsize="small",
              loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2)
    ax.set_rlabel_position(90.0)
    c = np.asarray(tilt_map.pivot, dtype=float) * _TO_MM
    ax.set_title(f"tilt map, pivot ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) mm\n"
                 "angle: azimuth of the tilt axis [deg]; radius: largest tilt [deg]",
                 fontsize="medium", pad=18)
    return fig


def _axes3d(ax: Any) -> tuple[Figure, Any]:
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=(6, 5.5))
    return fig, fig.add_subplot(projection="3d")
