r"""The thesis the project grew from: its two inverse models, its tables, its measurements.

Source: the thesis *Modeling and experimental validation of a parallel microrobot for
biomanipulation* (experiments made at ISIR), chapters 2-4 and appendix A.

- **SA-IGM** (simulation-aided IGM, chapter 3): for a translation :math:`d`,

  .. math::
     q_A &= [d_x \cos\delta + d_y \sin\delta + d_z \cot\alpha,\; d_x \sin\delta - d_y \cos\delta,\;
     d_z / \sin\alpha] \\
     q_B &= [-d_x \cos\delta + d_y \sin\delta + d_z \cot\alpha,\; d_x \sin\delta + d_y \cos\delta,\;
     d_z / \sin\alpha] \\
     q_C &= [-d_y + d_z \cot\alpha,\; d_x,\; d_z / \sin\alpha]

  and for rotations the same formulas with each rotule's own displacement
  :math:`d_i = R v_i - v_i` (Table 3.1). Thesis signs: its leg C tangential is ours
  negated (:func:`to_thesis_signs`).
- **A-IGM** (analytical IGM, chapter 2 and appendix A): every leg is modelled in a local
  frame *parallel to the global one* with the chain
  :math:`x = q_t,\ y = q_r + c + q_p \cos\alpha,\ z = a - q_p \sin\alpha` and origins
  :math:`o_A = (l\cos\delta, l\sin\delta, 0)`, :math:`o_B = (-l\cos\delta, l\sin\delta, 0)`,
  :math:`o_C = (0, -l, 0)`; the nine joint values then solve a linear system. The thesis
  gives no numbers for :math:`l, c, a`; :func:`a_igm` takes them as arguments (defaults
  from our model: :math:`l` the leg-mount radius, :math:`c, a` making leg C zero at home).
  Because legs A and B are not parallel to the global frame, the system puts their
  rotules' offsets :math:`(e - l)\cos\delta` and :math:`(e - l)(1 + \sin\delta)` into the
  joint values even at home: beyond the +-6 mm travel for any mount radius
  :math:`l > e + 6.9` mm. That is our reading of the thesis' finding that the A-IGM's
  joint values "exceed positioner's stroke" while its rotule positions are right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .pose import Pose
from .robot import SmarPod
from .units import MM


@dataclass(frozen=True)
class ThesisTable:
    """A table of the thesis: values in mm (magnitudes unless stated), with its caption."""

    caption: str
    rows: tuple[str, ...]
    columns: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]


TABLE_4_3 = ThesisTable(
    "Table 4.3: model's joint values for a translation z = -2 mm (magnitudes)",
    ("A", "B", "C"), ("radial", "tangential", "passive"),
    ((3.464, 0.0, 4.0), (3.464, 0.0, 4.0), (3.464, 0.0, 4.0)),
)
TABLE_4_4 = ThesisTable(
    "Table 4.4: model's joint values for a rotation rz = 3 deg",
    ("A", "B", "C"), ("radial", "tangential", "passive"),
    ((-0.0187, -0.836, 0.0), (-0.025, -0.835, 0.0), (-0.022, 0.841, 0.0)),
)
TABLE_4_5 = ThesisTable(
    "Table 4.5: mean radial step for a -1 mm z translation, SA-IGM vs SmarPod",
    ("A", "B", "C"), ("SA-IGM", "SmarPod"),
    ((1.732, 1.6), (1.732, 1.732), (1.732, 1.723)),
)
TABLE_4_6 = ThesisTable(
    "Table 4.6: total radial displacement for z = -2 mm, SA-IGM vs SmarPod (interferometer, mean of 3)",
    ("q1 (A radial)", "q4 (B radial)", "q7 (C radial)"), ("SA-IGM", "SmarPod"),
    ((3.464, 3.2012), (3.464, 3.44), (3.464, 3.44)),
)
TABLE_4_7 = ThesisTable(
    "Table 4.7: mean tangential step for a 1 deg rotation about z, SA-IGM vs SmarPod",
    ("A", "B"), ("SA-IGM", "SmarPod"),
    ((0.2787, 0.314), (0.2787, 0.305)),
)
TABLE_4_8 = ThesisTable(
    "Table 4.8: total tangential displacement for rz = 3 deg, SA-IGM vs SmarPod (interferometer)",
    ("q2 (A tangential)", "q5 (B tangential)"), ("SA-IGM", "SmarPod"),
    ((0.8358, 0.9159), (0.8358, 0.8812)),
)
TABLE_4_9_UM = ThesisTable(
    "Table 4.9: errors between SA-IGM and the experiments [um]",
    ("q1", "q4", "q7", "q2", "q5"), ("error [um]",),
    ((263.0,), (24.0,), (20.0,), (80.0,), (54.0,)),
)


def to_thesis_signs(q: NDArray) -> NDArray:
    """Joint values (3, 3) in the thesis' signs: its leg C tangential is ours negated (q8)."""
    out = np.array(q, dtype=float)
    out[..., 2, 1] = -out[..., 2, 1]
    return out


