"""Figs. 5–8 of Section V as PNG files."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np

from ..viz.plotting import save_figure, subplots, wrapped_angles

TWO_PI = 2.0 * math.pi

__all__ = ["two_task_figures"]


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
    path = wrapped_angles(q)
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
