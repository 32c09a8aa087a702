"""The ``calibrate`` subcommand: measurement files in, calibrated geometry TOML out, report printed.

Wire it into a parser with :func:`add_subparser`::

    smarpod-pin [--geometry BASE.toml] calibrate meas.json [more.json ...] --output-toml calibrated.toml

The measurement format is described in :mod:`smarpod_pin.calibration.measurements`;
the output is :meth:`Geometry.to_toml <smarpod_pin.geometry.Geometry.to_toml>`, which
``SmarPod.from_files`` reads back exactly (the sensor model too). Sigmas are in the files,
with their units in the field names; the flags here are dimensionless (``--rank-rtol``,
``--outlier-alpha``), in standard deviations (``--step-tol-sigma``, ``--loss-scale-sigma``) or
in mm (the period of ``--sensor-model periodic:PERIOD_MM``).

Bench options (:func:`~smarpod_pin.calibration.identification.identify`)::

    smarpod-pin calibrate TRAIN.json --output-toml cal.toml \
        --sensor-model poly:3 --sensor-model periodic:1.0 --sensor-selection bic \
        --loss huber --validate TEST.json --json

- ``--sensor-model SPEC`` (repeatable, the terms combined): per actuator, a polynomial of the
  reading (``poly:N``: degrees 2..N) and periodic terms (``periodic:PERIOD_MM``);
  ``--sensor-selection`` (``bic`` default, ``aic``, ``cv`` with ``--cv-folds``, ``none``) picks
  among the nested models and reports the table;
- ``--loss huber|cauchy`` with ``--loss-scale-sigma``: a robust fit, its outliers (rows whose
  whitened residual exceeds the residual scale squared times the chi2 quantile ``1 - alpha/rows``,
  ``--outlier-alpha``) listed by block, file and row, and the fit repeated without them; the
  residual scale is estimated from the residuals (``--robust-scale mad``, the default: 1.4826 MAD
  per block, :mod:`smarpod_pin.calibration.robust`) and reported beside the stated sigmas, or
  taken from them (``--robust-scale stated``);
- ``--validate TEST.json`` (repeatable): held-out rows; the report and ``--json`` add, per kind,
  the calibrated and the base model's RMS prediction errors, and with ``--robust-validation``
  (or a robust ``--loss``) the robust RMS, the residual scale and the rows flagged;
- ``--gauge none``: no parameter held for the instrument registration's gauge (the analysis
  then holds what it finds).

The JSON (``--json``) has ``output_toml``, ``candidates``, ``rank``, ``rank_at_solution``,
``unidentifiable``, ``gauge`` (``held``, ``reasons``), ``estimates`` (name, value, std, unit),
``chi2``, ``dof``, ``variance_factor`` (and its ``variance_factor_range``), ``iterations``,
``residuals`` (per kind), ``registration`` (instrument-frame poses: ``base_from_instrument``,
``platform_from_target``, each ``translation_mm`` and ``rotation_deg`` in the thesis
convention, and ``rotation_matrix``), ``targets`` and ``beams`` (when estimated),
``sensor_model`` (``model`` and per actuator its terms; ``selection`` with every candidate),
``robust`` (``loss``, ``scale_sigma``, ``robust_scale``, ``outlier_alpha``, ``outliers``: kind,
row, file, file_row, chi2, threshold; ``residual_scale`` per kind: ``scale_sigma`` [stated sigmas],
``range``, ``residuals``, ``stated`` (the stated sigmas in um, urad, nm), ``agrees`` and a
``note`` when it does not; ``scale_refreshes``, ``iterations``), ``validation`` (per kind
``rms_translation_um`` and ``rms_rotation_urad`` or ``rms_um``, ``rows``, ``chi2``,
``expected_chi2``, ``size``, ``base``: the same figures for the base geometry, and ``robust``:
the robust figures, ``residual_scale_sigma``, ``residual_scale_range``, ``outlier_rows``,
``threshold``, ``without_outliers``), and ``warnings`` (the calibration's warnings, also one
line each on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..assembly import urdf_files
from ..exceptions import CalibrationWarning
from ..geometry import Geometry
from ..inputs import check_output
from .identifiability import RANK_RTOL
from .solver import SCALES, TOL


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
    p.add_argument("--sensor-model", action="append", metavar="SPEC", default=None,
                   help="sensor terms per actuator: poly:N (reading polynomial, degrees 2..N) or "
                   "periodic:PERIOD_MM, repeatable or joined by '+' (default none)")
    p.add_argument("--sensor-selection", choices=("bic", "aic", "cv", "none"), default="bic",
                   help="pick the sensor model among the nested ones by BIC (default), AIC, cross-validation "
                   "or not at all (none)")
    p.add_argument("--cv-folds", type=int, default=5, help="folds of --sensor-selection cv (default 5)")
    p.add_argument("--loss", choices=("none", "huber", "cauchy"), default="none",
                   help="robust loss: flag outliers and repeat the fit without them (default none)")
    p.add_argument("--loss-scale-sigma", type=float, default=None,
                   help="scale of the robust loss [standard deviations] (default huber 1.345, cauchy 2.385)")
    p.add_argument("--outlier-alpha", type=float, default=0.01,
                   help="chance to flag any row of clean data, family-wise [-] (default 0.01)")
    p.add_argument("--robust-scale", choices=SCALES, default="mad",
                   help="residual scale of the robust fit's weights and outlier rule: estimated from the "
                   "residuals (mad, default: 1.4826 MAD per block, refreshed as the fit goes) or the stated "
                   "sigmas (stated)")
    p.add_argument("--gauge", choices=("auto", "none"), default="auto",
                   help="hold the parameters that fix the instrument registration's gauge (default auto)")
    p.add_argument("--validate", action="append", metavar="TEST.json", type=Path, default=None,
                   help="held-out measurement file(s): prediction errors of the calibrated and the base "
                   "model")
    p.add_argument("--robust-validation", action="store_true",
                   help="with --validate: also the robust rms and the flagged rows of the held-out data "
                   "(the default with --loss huber|cauchy)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of the text report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_calibrate)
    return p


def _check(args: argparse.Namespace) -> None:
    """The numbers' ranges, as :func:`~smarpod_pin.calibration.identification.identify` checks them (typed
    errors naming the option: exit 2, one line), before any file is read."""
    from .._validate import integer, positive
    from ._checks import fraction
    from .identification import MAX_ITER

    fraction("--rank-rtol", args.rank_rtol)
    positive("--step-tol-sigma", args.step_tol_sigma, "standard deviations")
    integer("--max-iter", args.max_iter, lo=1, hi=MAX_ITER)
    if args.loss_scale_sigma is not None:
        positive("--loss-scale-sigma", args.loss_scale_sigma, "standard deviations")
    fraction("--outlier-alpha", args.outlier_alpha)
    integer("--cv-folds", args.cv_folds, lo=2, hi=1000)
    if args.sensor_model:
        from ..sensors import SensorSpec

        SensorSpec.parse(args.sensor_model)  # a bad term fails before any file is read


def _load(paths: list[Path], leg_names: tuple[str, ...]) -> tuple[Any, dict[str, list[tuple[str, int]]]]:
    """The merged measurements of ``paths`` and, per kind, each file's (path, rows) in merged order."""
    from .measurements import load_measurements

    mset = None
    counts: dict[str, list[tuple[str, int]]] = {}
    for path in paths:
        one = load_measurements(path, leg_names)
        for b in one.blocks():
            counts.setdefault(b.kind, []).append((str(path), len(b)))
        mset = one if mset is None else mset.merged(one)
    return mset, counts


