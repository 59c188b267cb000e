"""The comparison as a sweep: one case is one controller on one task under one condition.

Its settings: ``task``, ``controller``, ``condition`` (the names of ``pvfc run compare``'s
``--task``, ``--controller``, ``--condition``) and ``simulation.duration`` [s] (None: the task's
own). A case's metrics are the run's figures ([`FIGURES`][pvfc.experiments.compare_runs.FIGURES])
under their own names, unprefixed, so that a sweep's table has one row per controller, task and
condition and [`pvfc.sweep.plots.sweep_figure`][pvfc.sweep.plots.sweep_figure] draws a figure over controller × condition.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

from ..errors import InvalidParameterError
from .registry import Sweepable
from .scenario_file import MAX_DURATION, choice, number

__all__ = ["compare_study"]


def _run(settings: Mapping[str, Any]) -> dict[str, float]:
    """The figures of the one run a case names."""
    from .compare import compare

    name = settings["controller"]
    output = compare(
        task=settings["task"],
        controller=name,
        condition=settings["condition"],
        duration=settings["simulation.duration"],
        progress=False,
    )
    prefix = f"{name}_"
    return {key[len(prefix) :]: value for key, value in output.metrics.items() if key.startswith(prefix)}


@functools.cache
def compare_study() -> Sweepable:
    """The comparison's settings (task, controller, condition, the runs' length) and its runner."""
    from .compare import TASKS
    from .compare_runs import CONDITIONS, CONTROLLERS

    defaults: dict[str, Any] = {
        "task": "circle",
        "controller": "pvfc",
        "condition": "nominal",
        "simulation.duration": None,  # None: the task's own
    }
    checks = {
        "task": choice(*TASKS),
        "controller": choice(*CONTROLLERS),
        "condition": choice(*CONDITIONS),
        "simulation.duration": number(0.0, above=True, high=MAX_DURATION, unit="s"),
    }
    return Sweepable(defaults, _run, checks, validate=_validate)


def _validate(settings: Mapping[str, Any], scenario: str) -> None:
    """The case's task made with its duration, before any case runs: a duration too short for its figures is refused."""
    try:
        _task_checked(settings["task"], settings["simulation.duration"])
    except InvalidParameterError as err:
        raise InvalidParameterError(f"scenario {scenario!r}: {err}") from None


@functools.cache
def _task_checked(task: str, duration: float | None) -> None:
    """`make_task` once per task and duration: a sweep's cases share them (a LASA task loads its data)."""
    from .compare import make_task

    make_task(task, duration)
