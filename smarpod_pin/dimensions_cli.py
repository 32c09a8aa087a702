"""Command line of the named dimensions: ``dimensions``, ``sensitivity``, ``compare-geometry``.

- ``smarpod-pin dimensions`` lists the geometry's dimensions (value, status, source, what each
  sizes, plausible range) and what is derived from them (the rail's length, the socket, the limits);
- ``smarpod-pin sensitivity`` varies each assumed dimension over its study values and prints
  what moves, as Markdown tables (:func:`smarpod_pin.workspace.sensitivity.study`;
  ``--update-page docs/limits.md`` writes them into the documentation's limits page);
- ``smarpod-pin compare-geometry OTHER.toml`` compares the geometry (``--geometry``, default the
  nominal one) with another file, a measured one say: the dimensions that differ and the verdicts
  that changed (:func:`smarpod_pin.workspace.sensitivity.compare`).

Each answers a question with a report: exit status 0 (2 for a bad request, as every command).
Lengths are printed in mm, angles in deg; ``--json`` gives SI values with their units.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import dimensions as dims
from .geometry import Geometry
from .units import DEG as _DEG
from .units import MM as _MM


def _json(doc: object) -> str:
    """``doc`` as strict JSON (``json`` loaded when JSON is printed: start-up)."""
    import json

    return json.dumps(doc, allow_nan=False)


def _geometry(args: argparse.Namespace) -> Geometry:
    return Geometry.nominal() if args.geometry is None else Geometry.from_file(args.geometry)


def cmd_dimensions(args: argparse.Namespace) -> int:
    """List the dimensions and what derives from them."""
    g = _geometry(args)
    d = g.dimensions
    s = dims.socket(d)
    lo, hi = d["passive_travel"]
    derived = {
        "slide_rail_length": (dims.rail_length(d), "m",
                              "slide_block_size[0] + passive_travel[1] - passive_travel[0]"),
        "socket_opening_radius": (s.opening_radius, "m",
                                  "rotule_radius sin(rotule_tilt_max + asin(neck radius / ball radius))"),
        "socket_rim_depth": (s.rim_depth, "m", "the rim below the ball centre"),
        "socket_height": (s.height, "m", "platform_clearance + socket_rim_depth"),
        "passive_travel": ((lo, hi), "m", "the passive joints' limits"),
        "rotule_tilt_max": (g.rotule_tilt_max, "rad", "the sockets' contact with the necks"),
    }
    if args.json:
        rows = [{"key": k, "value": q.value, "unit": "m" if dims.SPEC[k].kind == "length" else "rad",
                 "status": q.status, "source": q.source, "sizes": list(dims.SPEC[k].sizes),
                 "plausible": list(dims.SPEC[k].plausible)}
                for k in dims.KEYS for q in (g.quantities[f"dimensions.{k}"],)]
        out = {k: {"value": v, "unit": u, "from": w} for k, (v, u, w) in derived.items()}
        print(_json({"geometry": g.name, "path": g.path, "dimensions": rows, "derived": out}))
        return 0
    from .workspace.sensitivity import where

    print(f"dimensions of {g.name} ({where(g)}):")
    width = max(len(k) for k in (*dims.KEYS, *derived))
    for k in dims.KEYS:
        q = g.quantities[f"dimensions.{k}"]
        text, (_, f) = dims.value_text(k, q.value), dims.SHOWN_UNITS[dims.SPEC[k].kind]
        plo, phi = dims.SPEC[k].plausible
        print(f"  {k:<{width}}  {text:<20} {q.status:<9} sizes {', '.join(dims.SPEC[k].sizes)}; "
              f"plausible {plo / f:g} .. {phi / f:g}; {q.source}")
    print("derived:")
    for k, (v, unit, why) in derived.items():
        f, u = (_MM, "mm") if unit == "m" else (_DEG, "deg")
        text = f"{v[0] / f:+g} .. {v[1] / f:+g} {u}" if isinstance(v, tuple) else f"{v / f:.6g} {u}"
        print(f"  {k:<{width}}  {text:<20} ({why})")
    return 0


def _study_options(p: argparse.ArgumentParser) -> None:
    # start-up: the defaults are the study's (smarpod_pin.workspace.sensitivity), read when a command runs
    p.add_argument("--axes", nargs="+", default=None, metavar="AXIS",
                   help="the single-axis ranges to compute (default: x y z rx ry rz)")
    p.add_argument("--samples", type=int, default=None,
                   help="poses of the 6-D sample (default 32768; 0: none, for sensitivity)")
    p.add_argument("--seed", type=int, default=None, help="seed of the sample (default 23)")


def _study_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The study's options that were given (the others keep the study's defaults)."""
    return {k: getattr(args, k) for k in ("axes", "samples", "seed") if getattr(args, k) is not None}


