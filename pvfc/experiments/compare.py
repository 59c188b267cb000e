"""``pvfc run compare``: PVFC, PassiveDS, the tank impedance tracker and DCCL on one task, one condition.

The controllers ([`CONTROLLERS`][pvfc.experiments.compare_runs.CONTROLLERS]) each drive the same plant
from the same start at rest at the same speed ([`compare_tasks`][pvfc.experiments.compare_tasks]: the field
for the field followers, the field integrated from the start for the trackers), sampled at 1 kHz.
Each run gets one row of figures ([`FIGURES`][pvfc.experiments.compare_runs.FIGURES]): the contour
error's mean and maximum [rad], the speed error [rad/s], the energy created beyond the
controller's own storage on the true states [J] ([`energy_created`][pvfc.experiments.compare_runs.energy_created]),
and the peak torque [N·m].
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..arguments import finite_number
from ..errors import InvalidParameterError
from ..simulation import SimulationResult
from .compare_runs import CONDITIONS, CONTROLLER_LABELS, CONTROLLERS, FIGURES, available, run_figures, run_one
from .compare_tasks import CompareTask, circle_task, eight_task, lasa_task
from .output import ScenarioOutput, comparison_scene, prefixed
from .scenario_file import MAX_DURATION, nearest

__all__ = ["TASKS", "compare", "compare_table", "make_task"]

#: the tasks, by name
TASKS = ("circle", "lasa", "figure-eight", "wall")


def make_task(name: str, duration: float | None = None) -> CompareTask:
    """The task called ``name`` ([`TASKS`][pvfc.experiments.compare.TASKS]), its runs ``duration`` long (None: the task's own) [s].

    A duration too short for the task's figures is refused here, before any run: the figures are
    taken after the task's ``settle``, and the wall's after the wall is gone (its overshoot).
    """
    if name == "circle":
        task = circle_task(duration)
    elif name == "lasa":
        task = lasa_task(duration)
    elif name == "figure-eight":
        task = eight_task(duration)
    elif name == "wall":
        from .compare_wall import MIN_WALL_DURATION, wall_task
        from .wall import REMOVE_AT

        if duration is not None and duration < MIN_WALL_DURATION:
            raise InvalidParameterError(
                f"the wall task's duration = {duration:g} s; the wall goes at {REMOVE_AT:g} s and the "
                f"overshoot is measured after it: expected at least {MIN_WALL_DURATION:g} s"
            )
        return wall_task(duration)
    else:
        raise InvalidParameterError(
            f"task = {name!r}{nearest(name, TASKS)}; expected one of {', '.join(TASKS)}"
        )
    if duration is not None and duration <= task.settle:
        raise InvalidParameterError(
            f"the {name} task's duration = {duration:g} s; its figures are taken after {task.settle:g} s: "
            "expected a longer duration"
        )
    return task


def _check(task: str, controller: str | None, condition: str, duration: float | None) -> tuple[str, ...]:
    """The named task, controllers and condition, each refused by name when unknown; the controllers run."""
    if task not in TASKS:
        raise InvalidParameterError(
            f"--task {task!r}{nearest(task, TASKS)}; expected one of {', '.join(TASKS)}"
        )
    if controller is not None and controller not in CONTROLLERS:
        raise InvalidParameterError(
            f"--controller {controller!r}{nearest(controller, CONTROLLERS)}; expected one of {', '.join(CONTROLLERS)}"
        )
    if condition not in CONDITIONS:
        raise InvalidParameterError(
            f"--condition {condition!r}{nearest(condition, CONDITIONS)}; expected one of {', '.join(CONDITIONS)}"
        )
    if duration is not None:
        duration = finite_number("duration", duration, positive=True, unit="s")
        if duration > MAX_DURATION:
            raise InvalidParameterError(f"duration = {duration:g} s; expected at most {MAX_DURATION:g} s")
    return tuple(available()) if controller is None else (controller,)


#: the table's short column names, by figure
COLUMNS = {
    "mean_contour_error": "mean error",
    "max_contour_error": "max error",
    "speed_error": "speed error",
    "energy_created": "created",
    "energy_created_relative": "created/k̄",
    "energy_regulation": "regulation",
    "peak_torque": "peak |τ|",
    "peak_contact_force": "peak F",
    "mean_contact_force": "mean F",
    "injected_energy": "injected",
    "overshoot": "overshoot",
}


def compare_table(rows: dict[str, dict[str, float]]) -> str:
    """The per-controller table of figures: one row per controller, one column per figure (the wall's too)."""
    from .compare_wall import CONTACT_FIGURES

    units = {name: unit for name, (_, unit) in FIGURES.items()} | CONTACT_FIGURES
    shown = [name for name in units if all(name in values for values in rows.values())]
    head = f"  {'controller':15s}" + "".join(f" {COLUMNS[name]:>12s}" for name in shown)
    unit_line = f"  {'':15s}" + "".join(f" {'[' + units[name] + ']':>12s}" for name in shown)
    body = [
        f"  {CONTROLLER_LABELS[name]:15s}" + "".join(f" {_cell(values[key])}" for key in shown)
        for name, values in rows.items()
    ]
    return "\n".join([head, unit_line, *body])


def _cell(value: float) -> str:
    """A figure in the table: a number, or a dash where the controller has none (DCCL's regulation: NaN)."""
    return f"{'—':>12s}" if math.isnan(value) else f"{value:12.4g}"


def compare(
    *,
    task: str = "circle",
    controller: str | None = None,
    condition: str = "nominal",
    duration: float | None = None,
    progress: bool | None = None,
) -> ScenarioOutput:
    """PVFC, PassiveDS, the tank impedance tracker and DCCL on one task under one condition, same plant and speed.

    Args:
        task: ``circle`` (Section VI), ``lasa`` (a learned field), ``figure-eight`` or ``wall``.
        controller: one of [`CONTROLLERS`][pvfc.experiments.compare_runs.CONTROLLERS]; None: all four
            (those this installation has: [`available`][pvfc.experiments.compare_runs.available]).
        condition: ``nominal``, ``pushes``, ``inertia-0.8``, ``inertia-1.2``, ``payload`` or ``hardware``.
        duration: each run's length [s] (None: the task's own).
        progress: show a progress bar (None: when the terminal is interactive).

    Returns:
        The first controller's run as the main result, the others' arrays as extras prefixed by
        their name (``dccl_q``…), and ``{controller}_{figure}`` metrics for each figure of
        [`FIGURES`][pvfc.experiments.compare_runs.FIGURES].

    Raises:
        InvalidParameterError: an unknown task, controller or condition (named, with the
            nearest valid one), a bad duration, or a controller this installation lacks.
    """
    names = _check(task, controller, condition, duration)
    case = make_task(task, duration)  # a duration too short for the task's figures is refused there
    runs: dict[str, SimulationResult] = {}
    rows: dict[str, dict[str, float]] = {}
    from tqdm import tqdm

    for name in tqdm(
        names, desc="compare runs", disable=None if progress is None else not progress, leave=False
    ):
        runs[name] = run_one(case, name, condition, duration)
        rows[name] = run_figures(case, runs[name]).values
    metrics = {f"{name}_{key}": value for name, values in rows.items() for key, value in values.items()}
    table = compare_table(rows)
    main = runs[names[0]]
    main.meta.update(
        {"task": task, "condition": condition, "controllers": list(names), "table": table, "run": names[0]}
    )  # "run": load_runs names the main run by its controller, as it names the others
    extras = {
        key: value
        for name in names[1:]
        for key, value in prefixed(name.replace("-", "_"), runs[name]).items()
    }
    lines = [
        f"compare: task {task}, condition {condition}, runs of {main.t[-1]:g} s sampled at 1 kHz, "
        f"figures on t ≥ {case.settle:g} s",
        *table.splitlines(),
    ]
    missing = [CONTROLLER_LABELS[name] for name in CONTROLLERS if name not in names and controller is None]
    if missing:
        lines.append(f"  not in this installation, not run: {', '.join(missing)}")
    return ScenarioOutput(
        name="compare",
        result=main,
        metrics=metrics,
        summary=lines,
        extras=extras,
        text={"table.txt": table},
        plot=lambda folder: _figures(case, runs, Path(folder)),
        scene=comparison_scene(case.robot, {CONTROLLER_LABELS[n]: r for n, r in runs.items()}),
    )


def _figures(case: CompareTask, runs: dict[str, SimulationResult], folder: Path) -> list[Path]:
    """The paths in joint space and each run's distance to the path and energy created over time."""
    from ..viz.plotting import save_figure, subplots

    fig, (paths, distance, created) = subplots(1, 3, figsize=(15, 4.2))
    if case.path_points is not None:
        paths.plot(case.path_points[:, 0], case.path_points[:, 1], "k--", lw=0.8, label="path")
    else:
        angle = np.linspace(0.0, 2 * np.pi, 400)
        paths.plot(np.cos(angle), np.sin(angle), "k--", lw=0.8, label="path")
    for name, result in runs.items():
        label = CONTROLLER_LABELS[name]
        figures = run_figures(case, result)
        paths.plot(result.q[:, 0], result.q[:, 1], lw=1.0, label=label)
        distance.plot(result.t, figures.distance, lw=1.0, label=label)
        created.plot(result.t, figures.created, lw=1.0, label=label)
    paths.set(xlabel="q₁ [rad]", ylabel="q₂ [rad]", title=f"{case.name}: paths", aspect="equal")
    distance.set(xlabel="t [s]", ylabel="distance to the path [rad]", title="contour error")
    created.set(xlabel="t [s]", ylabel="[J]", title="energy created beyond the storage")
    for ax in (paths, distance, created):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return [save_figure(fig, folder, "compare.png")]
