"""Ready-made scenes of recorded runs: one run animated, or several side by side with their contour.

[`animate_run`][pvfc.viz.runs.animate_run] shows one run, with its flywheel when it has one;
[`compare_runs`][pvfc.viz.runs.compare_runs] builds the Section VI scene: two SCARAs side by side (PVFC,
DCCL), the desired contour and each traced path drawn, and each controller's flywheel as a disc spinning at
its velocity beside its arm.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..simulation.result import SimulationResult
from .animation import check_result, has_flywheel, poses
from .markers import LABEL_HEIGHT, PATH_COLOUR, DrawnCurve, JointCircle, as_contour, contour_joint_path, paint
from .scene import RobotView, Viewer

__all__ = ["COLOURS", "animate_run", "compare_runs"]

COLOURS = {"PVFC": 0x1F77B4, "DCCL": 0xFF7F0E}  # a run's colour by its name
OTHER_COLOUR = 0x2CA02C  # a run not named in COLOURS
ROW_SPACING = 1.5  # rows of arms this many times further apart than columns: the labels sit between them


def _beside(extent: np.ndarray) -> tuple[np.ndarray, float]:
    """A flywheel's centre on the floor to the left (−x) of a robot's extent, and its radius [m].

    Away from the default camera (which looks from +x, −y), so it does not loom in front.
    """
    low, high = extent.min(axis=0), extent.max(axis=0)
    radius = float(np.clip(0.1 * np.max(high[:2] - low[:2]), 0.03, 0.12))
    return np.array([low[0] - 1.5 * radius, 0.5 * (low[1] + high[1]), 0.0]), radius


def animate_run(
    robot: Robot,
    result: SimulationResult,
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

    Raises:
        InvalidParameterError: ``result`` is not a SimulationResult.
    """
    result = check_result(result, f"animate_run {name!r}", robot)
    ink = paint(color, colour, PATH_COLOUR)
    viewer = viewer or Viewer()
    view = viewer.add_robot(robot, name, label=False)
    if frame is not None:
        viewer.add_path(view.tool_path(result.q, frame), f"paths/{name}", color=ink, width=4.0)
    flywheels = {}
    if has_flywheel(result):
        position, radius = _beside(view.extent(poses(result.q)))
        flywheels[viewer.add_flywheel(name, position, radius=radius)] = name
    targets = {}
    if marker is not None:
        label, positions = marker
        targets[viewer.add_marker(name, label)] = (result.t, positions)
    viewer.animate({view: result}, flywheels=flywheels, markers=targets)
    return viewer


def _contour_path(view: RobotView, contour: JointCircle | DrawnCurve, frame: str) -> np.ndarray:
    """The desired contour in the world beside ``view`` (k × 3) [m].

    A joint-space circle as the path ``frame`` takes around it; a drawn curve as its own points.
    """
    if isinstance(contour, JointCircle):
        return view.tool_path(contour_joint_path(contour, view.robot.nv), frame)
    points: np.ndarray = np.asarray(contour.points(), dtype=float) + view.offset
    return points


def compare_runs(
    robot: Robot,
    runs: Mapping[str, SimulationResult],
    *,
    contour: JointCircle | DrawnCurve | None = None,
    frame: str = "tool",
    spacing: float = 1.6,
    columns: int | None = None,
    markers: Mapping[str, tuple[str, np.ndarray]] | None = None,
    colours: Mapping[str, int] | None = None,
    viewer: Viewer | None = None,
) -> Viewer:
    """Arms side by side, one per run (``{"PVFC": result, "DCCL": result}``), labelled.

    Draws the desired ``contour`` (a [`JointCircle`][pvfc.viz.viewer.JointCircle] such as a
    [`JointCircleField`][pvfc.fields.JointCircleField], as the path of ``frame`` around it; or a
    [`DrawnCurve`][pvfc.viz.viewer.DrawnCurve] such as a [`CircleContour`][pvfc.fields.CircleContour], as it
    is), each traced path of ``frame``, and, for runs with a flywheel, a disc beside the arm
    spinning at the recorded flywheel velocity. The arms are ``spacing`` [m] apart along x, in rows
    of ``columns`` (default: one row) going back along +y, 1.5 ``spacing`` apart, the first row furthest: a table of runs
    (e.g. the controllers down, the speeds across). ``markers`` = {run: (label, positions at its
    samples (T × 3) [m])} adds a labelled ball moving with that run (a suspended run's Q(s(t))).
    A run's colour is ``colours[name]``, else that of the first word of its name in
    ``COLOURS`` ("PVFC, 2 rad/s" is PVFC's blue).

    Raises:
        InvalidParameterError: a run is not a SimulationResult, ``columns`` is not a positive
            integer, a marker names no run, or ``contour`` lacks what the viewer draws (it names
            the members missing).
    """
    checked = {name: check_result(result, f"compare_runs {name!r}", robot) for name, result in runs.items()}
    if not checked:  # "columns = 0" named an argument the caller never gave
        raise InvalidParameterError("compare_runs: runs = {}; expected at least one {name: SimulationResult}")
    offsets = _table_offsets(len(checked), spacing, len(checked) if columns is None else columns)
    unknown = sorted(set(markers or {}) - set(checked))
    if unknown:
        raise InvalidParameterError(
            f"compare_runs: markers for {unknown}, which name no run; runs: {list(checked)}"
        )
    drawn = None if contour is None else as_contour(contour)
    viewer = viewer or Viewer()
    flywheels, targets, views = {}, {}, {}
    for (name, result), offset in zip(checked.items(), offsets, strict=True):
        view = viewer.add_robot(robot, name, offset=offset, label=False)
        views[view] = result
        ink = (colours or {}).get(name, COLOURS.get(name.split(",")[0].split()[0], OTHER_COLOUR))
        viewer.add_label(
            name, view.label_position(LABEL_HEIGHT), f"labels/{name}", height=LABEL_HEIGHT, color=ink
        )
        if drawn is not None:
            path = _contour_path(view, drawn, frame)
            viewer.add_path(path, f"paths/{name}_contour", color=0x000000, width=3.0, dashed=True)
        viewer.add_path(view.tool_path(result.q, frame), f"paths/{name}_traced", color=ink, width=3.0)
        if has_flywheel(result):
            flywheels[viewer.add_flywheel(name, offset + (0.55, 0.65, 0.0))] = name
        if name in (markers or {}):
            label, positions = (markers or {})[name]
            targets[viewer.add_marker(name, label)] = (result.t, np.asarray(positions, dtype=float) + offset)
    viewer.animate(views, flywheels=flywheels, markers=targets)
    return viewer


def _table_offsets(count: int, spacing: float, columns: object) -> list[np.ndarray]:
    """Where each of ``count`` arms stands [m]: rows of ``columns`` along x, centred, rows back along +y."""
    if isinstance(columns, bool) or not isinstance(columns, int) or columns < 1:
        raise InvalidParameterError(f"compare_runs: columns = {columns!r}; expected a positive integer")
    rows = -(-count // columns)
    width = min(count, columns)
    return [
        np.array(
            [(index % columns - 0.5 * (width - 1)) * spacing, (rows - 1 - index // columns) * spacing, 0.0]
        )
        for index in range(count)
    ]
