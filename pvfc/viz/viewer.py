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

:func:`compare_runs` builds the Section VI scene: two SCARAs side by side (PVFC, DCCL), the
desired contour and each traced path drawn, and each controller's flywheel as a disc spinning
at its velocity beside its arm.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import math
import os
import subprocess
import sys
import threading
import weakref
from pathlib import Path

import meshcat
import meshcat.geometry as g
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from meshcat.visualizer import ViewerWindow

from ..errors import ViewerError
from ..files import atomic_path
from ..model.robot import Robot

__all__ = ["RobotView", "Viewer", "animate_run", "compare_runs"]

SERVER_START_TIMEOUT = 30.0  # [s]
COLOURS = {"PVFC": 0x1F77B4, "DCCL": 0xFF7F0E}
_OPEN: weakref.WeakSet[Viewer] = weakref.WeakSet()


class Viewer:
    """A meshcat scene with its own loopback server, ended with the viewer.

    Attributes:
        visualizer: the ``meshcat.Visualizer`` connected to the server.
        url: the scene's address in a browser (http://127.0.0.1:PORT/static/).
        server: the server's process.
    """

    def __init__(self, *, fps: int = 30):
        self.fps = int(fps)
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

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        if getattr(self, "server", None) is not None:
            self.close()

    # ---- the scene
    def add_robot(
        self,
        robot: Robot,
        name: str,
        *,
        offset=(0.0, 0.0, 0.0),
        colour: int | None = None,
        label: bool = True,
    ) -> RobotView:
        """Load a robot's URDF visuals under ``/meshcat/{name}``, shifted by ``offset`` [m]."""
        view = RobotView(self, robot, name, offset=offset, colour=colour)
        if label:
            self.add_label(name, np.asarray(offset, dtype=float) + (0.0, -0.9, 0.02), f"labels/{name}")
        return view

    def add_path(self, points: np.ndarray, name: str, *, colour: int = 0x000000, width: float = 2.0) -> None:
        """A polyline through ``points`` (k × 3) [m], e.g. a contour or a traced path."""
        points = np.asarray(points, dtype=float)
        geometry = g.PointsGeometry(points.T.astype(np.float32))
        self.visualizer[name].set_object(g.Line(geometry, g.LineBasicMaterial(color=colour, linewidth=width)))

    def add_label(self, text: str, position, name: str, *, height: float = 0.12) -> None:
        """A flat text label lying in the ground plane at ``position`` [m] (meshcat has no text object)."""
        png, aspect = _text_png(text)
        material = g.MeshBasicMaterial(map=g.ImageTexture(image=g.PngImage(png)), transparent=True)
        self.visualizer[name].set_object(g.Box([height * aspect, height, 1e-4]), material)
        self.visualizer[name].set_transform(tf.translation_matrix(position))

    def add_flywheel(self, name: str, position, *, radius: float = 0.12, colour: int = 0x444444) -> str:
        """A disc with a marker, lying flat at ``position`` [m]; returns its node for :meth:`animate`."""
        node = f"flywheels/{name}"
        disc = g.Cylinder(height=0.02, radius=radius)
        # meshcat's cylinder axis is y: turn it to z so the disc lies flat and spins about z
        self.visualizer[node]["disc"].set_object(disc, g.MeshLambertMaterial(color=colour, opacity=0.8))
        self.visualizer[node]["disc"].set_transform(tf.rotation_matrix(math.pi / 2, [1, 0, 0]))
        marker = g.Box([0.9 * radius, 0.03, 0.025])
        self.visualizer[node]["marker"].set_object(marker, g.MeshLambertMaterial(color=0xFFD700))
        self.visualizer[node]["marker"].set_transform(tf.translation_matrix([0.45 * radius, 0.0, 0.015]))
        self._flywheel_at[node] = np.asarray(position, dtype=float)
        self.visualizer[node].set_transform(tf.translation_matrix(position))
        self.add_label(
            "flywheel",
            np.asarray(position) + (0.0, -radius - 0.08, 0.0),
            f"labels/{name}_flywheel",
            height=0.06,
        )
        return node

    def animate(
        self,
        runs: dict,
        *,
        flywheels: dict[str, str] | None = None,
        speed: float = 1.0,
        play: bool = True,
        repetitions: int = 1,
    ) -> int:
        """Send one animation of every ``{RobotView: result}`` at :attr:`fps`; returns the frame count.

        ``flywheels`` maps a node from :meth:`add_flywheel` to the run (by the RobotView's name)
        whose flywheel it shows: the disc turns by ∫ẋ_F dt. ``speed`` > 1 plays faster than real time.
        meshcat's own controls (play, pause, time scrubber) drive the result.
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
        for node, name in (flywheels or {}).items():
            result = next(r for v, r in runs.items() if v.name == name)
            angles = np.interp(self._frame_times(result, speed), result.t, _flywheel_angle(result))
            for frame, angle in enumerate(angles):
                with animation.at_frame(self.visualizer, frame) as at:
                    at[node].set_transform(self._flywheel_pose(node, angle))
        self.visualizer.set_animation(animation, play=play, repetitions=repetitions)
        return frames

    def _frame_times(self, result, speed: float) -> np.ndarray:
        """The run's times at the animation's frames [s]."""
        return np.arange(0.0, result.t[-1] + 1e-9, speed / self.fps)

    def _flywheel_pose(self, node: str, angle: float) -> np.ndarray:
        return tf.translation_matrix(self._flywheel_at[node]) @ tf.rotation_matrix(angle, [0, 0, 1])

    def static_html(self) -> str:
        """The scene and its animation as one standalone HTML page (opens without a server)."""
        return self.visualizer.static_html()

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (atomically: a killed write leaves the old page)."""
        page = self.static_html()
        with atomic_path(path) as temporary:
            temporary.write_text(page, encoding="utf-8")
        return Path(path)

    def jupyter_cell(self, height: int = 500):
        """The live scene in a notebook cell (an iframe on the loopback server)."""
        return self.visualizer.jupyter_cell(height=height)

    def render_static(self, height: int = 500):
        """A self-contained snapshot of the scene in a notebook cell (works without the server)."""
        return self.visualizer.render_static(height=height)


