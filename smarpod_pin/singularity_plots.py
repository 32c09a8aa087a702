"""Figures of the singularity analysis: the search's singular orientations and measure maps.

Above the :class:`~smarpod_pin.robot.SmarPod` facade: :func:`measure_map` takes a robot
and evaluates :meth:`SmarPod.singularity_measures
<smarpod_pin.robot.SmarPod.singularity_measures>` on a grid; the plots return
:class:`matplotlib.figure.Figure` objects (no pyplot state).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from .robot import SmarPod
from .singularity import SingularitySearch


def plot_search(search: SingularitySearch, max_points: int = 4000) -> Figure:
    """Figure of the singular orientations found, in datasheet half-range units.

    Three projections (rx-ry, rx-rz, ry-rz) of the poses' angles divided by the datasheet
    half ranges, coloured by their scale :math:`s^\\star`; the datasheet box is the unit
    square, the nearest pose a star.
    """
    fig = Figure(figsize=(12.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    U = search.poses[:max_points, 3:] / search.half_ranges[3:]
    names = ("rx", "ry", "rz")
    sc = None
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        sc = ax.scatter(U[:, i], U[:, j], c=search.pose_scale[:max_points], s=4, cmap="viridis")
        ax.plot([-1, 1, 1, -1, -1], [-1, -1, 1, 1, -1], "r-", lw=1.5, label="datasheet box")
        if search.found:
            ax.plot(U[0, i], U[0, j], "r*", ms=14, label=f"nearest, s* = {search.margin:.2f}")
        ax.set_xlabel(f"{names[i]} / half range")
        ax.set_ylabel(f"{names[j]} / half range")
        ax.set_aspect("equal")
    axes[0].legend(loc="upper right", fontsize=8)
    if sc is not None:
        fig.colorbar(sc, ax=list(axes), label="s* (datasheet box units)")
    fig.suptitle(f"Type II singular orientations found ({search.poses.shape[0]} poses, {search.convention})")
    return fig


def measure_map(
    robot: SmarPod,
    axes: tuple[str, str] = ("rx", "rz"),
    extent: float = 3.0,
    n: int = 121,
    fixed: ArrayLike = (0.0, 0.0, 0.0),
    convention: str = "thesis",
) -> tuple[NDArray, NDArray, NDArray]:
    """Type II measure :math:`\\sigma_{min}(A_L)` on a grid of two angles, vectorised.

    Args:
        robot: The robot.
        axes: The two angles swept (``"rx"``, ``"ry"``, ``"rz"``).
        extent: Half width of the grid in datasheet half ranges (1 = the datasheet box).
        n: Grid points per axis.
        fixed: Values (3,) [rad] of the angles not swept (the swept ones are ignored).
        convention: Angle convention.

    Returns:
        ``(u, w, sigma)``: the two angle axes (n,) [rad] and the measure (n, n) [-], ``sigma[j, i]``
        at ``(u[i], w[j])``.
    """
    names = ("rx", "ry", "rz")
    i, j = (names.index(a) for a in axes)
    half = robot.datasheet_half_ranges[3:]
    u = np.linspace(-extent, extent, n) * half[i]
    w = np.linspace(-extent, extent, n) * half[j]
    U, W = np.meshgrid(u, w)
    P = np.zeros((U.size, 6))
    P[:, 3:] = np.asarray(fixed, dtype=float)
    P[:, 3 + i] = U.ravel()
    P[:, 3 + j] = W.ravel()
    m = robot.singularity_measures(P, convention=convention)
    return u, w, m.parallel.reshape(n, n)


def plot_measure_map(robot: SmarPod, axes: tuple[str, str] = ("rx", "rz"), **kwargs: Any) -> Figure:
    """Figure of :func:`measure_map` [deg], with the datasheet box and the singular curve."""
    u, w, sigma = measure_map(robot, axes, **kwargs)
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.subplots()
    im = ax.pcolormesh(np.degrees(u), np.degrees(w), sigma, cmap="magma", shading="auto")
    ax.contour(np.degrees(u), np.degrees(w), sigma, levels=[0.02], colors="cyan", linewidths=1.5)
    names = ("rx", "ry", "rz")
    hi, hj = (np.degrees(robot.datasheet_half_ranges[3 + names.index(a)]) for a in axes)
    ax.plot([-hi, hi, hi, -hi, -hi], [-hj, -hj, hj, hj, -hj], "w--", lw=1.5, label="datasheet box")
    ax.set_xlabel(f"{axes[0]} [deg]")
    ax.set_ylabel(f"{axes[1]} [deg]")
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(im, ax=ax, label="type II measure sigma_min(A_L) [-] (cyan: 0.02)")
    ax.set_title("Distance to parallel singularity")
    return fig
