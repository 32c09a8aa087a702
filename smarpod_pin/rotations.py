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
    """Rotation matrices (N, 3, 3) of N orientations given as ``angles`` (N, 3) [rad], vectorised."""
    check_convention(convention)
    c = np.cos(angles)
    s = np.sin(angles)
    cx, cy, cz = c[:, 0], c[:, 1], c[:, 2]
    sx, sy, sz = s[:, 0], s[:, 1], s[:, 2]
    R = np.empty((angles.shape[0], 3, 3))
    if convention == "thesis":
        sxsy = sx * sy
        cxsy = cx * sy
        R[:, 0, 0] = cy * cz
        R[:, 0, 1] = -cy * sz
        R[:, 0, 2] = sy
        R[:, 1, 0] = cx * sz + sxsy * cz
        R[:, 1, 1] = cx * cz - sxsy * sz
        R[:, 1, 2] = -sx * cy
        R[:, 2, 0] = sx * sz - cxsy * cz
        R[:, 2, 1] = sx * cz + cxsy * sz
        R[:, 2, 2] = cx * cy
    else:
        czsy = cz * sy
        szsy = sz * sy
        R[:, 0, 0] = cz * cy
        R[:, 0, 1] = czsy * sx - sz * cx
        R[:, 0, 2] = czsy * cx + sz * sx
        R[:, 1, 0] = sz * cy
        R[:, 1, 1] = szsy * sx + cz * cx
        R[:, 1, 2] = szsy * cx - cz * sx
        R[:, 2, 0] = -sy
        R[:, 2, 1] = cy * sx
        R[:, 2, 2] = cy * cx
    return R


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
