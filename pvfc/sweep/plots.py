"""A sweep's chosen metric over one or two swept settings: lines or a heatmap, one panel per controller."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidParameterError
from ..experiments.scenario_file import nearest
from ..viz.plotting import save_figure, subplots
from .config import SweepConfig
from .runner import SETTING_PREFIX

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["CONTROLLERS", "sweep_figure"]

#: metric prefixes of scenarios that compare controllers (contour-speed, outage)
CONTROLLERS = ("pvfc", "dccl")


def _panels(table: pd.DataFrame, metric: str) -> dict[str, str]:
    """Panel title → column: one per controller when the metric is per controller, else one."""
    per_controller = {
        label: f"{prefix}_{metric}"
        for prefix, label in (("pvfc", "PVFC"), ("dccl", "DCCL"), ("dccl_matched", "DCCL at PVFC's speed"))
        if f"{prefix}_{metric}" in table
    }
    if per_controller:
        return per_controller
    if metric in table:
        return {metric: metric}
    metrics = {
        column.split("_", 1)[1] if column.split("_", 1)[0] in CONTROLLERS else column
        for column in table.columns
        if not column.startswith(SETTING_PREFIX)
    }
    raise InvalidParameterError(f"the sweep has no metric {metric!r}{nearest(metric, metrics)}")


def sweep_figure(
    table: pd.DataFrame, sweep: SweepConfig, folder: str | Path, metric: str | None = None
) -> Path:
    """Write ``{metric}.png`` into ``folder``: the metric over the first two swept settings.

    One swept setting: a line per panel. Two: a heatmap per panel, on one colour scale. The axes are
    the file's ``[plot] axes`` (default: the first two ``[grid]`` settings); cases that differ in the
    other settings are averaged.
    """
    axes = list(sweep.plot_axes) or [name for name, values in sweep.grid.items() if len(values) > 1][:2]
    if not axes:
        raise InvalidParameterError(
            "the sweep has no [grid] setting with more than one value to plot against"
        )
    metric = metric or sweep.plot_metric or "rms_contour_error"
    ok = table[table["status"] == "ok"] if "status" in table else table.iloc[0:0]
    if ok.empty:
        raise InvalidParameterError(f"no case of the sweep succeeded: there is no {metric!r} to plot")
    panels = _panels(ok, metric)
    fig, grid = subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    columns = [SETTING_PREFIX + name for name in axes]
    values = [ok[column] for column in panels.values()]
    if all(v.isna().all() for v in values):
        raise InvalidParameterError(f"the sweep's cases have no value of {metric!r} to plot")
    low, high = float(min(v.min() for v in values)), float(max(v.max() for v in values))
    for ax, (title, column) in zip(grid[0], panels.items(), strict=True):
        if len(axes) == 1:
            line = ok.groupby(columns[0])[column].mean()
            ax.plot(line.index, line.values, "o-")
            ax.set(xlabel=axes[0], ylabel=metric, title=title)
            ax.grid(alpha=0.3)
            continue
        pivot = ok.pivot_table(index=columns[1], columns=columns[0], values=column, aggfunc="mean")
        image = ax.imshow(pivot.values, origin="lower", aspect="auto", cmap="viridis", vmin=low, vmax=high)
        ax.set_xticks(
            range(pivot.shape[1]), [f"{x:g}" if isinstance(x, float) else str(x) for x in pivot.columns]
        )
        ax.set_yticks(
            range(pivot.shape[0]), [f"{y:g}" if isinstance(y, float) else str(y) for y in pivot.index]
        )
        for (i, j), value in np.ndenumerate(pivot.values):
            ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=7, color="w")
        ax.set(xlabel=axes[0], ylabel=axes[1], title=title)
        fig.colorbar(image, ax=ax, label=metric)
    failed = int((table["status"] != "ok").sum())
    fig.suptitle(f"{sweep.scenario}: {metric} ({len(ok)} cases" + (f", {failed} failed)" if failed else ")"))
    return save_figure(fig, Path(folder), f"{metric}.png")
