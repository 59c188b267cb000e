"""The LASA experiment's numbers, summary and arrays, from its runs (`pvfc.experiments.lasa`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..simulation import ForceWindow, SimulationResult, format_energy_report
from .lasa_case import (
    CONTROLLERS,
    LasaCase,
    LasaSetting,
    deviation_after,
    energy_figures,
    rollout_scores,
    run_scores,
)
from .lasa_metrics import Reproduction
from .output import ScenarioOutput, comparison_scene, prefixed

__all__ = ["LABELS", "lasa_output", "push_metrics", "reproduction_metrics"]

#: how the summary names each pushed controller
LABELS = {
    "pvfc_unpushed": "PVFC, not pushed",
    "pvfc": "PVFC on the field",
    "tracker": "computed torque, demo replayed",
    "dccl": "DCCL, field's rollout replayed",
}
Pushes = Sequence[tuple[ForceWindow, dict[str, SimulationResult]]]


def _summed(prefix: str, scores: Sequence[Reproduction], tolerance: float) -> dict[str, float]:
    """Means of the scores over the demonstrations; the latest reach time; how many end within ``tolerance``."""
    table = {name: np.array([getattr(s, name) for s in scores]) for name in scores[0].as_dict()}
    out = {f"{prefix}_{name}": float(np.mean(values)) for name, values in table.items()}
    out[f"{prefix}_reach_time"] = float(np.max(table["reach_time"]))  # NaN if one never reaches
    out[f"{prefix}_final_distance_max"] = float(np.max(table["final_distance"]))
    out[f"{prefix}_reached"] = float(np.sum(table["final_distance"] <= tolerance))
    return out


def reproduction_metrics(
    case: LasaCase,
    setting: LasaSetting,
    runs: Sequence[SimulationResult],
    rollout: tuple[np.ndarray, np.ndarray],
) -> tuple[dict[str, float], list[Reproduction], list[Reproduction]]:
    """The rollouts' and the closed loops' scores (means over the demonstrations), Ē and the energy figures."""
    times, points = rollout
    field_scores = [rollout_scores(case, times, points, i) for i in range(len(case.demos))]
    loop_scores = [run_scores(case, run, i) for i, run in enumerate(runs)]
    metrics = {
        "energy": case.energy,
        "energy_needed_peak": case.peak,
        "duration": case.duration,
        "placement_scale": case.rig.placement.scale,  # [rad/mm or m/mm]
        "reach_tolerance": case.tolerance_mm,  # [mm]
    }
    metrics.update(_summed("rollout", field_scores, case.tolerance_mm))
    metrics.update(_summed("closed", loop_scores, case.tolerance_mm))
    metrics["dtw_ratio"] = metrics["closed_dtw"] / metrics["rollout_dtw"]
    metrics["closed_all_reached"] = float(metrics["closed_reached"] == len(case.demos))
    figures = [energy_figures(run, setting.flywheel_inertia) for run in runs]
    metrics["energy_balance_relative"] = max(f.balance for f in figures)
    metrics["gravity_compensation_work_relative"] = max(f.gravity for f in figures)
    metrics["flywheel_share_min"] = min(f.flywheel_share for f in figures)
    return metrics, field_scores, loop_scores


def push_metrics(
    case: LasaCase, setting: LasaSetting, unpushed: Sequence[SimulationResult], pushes: Pushes
) -> dict[str, float]:
    """Per pushed controller: the pushed starts' share that still reach the target and draw the shape.

    Also the largest deviation after the push and the scores (means over the pushed starts);
    ``pvfc_unpushed_*`` are PVFC's from the same starts without the push, for comparison.
    """
    if not pushes:
        return {}
    metrics: dict[str, float] = {}
    allowed = setting.shape_tolerance * case.extent
    for name in ("pvfc_unpushed", *CONTROLLERS):
        results = [
            unpushed[i] if name == "pvfc_unpushed" else runs[name] for i, (_, runs) in enumerate(pushes)
        ]
        scores = [run_scores(case, run, i) for i, run in enumerate(results)]
        deviations = [
            deviation_after(case, run, pushes[i][0].end + setting.recovery) for i, run in enumerate(results)
        ]
        name = "pvfc_unpushed" if name == "pvfc_unpushed" else f"{name}_pushed"
        reached = [s.final_distance <= case.tolerance_mm for s in scores]
        metrics[f"{name}_reached"] = float(np.mean(reached))
        metrics[f"{name}_draws_shape"] = float(np.mean([d <= allowed for d in deviations]))
        metrics[f"{name}_deviation"] = float(np.max(deviations))
        for key, value in _summed(name, scores, case.tolerance_mm).items():
            if not key.endswith("_reached"):
                metrics[key] = value
    pvfc_runs = [runs["pvfc"] for _, runs in pushes]
    figures = [energy_figures(run, setting.flywheel_inertia) for run in pvfc_runs]
    metrics["pvfc_pushed_energy_balance_relative"] = max(f.balance for f in figures)
    metrics["pvfc_pushed_external_work"] = float(pvfc_runs[0].external_work[-1])
    return metrics


def _padded(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Arrays of different lengths stacked along a new first axis, NaN after each one's end."""
    longest = max(len(a) for a in arrays)
    out = np.full((len(arrays), longest, *arrays[0].shape[1:]), np.nan)
    for k, a in enumerate(arrays):
        out[k, : len(a)] = a
    return out


