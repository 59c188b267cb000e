"""Animate recorded runs in meshcat, from the robot's URDF visuals: the viewer's names in one place.

The viewer is split by concern, and this module gathers its names where they have always been
imported from:

- :mod:`pvfc.viz.scene`: the :class:`Viewer` (its own loopback meshcat server, ended with it)
  and each robot in it, a :class:`RobotView`;
- :mod:`pvfc.viz.camera`: the view that frames what is drawn (:func:`camera_view`);
- :mod:`pvfc.viz.animation`: a :class:`~pvfc.simulation.SimulationResult` as keyframes;
- :mod:`pvfc.viz.markers`: contours (:data:`~pvfc.viz.markers.Contour`), paths, labels,
  flywheels and moving targets;
- :mod:`pvfc.viz.runs`: the ready-made scenes, :func:`animate_run` and :func:`compare_runs`.

    with Viewer() as viewer:
        arm = viewer.add_robot(robot, "PVFC")
        viewer.animate({arm: result})
        viewer.save_html("run.html")

Headless, :meth:`Viewer.save_html` writes a standalone page of the scene and its animation that
opens without a server (meshcat's ``static_html``). The camera frames what is drawn
(:meth:`Viewer.frame`). Labels are billboards (they face the camera and are drawn over the
scene). Each page opens meshcat's controls panel on its *Animations* player and says where it
is. Colours are ``0xRRGGBB`` integers, ``color=`` as in meshcat and matplotlib (``colour=`` also
works).
"""

from __future__ import annotations

from .animation import POSES
from .camera import (
    AZIMUTH,
    CAMERA_FAR,
    CAMERA_NEAR,
    ELEVATION,
    FIELD_OF_VIEW,
    FILL,
    MIN_ASPECT,
    CameraView,
    camera_view,
)
from .markers import (
    DOTS_PER_EXTENT,
    LABEL_COLOUR,
    LABEL_HEIGHT,
    MAX_DOTS,
    PATH_COLOUR,
    Contour,
    DrawnCurve,
    JointCircle,
)
from .runs import COLOURS, animate_run, compare_runs
from .scene import SERVER_START_TIMEOUT, RobotView, Viewer

__all__ = [
    "AZIMUTH",
    "CAMERA_FAR",
    "CAMERA_NEAR",
    "COLOURS",
    "DOTS_PER_EXTENT",
    "ELEVATION",
    "FIELD_OF_VIEW",
    "FILL",
    "LABEL_COLOUR",
    "LABEL_HEIGHT",
    "MAX_DOTS",
    "MIN_ASPECT",
    "PATH_COLOUR",
    "POSES",
    "SERVER_START_TIMEOUT",
    "CameraView",
    "Contour",
    "DrawnCurve",
    "JointCircle",
    "RobotView",
    "Viewer",
    "animate_run",
    "camera_view",
    "compare_runs",
]
