"""Meshcat previews of the SmarPod, saved as standalone HTML pages.

A :class:`Preview` shows the robot (the Pinocchio visual model: the URDF's
visuals, the platform disc and the base plate) in one configuration, or animated
along a trajectory, with overlays drawn from plain arrays (point clouds, meshes,
convex hulls, polylines, in the base frame ``B`` [m]), and a camera framed on the
robot. Make one with :meth:`SmarPod.preview <smarpod_pin.robot.SmarPod.preview>`
or :meth:`SmarPod.preview_trajectory <smarpod_pin.robot.SmarPod.preview_trajectory>`,
save it with :meth:`Preview.save_html`. A robot with a scene shows its samples and
obstacles too; :meth:`Preview.highlight` draws bodies red where they are in one frame
(the first violation of a path: :func:`preview_path`).

Modules:

- :mod:`~smarpod_pin.preview.targets`: poses, joint values, configurations -> ``q_pin``;
- :mod:`~smarpod_pin.preview.overlays`: point clouds, meshes, polylines;
- :mod:`~smarpod_pin.preview.camera`: framing and meshcat's camera rig;
- :mod:`~smarpod_pin.preview.scene`: :class:`Preview`;
- :mod:`~smarpod_pin.preview.bodies`: the scene's samples and obstacles, highlighted bodies;
- :mod:`~smarpod_pin.preview.paths`: :func:`preview_path`, a checked path with its first
  violation highlighted;
- :mod:`~smarpod_pin.preview.server`: the process's one meshcat server.

Example:
    >>> from smarpod_pin import SmarPod, Pose
    >>> robot = SmarPod.nominal()
    >>> robot.preview(Pose.from_mm_deg(z=-2.0, rx=5.0)).save_html("pose.html")  # doctest: +SKIP
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # the names, for type checkers and readers; imported on first use at run time
    from .bodies import names_of_reasons
    from .camera import Camera
    from .overlays import (
        Mesh,
        PointCloud,
        Polyline,
        colours_from_values,
        convex_hull,
        mesh,
        point_cloud,
        polyline,
    )
    from .paths import preview_path
    from .scene import Preview
    from .server import close_server, server_pid
    from .targets import configuration_of, placement_from_joints, trajectory_configurations

#: Public name -> the module that defines it (imported on first use: start-up).
_EXPORTS = {
    "Camera": ".camera",
    "Mesh": ".overlays",
    "PointCloud": ".overlays",
    "Polyline": ".overlays",
    "colours_from_values": ".overlays",
    "convex_hull": ".overlays",
    "mesh": ".overlays",
    "point_cloud": ".overlays",
    "polyline": ".overlays",
    "Preview": ".scene",
    "names_of_reasons": ".bodies",
    "preview_path": ".paths",
    "close_server": ".server",
    "server_pid": ".server",
    "configuration_of": ".targets",
    "placement_from_joints": ".targets",
    "trajectory_configurations": ".targets",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "Camera",
    "Mesh",
    "PointCloud",
    "Polyline",
    "Preview",
    "close_server",
    "colours_from_values",
    "configuration_of",
    "convex_hull",
    "mesh",
    "names_of_reasons",
    "placement_from_joints",
    "point_cloud",
    "polyline",
    "preview_path",
    "server_pid",
    "trajectory_configurations",
]
