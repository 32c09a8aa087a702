r"""Constant-orientation workspace: at a fixed orientation the travel-limit set is a convex polytope.

With the orientation :math:`R` fixed, the pose translation :math:`t = (x, y, z)` [m]
enters the rigid motion :math:`v \mapsto R v + p` affinely (:mod:`smarpod_pin.pose`):

.. math:: p = S\, t + (I - R)\, c, \qquad S = I \text{ (relative pivot)}, \quad S = R \text{ (fixed pivot)},

with :math:`c` the pivot (default ``E`` at home). The exact IGM
:math:`q_i = M_i^{-1} \big( (R - I) v_i + p \big)` (:mod:`smarpod_pin.igm`) is then
affine in :math:`t`, for the nine joints at once:

.. math:: q = A\, t + b, \qquad A = \big[ M_i^{-1} S \big]_{i} \in \mathbb{R}^{9 \times 3},
          \qquad b = q(R, (I - R)\, c),

so the travel limits :math:`q_{lo} \le q \le q_{hi}` are 18 half-spaces

.. math:: -A t \le b - q_{lo}, \qquad A t \le q_{hi} - b,

and the constant-orientation workspace under travel limits is exactly their
intersection, a convex polytope :math:`\{ t : H t \le h \}`. Its vertices come from
:class:`scipy.spatial.HalfspaceIntersection` (interior point: the Chebyshev centre,
a linear programme solved with :func:`scipy.optimize.linprog`), its exact volume
[m^3] from their :class:`scipy.spatial.ConvexHull`, its extent along a unit
direction :math:`u` is :math:`[\min_V u \cdot v, \max_V u \cdot v]` over the vertices.

The variable is the pose translation :math:`t` as the controller gives it: for a
relative pivot, the displacement of the pivot from its home position.

The rotule tilt depends on :math:`R` only, so it holds on the whole polytope or
nowhere (:attr:`ConstantOrientationWorkspace.tilt_ok`); collisions are not convex
and are checked on top, pose by pose (:meth:`ConstantOrientationWorkspace.check`).

Tolerance: the polytope itself (half-spaces, vertices, volume, extents) is the exact
set of the travels. The membership tests (:meth:`~ConstantOrientationWorkspace.contains`,
:meth:`~ConstantOrientationWorkspace.violated`, :attr:`~ConstantOrientationWorkspace.tilt_ok`,
the origin test of :meth:`~ConstantOrientationWorkspace.line_range`) accept, as every
limit check does (:mod:`smarpod_pin.limits`), a slack down to
:math:`-\varepsilon_q` (:data:`~smarpod_pin.limits.LIMIT_TOL`; the slack
:math:`h - H t` is a joint value's margin to its limit [m]) and a tilt up to
:math:`\theta_{max} + \varepsilon_\theta` (:data:`~smarpod_pin.limits.TILT_TOL`), so
they agree with :meth:`~ConstantOrientationWorkspace.check` and
:meth:`SmarPod.reachable_batch <smarpod_pin.robot.SmarPod.reachable_batch>` on the
boundary, where the slack and the IGM round differently. Widening the polytope itself
by :math:`10^{-12}` m would change its volume by about its area times that, far below
what the vertices resolve, and make it no longer the set of the travels.
"""

from __future__ import annotations

import itertools
import math
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import angle_array, finite_array, length, length_array
from .._validate import direction as unit_vector
from ..exceptions import ConvergenceError, EmptyWorkspaceError, InvalidInputError
from ..leg_maps import LegAffineMaps
from ..limits import LIMIT_TOL, TILT_TOL, rotule_tilt
from ..pose import DEFAULT_POSE_OPTIONS, PoseOptions
from ..rotations import matrices, matrix
from ..units import MM
from .reachability import BatchReachability, PoseEvaluator, limit_labels

#: Internal length unit of the geometric computations (qhull, linprog): millimetres,
#: so that the numbers are of order one. Inputs and outputs are in metres.
#: qhull and linprog work in millimetres: SI lengths times this.
_TO_MM = 1.0 / MM
#: A Chebyshev radius below this [m] makes the polytope empty (or flat, of zero volume).
EMPTY_RADIUS = 1e-12
AXIS_NAMES: tuple[str, ...] = ("x", "y", "z")


