"""The named scenarios of ``pvfc run``."""

from __future__ import annotations

from collections.abc import Callable

from .custom import custom
from .figure_eight import figure_eight, panda_figure_eight
from .output import ScenarioOutput
from .section_vi import contour_push, contour_speed, outage
from .task_circle import panda_circle, ur5_circle
from .two_task import two_task

__all__ = ["SCENARIOS"]


#: Scenario name → function; each takes keyword options and returns a ScenarioOutput.
SCENARIOS: dict[str, Callable[..., ScenarioOutput]] = {
    "two-task": two_task,
    "contour-push": contour_push,
    "contour-speed": contour_speed,
    "outage": outage,
    "panda-circle": panda_circle,
    "ur5-circle": ur5_circle,
    "figure-eight": figure_eight,
    "panda-figure-eight": panda_figure_eight,
    "custom": custom,
}
