r"""What each assumed dimension decides, and what a measured one changes.

The model's verdicts rest on the named dimensions of the geometry file
(:mod:`smarpod_pin.dimensions`): the shapes that collide, the passive travel, the rotule tilt.
:func:`verdicts` gives the verdicts of one geometry that a dimension can move:

- the **single-axis ranges**: for each pose coordinate, the interval :math:`[s_{lo}, s_{hi}]`
  of reachable poses :math:`s\, e_k` connected to home (:func:`~smarpod_pin.workspace.ranges.axis_range`:
  a scan in steps of :data:`RANGE_STEP`, then bisection to :data:`RANGE_TOL`), and what ends it
  on each side (the **limiting part**: a pair of shapes, the passive travel, the rotule tilt or
  an actuator's travel);
- the **6-D workspace**: :math:`N` poses of a box :math:`B` (:data:`DEFAULT_BOX`, scrambled Sobol
  points, the same for every geometry of a study so that differences are not sampling noise),
  the reachable volume :math:`|B|\, \hat p` with its standard error over the scrambles
  [m^3 rad^3], and, among the poses within every actuator's travel, the fraction each other
  limit excludes (the passive travel, the rotule tilt, collisions; a pose may count under
  several).

:func:`study` computes them for the geometry, then for each of its **assumed** dimensions set in
turn to each of the values :attr:`DimensionSpec.study <smarpod_pin.dimensions.DimensionSpec.study>`
gives (a plausible range around the placeholder; a measured or datasheet dimension is not varied:
it is known). :func:`compare` puts two geometries side by side (a file with measured dimensions
against the placeholders, say): the dimensions that differ, both sets of verdicts, and the poses of
the sample whose verdict changed, with the reasons. The command line gives the same
(``smarpod-pin sensitivity``, ``smarpod-pin compare-geometry``), and the limits page of the
documentation shows the nominal study, written by :func:`update_page` and checked by the tests.

Every verdict is the model's, through :class:`~smarpod_pin.workspace.reachability.PoseEvaluator`
built from the geometry's parts as the robot builds them (the URDF parsed once for a study).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import dimensions as dims
from .. import resources
from .._validate import integer, option
from ..assembly import build_assembly, dressed_leg, load_leg
from ..atomic import write_text
from ..exceptions import GeometryFileError, InvalidInputError, LimitViolation
from ..geometry import Geometry
from ..leg_maps import LegAffineMaps
from ..limits import Limits
from ..units import DEG, MM
from .collisions import Collision, CollisionChecker
from .ranges import AXES, UNITS, axis_range
from .reachability import PoseEvaluator, Reachability
from .sampling import _check_box, estimate_volume, sample_box

#: Default box of the 6-D sample (6, 2) [m, rad]: just beyond the actuators' reach along each axis
#: (x, y +-6.5 mm, z +-3.6 mm, rx, ry +-14 deg, rz +-23 deg).
DEFAULT_BOX = np.array([[-6.5, 6.5], [-6.5, 6.5], [-3.6, 3.6]]) * MM
DEFAULT_BOX = np.vstack([DEFAULT_BOX, np.array([[-14.0, 14.0], [-14.0, 14.0], [-23.0, 23.0]]) * DEG])
#: Default number of sampled poses (8 scrambles of 4096 Sobol points).
DEFAULT_SAMPLES = 2**15
#: Default seed of the sample.
DEFAULT_SEED = 23
#: Scan steps and bisection tolerances of the single-axis ranges, per unit.
RANGE_STEP = {"m": 1e-4, "rad": 1e-3}
RANGE_TOL = {"m": 1e-7, "rad": 1e-6}
#: The limits whose exclusions a study counts (besides the actuators' travels, its denominator).
LIMITS: tuple[str, ...] = ("passive travel", "rotule tilt", "collisions")
#: Markers of the generated tables in a Markdown page (:func:`update_page`).
START, END = "<!-- sensitivity-table -->", "<!-- /sensitivity-table -->"


def _part(name: str) -> str:
    """A geometry object's name without its leg prefix and index: ``A_tangential_carriage_0`` ->
    ``tangential_carriage``."""
    return re.sub(r"_\d+$", "", re.sub(r"^[A-Za-z0-9]+_(?=.*_\d+$)", "", name))


def limiting(reach: Reachability) -> str:
    """What ends a range, from the verdict just beyond it: its first reason, short.

    ``"a vs b"`` for colliding shapes (without leg prefix), ``"passive travel"``, ``"rotule tilt"``,
    ``"radial travel"`` or ``"tangential travel"`` (an actuator's), ``"scan bound"`` when reachable.
    """
    if reach.ok:
        return "scan bound"
    r = reach.reasons[0]
    if isinstance(r, Collision):
        return f"{_part(r.first)} vs {_part(r.second)}"
    if isinstance(r, LimitViolation):
        return "rotule tilt" if r.joint == "rotule_tilt" else f"{r.joint} travel"
    return str(r)


@dataclass(frozen=True)
class AxisVerdict:
    """The single-axis range of one pose coordinate and what ends it.

    Attributes:
        axis: ``"x"`` ... ``"rz"``.
        unit: ``"m"`` or ``"rad"``.
        lower, upper: The range [m or rad].
        lower_by, upper_by: The limiting part on each side (:func:`limiting`).
        basis: What the limiting reasons rest on: ``(dimension, status)`` pairs of both sides.
    """

    axis: str
    unit: str
    lower: float
    upper: float
    lower_by: str
    upper_by: str
    basis: tuple[tuple[str, str], ...] = ()

    def text(self, digits: int | None = None) -> str:
        """``"+-12.07"`` (symmetric to the digits shown) or ``"-13.47 .. +11.82"``, in mm or deg."""
        f = 1 / MM if self.unit == "m" else 1 / DEG
        d = (3 if self.unit == "m" else 2) if digits is None else digits
        lo, hi = f"{self.lower * f:.{d}f}", f"{self.upper * f:.{d}f}"
        if lo.lstrip("-") == hi and lo.startswith("-"):
            return f"±{hi}"
        return f"{float(lo):+.{d}f} .. {float(hi):+.{d}f}"

    @property
    def limited_by(self) -> str:
        """``"a"`` when both sides end on the same kind of limit, else ``"a / b"``."""
        return self.lower_by if self.lower_by == self.upper_by else f"{self.lower_by} / {self.upper_by}"


@dataclass(frozen=True, eq=False)
class Verdicts:
    """The verdicts of one geometry that its dimensions can move (module docstring).

    Attributes:
        home_reasons: Why home is not reachable (empty: it is; the ranges are then empty).
        ranges: The single-axis ranges asked for.
        volume: The reachable 6-D volume [m^3 rad^3] of the sample, its standard error over the
            Sobol scrambles (``None`` without a sample).
        inside: Number of sampled poses within every actuator's travel.
        excluded: Fraction of those each of :data:`LIMITS` excludes.
        ok: (N,) bool, the reachability of each sampled pose.
        reasons: (N, K) bool, the exclusions of each pose, columns :attr:`labels`.
        labels: The reasons' labels (:attr:`BatchReachability.labels
            <smarpod_pin.workspace.reachability.BatchReachability.labels>`).
    """

    home_reasons: tuple[str, ...]
    ranges: tuple[AxisVerdict, ...]
    volume: tuple[float, float] | None
    inside: int
    excluded: dict[str, float]
    ok: NDArray = field(repr=False)
    reasons: NDArray = field(repr=False)
    labels: tuple[str, ...] = field(repr=False)

    @property
    def home_reachable(self) -> bool:
        """Home is reachable."""
        return not self.home_reasons

    def axis(self, name: str) -> AxisVerdict:
        """The range of coordinate ``name`` (``"x"`` ... ``"rz"``)."""
        for r in self.ranges:
            if r.axis == name:
                return r
        have = [r.axis for r in self.ranges]
        raise InvalidInputError(f"no range of {name!r} in these verdicts (axes: {have})")


def _columns(labels: Sequence[str]) -> dict[str, list[int]]:
    """The columns of the actuators' travels and of each of :data:`LIMITS`."""
    out: dict[str, list[int]] = {"actuators": [], **{k: [] for k in LIMITS}}
    for i, lab in enumerate(labels):
        if lab.startswith("collision "):
            out["collisions"].append(i)
        elif lab.startswith("rotule_tilt"):
            out["rotule tilt"].append(i)
        elif " passive " in f" {lab} ":
            out["passive travel"].append(i)
        elif lab != "clearance":
            out["actuators"].append(i)
    return out


def _evaluator(geometry: Geometry, urdf: Path, leg: tuple) -> PoseEvaluator:
    """The pose evaluator of ``geometry`` (as :class:`~smarpod_pin.robot.SmarPod` builds it), from the
    parsed leg."""
    asm = build_assembly(geometry, urdf, dressed_leg(geometry, leg))
    limits = Limits.from_model(asm, geometry.rotule_tilt_max)
    return PoseEvaluator.from_assembly(asm, LegAffineMaps.from_assembly(asm), limits, CollisionChecker(asm))


@dataclass(frozen=True, eq=False)
class _Sample:
    poses: NDArray
    replicate: NDArray
    box_volume: float


def _sample(box: ArrayLike | None, samples: int, seed: int) -> _Sample | None:
    if samples == 0:
        return None
    b = _check_box("box", DEFAULT_BOX if box is None else box, 6, "m, m, m, rad, rad, rad")
    pts, rep, _ = sample_box(b, samples, "sobol", seed)
    return _Sample(pts, rep, float(np.prod(b[:, 1] - b[:, 0])))


def _verdicts(ev: PoseEvaluator, axes: Sequence[str], sample: _Sample | None) -> Verdicts:
    home = ev.evaluate(np.zeros((1, 6))).reasons(0)
    ranges = []
    if home.ok:
        for name in axes:
            k = AXES.index(name)
            u = UNITS[k]
            lo, hi, b_lo, b_hi = axis_range(ev, k, "all", RANGE_STEP[u], RANGE_TOL[u])
            basis = tuple(dict.fromkeys((*b_lo.basis, *b_hi.basis)))
            ranges.append(AxisVerdict(name, u, lo, hi, limiting(b_lo), limiting(b_hi), basis))
    if sample is None:
        return Verdicts(tuple(str(r) for r in home.reasons), tuple(ranges), None, 0, {},
                        np.zeros(0, dtype=bool), np.zeros((0, 0), dtype=bool), ())
    # limits everywhere, collisions where the actuators allow the pose (elsewhere it is refused anyway)
    res = ev.evaluate(sample.poses, collisions="none")
    labels = res.labels
    cols = _columns(labels)
    v = res.violated  # a property that builds a new array: read once (here and below)
    inside = ~v[:, cols["actuators"]].any(axis=1)
    near = ev.evaluate(sample.poses[inside], collisions="all")
    v_in = near.violated
    v[inside] = v_in
    ok = np.zeros(len(v), dtype=bool)
    ok[inside] = near.ok
    n_in = int(inside.sum())
    excluded = {k: float(v_in[:, cols[k]].any(axis=1).mean()) if n_in else math.nan for k in LIMITS}
    est = estimate_volume(ok, sample.box_volume, "sobol", "m^3 rad^3", sample.replicate)
    return Verdicts(tuple(str(r) for r in home.reasons), tuple(ranges), (est.value, est.error), n_in,
                    excluded, ok, v, labels)


@dataclass(frozen=True, eq=False)
class _Setup:
    """What every geometry of a study or a comparison is judged with: the URDF parsed once, the
    axes checked, the one sample."""

    path: Path
    leg: tuple
    axes: tuple[str, ...]
    sample: _Sample | None
    samples: int
    seed: int

    def verdicts(self, geometry: Geometry) -> Verdicts:
        return _verdicts(_evaluator(geometry, self.path, self.leg), self.axes, self.sample)


def _setup(urdf: str | Path | None, axes: Iterable[str], samples: int, seed: int, box: ArrayLike | None,
           min_samples: int = 0) -> _Setup:
    path = resources.leg_urdf_path() if urdf is None else Path(urdf)
    axes = tuple(axes)
    for a in axes:
        option("axis", a, AXES)
    n, s = integer("samples", samples, lo=min_samples), integer("seed", seed, lo=0)
    return _Setup(path, load_leg(path), axes, _sample(box, n, s), n, s)


def verdicts(
    geometry: Geometry,
    urdf: str | Path | None = None,
    *,
    axes: Iterable[str] = AXES,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    box: ArrayLike | None = None,
) -> Verdicts:
    """The :class:`Verdicts` of ``geometry`` (module docstring).

    Args:
        geometry: The geometry.
        urdf: The one-leg URDF (default: the packaged one).
        axes: The coordinates whose single-axis ranges to compute (``()``: none).
        samples: Number of sampled poses (0: no 6-D sample).
        seed: Seed of the sample.
        box: Box of the sample (6, 2) [m, m, m, rad, rad, rad] (default :data:`DEFAULT_BOX`).
    """
    return _setup(urdf, axes, samples, seed, box).verdicts(geometry)


@dataclass(frozen=True, eq=False)
class Variant:
    """One dimension set to another value, and the verdicts that gives.

    Attributes:
        key: The dimension.
        value: Its value [m or rad] (a float, or a tuple for a vector).
        verdicts: The verdicts of the geometry with that value; ``None`` when the dimensions
            that result disagree (``error`` says why).
        error: Why the value cannot be (:func:`smarpod_pin.dimensions.problems`), else ``""``.
    """

    key: str
    value: float | tuple[float, ...]
    verdicts: Verdicts | None
    error: str = ""


@dataclass(frozen=True, eq=False)
class Study:
    """The verdicts of a geometry and of each assumed dimension varied (:func:`study`).

    Attributes:
        geometry: The geometry studied.
        nominal: Its verdicts.
        variants: One per dimension and value tried, in the order of :data:`smarpod_pin.dimensions.SPECS`.
        samples, seed: The 6-D sample.
    """

    geometry: Geometry
    nominal: Verdicts
    variants: tuple[Variant, ...]
    samples: int
    seed: int

    def rows(self) -> list[tuple[str, str, Verdicts | None, str]]:
        """``(dimension, value text, verdicts, error)``: the geometry's row first, then each variant's."""
        out: list[tuple[str, str, Verdicts | None, str]] = [("(the file's values)", "", self.nominal, "")]
        out += [(v.key, dims.value_text(v.key, v.value), v.verdicts, v.error) for v in self.variants]
        return out

    def markdown(self) -> str:
        """The study as Markdown: the nominal limiting parts, the ranges table, the workspace table."""
        return markdown(self)

    def __str__(self) -> str:
        return markdown(self)


def study(
    geometry: Geometry,
    urdf: str | Path | None = None,
    keys: Iterable[str] | None = None,
    *,
    axes: Iterable[str] = AXES,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    box: ArrayLike | None = None,
) -> Study:
    """Vary each assumed dimension of ``geometry`` over its study values (module docstring).

    Args:
        geometry: The geometry (its measured and datasheet dimensions stay as they are).
        urdf: The one-leg URDF (default: the packaged one), parsed once.
        keys: The dimensions to vary (default: every one whose status is ``"assumed"`` and that has
            study values); a key that is not assumed is varied too when named.
        axes, samples, seed, box: As :func:`verdicts`.
    """
    if keys is None:
        chosen = [s.key for s in dims.SPECS if s.study and geometry.status(s.key) == "assumed"]
    else:
        chosen = [option("dimension", k, dims.KEYS) for k in keys]
    run = _setup(urdf, axes, samples, seed, box)
    nominal = run.verdicts(geometry)
    out = []
    for key in chosen:
        for value in dims.SPEC[key].study:
            try:
                g = geometry.with_dimensions({key: value}, source="sensitivity study")
            except GeometryFileError as exc:
                out.append(Variant(key, value, None, exc.reason))
                continue
            out.append(Variant(key, value, run.verdicts(g)))
    return Study(geometry, nominal, tuple(out), run.samples, run.seed)


# -- comparison of two geometries -----------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Comparison:
    """Two geometries side by side (:func:`compare`).

    Attributes:
        first, second: The geometries.
        changed: ``(key, first's quantity, second's quantity)`` of every dimension that differs
            (value or status).
        verdicts: Both geometries' :class:`Verdicts`, on the same sample.
        lost: Indices of the sampled poses reachable with the first, not with the second.
        gained: Those reachable with the second only.
        lost_by: How many of :attr:`lost` each reason (of the second) excludes.
        gained_by: How many of :attr:`gained` each reason (of the first) excluded.
        poses: The sampled poses (N, 6) [m, rad].
    """

    first: Geometry
    second: Geometry
    changed: tuple[tuple[str, object, object], ...]
    verdicts: tuple[Verdicts, Verdicts]
    lost: NDArray = field(repr=False)
    gained: NDArray = field(repr=False)
    lost_by: dict[str, int] = field(repr=False)
    gained_by: dict[str, int] = field(repr=False)
    poses: NDArray = field(repr=False)

    def __str__(self) -> str:
        return comparison_text(self)


def _by(v: Verdicts, rows: NDArray) -> dict[str, int]:
    c = v.reasons[rows].sum(axis=0)
    return {lab: int(n) for lab, n in sorted(zip(v.labels, c), key=lambda t: -t[1]) if n}


def compare(
    first: Geometry,
    second: Geometry,
    urdf: str | Path | None = None,
    *,
    axes: Iterable[str] = AXES,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    box: ArrayLike | None = None,
) -> Comparison:
    """The dimensions of ``first`` and ``second`` that differ and the verdicts that changed.

    Both are judged on the same sample (``samples``, ``seed``, ``box`` as :func:`verdicts`); their
    kinematics may differ too (a calibrated file against the nominal one), the comparison is of
    what each model says.
    """
    run = _setup(urdf, axes, samples, seed, box, min_samples=1)
    va, vb = run.verdicts(first), run.verdicts(second)
    da, db = first.dimensions, second.dimensions
    changed = tuple(
        (k, first.quantities[f"dimensions.{k}"], second.quantities[f"dimensions.{k}"]) for k in dims.KEYS
        if (da[k], first.status(k)) != (db[k], second.status(k))
    )
    lost = np.flatnonzero(va.ok & ~vb.ok)
    gained = np.flatnonzero(vb.ok & ~va.ok)
    poses = run.sample.poses if run.sample is not None else np.zeros((0, 6))  # samples >= 1: a sample
    return Comparison(first, second, changed, (va, vb), lost, gained, _by(vb, lost), _by(va, gained), poses)


# -- text --------------------------------------------------------------------------------------
def _pct(x: float) -> str:
    return "-" if x != x else f"{100 * x:.1f} %"


def _volume_text(v: Verdicts) -> str:
    if v.volume is None:
        return "-"
    val, err = v.volume
    return f"{val / MM**3:.1f} ± {err / MM**3:.1f}"


def _range_cell(r: AxisVerdict, nominal: AxisVerdict | None) -> str:
    text = r.text()
    if nominal is not None and r.limited_by != nominal.limited_by:
        text += f" ({r.limited_by})"
    return text


def markdown(s: Study) -> str:
    """The Markdown of a :class:`Study`: what limits each axis with the file's values, then a table of
    the single-axis ranges (a range is followed by its limiting part where that differs from the
    file's) and a table of the 6-D workspace, one row per dimension value."""
    n = s.nominal
    lines = [f"With the file's values ({s.geometry.name}), each single-axis range ends on:", "",
             "| axis | range | limited by | rests on |", "| --- | --- | --- | --- |"]
    for r in n.ranges:
        u = "mm" if r.unit == "m" else "deg"
        rest = ", ".join(f"{k} ({st})" for k, st in r.basis) or "the actuators' travels (datasheet)"
        lines.append(f"| {r.axis} | {r.text()} {u} | {r.limited_by} | {rest} |")
    heads = [f"{r.axis} [{'mm' if r.unit == 'm' else 'deg'}]" for r in n.ranges]
    lines += ["", "Single-axis ranges as each assumed dimension takes another value (a range is followed by "
              "what ends it where that is not what ends the file's):", "",
              "| dimension | value | " + " | ".join(heads) + " |",
              "| --- | --- | " + " | ".join("---" for _ in heads) + " |"]
    for key, value, v, err in s.rows():
        if v is None:
            cells = [f"not a consistent geometry: {err}"] + [""] * (len(heads) - 1)
        elif not v.home_reachable:
            cells = ["home not reachable: " + "; ".join(v.home_reasons)] + [""] * (len(heads) - 1)
        else:
            cells = [_range_cell(r, nr) for r, nr in zip(v.ranges, n.ranges)]
        lines.append(f"| {key} | {value} | " + " | ".join(cells) + " |")
    if n.volume is not None:
        lines += ["", f"The 6-D workspace ({s.samples} poses of the box x, y +-6.5 mm, z +-3.6 mm, rx, ry "
                  "+-14 deg, rz +-23 deg, Sobol, seed "
                  f"{s.seed}): the reachable volume, and the share of the poses within every actuator's "
                  "travel that each other limit excludes:", "",
                  "| dimension | value | volume [mm^3 rad^3] | within the actuators' travels | "
                  "excluded by the passive travel | by the rotule tilt | by collisions |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for key, value, v, _ in s.rows():
            if v is None or v.volume is None:
                lines.append(f"| {key} | {value} | not a consistent geometry | | | | |")
                continue
            ex = v.excluded
            cells = [_volume_text(v), str(v.inside), *(_pct(ex[k]) for k in LIMITS)]
            lines.append(f"| {key} | {value} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def where(g: Geometry) -> str:
    """The file of ``g``: its path, or ``"the packaged nominal file"`` (no machine's folders in a report)."""
    return "the packaged nominal file" if g.path == str(resources.nominal_geometry_path()) else g.path


def comparison_text(c: Comparison) -> str:
    """A :class:`Comparison` as text: the dimensions that differ, the ranges and the workspace of
    both, the poses whose verdict changed and why."""
    a, b = c.verdicts
    lines = [f"{c.first.name} ({where(c.first)}) -> {c.second.name} ({where(c.second)})"]
    if c.changed:
        lines.append("dimensions that differ:")
        for key, qa, qb in c.changed:
            lines.append(f"  {key}: {dims.value_text(key, qa.value)} ({qa.status}) -> "
                         f"{dims.value_text(key, qb.value)} ({qb.status}; {qb.source})")
    else:
        lines.append("no dimension differs")
    for label, v in (("first", a), ("second", b)):
        if not v.home_reachable:
            lines.append(f"{label}: home not reachable: " + "; ".join(v.home_reasons))
    for ra, rb in zip(a.ranges, b.ranges):
        u = "mm" if ra.unit == "m" else "deg"
        same = ra.text() == rb.text() and ra.limited_by == rb.limited_by
        lines.append(f"  {ra.axis:2s} [{u}]: {ra.text()} ({ra.limited_by})"
                     + ("  unchanged" if same else f"  ->  {rb.text()} ({rb.limited_by})"))
    if a.volume is not None and b.volume is not None:
        lines.append(f"  6-D volume [mm^3 rad^3]: {_volume_text(a)} -> {_volume_text(b)}")
        for k in LIMITS:
            lines.append(f"  excluded by {k}: {_pct(a.excluded[k])} -> {_pct(b.excluded[k])} "
                         "(of the poses within the actuators' travels)")
        n = len(c.poses)
        lines.append(f"  of {n} sampled poses: {len(c.lost)} no longer reachable, {len(c.gained)} newly "
                     "reachable")
        for what, counts in (("no longer reachable", c.lost_by), ("newly reachable", c.gained_by)):
            top = Counter(counts).most_common(5)
            if top:
                lines.append(f"    {what}, by: " + "; ".join(f"{lab} ({k})" for lab, k in top))
    return "\n".join(lines) + "\n"


def update_page(page: str | Path, s: Study) -> bool:
    """Write the study's Markdown between the markers :data:`START` and :data:`END` of ``page``.

    Returns whether the page changed.

    Raises:
        InvalidInputError: the page lacks the markers.
    """
    p = Path(page)
    text = p.read_text(encoding="utf-8")
    if START not in text or END not in text:
        raise InvalidInputError(f"{p} has no {START} ... {END} markers")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{START}\n{s.markdown()}{END}{tail}"
    if new != text:
        write_text(p, new)
    return new != text


__all__ = [
    "DEFAULT_BOX",
    "DEFAULT_SAMPLES",
    "DEFAULT_SEED",
    "END",
    "LIMITS",
    "RANGE_STEP",
    "RANGE_TOL",
    "START",
    "AxisVerdict",
    "Comparison",
    "Study",
    "Variant",
    "Verdicts",
    "compare",
    "comparison_text",
    "limiting",
    "markdown",
    "study",
    "update_page",
    "verdicts",
    "where",
]
