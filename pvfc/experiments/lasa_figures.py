"""The LASA experiment's figures: the learned field and its paths, the pushed comparison, the energy."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..viz.plotting import save_figure, subplots

if TYPE_CHECKING:
    from .lasa_case import LasaCase

__all__ = ["lasa_figures", "streamlines"]

COLOURS = {"pvfc": "tab:blue", "tracker": "tab:orange", "dccl": "tab:green"}
NAMES = {"pvfc": "PVFC", "tracker": "computed torque (demo replayed)", "dccl": "DCCL (rollout replayed)"}


def lasa_figures(
    case: LasaCase, arrays: dict[str, np.ndarray], folder: str | Path, flywheel_inertia: float
) -> list[Path]:
    """``lasa_{shape}_{robot}.png`` (field, paths, the push) and ``lasa_{shape}_{robot}_energy.png``.

    ``arrays``: the scenario's npz content (the first closed loop's arrays and the extras).
    """
    stem = f"lasa_{case.shape}_{case.rig.name}"
    return [_paths(case, arrays, Path(folder), stem), _energy(arrays, Path(folder), stem, flywheel_inertia)]


def streamlines(case: LasaCase, ax: object, density: float = 1.2) -> None:
    """The learned field's streamlines over the demonstrations' box (widened by 15 %), in the data's mm."""
    points = np.vstack([x for _, x in case.demos])
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.15 * (high - low)
    xs = np.linspace(low[0] - pad[0], high[0] + pad[0], 60)
    ys = np.linspace(low[1] - pad[1], high[1] + pad[1], 60)
    X, Y = np.meshgrid(xs, ys)
    placement = case.rig.placement
    values = case.planar.evaluate(placement.to_robot(np.column_stack((X.ravel(), Y.ravel()))))[0]
    U, W = (values / placement.scale).T  # [mm/s]
    speed = np.hypot(U, W).reshape(X.shape)
    ax.streamplot(  # type: ignore[attr-defined]
        X, Y, U.reshape(X.shape), W.reshape(X.shape), density=density, color=speed, cmap="Greys",
        linewidth=0.6, arrowsize=0.7,
    )  # fmt: skip


def _paths(case: LasaCase, extras: dict[str, np.ndarray], folder: Path, stem: str) -> Path:
    fig, (left, right) = subplots(1, 2, figsize=(12, 5.4))
    streamlines(case, left)
    demos = extras["demonstration_x"]
    for k, demo in enumerate(demos):
        left.plot(
            demo[:, 0],
            demo[:, 1],
            color="tab:red",
            lw=2.5,
            alpha=0.35,
            label="demonstrations" if k == 0 else None,
        )
    for k in range(extras["rollout_x"].shape[1]):
        rollout, closed = extras["rollout_x"][:, k], extras["closed_x"][:, k]
        left.plot(rollout[:, 0], rollout[:, 1], "k--", lw=0.9, label="field's rollout" if k == 0 else None)
        left.plot(
            closed[:, 0], closed[:, 1], color="tab:blue", lw=1.0, label="PVFC closed loop" if k == 0 else None
        )
    target = demos[0][np.isfinite(demos[0][:, 0])][-1]
    for ax in (left, right):
        ax.plot(*target, "k*", ms=10)
        ax.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]")
    left.set_title(f"{case.shape} on the {case.rig.name}: the learned field, its rollouts and PVFC")
    left.legend(loc="best", fontsize=8)
    right.plot(demos[0][:, 0], demos[0][:, 1], color="tab:red", lw=3, alpha=0.35, label="demonstration")
    if "push_window" in extras:
        start, end = extras["push_window"]
        for name in ("pvfc", "tracker", "dccl"):
            t, path = extras[f"pushed_{name}_t"], extras[f"pushed_{name}_x"]
            right.plot(path[:, 0], path[:, 1], color=COLOURS[name], lw=1.2, label=NAMES[name])
            during = (t >= start) & (t < end)
            right.plot(path[during, 0], path[during, 1], color="k", lw=2.5)
        right.set_title(f"pushed on t ∈ [{start:.2f}, {end:.2f}) s (black)")
    right.legend(loc="best", fontsize=8)
    return save_figure(fig, folder, f"{stem}.png")


def _energy(extras: dict[str, np.ndarray], folder: Path, stem: str, flywheel_inertia: float) -> Path:
    fig, (top, bottom) = subplots(2, 1, figsize=(8, 5.4), sharex=True)
    runs = [("closed loop (first start)", "", "tab:blue")]
    if "pushed_pvfc_t" in extras:
        runs.append(("pushed", "pushed_pvfc_", "tab:purple"))
    for label, prefix, colour in runs:
        t, energy, external = (extras[f"{prefix}{name}"] for name in ("t", "energy", "external_work"))
        top.plot(t, energy, color=colour, label=f"k̄, {label}")
        top.plot(t, energy[0] + external, color=colour, ls=":", label=f"k̄(0) + ∫τ_eᵀq̇, {label}")
        flywheel = extras[f"{prefix}flywheel_velocity"]
        bottom.plot(t, 0.5 * flywheel_inertia * flywheel**2 / energy, color=colour, label=label)
    top.set(ylabel="energy [J]", title="energy balance (eq. 25): k̄ changes only by the push's work")
    bottom.set(xlabel="t [s]", ylabel="flywheel's share ½M_Fẋ_F²/k̄", ylim=(0, 1.05))
    top.legend(fontsize=8)
    bottom.legend(fontsize=8)
    return save_figure(fig, folder, f"{stem}_energy.png")
