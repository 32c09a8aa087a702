r"""What a preview shows, as full Pinocchio configurations ``q_pin`` (nq,).

A preview takes a platform pose, joint values, actuator values or a configuration,
and a trajectory is a sequence of them; everything becomes ``q_pin`` here, the
vector :class:`pinocchio.visualize.MeshcatVisualizer` displays.

Joint values to the platform placement
--------------------------------------
With all nine joint values ``q`` (3, 3) [m] known, each rotule centre follows from
its own leg (three prismatic joints in series, :mod:`smarpod_pin.igm`):
:math:`p_i = p_{0,i} + M_i\, q_i` in ``B``. The platform carries its rotule points
:math:`v_i = p_{0,i}` (given in ``B`` at home) to :math:`R\, v_i + p`; the rigid
motion that fits the three rotules best in least squares is Kabsch's:

.. math::

    \bar v = \tfrac13 \textstyle\sum_i v_i,\quad \bar p = \tfrac13 \sum_i p_i,\quad
    H = \textstyle\sum_i (v_i - \bar v)(p_i - \bar p)^\top = U \Sigma V^\top,

    R = V \operatorname{diag}\big(1, 1, \det(V U^\top)\big)\, U^\top,\qquad p = \bar p - R\, \bar v,

and the platform frame ``P`` is at :math:`(R,\ R\, E_0 + p)` in ``B``. When ``q``
closes the three loops the fit is exact; otherwise its residual
:math:`\max_i \lVert R v_i + p - p_i \rVert` [m] says by how much they fail to close,
and a residual above the tolerance raises
:class:`~smarpod_pin.exceptions.ClosureError`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, length_array, positive, within
from ..assembly import Assembly
from ..bounds import MAX_LENGTH
from ..exceptions import ClosureError, InvalidInputError, ShapeError
from ..igm import closed_form
from ..leg_maps import LegAffineMaps
from ..pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions, poses_in_range, rigid_motions

#: The direct geometric model a target of actuator values needs: ``(q_active (3, 2) [m],
#: guess) -> result`` with ``.q`` (3, 3) [m], ``.placement`` (SE3 of ``P`` in ``B``) and
#: ``.pose`` (the guess of the next frame); :meth:`SmarPod.dgm` is one.
DirectModel = Callable[[NDArray, Any], Any]

CLOSURE_TOL = 1e-6
"""Default largest rotule residual [m] accepted for joint values (3, 3): 1 um, a
hundred-thousandth of the robot's size, invisible in a preview."""


def placement_from_joints(
    maps: LegAffineMaps, e_home: NDArray, q: ArrayLike, tol: float = CLOSURE_TOL
) -> pin.SE3:
    """SE3 of the platform frame ``P`` in ``B`` for joint values ``q`` (3, 3) [m] (Kabsch fit).

    Args:
        maps: The legs' affine maps (rotules from joints, platform points at home).
        e_home: ``E`` at home in ``B`` (3,) [m].
        q: Joint values (3, 3) [m], rows legs A, B, C; columns radial, tangential, passive.
        tol: Largest accepted distance [m] between a rotule and the fitted platform's point.

    Raises:
        ShapeError, NonFiniteInputError: ``q`` is not a finite (3, 3) array.
        ClosureError: the joint values do not close the loops within ``tol``.
    """
    qj = length_array("q", q, (3, 3), "(3, 3) [m]")
    v = maps.v  # (3 legs, 3 xyz): platform points, in B at home
    p_i = maps.rotule_points(qj)  # (3 legs, 3 xyz): rotules, in B
    v_bar, p_bar = v.mean(axis=0), p_i.mean(axis=0)
    H = (v - v_bar).T @ (p_i - p_bar)  # (3, 3)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    p = p_bar - R @ v_bar
    residual = float(np.max(np.linalg.norm(v @ R.T + p - p_i, axis=1)))
    if residual > tol:
        raise ClosureError(qj, residual, tol)
    return pin.SE3(R, R @ np.asarray(e_home, dtype=float) + p)


def _ndim(name: str, value: Any, expected: str) -> int:
    """Number of dimensions of an array-like, or :class:`ShapeError` for ragged input."""
    try:
        return int(np.ndim(value))
    except (TypeError, ValueError) as exc:
        raise ShapeError(name, expected, ()) from exc


def _from_actuators(
    asm: Assembly, dgm: DirectModel | None, q_active: NDArray, guess: Any
) -> tuple[NDArray, Any]:
    """Configuration (nq,) and the DGM result (the next frame's guess) from actuator values."""
    if dgm is None:
        raise InvalidInputError(
            "actuator values (3, 2) need a direct geometric model; pass joint values (3, 3) [m] "
            f"or a configuration ({asm.model.nq},)"
        )
    res = dgm(q_active, guess)
    return asm.configuration(np.asarray(res.q, dtype=float), res.placement), res


