"""Section V, the two-task example: one field, two tasks, the sign of γ choosing between them."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pvfc.fields import TwoTaskField

from ..arguments import at_least_one_period, finite_number
from ..control import PVFC, PiecewiseConstant
from ..errors import InvalidParameterError, PVFCError
from ..model.robot import Robot
from ..simulation import MODES, ForceWindow, Plant, SimulationResult, format_energy_report, simulate
from .output import ScenarioOutput, comparison_scene, drawn_by
from .scenario_file import MAX_CONTROL_RATE, MAX_DURATION, MAX_STEPS

__all__ = ["TWO_TASK", "TwoTaskSetting", "run_length", "two_task", "two_task_metrics"]

#: the figures, imported (matplotlib with them) only when drawn
two_task_figures = drawn_by("two_task_figures", "two_task_figures")


def run_length(scenario: str, duration: object, mode: object, control_rate: object) -> tuple[float, float]:
    """A scenario's (duration [s], control_rate [Hz]), checked by name before anything is built.

    The same bounds as Section VI's runs and scenario files: a duration finite, > 0 and at most
    `pvfc.experiments.scenario_file.MAX_DURATION`; ``mode`` one of
    `pvfc.simulation.MODES`; in sampled mode a control rate finite, > 0 and at most
    `pvfc.experiments.scenario_file.MAX_CONTROL_RATE`, at least one period and at most
    `pvfc.experiments.scenario_file.MAX_STEPS` controller steps. Beyond them a run would not
    end in any useful time, or not fit in memory: refused rather than left to hang.
    """
    try:
        length = finite_number("duration", duration, positive=True, unit="s")
        if length > MAX_DURATION:
            raise InvalidParameterError(
                f"duration = {length:g} s; expected at most {MAX_DURATION:g} s (a longer run would not "
                "end in any useful time)"
            )
        if not isinstance(mode, str) or mode not in MODES:
            raise InvalidParameterError(f"mode = {mode!r}; expected one of {MODES}")
        rate = finite_number("control_rate", control_rate, positive=True, unit="Hz")
        if mode == "sampled":
            if rate > MAX_CONTROL_RATE:
                raise InvalidParameterError(
                    f"control_rate = {rate:g} Hz; expected at most {MAX_CONTROL_RATE:g} Hz"
                )
            at_least_one_period(length, rate)
            if length * rate > MAX_STEPS:
                raise InvalidParameterError(
                    f"duration = {length:g} s at control_rate = {rate:g} Hz is {length * rate:.3g} "
                    f"controller steps; expected at most {MAX_STEPS:.3g}"
                )
    except PVFCError as err:  # the same error, told which scenario
        raise type(err)(f"{scenario}: {err}") from None
    return length, rate


@dataclass(frozen=True)
class TwoTaskSetting:
    """Section V's setting: start, force, γ schedule and energy.

    Ē and M_F are not given in the paper; Ē = 20 J is about 11.5 times the field's peak
    ½VᵀMV = 1.73 J on the shipped SCARA, so β = √(k̄/Ē) ≈ 2.4 at the start.
    """

    q0: tuple[float, float] = (math.pi, 0.0)  # [rad]
    v0: tuple[float, float] = (10.0, 0.0)  # [rad/s]
    force: ForceWindow = ForceWindow(8.0, 12.0, (20.0, 0.0))  # τ_e [N·m] on [8, 12) s
    gamma: PiecewiseConstant = PiecewiseConstant(values=(0.1, -0.1), switch_times=(20.0,))
    energy: float = 20.0  # Ē [J]
    flywheel_inertia: float = 1.0  # M_F [kg·m²]
    duration: float = 30.0  # [s]


TWO_TASK = TwoTaskSetting()


def two_task(
    *,
    duration: float | None = None,
    mode: str = "adaptive",
    control_rate: float = 1000.0,
    energy: float | None = None,
    flywheel_update: str = "energy-consistent",
    plant: str = "pinocchio",
    setting: TwoTaskSetting = TWO_TASK,
    progress: bool | None = None,
) -> ScenarioOutput:
    """Section V: one field, two tasks, the sign of γ choosing between them (Figs. 5–8).

    ``flywheel_update`` picks the sampled mode's flywheel update
    ([`pvfc.control.fixed_rate`][pvfc.control.fixed_rate]); ``plant="mujoco"`` steps the same URDF in MuJoCo
    instead (sampled mode only). ``duration`` and ``energy`` override the ``setting``'s.
    """
    if not isinstance(setting, TwoTaskSetting):
        raise InvalidParameterError(
            f"two-task: setting = {setting!r}; expected a TwoTaskSetting (e.g. pvfc.experiments.two_task.TWO_TASK)"
        )
    duration, control_rate = run_length(
        "two-task", setting.duration if duration is None else duration, mode, control_rate
    )
    energy = setting.energy if energy is None else energy
    from pvfc.robots import scara

    robot = scara()
    field_ = TwoTaskField()
    controller = PVFC(
        robot,
        field_,
        energy=energy,
        gamma=setting.gamma,
        flywheel_inertia=setting.flywheel_inertia,
        flywheel_update=flywheel_update,
    )
    force = setting.force
    if plant not in ("pinocchio", "mujoco"):
        raise InvalidParameterError(f"two-task: plant {plant!r}; expected 'pinocchio' or 'mujoco'")
    if plant == "mujoco" and mode != "sampled":
        raise InvalidParameterError("two-task: the MuJoCo plant runs in sampled mode (--mode sampled)")
    result = simulate(
        controller,
        setting.q0,
        setting.v0,
        duration,
        forces=[force],
        plant=_plant(robot, plant),
        mode=mode,
        control_rate=control_rate,
        progress=progress,
        meta={
            "scenario": "two-task",
            "plant": plant,
            "energy": energy,
            "gamma": list(setting.gamma.values),
            "gamma_switch": list(setting.gamma.switch_times),
        },
    )
    switch = setting.gamma.switch_times[0] if setting.gamma.switch_times else float(duration)
    metrics = two_task_metrics(result, field_, force.start, force.end, switch)
    run = f"{mode} mode, {plant} plant, {duration:g} s, Ē = {energy:g} J"
    summary = _summary(result, metrics, run, duration, force.start, switch, flywheel_update)
    if "energy_report" in result.meta:
        metrics.update({f"energy_{key}": value for key, value in result.meta["energy_report"].items()})
    return ScenarioOutput(
        name="two-task",
        result=result,
        metrics=metrics,
        summary=summary,
        plot=lambda folder: two_task_figures(result, robot, field_, folder),
        scene=comparison_scene(robot, {"PVFC": result}),
    )


def _plant(robot: Robot, kind: str) -> Plant | None:
    if kind == "mujoco":
        from ..simulation.mujoco_plant import MuJoCoPlant

        return MuJoCoPlant(robot)
    return None


def _summary(
    result: SimulationResult,
    metrics: dict[str, float],
    run: str,
    duration: float,
    force_start: float,
    switch: float,
    flywheel_update: str,
) -> list[str]:
    """The printed summary of a two-task run: Section V's readings at the instants the run reaches."""
    summary = [f"two-task (Section V), {run}"]
    # the instants the paper reads its outcome at, as far as the run reaches them
    if duration >= force_start:
        summary.append(
            f"  link 1 before the force (t = {force_start:g} s):  q1 = "
            f"{metrics['link1_before_force_over_pi']:.4f} π  (Task 1: 1.5 π)"
        )
    if duration >= switch and switch < duration:
        summary.append(
            f"  link 1 before the switch (t = {switch:g} s): q1 = "
            f"{metrics['link1_before_switch_over_pi']:.4f} π  (Task 1: 1.5 π)"
        )
    if duration < force_start or duration <= switch:
        summary.append(
            f"  (the run ends at {duration:g} s: the paper's force at t = {force_start:g} s and γ's switch at "
            f"t = {switch:g} s need --duration 30)"
        )
    summary += [
        f"  link 1 at the end:                  q1 = {metrics['link1_end_over_pi']:.4f} π  (Task 2: 0.5 π)",
        (
            f"  q̇2/|β| − V2 before the force: {metrics['task1_velocity_error']:.2e};  "
            if math.isfinite(metrics["task1_velocity_error"])
            else "  "
        )
        + (
            f"q̇2/|β| + V2 at the end: {metrics['task2_velocity_error']:.2e}"
            if math.isfinite(metrics["task2_velocity_error"])
            else "(Task 2 starts at γ's switch)"
        ),
        f"  energy k̄: {result.energy[0]:.6f} J → {result.energy[-1]:.6f} J; external work {result.external_work[-1]:.6f} J",
        f"  energy balance residual max |k̄ − k̄(0) − ∫τ_eᵀq̇| = {metrics['balance_residual']:.3e} J "
        f"({metrics['balance_residual_relative']:.2e} relative)",
        f"  |β|: {result.beta[0]:.4f} → {result.beta[-1]:.4f}",
    ]
    if "energy_report" in result.meta:
        summary += format_energy_report(result.meta["energy_report"], flywheel_update)
    return summary


