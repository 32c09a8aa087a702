r"""Sampled workspaces: the orientation workspace at a fixed position, and the full 6-D one.

Samples fill a box of pose coordinates, :math:`B = \prod_j [l_j, u_j]`, by

- ``"grid"``: cell-centred grid (midpoint rule), :math:`k` points per axis;
- ``"random"``: independent uniform points;
- ``"sobol"``: :math:`R` independently scrambled Sobol sequences
  (:class:`scipy.stats.qmc.Sobol`) of :math:`2^m` points each (randomised quasi-Monte Carlo).

Every sample is judged by :class:`~smarpod_pin.workspace.reachability.PoseEvaluator`
(travel, rotule tilt, collisions), so each keeps its reasons of exclusion (which leg
and joint and which limit, or which colliding pair). The volume of the reachable set
:math:`W \subset B`, in the coordinates' own measure ([rad^3] for orientations,
[m^3 rad^3] in 6-D; Euler-angle coordinates, not the Haar measure), is estimated as

.. math:: \hat V = |B|\, \frac{1}{N} \sum_n \mathbf 1_W(s_n)

with its error: the binomial standard error :math:`|B| \sqrt{\hat p (1 - \hat p) / N}`
(random), the standard error over the :math:`R` scrambles
:math:`s(\hat V_r) / \sqrt{R}` (sobol), or, for a grid, half the volume of the cells
whose status differs from a face neighbour's (an indicator of the discretisation
error, not a statistical one).

Exact position volumes integrated over orientations: at each orientation the
travel-limit set of translations is a polytope of exact volume :math:`V_t(\theta)`
(:mod:`smarpod_pin.workspace.polytope`), so the 6-D volume is

.. math:: V = \int_{B_\theta} V_t(\theta)\, \mathbf 1[\mathrm{tilt}(\theta) \le \theta_{max}]\, d\theta,

estimated over orientation samples only (scrambled Sobol, standard error over the
scrambles): the position part is exact. Collisions are not part of this estimate.

Sweeps are cut into chunks, show a tqdm progress bar, and with a
``dask.distributed`` client run the same chunks on its workers; the samples are
drawn before and the results gathered in order, so both runs give identical arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import qmc

from .._validate import finite_array, flag, integer, length_array, option, within
from ..bounds import MAX_ANGLE, MAX_LENGTH
from ..exceptions import ArgumentTypeError, InvalidInputError
from ..limits import rotule_tilt
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from ..progress import tqdm
from ..rotations import matrices
from ..units import DEG, MM
from .polytope import volumes_batch
from .reachability import COLLISION_MODES, BatchReachability, PoseEvaluator

METHODS: tuple[str, ...] = ("sobol", "random", "grid")
#: Default box of orientations (3, 2) [rad]: +-30 deg about each axis.
DEFAULT_ANGLE_BOX = np.array([[-30.0, 30.0]] * 3) * DEG
#: Default box of translations (3, 2) [m]: +-8 mm in x, y and +-5 mm in z.
DEFAULT_TRANSLATION_BOX = np.array([[-8.0, 8.0], [-8.0, 8.0], [-5.0, 5.0]]) * MM


@dataclass(frozen=True)
class VolumeEstimate:
    """A volume estimate and its error.

    Attributes:
        value: The estimate, in ``unit``.
        error: Its error, in ``unit`` (see ``error_kind``).
        error_kind: What ``error`` is (binomial standard error, standard error over
            scrambles or orientation samples, or the grid's boundary indicator).
        n: Number of samples.
        unit: Unit of the volume (``"rad^3"``, ``"m^3 rad^3"``, ``"m^3"``).
    """

    value: float
    error: float
    error_kind: str
    n: int
    unit: str

    def __str__(self) -> str:
        return f"{self.value:.6g} +- {self.error:.2g} {self.unit} ({self.error_kind}, n = {self.n})"


def _check_box(name: str, box: ArrayLike, d: int, unit: str) -> NDArray:
    """A box (d, 2) [``unit``]: finite, lengths within MAX_LENGTH and angles within MAX_ANGLE
    (``unit`` lists the rows' units, or one for all), min < max."""
    b = finite_array(name, box, (d, 2), f"({d}, 2) [{unit}]: rows coordinates, columns min, max")
    units = [u.strip() for u in unit.split(",")] * (d if "," not in unit else 1)
    for k, u in enumerate(units[:d]):
        within(f"{name}[{k}]", b[k], MAX_ANGLE if u == "rad" else MAX_LENGTH, u)
    if np.any(b[:, 0] >= b[:, 1]):
        raise InvalidInputError(f"{name} rows must have min < max, got {b.tolist()} [{unit}]")
    return b


#: Largest sample count of one sweep (about 10 GB of poses and verdicts): beyond, split it.
MAX_SAMPLES: int = 10**8


def sample_box(
    box: NDArray, n: int, method: str = "sobol", seed: int = 0, replicates: int = 8
) -> tuple[NDArray, NDArray, tuple[int, ...] | None]:
    """Points in ``box`` (d, 2).

    Returns:
        ``points`` (N, d), ``replicate`` (N,) (the scramble of each Sobol point, else 0),
        and the grid shape (``k`` per axis, ``k = round(n ** (1/d))``, at least 2) or ``None``.
        Sobol draws ``replicates`` scrambles of :math:`2^m` points, the smallest power of two
        with :math:`R\\,2^m \\ge n`.
    """
    option("method", method, METHODS)
    n = integer("n", n, lo=1, hi=MAX_SAMPLES)
    seed = integer("seed", seed, lo=0, hi=2**63 - 1)
    d = box.shape[0]
    lo, hi = box[:, 0], box[:, 1]
    if method == "grid":
        k = max(2, round(n ** (1.0 / d)))
        axes = [lo[j] + (np.arange(k) + 0.5) * (hi[j] - lo[j]) / k for j in range(d)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
        return pts, np.zeros(len(pts), dtype=int), (k,) * d
    if method == "random":
        u = np.random.default_rng(seed).random((n, d))
        return lo + u * (hi - lo), np.zeros(n, dtype=int), None
    R = integer("replicates", replicates, lo=2, hi=MAX_SAMPLES)
    m = max(1, math.ceil(math.log2(math.ceil(n / R))))
    seeds = np.random.SeedSequence(seed).spawn(R)
    u = np.concatenate(
        [qmc.Sobol(d, scramble=True, seed=np.random.default_rng(s)).random_base2(m) for s in seeds]
    )
    rep = np.repeat(np.arange(R), 2**m)
    return lo + u * (hi - lo), rep, None


def estimate_volume(
    ok: NDArray,
    box_volume: float,
    method: str,
    unit: str,
    replicate: NDArray | None = None,
    grid_shape: tuple[int, ...] | None = None,
) -> VolumeEstimate:
    """Volume of the set ``{ok}`` in a box of volume ``box_volume``, with its error (see the module)."""
    ok = np.asarray(ok, dtype=bool)
    n = ok.size
    if method == "sobol":
        rep = np.zeros(n, dtype=int) if replicate is None else np.asarray(replicate)
        groups = np.unique(rep)
        v = np.array([box_volume * ok[rep == g].mean() for g in groups])
        err = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
        return VolumeEstimate(float(v.mean()), err, f"standard error over {len(v)} Sobol scrambles", n, unit)
    p = float(ok.mean())
    if method == "random":
        err = box_volume * math.sqrt(p * (1.0 - p) / n)
        return VolumeEstimate(box_volume * p, err, "binomial standard error", n, unit)
    if grid_shape is None:
        raise InvalidInputError("a grid estimate needs the grid shape")
    g = ok.reshape(grid_shape)
    boundary = np.zeros(g.shape, dtype=bool)
    for ax in range(g.ndim):
        diff = np.diff(g, axis=ax)
        lo = [slice(None)] * g.ndim
        hi = [slice(None)] * g.ndim
        lo[ax] = slice(0, -1)
        hi[ax] = slice(1, None)
        boundary[tuple(lo)] |= diff
        boundary[tuple(hi)] |= diff
    err = 0.5 * box_volume * boundary.sum() / n
    kind = "grid: half the volume of the boundary cells (not statistical)"
    return VolumeEstimate(box_volume * p, float(err), kind, n, unit)


# -- chunked execution, locally or on a Dask cluster -------------------------------------
def run_chunks(
    fn: Callable[..., Any],
    chunks: Sequence[Any],
    kwargs: dict[str, Any],
    client: Any = None,
    progress: bool = True,
    desc: str = "",
    scatter: dict[str, Any] | None = None,
) -> list[Any]:
    """``[fn(c, **kwargs, **scatter) for c in chunks]``, with a progress bar; on ``client`` if given.

    With a ``dask.distributed`` client, the ``scatter`` objects are broadcast to the
    workers once, each chunk is one task, and the results come back in the order of
    ``chunks``.
    """
    progress = flag("progress", progress)
    if client is not None and not callable(getattr(client, "submit", None)):
        raise ArgumentTypeError("client", client, "a dask.distributed Client (or None)")
    extra = dict(scatter or {})
    if client is None:
        out = []
        for c in tqdm(chunks, desc=desc, disable=not progress, unit="chunk"):
            out.append(fn(c, **kwargs, **extra))
        return out
    from distributed import as_completed

    remote = {k: client.scatter(v, broadcast=True, hash=False) for k, v in extra.items()}
    futures = client.map(fn, list(chunks), pure=False, **kwargs, **remote)
    for _ in tqdm(as_completed(futures), total=len(futures), desc=desc, disable=not progress, unit="chunk"):
        pass
    return client.gather(futures)


def _chunks(a: NDArray, size: int) -> list[NDArray]:
    size = integer("chunk_size", size, lo=1, hi=MAX_SAMPLES)
    return [a[s : s + size] for s in range(0, len(a), size)] or [a]


def _evaluate_chunk(
    poses: NDArray, evaluator: PoseEvaluator, options: PoseOptions, collisions: str
) -> BatchReachability:
    return evaluator.evaluate(poses, options, collisions)


def _volumes_chunk(angles: NDArray, evaluator: PoseEvaluator, options: PoseOptions, box: Any) -> NDArray:
    return volumes_batch(evaluator, angles, options, box)


@dataclass(frozen=True, eq=False)
class WorkspaceSample:
    """A sampled workspace: the samples, each one's verdict and reasons, and the volume.

    Attributes:
        kind: ``"orientation"`` (angles at a fixed position) or ``"6d"``.
        points: Sampled coordinates (N, d): angles [rad], or full poses [m, rad].
        poses: The poses (N, 6) [m, rad] judged.
        result: Verdict and reasons of every sample.
        box: The sampled box (d, 2).
        method: ``"sobol"``, ``"random"`` or ``"grid"``.
        replicate: Scramble of each sample (Sobol), else zeros.
        grid_shape: Points per axis of a grid, else ``None``.
        volume: Volume of the reachable set in the box (every limit, and collisions as checked).
        volume_within_limits: Volume of the set within travel and tilt limits (no collisions).
        unit: Unit of the volumes.
    """

    kind: str
    points: NDArray = field(repr=False)
    poses: NDArray = field(repr=False)
    result: BatchReachability = field(repr=False)
    box: NDArray
    method: str
    replicate: NDArray = field(repr=False)
    grid_shape: tuple[int, ...] | None
    volume: VolumeEstimate
    volume_within_limits: VolumeEstimate
    unit: str

    @property
    def ok(self) -> NDArray:
        """(N,) bool: the reachable samples."""
        return self.result.ok

    def counts(self) -> dict[str, int]:
        """Samples excluded by each reason (a sample may count under several)."""
        return self.result.counts()

    def reasons(self, k: int) -> Any:
        """:class:`~smarpod_pin.workspace.reachability.Reachability` of sample ``k``."""
        return self.result.reasons(k)

    def estimate(self, mask: NDArray) -> VolumeEstimate:
        """Volume of any subset ``mask`` (N,) bool of the box, with the same estimator."""
        return estimate_volume(mask, float(np.prod(np.diff(self.box, axis=1))), self.method, self.unit,
                               self.replicate, self.grid_shape)


def _sweep(
    evaluator: PoseEvaluator,
    kind: str,
    points: NDArray,
    poses: NDArray,
    box: NDArray,
    method: str,
    replicate: NDArray,
    grid_shape: tuple[int, ...] | None,
    unit: str,
    options: PoseOptions,
    collisions: str,
    chunk_size: int,
    client: Any,
    progress: bool,
) -> WorkspaceSample:
    option("collisions", collisions, COLLISION_MODES)
    parts = run_chunks(
        _evaluate_chunk,
        _chunks(poses, chunk_size),
        {"options": options, "collisions": collisions},
        client,
        progress,
        f"{kind} workspace",
        {"evaluator": evaluator},
    )
    result = BatchReachability.concatenate(parts)
    vb = float(np.prod(np.diff(box, axis=1)))
    return WorkspaceSample(
        kind=kind,
        points=points,
        poses=poses,
        result=result,
        box=box,
        method=method,
        replicate=replicate,
        grid_shape=grid_shape,
        volume=estimate_volume(result.ok, vb, method, unit, replicate, grid_shape),
        volume_within_limits=estimate_volume(result.within_limits, vb, method, unit, replicate, grid_shape),
        unit=unit,
    )


def orientation_workspace(
    evaluator: PoseEvaluator,
    position: ArrayLike = (0.0, 0.0, 0.0),
    angle_box: ArrayLike | None = None,
    n: int = 4096,
    method: str = "sobol",
    seed: int = 0,
    replicates: int = 8,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    collisions: str = "all",
    chunk_size: int = 4096,
    client: Any = None,
    progress: bool = True,
) -> WorkspaceSample:
    """Orientation workspace at the fixed pose translation ``position`` (3,) [m].

    Args:
        evaluator: The robot's :class:`~smarpod_pin.workspace.reachability.PoseEvaluator`.
        position: Pose translation ``(x, y, z)`` [m].
        angle_box: Box of ``(rx, ry, rz)`` (3, 2) [rad]; default :data:`DEFAULT_ANGLE_BOX`.
        n: Number of samples (a grid takes ``round(n ** (1/3))`` per axis; Sobol rounds
            up to ``replicates`` powers of two).
        method: ``"sobol"``, ``"random"`` or ``"grid"``.
        seed: Seed of the random and Sobol samples.
        replicates: Sobol scrambles (for the error estimate).
        options: How the poses are read (convention and pivot, :class:`~smarpod_pin.pose.PoseOptions`).
        collisions: ``"all"``, ``"feasible"`` (only samples within every limit) or ``"none"``.
        chunk_size: Samples per chunk (one task each on a Dask cluster).
        client: Optional ``dask.distributed.Client``.
        progress: Show a tqdm progress bar.

    Returns:
        The samples with their verdicts and reasons, and the volume [rad^3].
    """
    pos = length_array("position", position, (3,), "(3,) [m]")
    box = _check_box("angle_box", DEFAULT_ANGLE_BOX if angle_box is None else angle_box, 3, "rad")
    pts, rep, shape = sample_box(box, n, method, seed, replicates)
    poses = np.hstack([np.broadcast_to(pos, pts.shape), pts])
    return _sweep(evaluator, "orientation", pts, poses, box, method, rep, shape, "rad^3",
                  options, collisions, chunk_size, client, progress)


def workspace_6d(
    evaluator: PoseEvaluator,
    box: ArrayLike | None = None,
    n: int = 16384,
    method: str = "sobol",
    seed: int = 0,
    replicates: int = 8,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    collisions: str = "all",
    chunk_size: int = 4096,
    client: Any = None,
    progress: bool = True,
) -> WorkspaceSample:
    """The full 6-D workspace sampled in ``box`` (6, 2) [m, m, m, rad, rad, rad].

    Default box: :data:`DEFAULT_TRANSLATION_BOX` times :data:`DEFAULT_ANGLE_BOX`. Other
    arguments as :func:`orientation_workspace`; the volume is in [m^3 rad^3].
    """
    default = np.vstack([DEFAULT_TRANSLATION_BOX, DEFAULT_ANGLE_BOX])
    b = _check_box("box", default if box is None else box, 6, "m, m, m, rad, rad, rad")
    pts, rep, shape = sample_box(b, n, method, seed, replicates)
    return _sweep(evaluator, "6d", pts, pts.copy(), b, method, rep, shape, "m^3 rad^3",
                  options, collisions, chunk_size, client, progress)


@dataclass(frozen=True, eq=False)
class IntegratedVolume:
    """6-D volume from exact position volumes integrated over orientation samples.

    Attributes:
        volume: The 6-D volume [m^3 rad^3] of travel- and tilt-feasible poses, with its error.
        angles: Orientation samples (K, 3) [rad].
        position_volumes: Exact volume (K,) [m^3] of the travel-limit polytope at each
            (clipped to ``translation_box`` if given).
        tilt_ok: (K,) bool: the orientation's rotule tilt is within its limit.
        replicate: Scramble of each orientation sample.
        angle_box: The orientation box (3, 2) [rad].
        translation_box: The translation box (3, 2) [m] or ``None`` (whole polytopes).
    """

    volume: VolumeEstimate
    angles: NDArray = field(repr=False)
    position_volumes: NDArray = field(repr=False)
    tilt_ok: NDArray = field(repr=False)
    replicate: NDArray = field(repr=False)
    angle_box: NDArray
    translation_box: NDArray | None


def integrated_volume(
    evaluator: PoseEvaluator,
    angle_box: ArrayLike | None = None,
    n: int = 1024,
    translation_box: ArrayLike | None = None,
    method: str = "sobol",
    seed: int = 0,
    replicates: int = 8,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    chunk_size: int = 256,
    client: Any = None,
    progress: bool = True,
) -> IntegratedVolume:
    """6-D volume [m^3 rad^3] of the travel- and tilt-feasible poses, exact in position.

    Args:
        evaluator: The robot's pose evaluator.
        angle_box: Orientation box (3, 2) [rad]; default :data:`DEFAULT_ANGLE_BOX`.
        n: Orientation samples (Sobol: rounded up to ``replicates`` powers of two).
        translation_box: Clip each polytope to this box (3, 2) [m]; ``None``: whole polytopes.
        method: ``"sobol"`` (standard error over scrambles) or ``"random"`` (standard
            error of the mean of the orientation samples).
        seed, replicates, options, chunk_size, client, progress:
            as :func:`orientation_workspace`.
    """
    option("method", method, ("sobol", "random"))
    box = _check_box("angle_box", DEFAULT_ANGLE_BOX if angle_box is None else angle_box, 3, "rad")
    tbox = None if translation_box is None else _check_box("translation_box", translation_box, 3, "m")
    ang, rep, _ = sample_box(box, n, method, seed, replicates)
    parts = run_chunks(
        _volumes_chunk,
        _chunks(ang, chunk_size),
        {"options": options, "box": tbox},
        client,
        progress,
        "position volumes",
        {"evaluator": evaluator},
    )
    vols = np.concatenate(parts)
    tilt_ok = rotule_tilt(matrices(ang, options.convention)) <= evaluator.limits.accept_tilt
    f = np.where(tilt_ok, vols, 0.0)
    vb = float(np.prod(np.diff(box, axis=1)))
    k = len(f)
    if method == "sobol":
        v = np.array([vb * f[rep == g].mean() for g in np.unique(rep)])
        est = VolumeEstimate(float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))),
                             f"standard error over {len(v)} Sobol scrambles of orientations",
                             k, "m^3 rad^3")
    else:
        est = VolumeEstimate(vb * float(f.mean()), vb * float(f.std(ddof=1) / math.sqrt(k)),
                             "standard error of the mean over orientation samples", k, "m^3 rad^3")
    return IntegratedVolume(est, ang, vols, tilt_ok, rep, box, tbox)
