"""The meshcat scene: a [`Viewer`][pvfc.viz.scene.Viewer] with its own loopback server, and the robots in it.

The [`Viewer`][pvfc.viz.scene.Viewer] owns its meshcat server: it starts ``python -m pvfc.viz.meshcat_server``
(web server and ZMQ socket on 127.0.0.1 only), and ends it on [`Viewer.close`][pvfc.viz.scene.Viewer.close],
on leaving a ``with`` block, at interpreter exit, and — through the server's own watch on its parent — when
this process is killed. It keeps what each drawn element spans, so that the camera frames it
([`pvfc.viz.camera`][pvfc.viz.camera]); what it draws besides robots is in
[`pvfc.viz.markers`][pvfc.viz.markers], how a run becomes keyframes in
[`pvfc.viz.animation`][pvfc.viz.animation].
"""

from __future__ import annotations

import atexit
import contextlib
import os
import subprocess
import sys
import threading
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from meshcat.visualizer import ViewerWindow, srcdoc_escape
from numpy.typing import ArrayLike

from ..arguments import brief, finite_number
from ..errors import InvalidParameterError, ViewerError
from ..files import atomic_path
from ..model.robot import Robot
from ..simulation.result import SimulationResult
from . import animation as keys
from .camera import AZIMUTH, ELEVATION, CameraView, MeshcatCamera, camera_view
from .markers import (
    LABEL_COLOUR,
    LABEL_HEIGHT,
    draw_flywheel,
    draw_label,
    draw_path,
    draw_target,
    paint,
    pick_colour,
)
from .meshcat_server import decorate_page
from .meshes import compact_loader
from .skeleton import stick_figure
from .static_page import in_order

__all__ = ["SERVER_START_TIMEOUT", "RobotView", "Viewer", "open_viewers"]

SERVER_START_TIMEOUT = 30.0  # [s]
_OPEN: weakref.WeakSet[Viewer] = weakref.WeakSet()


def open_viewers() -> list[Viewer]:
    """The viewers of this process whose server has not been ended by `Viewer.close`."""
    return list(_OPEN)


@dataclass
class _Framing:
    """What `Viewer.frame` was last asked for: points (k × 3) [m] or None for all, angles [deg]."""

    points: np.ndarray | None = None
    azimuth: float = AZIMUTH
    elevation: float = ELEVATION


def _start_server() -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "pvfc.viz.meshcat_server", "--parent", str(os.getpid())],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,  # a Ctrl-C in a notebook cell does not take the server down
    )


def _read_urls(server: subprocess.Popen[str]) -> tuple[str, str]:
    """(ZMQ address, web address) the server prints when it is ready."""
    assert server.stdout is not None, "the server is started with its stdout piped"
    found: dict[str, str] = {}
    watchdog = threading.Timer(SERVER_START_TIMEOUT, server.kill)  # a hung start ends here
    watchdog.start()
    try:
        while len(found) < 2:
            line = server.stdout.readline()
            if not line:
                code = server.wait()
                raise ViewerError(
                    f"the meshcat server exited with code {code} before it was ready "
                    f"(or did not start within {SERVER_START_TIMEOUT:g} s)"
                )
            key, _, value = line.strip().partition("=")
            found[key] = value
    finally:
        watchdog.cancel()
    return found["zmq_url"], found["web_url"]


