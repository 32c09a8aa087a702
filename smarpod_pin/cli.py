"""Command line ``smarpod-pin``: every unit is in the flag or field name.

Poses are given as ``--x-mm --y-mm --z-mm --rx-deg --ry-deg --rz-deg`` (each default 0),
actuator values as ``--q-mm`` with six numbers (A radial, A tangential, B radial,
B tangential, C radial, C tangential). ``--json`` prints machine-readable output.
Errors print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import __version__
from .dgm import DGMResult
from .exceptions import LimitViolation, SmarPodError
from .pose import Pose
from .robot import SmarPod
from .units import DEG, MM

JOINT_NAMES = ("radial", "tangential", "passive")

#: The thesis' experimental protocol (section 4.2): two -1 mm steps along z, then three 1 deg steps about z.
PROTOCOL_MM_DEG: tuple[tuple[str, tuple[float, float, float, float, float, float]], ...] = (
    ("home", (0, 0, 0, 0, 0, 0)),
    ("z -1 mm", (0, 0, -1, 0, 0, 0)),
    ("z -1 mm", (0, 0, -2, 0, 0, 0)),
    ("rz +1 deg", (0, 0, -2, 0, 0, 1)),
    ("rz +1 deg", (0, 0, -2, 0, 0, 2)),
    ("rz +1 deg", (0, 0, -2, 0, 0, 3)),
)


def _robot(args: argparse.Namespace) -> SmarPod:
    if args.geometry is None:
        return SmarPod.nominal()
    return SmarPod.from_files(args.geometry, args.urdf)


def _add_pose_flags(p: argparse.ArgumentParser) -> None:
    for name in ("x", "y", "z"):
        p.add_argument(f"--{name}-mm", type=float, default=0.0, help=f"{name} translation [mm] (default 0)")
    for name in ("rx", "ry", "rz"):
        p.add_argument(f"--{name}-deg", type=float, default=0.0, help=f"{name} angle [deg] (default 0)")
    p.add_argument(
        "--convention", default="thesis", help="orientation: thesis (R = Rx Ry Rz) or smaract (R = Rz Ry Rx)"
    )
    p.add_argument("--pivot-mm", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="pivot in the base frame at home [mm] (default: platform centre E)")
    p.add_argument("--pivot-mode", default="relative", help="relative (moves with the platform) or fixed")


def _pose(args: argparse.Namespace) -> Pose:
    return Pose.from_mm_deg(
        args.x_mm, args.y_mm, args.z_mm, args.rx_deg, args.ry_deg, args.rz_deg,
        convention=args.convention, pivot_mm=args.pivot_mm, pivot_mode=args.pivot_mode,
    )


def _format_q(q_mm: np.ndarray, legs: Sequence[str]) -> list[str]:
    lines = [f"{'leg':<4}" + "".join(f"{j + ' [mm]':>18}" for j in JOINT_NAMES)]
    for leg, row in zip(legs, q_mm):
        lines.append(f"{leg:<4}" + "".join(f"{v:>18.4f}" for v in row))
    return lines


def _travel_used(robot: SmarPod, q: np.ndarray) -> np.ndarray:
    """Fraction of the one-sided travel used by each joint (|q| / limit on its side)."""
    lim = np.where(q < 0, -robot.limits.lower, robot.limits.upper)
    return np.abs(q) / lim


def cmd_demo(args: argparse.Namespace) -> int:
    robot = _robot(args)
    steps = []
    for label, mm_deg in PROTOCOL_MM_DEG:
        pose = Pose.from_mm_deg(*mm_deg)
        q = robot.igm(pose)
        steps.append({
            "step": label,
            "pose_mm_deg": list(mm_deg),
            "q_mm": (q / MM).tolist(),
            "travel_used_percent": (100 * _travel_used(robot, q)).tolist(),
            "violations": [str(v) for v in robot.check_limits(q, pose)],
        })
    if args.json:
        print(json.dumps({"robot": robot.geometry.name, "protocol": steps}, indent=2))
        return 0
    print(f"smarpod-pin {__version__} - {robot.geometry.name}")
    print("Thesis protocol (section 4.2): two -1 mm z translations, then three 1 deg rotations about z.")
    print("Joint values from the closed-form IGM, displacements from home; travel used in % of the")
    print("one-sided travel (actuators +-6 mm, passive slides +-10 mm).\n")
    for k, s in enumerate(steps):
        x, y, z, rx, ry, rz = s["pose_mm_deg"]
        print(f"step {k}: {s['step']:<10} pose x={x:g} y={y:g} z={z:g} mm, rx={rx:g} ry={ry:g} rz={rz:g} deg")
        q_mm = np.array(s["q_mm"])
        used = np.array(s["travel_used_percent"])
        lines = _format_q(q_mm, robot.leg_names)
        print("  " + lines[0] + f"{'max travel used':>18}")
        for line, u in zip(lines[1:], used):
            print("  " + line + f"{u.max():>17.1f}%")
        if s["violations"]:
            print("  limits violated: " + "; ".join(s["violations"]))
        print()
    return 0


def cmd_igm(args: argparse.Namespace) -> int:
    robot = _robot(args)
    pose = _pose(args)
    q = robot.igm(pose, strict=args.strict)
    viol = robot.check_limits(q, pose)
    if args.json:
        print(json.dumps({
            "pose_mm_deg": pose.to_mm_deg().tolist(),
            "legs": list(robot.leg_names),
            "joints": list(JOINT_NAMES),
            "q_mm": (q / MM).tolist(),
            "violations": [str(v) for v in viol],
        }))
        return 0
    print("\n".join(_format_q(q / MM, robot.leg_names)))
    for v in viol:
        print(f"limit violated: {v}")
    return 0


def _q_active(args: argparse.Namespace) -> np.ndarray:
    return np.asarray(args.q_mm, dtype=float).reshape(3, 2) * MM


def cmd_preview(args: argparse.Namespace) -> int:
    robot = _robot(args)
    target = _q_active(args) if args.q_mm is not None else _pose(args)
    preview = robot.preview(target, collisions=args.collisions)
    path = preview.save_html(args.out)
    if args.json:
        print(json.dumps({"html": str(path), "bytes": path.stat().st_size}))
    else:
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser")
    return 0


def _reason_json(reason: object) -> dict:
    if isinstance(reason, LimitViolation):
        return {"kind": "limit", "leg": reason.leg, "joint": reason.joint, "value": reason.value,
                "limit": reason.limit, "side": reason.side, "unit": reason.unit, "text": str(reason)}
    return {"kind": "collision", "text": str(reason)}


def _dgm_json(res: DGMResult) -> dict:
    return {
        "pose_mm_deg": res.pose.to_mm_deg().tolist(),
        "q_mm": (res.q / MM).tolist(),
        "mode": res.mode,
        "feasible": res.feasible,
        "residual_m": res.residual,
        "iterations": res.iterations,
        "violations": [str(v) for v in res.violations],
    }


def cmd_dgm(args: argparse.Namespace) -> int:
    robot = _robot(args)
    q_active = _q_active(args)
    results = robot.dgm_all(q_active, convention=args.convention) if args.all else [
        robot.dgm(q_active, convention=args.convention)
    ]
    rows = [_dgm_json(r) for r in results]
    if args.json:
        print(json.dumps({"q_active_mm": args.q_mm, "solutions": rows} if args.all else rows[0]))
        return 0
    for row in rows:
        x, y, z, rx, ry, rz = row["pose_mm_deg"]
        state = "inside every limit" if row["feasible"] else "OUTSIDE limits: " + "; ".join(row["violations"])
        print(f"mode {row['mode']}: x={x:+.6f} y={y:+.6f} z={z:+.6f} mm, "
              f"rx={rx:+.6f} ry={ry:+.6f} rz={rz:+.6f} deg ({args.convention}); {state}")
        print("  passive [mm]: " + " ".join(f"{leg}={v:+.6f}" for leg, v in
                                           zip(robot.leg_names, np.array(row["q_mm"])[:, 2])))
        print(f"  closure residual {row['residual_m']:.1e} m after {row['iterations']} Newton iterations")
    return 0


def cmd_reachable(args: argparse.Namespace) -> int:
    robot = _robot(args)
    pose = _pose(args)
    res = robot.reachable(pose, collisions="none" if args.no_collisions else "all")
    if args.json:
        print(json.dumps({"pose_mm_deg": pose.to_mm_deg().tolist(), "reachable": bool(res.ok),
                          "reasons": [_reason_json(r) for r in res.reasons]}))
    else:
        print("reachable" if res.ok else "not reachable")
        for r in res.reasons:
            print(f"  {r}")
    return 0 if res.ok or not args.strict else 1


def cmd_workspace(args: argparse.Namespace) -> int:
    robot = _robot(args)
    ws = robot.constant_orientation_workspace(
        args.rx_deg * DEG, args.ry_deg * DEG, args.rz_deg * DEG, convention=args.convention
    )
    ext = ws.axis_extents() / MM
    out = {
        "angles_deg": [args.rx_deg, args.ry_deg, args.rz_deg],
        "volume_mm3": ws.volume / MM**3,
        "extent_mm": {k: list(v) for k, v in zip("xyz", ext.tolist())},
        "vertices_mm": (ws.vertices / MM).tolist(),
        "rotule_tilt_ok": bool(ws.tilt_ok),
    }
    if args.ranges:
        rows = robot.single_axis_ranges().rows
        scale = [1 / MM] * 3 + [1 / DEG] * 3
        out["single_axis_ranges"] = {
            r.axis: {"datasheet": [v * f for v in r.datasheet], "reachable": [v * f for v in r.reachable],
                     "unit": "mm" if k < 3 else "deg", "inside": bool(r.datasheet_reachable)}
            for k, (r, f) in enumerate(zip(rows, scale))
        }
    if args.plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        from .workspace.plots import plot_polytope

        plot_polytope(ws).savefig(args.plot, dpi=120)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"constant-orientation workspace at rx={args.rx_deg:g} ry={args.ry_deg:g} rz={args.rz_deg:g} deg "
          f"({args.convention}): travel-limit polytope of {len(out['vertices_mm'])} vertices")
    tilt = "within" if ws.tilt_ok else "BEYOND"
    print(f"  volume {out['volume_mm3']:.3f} mm^3; rotule tilt {tilt} its limit")
    for k, (lo, hi) in out["extent_mm"].items():
        print(f"  {k}: {lo:+.4f} .. {hi:+.4f} mm")
    if args.ranges:
        print(robot.single_axis_ranges().table())
    if args.plot is not None:
        print(f"  plot written to {args.plot}")
    return 0


class _Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="smarpod-pin", description="SmarAct SmarPod kinematics on Pinocchio."
    )
    parser.add_argument("--version", action="version", version=f"smarpod-pin {__version__}")
    parser.add_argument(
        "--geometry", type=Path, default=None, help="geometry TOML file (default: nominal SmarPod 115.25)"
    )
    parser.add_argument("--urdf", type=Path, default=None, help="one-leg URDF (default: the packaged one)")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="joint values along the thesis' experimental protocol")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("igm", help="inverse geometric model: pose -> nine joint values [mm]")
    _add_pose_flags(p)
    p.add_argument("--strict", action="store_true", help="fail if a limit is violated")
    p.add_argument("--json", action="store_true", help="JSON output (key q_mm: 3 x 3 values)")
    p.set_defaults(func=cmd_igm)

    p = sub.add_parser("dgm", help="direct geometric model: six actuator values [mm] -> pose")
    _add_q_flag(p, required=True)
    p.add_argument("--all", action="store_true", help="every real assembly mode, not only the robot's")
    p.add_argument("--convention", default="thesis", help="orientation printed: thesis or smaract")
    p.add_argument("--json", action="store_true", help="JSON output (pose_mm_deg, q_mm, mode, feasible...)")
    p.set_defaults(func=cmd_dgm)

    p = sub.add_parser("reachable", help="is a pose reachable (travel, rotule tilt, collisions), and why not")
    _add_pose_flags(p)
    p.add_argument("--no-collisions", action="store_true", help="check the limits only")
    p.add_argument("--strict", action="store_true", help="exit with status 1 when not reachable")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_reachable)

    p = sub.add_parser("workspace", help="exact constant-orientation workspace (travel-limit polytope)")
    for name in ("rx", "ry", "rz"):
        p.add_argument(f"--{name}-deg", type=float, default=0.0, help=f"{name} angle [deg] (default 0)")
    p.add_argument("--convention", default="thesis", help="orientation: thesis or smaract")
    p.add_argument("--ranges", action="store_true", help="also the single-axis ranges beside the datasheet's")
    p.add_argument("--plot", type=Path, default=None, help="write a 3-D plot of the polytope (PNG, ...)")
    p.add_argument("--json", action="store_true", help="JSON output (mm, mm^3, deg)")
    p.set_defaults(func=cmd_workspace)

    from .calibration.cli import add_subparser as add_calibrate

    add_calibrate(sub)

    p = sub.add_parser("preview", help="standalone meshcat HTML of the robot at a pose or actuator values")
    _add_pose_flags(p)
    _add_q_flag(p, required=False)
    p.add_argument("--out", type=Path, required=True, help="HTML file to write")
    p.add_argument("--collisions", action="store_true", help="show the collision shapes")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_preview)
    return parser


def _add_q_flag(p: argparse.ArgumentParser, required: bool) -> None:
    p.add_argument(
        "--q-mm", type=float, nargs=6, required=required, default=None,
        metavar=("A_RAD", "A_TAN", "B_RAD", "B_TAN", "C_RAD", "C_TAN"),
        help="actuator values [mm]: A radial, A tangential, B radial, B tangential, C radial, C tangential",
    )



def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smarpod-pin`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except SmarPodError as exc:
        print(f"smarpod-pin {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
