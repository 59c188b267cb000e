"""The paper's experiments as named scenarios, each giving its runs, its numbers and its figures.

``two-task`` is Section V; ``contour-push``, ``contour-speed`` and ``outage`` are Section VI
(:mod:`pvfc.contour_experiments`). ``custom`` runs PVFC on any robot from a small TOML scenario file.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from . import plotting
from .contour_experiments import contour_push, contour_speed, outage
from .controller import PVFC
from .disturbances import ForceWindow, Outage, push
from .energy import suggest_energy
from .energy_report import format_energy_report
from .robot import Robot
from .scenario_output import ScenarioOutput
from .schedule import PiecewiseConstant
from .simulation import SimulationResult, simulate
from .task_scenarios import panda_circle, ur5_circle
from .viewer import animate_run, compare_runs

__all__ = ["SCENARIOS", "ScenarioOutput", "custom", "two_task"]


# ---------------------------------------------------------------------------- Section V
#: Section V's setting. Ē and M_F are not given in the paper; Ē = 20 J is about 11.5 times the
#: field's peak ½VᵀMV = 1.73 J on the shipped SCARA, so β = √(k̄/Ē) ≈ 2.4 at the start.
TWO_TASK = {
    "q0": (math.pi, 0.0),
    "v0": (10.0, 0.0),
    "force": ForceWindow(8.0, 12.0, (20.0, 0.0)),
    "gamma": PiecewiseConstant(values=(0.1, -0.1), switch_times=(20.0,)),
    "energy": 20.0,
    "flywheel_inertia": 1.0,
    "duration": 30.0,
}


def two_task(
    *,
    duration: float = TWO_TASK["duration"],  # type: ignore[assignment]
    mode: str = "adaptive",
    control_rate: float = 1000.0,
    energy: float = TWO_TASK["energy"],  # type: ignore[assignment]
    flywheel_update: str = "energy-consistent",
    plant: str = "pinocchio",
    progress: bool = True,
) -> ScenarioOutput:
    """Section V: one field, two tasks, the sign of γ choosing between them (Figs. 5–8).

    ``flywheel_update`` picks the sampled mode's flywheel update (:mod:`pvfc.fixed_rate`);
    ``plant="mujoco"`` steps the same URDF in MuJoCo instead (sampled mode only).
    """
    from pvfc.fields import TwoTaskField
    from pvfc.robots import scara

    robot = scara()
    field_ = TwoTaskField()
    controller = PVFC(
        robot,
        field_,
        energy=energy,
        gamma=TWO_TASK["gamma"],  # type: ignore[arg-type]
        flywheel_inertia=TWO_TASK["flywheel_inertia"],  # type: ignore[arg-type]
        flywheel_update=flywheel_update,
    )
    force: ForceWindow = TWO_TASK["force"]  # type: ignore[assignment]
    if plant not in ("pinocchio", "mujoco"):
        raise ValueError(f"two-task: plant {plant!r}; expected 'pinocchio' or 'mujoco'")
    if plant == "mujoco" and mode != "sampled":
        raise ValueError("two-task: the MuJoCo plant runs in sampled mode (--mode sampled)")
    result = simulate(
        controller,
        TWO_TASK["q0"],
        TWO_TASK["v0"],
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
            "gamma": [0.1, -0.1],
            "gamma_switch": 20.0,
        },
    )
    metrics = two_task_metrics(result, field_, force.start, force.end, 20.0)
    summary = [
        f"two-task (Section V), {mode} mode, {plant} plant, {duration:g} s, Ē = {energy:g} J",
        f"  link 1 before the force (t = 8 s):  q1 = {metrics['link1_before_force_over_pi']:.4f} π  (Task 1: 1.5 π)",
        f"  link 1 before the switch (t = 20 s): q1 = {metrics['link1_before_switch_over_pi']:.4f} π  (Task 1: 1.5 π)",
        f"  link 1 at the end:                  q1 = {metrics['link1_end_over_pi']:.4f} π  (Task 2: 0.5 π)",
        f"  q̇2/|β| − V2 before the force: {metrics['task1_velocity_error']:.2e};  q̇2/|β| + V2 at the end: "
        f"{metrics['task2_velocity_error']:.2e}",
        f"  energy k̄: {result.energy[0]:.6f} J → {result.energy[-1]:.6f} J; external work {result.external_work[-1]:.6f} J",
        f"  energy balance residual max |k̄ − k̄(0) − ∫τ_eᵀq̇| = {metrics['balance_residual']:.3e} J "
        f"({metrics['balance_residual_relative']:.2e} relative)",
        f"  |β|: {result.beta[0]:.4f} → {result.beta[-1]:.4f}",
    ]
    if "energy_report" in result.meta:
        summary += format_energy_report(result.meta["energy_report"], flywheel_update)
        metrics.update({f"energy_{key}": value for key, value in result.meta["energy_report"].items()})
    return ScenarioOutput(
        name="two-task",
        result=result,
        metrics=metrics,
        summary=summary,
        plot=lambda folder: plotting.two_task_figures(result, robot, field_, folder),
        scene=lambda viewer: compare_runs(robot, {"PVFC": result}, viewer=viewer),
    )


def _plant(robot: Robot, kind: str):
    if kind == "mujoco":
        from .mujoco_plant import MuJoCoPlant

        return MuJoCoPlant(robot)
    return None


def two_task_metrics(
    result: SimulationResult, field_, force_start: float, force_end: float, switch: float
) -> dict:
    """The numbers of Section V's claims, read off a run."""
    t, q, v = result.t, result.q, result.v

    def at(time: float) -> int:
        return int(np.searchsorted(t, time, side="left")) - 1

    def over_pi(angle: float) -> float:
        return float(np.remainder(angle, 2 * math.pi) / math.pi)

    normalized = v[:, 1] / result.beta
    V2 = field_.link2_speed(q[:, 1])
    task1 = (t > force_start - 3.0) & (t < force_start)
    task2 = t > t[-1] - 3.0
    before, after = t < force_start, t > force_end
    residual = np.abs(result.balance_residual)

    def largest(values: np.ndarray) -> float:  # NaN when a short run never reached that phase
        return float(np.abs(values).max()) if values.size else math.nan

    return {
        "link1_before_force_over_pi": over_pi(q[at(force_start), 0]),
        "link1_before_switch_over_pi": over_pi(q[at(switch), 0]),
        "link1_end_over_pi": over_pi(q[-1, 0]),
        "task1_velocity_error": largest(normalized[task1] - V2[task1]),
        "task2_velocity_error": largest(normalized[task2] + V2[task2]),
        "energy_drift_before_force": largest(result.energy[before] - result.energy[0]),
        "energy_drift_after_force": largest(result.energy[after] - result.energy[after][:1]),
        "energy_jump": float(result.energy[after][0] - result.energy[before][-1])
        if after.any()
        else math.nan,
        "external_work": float(result.external_work[-1]),
        "balance_residual": float(residual.max()),
        "balance_residual_relative": float(residual.max() / result.energy.max()),
    }


