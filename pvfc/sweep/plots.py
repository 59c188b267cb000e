"""A sweep's chosen metric over one or two swept settings: lines or a heatmap, one panel per controller."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.patches import Rectangle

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

#: a row's columns that say which case it is and how it ended: not metrics
BOOKKEEPING = frozenset({"key", "seed", "status", "error", "run"})  # run: the invocation that made it


def _panels(table: pd.DataFrame, metric: str) -> dict[str, str]:
    """Panel title → column: one per controller when the metric is per controller, else one."""
    per_controller = {
        label: f"{prefix}_{metric}"
        for prefix, label in (("pvfc", "PVFC"), ("dccl", "DCCL"), ("dccl_matched", "DCCL at PVFC's speed"))
        if f"{prefix}_{metric}" in table
    }
    if per_controller:
        return per_controller
    if metric in table and metric not in BOOKKEEPING:
        return {metric: metric}
    metrics = {
        column.split("_", 1)[1] if column.split("_", 1)[0] in CONTROLLERS else column
        for column in table.columns
        if not column.startswith(SETTING_PREFIX) and column not in BOOKKEEPING
    }
    raise InvalidParameterError(
        f"the sweep has no metric {metric!r}{nearest(metric, metrics)}; its table is kept, so plotting "
        "another metric runs no case again (pvfc sweep FILE --plot FOLDER --metric NAME)"
    )


def _tick_labels(values: object) -> list[str]:
    """A heatmap axis's labels: numbers as %g, per-joint lists as their text."""
    return [f"{x:g}" if isinstance(x, float) else str(x) for x in values]  # type: ignore[attr-defined]


def _ordered(values: pd.Series) -> pd.Series:
    """A setting's values as ordered categories: numbers by value, then per-joint lists (as their text).

    A table two sweeps wrote may hold one per-joint setting both as a number and as a list; on disk
    the column then reads as text, "10.0" sorting before "2.0", and numbers mixed with text do not sort.
    """
    import pandas as pd  # here: matplotlib and pandas are imported by the figure only

    def key(value: object) -> tuple[int, float, str]:
        text = str(value)
        try:
            number = float(json.loads(text)) if isinstance(value, str) else float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return (1, 0.0, text)
        return (0, number, "")

    def shown(value: object) -> object:
        order = key(value)
        return order[1] if order[0] == 0 else order[2]

    labels = values.map(shown)
    categories = sorted(set(labels), key=lambda label: key(label))
    return pd.Series(pd.Categorical(labels, categories=categories, ordered=True), index=values.index)


def _flags(table: pd.DataFrame, column: str, metric: str) -> pd.Series:
    """Per case: "osc." where the controller oscillated, "sat." where it sat at its torque limit, else "".

    From the contour-speed scenario's ``{controller}_oscillation_hz`` and
    ``{controller}_torque_limit_fraction`` columns (see
    [`pvfc.experiments.section_vi.servo_metrics`][pvfc.experiments.section_vi.servo_metrics]); a scenario
    without them flags nothing. Such a case's contour error measures a limit cycle or a saturated servo, not
    how well it follows.
    """
    import pandas as pd  # noqa: F811 - at run time; the module is typed against it without importing it

    prefix = column[: -len(metric) - 1] if column != metric else ""
    flags = pd.Series("", index=table.index)
    saturated, oscillating = f"{prefix}_torque_limit_fraction", f"{prefix}_oscillation_hz"
    if prefix and saturated in table:
        flags[table[saturated].fillna(0.0) > 0.0] = "sat."
    if prefix and oscillating in table:
        flags[table[oscillating].fillna(0.0) > 0.0] = "osc."
    return flags


def sweep_figure(
    table: pd.DataFrame, sweep: SweepConfig, folder: str | Path, metric: str | None = None
) -> Path:
    """Write ``{metric}.png`` into ``folder``: the metric over the first two swept settings.

    One swept setting: a line per panel. Two: a heatmap per panel, on one colour scale. The axes are
    the file's ``[plot] axes`` (default: the first two ``[grid]`` settings); cases that differ in the
    other settings are averaged. A case in which the controller oscillated or sat at its torque
    limit is marked (a hatched cell labelled "osc." or "sat.", an open red marker on a line) and
    left out of the colour scale: its error is not a contouring error.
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
    ok = ok.assign(**{column: _ordered(ok[column]) for column in columns})
    values = [ok[column] for column in panels.values()]
    if all(v.isna().all() for v in values):
        raise InvalidParameterError(f"the sweep's cases have no value of {metric!r} to plot")
    flags = {column: _flags(ok, column, metric) for column in panels.values()}
    steady = [v[flags[c] == ""] for c, v in zip(panels.values(), values, strict=True)]
    scale = steady if any(v.notna().any() for v in steady) else values
    low, high = float(min(v.min() for v in scale)), float(max(v.max() for v in scale))
    marked = 0
    for ax, (title, column) in zip(grid[0], panels.items(), strict=True):
        flagged = ok.assign(_flag=flags[column], _flagged=flags[column] != "")
        marked += int(flagged["_flagged"].sum())
        if len(axes) == 1:
            line = flagged.groupby(columns[0], observed=True)[column].mean()
            ax.plot(line.index, line.values, "o-")
            bad = flagged.groupby(columns[0], observed=True)["_flagged"].any()
            ax.plot(line.index[bad.values], line.values[bad.values], "o", mfc="none", mec="r", ms=11)
            ax.set(xlabel=axes[0], ylabel=metric, title=title)
            ax.grid(alpha=0.3)
            continue
        pivot = ok.pivot_table(
            index=columns[1], columns=columns[0], values=column, aggfunc="mean", observed=True
        )
        labels = flagged.pivot_table(
            index=columns[1],
            columns=columns[0],
            values="_flag",
            aggfunc=lambda f: " ".join(sorted(set(f) - {""})),
            observed=True,
        ).reindex(index=pivot.index, columns=pivot.columns)
        image = ax.imshow(pivot.values, origin="lower", aspect="auto", cmap="viridis", vmin=low, vmax=high)
        ax.set_xticks(range(pivot.shape[1]), _tick_labels(pivot.columns))
        ax.set_yticks(range(pivot.shape[0]), _tick_labels(pivot.index))
        for (i, j), value in np.ndenumerate(pivot.values):
            label = labels.iat[i, j] if isinstance(labels.iat[i, j], str) else ""
            ax.text(
                j,
                i,
                f"{value:.3g}" + (f"\n{label}" if label else ""),
                ha="center",
                va="center",
                fontsize=7,
                color="w",
            )
            if label:
                ax.add_patch(
                    Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", edgecolor="r", lw=1.2)
                )
        ax.set(xlabel=axes[0], ylabel=axes[1], title=title)
        fig.colorbar(image, ax=ax, label=metric)
    failed = int((table["status"] != "ok").sum())
    note = f"; {marked} oscillating or saturated, marked" if marked else ""
    fig.suptitle(
        f"{sweep.scenario}: {metric} ({len(ok)} cases" + (f", {failed} failed" if failed else "") + note + ")"
    )
    return save_figure(fig, Path(folder), f"{metric}.png")
