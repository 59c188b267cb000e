"""Sweeps: a scenario over a grid or random draws of its settings, one Dask task per case.

``pvfc sweep CONFIG.toml --out RESULTS.parquet`` or ``pvfc.sweep.run(config, out=...)``; see
:mod:`pvfc.sweep.config` for the file and :mod:`pvfc.sweep.runner` for how cases run and resume.
"""

from .config import Case, SweepConfig, read_sweep_config
from .runner import SETTING_PREFIX, read_table, run, run_case

__all__ = ["SETTING_PREFIX", "Case", "SweepConfig", "read_sweep_config", "read_table", "run", "run_case"]
