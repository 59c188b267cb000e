"""Figures of any run as PNG files, and the helpers the paper's figures share."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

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


def run_figures(
    result: Any,
    folder: str | Path,
    title: str = "PVFC run",
    *,
    joint_names: Sequence[str] | None = None,
) -> list[Path]:
    """Joint positions and velocities, energy and work, |β|, and contour quantities when recorded.

    One quantity per panel, each with its unit: q [rad], q̇ [rad/s] (a legend names the joints:
    ``joint_names``, else ``result.meta["joint_names"]``, else q₁, q₂, …), k̄ [J], |β| [-], and,
    when the run has a contour, the contour error [rad] and the contouring speed [rad/s].
    Writes ``run.png`` into ``folder``; returns its path.
    """
    folder = Path(folder)
    t = result.t
    names = _joint_labels(result, joint_names)
    contour = result.contour_error is not None
    rows = 6 if contour else 4
    fig, axes = subplots(rows, 1, figsize=(8, 1.9 * rows + 0.6), sharex=True)
    for ax, values, unit in ((axes[0], result.q, "q [rad]"), (axes[1], result.v, "q̇ [rad/s]")):
        for k, name in enumerate(names):
            ax.plot(t, values[:, k], lw=1.2, label=name)
        ax.set(ylabel=unit)
    axes[0].set_title(title)
    # beside the plots, not over them (a 7-joint arm's legend is tall); q̇ uses the same colours
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="joint", title_fontsize=8)
    axes[2].plot(t, result.energy, label="k̄")
    axes[2].plot(t, result.energy[0] + result.external_work, "--", label="k̄(0) + ∫τ_eᵀq̇ dt")
    axes[2].set(ylabel="energy [J]")
    axes[2].legend(fontsize=8)
    axes[3].plot(t, np.abs(result.beta), color="tab:purple")
    axes[3].set(ylabel="|β| [-]")
    if contour:
        axes[4].plot(t, result.contour_error, color="tab:red")
        axes[4].axhline(0.0, color="k", lw=0.6)
        axes[4].set(ylabel="contour error [rad]")
        axes[5].plot(t, result.contouring_speed, color="tab:green")
        axes[5].set(ylabel="contouring\nspeed [rad/s]")
    axes[-1].set(xlabel="t [s]")
    return [save_figure(fig, folder, "run.png")]


def _joint_labels(result: Any, joint_names: Sequence[str] | None) -> list[str]:
    """One legend label per coordinate: the given names, the run's recorded ones, or q₁, q₂, …."""
    count = int(np.shape(result.q)[1])
    names = joint_names if joint_names is not None else result.meta.get("joint_names")
    if names is not None and len(names) == count and all(str(n) for n in names):
        return [str(n) for n in names]
    subscripts = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
    return [f"q{str(k + 1).translate(subscripts)}" for k in range(count)]
