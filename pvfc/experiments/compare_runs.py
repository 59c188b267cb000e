"""The comparison's pieces: its controllers, its conditions (the plant and what it meets) and its figures.

Every run of [`pvfc.experiments.compare.compare`][pvfc.experiments.compare.compare] is one controller on one task
([`compare_tasks`][pvfc.experiments.compare_tasks]) under one condition, sampled at 1 kHz from the task's
start at rest, recorded at every period. The controllers keep the nominal model whatever the
plant is; the plant is built here per condition:

- ``nominal``: the controllers' own model, exact (RK4), no friction, no limits;
- ``pushes``: the same, pushed twice by fixed joint impulses ([`PUSHES`][pvfc.experiments.compare_runs.PUSHES]);
- ``inertia-0.8``, ``inertia-1.2``: both links' inertias (mass and rotational inertia) × 0.8 or × 1.2;
- ``payload``: a 1.5 kg point mass at the SCARA's tool (0.35 m out on link 2), unmodelled;
- ``hardware``: Section VI's hardware setting ([`HARDWARE`][pvfc.experiments.section_vi.HARDWARE]:
  encoder, 50 Hz velocity filter, one sample of delay, 0.5 ms actuator lag, 12-bit torque,
  ripple), a [`HardwarePlant`][pvfc.simulation.HardwarePlant] around the exact model with the URDF's
  torque limits. Section VI's friction is left out: only PVFC and DCCL have its compensation
  (44), and a friction-compensation comparison is not this one.

The wall task steps the same robots in MuJoCo's wall scene instead
([`run_on_wall`][pvfc.experiments.compare_wall.run_on_wall]).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import DCCL, Controller
from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..simulation import ForceWindow, HardwarePlant, PinocchioPlant, Plant, SimulationResult, push, simulate
from .compare_tasks import CompareTask

__all__ = [
    "CONDITIONS",
    "CONTROLLERS",
    "CONTROLLER_LABELS",
    "FIGURES",
    "PAYLOAD",
    "PUSHES",
    "RunFigures",
    "build_controller",
    "condition_forces",
    "condition_plant",
    "condition_robot",
    "energy_created",
    "available",
    "run_figures",
    "run_one",
]

#: the compared controllers, by their names on the command line
CONTROLLERS = ("pvfc", "passive-ds", "tank-impedance", "dccl")
#: how tables and figures name them
CONTROLLER_LABELS = {
    "pvfc": "PVFC",
    "passive-ds": "PassiveDS",
    "tank-impedance": "tank impedance",
    "dccl": "DCCL",
}
#: the conditions, by name
CONDITIONS = ("nominal", "pushes", "inertia-0.8", "inertia-1.2", "payload", "hardware")
#: the payload's mass [kg] and where it sits on the last link [m] (the SCARA's tool frame)
PAYLOAD = (1.5, (0.35, 0.0, 0.0))
#: the pushes: (fraction of the run's length at which it starts, joint impulse [N·m·s]), each over 0.05 s
PUSHES = ((0.4, (0.0, 0.3)), (0.7, (1.0, 0.0)))
PUSH_LENGTH = 0.05  # [s]
#: the rate every run is sampled and recorded at [Hz]
CONTROL_RATE = 1000.0
#: DCCL's gains on the SCARA, Section VI's (K_p [N·m/rad], K_v [N·m·s/rad], λ [1/s], σ [N·m·s/rad³])
DCCL_GAINS = {"position_gain": 100.0, "velocity_gain": 20.0, "sliding_gain": 5.0, "nonlinear_gain": 10.0}


def condition_robot(condition: str, robot: Robot) -> Robot:
    """The plant's robot under a condition: ``robot`` with its inertias scaled or its payload added, or itself."""
    if condition in ("nominal", "pushes", "hardware"):
        return robot
    if condition.startswith("inertia-") and condition in CONDITIONS:
        scale = float(condition.split("-", 1)[1])
        return robot.with_scaled_inertia([scale] * robot.nv)
    if condition == "payload":
        mass, offset = PAYLOAD
        return robot.with_payload(mass, offset)
    raise InvalidParameterError(f"condition = {condition!r}; expected one of {', '.join(CONDITIONS)}")


