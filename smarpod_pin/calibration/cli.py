"""The ``calibrate`` subcommand: measurement files in, calibrated geometry TOML out, report printed.

Wire it into a parser with :func:`add_subparser`::

    smarpod-pin [--geometry BASE.toml] calibrate meas.json [more.json ...] --output-toml calibrated.toml

The measurement format is described in :mod:`smarpod_pin.calibration.measurements`;
the output is :meth:`Geometry.to_toml <smarpod_pin.geometry.Geometry.to_toml>`, which
``SmarPod.from_files`` reads back exactly. Sigmas are in the files, with their units in
the field names; the flags here are dimensionless (``--rank-rtol``) or in standard
deviations (``--step-tol-sigma``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..atomic import check_output
from ..exceptions import InvalidInputError
from ..geometry import Geometry
from .identifiability import RANK_RTOL
from .solver import TOL


def add_subparser(subparsers: Any, **kwargs: Any) -> argparse.ArgumentParser:
    """Register ``calibrate`` on an ``argparse`` subparsers object; returns its parser.

    ``kwargs`` go to ``add_parser`` (e.g. ``parents`` with the global options, ``epilog``).
    """
    p = subparsers.add_parser(
        "calibrate", **kwargs,
        help="identify the robot's geometry from measurements; write a calibrated geometry TOML",
        description="Weighted nonlinear least squares of the leg deviations from pose, interferometer "
        "and distance measurements (JSON files, see smarpod_pin.calibration.measurements). "
        "Unidentifiable parameters are held at their base values and named in the report.",
    )
    p.add_argument("measurements", nargs="+", type=Path, help="measurement JSON file(s)")
    p.add_argument("--output-toml", type=Path, required=True,
                   help="calibrated geometry file to write (an existing one is replaced; never an input)")
    p.add_argument("--no-auto-fix", action="store_true",
                   help="refuse parameters the data cannot identify (default: hold them at base values)")
    p.add_argument("--base-geometry", type=Path, default=None,
                   help="starting geometry TOML (default: the global --geometry, else the nominal one)")
    p.add_argument("--estimate", action="append", metavar="GLOB", default=None,
                   help="candidate parameters, glob on names like A.zero_offset.x (repeatable; default all)")
    p.add_argument("--fix", action="append", metavar="GLOB", default=None,
                   help="parameters held at their base values (repeatable)")
    p.add_argument("--rank-rtol", type=float, default=RANK_RTOL,
                   help=f"relative singular-value threshold of the rank [-] (default {RANK_RTOL:g})")
    p.add_argument("--step-tol-sigma", type=float, default=TOL,
                   help="stop when the Gauss-Newton step is below this many standard deviations "
                   f"(default {TOL:g})")
    p.add_argument("--max-iter", type=int, default=50, help="iteration cap (default 50)")
    p.add_argument("--name", default=None, help="name of the calibrated geometry")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of the text report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_calibrate)
    return p


def _check(args: argparse.Namespace) -> None:
    if not 0.0 < args.rank_rtol < 1.0:
        raise InvalidInputError(f"--rank-rtol must be in (0, 1), got {args.rank_rtol!r}")
    if not args.step_tol_sigma > 0.0:
        raise InvalidInputError(f"--step-tol-sigma must be positive, got {args.step_tol_sigma!r}")
    if args.max_iter < 1:
        raise InvalidInputError(f"--max-iter must be at least 1, got {args.max_iter!r}")


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Run the calibration described by the parsed ``args``; returns the exit status (0).

    The output is checked first (writable, none of the inputs), so a bad output path fails
    before the fit, and nothing is written when the calibration is refused.
    """
    # Start-up: the fit's modules (scipy, the robot) load when the command runs, not with the CLI.
    from .identification import identify
    from .measurements import load_measurements

    _check(args)
    inputs = [*args.measurements] + [
        p for p in (args.base_geometry, getattr(args, "geometry", None), getattr(args, "urdf", None)) if p
    ]
    check_output(args.output_toml, "--output-toml", inputs)
    base_path = args.base_geometry if args.base_geometry is not None else getattr(args, "geometry", None)
    base = Geometry.nominal() if base_path is None else Geometry.from_file(base_path)
    mset = load_measurements(args.measurements[0], base.leg_names)
    for path in args.measurements[1:]:
        mset = mset.merged(load_measurements(path, base.leg_names))
    result = identify(
        mset, base,
        estimate=tuple(args.estimate) if args.estimate else ("*",),
        fix=tuple(args.fix) if args.fix else (),
        rtol=args.rank_rtol, tol=args.step_tol_sigma, max_iter=args.max_iter,
        progress=not args.no_progress, name=args.name, urdf=getattr(args, "urdf", None),
        auto_fix=not args.no_auto_fix,
    )
    out = result.save(args.output_toml)
    if args.json:
        ident = result.identifiability
        print(json.dumps({
            "output_toml": str(out),
            "candidates": len(result.parameters),
            "rank": ident.rank,
            "rank_at_solution": result.rank_at_solution,
            "unidentifiable": [str(c) for c in ident.combinations],
            "estimates": [
                {"name": n, "value": float(v), "std": float(s), "unit": u}
                for n, v, s, u in zip(result.estimated.names, result.theta, result.std,
                                      result.estimated.units)
            ],
            "chi2": result.after.chi2,
            "dof": result.dof,
            "variance_factor": result.variance_factor,
            "iterations": result.solver.iterations,
            "residuals": {
                b.kind: {"rows": b.rows, "rms_si": b.rms.tolist(), "max_abs_si": b.max_abs.tolist(),
                         "columns": [f"{n} [{u}]" for n, u in b.columns]}
                for b in result.after.blocks
            },
        }, indent=2))
    else:
        print(result.report())
        print(f"calibrated geometry written to {out}")
    return 0