# ---------------------------------------------------------------------------- custom
def custom(
    config: str | Path | None = None, *, urdf: str | None = None, progress: bool = True, **overrides
) -> ScenarioOutput:
    """PVFC on any robot, from a TOML scenario file (see ``docs`` in the README) or just a URDF.

    With only ``urdf``, the field is a joint-space circle of radius 0.5 rad on the first two joints
    around the middle of their range, the other joints held there, with gravity compensation, Ē
    from :func:`~pvfc.suggest_energy` and a small push at t = 2 s.
    """
    spec: dict = tomllib.loads(Path(config).read_text()) if config else {}
    robot_spec = spec.get("robot", {})
    if urdf:
        robot_spec = {**robot_spec, "urdf": urdf}
    robot = _robot_from_spec(robot_spec, config)
    middle = _middle(robot)
    field_ = _field_from_spec(spec.get("field", {}), robot, middle)
    ctrl = spec.get("controller", {})
    initial = spec.get("initial", {})
    q0 = np.array(initial.get("q", middle + _circle_offset(field_, robot)), dtype=float)
    v0 = np.array(initial.get("v", np.zeros(robot.nv)), dtype=float)
    sim = {**spec.get("simulation", {}), **{k: v for k, v in overrides.items() if v is not None}}
    energy = ctrl.get("energy", "auto")
    if energy == "auto":
        span = np.where(np.isfinite(robot.upper - robot.lower), robot.upper - robot.lower, 2 * math.pi)
        energy = suggest_energy(
            robot, field_, middle - 0.5 * span, middle + 0.5 * span, margin=2.0, samples=500
        ).energy
    controller = PVFC(
        robot,
        field_,
        energy=float(energy),
        gamma=ctrl.get("gamma", 1.0),
        flywheel_inertia=ctrl.get("flywheel_inertia", 1.0),
        speed_gain=ctrl.get("speed_gain", 0.0),
        desired_speed=ctrl.get("desired_speed", 1.0),
        gravity_compensation=ctrl.get("gravity_compensation"),
    )
    forces = [ForceWindow(f["start"], f["end"], f["torque"]) for f in spec.get("force", [])]
    if not spec.get("force") and not config:
        forces = [push(2.0, np.r_[0.5, np.zeros(robot.nv - 1)])]
    outages = [Outage(o["start"], o["end"]) for o in spec.get("outage", [])]
    flywheel0 = float(initial.get("flywheel_velocity", controller.flywheel_velocity_on_field(q0)))
    result = simulate(
        controller,
        q0,
        v0,
        float(sim.get("duration", 10.0)),
        flywheel_velocity=flywheel0,
        forces=forces,
        outages=outages,
        mode=sim.get("mode", "adaptive"),
        control_rate=float(sim.get("control_rate", 1000.0)),
        progress=progress,
        meta={"scenario": "custom", "robot": robot.name, "energy": float(energy)},
    )
    residual = np.abs(result.energy - result.energy[0] - result.external_work - result.control_work)
    metrics = {
        "energy": float(energy),
        "final_kinetic_energy": float(result.energy[-1]),
        "external_work": float(result.external_work[-1]),
        "control_work": float(result.control_work[-1]),
        "integration_residual": float(residual.max()),
    }
    summary = [
        f"custom: PVFC on '{robot.name}' ({robot.nv} joints), field {type(field_).__name__}, Ē = {energy:.4g} J",
        f"  energy k̄: {result.energy[0]:.6g} J → {result.energy[-1]:.6g} J; external work {metrics['external_work']:.6g} J;"
        f" work of the controller's non-coupling terms {metrics['control_work']:.3e} J",
        f"  |β|: {result.beta[0]:.4f} → {result.beta[-1]:.4f}",
    ]
    if "energy_report" in result.meta:
        summary += format_energy_report(result.meta["energy_report"], controller.flywheel_update)
    if result.contour_error is not None:
        tail = result.t > 0.8 * result.t[-1]
        metrics["final_contour_error"] = float(np.abs(result.contour_error[tail]).max())
        summary.append(f"  contour error over the last 20 %: {metrics['final_contour_error']:.3e} rad")
    return ScenarioOutput(
        name="custom",
        result=result,
        metrics=metrics,
        summary=summary,
        plot=lambda folder: plotting.run_figures(result, folder, title=f"PVFC on {robot.name}"),
        scene=lambda viewer: animate_run(robot, result, viewer=viewer),
    )


