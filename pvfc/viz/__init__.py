"""The viewing layer: meshcat scenes and animations of runs, and matplotlib figures.

It reads the model and the recorded results and nothing else. Its names are imported on first
use, so ``import pvfc.viz.plotting`` does not start meshcat and ``import pvfc`` pays for neither.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Contour", "RobotView", "Viewer", "animate_run", "compare_runs", "run_figures"]

_HOMES = {
    "Contour": "markers",
    "RobotView": "scene",
    "Viewer": "scene",
    "animate_run": "runs",
    "compare_runs": "runs",
    "run_figures": "plotting",
}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'pvfc.viz' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