def _extras(
    case: LasaCase, runs: Sequence[SimulationResult], rollout: tuple[np.ndarray, np.ndarray], pushes: Pushes
) -> dict[str, np.ndarray]:
    """The arrays beside the first closed loop: the demonstrations, rollouts and paths in mm, the pushed runs."""
    placement = case.rig.placement
    times, points = rollout
    extras = {
        "demonstration_t": _padded([t for t, _ in case.demos]),
        "demonstration_x": _padded([x for _, x in case.demos]),
        "rollout_t": times,
        "rollout_x": placement.to_data(points),
        "closed_x": np.stack([placement.to_data(case.rig.plane(run.q)) for run in runs], axis=1),
        "starts": case.starts,
    }
    if pushes:
        window, pushed = pushes[0]
        extras["push_window"] = np.array([window.start, window.end])
        extras["push_torque"] = np.array(window.torque)
        for name, run in pushed.items():
            extras.update(prefixed(f"pushed_{name}", run))
            extras[f"pushed_{name}_x"] = placement.to_data(case.rig.plane(run.q))
    return extras


#: a summary table's column: the metric (after the row's prefix), its cell's format, a scale, what follows it
_Column = tuple[str, str, float, str]
#: the scores table's columns (a row per rollout or closed loop; the reach time and count follow)
SCORE_COLUMNS: tuple[_Column, ...] = (
    ("velocity_rmse", "9.2f", 1.0, ""),
    ("swept_error_area", "11.1f", 1.0, ""),
    ("dtw", "9.1f", 1.0, ""),
    ("final_distance_max", "10.2e", 1.0, ""),
)
#: the pushed comparison's columns (a row per controller)
PUSH_COLUMNS: tuple[_Column, ...] = (
    ("reached", "6.0f", 100.0, " %"),
    ("draws_shape", "9.0f", 100.0, " %"),
    ("deviation", "13.2f", 1.0, ""),
    ("dtw", "9.1f", 1.0, ""),
    ("swept_error_area", "11.1f", 1.0, ""),
)


def _row(label: str, width: int, metrics: dict[str, float], prefix: str, columns: Sequence[_Column]) -> str:
    """One row of a summary table: the label, then ``metrics[prefix_key]`` of each column in its format."""
    cells = "".join(
        f" {scale * metrics[f'{prefix}_{key}']:{spec}}{unit}" for key, spec, scale, unit in columns
    )
    return f"    {label:{width}s}{cells}"


def _score_row(label: str, metrics: dict[str, float], prefix: str, count: int) -> str:
    """A row of the scores table: its columns, the latest reach time, how many of ``count`` reached."""
    reach_time = metrics[f"{prefix}_reach_time"]
    reach = f"{reach_time:.2f} s" if math.isfinite(reach_time) else "never"
    reached = int(metrics[f"{prefix}_reached"])
    return f"{_row(label, 24, metrics, prefix, SCORE_COLUMNS)} {reach:>8s}  {reached}/{count}"


