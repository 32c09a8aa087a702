r"""Singularities in the sense of Gosselin and Angeles (1990): classification, measure, search.

Velocity equation
-----------------
Each leg moves its rotule by :math:`\dot p_i = a_{r,i} \dot q_{r,i} + a_{t,i} \dot q_{t,i}
+ u_i \dot q_{p,i}`, and the rotule is a platform point,
:math:`\dot p_i = v_c + \omega \times \rho_i` with :math:`\rho_i = p_i - c`. Projecting on an
orthonormal basis :math:`N_i` (2, 3) of the plane orthogonal to the passive slide
:math:`u_i` eliminates the passive rate and leaves six equations

.. math::

    A\,\nu = B\,\dot q_a, \qquad
    A = \begin{bmatrix} N_i & N_i [\rho_i]_\times^\top \end{bmatrix}_{i = A, B, C}
    \ (6, 6), \qquad
    B = \mathrm{diag}_i\big(N_i [a_{r,i}\ a_{t,i}]\big)\ (6, 6),

(rows :math:`n^\top v_c + (\rho_i \times n)^\top \omega`), and :math:`J = B^{-1} A`
(:mod:`smarpod_pin.velocity`).

- **Type I (serial)**: :math:`\det B = 0`, i.e. a leg's own map :math:`M_i = [a_r\ a_t\ u]`
  is singular (its three axes coplanar): the leg loses a direction of motion of its
  rotule, and some actuator rate moves nothing. The legs are prismatic, so :math:`M_i`
  and :math:`B` are **constant**: a geometry has type I singularities everywhere or
  nowhere. The nominal one has :math:`|\det M_i| = \sin\alpha = 1/2`: none.
- **Type II (parallel)**: :math:`\det A = 0`: with the actuators locked
  (:math:`\dot q_a = 0`) each rotule can still slide along :math:`u_i` and the platform
  gains the twists :math:`\nu \in \ker A`; there the direct geometric model has a double
  root (two assembly modes merge). :math:`A` depends on the orientation only: changing
  the reference point or translating the platform multiplies it by a unimodular matrix
  (:math:`\rho_i = R (p_{0,i} - c_0)` for a relative pivot), so the singular set is a
  surface in :math:`SO(3)`, the same for every translation.

Scale-consistent measure
------------------------
:math:`A` mixes dimensionless columns (:math:`v_c`) with columns in metres
(:math:`\omega`). With a characteristic length :math:`L` (default: the rotule
circumradius :math:`e`), the normalised twist :math:`(v_c, L\omega)` makes
:math:`A_L = A\,\mathrm{diag}(I, I/L)` and :math:`J_L = J\,\mathrm{diag}(I, I/L)`
dimensionless. The measures are the smallest singular value :math:`\sigma_{min}(A_L)`
(distance to a type II singularity: the smallest perturbation of :math:`A_L` in the
spectral norm that makes it singular) and the condition number
:math:`\kappa_2(J_L) = \sigma_{max}/\sigma_{min}` of the actuator Jacobian; for type I,
:math:`\sigma_{min}` of each leg's block of :math:`B` (axes normalised to unit length).

Search
------
The datasheet workspace is the box :math:`|x_k| \le h_k` about home, :math:`h_k` half the
datasheet full travels. Since type II depends on the orientation only, the search casts
rays :math:`r(s) = s\,\mathrm{diag}(h_{rot})\, d` in the angle space
(:math:`\|d\|_\infty = 1`, so :math:`s = 1` is the box's surface) and finds the first sign
change of :math:`\det A_L` along each (scan, then bisection), then refines the most
critical directions locally. :math:`s^\star` is how far, in multiples of the datasheet
box, the singularity lies along that ray; the smallest one found, the **margin**, bounds
from above the largest singularity-free scaling of the datasheet box. Singularities of
even multiplicity (touching without a sign change) and double crossings within one scan
step are not seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array, flag, integer, positive, real
from .compiled import map_rows, pose_codes, pose_kernels
from .exceptions import InvalidInputError
from .leg_maps import LegAffineMaps
from .limits import Limits, rotule_tilt
from .pose import DEFAULT_POSE_OPTIONS, PoseOptions, poses_array
from .rotations import check_convention, matrices
from .velocity import joint_rate_matrices, length_scaled, offsets_batch

#: Singularity kinds returned by :attr:`SingularityClass.kind`.
KINDS: tuple[str, ...] = ("regular", "type I", "type II", "type I and II")


# -- matrices ------------------------------------------------------------------------------
def slide_normals(maps: LegAffineMaps) -> NDArray:
    """Orthonormal bases :math:`N_i` (3, 2, 3) of the planes orthogonal to the passive slides."""
    u = maps.axes[:, :, 2] / np.linalg.norm(maps.axes[:, :, 2], axis=1, keepdims=True)
    # the right singular vectors of u^T beyond the first span u's orthogonal complement
    _, _, Vt = np.linalg.svd(u[:, None, :])
    return Vt[:, 1:, :]


def gosselin_angeles(maps: LegAffineMaps, rho: NDArray) -> tuple[NDArray, NDArray]:
    """Matrices ``A`` (N, 6, 6) and ``B`` (6, 6) of :math:`A \\nu = B \\dot q_a`.

    Args:
        maps: The legs' affine maps.
        rho: Rotule offsets from the reference point (N, 3, 3) [m].

    Returns:
        ``A`` [-, m] (columns :math:`v_c`, then :math:`\\omega`) and ``B`` [-]
        (block-diagonal, columns A radial, A tangential, B radial, ...).
    """
    Nrm = slide_normals(maps)  # (3 legs, 2, 3)
    A = np.empty((rho.shape[0], 3, 2, 6))
    A[..., :3] = Nrm
    A[..., 3:] = np.cross(rho[:, :, None, :], Nrm[None])
    B = np.zeros((6, 6))
    for i in range(3):
        B[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = Nrm[i] @ maps.axes[i][:, :2]
    return A.reshape(-1, 6, 6), B


def _unit_columns(M: NDArray) -> NDArray:
    return M / np.linalg.norm(M, axis=0, keepdims=True)


def serial_measure(maps: LegAffineMaps) -> NDArray:
    """Type I measure (3,) [-]: :math:`\\sigma_{min}` of each leg's block :math:`N_i [a_r\\ a_t]`.

    Axes normalised to unit length; zero where the leg's three axes are coplanar. For
    prismatic legs it does not depend on the pose.
    """
    Nrm = slide_normals(maps)
    out = np.empty(3)
    for i in range(3):
        out[i] = np.linalg.svd(Nrm[i] @ _unit_columns(maps.axes[i][:, :2]), compute_uv=False)[-1]
    return out


# -- measures and classification -------------------------------------------------------------
@dataclass(frozen=True)
class SingularityMeasure:
    """Scale-consistent distances to singularity at N poses (arrays with a leading axis N).

    Attributes:
        serial: Type I measure per leg (N, 3) [-] (constant for prismatic legs).
        parallel: Type II measure :math:`\\sigma_{min}(A_L)` (N,) [-].
        condition: :math:`\\kappa_2(J_L)` of the length-scaled inverse Jacobian (N,) [-]
            (``inf`` at a singularity).
        length: Characteristic length ``L`` [m] used.
    """

    serial: NDArray
    parallel: NDArray
    condition: NDArray
    length: float


@dataclass(frozen=True)
class SingularityClass:
    """Classification of one pose.

    Attributes:
        type_i: Per leg (3,): its own map is singular (serial singularity).
        type_ii: The platform is not held by the locked actuators (parallel singularity).
        serial: Type I measures (3,) [-].
        parallel: Type II measure [-].
        condition: :math:`\\kappa_2(J_L)` [-].
        tol: Threshold on the dimensionless measures.
    """

    type_i: NDArray
    type_ii: bool
    serial: NDArray
    parallel: float
    condition: float
    tol: float

    @property
    def kind(self) -> str:
        """One of :data:`KINDS`."""
        return KINDS[int(bool(self.type_i.any())) + 2 * int(self.type_ii)]

    @property
    def singular(self) -> bool:
        """Singular of either type."""
        return bool(self.type_i.any()) or self.type_ii


def measures_batch(
    maps: LegAffineMaps,
    poses: ArrayLike,
    e_home: ArrayLike,
    length: float,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    workers: int | None = None,
    compiled: bool | None = None,
) -> SingularityMeasure:
    """Vectorised measures over ``poses`` (N, 6) [m, rad] in ``options``; twists about each pose's pivot.

    One fused C loop when the pose kernels load (``measures_batch`` of ``csrc/pose.c``:
    rotule offsets, :math:`A_L`, :math:`J_L` and their singular values by one-sided
    Jacobi, 3x faster than LAPACK on 6 x 6 matrices), else the same matrices vectorised
    with numpy (:func:`gosselin_angeles`, :func:`~smarpod_pin.velocity.joint_rate_matrices`,
    bitwise the compiled loop's) and their singular values by LAPACK
    (:func:`numpy.linalg.svd`, faster than Jacobi written in numpy). The two singular
    value algorithms agree to rounding (a few ulp of the largest singular value; both
    have high accuracy for the smallest), not bit for bit: the one place where the two
    paths differ (``compiled``: :mod:`smarpod_pin.compiled`; ``workers``: threads).
    """
    L = _length(length)
    kern = pose_kernels(compiled)
    P = poses_array(poses)
    n = P.shape[0]
    E0 = np.asarray(e_home, dtype=float)
    if kern is None:

        def chunk(rows: NDArray, o: NDArray) -> None:  # sigma_min(A_L), sigma_max(J_L), sigma_min(J_L)
            rho = offsets_batch(maps, rows, E0, options, compiled=False)
            A, _ = gosselin_angeles(maps, rho)
            sA = np.linalg.svd(length_scaled(A, L), compute_uv=False)
            G = joint_rate_matrices(maps, rho)
            sJ = np.linalg.svd(length_scaled(G[:, :, :2, :].reshape(-1, 6, 6), L), compute_uv=False)
            o[:, 0], o[:, 1], o[:, 2] = sA.min(axis=1), sJ.max(axis=1), sJ.min(axis=1)

    else:
        NR = kern.ptr(np.ascontiguousarray(slide_normals(maps).ravel()))
        C, codes, inv_length = kern.ptr(maps.kernel_array), pose_codes(options, E0), 1.0 / L

        def chunk(rows: NDArray, o: NDArray) -> None:
            kern.lib.measures_batch(C, NR, kern.ptr(rows), rows.shape[0], *codes, inv_length, kern.ptr(o))

    out = map_rows(P, (3,), workers, chunk)
    with np.errstate(divide="ignore"):
        cond = np.where(out[:, 2] > 0, out[:, 1] / out[:, 2], np.inf)
    serial = np.broadcast_to(serial_measure(maps), (n, 3)).copy()
    return SingularityMeasure(serial=serial, parallel=out[:, 0].copy(), condition=cond, length=L)


def classify(measure: SingularityMeasure, index: int = 0, tol: float = 1e-9) -> SingularityClass:
    """Classify pose ``index`` of ``measure``: singular where a measure is at most ``tol`` [-]."""
    tol = real("tol", tol, "(dimensionless)", lo=0.0, hi=1.0)
    index = integer("index", index, lo=0, hi=len(measure.parallel) - 1)
    s = measure.serial[index]
    return SingularityClass(
        type_i=s <= tol,
        type_ii=bool(measure.parallel[index] <= tol),
        serial=s.copy(),
        parallel=float(measure.parallel[index]),
        condition=float(measure.condition[index]),
        tol=tol,
    )


def _length(length: float) -> float:
    return positive("length (characteristic length)", length, "m")


# -- search ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SingularitySearch:
    """Type II singular poses found on rays from home, and their distance from the datasheet box.

    Poses have zero translation (the singular set does not depend on it).

    Attributes:
        half_ranges: Datasheet half travels (6,) [m, m, m, rad, rad, rad].
        convention: Angle convention of the poses.
        directions: Ray directions in the angle space (M, 3), in half-range units,
            :math:`\\|d\\|_\\infty = 1`.
        scale: First crossing :math:`s^\\star` along each ray (M,) [datasheet box units];
            ``inf`` where none was found up to ``s_max``.
        poses: Singular poses (K, 6) [m, rad] of the rays with a crossing, by increasing scale.
        pose_scale: Their :math:`s^\\star` (K,).
        bracket: Final bisection bracket width in ``s`` (K,).
        parallel: Type II measure :math:`\\sigma_{min}(A_L)` at each pose (K,) [-].
        bound: Bound on that measure implied by the bracket (K,) [-]: a zero of
            :math:`\\det A_L` lies within the bracket, so :math:`\\sigma_{min}` at the midpoint is
            at most the spectral norm of the change of :math:`A_L` across it (plus rounding).
        rotation_angle: Rotation angle of each pose from home (K,) [rad].
        tilt: Rotule tilt (angle of the platform normal from ``z``) (K,) [rad].
        within_tilt: Tilt at most the rotule tilt limit (+ ``TILT_TOL``, :mod:`smarpod_pin.limits`) (K,).
        reachable: Some translation puts every joint within travel (K,), or ``None`` if not checked.
        length: Characteristic length ``L`` [m].
        s_max: Largest scale scanned.
    """

    half_ranges: NDArray
    convention: str
    directions: NDArray
    scale: NDArray
    poses: NDArray
    pose_scale: NDArray
    bracket: NDArray
    parallel: NDArray
    bound: NDArray
    rotation_angle: NDArray
    tilt: NDArray
    within_tilt: NDArray
    reachable: NDArray | None
    length: float
    s_max: float

    @property
    def found(self) -> bool:
        """At least one singular pose was found."""
        return self.poses.shape[0] > 0

    @property
    def margin(self) -> float:
        """Smallest :math:`s^\\star` found [datasheet box units] (``inf`` if none).

        An upper bound on the largest singularity-free scaling of the datasheet box;
        above 1 means no singular pose was found inside the datasheet workspace.
        """
        return float(self.pose_scale[0]) if self.found else float("inf")

    @property
    def nearest(self) -> NDArray:
        """The singular pose of smallest :math:`s^\\star` (6,) [m, rad]."""
        if not self.found:
            raise InvalidInputError("no singular pose was found: nothing is nearest")
        return self.poses[0].copy()

    @property
    def inside_datasheet(self) -> NDArray:
        """Poses inside the datasheet box (K,)."""
        return self.pose_scale <= 1.0

    @property
    def excess(self) -> NDArray:
        """How far each pose's angles lie outside the datasheet box (K, 3) [rad] (0 inside)."""
        return np.maximum(np.abs(self.poses[:, 3:]) - self.half_ranges[3:], 0.0)

    @property
    def smallest_rotation(self) -> float:
        """Smallest rotation angle from home among the poses found [rad]."""
        return float(self.rotation_angle.min()) if self.found else float("inf")


def datasheet_half_ranges(full_travel_translation: ArrayLike, full_travel_rotation: ArrayLike) -> NDArray:
    """Half ranges (6,) [m, rad] of the datasheet full travels, taken symmetric about home."""
    t = finite_array("full_travel_translation", full_travel_translation, (3,), "(3,) [m]")
    r = finite_array("full_travel_rotation", full_travel_rotation, (3,), "(3,) [rad]")
    return np.r_[t, r] / 2.0


def _parallel_det(
    maps: LegAffineMaps, angles: NDArray, e_home: NDArray, L: float, convention: str
) -> NDArray:
    """:math:`\\det A_L` (N,) at orientations ``angles`` (N, 3) [rad], zero translation, pivot ``E``."""
    A = _scaled_A(maps, angles, e_home, L, convention)
    return np.linalg.det(A)


def _scaled_A(
    maps: LegAffineMaps, angles: NDArray, e_home: NDArray, L: float, convention: str
) -> NDArray:
    R = matrices(angles, convention)
    rho = np.einsum("nij,kj->nki", R, maps.v - e_home)
    A, _ = gosselin_angeles(maps, rho)
    return length_scaled(A, L)


def first_crossings(
    maps: LegAffineMaps,
    dirs: NDArray,
    h_rot: NDArray,
    e_home: NDArray,
    L: float,
    convention: str,
    s_max: float,
    n_steps: int,
    xtol: float,
    progress: bool,
) -> tuple[NDArray, NDArray, NDArray]:
    """First sign change of :math:`\\det A_L` on each ray: (s_lo, s_hi, found) after bisection."""
    m = dirs.shape[0]
    s_grid = np.linspace(0.0, s_max, n_steps + 1)
    lo = np.zeros(m)
    hi = np.full(m, np.inf)
    d_prev = _parallel_det(maps, np.zeros((m, 3)), e_home, L, convention)
    open_ = np.ones(m, dtype=bool)
    steps = range(1, n_steps + 1)
    if progress:
        from .progress import tqdm

        steps = tqdm(steps, desc="singularity scan", unit="step")
    for k in steps:
        idx = np.nonzero(open_)[0]
        if idx.size == 0:
            break
        d_cur = _parallel_det(maps, s_grid[k] * dirs[idx] * h_rot, e_home, L, convention)
        hit = np.sign(d_cur) != np.sign(d_prev[idx])
        lo[idx[hit]] = s_grid[k - 1]
        hi[idx[hit]] = s_grid[k]
        open_[idx[hit]] = False
        d_prev[idx] = d_cur
    found = np.isfinite(hi)
    f = np.nonzero(found)[0]
    a, b = lo[f], hi[f]
    da = _parallel_det(maps, a[:, None] * dirs[f] * h_rot, e_home, L, convention)
    while f.size and np.max(b - a) > xtol:
        mid = 0.5 * (a + b)
        dm = _parallel_det(maps, mid[:, None] * dirs[f] * h_rot, e_home, L, convention)
        left = np.sign(dm) != np.sign(da)  # root in [a, mid]
        b = np.where(left, mid, b)
        a = np.where(left, a, mid)
        da = np.where(left, da, dm)
    lo[f], hi[f] = a, b
    return lo, hi, found


def search(
    maps: LegAffineMaps,
    e_home: ArrayLike,
    half_ranges: ArrayLike,
    length: float,
    limits: Limits | None = None,
    convention: str = "thesis",
    n_rays: int = 2000,
    s_max: float = 12.0,
    n_steps: int = 600,
    xtol: float = 1e-12,
    refine_rounds: int = 6,
    seed: int = 0,
    check_travel: bool = False,
    progress: bool = False,
) -> SingularitySearch:
    """Find type II singular poses on rays from home and their distance from the datasheet box.

    Args:
        maps: The legs' affine maps.
        e_home: ``E`` at home [m].
        half_ranges: Datasheet half travels (6,) [m, rad] (:func:`datasheet_half_ranges`).
        length: Characteristic length ``L`` [m].
        limits: Joint and tilt limits, for ``within_tilt`` and ``reachable``.
        convention: Angle convention of the rays.
        n_rays: Random ray directions (uniform on the sphere, scaled to the box).
        s_max: Largest scale scanned [datasheet box units].
        n_steps: Scan steps on ``[0, s_max]``.
        xtol: Bisection stops when the bracket is at most ``xtol`` [box units].
        refine_rounds: Rounds of local refinement of the most critical directions.
        seed: Random seed.
        check_travel: Decide ``reachable`` with a linear programme (needs scipy).
        progress: Show a tqdm progress bar for the scan.
    """
    check_convention(convention)
    E0 = finite_array("e_home", e_home, (3,), "(3,) [m]")
    h = finite_array("half_ranges", half_ranges, (6,), "(6,) [m, rad]")
    if not (h[3:] > 0).all():
        raise InvalidInputError(f"rotation half ranges must be positive [rad], got {h[3:].tolist()!r}")
    L = _length(length)
    n_rays = integer("n_rays", n_rays, lo=1, hi=10**7)
    n_steps = integer("n_steps", n_steps, lo=1, hi=10**6)
    refine_rounds = integer("refine_rounds", refine_rounds, lo=0, hi=100)
    s_max = positive("s_max", s_max, "datasheet box units", hi=1e3)
    xtol = positive("xtol", xtol, "datasheet box units", hi=s_max)
    seed = integer("seed", seed, lo=0, hi=2**63 - 1)
    check_travel = flag("check_travel", check_travel)
    progress = flag("progress", progress)
    h_rot = h[3:]
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(int(n_rays), 3))
    D /= np.abs(D).max(axis=1, keepdims=True)
    args = (h_rot, E0, L, convention, float(s_max), int(n_steps), float(xtol))
    lo, hi, found = first_crossings(maps, D, *args, progress)
    # local refinement around the most critical directions, shrinking the perturbation
    radius = 0.25
    for _ in range(int(refine_rounds)):
        if not found.any():
            break
        best = np.argsort(np.where(found, hi, np.inf))[: min(16, int(found.sum()))]
        P = D[best][:, None, :] + radius * rng.normal(size=(best.size, 32, 3))
        P = P.reshape(-1, 3)
        P /= np.abs(P).max(axis=1, keepdims=True)
        lo2, hi2, f2 = first_crossings(maps, P, *args, False)
        D = np.concatenate([D, P])
        lo = np.concatenate([lo, lo2])
        hi = np.concatenate([hi, hi2])
        found = np.concatenate([found, f2])
        radius *= 0.5
    scale = np.where(found, 0.5 * (lo + hi), np.inf)
    order = np.argsort(scale)
    order = order[np.isfinite(scale[order])]
    s_k = scale[order]
    angles = s_k[:, None] * D[order] * h_rot
    poses = np.zeros((order.size, 6))
    poses[:, 3:] = angles
    A_mid = _scaled_A(maps, angles, E0, L, convention)
    parallel = np.linalg.svd(A_mid, compute_uv=False)[:, -1] if order.size else np.zeros(0)
    A_lo = _scaled_A(maps, lo[order, None] * D[order] * h_rot, E0, L, convention)
    A_hi = _scaled_A(maps, hi[order, None] * D[order] * h_rot, E0, L, convention)
    eps = np.finfo(float).eps
    bound = (
        np.linalg.norm(A_hi - A_lo, ord=2, axis=(1, 2)) + 64 * eps * np.linalg.norm(A_mid, ord=2, axis=(1, 2))
        if order.size
        else np.zeros(0)
    )
    R = matrices(angles, convention)
    cos_th = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    tilt = np.asarray(rotule_tilt(R)) if order.size else np.zeros(0)
    within_tilt = tilt <= (limits.accept_tilt if limits is not None else np.inf)  # + TILT_TOL
    reachable = None
    if check_travel:
        if limits is None:
            raise InvalidInputError("check_travel needs the robot's limits")
        reachable = np.array([travel_feasible(maps, Rk, limits) for Rk in R], dtype=bool)
    return SingularitySearch(
        half_ranges=h,
        convention=convention,
        directions=D,
        scale=scale,
        poses=poses,
        pose_scale=s_k,
        bracket=(hi - lo)[order],
        parallel=parallel,
        bound=bound,
        rotation_angle=np.arccos(cos_th),
        tilt=tilt,
        within_tilt=within_tilt,
        reachable=reachable,
        length=L,
        s_max=float(s_max),
    )


