"""Animate recorded runs in meshcat, from the robot's URDF visuals.

The :class:`Viewer` owns its meshcat server: it starts ``python -m pvfc.viz.meshcat_server`` (web
server and ZMQ socket on 127.0.0.1 only), and ends it on :meth:`Viewer.close`, on leaving a
``with`` block, at interpreter exit, and — through the server's own watch on its parent — when
this process is killed. Headless, :meth:`Viewer.save_html` writes a standalone page of the scene
and its animation that opens without a server (meshcat's ``static_html``).

    with Viewer() as viewer:
        arm = viewer.add_robot(robot, "PVFC")
        viewer.animate({arm: result})
        viewer.save_html("run.html")

The camera frames what is drawn (:meth:`Viewer.frame`): the robots over the poses they take, the
paths, flywheels and labels fill most of the view. Labels are billboards (they face the camera
and are drawn over the scene). Each page opens meshcat's controls panel on its *Animations*
player and says where it is.

:func:`animate_run` shows one run, with its flywheel when it has one; :func:`compare_runs` builds
the Section VI scene: two SCARAs side by side (PVFC, DCCL), the desired contour and each traced
path drawn, and each controller's flywheel as a disc spinning at its velocity beside its arm.
Colours are ``0xRRGGBB`` integers, ``color=`` as in meshcat and matplotlib (``colour=`` also works).
"""

from __future__ import annotations

import atexit
import contextlib
import io
import math
import os
import struct
import subprocess
import sys
import threading
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as g
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from meshcat.visualizer import ViewerWindow, srcdoc_escape
from numpy.typing import ArrayLike

from ..errors import InvalidParameterError, ViewerError
from ..files import atomic_path
from ..model.robot import Robot
from .meshcat_server import decorate_page

__all__ = ["CameraView", "RobotView", "Viewer", "animate_run", "camera_view", "compare_runs"]

SERVER_START_TIMEOUT = 30.0  # [s]
COLOURS = {"PVFC": 0x1F77B4, "DCCL": 0xFF7F0E}
PATH_COLOUR = 0x1F77B4  # a traced path without a run colour
LABEL_COLOUR = 0x222222
LABEL_HEIGHT = 0.12  # a robot's name label [m]
# meshcat 0.3.2's camera (viewer/src/index.js, create_camera): PerspectiveCamera(75, aspect, 0.01, 100)
FIELD_OF_VIEW = 75.0  # vertical [deg]
CAMERA_NEAR, CAMERA_FAR = 0.01, 100.0  # [m]
# The framing keeps the scene inside any window at least this wide for its height: browser
# windows (1280 × 800 is 1.6) and notebook cells (about 2) are wider
MIN_ASPECT = 1.5
FILL = 0.9  # share of the half field of view the farthest point takes
AZIMUTH, ELEVATION = 15.0, 40.0  # the default view [deg]: from the front (−y) turned towards +x, from above
POSES = 60  # poses of a run the framing bounds
DOTS_PER_EXTENT = 1000  # a path's dots per its largest extent: they touch on screen while it fits the view
MAX_DOTS = 6000
_OPEN: weakref.WeakSet[Viewer] = weakref.WeakSet()


@dataclass(frozen=True)
class CameraView:
    """Where the camera looks from and at, in the scene's coordinates (z up) [m].

    Attributes:
        target: the point the camera looks at and orbits about: the centre of the framed box.
        position: the camera's position.
    """

    target: tuple[float, float, float]
    position: tuple[float, float, float]

    @property
    def distance(self) -> float:
        """From the camera to its target [m]."""
        return float(np.linalg.norm(np.subtract(self.position, self.target)))

    def close_to(self, other: CameraView | None) -> bool:
        """True when ``other`` is this view up to a 1e-9 m rounding."""
        return other is not None and bool(
            np.allclose(self.target, other.target, atol=1e-9)
            and np.allclose(self.position, other.position, atol=1e-9)
        )


