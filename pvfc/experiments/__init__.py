"""The paper's experiments (Sections V and VI) and the task-space arms, as named scenarios with figures.

Each scenario is a function returning a :class:`ScenarioOutput` (its runs, numbers, summary,
figures and animation); :data:`SCENARIOS` names them for ``pvfc run``.
"""

from .output import ScenarioOutput
from .scenarios import SCENARIOS

__all__ = ["SCENARIOS", "ScenarioOutput"]