def condition_plant(condition: str, task: CompareTask) -> Plant:
    """The plant a condition drives: see the module docstring. The controllers keep ``task.robot``."""
    from .section_vi import HARDWARE

    robot = condition_robot(condition, task.robot)
    if condition != "hardware":
        return PinocchioPlant(robot)
    arm = PinocchioPlant(robot, torque_limit=tuple(float(x) for x in robot.effort_limit))
    return HardwarePlant.around(arm, HARDWARE.sensing, HARDWARE.actuation)


def condition_forces(condition: str, duration: float) -> list[ForceWindow]:
    """The external forces of a condition: the two pushes of [`PUSHES`][pvfc.experiments.compare_runs.PUSHES] under ``pushes``, else none."""
    if condition != "pushes":
        return []
    return [push(fraction * duration, impulse, duration=PUSH_LENGTH) for fraction, impulse in PUSHES]


def _passive_ds(task: CompareTask) -> tuple[Controller, list[float]]:
    """PassiveDS on the task's field (Kronander & Billard 2016), its tank s_max = the task's Ē, full at the start.

    λ1 = λ2 = 20 N·m·s/rad (the class's defaults), the tank's energy-consistent update; its tank is
    a controller state (½x_t² = s), so the recorded control work already books it.
    """
    controller = _class("passive-ds")(task.robot, task.field, tank_capacity=task.energy)
    return controller, [float(x) for x in controller.initial_state]


def _tank_impedance(task: CompareTask) -> tuple[Controller, list[float]]:
    """The energy-tank impedance tracker of the task's reference (Ferraguti et al. 2013), its tank s_max = Ē, full.

    K = 100 N·m/rad and D = 20 N·m·s/rad, constant: DCCL's K_p and K_v ([`DCCL_GAINS`][pvfc.experiments.compare_runs.DCCL_GAINS]), so
    that the two trackers differ in the tank and DCCL's model terms, not in their gains.
    """
    controller = _class("tank-impedance")(
        task.robot,
        task.reference,
        stiffness=DCCL_GAINS["position_gain"],
        damping=DCCL_GAINS["velocity_gain"],
        tank_capacity=task.energy,
        tank=task.energy,
    )
    return controller, [float(x) for x in controller.start_state(task.start)]


#: the controllers other modules of pvfc.control hold: name → (module, class)
_CLASSES = {
    "passive-ds": ("passive_ds", "PassiveDS"),
    "tank-impedance": ("energy_tank", "EnergyTankImpedance"),
}


def _class(name: str) -> Any:
    """The class of controller ``name`` from its module of [`pvfc.control`][pvfc.control]; refused by name when missing."""
    module, attribute = _CLASSES[name]
    try:
        return getattr(importlib.import_module(f"pvfc.control.{module}"), attribute)
    except (ImportError, AttributeError):
        raise InvalidParameterError(
            f"controller {name!r}: pvfc.control.{module}.{attribute} is not in this installation; "
            f"expected one of {', '.join(available())}"
        ) from None


def available() -> list[str]:
    """The controllers of [`CONTROLLERS`][pvfc.experiments.compare_runs.CONTROLLERS] this installation has (PassiveDS and the tank tracker may be missing)."""
    found = []
    for name in CONTROLLERS:
        if name in _CLASSES:
            module, attribute = _CLASSES[name]
            try:
                getattr(importlib.import_module(f"pvfc.control.{module}"), attribute)
            except (ImportError, AttributeError):
                continue
        found.append(name)
    return found


def build_controller(name: str, task: CompareTask) -> tuple[Controller, float | list[float]]:
    """The controller called ``name`` for ``task`` and its state's initial velocity (0 for none).

    PVFC is the task's own ([`CompareTask.pvfc`][pvfc.experiments.compare_tasks.CompareTask.pvfc]: Section VI's on the circle, the LASA
    experiment's on the LASA field, [`SuspendedPVFC`][pvfc.SuspendedPVFC] on the eight); DCCL tracks the
    task's reference with Section VI's gains ([`DCCL_GAINS`][pvfc.experiments.compare_runs.DCCL_GAINS]) and no friction compensation.
    """
    if name == "pvfc":
        return task.pvfc()
    if name == "dccl":
        return DCCL(task.robot, task.reference, **DCCL_GAINS), 0.0
    if name == "passive-ds":
        return _passive_ds(task)
    if name == "tank-impedance":
        return _tank_impedance(task)
    raise InvalidParameterError(f"controller = {name!r}; expected one of {', '.join(CONTROLLERS)}")