class Viewer:
    """A meshcat scene with its own loopback server, ended with the viewer.

    Attributes:
        visualizer: the ``meshcat.Visualizer`` connected to the server.
        url: the scene's address in a browser (http://127.0.0.1:PORT/static/).
        server: the server's process.
        auto_frame: aim the camera at everything drawn when a scene is animated or shown
            ([`animate`][pvfc.viz.scene.Viewer.animate], [`static_html`][pvfc.viz.scene.Viewer.static_html],
            [`jupyter_cell`][pvfc.viz.scene.Viewer.jupyter_cell]); [`frame`][pvfc.viz.scene.Viewer.frame] does
            it on request.
        camera: the view last sent, None before the first.
    """

    _window: ViewerWindow | None = None  # None until connected and once closed
    _started = False  # the server process exists (so close() has one to end)

    def __init__(self, *, fps: int = 30, auto_frame: bool = True):
        rate = keys.checked_rate("Viewer: fps", fps)
        if rate != int(rate):
            raise InvalidParameterError(
                f"Viewer: fps = {fps!r}; expected a whole number of frames per second"
            )
        self.fps = int(rate)
        self.auto_frame = bool(auto_frame)
        self.camera: CameraView | None = None
        self.server = _start_server()
        self._started = True
        _OPEN.add(self)
        try:
            zmq_url, self.url = _read_urls(self.server)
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
        self._framing = _Framing()

    # ---- lifetime
    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self.server.poll() is None

    def close(self) -> None:
        """End the server (idempotent)."""
        if self._window is not None:
            self._window.zmq_socket.close(linger=0)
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
        if self._started:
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
        chosen = pick_colour(color, colour, None)
        view = RobotView(self, robot, name, offset=offset, color=chosen)
        if label:
            self.add_label(
                name,
                view.label_position(LABEL_HEIGHT),
                f"labels/{name}",
                height=LABEL_HEIGHT,
                color=LABEL_COLOUR if chosen is None else chosen,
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
        draw_path(self.visualizer[name], points, paint(color, colour, 0x000000), width, dashed)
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
        width = draw_label(self.visualizer[name], text, paint(color, colour, LABEL_COLOUR), height)
        centre = np.asarray(position, dtype=float)
        self.visualizer[name].set_transform(tf.translation_matrix(centre))
        self._billboards[name] = (centre, width, height)

    def add_flywheel(
        self,
        name: str,
        position: ArrayLike,
        *,
        radius: float = 0.12,
        color: int | None = None,
        colour: int | None = None,
    ) -> str:
        """A disc with a marker, lying flat at ``position`` [m], labelled; returns its node for `animate`."""
        node = f"flywheels/{name}"
        centre = np.asarray(position, dtype=float)
        draw_flywheel(self.visualizer[node], radius, paint(color, colour, 0x444444))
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
        """A ball with a label riding above it, moved by `animate`'s ``markers``; returns its node.

        E.g. a suspended curve's point Q(s(t)), the point the robot is pulled toward.
        """
        node = f"markers/{name}"
        draw_target(self.visualizer[node], label, radius, paint(color, colour, 0xD62728))
        return node

    def animate(
        self,
        runs: Mapping[RobotView, SimulationResult],
        *,
        flywheels: Mapping[str, str] | None = None,
        markers: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
        speed: float = 1.0,
        play: bool = True,
        repetitions: int = 1,
    ) -> int:
        """Send one animation of every ``{RobotView: result}`` at `fps`; returns the frame count.

        ``flywheels`` maps a node from [`add_flywheel`][pvfc.viz.scene.Viewer.add_flywheel] to the run (by the
        RobotView's name) whose flywheel it shows: the disc turns by ∫ẋ_F dt. ``markers`` maps a node from
        [`add_marker`][pvfc.viz.scene.Viewer.add_marker] to its (times [s], positions (T × 3) [m]). ``speed``
        > 1 plays faster than real time.
        meshcat's own controls (play, pause, time scrubber) drive the result. The camera then
        frames the scene (`auto_frame`), the robots over every pose of their runs.

        Raises:
            InvalidParameterError: a run is not a SimulationResult, or a flywheel names no run.
        """
        speed = keys.checked_rate("animate: speed", speed)
        by_name: dict[str, SimulationResult] = {}
        for view, result in runs.items():
            by_name.setdefault(view.name, keys.check_result(result, f"animate {view.name!r}", view.robot))
        for node, name in (flywheels or {}).items():  # checked before any key is written
            if node not in self._flywheel_at or name not in by_name:
                raise InvalidParameterError(
                    f"animate: flywheel {node!r} shows run {name!r}; expected a node of add_flywheel "
                    f"({sorted(self._flywheel_at)}) and a run's name ({sorted(by_name)})"
                )
        frames = 0
        for view, result in runs.items():
            times = keys.frame_times(float(result.t[-1]), speed, self.fps)
            frames = max(
                frames, keys.key_robot(self._animation, self.visualizer, view.placements, result, times)
            )
            self._extents[view.name] = view.extent(keys.poses(result.q))
        for node, name in (flywheels or {}).items():
            result = by_name[name]
            times = keys.frame_times(float(result.t[-1]), speed, self.fps)
            keys.key_flywheel(self._animation, self.visualizer, node, self._flywheel_at[node], result, times)
        for node, (times, positions) in (markers or {}).items():
            at = keys.frame_times(float(np.asarray(times)[-1]), speed, self.fps)
            keys.key_target(self._animation, self.visualizer, node, (times, positions), at)
            self._extents[node] = np.asarray(positions)[:: max(1, len(positions) // 500)]
        self.visualizer.set_animation(self._animation, play=play, repetitions=repetitions)
        self._auto_frame()
        return frames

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
        ([`camera_view`][pvfc.viz.camera.camera_view]). Points and angles given here are kept for the
        later automatic framings; ``Viewer(auto_frame=False)`` leaves the camera to these calls alone.
        """
        framing = self._framing
        # checked before any is kept: a refused call must not break the later automatic framings
        chosen_points = None if points is None else _points("frame: points", points)
        chosen_azimuth = None if azimuth is None else finite_number("frame: azimuth", azimuth, unit="deg")
        chosen_elevation = (
            None if elevation is None else finite_number("frame: elevation", elevation, unit="deg")
        )
        if chosen_elevation is not None and abs(chosen_elevation) > 90.0:
            raise InvalidParameterError(
                f"frame: elevation = {chosen_elevation:g} deg; expected −90 to 90 deg"
            )
        if chosen_points is not None:
            framing.points = chosen_points
        if chosen_azimuth is not None:
            framing.azimuth = chosen_azimuth
        if chosen_elevation is not None:
            framing.elevation = chosen_elevation
        chosen = framing.points
        billboards: list[tuple[np.ndarray, float, float]] = []
        if chosen is None:
            if not (self._extents or self._billboards):
                raise InvalidParameterError("frame: nothing drawn yet and no points given")
            chosen = np.vstack([np.zeros((0, 3)), *self._extents.values()])
            billboards = list(self._billboards.values())
        view = camera_view(chosen, framing.azimuth, framing.elevation, billboards=billboards)
        if not view.close_to(self.camera):
            self._send_camera(view)
        return view

    def _auto_frame(self) -> None:
        if self.auto_frame and (self._extents or self._billboards or self._framing.points is not None):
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
        self.visualizer["/Cameras/default/rotated"].set_object(MeshcatCamera(eye))
        self.camera = view

    # ---- pages
    def static_html(self) -> str:
        """The scene and its animation as one standalone HTML page (opens without a server).

        Framed as [`frame`][pvfc.viz.scene.Viewer.frame] does, with meshcat's controls open on the animation
        player and a note saying where it is; its commands are drawn in order, the animation last
        (`pvfc.viz.static_page`).
        """
        self._auto_frame()
        page: str = decorate_page(in_order(self.visualizer.static_html()))
        return page

    def save_html(self, path: str | Path) -> Path:
        """Write `static_html` to ``path`` (atomically: a killed write leaves the old page)."""
        page = self.static_html()
        with atomic_path(path) as temporary:
            temporary.write_text(page, encoding="utf-8")
        return Path(path)

    def jupyter_cell(self, height: int = 500) -> Any:
        """The live scene in a notebook cell (an iframe on the loopback server), ``height`` px tall."""
        self._auto_frame()
        return self.visualizer.jupyter_cell(height=height)

    def render_static(self, height: int = 500) -> Any:
        """A self-contained snapshot of the scene (`static_html`) in a notebook cell, ``height`` px tall."""
        from IPython.display import HTML

        return HTML(
            f'<div style="height: {int(height)}px; width: 100%; overflow-x: auto; overflow-y: hidden; '
            f'resize: both"><iframe srcdoc="{srcdoc_escape(self.static_html())}" '
            'style="width: 100%; height: 100%; border: none"></iframe></div>'
        )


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


class RobotView:
    """One robot's visuals in a `Viewer`, placed by Pinocchio's geometry placements."""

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
        self.robot = robot
        self.name = name
        self.offset = np.asarray(offset, dtype=float)
        self.geometry = robot.visuals.visual_model()
        if self.geometry.ngeoms == 0:  # a URDF of inertias only (the shipped fr3, rrpc_arm): its skeleton
            self.geometry = stick_figure(robot.model)
        self._geometry_data = self.geometry.createData()
        self._data = robot.model.createData()
        loader = compact_loader(robot.model, self.geometry)
        loader.initViewer(viewer=viewer.visualizer)
        chosen = pick_colour(color, colour, None)
        rgba = None if chosen is None else [((chosen >> s) & 0xFF) / 255.0 for s in (16, 8, 0)] + [1.0]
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
        only; [`display`][pvfc.viz.scene.RobotView.display] applies the scale).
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
        """World points bounding the visuals at each row of q (k × n): their boxes' corners [m].

        Shapes without a box (none, or none coal can bound) leave the joints' origins, so the
        camera still frames where the robot moves.
        """
        points = []
        for qk in np.atleast_2d(np.asarray(q, dtype=float)):
            for (_, pose), corners in zip(self.placements(qk), self._corners, strict=True):
                points.append(corners @ pose[:3, :3].T + pose[:3, 3])
            if not self._corners:  # placements ran the kinematics at qk: the joints' origins
                points.append(np.array([placement.translation for placement in self._data.oMi]))
        bounds: np.ndarray = np.vstack(points) + self.offset
        return bounds

    def label_position(self, height: float = LABEL_HEIGHT) -> np.ndarray:
        """Where a label ``height`` [m] tall sits: behind the robot as displayed (+y), above its top [m].

        Behind rather than over the base, where the arm would sweep through it on screen.
        """
        extent = self._viewer._extents[self.name] - self.offset
        reach = float(np.max(np.linalg.norm(extent[:, :2], axis=1)))
        above: np.ndarray = self.offset + (
            0.0,
            reach + 0.5 * height,
            float(extent[:, 2].max()) + 0.6 * height,
        )
        return above

    def tool_path(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World positions of ``frame`` along a run's q (k × n), shifted by the view's offset [m]."""
        path: np.ndarray = np.array([self.robot.frame_position(qk, frame) for qk in q]) + self.offset
        return path


@atexit.register
def _close_all() -> None:
    for viewer in list(_OPEN):
        viewer.close()


def _points(name: str, points: ArrayLike) -> np.ndarray:
    """``points`` as a (k × 3) array of finite world points [m], k ≥ 1, refused by ``name`` otherwise."""
    try:
        array = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        array = np.full((1, 1), np.nan)
    if array.size == 0 or array.shape[-1:] != (3,) or array.ndim > 2 or not np.all(np.isfinite(array)):
        raise InvalidParameterError(
            f"{name} = {brief(points)}; expected k × 3 finite world points [m], k ≥ 1"
        )
    return array.reshape(-1, 3)