def sa_igm_translation(
    d: NDArray, delta: float = math.radians(30.0), alpha: float = math.radians(30.0)
) -> NDArray:
    """The thesis' SA-IGM for one displacement ``d`` (3,) [m] of every rotule; thesis signs, (3, 3) [m]."""
    dx, dy, dz = (float(v) for v in d)
    cot, inv_s = 1.0 / math.tan(alpha), 1.0 / math.sin(alpha)
    cd, sd = math.cos(delta), math.sin(delta)
    return np.array([
        [dx * cd + dy * sd + dz * cot, dx * sd - dy * cd, dz * inv_s],
        [-dx * cd + dy * sd + dz * cot, dx * sd + dy * cd, dz * inv_s],
        [-dy + dz * cot, dx, dz * inv_s],
    ])


def sa_igm(robot: SmarPod, pose: Pose) -> NDArray:
    """The thesis' SA-IGM at ``pose`` (Table 3.1: each leg takes its own rotule's displacement).

    Returns joint values (3, 3) [m] in *our* signs, for comparison with :meth:`SmarPod.igm`.
    """
    d = robot.rotule_points(pose) - robot.maps.v
    q = np.array([sa_igm_translation(d[i])[i] for i in range(3)])
    return to_thesis_signs(q)


def leg_mount_radius(robot: SmarPod) -> float:
    """Horizontal distance of leg C's mount (leg frame origin) from ``O`` [m].

    The mount frame hangs on the universe joint, so its placement is already its place in ``B``.
    """
    mount = robot.model.frames[robot.assembly.legs[2].mount_frame_id]
    return float(np.linalg.norm(mount.placement.translation[:2]))


def a_igm(
    robot: SmarPod,
    pose: Pose,
    radius: float | None = None,
    c: float | None = None,
    a: float | None = None,
    delta: float = math.radians(30.0),
    alpha: float = math.radians(30.0),
) -> NDArray:
    """The thesis' A-IGM (appendix A), reconstructed: joint values (3, 3) [m] in thesis signs.

    Each rotule ``p`` (global frame, at ``pose``) is written in its leg's local frame
    (parallel to the global one, origin ``o_i``) and the chain
    ``x = q_t, y = q_r + c + q_p cos(alpha), z = a - q_p sin(alpha)`` is solved for ``q``.

    Args:
        robot: Supplies the rotule positions (which the thesis found right).
        radius: Radius ``l`` of the local origins [m] (default: our leg-mount radius).
        c, a: The chain's offsets [m] (default: those making leg C zero at home).
    """
    r = leg_mount_radius(robot) if radius is None else radius
    o = np.array([[r * math.cos(delta), r * math.sin(delta), 0.0],
                  [-r * math.cos(delta), r * math.sin(delta), 0.0],
                  [0.0, -r, 0.0]])
    home_c = robot.maps.v[2] - o[2]
    c = float(home_c[1]) if c is None else c
    a = float(home_c[2]) if a is None else a
    pL = robot.rotule_points(pose) - o
    qt = pL[:, 0]
    qp = (a - pL[:, 2]) / math.sin(alpha)
    qr = pL[:, 1] - c - qp * math.cos(alpha)
    return np.stack([qr, qt, qp], axis=1)


def interferometer_comparison(robot: SmarPod) -> dict[str, tuple[float, float, float]]:
    """Model vs interferometer (Tables 4.6 and 4.8): ``{joint: (model, measured, model - measured)}`` [mm].

    The protocol: z = -2 mm, then rz = 3 deg about ``E``; magnitudes as the thesis reports them.
    """
    qz = robot.igm(Pose.from_mm_deg(z=-2.0)) / MM
    qr = (robot.igm(Pose.from_mm_deg(z=-2.0, rz=3.0)) - robot.igm(Pose.from_mm_deg(z=-2.0))) / MM
    model = {
        "q1 (A radial)": abs(qz[0, 0]),
        "q4 (B radial)": abs(qz[1, 0]),
        "q7 (C radial)": abs(qz[2, 0]),
        "q2 (A tangential)": abs(qr[0, 1]),
        "q5 (B tangential)": abs(qr[1, 1]),
    }
    measured = {r: v[1] for r, v in zip(TABLE_4_6.rows + TABLE_4_8.rows, TABLE_4_6.values + TABLE_4_8.values)}
    return {k: (model[k], measured[k], model[k] - measured[k]) for k in model}


def plot_interferometer_comparison(robot: SmarPod):  # -> matplotlib.figure.Figure
    """Bar chart of :func:`interferometer_comparison`: model vs measured, and their difference [um]."""
    import matplotlib.pyplot as plt

    cmp = interferometer_comparison(robot)
    names = list(cmp)
    model = np.array([cmp[n][0] for n in names])
    meas = np.array([cmp[n][1] for n in names])
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    x = np.arange(len(names))
    ax0.bar(x - 0.2, model, 0.4, label="model (nominal geometry)")
    ax0.bar(x + 0.2, meas, 0.4, label="interferometer (thesis)")
    ax0.set_xticks(x, names, rotation=30, ha="right")
    ax0.set_ylabel("|joint displacement| [mm]")
    ax0.legend(fontsize=8)
    ax1.bar(x, (model - meas) * 1e3, color="tab:red")
    ax1.set_xticks(x, names, rotation=30, ha="right")
    ax1.set_ylabel("model - measured [um]")
    ax1.axhline(0, color="k", lw=0.5)
    fig.suptitle("Thesis protocol: z = -2 mm (radial), then rz = 3 deg (tangential)")
    return fig