def _verdicts_json(v: Any) -> dict[str, Any]:
    return {
        "home_reachable": v.home_reachable, "home_reasons": list(v.home_reasons),
        "ranges": {r.axis: {"lower": r.lower, "upper": r.upper, "unit": r.unit, "lower_by": r.lower_by,
                            "upper_by": r.upper_by, "rests_on": [list(b) for b in r.basis]}
                   for r in v.ranges},
        "volume_m3_rad3": None if v.volume is None else list(v.volume),
        "within_actuator_travels": v.inside, "excluded": v.excluded,
    }


def cmd_sensitivity(args: argparse.Namespace) -> int:
    """What each assumed dimension decides."""
    from .workspace.sensitivity import study

    s = study(_geometry(args), args.urdf, args.keys, **_study_kwargs(args))
    if args.update_page is not None:
        from .workspace.sensitivity import update_page

        changed = update_page(args.update_page, s)
        print(f"{args.update_page}: {'updated' if changed else 'unchanged'}")
        return 0
    if args.json:
        print(_json({"geometry": s.geometry.name, "nominal": _verdicts_json(s.nominal),
                          "variants": [{"key": v.key, "value": v.value, "error": v.error,
                                        "verdicts": v.verdicts and _verdicts_json(v.verdicts)}
                                       for v in s.variants]}))
        return 0
    print(s.markdown(), end="")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """The dimensions and verdicts that differ from ``--geometry`` to ``OTHER``."""
    from .workspace.sensitivity import compare

    c = compare(_geometry(args), Geometry.from_file(args.other), args.urdf, **_study_kwargs(args))
    if args.json:
        print(_json({
            "first": c.first.path, "second": c.second.path,
            "changed": [{"key": k, "first": {"value": a.value, "status": a.status, "source": a.source},
                         "second": {"value": b.value, "status": b.status, "source": b.source}}
                        for k, a, b in c.changed],
            "verdicts": [_verdicts_json(v) for v in c.verdicts],
            "no_longer_reachable": len(c.lost), "newly_reachable": len(c.gained),
            "no_longer_reachable_by": c.lost_by, "newly_reachable_by": c.gained_by,
        }))
        return 0
    print(c, end="")
    return 0


def add_commands(add: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """Register ``dimensions``, ``sensitivity`` and ``compare-geometry`` with ``add(name, help)``
    (the main parser's: it gives them the global options)."""
    p = add("dimensions", "the geometry's named dimensions (value, status, source) and what they make")
    p.add_argument("--json", action="store_true", help="JSON output (SI values and units)")
    p.set_defaults(func=cmd_dimensions)

    p = add("sensitivity", "vary each assumed dimension: the single-axis ranges and 6-D workspace it gives")
    p.add_argument("--keys", nargs="+", default=None, metavar="KEY",
                   help="the dimensions to vary (default: every assumed one)")
    _study_options(p)
    p.add_argument("--update-page", type=Path, default=None, metavar="PAGE.md",
                   help="write the tables between the page's <!-- sensitivity-table --> markers instead")
    p.add_argument("--json", action="store_true", help="JSON output (SI values and units)")
    p.set_defaults(func=cmd_sensitivity)

    p = add("compare-geometry", "the dimensions and verdicts that differ from --geometry to another file")
    p.add_argument("other", type=Path, metavar="OTHER.toml",
                   help="the other geometry file (one with measured dimensions, say)")
    _study_options(p)
    p.add_argument("--json", action="store_true", help="JSON output (SI values and units)")
    p.set_defaults(func=cmd_compare)


__all__ = ["add_commands", "cmd_compare", "cmd_dimensions", "cmd_sensitivity"]