def travel_feasible(maps: LegAffineMaps, R: NDArray, limits: Limits) -> bool:
    r"""Whether some translation puts every joint within travel at platform rotation ``R``.

    The joints are affine in the translation :math:`p` of the rigid motion,
    :math:`q_i = M_i^{-1}\big(R\,v_i + p - p_{0,i}\big)` (:mod:`smarpod_pin.igm`), so this is
    the feasibility of 18 linear inequalities in :math:`p` (3,), solved with ``scipy.optimize.linprog``,
    on the travels widened by the shared tolerance :data:`~smarpod_pin.limits.LIMIT_TOL`
    (:attr:`Limits.accept_lower <smarpod_pin.limits.Limits.accept_lower>`, ``accept_upper``)
    as every limit check.
    """
    from scipy.optimize import linprog

    rows = []
    lo = []
    hi = []
    for i in range(3):
        d = maps.axes_inv[i] @ (R @ maps.v[i] - maps.p0[i])
        rows.append(maps.axes_inv[i])
        lo.append(limits.accept_lower[i] - d)
        hi.append(limits.accept_upper[i] - d)
    A = np.vstack(rows)
    res = linprog(
        np.zeros(3),
        A_ub=np.vstack([A, -A]),
        b_ub=np.concatenate([np.concatenate(hi), -np.concatenate(lo)]),
        bounds=[(None, None)] * 3,
        method="highs",
    )
    return bool(res.status == 0)
