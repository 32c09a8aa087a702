r"""The preview camera: where it looks from, and how meshcat is told.

Framing
-------
The scene's axis-aligned bounding box :math:`[l, h]` (in ``B``, [m]) lies in its
bounding sphere of centre :math:`c = (l + h)/2` and radius
:math:`r = \lVert h - l \rVert / 2`. A perspective camera of vertical field of
view :math:`\phi` sees that whole sphere from the distance

.. math:: d = \mu\, \frac{r}{\sin(\phi / 2)}

(``margin`` :math:`\mu \ge 1`), in a landscape window, whose horizontal field is
wider. The camera looks at :math:`c` from azimuth :math:`a` (about ``z``, from
``x``) and elevation :math:`e` (above the ``xy`` plane):
:math:`x_{cam} = c + d\, (\cos e \cos a,\ \cos e \sin a,\ \sin e)`.

Meshcat's camera rig
--------------------
Meshcat's camera is the object ``/Cameras/default/rotated/<object>``: the node
``/Cameras/default`` (placed in ``B`` by a transform), its child ``rotated``
turned by :math:`R_x(\pi/2)` (three.js has ``y`` up), and the camera at a position
in that frame; its orbit controls turn about the origin of ``rotated``. So with
``/Cameras/default`` translated to the target :math:`c`, the camera's position
property is

.. math:: R_x(\pi/2)^\top (x_{cam} - c) = (\delta_x,\ \delta_z,\ -\delta_y),
    \qquad \delta = x_{cam} - c .

Meshcat's default camera sits 3 m away with a 0.01 m near plane: this module
replaces both, so the page opens framed on the 0.1 m robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshcat
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array
from ..exceptions import InvalidInputError

CAMERA_NODE = "/Cameras/default"
CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
R_ROTATED = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""``R_x(pi/2)``: orientation of meshcat's ``rotated`` camera node in ``/Cameras/default``."""


@dataclass(frozen=True)
class Camera:
    """A perspective camera looking at ``target`` from ``position``.

    Attributes:
        target: Point looked at, and the centre the mouse orbits about (3,) [m] in ``B``.
        position: Camera position (3,) [m] in ``B``.
        fov: Vertical field of view [rad].
        near: Near clipping distance [m].
        far: Far clipping distance [m].
    """

    target: NDArray
    position: NDArray
    fov: float = math.radians(45.0)
    near: float = 1e-3
    far: float = 10.0

    def __post_init__(self) -> None:
        t = finite_array("target", self.target, (3,), "(3,) [m]")
        p = finite_array("position", self.position, (3,), "(3,) [m]")
        object.__setattr__(self, "target", t)
        object.__setattr__(self, "position", p)
        if np.linalg.norm(p - t) == 0.0:
            raise InvalidInputError(f"camera position {p.tolist()} m equals its target")
        if not 0.0 < float(self.fov) < math.pi:
            raise InvalidInputError(f"fov must be in (0, pi) rad, got {self.fov!r} rad")
        if not 0.0 < float(self.near) < float(self.far):
            raise InvalidInputError(
                "clipping distances must satisfy 0 < near < far, "
                f"got near {self.near!r} m, far {self.far!r} m"
            )

    @classmethod
    def framing(
        cls,
        lower: ArrayLike,
        upper: ArrayLike,
        azimuth: float = math.radians(-60.0),
        elevation: float = math.radians(25.0),
        fov: float = math.radians(45.0),
        margin: float = 1.1,
    ) -> Camera:
        """Camera that sees the whole box ``[lower, upper]`` [m] (see the module's maths).

        Args:
            lower, upper: Corners of the box (3,) [m] in ``B``.
            azimuth: Direction of the camera from the target about ``z``, from ``x`` [rad].
            elevation: Its angle above the ``xy`` plane [rad].
            fov: Vertical field of view [rad].
            margin: Factor >= 1 on the distance.
        """
        lo = finite_array("lower", lower, (3,), "(3,) [m]")
        hi = finite_array("upper", upper, (3,), "(3,) [m]")
        if np.any(hi < lo):
            raise InvalidInputError(f"box upper {hi.tolist()} m is below lower {lo.tolist()} m")
        if not abs(float(elevation)) < math.pi / 2:
            raise InvalidInputError(f"elevation must be in (-pi/2, pi/2) rad, got {elevation!r} rad")
        if not float(margin) >= 1.0:
            raise InvalidInputError(f"margin must be >= 1, got {margin!r}")
        c = (lo + hi) / 2
        r = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)  # a degenerate box: 1 mm sphere
        d = float(margin) * r / math.sin(float(fov) / 2)
        ce = math.cos(elevation)
        u = np.array([ce * math.cos(azimuth), ce * math.sin(azimuth), math.sin(elevation)])
        return cls(c, c + d * u, float(fov), near=max(1e-4, (d - r) / 20), far=20 * (d + r))

    @property
    def distance(self) -> float:
        """Distance from the camera to its target [m]."""
        return float(np.linalg.norm(self.position - self.target))

    def sees(self, points: ArrayLike, aspect: float = 1.0) -> NDArray:
        """Whether each of ``points`` (N, 3) [m] is inside the view frustum (N,) bool.

        ``aspect`` is the window's width over its height (the horizontal field of
        view is ``2 atan(aspect tan(fov / 2))``); the camera's up is ``z``.
        """
        P = finite_array("points", points, (None, 3), "(N, 3) [m]")
        fwd = self.target - self.position
        fwd = fwd / np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right = right / np.linalg.norm(right)
        up = np.cross(right, fwd)
        rel = P - self.position
        depth = rel @ fwd
        t = math.tan(self.fov / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            ok_v = np.abs(rel @ up) <= depth * t
            ok_h = np.abs(rel @ right) <= depth * t * aspect
        return (depth >= self.near) & (depth <= self.far) & ok_v & ok_h

    def apply(self, vis: meshcat.Visualizer) -> None:
        """Set meshcat's default camera (rig transform, position, field of view, clipping)."""
        T = np.eye(4)
        T[:3, 3] = self.target
        vis[CAMERA_NODE].set_transform(T)
        cam = vis[CAMERA_OBJECT]
        cam.set_property("position", (R_ROTATED.T @ (self.position - self.target)).tolist())
        cam.set_property("fov", math.degrees(self.fov))
        cam.set_property("near", float(self.near))
        cam.set_property("far", float(self.far))