def _summary(case: LasaCase, setting: LasaSetting, metrics: dict[str, float], pushes: Pushes) -> list[str]:
    """The printed summary: the scores table, the energy figures, the pushed comparison."""
    rig, count = case.rig, len(case.demos)
    where = (
        "joint space, a 2 rad box"
        if not rig.task_space
        else "the hand in a 20 cm horizontal square, orientation held"
    )
    lines = [
        f"lasa: {case.shape} on the {rig.robot.name} ({where}), {count} demonstrations, field of "
        f"{setting.components} Gaussians",
        f"  Ē = {case.energy:.4g} J (½VᵀMV ≤ {case.peak:.3g} J where the runs go), 2γĒ = "
        f"{setting.convergence_rate:g}/s, PVFC sampled, {case.duration:.2f} s runs from rest with β = 1",
        f"  against the demonstrations (means over {count}; mm; reached: within {rig.tolerance:g} {rig.units} at the end)",
        "                             v RMSE [mm/s] area [mm²]  DTW [mm]  final [mm]    reach",
        _score_row("field's own rollout", metrics, "rollout", count),
        _score_row("PVFC closed loop", metrics, "closed", count),
        f"  closed-loop DTW / rollout DTW = {metrics['dtw_ratio']:.3f}",
        f"  energy balance (eq. 25): max |k̄ − k̄(0) − ∫τ_eᵀq̇ − W_g| ≤ {metrics['energy_balance_relative']:.2e} of k̄ "
        f"(every run); the flywheel holds ≥ {100 * metrics['flywheel_share_min']:.1f} % of k̄",
    ]
    if rig.task_space:
        lines.append(
            f"    W_g: the gravity compensation g(q) held over each period, against the potential: "
            f"≤ {metrics['gravity_compensation_work_relative']:.2e} of k̄ (sampling's first-order effect)"
        )
    if pushes:
        window = pushes[0][0]
        allowed = setting.shape_tolerance * case.extent
        lines += [
            f"  pushed {setting.push_direction} the motion {100 * setting.push_fraction:g} % of the way along "
            f"({len(pushes)} start(s)): t = "
            f"[{window.start:.2f}, {window.end:.2f}) s, τ_e = {np.round(window.torque, 3).tolist()} N·m; "
            f"draws the shape: within {allowed:.1f} mm ({100 * setting.shape_tolerance:g} % of the extent) of the "
            f"demonstrations from {setting.recovery:g} s after it",
            "                                    reaches  draws shape  deviation [mm]  DTW [mm]  area [mm²]",
        ]
        for name in ("pvfc_unpushed", *CONTROLLERS):
            prefix = name if name == "pvfc_unpushed" else f"{name}_pushed"
            lines.append(_row(LABELS[name], 31, metrics, prefix, PUSH_COLUMNS))
        report = pushes[0][1]["pvfc"].meta.get("energy_report")
        if report is not None:
            lines += [
                line.replace("energy report", "pushed PVFC's energy report", 1)
                for line in format_energy_report(report, "energy-consistent")
            ]
    return lines


def lasa_output(
    case: LasaCase,
    setting: LasaSetting,
    runs: Sequence[SimulationResult],
    rollout: tuple[np.ndarray, np.ndarray],
    pushes: Pushes,
) -> ScenarioOutput:
    """The scenario's output: the first closed loop as its main run, the rest as extras."""
    from .lasa_figures import lasa_figures

    metrics, _, _ = reproduction_metrics(case, setting, runs, rollout)
    metrics.update(push_metrics(case, setting, runs, pushes))
    extras = _extras(case, runs, rollout, pushes)
    scene_runs = {"PVFC": runs[0]}
    if pushes:
        scene_runs.update({LABELS[name]: run for name, run in pushes[0][1].items()})
    main = runs[0]
    main.meta.update({"scenario": "lasa", "shape": case.shape, "robot": case.rig.name, "energy": case.energy})
    return ScenarioOutput(
        name="lasa",
        result=main,
        metrics=metrics,
        summary=_summary(case, setting, metrics, pushes),
        plot=lambda folder: lasa_figures(case, {**main.arrays(), **extras}, folder, setting.flywheel_inertia),
        scene=comparison_scene(case.rig.robot, scene_runs),
        extras=extras,
    )
