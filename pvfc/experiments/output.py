"""What a scenario gives back: its main run, other runs, its numbers, its summary and its figures."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidParameterError
from ..files import atomic_path
from ..model.robot import Robot
from ..simulation import SimulationResult

if TYPE_CHECKING:
    from ..viz.markers import Contour
    from ..viz.viewer import Viewer

__all__ = ["Scene", "ScenarioOutput", "comparison_scene", "drawn_by", "prefixed", "run_scene"]

#: Fills a viewer with a scenario's animation (the viewer is imported only when one is drawn).
Scene = Callable[["Viewer"], "Viewer"]


@dataclass
class ScenarioOutput:
    """What a scenario produced.

    Attributes:
        name: the scenario's name.
        result: the main run (what ``--out`` writes under the documented names).
        extras: further arrays for the ``.npz`` (other runs, prefixed by their label).
        text: text files (e.g. a table) by file name, written beside the figures.
        scene: fills a `pvfc.viewer.Viewer` with the scenario's animation.
        metrics: the numbers the scenario is judged by, by name.
        summary: lines for the one-screen summary.
        plot: writes the scenario's figures as PNG into a folder, returning their paths.
    """

    name: str
    result: SimulationResult
    metrics: dict[str, float]
    summary: list[str]
    plot: Callable[[Path], list[Path]]
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    text: dict[str, str] = field(default_factory=dict)
    scene: Scene | None = None

    def save(self, path: str | Path) -> Path:
        """Write the main run's arrays, the extras and the metrics to one ``.npz`` file."""
        self.result.meta["metrics"] = self.metrics
        self.result.meta["scenario"] = self.name
        return self.result.save(path, extras=self.extras)

    def save_html(self, path: str | Path) -> Path:
        """Write the scenario's meshcat animation as a standalone HTML page (a server runs meanwhile)."""
        from ..viz.viewer import Viewer

        if self.scene is None:
            raise InvalidParameterError(f"scenario {self.name!r} has no animation")
        with Viewer() as viewer:
            self.scene(viewer)
            return viewer.save_html(path)

    def save_text(self, folder: str | Path, stem: str | None = None) -> list[Path]:
        """Write the text files (tables) into ``folder`` as ``{stem}_{name}`` (``stem``: the scenario's name by default).

        The CLI gives the arrays' file stem, so two runs written to one folder under their own
        ``--out`` names keep their own tables.
        """
        paths = []
        for name, content in self.text.items():
            path = Path(folder) / f"{self.name if stem is None else stem}_{name}"
            with atomic_path(path) as temporary:
                temporary.write_text(content + "\n", encoding="utf-8")
            paths.append(path)
        return paths


def drawn_by(module: str, function: str) -> Callable[..., list[Path]]:
    """The figure function ``function`` of ``pvfc.experiments.{module}``, imported when it draws.

    A scenario's figures need matplotlib (half a second to import); a run that draws none (``pvfc
    run --no-plot``, a sweep's cases, a notebook) should not pay for it.
    """

    def draw(*args: Any, **kwargs: Any) -> list[Path]:
        figures: list[Path] = getattr(importlib.import_module(f"pvfc.experiments.{module}"), function)(
            *args, **kwargs
        )
        return figures

    draw.__name__ = draw.__qualname__ = function
    return draw


def prefixed(label: str, result: SimulationResult) -> dict[str, np.ndarray]:
    """A run's arrays named ``{label}_{name}``, for a scenario's extras (e.g. ``dccl_w1_q``), and its meta.

    The meta (``{label}_meta``, JSON: its energy report, its state's names) is what
    [`load_runs`][pvfc.simulation.result.load_runs] gives the run back with.
    """
    arrays = {f"{label}_{name}": values for name, values in result.arrays().items()}
    arrays[f"{label}_meta"] = np.array(result.meta_text())
    return arrays


def comparison_scene(
    robot: Robot,
    runs: dict[str, SimulationResult],
    contour: Contour | np.ndarray | None = None,
    *,
    columns: int | None = None,
    markers: dict[str, tuple[str, np.ndarray]] | None = None,
    colours: dict[str, int] | None = None,
) -> Scene:
    """Runs of one robot side by side (`pvfc.viz.compare_runs`, in rows of ``columns``), as a scene.

    ``contour`` may be world points (k × 3) [m] already: a path computed by the scenario.
    """

    def scene(viewer: Viewer) -> Viewer:
        from ..viz.markers import Polyline
        from ..viz.viewer import compare_runs

        drawn = Polyline(contour) if isinstance(contour, np.ndarray) else contour
        return compare_runs(
            robot, runs, contour=drawn, columns=columns, markers=markers, colours=colours, viewer=viewer
        )

    return scene


def run_scene(
    robot: Robot,
    result: SimulationResult,
    *,
    name: str = "robot",
    frame: str | None = None,
    path: np.ndarray | None = None,
    marker: tuple[str, np.ndarray] | None = None,
) -> Scene:
    """One run animated (`pvfc.viz.animate_run`), with ``frame``'s traced path and a desired ``path``.

    ``marker`` = (label, positions at the run's samples): a labelled ball moving with the run.
    """

    def scene(viewer: Viewer) -> Viewer:
        from ..viz.viewer import animate_run

        animate_run(robot, result, name=name, frame=frame, viewer=viewer, marker=marker)
        if path is not None:
            viewer.add_path(path, "paths/desired", colour=0x000000, width=1.0)
        return viewer

    return scene