def _box(box: ArrayLike) -> NDArray:
    b = length_array("box", box, (3, 2), "(3, 2) [m]: rows x, y, z; columns min, max")
    if np.any(b[:, 0] >= b[:, 1]):
        raise InvalidInputError(f"box rows must have min < max, got {b.tolist()} [m]")
    return b


def _box_halfspaces(box: NDArray) -> tuple[NDArray, NDArray, tuple[str, ...]]:
    H = np.zeros((6, 3))
    h = np.zeros(6)
    labels = []
    for k in range(3):
        H[2 * k, k], h[2 * k] = -1.0, -box[k, 0]
        H[2 * k + 1, k], h[2 * k + 1] = 1.0, box[k, 1]
        labels += [f"box {AXIS_NAMES[k]} lower", f"box {AXIS_NAMES[k]} upper"]
    return H, h, tuple(labels)


def travel_halfspaces(
    axes_inv: NDArray, b: NDArray, S: NDArray, lower: NDArray, upper: NDArray
) -> tuple[NDArray, NDArray]:
    """The 18 half-spaces ``H t <= h`` of the travel limits, batched over orientations.

    Args:
        axes_inv: ``inv(M_i)`` (3, 3, 3).
        b: Joint values at ``t = 0`` (K, 9) [m].
        S: ``dp/dt`` (3, 3) or (K, 3, 3).
        lower, upper: Joint limits (3, 3) [m].

    Returns:
        ``H`` (K, 18, 3) [-] and ``h`` (K, 18) [m]; rows leg-major, joint, then lower/upper,
        as :func:`~smarpod_pin.workspace.reachability.limit_labels`.
    """
    A = axes_inv.reshape(9, 3) @ S  # (9, 3) or (K, 9, 3)
    K = b.shape[0]
    A = np.broadcast_to(A, (K, 9, 3))
    H = np.empty((K, 18, 3))
    h = np.empty((K, 18))
    H[:, 0::2] = -A
    H[:, 1::2] = A
    h[:, 0::2] = b - lower.ravel()
    h[:, 1::2] = upper.ravel() - b
    return H, h