class Viewer:
    """A meshcat scene with its own loopback server, ended with the viewer.

    Attributes:
        visualizer: the ``meshcat.Visualizer`` connected to the server.
        url: the scene's address in a browser (http://127.0.0.1:PORT/static/).
        server: the server's process.
        auto_frame: aim the camera at everything drawn when a scene is animated or shown
            (:meth:`animate`, :meth:`static_html`, :meth:`jupyter_cell`); :meth:`frame` does it
            on request.
        camera: the view last sent, None before the first.
    """

    def __init__(self, *, fps: int = 30, auto_frame: bool = True):
        self.fps = int(fps)
        self.auto_frame = bool(auto_frame)
        self.camera: CameraView | None = None
        self.server = subprocess.Popen(
            [sys.executable, "-m", "pvfc.viz.meshcat_server", "--parent", str(os.getpid())],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            start_new_session=True,  # a Ctrl-C in a notebook cell does not take the server down
        )
        _OPEN.add(self)
        try:
            zmq_url, self.url = self._read_urls()
            with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet):  # meshcat prints the URL
                window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
        except BaseException:
            self.close()
            raise
        self._window = window
        self.visualizer = meshcat.Visualizer(window=window)
        self._animation = Animation(default_framerate=self.fps)
        self._flywheel_at: dict[str, np.ndarray] = {}
        # world points bounding each drawn element, by node [m]: what the camera frames
        self._extents: dict[str, np.ndarray] = {}
        self._billboards: dict[str, tuple[np.ndarray, float, float]] = {}  # labels: centre, width, height [m]
        self._framing: dict[str, Any] = {"points": None, "azimuth": AZIMUTH, "elevation": ELEVATION}

    def _read_urls(self) -> tuple[str, str]:
        assert self.server.stdout is not None
        found: dict[str, str] = {}
        watchdog = threading.Timer(SERVER_START_TIMEOUT, self.server.kill)  # a hung start ends here
        watchdog.start()
        try:
            while len(found) < 2:
                line = self.server.stdout.readline()
                if not line:
                    code = self.server.wait()
                    raise ViewerError(
                        f"the meshcat server exited with code {code} before it was ready "
                        f"(or did not start within {SERVER_START_TIMEOUT:g} s)"
                    )
                key, _, value = line.strip().partition("=")
                found[key] = value
        finally:
            watchdog.cancel()
        return found["zmq_url"], found["web_url"]

    # ---- lifetime
    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self.server.poll() is None

    def close(self) -> None:
        """End the server (idempotent)."""
        window = getattr(self, "_window", None)
        if window is not None:
            window.zmq_socket.close(linger=0)
            self._window = None
        if self.server.poll() is None:
            self.server.terminate()
            try:
                self.server.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.server.kill()
                self.server.wait()
        if self.server.stdout is not None:
            self.server.stdout.close()
        _OPEN.discard(self)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "server", None) is not None:
            self.close()

    # ---- the scene
    def add_robot(
        self,
        robot: Robot,
        name: str,
        *,
        offset: ArrayLike = (0.0, 0.0, 0.0),
        color: int | None = None,
        colour: int | None = None,
        label: bool = True,
    ) -> RobotView:
        """Load a robot's URDF visuals under ``/meshcat/{name}``, shifted by ``offset`` [m].

        ``color`` (``0xRRGGBB``) paints every visual; None keeps the URDF's colours. ``label``
        puts the name above the robot.
        """
        paint = _pick_colour(color, colour, None)
        view = RobotView(self, robot, name, offset=offset, color=paint)
        if label:
            self.add_label(
                name,
                view.label_position(LABEL_HEIGHT),
                f"labels/{name}",
                height=LABEL_HEIGHT,
                color=LABEL_COLOUR if paint is None else paint,
            )
        if self.camera is None:
            self._auto_frame()  # a first view; animate() and the pages frame the whole scene again
        return view

    def add_path(
        self,
        points: ArrayLike,
        name: str,
        *,
        color: int | None = None,
        colour: int | None = None,
        width: float = 2.0,
        dashed: bool = False,
    ) -> None:
        """A polyline through ``points`` (k × 3) [m], e.g. a contour or a traced path, ``width`` px wide.

        WebGL draws every line one pixel wide whatever its width, so the line is overlaid with
        dots ``max(width, 2)`` px across (as many as keep them touching while the path fits the
        view); ``dashed`` leaves gaps in them, so that a path drawn along this one shows through.
        ``color`` is ``0xRRGGBB``, black by default.
        """
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise InvalidParameterError(f"add_path {name!r}: points of shape {points.shape}; expected (k, 3)")
        paint = _paint(color, colour, 0x000000)
        line = g.PointsGeometry(points.T.astype(np.float32))
        self.visualizer[name].set_object(g.Line(line, g.LineBasicMaterial(color=paint, linewidth=width)))
        dots = g.PointsGeometry(_dotted(points, dashed).T.astype(np.float32))
        self.visualizer[name]["dots"].set_object(g.Points(dots, _DotMaterial(paint, max(width, 2.0))))
        self._extents[name] = points[:: max(1, len(points) // 500)]

    def add_label(
        self,
        text: str,
        position: ArrayLike,
        name: str,
        *,
        height: float = 0.1,
        color: int | None = None,
        colour: int | None = None,
    ) -> None:
        """A label ``height`` [m] tall centred at ``position`` [m]: ``text`` in a white box, facing the camera.

        A billboard (a three.js sprite) drawn over the scene, so it can be read from any side.
        ``color`` (``0xRRGGBB``) is the text's and the frame's, dark grey by default.
        """
        paint = _paint(color, colour, LABEL_COLOUR)
        png, aspect = _label_png(text, paint)
        self.visualizer[name].set_object(_Sprite(png, height * aspect, height))
        centre = np.asarray(position, dtype=float)
        self.visualizer[name].set_transform(tf.translation_matrix(centre))
        self._billboards[name] = (centre, height * aspect, height)

    def add_flywheel(
        self,
        name: str,
        position: ArrayLike,
        *,
        radius: float = 0.12,
        color: int | None = None,
        colour: int | None = None,
    ) -> str:
        """A disc with a marker, lying flat at ``position`` [m], labelled; returns its node for :meth:`animate`."""
        paint = _paint(color, colour, 0x444444)
        node = f"flywheels/{name}"
        centre = np.asarray(position, dtype=float)
        disc = g.Cylinder(height=0.02, radius=radius)
        # meshcat's cylinder axis is y: turn it to z so the disc lies flat and spins about z
        self.visualizer[node]["disc"].set_object(disc, g.MeshLambertMaterial(color=paint, opacity=0.8))
        self.visualizer[node]["disc"].set_transform(tf.rotation_matrix(math.pi / 2, [1, 0, 0]))
        marker = g.Box([0.9 * radius, 0.03, 0.025])
        self.visualizer[node]["marker"].set_object(marker, g.MeshLambertMaterial(color=0xFFD700))
        self.visualizer[node]["marker"].set_transform(tf.translation_matrix([0.45 * radius, 0.0, 0.015]))
        self._flywheel_at[node] = centre
        self.visualizer[node].set_transform(tf.translation_matrix(centre))
        self._extents[node] = centre + radius * np.array([[-1.0, -1.0, -0.1], [1.0, 1.0, 0.1]])
        height = max(0.5 * radius, 0.06)
        self.add_label(
            "flywheel", centre + (0.0, 0.0, 0.6 * height + 0.03), f"labels/{name}_flywheel", height=height
        )
        return node

    def add_marker(
        self,
        name: str,
        label: str,
        *,
        radius: float = 0.015,
        color: int | None = None,
        colour: int | None = None,
    ) -> str:
        """A ball with a label riding above it, moved by :meth:`animate`'s ``markers``; returns its node.

        E.g. a suspended curve's point Q(s(t)), the point the robot is pulled toward.
        """
        paint = _paint(color, colour, 0xD62728)
        node = f"markers/{name}"
        self.visualizer[node]["ball"].set_object(g.Sphere(radius), g.MeshLambertMaterial(color=paint))
        png, aspect = _label_png(label, paint)
        height = max(4.0 * radius, 0.04)
        self.visualizer[node]["label"].set_object(_Sprite(png, height * aspect, height))
        self.visualizer[node]["label"].set_transform(tf.translation_matrix([0.0, 0.0, radius + 0.6 * height]))
        return node

    def animate(
        self,
        runs: Mapping[RobotView, Any],
        *,
        flywheels: Mapping[str, str] | None = None,
        markers: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
        speed: float = 1.0,
        play: bool = True,
        repetitions: int = 1,
    ) -> int:
        """Send one animation of every ``{RobotView: result}`` at :attr:`fps`; returns the frame count.

        ``flywheels`` maps a node from :meth:`add_flywheel` to the run (by the RobotView's name)
        whose flywheel it shows: the disc turns by ∫ẋ_F dt. ``markers`` maps a node from
        :meth:`add_marker` to its (times [s], positions (T × 3) [m]). ``speed`` > 1 plays faster
        than real time.
        meshcat's own controls (play, pause, time scrubber) drive the result. The camera then
        frames the scene (:attr:`auto_frame`), the robots over every pose of their runs.
        """
        animation = self._animation
        frames = 0
        for view, result in runs.items():
            q = _resample(result.t, result.q, self._frame_times(result, speed))
            frames = max(frames, len(q))
            for frame, qk in enumerate(q):
                with animation.at_frame(self.visualizer, frame) as at:
                    for node, transform in view.placements(qk):
                        at[node].set_transform(transform)
            self._extents[view.name] = view.extent(_poses(result.q))
        for node, name in (flywheels or {}).items():
            result = next(r for v, r in runs.items() if v.name == name)
            angles = np.interp(self._frame_times(result, speed), result.t, _flywheel_angle(result))
            for frame, angle in enumerate(angles):
                with animation.at_frame(self.visualizer, frame) as at:
                    at[node].set_transform(self._flywheel_pose(node, angle))
        for node, (times, positions) in (markers or {}).items():
            times = np.asarray(times)
            frame_times = np.arange(0.0, times[-1] + 1e-9, speed / self.fps)
            at_frames = _resample(times, np.asarray(positions), frame_times)
            for frame, position in enumerate(at_frames):
                with animation.at_frame(self.visualizer, frame) as at:
                    at[node].set_transform(tf.translation_matrix(position))
            self._extents[node] = np.asarray(positions)[:: max(1, len(positions) // 500)]
        self.visualizer.set_animation(animation, play=play, repetitions=repetitions)
        self._auto_frame()
        return frames

    def _frame_times(self, result: Any, speed: float) -> np.ndarray:
        """The run's times at the animation's frames [s]."""
        return np.arange(0.0, result.t[-1] + 1e-9, speed / self.fps)

    def _flywheel_pose(self, node: str, angle: float) -> np.ndarray:
        return tf.translation_matrix(self._flywheel_at[node]) @ tf.rotation_matrix(angle, [0, 0, 1])

    # ---- the camera
    def frame(
        self,
        points: ArrayLike | None = None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> CameraView:
        """Aim the camera so that ``points`` (k × 3) [m] fill most of the view; returns the view.

        Without points: everything drawn so far, the robots over the poses shown or animated,
        paths, flywheels and labels. The camera looks from ``azimuth`` [deg] (0: from −y, 90:
        from +x) and ``elevation`` [deg] above the horizontal, at the point that centres their
        picture, from the nearest distance at which every point lies within 90 % of meshcat's 75°
        vertical field of view, and of the horizontal one of a window 3:2 or wider
        (:func:`camera_view`). Points and angles given here are kept for the later automatic
        framings; ``Viewer(auto_frame=False)`` leaves the camera to these calls alone.
        """
        if points is not None:
            self._framing["points"] = np.asarray(points, dtype=float).reshape(-1, 3)
        if azimuth is not None:
            self._framing["azimuth"] = float(azimuth)
        if elevation is not None:
            self._framing["elevation"] = float(elevation)
        chosen = self._framing["points"]
        billboards = []
        if chosen is None:
            if not (self._extents or self._billboards):
                raise InvalidParameterError("frame: nothing drawn yet and no points given")
            chosen = np.vstack([np.zeros((0, 3)), *self._extents.values()])
            billboards = list(self._billboards.values())
        view = camera_view(
            chosen, self._framing["azimuth"], self._framing["elevation"], billboards=billboards
        )
        if not view.close_to(self.camera):
            self._send_camera(view)
        return view

    def _auto_frame(self) -> None:
        if self.auto_frame and (self._extents or self._billboards or self._framing["points"] is not None):
            self.frame()

    def _send_camera(self, view: CameraView) -> None:
        # meshcat 0.3.2's orbit controls always look at the scene's origin and no command moves
        # their target: move the drawing (with the floor grid and the axes) so that the target
        # is the origin, and put the camera at its offset from the target
        shift = tf.translation_matrix(-np.asarray(view.target))
        for node in ("/meshcat", "/Grid", "/Axes"):
            self.visualizer[node].set_transform(shift)
        # a new camera object, not a set_property: the page then holds one camera command, not
        # every one sent (meshcat's server keeps each property command)
        eye = np.subtract(view.position, view.target)
        self.visualizer["/Cameras/default/rotated"].set_object(_Camera(eye))
        self.camera = view

    # ---- pages
    def static_html(self) -> str:
        """The scene and its animation as one standalone HTML page (opens without a server).

        Framed as :meth:`frame` does, with meshcat's controls open on the animation player and a
        note saying where it is.
        """
        self._auto_frame()
        return decorate_page(self.visualizer.static_html())

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (atomically: a killed write leaves the old page)."""
        page = self.static_html()
        with atomic_path(path) as temporary:
            temporary.write_text(page, encoding="utf-8")
        return Path(path)

    def jupyter_cell(self, height: int = 500) -> Any:
        """The live scene in a notebook cell (an iframe on the loopback server), ``height`` px tall."""
        self._auto_frame()
        return self.visualizer.jupyter_cell(height=height)

    def render_static(self, height: int = 500) -> Any:
        """A self-contained snapshot of the scene (:meth:`static_html`) in a notebook cell, ``height`` px tall."""
        from IPython.display import HTML

        return HTML(
            f'<div style="height: {int(height)}px; width: 100%; overflow-x: auto; overflow-y: hidden; '
            f'resize: both"><iframe srcdoc="{srcdoc_escape(self.static_html())}" '
            'style="width: 100%; height: 100%; border: none"></iframe></div>'
        )


class RobotView:
    """One robot's visuals in a :class:`Viewer`, placed by Pinocchio's geometry placements."""

    def __init__(
        self,
        viewer: Viewer,
        robot: Robot,
        name: str,
        *,
        offset: ArrayLike = (0.0, 0.0, 0.0),
        color: int | None = None,
        colour: int | None = None,
    ):
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.name = name
        self.offset = np.asarray(offset, dtype=float)
        self.geometry = robot.visual_model()
        self._geometry_data = self.geometry.createData()
        self._data = robot.model.createData()
        loader = MeshcatVisualizer(robot.model, None, self.geometry)
        loader.initViewer(viewer=viewer.visualizer)
        paint = _pick_colour(color, colour, None)
        rgba = None if paint is None else [((paint >> s) & 0xFF) / 255.0 for s in (16, 8, 0)] + [1.0]
        loader.loadViewerModel(rootNodeName=name, visual_color=rgba)
        self._nodes = [
            loader.getViewerNodeName(o, pin.GeometryType.VISUAL) for o in self.geometry.geometryObjects
        ]
        self._scales = [np.asarray(o.meshScale, dtype=float) for o in self.geometry.geometryObjects]
        self._corners = [_box_corners(o) for o in self.geometry.geometryObjects]
        viewer.visualizer[name].set_transform(tf.translation_matrix(self.offset))
        self._viewer = viewer
        self.display(np.zeros(robot.nv))

    def placements(self, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """(node, 4×4 pose in the robot's root node) of every visual at local coordinates q.

        Rigid poses, without the meshes' scale (an animation's keys hold position and rotation
        only; :meth:`display` applies the scale).
        """
        model = self.robot.model
        pin.forwardKinematics(model, self._data, self.robot.to_pinocchio(np.asarray(q, dtype=float)))
        pin.updateGeometryPlacements(model, self._data, self.geometry, self._geometry_data)
        # node paths from Pinocchio are relative to the visualizer's root: keep the part below it
        return [
            (node, placement.homogeneous)
            for node, placement in zip(self._nodes, self._geometry_data.oMg, strict=True)
        ]

    def display(self, q: np.ndarray) -> None:
        """Show the robot at q (outside any animation); the camera then frames it at q."""
        for (node, transform), scale in zip(self.placements(q), self._scales, strict=True):
            scaled = transform.copy()
            scaled[:3, :3] *= scale  # URDF mesh scale, as Pinocchio's own viewer applies it
            self._viewer.visualizer[node].set_transform(scaled)
        self._viewer._extents[self.name] = self.extent(np.atleast_2d(q))

    def extent(self, q: np.ndarray) -> np.ndarray:
        """World points bounding the visuals at each row of q (k × n): their boxes' corners [m]."""
        points = []
        for qk in np.atleast_2d(np.asarray(q, dtype=float)):
            for (_, pose), corners in zip(self.placements(qk), self._corners, strict=True):
                points.append(corners @ pose[:3, :3].T + pose[:3, 3])
        return np.vstack(points) + self.offset

    def label_position(self, height: float = LABEL_HEIGHT) -> np.ndarray:
        """Where a label ``height`` [m] tall sits: behind the robot as displayed (+y), above its top [m].

        Behind rather than over the base, where the arm would sweep through it on screen.
        """
        extent = self._viewer._extents[self.name] - self.offset
        reach = float(np.max(np.linalg.norm(extent[:, :2], axis=1)))
        return self.offset + (0.0, reach + 0.5 * height, float(extent[:, 2].max()) + 0.6 * height)

    def tool_path(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World positions of ``frame`` along a run's q (k × n), shifted by the view's offset [m]."""
        return np.array([self.robot.frame_position(qk, frame) for qk in q]) + self.offset


def animate_run(
    robot: Robot,
    result: Any,
    *,
    name: str = "robot",
    frame: str | None = None,
    viewer: Viewer | None = None,
    color: int | None = None,
    colour: int | None = None,
    marker: tuple[str, np.ndarray] | None = None,
) -> Viewer:
    """A viewer with one recorded run animated, and its flywheel spinning beside the robot when it has one.

    ``frame`` draws that frame's traced path, in ``color`` (``0xRRGGBB``, blue by default).
    ``marker`` = (label, positions at ``result.t`` (T × 3) [m]) adds a labelled ball moving with
    the run: a suspended run's curve point Q(s(t)).
    """
    viewer = viewer or Viewer()
    view = viewer.add_robot(robot, name, label=False)
    if frame is not None:
        path = view.tool_path(result.q, frame)
        viewer.add_path(path, f"paths/{name}", color=_paint(color, colour, PATH_COLOUR), width=4.0)
    flywheels = {}
    if _has_flywheel(result):
        position, radius = _beside(view.extent(_poses(result.q)))
        flywheels[viewer.add_flywheel(name, position, radius=radius)] = name
    markers = {}
    if marker is not None:
        label, positions = marker
        markers[viewer.add_marker(name, label)] = (result.t, positions)
    viewer.animate({view: result}, flywheels=flywheels, markers=markers)
    return viewer


def compare_runs(
    robot: Robot,
    runs: Mapping[str, Any],
    *,
    contour: Any = None,
    frame: str = "tool",
    spacing: float = 1.6,
    viewer: Viewer | None = None,
) -> Viewer:
    """Arms side by side, one per run (``{"PVFC": result, "DCCL": result}``), labelled.

    Draws the desired joint-space contour as the tool path it makes (``contour.radius`` and
    ``contour.center``/``centre`` of a :class:`~pvfc.fields.JointCircleField` on joints (0, 1)),
    each traced tool path, and, for runs with a flywheel, a disc beside the arm spinning at the
    recorded flywheel velocity. The arms are ``spacing`` [m] apart along x.
    """
    viewer = viewer or Viewer()
    flywheels = {}
    views = {}
    for index, (name, result) in enumerate(runs.items()):
        offset = np.array([(index - 0.5 * (len(runs) - 1)) * spacing, 0.0, 0.0])
        view = viewer.add_robot(robot, name, offset=offset, label=False)
        views[view] = result
        colour = COLOURS.get(name, 0x2CA02C)
        label_at = view.label_position(LABEL_HEIGHT)
        viewer.add_label(name, label_at, f"labels/{name}", height=LABEL_HEIGHT, color=colour)
        if contour is not None:
            angle = np.linspace(0.0, 2.0 * math.pi, 200)
            q_contour = np.zeros((angle.size, robot.nv))
            i, j = getattr(contour, "joints", (0, 1))
            centre = _contour_centre(contour)
            q_contour[:, i] = centre[0] + contour.radius * np.cos(angle)
            q_contour[:, j] = centre[1] + contour.radius * np.sin(angle)
            contour_path = view.tool_path(q_contour, frame)
            viewer.add_path(contour_path, f"paths/{name}_contour", color=0x000000, width=3.0, dashed=True)
        viewer.add_path(view.tool_path(result.q, frame), f"paths/{name}_traced", color=colour, width=3.0)
        if _has_flywheel(result):
            position = offset + (0.55, 0.65, 0.0)
            flywheels[viewer.add_flywheel(name, position)] = name
    viewer.animate(views, flywheels=flywheels)
    return viewer


def camera_view(
    points: ArrayLike,
    azimuth: float = AZIMUTH,
    elevation: float = ELEVATION,
    *,
    fill: float = FILL,
    aspect: float = MIN_ASPECT,
    field_of_view: float = FIELD_OF_VIEW,
    billboards: Sequence[tuple[ArrayLike, float, float]] = (),
) -> CameraView:
    """The camera that frames ``points`` (k × 3) [m] from ``azimuth``, ``elevation`` [deg].

    It looks along the fixed direction −d, with d = (sin a cos e, −cos a cos e, sin e), from the
    nearest distance D at which every point lies within ``fill`` of the half field of view
    (``field_of_view`` [deg] vertically, ``aspect`` times wider across). In the camera's frame a
    point p (from the target) lies ``p·r`` right, ``p·u`` up and ``D − p·d`` deep, so it is in
    view when ``|p·u| ≤ (D − p·d)·fill·tan(fov/2)``, and likewise across. The target starts at
    the points' bounding-box centre and moves until their picture is centred too (perspective
    makes the near side of a box look larger than the far side). ``billboards`` are pictures
    that face the camera, (centre, width, height) [m]: labels.
    """
    a, e = math.radians(azimuth), math.radians(elevation)
    back = np.array([math.sin(a) * math.cos(e), -math.cos(a) * math.cos(e), math.sin(e)])
    right = np.cross(-back, (0.0, 0.0, 1.0))
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([1.0, 0.0, 0.0])
    up = np.cross(right, -back)
    corners = [
        np.asarray(centre, dtype=float) + 0.5 * (sx * width * right + sy * height * up)
        for centre, width, height in billboards
        for sx in (-1.0, 1.0)
        for sy in (-1.0, 1.0)
    ]
    points = np.vstack([np.asarray(points, dtype=float).reshape(-1, 3), *np.reshape(corners, (-1, 3))])
    if len(points) == 0 or not np.all(np.isfinite(points)):
        raise InvalidParameterError("camera_view: expected finite points, k × 3 with k ≥ 1")
    tan_up = fill * math.tan(0.5 * math.radians(field_of_view))
    tan_across = tan_up * aspect

    def fit(target: np.ndarray) -> tuple[float, float, float]:
        """The nearest distance for ``target``, and the middle of the picture it gives."""
        relative = points - target
        across, upward, toward = relative @ right, relative @ up, relative @ back
        needed = np.maximum(np.abs(upward) / tan_up, np.abs(across) / tan_across)
        # every point at least 10 near-planes deep, so none is clipped
        distance = float(np.max(toward + np.maximum(needed, 10.0 * CAMERA_NEAR)))
        depth = distance - toward
        # the picture's extent in units of the half field of view
        x, y = across / (depth * tan_across), upward / (depth * tan_up)
        return distance, 0.5 * float(x.max() + x.min()), 0.5 * float(y.max() + y.min())

    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    distance, middle_x, middle_y = fit(target)
    for _ in range(20):  # a few steps move the picture's middle to 1e-4 of the view's
        if max(abs(middle_x), abs(middle_y)) < 1e-4:
            break
        target = target + distance * (middle_x * tan_across * right + middle_y * tan_up * up)
        distance, middle_x, middle_y = fit(target)
    return CameraView(
        target=tuple(float(c) for c in target),  # type: ignore[arg-type]
        position=tuple(float(c) for c in target + distance * back),  # type: ignore[arg-type]
    )


# ---- meshcat objects meshcat-python 0.3.2 has no class for
class _Camera(g.PerspectiveCamera):
    """meshcat's default camera, placed at ``eye`` [m] from its target (scene coordinates, z up)."""

    def __init__(self, eye: np.ndarray):
        super().__init__(fov=FIELD_OF_VIEW, aspect=1.0, near=CAMERA_NEAR, far=CAMERA_FAR)
        self.eye = np.asarray(eye, dtype=float)

    def lower(self) -> dict[str, Any]:
        data: dict[str, Any] = super().lower()
        x, y, z = (float(c) for c in self.eye)
        # its node (/Cameras/default/rotated) turns the scene's z-up frame into three.js's y-up one
        data["object"]["matrix"] = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, x, z, -y, 1.0]
        return data


class _SpriteMaterial(g.GenericMaterial):
    _type = "SpriteMaterial"


class _Sprite(g.Object):
    """A three.js sprite: a picture ``width`` × ``height`` [m] that always faces the camera."""

    _type = "Sprite"

    def __init__(self, png: bytes, width: float, height: float):
        texture = g.ImageTexture(image=g.PngImage(png))
        # drawn over everything else (no depth test), so a label is never hidden by an arm
        material = _SpriteMaterial(map=texture, transparent=True, depthTest=False, depthWrite=False)
        super().__init__(g.Box([width, height, 0.0]), material)
        self.size = (float(width), float(height))

    def lower(self) -> dict[str, Any]:
        width, height = self.size
        data: dict[str, Any] = {
            "metadata": {"version": 4.5, "type": "Object"},
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": self._type,
                "material": self.material.uuid,
                "matrix": [width, 0, 0, 0, 0, height, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0],
            },
        }
        self.material.lower_in_object(data)
        return data


class _DotMaterial(g.Material):
    """Square dots ``size`` px across whatever their distance (three.js PointsMaterial, no attenuation)."""

    def __init__(self, color: int, size: float):
        super().__init__()
        self.color, self.size = int(color), float(size)

    def lower(self, object_data: dict[str, Any]) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "PointsMaterial",
            "color": self.color,
            "size": self.size,
            "sizeAttenuation": False,
        }


# ---- helpers
def _pick_colour(color: int | None, colour: int | None, default: int | None) -> int | None:
    """``color``, or its British alias ``colour``, or ``default``; both given must agree."""
    if color is not None and colour is not None and int(color) != int(colour):
        raise InvalidParameterError(
            f"color={color:#08x} and colour={colour:#08x}; give one (they are aliases)"
        )
    chosen = color if color is not None else colour
    return default if chosen is None else int(chosen)


def _paint(color: int | None, colour: int | None, default: int) -> int:
    """:func:`_pick_colour` with a colour as the default."""
    chosen = _pick_colour(color, colour, default)
    return default if chosen is None else chosen


def _contour_centre(contour: Any) -> tuple[float, float]:
    """A joint-space circle's centre, named ``center`` or ``centre`` [rad]; the origin without either."""
    for name in ("center", "centre"):
        value = getattr(contour, name, None)
        if value is not None:
            return float(value[0]), float(value[1])
    return 0.0, 0.0


def _has_flywheel(result: Any) -> bool:
    velocity = getattr(result, "flywheel_velocity", None)
    return velocity is not None and bool(np.any(np.asarray(velocity) != 0.0))


def _poses(q: np.ndarray, count: int = POSES) -> np.ndarray:
    """At most ``count`` rows of a run's q, evenly spread, the first and last included."""
    q = np.atleast_2d(q)
    return q[np.unique(np.linspace(0, len(q) - 1, min(count, len(q))).round().astype(int))]


def _beside(extent: np.ndarray) -> tuple[np.ndarray, float]:
    """A flywheel's centre on the floor to the left (−x) of a robot's extent, and its radius [m].

    Away from the default camera (which looks from +x, −y), so it does not loom in front.
    """
    low, high = extent.min(axis=0), extent.max(axis=0)
    radius = float(np.clip(0.1 * np.max(high[:2] - low[:2]), 0.03, 0.12))
    return np.array([low[0] - 1.5 * radius, 0.5 * (low[1] + high[1]), 0.0]), radius


def _box_corners(geometry_object: pin.GeometryObject) -> np.ndarray:
    """The 8 corners of a visual's bounding box in its own frame (URDF scale included) [m].

    The origin alone when the shape has no box (coal gives one for primitives and meshes).
    """
    try:
        shape = geometry_object.geometry
        shape.computeLocalAABB()
        low, high = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
    except (AttributeError, RuntimeError, TypeError):
        return np.zeros((1, 3))
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        return np.zeros((1, 3))
    return np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])]
    )


