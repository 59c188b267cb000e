"""Figures of Section VI's contour-following runs as PNG files (Figs. 9–15)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..viz.plotting import save_figure, subplots

__all__ = ["outage_figures", "push_figures", "speed_figures"]

COLOURS = {"pvfc": "tab:blue", "dccl": "tab:orange"}


def _unit_circle(ax) -> None:
    angle = np.linspace(0.0, 2.0 * math.pi, 400)
    ax.plot(np.cos(angle), np.sin(angle), "k--", lw=0.8, label="desired contour")
    ax.set(aspect="equal", xlabel="q₁ [rad]", ylabel="q₂ [rad]", xlim=(-1.5, 1.5), ylim=(-1.5, 1.5))


def push_figures(result, pushes, push_length: float, folder: str | Path) -> list[Path]:
    """Fig. 9 (contour traced, pushes in red) and Fig. 10 (contouring angular speed ω over time)."""
    folder = Path(folder)
    t, q = result.t, result.q
    pushed = np.zeros(t.size, dtype=bool)
    for start, _ in pushes:
        pushed |= (t >= start) & (t < start + push_length)
    fig, ax = subplots(figsize=(5.5, 5.5))
    _unit_circle(ax)
    ax.plot(q[:, 0], q[:, 1], color="tab:blue", lw=1, label="PVFC")
    ax.plot(
        np.where(pushed, q[:, 0], np.nan),
        np.where(pushed, q[:, 1], np.nan),
        color="tab:red",
        lw=2,
        label="while pushed",
    )
    ax.set_title("Fig. 9: tracking the unit circle under PVFC")
    ax.legend(fontsize=8, loc="upper right")
    paths = [save_figure(fig, folder, "fig9_contour.png")]

    fig, ax = subplots(figsize=(7, 3.5))
    ax.plot(t, result.contouring_speed, label="ω = √(q̇ᵀq̇ / qᵀq)")
    for start, _ in pushes:
        ax.axvspan(start, start + push_length, color="tab:red", alpha=0.15)
    ax.set(xlabel="t [s]", ylabel="ω [rad/s]", title="Fig. 10: contouring angular speed (pushes shaded)")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, folder, "fig10_speed.png"))
    return paths


def speed_figures(runs: dict, speeds, folder: str | Path, table: str | None = None) -> list[Path]:
    """Figs. 11–13: for each ω_d, (a) the contours traced and (b) radius and angular speed over time."""
    folder = Path(folder)
    paths = []
    for number, speed in enumerate(speeds, start=11):
        fig, (trace, radius, omega) = subplots(1, 3, figsize=(15, 4.5))
        _unit_circle(trace)
        for name in ("dccl", "pvfc"):
            result = runs[f"{name}_w{speed:g}"]
            trace.plot(result.q[:, 0], result.q[:, 1], color=COLOURS[name], lw=1, label=name.upper())
            radius.plot(result.t, 1.0 + result.contour_error, color=COLOURS[name], lw=1, label=name.upper())
            omega.plot(result.t, result.contouring_speed, color=COLOURS[name], lw=1, label=name.upper())
        radius.axhline(1.0, color="k", ls="--", lw=0.8)
        omega.axhline(speed, color="k", ls="--", lw=0.8, label="commanded")
        trace.set_title("(a) contour traced")
        radius.set(xlabel="t [s]", ylabel="|q| [rad]", title="(b) radius")
        omega.set(xlabel="t [s]", ylabel="ω [rad/s]", title="(b) angular speed")
        for ax in (trace, radius, omega):
            ax.legend(fontsize=8)
        fig.suptitle(f"Fig. {number}: DCCL and PVFC, commanded speed {speed:g} rad/s")
        paths.append(save_figure(fig, folder, f"fig{number}_speed_{speed:g}.png"))
    if table:
        fig, ax = subplots(figsize=(8, 0.35 * (table.count("\n") + 2)))
        ax.axis("off")
        ax.text(0.0, 1.0, table, family="monospace", fontsize=9, va="top")
        paths.append(save_figure(fig, folder, "table_speed.png"))
    return paths


def outage_figures(runs: dict, cut, folder: str | Path) -> list[Path]:
    """Figs. 14 (DCCL) and 15 (PVFC): contour traced around a 1 s torque outage; deviation over time."""
    folder = Path(folder)
    paths = []
    for number, name in ((14, "dccl"), (15, "pvfc")):
        result = runs[name]
        t, q = result.t, result.q
        fig, ax = subplots(figsize=(5.5, 5.5))
        _unit_circle(ax)
        phases = (
            (t < cut.start, COLOURS[name], "before"),
            ((t >= cut.start) & (t < cut.end), "tab:red", "torques off"),
            ((t >= cut.end) & (t < cut.end + 1.5), "tab:green", "first 1.5 s after"),
        )
        for mask, colour, label in phases:
            ax.plot(
                np.where(mask, q[:, 0], np.nan),
                np.where(mask, q[:, 1], np.nan),
                color=colour,
                lw=1.4,
                label=label,
            )
        ax.set_title(f"Fig. {number}: {name.upper()}, torques off for {cut.end - cut.start:g} s")
        ax.legend(fontsize=8, loc="upper right")
        paths.append(save_figure(fig, folder, f"fig{number}_outage_{name}.png"))
    fig, ax = subplots(figsize=(8, 3.5))
    for name, result in runs.items():
        ax.plot(result.t, np.abs(result.contour_error), color=COLOURS[name], label=name.upper())
    ax.axvspan(cut.start, cut.end, color="tab:red", alpha=0.12, label="torques off")
    ax.set(
        xlabel="t [s]", ylabel="||q| − 1| [rad]", title="contour deviation around the outage", yscale="log"
    )
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, folder, "outage_deviation.png"))
    return paths