def configuration_of(
    asm: Assembly,
    maps: LegAffineMaps,
    target: Any = None,
    tol: float = CLOSURE_TOL,
    dgm: DirectModel | None = None,
) -> NDArray:
    """Full configuration ``q_pin`` (nq,) of what to show.

    Args:
        asm: The Pinocchio side (configuration layout, home).
        maps: The legs' affine maps (the IGM of a pose, the platform of joint values).
        target: One of

            - ``None``: home;
            - a :class:`~smarpod_pin.pose.Pose`: the legs from the IGM;
            - joint values (3, 3) [m]: the platform from :func:`placement_from_joints`;
            - actuator values (3, 2) [m] (rows legs; radial, tangential): the platform
              from the direct geometric model ``dgm``;
            - a configuration (nq,), shown as it is (its quaternion normalised).

            A flat (6,) array is refused: it could be a pose or actuator values.
        tol: Closure tolerance [m] for joint values (3, 3).
        dgm: The direct geometric model (:data:`DirectModel`) for actuator values.

    Raises:
        ShapeError: an array of none of these shapes.
        ClosureError: joint values that do not close the loops.
    """
    tol = positive("tol", tol, "m", hi=1e-3)
    model = asm.model
    e_home = np.array(asm.home_placement.translation)
    if target is None:
        return pin.neutral(model)
    if isinstance(target, Pose):
        return asm.configuration(closed_form(maps, target, e_home)[0], target.to_se3(e_home))
    nq = model.nq
    expected = f"a Pose, joint values (3, 3) [m], actuator values (3, 2) [m] or a configuration ({nq},)"
    arr = finite_array("target", target, (None,) * _ndim("target", target, expected), expected)
    within("target", arr, MAX_LENGTH, "m")  # lengths (a configuration's quaternion is within 1)
    if arr.shape == (3, 3):
        return asm.configuration(arr, placement_from_joints(maps, e_home, arr, tol))
    if arr.shape == (3, 2):
        return _from_actuators(asm, dgm, arr, None)[0]
    if arr.shape == (nq,):
        return pin.normalize(model, arr)
    raise ShapeError("target", expected, arr.shape)


def trajectory_configurations(
    asm: Assembly,
    maps: LegAffineMaps,
    trajectory: Any,
    tol: float = CLOSURE_TOL,
    options: PoseOptions = DEFAULT_POSE_OPTIONS,
    dgm: DirectModel | None = None,
) -> NDArray:
    """Configurations (F, nq) of a trajectory's frames.

    Args:
        asm, maps: As :func:`configuration_of`.
        trajectory: A sequence of what :func:`configuration_of` takes (poses, joint
            values, configurations), or one array:

            - (F, 6) poses ``(x, y, z, rx, ry, rz)`` [m, rad] read in ``options``;
            - (F, 3, 3) joint values [m];
            - (F, 3, 2) actuator values [m] (direct geometric model, each frame
              warm-started from the previous result);
            - (F, nq) configurations.
        tol: Closure tolerance [m] for joint values.
        options: How to read (F, 6) poses (convention and pivot).
        dgm: The direct geometric model for actuator values.

    Raises:
        ShapeError: no frame, or an array of none of these shapes.
    """
    tol = positive("tol", tol, "m", hi=1e-3)
    model = asm.model
    nq = model.nq
    expected = (
        f"poses (F, 6) [m, rad], joint values (F, 3, 3) [m], actuator values (F, 3, 2) [m], "
        f"configurations (F, {nq}) or a sequence of Pose"
    )
    if isinstance(trajectory, Sequence) and not isinstance(trajectory, str) and any(
        isinstance(item, Pose) for item in trajectory
    ):
        frames = [configuration_of(asm, maps, item, tol, dgm) for item in trajectory]
        if not frames:
            raise ShapeError("trajectory", "at least one frame", (0,))
        return np.array(frames)
    ndim = _ndim("trajectory", trajectory, expected)
    arr = finite_array("trajectory", trajectory, (None,) * ndim, expected)
    if arr.ndim < 2 or arr.shape[0] == 0:
        raise ShapeError("trajectory", expected + ", with at least one frame", arr.shape)
    shape = arr.shape[1:]
    if shape == (6,):
        arr = poses_in_range(arr, "trajectory")
        e_home = np.array(asm.home_placement.translation)
        R, p = rigid_motions(arr, e_home, options)
        Q = maps.joints_batch(R, p)  # (F, 3, 3)
        E = np.einsum("nij,j->ni", R, e_home) + p  # (F, 3): E in B
        return np.array([asm.configuration(Q[k], pin.SE3(R[k], E[k])) for k in range(len(arr))])
    within("trajectory", arr, MAX_LENGTH, "m")  # lengths (a configuration's quaternion is within 1)
    if shape == (3, 3):
        return np.array([configuration_of(asm, maps, qk, tol, dgm) for qk in arr])
    if shape == (3, 2):
        out, guess = [], None
        for qa in arr:
            q_pin, guess = _from_actuators(asm, dgm, qa, guess)
            out.append(q_pin)
        return np.array(out)
    if shape == (nq,):
        return np.array([pin.normalize(model, qk) for qk in arr])
    raise ShapeError("trajectory", expected, arr.shape)