def two_task_metrics(
    result: SimulationResult, field_: TwoTaskField, force_start: float, force_end: float, switch: float
) -> dict[str, float]:
    """The numbers of Section V's claims, read off a run."""
    t, q, v = result.t, result.q, result.v

    def at(time: float) -> int:
        return int(np.searchsorted(t, time, side="left")) - 1

    def over_pi(angle: float) -> float:
        return float(np.remainder(angle, 2 * math.pi) / math.pi)

    def reached(time: float, reading: Callable[[], float]) -> float:  # NaN for an instant past the run's end
        return reading() if t[-1] >= time else math.nan

    normalized = v[:, 1] / result.beta
    V2 = field_.link2_speed(q[:, 1])
    task1 = (t > force_start - 3.0) & (t < force_start)
    task2 = t > t[-1] - 3.0
    before, after = t < force_start, t > force_end
    residual = np.abs(result.balance_residual)

    def largest(values: np.ndarray) -> float:  # NaN when a short run never reached that phase
        return float(np.abs(values).max()) if values.size else math.nan

    return {
        # a short run's readings at the force and the switch are NaN: the clamped index read its end
        "link1_before_force_over_pi": reached(force_start, lambda: over_pi(q[at(force_start), 0])),
        "link1_before_switch_over_pi": reached(switch, lambda: over_pi(q[at(switch), 0])),
        "link1_end_over_pi": over_pi(q[-1, 0]),
        "task1_velocity_error": largest(normalized[task1] - V2[task1]),
        "task2_velocity_error": reached(
            np.nextafter(switch, math.inf), lambda: largest(normalized[task2] + V2[task2])
        ),  # after the switch only: Task 2 is γ's other sign
        "energy_drift_before_force": largest(result.energy[before] - result.energy[0]),
        "energy_drift_after_force": largest(result.energy[after] - result.energy[after][:1]),
        "energy_jump": float(result.energy[after][0] - result.energy[before][-1])
        if after.any()
        else math.nan,
        "external_work": float(result.external_work[-1]),
        "balance_residual": float(residual.max()),
        "balance_residual_relative": float(residual.max() / result.energy.max()),
    }