def run_one(task: CompareTask, name: str, condition: str, duration: float | None = None) -> SimulationResult:
    """One controller on one task under one condition: sampled at 1 kHz, every period recorded.

    The wall task runs in MuJoCo ([`run_on_wall`][pvfc.experiments.compare_wall.run_on_wall]), its
    contact figures in ``result.meta["contact"]``.
    """
    length = task.duration if duration is None else duration
    controller, state_velocity = build_controller(name, task)
    if task.name == "wall":
        from .compare_wall import run_on_wall

        robot = condition_robot(condition, task.robot)
        forces = condition_forces(condition, length)
        return run_on_wall(task, controller, state_velocity, robot, condition, forces, length)
    return simulate(
        controller,
        task.start,
        np.zeros(task.robot.nv),
        length,
        flywheel_velocity=state_velocity,
        plant=condition_plant(condition, task),
        forces=condition_forces(condition, length),
        mode="sampled",
        control_rate=CONTROL_RATE,
        output_rate=CONTROL_RATE,
        progress=False,
        meta={"scenario": "compare", "task": task.name, "controller": name, "condition": condition},
    )


#: each figure of a run: its name → (what it is, its unit)
FIGURES = {
    "mean_contour_error": ("mean distance to the path on t ≥ settle", "rad"),
    "max_contour_error": ("largest distance to the path on t ≥ settle", "rad"),
    "speed_error": ("mean |‖q̇‖ − the path speed| on t ≥ settle", "rad/s"),
    "energy_created": ("largest energy put in beyond the controller's own storage", "J"),
    "energy_created_relative": ("energy_created / the largest k̄ of the run", "1"),
    "energy_regulation": (
        "of which speed regulation put in, on purpose (the energy report's: 0 for a tank, NaN without a report)",
        "J",
    ),
    "peak_torque": ("largest |τᵢ| applied", "N·m"),
}


@dataclass(frozen=True)
class RunFigures:
    """A run's figures ([`FIGURES`][pvfc.experiments.compare_runs.FIGURES]) and the arrays they were taken from."""

    values: dict[str, float]
    distance: np.ndarray  # (T,) [rad]
    created: np.ndarray  # (T,) [J]


def energy_created(result: SimulationResult) -> np.ndarray:
    """The energy the controller has put in beyond its own storage, at each sample [J], on true states.

    ``result.control_work`` is Σ τ_appliedᵀΔq (the true motion, the plant's torque) + the change
    of the controller state's kinetic energy ½Σ Iᵢẋᵢ² − the plant's potential energy's change:
    what the controller gave the robot and did not take from its own storage. Every compared
    storage is such a state: PVFC's flywheel, SuspendedPVFC's s and flywheel, PassiveDS's tank and
    the impedance tracker's tank with its spring (½x_t² = the stored energy). A passive
    controller keeps it ≤ 0 (to rounding); a controller without storage shows every joule it gave.
    """
    created: np.ndarray = np.asarray(result.control_work, dtype=float).copy()
    return created


def _on_purpose(result: SimulationResult) -> float:
    """What the controller's energy report books as put in on purpose: speed regulation (45) and (44) [J]."""
    report = result.meta.get("energy_report")
    if not report:
        return math.nan
    return float(report["regulation"] + report["friction_compensation"])


def run_figures(task: CompareTask, result: SimulationResult) -> RunFigures:
    """The figures of one run ([`FIGURES`][pvfc.experiments.compare_runs.FIGURES]), from its recorded arrays."""
    window = result.t >= task.settle
    if not window.any():
        raise InvalidParameterError(
            f"the run lasts {result.t[-1]:g} s; its figures are taken after {task.settle:g} s: expected a longer duration"
        )
    distance = task.path_distance(result.q)
    speed = np.linalg.norm(result.v, axis=1)
    created = energy_created(result)
    peak_energy = float(np.max(result.energy))
    most = float(max(np.max(created), 0.0))
    values = {
        "mean_contour_error": float(np.mean(distance[window])),
        "max_contour_error": float(np.max(distance[window])),
        "speed_error": float(np.mean(np.abs(speed[window] - task.desired_speed(result.q[window])))),
        "energy_created": most,
        "energy_created_relative": most / peak_energy if peak_energy > 0 else math.nan,
        "energy_regulation": _on_purpose(result),
        "peak_torque": float(np.max(np.abs(result.tau))),
        **result.meta.get("contact", {}),
    }
    return RunFigures(values, distance, created)