class ConstantOrientationWorkspace:
    """The travel-limit polytope ``{t : H t <= h}`` of pose translations [m] at one orientation.

    Build it with :func:`constant_orientation_workspace` (or
    ``robot.constant_orientation_workspace``).

    Attributes:
        H: Half-space normals (m, 3) [-] (m = 18, or 24 when clipped to a box).
        h: Half-space offsets (m,) [m].
        labels: The limit of each half-space (``"A radial lower"``, ..., ``"box x upper"``).
        rotation: The orientation (3, 3).
        angles: ``(rx, ry, rz)`` [rad] if built from angles, else ``None``.
        convention: Orientation convention of ``angles``.
        pivot: The pivot ``c`` (3,) [m], in ``B`` at home.
        pivot_mode: ``"relative"`` or ``"fixed"``.
        tilt: Rotule tilt of the orientation [rad].
        tilt_max: Rotule tilt limit [rad].
    """

    def __init__(
        self,
        H: NDArray,
        h: NDArray,
        labels: tuple[str, ...],
        rotation: NDArray,
        pivot: NDArray,
        pivot_mode: str,
        tilt_max: float,
        angles: NDArray | None = None,
        convention: str = "thesis",
        evaluator: PoseEvaluator | None = None,
    ) -> None:
        self.H = np.array(H, dtype=float)
        self.h = np.array(h, dtype=float)
        self.labels = tuple(labels)
        self.rotation = np.array(rotation, dtype=float)
        self.pivot = np.array(pivot, dtype=float)
        self.pivot_mode = pivot_mode
        self.angles = None if angles is None else np.array(angles, dtype=float)
        self.convention = convention
        self.tilt = float(rotule_tilt(self.rotation))
        self.tilt_max = float(tilt_max)
        self._evaluator = evaluator

    def __repr__(self) -> str:
        ang = "R" if self.angles is None else f"angles={np.degrees(self.angles).round(6).tolist()} deg"
        return (
            f"ConstantOrientationWorkspace({ang}, {len(self.h)} half-spaces, "
            f"volume={self.volume * 1e9:.6g} mm^3, tilt_ok={self.tilt_ok})"
        )

    # -- the pose map --------------------------------------------------------------------
    @property
    def S(self) -> NDArray:
        """``dp/dt`` (3, 3): identity (relative pivot) or ``R`` (fixed pivot)."""
        return np.eye(3) if self.pivot_mode == "relative" else self.rotation.copy()

    def rigid_translations(self, points: ArrayLike) -> NDArray:
        """``p`` (N, 3) [m] of the rigid motions ``v -> R v + p`` of translations ``points`` (N, 3) [m]."""
        t = self._points(points)
        return t @ self.S.T + (np.eye(3) - self.rotation) @ self.pivot

    @property
    def pivot_position_halfspaces(self) -> tuple[NDArray, NDArray]:
        """The polytope over the pivot's position :math:`P` in ``B`` [m]: ``(H, h + H c)``.

        With a relative pivot the platform's pivot point goes from :math:`c` to
        :math:`P = c + t`, so :math:`H t \\le h` reads :math:`H P \\le h + H c`.

        Raises:
            InvalidInputError: for a fixed pivot (it does not move; use :attr:`H`, :attr:`h`).
        """
        if self.pivot_mode != "relative":
            raise InvalidInputError("a fixed pivot does not move: the polytope is over the translation t")
        return self.H.copy(), self.h + self.H @ self.pivot

    @property
    def tilt_ok(self) -> bool:
        """Whether the orientation's rotule tilt is within its limit (then it is on the whole polytope).

        Within: at most ``tilt_max + TILT_TOL`` [rad] (:data:`~smarpod_pin.limits.TILT_TOL`).
        """
        return self.tilt <= self.tilt_max + TILT_TOL

    # -- geometry ------------------------------------------------------------------------
    @cached_property
    def chebyshev(self) -> tuple[NDArray, float]:
        """Centre (3,) [m] and radius [m] of the largest ball inside (radius 0 if empty).

        The linear programme :math:`\\max r` s.t. :math:`H_k t + r \\lVert H_k \\rVert \\le h_k`,
        solved in millimetres by HiGHS.
        """
        from scipy.optimize import linprog  # start-up: scipy.optimize loads with the first polytope

        norms = np.linalg.norm(self.H, axis=1)
        A_ub = np.hstack([self.H, norms[:, None]])
        res = linprog(
            c=[0.0, 0.0, 0.0, -1.0],
            A_ub=A_ub,
            b_ub=self.h * _TO_MM,
            bounds=[(None, None)] * 3 + [(0.0, None)],
            method="highs",
        )
        if res.status == 2:  # infeasible: empty
            return np.full(3, np.nan), 0.0
        if res.status != 0:  # pragma: no cover - HiGHS failed (iteration limit, numerical trouble)
            raise ConvergenceError(f"HiGHS (Chebyshev centre): {res.message}", math.nan, math.nan, res.nit)
        return res.x[:3] / _TO_MM, float(res.x[3]) / _TO_MM

    @property
    def is_empty(self) -> bool:
        """No interior: the orientation is out of reach at every translation (or only on a flat set)."""
        return self.chebyshev[1] <= EMPTY_RADIUS

    @cached_property
    def _hull(self) -> Any:
        """The qhull ``ConvexHull`` of the vertices [mm], or ``None`` when empty (or flat)."""
        from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError  # start-up: on first use

        if self.is_empty:
            return None
        centre, _ = self.chebyshev
        hs = np.hstack([self.H, -(self.h * _TO_MM)[:, None]])  # qhull form: H t_mm - h_mm <= 0
        try:
            inter = HalfspaceIntersection(hs, centre * _TO_MM).intersections
            return ConvexHull(inter)
        except QhullError:  # pragma: no cover - flat polytope despite a positive radius
            return None

    @property
    def vertices(self) -> NDArray:
        """Vertices (V, 3) [m] of the polytope ((0, 3) if empty)."""
        hull = self._hull
        if hull is None:
            return np.zeros((0, 3))
        return hull.points[hull.vertices] / _TO_MM

    @property
    def volume(self) -> float:
        """Exact volume [m^3] of the travel-limit polytope (0 if empty)."""
        hull = self._hull
        return 0.0 if hull is None else float(hull.volume) / _TO_MM**3

    @property
    def facets(self) -> NDArray:
        """Triangles (F, 3, 3) [m] of the boundary (for plots)."""
        hull = self._hull
        if hull is None:
            return np.zeros((0, 3, 3))
        return hull.points[hull.simplices] / _TO_MM

    # -- membership ----------------------------------------------------------------------
    def _points(self, points: ArrayLike) -> NDArray:
        P = np.asarray(points, dtype=float)
        if P.ndim == 1:
            P = P[None]
        return length_array("points", P, (None, 3), "(N, 3) [m] translations")

    def slack(self, points: ArrayLike) -> NDArray:
        """``h - H t`` (N, m) [m]: distance-like margin to each limit, negative where violated."""
        t = self._points(points)
        return self.h - t @ self.H.T

    def violated(self, points: ArrayLike, tol: float = LIMIT_TOL) -> NDArray:
        """(N, m) bool: the half-spaces (labelled :attr:`labels`) each translation violates.

        Violated: slack below ``-tol`` [m] (default :data:`~smarpod_pin.limits.LIMIT_TOL`,
        the tolerance of every limit check); ``contains(points, tol)`` is ``~violated(points, tol).any(1)``.
        """
        return self.slack(points) < -tol

    def contains(self, points: ArrayLike, tol: float = LIMIT_TOL) -> NDArray:
        """(N,) bool: translations ``points`` (N, 3) [m] within every travel limit (+ ``tol`` [m]).

        ``tol`` defaults to :data:`~smarpod_pin.limits.LIMIT_TOL`, the tolerance of every
        limit check, so that the verdict is that of :meth:`check` and
        :meth:`SmarPod.reachable_batch <smarpod_pin.robot.SmarPod.reachable_batch>` (``tol=0``:
        the exact polytope). This is the travel limits only; see :attr:`tilt_ok` and :meth:`check`.
        """
        return np.all(self.slack(points) >= -tol, axis=1)

    def check(self, points: ArrayLike, collisions: str = "all") -> BatchReachability:
        """Every limit (travel, tilt) and collision at translations ``points`` (N, 3) [m].

        Raises:
            InvalidInputError: the workspace was built without a robot.
        """
        if self._evaluator is None:
            raise InvalidInputError("this workspace has no robot to check collisions with")
        p = self.rigid_translations(points)
        R = np.broadcast_to(self.rotation, (p.shape[0], 3, 3)).copy()
        return self._evaluator.evaluate_rigid(R, p, collisions)

    # -- extents -------------------------------------------------------------------------
    def _require(self) -> None:
        if self.is_empty:
            raise EmptyWorkspaceError(self.angles, "the travel-limit polytope is empty at this orientation")

    @staticmethod
    def _unit(direction: ArrayLike) -> NDArray:
        return unit_vector("direction", direction)

    def extent(self, direction: ArrayLike) -> tuple[float, float]:
        """``(min, max)`` [m] of :math:`u \\cdot t` over the polytope, :math:`u` = ``direction`` / norm."""
        self._require()
        s = self.vertices @ self._unit(direction)
        return float(s.min()), float(s.max())

    def support(self, direction: ArrayLike) -> NDArray:
        """A vertex (3,) [m] maximising :math:`u \\cdot t`."""
        self._require()
        return self.vertices[int(np.argmax(self.vertices @ self._unit(direction)))].copy()

    def axis_extents(self) -> NDArray:
        """Extents (3, 2) [m] along x, y, z: rows axes, columns min, max."""
        self._require()
        V = self.vertices
        return np.stack([V.min(axis=0), V.max(axis=0)], axis=1)

    def line_range(self, direction: ArrayLike, origin: ArrayLike | None = None) -> tuple[float, float]:
        """Exact ``(s_min, s_max)`` [m] with ``origin + s u`` inside, ``u`` = ``direction`` / norm.

        Each half-space bounds ``s`` by :math:`(h_k - H_k o) / (H_k u)` (the exact polytope).

        Raises:
            EmptyWorkspaceError: ``origin`` (default 0) is not inside (:meth:`contains`, with
                its tolerance :data:`~smarpod_pin.limits.LIMIT_TOL`).
        """
        u = self._unit(direction)
        o = np.zeros(3) if origin is None else length_array("origin", origin, (3,), "(3,) [m]")
        slack = self.h - self.H @ o
        if np.any(slack < -LIMIT_TOL):
            raise EmptyWorkspaceError(self.angles, f"the origin {o.tolist()} m is outside the polytope")
        rate = self.H @ u
        with np.errstate(divide="ignore"):
            bound = slack / rate
        hi = float(np.min(bound[rate > 0], initial=np.inf))
        lo = float(np.max(bound[rate < 0], initial=-np.inf))
        return lo, hi

    def slice(self, axis: int | str, value: float) -> NDArray:
        """Polygon (K, 2) [m] of the section at ``t[axis] = value``, counter-clockwise in the
        other two coordinates (in order); (0, 2) if the plane misses the polytope.
        """
        k = AXIS_NAMES.index(axis) if isinstance(axis, str) and axis in AXIS_NAMES else axis
        if k not in (0, 1, 2):
            raise InvalidInputError(f"axis must be 0, 1, 2 or one of {AXIS_NAMES}, got {axis!r}")
        others = [i for i in range(3) if i != k]
        H2 = self.H[:, others]
        h2 = self.h - self.H[:, k] * length("value", value)
        return _polygon(H2, h2)

    def clipped(self, box: ArrayLike) -> ConstantOrientationWorkspace:
        """The polytope intersected with a box of translations (3, 2) [m] (6 more half-spaces)."""
        Hb, hb, lb = _box_halfspaces(_box(box))
        return ConstantOrientationWorkspace(
            np.vstack([self.H, Hb]), np.concatenate([self.h, hb]), (*self.labels, *lb),
            self.rotation, self.pivot, self.pivot_mode, self.tilt_max, self.angles,
            self.convention, self._evaluator,
        )


