"""Figures of a run as PNG files: the paper's Figs. 5–8 for Section V, and generic run plots."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

__all__ = ["run_figures", "save_figure", "subplots", "task_figures", "two_task_figures"]

TWO_PI = 2.0 * math.pi


def subplots(*args, **kwargs):
    """``plt.subplots`` without pyplot: a bare Figure, so plotting never touches the user's backend.

    (Notebooks keep their inline backend; scripts and CI need no display.)
    """
    fig = Figure(figsize=kwargs.pop("figsize", None), layout="constrained")
    return fig, fig.subplots(*args, **kwargs)


def save_figure(fig, folder: Path, name: str) -> Path:
    """Write a figure as PNG into folder (created if missing)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def _wrapped_path(angles: np.ndarray) -> np.ndarray:
    """Angles in [0, 2π) with NaN where they wrap, so lines do not jump across the plot."""
    wrapped = np.remainder(angles, TWO_PI)
    jumps = np.abs(np.diff(wrapped, axis=0)) > math.pi
    out = wrapped.copy()
    out[1:][jumps.any(axis=1) if out.ndim > 1 else jumps] = np.nan
    return out


def two_task_figures(result, robot, field, folder: str | Path) -> list[Path]:
    """Figs. 5–8 of Section V: the field with q₂ vs q₁, stick figures, energy, normalized link-2 velocity."""
    folder = Path(folder)
    t, q, v = result.t, result.q, result.v
    force = (8.0, 12.0)
    paths = []

    # Fig. 5: velocity field and the path q2 vs q1 (both mod 2π)
    fig, ax = subplots(figsize=(6, 6))
    grid = np.linspace(0, TWO_PI, 21)
    Q1, Q2 = np.meshgrid(grid, grid)
    V = np.array([field.value(np.array([a, b])) for a, b in zip(Q1.ravel(), Q2.ravel(), strict=True)])
    ax.quiver(Q1, Q2, V[:, 0].reshape(Q1.shape), V[:, 1].reshape(Q1.shape), color="0.6", angles="xy")
    path = _wrapped_path(q)
    for mask, colour, label in (
        (t < force[0], "tab:blue", "t < 8 s"),
        ((t >= force[0]) & (t < force[1]), "tab:red", "8 ≤ t < 12 s (force)"),
        (t >= force[1], "tab:green", "t ≥ 12 s"),
    ):
        segment = np.where(mask[:, None], path, np.nan)
        ax.plot(segment[:, 0], segment[:, 1], color=colour, lw=1.2, label=label)
    for rest in (0.5, 1.5):
        ax.axvline(rest * math.pi, color="k", ls=":", lw=0.8)
    ax.set(xlim=(0, TWO_PI), ylim=(0, TWO_PI), xlabel="q₁ [rad] (mod 2π)", ylabel="q₂ [rad] (mod 2π)")
    ax.set_title("Fig. 5: two-task velocity field and q₂ vs q₁")
    ax.legend(loc="upper left", fontsize=8)
    paths.append(save_figure(fig, folder, "fig5_field_and_path.png"))

    # Fig. 6: stick figures in three intervals
    fig, axes = subplots(1, 3, figsize=(12, 4.2))
    intervals = (
        (0.0, force[0], "(a) t < 8 s: Task 1"),
        (force[0], force[1], "(b) 8–12 s: pushed"),
        (force[1], t[-1], "(c) t > 12 s: Task 1, then Task 2"),
    )
    tool = "tool" if robot.model.existFrame("tool") else None
    for ax, (lo, hi, title) in zip(axes, intervals, strict=True):
        picks = np.flatnonzero((t >= lo) & (t <= hi))[:: max(1, int(round(0.25 / (t[1] - t[0]))))]
        for k in picks:
            points = robot.joint_origins(q[k])[1:]
            if tool:
                points = np.vstack([points, robot.frame_position(q[k], tool)])
            shade = (k - picks[0]) / max(1, picks[-1] - picks[0])
            ax.plot(
                points[:, 0], points[:, 1], "-o", ms=2, lw=1, color=matplotlib.colormaps["viridis"](shade)
            )
        ax.set(
            aspect="equal", xlim=(-0.8, 0.8), ylim=(-0.8, 0.8), title=title, xlabel="x [m]", ylabel="y [m]"
        )
    fig.suptitle("Fig. 6: stick figures (colour: time within the interval)")
    paths.append(save_figure(fig, folder, "fig6_stick_figures.png"))

    # Fig. 7: total energy and external energy input + initial energy
    fig, ax = subplots(figsize=(7, 3.5))
    ax.plot(t, result.energy, label="augmented kinetic energy k̄")
    ax.plot(t, result.energy[0] + result.external_work, "--", label="k̄(0) + ∫τ_eᵀq̇ dt")
    ax.axvspan(*force, color="tab:red", alpha=0.1, label="external force")
    ax.set(xlabel="t [s]", ylabel="energy [J]", title="Fig. 7: total energy and external energy input")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, folder, "fig7_energy.png"))

    # Fig. 8: normalized link-2 velocity vs q2, with ±V2
    fig, ax = subplots(figsize=(7, 4))
    q2 = np.remainder(q[:, 1], TWO_PI)
    normalized = v[:, 1] / result.beta
    order = np.linspace(0, TWO_PI, 200)
    ax.plot(order, field.link2_speed(order), "k-", lw=1, label="+V₂")
    ax.plot(order, -field.link2_speed(order), "k--", lw=1, label="−V₂")
    ax.scatter(q2, normalized, s=2, c=t, cmap="viridis", label="q̇₂/|β| (colour: time)")
    ax.set(xlabel="q₂ [rad] (mod 2π)", ylabel="q̇₂ / |β|  [rad/s]", title="Fig. 8: normalized link 2 velocity")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, folder, "fig8_normalized_velocity.png"))
    return paths