def _dotted(points: np.ndarray, dashed: bool = False) -> np.ndarray:
    """``points`` resampled evenly along the polyline, DOTS_PER_EXTENT per its largest extent [m].

    ``dashed``: only the dots of every other stretch 1/40 of the extent long.
    """
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    extent = float(np.max(points.max(axis=0) - points.min(axis=0)))
    if along[-1] <= 0.0 or extent <= 0.0:
        return points[:1]
    count = int(np.clip(math.ceil(along[-1] / extent * DOTS_PER_EXTENT), 2, MAX_DOTS))
    at = np.linspace(0.0, along[-1], count)
    if dashed:
        at = at[np.floor(at / (extent / 40.0)).astype(int) % 2 == 0]
    return np.column_stack([np.interp(at, along, points[:, k]) for k in range(3)])


def _resample(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(times, t, values[:, k]) for k in range(values.shape[1])], axis=1)


def _flywheel_angle(result: Any) -> np.ndarray:
    """x_F(t) = ∫ẋ_F dt by the trapezoid rule [rad]."""
    v = result.flywheel_velocity
    assert v is not None, "only runs with a flywheel have a flywheel angle"
    return np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(result.t))))


def _label_png(text: str, colour: int) -> tuple[bytes, float]:
    """A label's picture, bold ``text`` in a white rounded box; returns the PNG and its width/height."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0), dpi=100)
    paint = f"#{colour:06x}"
    frame = {"boxstyle": "round,pad=0.35", "facecolor": "white", "edgecolor": paint, "linewidth": 3.0}
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=36, weight="bold", color=paint, bbox=frame)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", transparent=True, bbox_inches="tight", pad_inches=0.04)
    png = buffer.getvalue()
    width, height = struct.unpack(">II", png[16:24])  # the PNG header's IHDR chunk
    return png, width / height


@atexit.register
def _close_all() -> None:
    for viewer in list(_OPEN):
        viewer.close()