class RobotView:
    """One robot's visuals in a :class:`Viewer`, placed by Pinocchio's geometry placements."""

    def __init__(self, viewer: Viewer, robot: Robot, name: str, *, offset=(0.0, 0.0, 0.0), colour=None):
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.name = name
        self.offset = np.asarray(offset, dtype=float)
        self.geometry = robot.visual_model()
        self._geometry_data = self.geometry.createData()
        self._data = robot.model.createData()
        loader = MeshcatVisualizer(robot.model, None, self.geometry)
        loader.initViewer(viewer=viewer.visualizer)
        rgba = None if colour is None else [((colour >> s) & 0xFF) / 255.0 for s in (16, 8, 0)] + [1.0]
        loader.loadViewerModel(rootNodeName=name, visual_color=rgba)
        self._nodes = [
            loader.getViewerNodeName(o, pin.GeometryType.VISUAL) for o in self.geometry.geometryObjects
        ]
        self._scales = [np.asarray(o.meshScale, dtype=float) for o in self.geometry.geometryObjects]
        viewer.visualizer[name].set_transform(tf.translation_matrix(self.offset))
        self._visualizer = viewer.visualizer
        self.display(np.zeros(robot.nv))

    def placements(self, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """(node, 4×4 pose in the robot's root node) of every visual at local coordinates q."""
        model = self.robot.model
        pin.forwardKinematics(model, self._data, self.robot.to_pinocchio(np.asarray(q, dtype=float)))
        pin.updateGeometryPlacements(model, self._data, self.geometry, self._geometry_data)
        # node paths from Pinocchio are relative to the visualizer's root: keep the part below it
        return [
            (node, placement.homogeneous)
            for node, placement in zip(self._nodes, self._geometry_data.oMg, strict=True)
        ]

    def display(self, q: np.ndarray) -> None:
        """Show the robot at q (outside any animation)."""
        for node, transform in self.placements(q):
            self._visualizer[node].set_transform(transform)

    def tool_path(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World positions of ``frame`` along a run's q (k × n), shifted by the view's offset [m]."""
        return np.array([self.robot.frame_position(qk, frame) for qk in q]) + self.offset


def animate_run(
    robot: Robot, result, *, name: str = "robot", frame: str | None = None, viewer: Viewer | None = None
) -> Viewer:
    """A viewer with one recorded run animated; ``frame`` draws that frame's traced path."""
    viewer = viewer or Viewer()
    view = viewer.add_robot(robot, name, label=False)
    if frame is not None:
        viewer.add_path(view.tool_path(result.q, frame), f"paths/{name}", colour=0x1F77B4)
    viewer.animate({view: result})
    return viewer


def compare_runs(
    robot: Robot,
    runs: dict,
    *,
    contour=None,
    frame: str = "tool",
    spacing: float = 1.6,
    viewer: Viewer | None = None,
) -> Viewer:
    """Arms side by side, one per run (``{"PVFC": result, "DCCL": result}``), labelled.

    Draws the desired joint-space contour as the tool path it makes (``contour.radius``/``centre``
    of a :class:`~pvfc.fields.JointCircleField` on joints (0, 1)), each traced tool path, and, for
    runs with a flywheel, a disc beside the arm spinning at the recorded flywheel velocity.
    """
    viewer = viewer or Viewer()
    flywheels = {}
    views = {}
    for index, (name, result) in enumerate(runs.items()):
        offset = np.array([(index - 0.5 * (len(runs) - 1)) * spacing, 0.0, 0.0])
        view = viewer.add_robot(robot, name, offset=offset)
        views[view] = result
        colour = COLOURS.get(name, 0x2CA02C)
        viewer.add_path(view.tool_path(result.q, frame), f"paths/{name}_traced", colour=colour)
        if contour is not None:
            angle = np.linspace(0.0, 2.0 * math.pi, 200)
            q_contour = np.zeros((angle.size, robot.nv))
            i, j = getattr(contour, "joints", (0, 1))
            q_contour[:, i] = contour.centre[0] + contour.radius * np.cos(angle)
            q_contour[:, j] = contour.centre[1] + contour.radius * np.sin(angle)
            viewer.add_path(
                view.tool_path(q_contour, frame), f"paths/{name}_contour", colour=0x000000, width=1.0
            )
        if result.flywheel_velocity is not None and np.any(result.flywheel_velocity != 0.0):
            position = offset + (0.55, 0.65, 0.0)
            flywheels[viewer.add_flywheel(name, position)] = name
    viewer.animate(views, flywheels=flywheels)
    return viewer


# ---- helpers
def _resample(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(times, t, values[:, k]) for k in range(values.shape[1])], axis=1)


def _flywheel_angle(result) -> np.ndarray:
    """x_F(t) = ∫ẋ_F dt by the trapezoid rule [rad]."""
    v = result.flywheel_velocity
    assert v is not None, "only runs with a flywheel have a flywheel angle"
    return np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(result.t))))


def _text_png(text: str) -> tuple[bytes, float]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(0.3 * max(len(text), 1), 0.5), dpi=100)
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=24, weight="bold")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", transparent=True)
    width, height = fig.get_size_inches()
    return buffer.getvalue(), float(width / height)


@atexit.register
def _close_all() -> None:
    for viewer in list(_OPEN):
        viewer.close()
