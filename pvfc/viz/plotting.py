"""Figures of any run as PNG files, and the helpers the paper's figures share."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..files import atomic_path

__all__ = ["run_figures", "save_figure", "subplots", "wrapped_angles"]

TWO_PI = 2.0 * math.pi


def subplots(*args, **kwargs):
    """``plt.subplots`` without pyplot: a bare Figure, so plotting never touches the user's backend.

    (Notebooks keep their inline backend; scripts and CI need no display.)
    """
    fig = Figure(figsize=kwargs.pop("figsize", None), layout="constrained")
    return fig, fig.subplots(*args, **kwargs)


def save_figure(fig, folder: Path, name: str) -> Path:
    """Write a figure as PNG into folder (created if missing), atomically."""
    path = Path(folder) / name
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=110, bbox_inches="tight", format="png")
    return path


def wrapped_angles(angles: np.ndarray) -> np.ndarray:
    """Angles in [0, 2π) with NaN where they wrap, so lines do not jump across the plot."""
    wrapped = np.remainder(angles, TWO_PI)
    jumps = np.abs(np.diff(wrapped, axis=0)) > math.pi
    out = wrapped.copy()
    out[1:][jumps.any(axis=1) if out.ndim > 1 else jumps] = np.nan
    return out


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