def _origin(counts: dict[str, list[tuple[str, int]]], kind: str, row: int) -> tuple[str, int]:
    """The file and the row in it of merged row ``row`` of block ``kind``."""
    for path, n in counts.get(kind, []):
        if row < n:
            return path, row
        row -= n
    return "", row


def _placement(pl: Any) -> dict[str, Any]:
    from ..rotations import angles

    return {"translation_mm": (pl.t * 1e3).tolist(),
            "rotation_deg": np.degrees(angles(pl.R, "thesis")).tolist(),
            "convention": "thesis", "rotation_matrix": pl.R.tolist()}


def _summary(result: Any, out: Path, counts: dict[str, list[tuple[str, int]]], validation: Any) -> dict:
    """The ``--json`` document (module docstring)."""
    ident = result.identifiability
    doc: dict[str, Any] = {
        "output_toml": str(out),
        "candidates": len(result.parameters),
        "rank": ident.rank,
        "rank_at_solution": result.rank_at_solution,
        "unidentifiable": [str(c) for c in ident.combinations],
        "gauge": {"held": list(result.gauge), "reasons": list(result.gauge_reasons)},
        "estimates": [
            {"name": n, "value": float(v), "std": float(s), "unit": u}
            for n, v, s, u in zip(result.estimated.names, result.theta, result.std, result.estimated.units)
        ],
        "chi2": result.after.chi2,
        "dof": result.dof,
        "variance_factor": result.variance_factor,
        "variance_factor_range": list(result.variance_factor_range),
        "iterations": result.solver.iterations,
        "residuals": {
            b.kind: {"rows": b.rows, "rms_si": b.rms.tolist(), "max_abs_si": b.max_abs.tolist(),
                     "columns": [f"{n} [{u}]" for n, u in b.columns]}
            for b in result.after.blocks
        },
    }
    reg = result.registration()
    if reg is not None:
        doc["registration"] = {"base_from_instrument": _placement(reg[0]),
                               "platform_from_target": _placement(reg[1])}
    items = result.nuisance.items
    pts = {i.label: (np.array(i.reference) * 1e3).tolist() for i in items if i.kind == "point"}
    if pts:
        doc["targets"] = {"unit": "mm", "frame": "P", "points": pts}
    beams = {i.label: float(i.reference[0]) for i in items if i.kind == "beam"}
    if beams:
        doc["beams"] = {"cosine_error": beams}
    sens = result.geometry.sensors
    acts = {}
    names = (f"{leg}.{j}" for leg in result.geometry.leg_names for j in ("radial", "tangential"))
    for name, a in zip(names, sens.actuators):
        if a.size:
            acts[name] = {"poly_m": list(a.poly), "poly_length_m": a.length, "periods_m": list(a.periods),
                          "sin_m": list(a.sin), "cos_m": list(a.cos)}
    sel = result.sensor_selection
    if sens.has_terms or sel is not None:
        doc["sensor_model"] = {"model": sel.selected if sel is not None else None, "actuators": acts}
        if sel is not None:
            doc["sensor_model"]["selection"] = {"criterion": sel.criterion, "candidates": [
                {"model": c.model, "parameters": c.parameters, "chi2": c.chi2, "residuals": c.residuals,
                 "score": c.score} for c in sel.candidates]}
    if result.loss != "none":
        outl = []
        for o in result.outliers:
            path, row = _origin(counts, o.kind, o.row)
            outl.append({"kind": o.kind, "row": o.row, "file": path, "file_row": row, "chi2": o.chi2,
                         "threshold": o.threshold})
        doc["robust"] = {
            "loss": result.loss, "scale_sigma": result.loss_scale, "robust_scale": result.robust_scale,
            "outlier_alpha": result.outlier_alpha, "outliers": outl,
            "residual_scale": {sc.kind: {"scale_sigma": sc.scale, "range": list(sc.range),
                                         "residuals": sc.size, "stated": sc.stated, "agrees": sc.agrees,
                                         **({"note": note} if (note := sc.note()) else {})}
                               for sc in result.residual_scales},
            "scale_refreshes": result.scale_refreshes,
            "iterations": result.robust.iterations if result.robust is not None else 0,
        }
    if validation is not None:
        doc["validation"] = validation.to_dict()
    return doc


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Run the calibration described by the parsed ``args``; returns the exit status (0).

    The output is checked first (writable, none of the inputs), so a bad output path fails
    before the fit, and nothing is written when the calibration is refused.
    """
    _check(args)
    validate = list(args.validate or [])
    urdf = getattr(args, "urdf", None)
    inputs = [*args.measurements, *validate] + [
        p for p in (args.base_geometry, getattr(args, "geometry", None), urdf) if p
    ]
    check_output(args.output_toml, "--output-toml", inputs)  # the files named, before reading them
    base_path = args.base_geometry if args.base_geometry is not None else getattr(args, "geometry", None)
    base = Geometry.nominal() if base_path is None else Geometry.from_file(base_path)
    mset, counts = _load(list(args.measurements), base.leg_names)
    held_out = _load(validate, base.leg_names)[0] if validate else None
    # ... and the files they name (the URDF's meshes), before the fit
    check_output(args.output_toml, "--output-toml", inputs, base, urdf_files(urdf))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CalibrationWarning)
        result, validation = _fit(args, mset, base, held_out)
    notes = []
    for w in caught:  # the calibration's warnings: one line each, without the source line
        if issubclass(w.category, CalibrationWarning):
            notes.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    out = result.save(args.output_toml)
    report = ""
    if args.json:
        print(json.dumps({**_summary(result, out, counts, validation), "warnings": notes}, indent=2,
                         allow_nan=False))
    else:
        report = result.report()
        print(report)
        for o in result.outliers:
            path, row = _origin(counts, o.kind, o.row)
            print(f"  outlier {o.kind} row {o.row}: {path} {o.kind}.rows[{row}]")
        if validation is not None:
            print("\n".join(validation.lines()))
        print(f"calibrated geometry written to {out}")
    sys.stdout.flush()
    for note in notes:  # those the report does not already say
        if f"warning: {note}" not in report:
            print(f"smarpod-pin calibrate: warning: {note}", file=sys.stderr)
    return 0


def _fit(args: argparse.Namespace, mset: Any, base: Geometry, held_out: Any) -> tuple[Any, Any]:
    """The calibration of ``args`` and its validation on ``held_out`` (``None``: none)."""
    # Start-up: the fit's modules (scipy, the robot) load when the command runs, not with the CLI.
    from .identification import identify

    result = identify(
        mset, base,
        estimate=tuple(args.estimate) if args.estimate else ("*",),
        fix=tuple(args.fix) if args.fix else (),
        rtol=args.rank_rtol, tol=args.step_tol_sigma, max_iter=args.max_iter,
        progress=not args.no_progress, name=args.name, urdf=getattr(args, "urdf", None),
        auto_fix=not args.no_auto_fix,
        sensor_model=list(args.sensor_model) if args.sensor_model else None,
        sensor_selection=args.sensor_selection, loss=args.loss, loss_scale=args.loss_scale_sigma,
        outlier_alpha=args.outlier_alpha, gauge=args.gauge, cv_folds=args.cv_folds,
        robust_scale=args.robust_scale,
    )
    robust = args.robust_validation or args.loss != "none"
    return result, result.validate(held_out, robust=robust) if held_out is not None else None