def run_figures(result, folder: str | Path, title: str = "PVFC run") -> list[Path]:
    """Joint positions and velocities, energy and work, |β|, and contour quantities when recorded."""
    folder = Path(folder)
    t = result.t
    rows = 4 if result.contour_error is not None else 3
    fig, axes = subplots(rows, 1, figsize=(8, 2.4 * rows), sharex=True)
    axes[0].plot(t, result.q)
    axes[0].set(ylabel="q [rad]", title=title)
    axes[1].plot(t, result.v)
    axes[1].set(ylabel="q̇ [rad/s]")
    axes[2].plot(t, result.energy, label="k̄")
    axes[2].plot(t, result.energy[0] + result.external_work, "--", label="k̄(0) + ∫τ_eᵀq̇")
    axes[2].set(ylabel="energy [J]")
    axes[2].legend(fontsize=8)
    if result.contour_error is not None:
        axes[3].plot(t, result.contour_error, label="contour error [rad]")
        axes[3].plot(t, result.contouring_speed, label="contouring speed [rad/s]")
        axes[3].legend(fontsize=8)
    axes[-1].set(xlabel="t [s]")
    return [save_figure(fig, folder, "run.png")]


def task_figures(result, field, circle: np.ndarray, desired_speed: float, folder: str | Path) -> list[Path]:
    """A tool on a Cartesian contour: its path from above, contour error, contouring speed, energy."""
    folder = Path(folder)
    t = result.t
    tool = field.frame_positions(result.q)
    fig, ((top, error), (speed, energy)) = subplots(2, 2, figsize=(12, 8))
    top.plot(circle[:, 0], circle[:, 1], "k--", lw=1, label="desired contour")
    top.plot(tool[:, 0], tool[:, 1], color="tab:blue", lw=1, label=f"'{field.frame}' path")
    top.plot(tool[:1, 0], tool[:1, 1], "o", color="tab:blue", label="start")
    top.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="tool path, seen from above")
    top.legend(fontsize=8)
    error.semilogy(t, np.maximum(np.abs(result.contour_error), 1e-9) * 1e3)
    error.set(xlabel="t [s]", ylabel="distance to the contour [mm]", title="contour error")
    speed.plot(t, result.contouring_speed, label="contouring speed")
    speed.axhline(desired_speed, color="k", ls="--", lw=0.8, label="commanded ω_d")
    speed.set(xlabel="t [s]", ylabel="ω [rad/s]", title="angular speed about the circle's centre")
    speed.legend(fontsize=8)
    energy.plot(t, result.energy, label="k̄")
    energy.axhline(
        desired_speed**2 * result.meta.get("energy", np.nan), color="k", ls="--", lw=0.8, label="ω_d² Ē"
    )
    energy.set(xlabel="t [s]", ylabel="energy [J]", title="augmented kinetic energy")
    energy.legend(fontsize=8)
    fig.suptitle(f"PVFC on {result.meta.get('robot', '')}: '{field.frame}' on a horizontal circle")
    return [save_figure(fig, folder, "task_circle.png")]