def _polygon(H2: NDArray, h2: NDArray) -> NDArray:
    """Vertices (K, 2) of ``{u : H2 u <= h2}`` in counter-clockwise order (pairwise enumeration)."""
    m = len(h2)
    ii, jj = np.triu_indices(m, 1)
    M = np.stack([H2[ii], H2[jj]], axis=1)  # (C, 2, 2)
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    ok = np.abs(det) > 1e-12
    M, ii, jj, det = M[ok], ii[ok], jj[ok], det[ok]
    r = np.stack([h2[ii], h2[jj]], axis=1)
    # Cramer's rule for the 2 x 2 systems
    u0 = r[:, 0] * M[:, 1, 1] - r[:, 1] * M[:, 0, 1]
    u1 = M[:, 0, 0] * r[:, 1] - M[:, 1, 0] * r[:, 0]
    u = np.stack([u0, u1], axis=1) / det[:, None]
    scale = max(float(np.max(np.abs(h2))), 1e-300)
    inside = np.all(u @ H2.T <= h2 + 1e-12 * scale, axis=1)
    u = u[inside]
    if len(u) < 3:
        return np.zeros((0, 2))
    u = np.unique(np.round(u / (1e-12 * scale)), axis=0) * (1e-12 * scale)
    if len(u) < 3:
        return np.zeros((0, 2))
    c = u.mean(axis=0)
    order = np.argsort(np.arctan2(u[:, 1] - c[1], u[:, 0] - c[0]))
    return u[order]


