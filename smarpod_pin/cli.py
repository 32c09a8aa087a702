"""Command line ``smarpod-pin``: every unit is in the flag or field name.

Poses are given as ``--x-mm --y-mm --z-mm --rx-deg --ry-deg --rz-deg`` (each default 0),
actuator values as ``--q-mm`` with six numbers (A radial, A tangential, B radial,
B tangential, C radial, C tangential). ``--json`` prints machine-readable output.

Exit status, one rule for every subcommand (:data:`EPILOG`): 0 the answer is yes (within
every limit, reachable, written); 1 the answer is no (a limit violated, not reachable, no
assembly mode within the limits); 2 the request was bad (a bad value, file or flag, or any
error), with one line on stderr (``--debug`` prints the traceback); 130 interrupted
(Ctrl-C); 141 the output pipe was closed (quietly). Global options (``--geometry``,
``--urdf``, ``--scene``, ``--debug``) go before or after the subcommand. Outputs that exist are
replaced (atomically); an output that is one of the command's inputs is refused.

``--scene FILE`` reads a scene TOML file (:meth:`smarpod_pin.scene.Scene.from_file`: samples on
the platform, obstacles in the chamber, lengths in mm) and gives it to the robot
(:meth:`~smarpod_pin.robot.SmarPod.with_scene`): ``reachable`` and ``preview`` then check the
scene's pairs too, ``clearance`` measures them, ``reachable --min-clearance-mm`` asks for a margin.
A bad scene file is a bad request (exit 2), its one line naming the file and the key.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from . import __version__
from ._validate import real
from .atomic import save_figure
from .exceptions import (
    ActuatorLimitError,
    InvalidInputError,
    LimitError,
    LimitViolation,
    NoFeasibleAssemblyError,
    SmarPodError,
)
from .geometry import Geometry
from .inputs import check_output
from .pose import Pose
from .robot import SmarPod
from .units import DEG, MM, UM

if TYPE_CHECKING:
    from .dgm import DGMResult
    from .scene import Scene

#: Exit statuses (see the module docstring).
YES, NO, BAD_REQUEST, INTERRUPTED, BROKEN_PIPE = 0, 1, 2, 130, 141

EPILOG = """exit status: 0 = the answer is yes (within every limit, reachable, done); 1 = the answer is
no (a limit violated, not reachable, no assembly mode within the limits); 2 = the request was
bad (one line on stderr; --debug prints the traceback); 130 = interrupted; 141 = output pipe
closed. Global options --geometry, --urdf, --scene, --debug go before or after the subcommand.
Output files that exist are replaced (atomically); an output that is one of the inputs is refused."""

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
    """The robot of ``--geometry`` (default nominal) and ``--urdf`` (default packaged), each alone or
    both, with the scene of ``--scene`` (default none).

    Raises:
        GeometryFileError: a bad geometry or URDF file. SceneFileError: a bad scene file (naming
            the file, the body and the key).
    """
    geometry = Geometry.nominal() if args.geometry is None else Geometry.from_file(args.geometry)
    scene = _scene(args)
    return SmarPod(geometry, args.urdf, scene=scene)


def _scene(args: argparse.Namespace) -> Scene | None:
    """The scene of ``--scene`` (:meth:`Scene.from_file`), or ``None`` without the option."""
    path = getattr(args, "scene", None)
    if path is None:
        return None
    from .scene import Scene  # start-up: with a scene only

    return Scene.from_file(path)


def _inputs(args: argparse.Namespace) -> list[Path]:
    """The files named on the command line (geometry, URDF, scene, measurements...)."""
    given = (args.geometry, args.urdf, getattr(args, "scene", None), getattr(args, "base_geometry", None))
    out = [p for p in given if p is not None]
    out += list(getattr(args, "measurements", None) or []) + list(getattr(args, "validate", None) or [])
    return [Path(p) for p in out]


def _output(args: argparse.Namespace, flag: str, path: Path, *read: object) -> Path:
    """``path`` checked as an output of this command (:func:`smarpod_pin.inputs.check_output`): none
    of the files named on the command line, nor of those ``read`` read (the robot: its geometry,
    URDF and meshes, the scene's meshes)."""
    return check_output(path, flag, _inputs(args), *read)


def _json(doc: object, **kwargs: object) -> str:
    """``doc`` as strict JSON (NaN or an infinity raises instead of printing what no JSON reader takes)."""
    import json  # start-up: loaded when JSON is printed

    return json.dumps(doc, allow_nan=False, **kwargs)  # type: ignore[arg-type]


POSE_FLAGS = ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg")


def _add_pose_flags(p: argparse.ArgumentParser) -> None:
    for name in ("x", "y", "z"):
        p.add_argument(f"--{name}-mm", type=float, default=None, help=f"{name} translation [mm] (default 0)")
    for name in ("rx", "ry", "rz"):
        p.add_argument(f"--{name}-deg", type=float, default=None, help=f"{name} angle [deg] (default 0)")
    p.add_argument(
        "--convention", default="thesis", help="orientation: thesis (R = Rx Ry Rz) or smaract (R = Rz Ry Rx)"
    )
    p.add_argument("--pivot-mm", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="pivot in the base frame at home [mm] (default: platform centre E)")
    p.add_argument("--pivot-mode", default="relative", help="relative (moves with the platform) or fixed")


def _pose_flags_given(args: argparse.Namespace) -> list[str]:
    return ["--" + f.replace("_", "-") for f in POSE_FLAGS if getattr(args, f, None) is not None]


def _pose(args: argparse.Namespace) -> Pose:
    v = [0.0 if getattr(args, f) is None else getattr(args, f) for f in POSE_FLAGS]
    return Pose.from_mm_deg(
        *v, convention=args.convention, pivot_mm=args.pivot_mm, pivot_mode=args.pivot_mode,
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
        print(_json({"robot": robot.geometry.name, "protocol": steps}, indent=2))
        return 0
    print(f"smarpod-pin {__version__} - {robot.geometry.name}")
    print("Thesis protocol (section 4.2): two -1 mm z translations, then three 1 deg rotations about z.")
    lim = robot.limits

    def travel(j: int) -> str:
        lo, hi = lim.lower[0, j] / MM, lim.upper[0, j] / MM
        return f"+-{hi:g} mm" if lo == -hi else f"{lo:+g} .. {hi:+g} mm"

    print("Joint values from the closed-form IGM, displacements from home; travel used in % of the")
    print(f"one-sided travel (actuators {travel(0)}, passive slides {travel(2)}).\n")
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
    q = robot.igm(pose)
    if args.strict:  # only the verdict: one line on stderr when a limit is violated
        try:
            robot.limits.check(q, pose.rotation, strict=True, context=f"IGM of {pose}")
        except LimitError as exc:
            _say(args, exc)
            return NO
    viol = robot.check_limits(q, pose)
    if args.json:
        print(_json({
            "pose_mm_deg": pose.to_mm_deg().tolist(),
            "legs": list(robot.leg_names),
            "joints": list(JOINT_NAMES),
            "q_mm": (q / MM).tolist(),
            "violations": [str(v) for v in viol],
        }))
    else:
        print("\n".join(_format_q(q / MM, robot.leg_names)))
        for v in viol:
            print(f"limit violated: {v}")
    return NO if viol else YES


def _q_active(args: argparse.Namespace) -> np.ndarray:
    return np.asarray(args.q_mm, dtype=float).reshape(3, 2) * MM


def cmd_preview(args: argparse.Namespace) -> int:
    given = _pose_flags_given(args)
    if args.q_mm is not None and given:
        raise InvalidInputError(
            f"--q-mm (actuator values) and {', '.join(given)} (a pose) say two different things: give one"
        )
    _output(args, "--out", args.out)  # the files named, before reading them
    robot = _robot(args)
    out = _output(args, "--out", args.out, robot)  # and the files they name (meshes)
    if args.q_mm is not None:
        res = robot.dgm(_q_active(args), check_travel=not args.allow_out_of_travel)
        pose, reasons = res.pose, [str(v) for v in res.violations]
        preview = robot.preview(robot.configuration_from(res.q, res.placement), collisions=args.collisions)
    else:
        pose = _pose(args)
        reasons = [str(r) for r in robot.reachable(pose).reasons]
        preview = robot.preview(pose, collisions=args.collisions)
    verdict = "reachable" if not reasons else "NOT reachable: " + "; ".join(reasons)
    x, y, z, rx, ry, rz = pose.to_mm_deg()
    preview.title = (f"SmarPod at x={x:g} y={y:g} z={z:g} mm, rx={rx:g} ry={ry:g} rz={rz:g} deg: {verdict}")
    path = preview.save_html(out)
    if reasons:
        print(f"smarpod-pin preview: warning: the pose shown is not reachable: {'; '.join(reasons)}",
              file=sys.stderr)
    if args.json:
        print(_json({"html": str(path), "bytes": path.stat().st_size, "reachable": not reasons,
                          "reasons": reasons}))
    else:
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser")
    return YES if not reasons else NO


def _reason_json(reason: object) -> dict:
    """A reason a pose is refused, as JSON: a limit (value and limit in ``unit``), a colliding pair
    (penetration [mm]) or a pair closer than the clearance asked for (distance and margin [mm])."""
    if isinstance(reason, LimitViolation):
        return {"kind": "limit", "leg": reason.leg, "joint": reason.joint, "value": reason.value,
                "limit": reason.limit, "side": reason.side, "unit": reason.unit, "text": str(reason)}
    from .workspace.collisions import Collision
    from .workspace.reachability import ClearanceViolation

    if isinstance(reason, ClearanceViolation):
        return {"kind": "clearance", "first": reason.first, "second": reason.second,
                "distance_mm": reason.distance / MM, "margin_mm": reason.margin / MM, "text": str(reason)}
    if isinstance(reason, Collision):
        return {"kind": "collision", "first": reason.first, "second": reason.second,
                "penetration_mm": reason.penetration / MM, "text": str(reason)}
    from .workspace.paths import SingularityCrossing

    if isinstance(reason, SingularityCrossing):
        return {"kind": "singularity", "text": str(reason)}
    return {"kind": "collision", "text": str(reason)}  # pragma: no cover - every reason is one of the above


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
    check = not args.allow_out_of_travel
    try:
        results = robot.dgm_all(q_active, convention=args.convention, check_travel=check) if args.all else [
            robot.dgm(q_active, convention=args.convention, check_travel=check)
        ]
    except ActuatorLimitError as exc:
        raise InvalidInputError(f"{exc} (--allow-out-of-travel asks anyway)") from exc
    except NoFeasibleAssemblyError as exc:
        _say(args, exc)
        return NO
    rows = [_dgm_json(r) for r in results]
    if args.json:
        print(_json({"q_active_mm": args.q_mm, "solutions": rows} if args.all else rows[0]))
        return YES if any(r["feasible"] for r in rows) else NO
    for row in rows:
        x, y, z, rx, ry, rz = row["pose_mm_deg"]
        state = "inside every limit" if row["feasible"] else "OUTSIDE limits: " + "; ".join(row["violations"])
        print(f"mode {row['mode']}: x={x:+.6f} y={y:+.6f} z={z:+.6f} mm, "
              f"rx={rx:+.6f} ry={ry:+.6f} rz={rz:+.6f} deg ({args.convention}); {state}")
        print("  passive [mm]: " + " ".join(f"{leg}={v:+.6f}" for leg, v in
                                           zip(robot.leg_names, np.array(row["q_mm"])[:, 2])))
        print(f"  closure residual {row['residual_m']:.1e} m after {row['iterations']} Newton iterations")
    return YES if any(r["feasible"] for r in rows) else NO


def _min_clearance(args: argparse.Namespace) -> float:
    """``--min-clearance-mm`` in metres (0 without it), checked against the other options."""
    if args.min_clearance_mm is None:
        return 0.0
    margin = real("--min-clearance-mm", args.min_clearance_mm, "mm", lo=0.0, hi=1000.0)
    if args.no_collisions:
        raise InvalidInputError(
            "--min-clearance-mm (a margin to the scene) and --no-collisions (limits only) say two "
            "different things: give one"
        )
    if getattr(args, "scene", None) is None:
        raise InvalidInputError(
            "--min-clearance-mm is a margin to the scene's bodies: no scene: give --scene FILE"
        )
    return margin * MM


def cmd_reachable(args: argparse.Namespace) -> int:
    margin = _min_clearance(args)
    robot = _robot(args)
    pose = _pose(args)
    res = robot.reachable(pose, collisions="none" if args.no_collisions else "all", min_clearance=margin)
    if args.json:
        print(_json({"pose_mm_deg": pose.to_mm_deg().tolist(), "reachable": bool(res.ok),
                          "reasons": [_reason_json(r) for r in res.reasons]}))
    else:
        print("reachable" if res.ok else "not reachable")
        for r in res.reasons:
            print(f"  {r}")
    return YES if res.ok else NO


def _end_pose(args: argparse.Namespace, end: str) -> Pose:
    """The ``--from-...`` or ``--to-...`` pose of ``path`` (missing coordinates 0)."""
    v = [getattr(args, f"{end}_{f}") for f in POSE_FLAGS]
    return Pose.from_mm_deg(
        *[0.0 if x is None else x for x in v], convention=args.convention, pivot_mm=args.pivot_mm,
        pivot_mode=args.pivot_mode,
    )


def cmd_path(args: argparse.Namespace) -> int:
    """Check the straight move between two poses (limits, collisions, scene clearance, singularities)."""
    margin = _min_clearance(args)
    tol = real("--tolerance-um", args.tolerance_um, "um", lo=0.0, hi=1000.0, lo_open=True) * UM
    robot = _robot(args)
    start, end = _end_pose(args, "from"), _end_pose(args, "to")
    check = robot.check_path(start, end, min_clearance=margin, tolerance=tol,
                             collisions="none" if args.no_collisions else "all")
    v = check.first_violation
    clear = None if check.min_clearance_pair is None else check.min_clearance / MM
    if args.json:
        print(_json({
            "from_mm_deg": start.to_mm_deg().tolist(), "to_mm_deg": end.to_mm_deg().tolist(),
            "ok": bool(check.ok), "poses_checked": len(check.fractions),
            "first_violation": None if v is None else {
                "fraction": v.fraction, "pose_mm_deg": v.pose.to_mm_deg().tolist(),
                "reasons": [_reason_json(r) for r in v.reasons]},
            "min_clearance_mm": clear,
            "min_clearance_pair": None if check.min_clearance_pair is None else [*check.min_clearance_pair],
        }))
    else:
        print(f"path {'safe' if check.ok else 'not safe'} ({len(check.fractions)} poses checked)")
        if v is not None:
            x = v.pose.to_mm_deg()
            print(f"  first violation at {v.fraction:.6f} of the move: x={x[0]:+.4f} y={x[1]:+.4f} "
                  f"z={x[2]:+.4f} mm, rx={x[3]:+.4f} ry={x[4]:+.4f} rz={x[5]:+.4f} deg")
            for r in v.reasons:
                print(f"    {r}")
        if clear is not None:
            a, b = check.min_clearance_pair
            print(f"  smallest clearance {clear:.4f} mm ({a} | {b})")
    return YES if check.ok else NO


def cmd_tilt_range(args: argparse.Namespace) -> int:
    """The range of rotation about an axis through a pivot over which every pose is reachable."""
    margin = _min_clearance(args)
    axis = np.asarray(args.axis, dtype=float)
    pivot = None if args.pivot_mm is None else np.asarray(args.pivot_mm, dtype=float) * MM
    robot = _robot(args)
    tr = robot.tilt_range(axis, pivot, min_clearance=margin,
                          collisions="none" if args.no_collisions else "all")
    lo, hi = tr.limited_by
    if args.json:
        print(_json({
            "axis": tr.axis.tolist(), "pivot_mm": (tr.pivot / MM).tolist(),
            "lower_deg": float(np.degrees(tr.lower)), "upper_deg": float(np.degrees(tr.upper)),
            "limited_by": {"lower": [_reason_json(r) for r in lo], "upper": [_reason_json(r) for r in hi]},
        }))
    else:
        axis = ", ".join(f"{a:.4f}" for a in tr.axis)
        through = ", ".join(f"{c:.4f}" for c in tr.pivot / MM)
        print(f"tilt range {np.degrees(tr.lower):+.4f} .. {np.degrees(tr.upper):+.4f} deg about "
              f"({axis}) through ({through}) mm")
        for side, reasons in (("lower", lo), ("upper", hi)):
            for r in reasons:
                print(f"  {side} end: {r}")
    return YES


def cmd_clearance(args: argparse.Namespace) -> int:
    """Clearance of a pose to the scene: the closest pair, or every pair (``--all``), in mm."""
    if getattr(args, "scene", None) is None:
        raise InvalidInputError(
            "no scene: give --scene FILE (a scene TOML file, e.g. examples/sem_scene.toml)"
        )
    robot = _robot(args)
    if not len(robot.scene):
        raise InvalidInputError(
            f"no scene: {args.scene} has no body; give --scene FILE with samples or obstacles"
        )
    pose = _pose(args)
    c = robot.clearance(pose)
    if c.first is None:  # pragma: no cover - every sample meets the legs, every obstacle the platform
        raise InvalidInputError(f"no scene pair to measure in {args.scene}")
    limits = [str(r) for r in robot.reachable(pose, collisions="none").reasons]
    pairs = sorted(c.pairs, key=lambda p: p.distance)
    out: dict = {"pose_mm_deg": pose.to_mm_deg().tolist(), "scene": str(args.scene),
                 "clearance_mm": c.distance / MM, "first": c.first, "second": c.second,
                 "within_limits": not limits}
    if args.all:
        out["pairs"] = [{"first": p.first, "second": p.second, "distance_mm": p.distance / MM} for p in pairs]
    if limits:
        print(f"smarpod-pin clearance: warning: the pose is beyond the robot's limits: {'; '.join(limits)}",
              file=sys.stderr)
    if args.json:
        print(_json(out))
        return YES
    overlap = f" (they overlap by {-c.distance / MM:.4f} mm)" if c.distance < 0 else ""
    print(f"clearance {c.distance / MM:.4f} mm: {c.first} | {c.second}{overlap}")
    if args.all:
        width = max(len(f"{p.first} | {p.second}") for p in pairs)
        for p in pairs:
            print(f"  {p.first + ' | ' + p.second:<{width}}  {p.distance / MM:>10.4f} mm")
    return YES


def cmd_workspace(args: argparse.Namespace) -> int:
    if args.plot is not None:
        _output(args, "--plot", args.plot)
    robot = _robot(args)
    if args.plot is not None:
        _output(args, "--plot", args.plot, robot)
    ws = robot.constant_orientation_workspace(
        args.rx_deg * DEG, args.ry_deg * DEG, args.rz_deg * DEG, convention=args.convention
    )
    if ws.is_empty:  # the answer is no: no translation reaches this orientation
        at = f"rx={args.rx_deg:g} ry={args.ry_deg:g} rz={args.rz_deg:g} deg ({args.convention})"
        print(f"smarpod-pin workspace: no pose at {at} is within every joint travel", file=sys.stderr)
        if args.json:  # the answer no, as JSON too
            print(_json({"angles_deg": [args.rx_deg, args.ry_deg, args.rz_deg], "convention": args.convention,
                         "empty": True}))
        return NO
    ext = ws.axis_extents() / MM
    out = {
        "angles_deg": [args.rx_deg, args.ry_deg, args.rz_deg],
        "volume_mm3": ws.volume / MM**3,
        "extent_mm": {k: list(v) for k, v in zip("xyz", ext.tolist())},
        "vertices_mm": (ws.vertices / MM).tolist(),
        "rotule_tilt_ok": bool(ws.tilt_ok),
        "empty": False,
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

        save_figure(plot_polytope(ws), args.plot, dpi=120)
        out["plot"] = str(args.plot)
    if args.json:
        print(_json(out))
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


def cmd_virtual_lib(args: argparse.Namespace) -> int:
    from .virtual.clib.build import Interpreter, build_library

    folder = build_library(args.cache, force=args.force)
    interp = Interpreter.current()
    print(f"libsmarpod.so.1 for Python {interp.version} ({interp.executable}), smarpod-pin {__version__}")
    print(folder)
    return 0


def cmd_kernels(args: argparse.Namespace) -> int:
    from .cbuild import build_all

    return build_all(args.status, args.force)


#: A negative number as a value, exponent included (``--rz-deg -1e-5``): argparse before Python 3.13
#: takes ``-1e-5`` for an option.
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$", re.I)


class _Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line on stderr and exit status 2, and that reads
    ``-1e-5`` as a negative number (:data:`NEGATIVE_NUMBER`)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        self.exit(BAD_REQUEST, f"{self.prog}: error: {message} (see --help)\n")


def _global_options(parser: argparse.ArgumentParser, defaults: bool) -> None:
    """``--geometry``, ``--urdf``, ``--scene``, ``--debug``: on the main parser (with defaults) and on
    every subcommand (without: a value given before the subcommand is not overwritten)."""
    kw = {} if defaults else {"default": argparse.SUPPRESS}
    parser.add_argument("--geometry", type=Path, help="geometry TOML file (default: nominal SmarPod 115.25)",
                        **({"default": None} if defaults else kw))
    parser.add_argument("--urdf", type=Path, help="one-leg URDF (default: the packaged one)",
                        **({"default": None} if defaults else kw))
    parser.add_argument("--scene", type=Path, metavar="FILE",
                        help="scene TOML file: samples on the platform, obstacles in the chamber, checked by "
                             "reachable, clearance and preview (default: none)",
                        **({"default": None} if defaults else kw))
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error",
                        **({"default": False} if defaults else kw))


class _Unused:
    """The parser of a subcommand the command line does not use: what is added to it is dropped."""

    def __getattr__(self, name: str) -> Any:
        return self._drop

    def _drop(self, *args: Any, **kwargs: Any) -> _Unused:
        return self


_UNUSED = _Unused()

#: The subcommands, in the order of the help.
COMMANDS: tuple[str, ...] = (
    "demo", "igm", "dgm", "reachable", "clearance", "path", "tilt-range", "workspace", "calibrate",
    "dimensions", "sensitivity", "compare-geometry", "preview", "serve", "virtual-lib", "kernels",
)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``smarpod-pin`` parser; with an ``argv`` that names subcommands (:data:`COMMANDS`) and
    asks for no help, only those are built (start-up: their options, and for ``calibrate`` the
    calibration package); else every one."""
    parser = _Parser(
        prog="smarpod-pin", description="SmarAct SmarPod kinematics on Pinocchio.", epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"smarpod-pin {__version__}")
    _global_options(parser, defaults=True)
    common = argparse.ArgumentParser(add_help=False)
    _global_options(common, defaults=False)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    # Start-up: for a command line that names a subcommand (and asks for no help), only the
    # subcommands it names are built; otherwise every one (their list, the help, the errors).
    helped = argv is None or any(a in ("-h", "--help") for a in argv)
    named = [] if helped else [a for a in argv if a in COMMANDS]

    def add(name: str, help: str) -> argparse.ArgumentParser:
        if named and name not in named:
            return _UNUSED  # type: ignore[return-value]
        return sub.add_parser(name, help=help, parents=[common], epilog=EPILOG)

    p = add("demo", "joint values along the thesis' experimental protocol")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_demo)

    p = add("igm", "inverse geometric model: pose -> nine joint values [mm] (exit 1 if a limit is violated)")
    _add_pose_flags(p)
    p.add_argument("--strict", action="store_true",
                   help="print only the violated limits (one line on stderr), not the joint values")
    p.add_argument("--json", action="store_true", help="JSON output (key q_mm: 3 x 3 values)")
    p.set_defaults(func=cmd_igm)

    p = add("dgm", "direct geometric model: six actuator values [mm] -> pose (exit 1 if outside the limits)")
    _add_q_flag(p, required=True)
    p.add_argument("--all", action="store_true", help="every real assembly mode, not only the robot's")
    p.add_argument("--allow-out-of-travel", action="store_true",
                   help="solve for actuator values beyond their travel too (else refused, exit 2)")
    p.add_argument("--convention", default="thesis", help="orientation printed: thesis or smaract")
    p.add_argument("--json", action="store_true", help="JSON output (pose_mm_deg, q_mm, mode, feasible...)")
    p.set_defaults(func=cmd_dgm)

    p = add("reachable", "is a pose reachable (travel, rotule tilt, collisions), and why not (exit 1 if not)")
    _add_pose_flags(p)
    p.add_argument("--no-collisions", action="store_true", help="check the limits only")
    p.add_argument("--min-clearance-mm", type=float, default=None, metavar="MM",
                   help="also refuse a pose whose clearance to the scene (--scene) is below this [mm], "
                        "naming the pair")
    p.add_argument("--strict", action="store_true", help=argparse.SUPPRESS)  # the exit status is always 1 now
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_reachable)

    p = add("clearance", "clearance of a pose to the scene (--scene): the closest pair [mm] (exit 0)")
    _add_pose_flags(p)
    p.add_argument("--all", action="store_true", help="every pair of the scene, closest first")
    p.add_argument("--json", action="store_true",
                   help="JSON output (clearance_mm, first, second; pairs with --all)")
    p.set_defaults(func=cmd_clearance)

    p = add("path", "is the straight move between two poses safe, and where it first fails (exit 1 if not)")
    for end in ("from", "to"):
        for name in ("x", "y", "z"):
            p.add_argument(f"--{end}-{name}-mm", type=float, default=None,
                           help=f"{end} pose: {name} [mm] (default 0)")
        for name in ("rx", "ry", "rz"):
            p.add_argument(f"--{end}-{name}-deg", type=float, default=None,
                           help=f"{end} pose: {name} [deg] (default 0)")
    p.add_argument("--convention", default="thesis", help="orientation of both poses: thesis or smaract")
    p.add_argument("--pivot-mm", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="pivot of both poses in the base frame at home [mm] (default: platform centre E)")
    p.add_argument("--pivot-mode", default="relative", help="relative (moves with the platform) or fixed")
    p.add_argument("--min-clearance-mm", type=float, default=None,
                   help="also refuse poses closer than this to the scene (--scene) [mm]")
    p.add_argument("--tolerance-um", type=float, default=1.0,
                   help="resolution of the first violation: motion of any body [um] (default 1)")
    p.add_argument("--no-collisions", action="store_true", help="check the limits only")
    p.add_argument("--json", action="store_true", help="JSON output (mm, deg)")
    p.set_defaults(func=cmd_path)

    p = add("tilt-range", "range of rotation about an axis through a fixed pivot with every pose reachable")
    p.add_argument("--axis", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="rotation axis in the base frame (normalised)")
    p.add_argument("--pivot-mm", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="the point the rotation is about, in the base frame at home [mm] (default E)")
    p.add_argument("--min-clearance-mm", type=float, default=None,
                   help="keep this clearance to the scene (--scene) [mm]")
    p.add_argument("--no-collisions", action="store_true", help="the limits only")
    p.add_argument("--json", action="store_true", help="JSON output (deg, mm)")
    p.set_defaults(func=cmd_tilt_range)

    p = add("workspace", "exact constant-orientation workspace (travel-limit polytope)")
    for name in ("rx", "ry", "rz"):
        p.add_argument(f"--{name}-deg", type=float, default=0.0, help=f"{name} angle [deg] (default 0)")
    p.add_argument("--convention", default="thesis", help="orientation: thesis or smaract")
    p.add_argument("--ranges", action="store_true", help="also the single-axis ranges beside the datasheet's")
    p.add_argument("--plot", type=Path, default=None,
                   help="write a 3-D plot of the polytope (PNG, PDF, SVG...; an existing file is replaced)")
    p.add_argument("--json", action="store_true", help="JSON output (mm, mm^3, deg)")
    p.set_defaults(func=cmd_workspace)

    if not named or "calibrate" in named:
        from .calibration.cli import add_subparser as add_calibrate

        add_calibrate(sub, parents=[common], epilog=EPILOG)

    from .dimensions_cli import add_commands as add_dimension_commands

    add_dimension_commands(add)

    p = add("preview", "standalone meshcat HTML of the robot at a pose or actuator values (1: unreachable)")
    _add_pose_flags(p)
    _add_q_flag(p, required=False)
    p.add_argument("--allow-out-of-travel", action="store_true", help="with --q-mm: beyond the travel too")
    p.add_argument("--out", type=Path, required=True, help="HTML file to write (an existing one is replaced)")
    p.add_argument("--collisions", action="store_true", help="show the collision shapes")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(func=cmd_preview)

    p = add("serve", "the controller's TCP text protocol on virtual SmarPods, until SIGINT or SIGTERM")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; another needs --allow-remote)")
    p.add_argument("--port", type=_port, default=2000, help="TCP port (default 2000; 0: a free one)")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="virtual controller configuration (TOML; default: $SMARPOD_PIN_CONFIG, else every "
                        "unit the nominal robot)")
    p.add_argument("--time-scale", type=float, default=None, metavar="S",
                   help="real s per virtual s for every unit (default: the configuration's, 1 = real time)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host that is not loopback (the protocol has no authentication)")
    p.set_defaults(func=cmd_serve)

    p = add("virtual-lib", "build (or reuse) libsmarpod.so.1, the vendor's C library answered by the virtual "
                           "controller; the last line is its folder")
    p.add_argument("--cache", type=Path, default=None, metavar="DIR",
                   help="cache root (default: $SMARPOD_PIN_CACHE, else $XDG_CACHE_HOME/smarpod-pin)")
    p.add_argument("--force", action="store_true", help="build again even if the cache holds a build")
    p.set_defaults(func=cmd_virtual_lib)

    p = add("kernels", "build the compiled kernels not built yet, and say where each one is (exit 1 if one "
                       "fails)")
    p.add_argument("--status", action="store_true", help="only say what is built, where, or why not")
    p.add_argument("--force", action="store_true", help="build every one again")
    p.set_defaults(func=cmd_kernels)
    return parser


def _port(text: str) -> int:
    """A TCP port, 0 to 65535 (argparse type)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in [0, 65535], got {port}")
    return port


def cmd_serve(args: argparse.Namespace) -> int:
    """``serve``: :func:`smarpod_pin.virtual.server.serve_command` (loaded with the command only)."""
    from .virtual.server import serve_command

    return serve_command(args)


def _add_q_flag(p: argparse.ArgumentParser, required: bool) -> None:
    p.add_argument(
        "--q-mm", type=float, nargs=6, required=required, default=None,
        metavar=("A_RAD", "A_TAN", "B_RAD", "B_TAN", "C_RAD", "C_TAN"),
        help="actuator values [mm]: A radial, A tangential, B radial, B tangential, C radial, C tangential",
    )


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _say(args: argparse.Namespace, exc: BaseException) -> None:
    """One line on stderr for ``exc`` (and its traceback with ``--debug``)."""
    if getattr(args, "debug", False):
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    what = "" if isinstance(exc, SmarPodError) else f"{type(exc).__name__}: "
    print(f"smarpod-pin {getattr(args, 'command', '')}: error: {what}{_one_line(str(exc))}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smarpod-pin`` command; returns the exit status (module docstring)."""
    args = argparse.Namespace(debug=False, command="")
    try:
        parser = build_parser(sys.argv[1:] if argv is None else argv)
        args = parser.parse_args(argv)
        status = int(args.func(args))
        sys.stdout.flush()
        return status
    except KeyboardInterrupt:
        print("smarpod-pin: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        # The reader closed the pipe (``smarpod-pin demo | head -1``): end quietly, and keep the
        # interpreter from complaining while it flushes stdout at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return BROKEN_PIPE
    except RecursionError as exc:
        _say(args, InvalidInputError(f"input nested too deeply ({exc})"))
        return BAD_REQUEST
    except Exception as exc:  # every other failure: one line, exit 2
        _say(args, exc)
        return BAD_REQUEST


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
