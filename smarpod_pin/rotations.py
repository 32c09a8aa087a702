r"""Orientation conventions of a SmarPod pose.

Two conventions map the angles ``(rx, ry, rz)`` [rad] to a rotation matrix:

- ``"thesis"`` (default): XYZ Euler angles about the current (moving) axes,

  .. math:: R = R_x(r_x)\, R_y(r_y)\, R_z(r_z)

- ``"smaract"``: rotations about the fixed axes x, then y, then z,

  .. math:: R = R_z(r_z)\, R_y(r_y)\, R_x(r_x)

  This is what open SmarPod controller simulators attribute to the vendor's
  programmer's guide; it is **not confirmed** against the guide itself.

The two agree for a rotation about a single axis. Inverse maps take the branch
:math:`r_y \in [-\pi/2, \pi/2]`, the others in :math:`(-\pi, \pi]`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ._validate import option

CONVENTIONS: tuple[str, ...] = ("thesis", "smaract")


def check_convention(convention: str) -> str:
    """Return ``convention`` if known, else raise :class:`~smarpod_pin.exceptions.UnknownOptionError`."""
    return option("convention", convention, CONVENTIONS)


def matrix(rx: float, ry: float, rz: float, convention: str = "thesis") -> NDArray:
    """Rotation matrix (3, 3) of one orientation, angles in [rad]."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    if convention == "thesis":
        return np.array(
            [
                [cy * cz, -cy * sz, sy],
                [cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy],
                [sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy],
            ]
        )
    if convention == "smaract":
        return np.array(
            [
                [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
                [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
                [-sy, cy * sx, cy * cx],
            ]
        )
    check_convention(convention)
    raise AssertionError("unreachable")


def matrices(angles: NDArray, convention: str = "thesis") -> NDArray:
    """Rotation matrices (N, 3, 3) of N orientations given as ``angles`` (N, 3) [rad], vectorised.

    The entries are computed into a (9, N) buffer (contiguous writes) and returned as a
    strided (N, 3, 3) view of it; ``R.reshape(N, 9)`` is then a view too.
    """
    check_convention(convention)
    A = np.ascontiguousarray(np.asarray(angles, dtype=float).T)  # (3, N)
    c = np.cos(A)
    s = np.sin(A)
    cx, cy, cz = c
    sx, sy, sz = s
    out = np.empty((9, A.shape[1]))
    if convention == "thesis":
        sxsy = sx * sy
        cxsy = cx * sy
        np.multiply(cy, cz, out=out[0])
        np.multiply(cy, sz, out=out[1])
        np.negative(out[1], out=out[1])
        out[2] = sy
        out[3] = cx * sz + sxsy * cz
        out[4] = cx * cz - sxsy * sz
        np.multiply(sx, cy, out=out[5])
        np.negative(out[5], out=out[5])
        out[6] = sx * sz - cxsy * cz
        out[7] = sx * cz + cxsy * sz
        np.multiply(cx, cy, out=out[8])
    else:
        czsy = cz * sy
        szsy = sz * sy
        np.multiply(cz, cy, out=out[0])
        out[1] = czsy * sx - sz * cx
        out[2] = czsy * cx + sz * sx
        np.multiply(sz, cy, out=out[3])
        out[4] = szsy * sx + cz * cx
        out[5] = szsy * cx - cz * sx
        np.negative(sy, out=out[6])
        np.multiply(cy, sx, out=out[7])
        np.multiply(cy, cx, out=out[8])
    return out.T.reshape(-1, 3, 3)


def angles(R: NDArray, convention: str = "thesis") -> NDArray:
    """Angles ``(rx, ry, rz)`` [rad] of rotation matrices ``R`` (..., 3, 3); inverse of :func:`matrix`.

    Returns an array of shape (..., 3).
    """
    check_convention(convention)
    R = np.asarray(R, dtype=float)
    if convention == "thesis":
        ry = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
        rx = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
        rz = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    else:
        ry = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
        rx = np.arctan2(R[..., 2, 1], R[..., 2, 2])
        rz = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([rx, ry, rz], axis=-1)