def polygon_area(poly: NDArray) -> float:
    """Area of a simple polygon (K, 2) in order (shoelace formula); 0 for fewer than 3 vertices."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _orientation_terms(
    maps: LegAffineMaps, R: NDArray, pivot: NDArray, pivot_mode: str
) -> tuple[NDArray, NDArray]:
    """``b`` (K, 9) [m] and ``S`` ((3, 3) or (K, 3, 3)) for rotations ``R`` (K, 3, 3)."""
    d = pivot - np.einsum("nij,j->ni", R, pivot)  # (I - R) c
    b = maps.joints_batch(R, d).reshape(-1, 9)
    S = np.eye(3) if pivot_mode == "relative" else R
    return b, S


def from_rotation(
    evaluator: PoseEvaluator,
    rotation: ArrayLike,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    box: ArrayLike | None = None,
    angles: ArrayLike | None = None,
) -> ConstantOrientationWorkspace:
    """The constant-orientation workspace at the rotation matrix ``rotation`` (3, 3).

    ``evaluator`` gives the robot's parts (leg maps, limits, ``E`` at home, collisions);
    ``options`` the pivot (its convention labels ``angles``).
    """
    R = finite_array("rotation", rotation, (3, 3), "(3, 3)")
    c = options.pivot_point(evaluator.E0)
    lim = evaluator.limits
    b, S = _orientation_terms(evaluator.maps, R[None], c, options.pivot_mode)
    H, h = travel_halfspaces(evaluator.maps.axes_inv, b, S if S.ndim == 2 else S[0], lim.lower, lim.upper)
    ws = ConstantOrientationWorkspace(
        H[0], h[0], limit_labels(lim)[:18], R, c, options.pivot_mode, lim.rotule_tilt_max,
        None if angles is None else np.asarray(angles, dtype=float), options.convention, evaluator,
    )
    return ws if box is None else ws.clipped(box)


def constant_orientation_workspace(
    evaluator: PoseEvaluator,
    rx: float,
    ry: float,
    rz: float,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    box: ArrayLike | None = None,
) -> ConstantOrientationWorkspace:
    """The travel-limit polytope of pose translations [m] at orientation ``(rx, ry, rz)`` [rad].

    Args:
        evaluator: The robot's :class:`~smarpod_pin.workspace.reachability.PoseEvaluator`.
        rx, ry, rz: Orientation [rad] in ``options.convention``.
        options: Convention and pivot (default: thesis, relative pivot at ``E``).
        box: Optional box of translations (3, 2) [m] to clip to.
    """
    ang = angle_array("angles", [rx, ry, rz], (3,), "(3,) [rad]")
    R = matrix(*ang.tolist(), options.convention)
    return from_rotation(evaluator, R, options, box, ang)


def _triples(m: int) -> NDArray:
    return np.array(list(itertools.combinations(range(m), 3)), dtype=int)


def volumes_from_halfspaces(H: NDArray, h: NDArray) -> NDArray:
    """Exact volumes (K,) [m^3] of the polytopes ``{t : H_k t <= h_k}``, ``H`` (K, m, 3), ``h`` (K, m) [m].

    Vertex enumeration, vectorised over the ``K`` polytopes: every triple of planes is
    solved, the points within every half-space (to ``1e-9`` of the largest offset, a
    relative round-off bound) are the vertices, and their convex hull gives the volume.
    An independent path from :attr:`ConstantOrientationWorkspace.volume` (which
    intersects the half-spaces with qhull); the tests compare them.
    """
    K, m, _ = H.shape
    T = _triples(m)
    hm = h * _TO_MM
    M = H[:, T]  # (K, C, 3, 3)
    rhs = hm[:, T]  # (K, C, 3)
    det = np.linalg.det(M)
    good = np.abs(det) > 1e-9
    M = np.where(good[..., None, None], M, np.eye(3))
    V = np.linalg.solve(M, rhs[..., None])[..., 0]  # (K, C, 3) [mm]
    slack = hm[:, None, :] - np.einsum("kcj,kmj->kcm", V, H)
    tol = 1e-9 * np.max(np.abs(hm), axis=1)
    feas = good & np.all(slack >= -tol[:, None, None], axis=2)
    from scipy.spatial import ConvexHull, QhullError  # start-up: on first use

    out = np.zeros(K)
    for k in range(K):
        pts = V[k, feas[k]]
        if len(pts) < 4:
            continue
        try:
            out[k] = ConvexHull(pts).volume / _TO_MM**3
        except QhullError:  # flat: zero volume
            out[k] = 0.0
    return out


def volumes_batch(
    evaluator: PoseEvaluator,
    angles: ArrayLike,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    box: ArrayLike | None = None,
    chunk: int = 64,
) -> NDArray:
    """Exact travel-limit polytope volumes (K,) [m^3] at orientations ``angles`` (K, 3) [rad].

    Optionally clipped to a box of translations (3, 2) [m]. The rotule tilt is not
    applied here (see :func:`smarpod_pin.limits.rotule_tilt`).
    """
    A = finite_array("angles", angles, (None, 3), "(K, 3) [rad]")
    c = options.pivot_point(evaluator.E0)
    lim = evaluator.limits
    maps = evaluator.maps
    box_hs = None if box is None else _box_halfspaces(_box(box))
    out = np.empty(A.shape[0])
    for s in range(0, A.shape[0], chunk):
        R = matrices(A[s : s + chunk], options.convention)
        b, S = _orientation_terms(maps, R, c, options.pivot_mode)
        H, h = travel_halfspaces(maps.axes_inv, b, S, lim.lower, lim.upper)
        if box_hs is not None:
            n = H.shape[0]
            H = np.concatenate([H, np.broadcast_to(box_hs[0], (n, 6, 3))], axis=1)
            h = np.concatenate([h, np.broadcast_to(box_hs[1], (n, 6))], axis=1)
        out[s : s + chunk] = volumes_from_halfspaces(H, h)
    return out
