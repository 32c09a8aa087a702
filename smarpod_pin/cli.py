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

import numpy as np

from . import __version__
from .exceptions import SmarPodError
from .pose import Pose
from .robot import SmarPod

MM = 1e-3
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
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
    return parser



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