def _robot_from_spec(spec: dict, config) -> Robot:
    locked = spec.get("locked_joints")
    if "urdf" in spec:
        path = Path(spec["urdf"])
        if config and not path.is_absolute():
            path = Path(config).parent / path
        return Robot.from_urdf(path, locked_joints=locked)
    if "example_robot_data" in spec:
        return Robot.from_example_robot_data(spec["example_robot_data"], locked_joints=locked)
    raise ValueError("the scenario needs [robot] urdf = PATH or example_robot_data = NAME (or --urdf PATH)")


def _middle(robot: Robot) -> np.ndarray:
    finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
    return np.where(finite, 0.5 * (robot.lower + robot.upper), 0.0)


def _field_from_spec(spec: dict, robot: Robot, middle: np.ndarray):
    from pvfc.fields import JointCircleField, RegulationField

    kind = spec.get("kind", "circle")
    if kind == "circle":
        joints = tuple(spec.get("joints", (0, 1)))
        others = [k for k in range(robot.nv) if k not in joints]
        return JointCircleField(
            dimension=robot.nv,
            joints=joints,  # type: ignore[arg-type]
            centre=spec.get("centre", middle[list(joints)]),
            radius=spec.get("radius", 0.5),
            speed=spec.get("speed", 1.0),
            normal_gain=spec.get("normal_gain", 1.0),
            rest=spec.get("rest", middle[others]),
        )
    if kind == "regulation":
        return RegulationField(
            spec.get("target", middle), gain=spec.get("gain", 1.0), max_speed=spec.get("max_speed", 1.0)
        )
    raise ValueError(f"field kind {kind!r}; expected 'circle' or 'regulation'")


def _circle_offset(field_, robot: Robot) -> np.ndarray:
    offset = np.zeros(robot.nv)
    if hasattr(field_, "joints"):
        offset[field_.joints[0]] = field_.radius
    return offset


#: Scenario name → function; each takes keyword options and returns a ScenarioOutput.
SCENARIOS: dict[str, Callable[..., ScenarioOutput]] = {
    "two-task": two_task,
    "contour-push": contour_push,
    "contour-speed": contour_speed,
    "outage": outage,
    "panda-circle": panda_circle,
    "ur5-circle": ur5_circle,
    "custom": custom,
}
