"""Any URDF in practice: an arm's tool drawing a horizontal circle under PVFC (beyond the paper).

``panda-circle``: the Panda (fingers locked), ``panda_hand`` on a 10 cm horizontal circle held
pointing down, gravity compensation, speed regulation at ω_d. ``ur5-circle``: a UR5's ``tool0``
doing the same. The field is a [`TaskSpaceField`][pvfc.fields.TaskSpaceField]; Ē comes from
[`suggest_energy`][pvfc.suggest_energy] over the region the arm works in, checked before the run.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pvfc.fields import CircleContour, TaskSpaceField

from ..arguments import finite_number
from ..control import PVFC, suggest_energy
from ..errors import InvalidParameterError, PVFCError
from ..model.robot import Robot
from ..simulation import SimulationResult, simulate
from .output import ScenarioOutput, drawn_by, run_scene
from .two_task import run_length

__all__ = ["ARMS", "ArmSetting", "panda_circle", "task_circle", "ur5_circle"]

#: the figures, imported (matplotlib with them) only when drawn
task_figures = drawn_by("task_circle_figures", "task_figures")


@dataclass(frozen=True)
class ArmSetting:
    """One arm's circle: where it starts, which frame draws, and how the robot is loaded."""

    example_robot_data: str
    frame: str
    ready: tuple[float, ...]  # start and null-space posture [rad]; the tool points down here
    locked_joints: tuple[str, ...] = ()


ARMS = {
    "panda": ArmSetting(
        "panda",
        "panda_hand",
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur5": ArmSetting("ur5", "tool0", (0.0, -1.57, 1.57, -1.57, -1.57, 0.0)),
}
RADIUS = 0.1  # [m]
REGION = 0.3  # Ē is checked over ready ± this [rad]


def task_circle(
    arm: str = "panda",
    *,
    desired_speed: float = 2.0,
    duration: float = 10.0,
    mode: str = "adaptive",
    control_rate: float = 1000.0,
    energy: float | None = None,
    progress: bool | None = None,
) -> ScenarioOutput:
    """An arm's tool on a horizontal circle, PVFC with gravity compensation and speed regulation.

    ``duration``, ``mode`` and ``control_rate`` are checked first
    ([`run_length`][pvfc.experiments.two_task.run_length]), before the arm is loaded and its Ē found.
    """
    if not isinstance(arm, str) or arm not in ARMS:
        raise InvalidParameterError(f"task_circle: arm = {arm!r}; expected one of {sorted(ARMS)}")
    name = f"{arm}-circle"
    duration, control_rate = run_length(name, duration, mode, control_rate)
    desired_speed = _prefixed(
        name, lambda: finite_number("desired_speed", desired_speed, positive=True, unit="rad/s")
    )  # a negative ω_d would regulate to a speed the circle's sense cannot have
    if energy is not None:
        energy = _prefixed(name, lambda: finite_number("energy", energy, positive=True, unit="J"))
    setting = ARMS[arm]
    robot, ready, contour, field = _arm_on_circle(setting)
    suggestion = suggest_energy(robot, field, ready - REGION, ready + REGION, margin=2.0, samples=300)
    energy = suggestion.energy if energy is None else energy
    controller = PVFC(
        robot,
        field,
        energy=energy,
        gamma=5.0 / energy,  # 2γĒ = 10/s: ē_β decays at 10β per second (Theorem 1)
        speed_gain=0.5,
        desired_speed=desired_speed,
        torque_limit="urdf",
    )
    controller.flywheel_velocity_on_field(ready)  # raises EnergyTooLowError before the run
    result = simulate(
        controller,
        ready,
        np.zeros(robot.nv),
        duration,
        flywheel_velocity=desired_speed * controller.flywheel_velocity_on_field(ready),
        mode=mode,
        control_rate=control_rate,
        progress=progress,
        meta={
            "scenario": f"{arm}-circle",
            "frame": setting.frame,
            "desired_speed": desired_speed,
            "energy": energy,
        },
    )
    metrics = _circle_metrics(result, field, energy, suggestion.peak, desired_speed, duration)
    summary = [
        f"{arm}-circle: {robot.name} '{setting.frame}' on a {RADIUS * 100:g} cm horizontal circle, ω_d = "
        f"{desired_speed:g} rad/s, {mode} mode",
        f"  Ē = {energy:.4g} J (the field needs ½VᵀMV ≤ {suggestion.peak:.3g} J within ±{REGION:g} rad of the start)",
        f"  after t = {0.5 * duration:g} s: contour error max {metrics['max_contour_error'] * 1e3:.3f} mm, "
        f"rms {metrics['rms_contour_error'] * 1e3:.3f} mm; orientation error ≤ {metrics['max_orientation_error']:.2e} rad",
        f"  contouring speed {metrics['mean_speed']:.4f} rad/s (commanded {desired_speed:g}; spread "
        f"{metrics['speed_spread']:.3f})",
        f"  k̄ → {result.energy[-1]:.4f} J (ω_d² Ē = {metrics['regulated_kinetic_energy']:.4f} J); "
        f"|k̄ − k̄(0) − ∫τ_eᵀq̇ − regulation and compensation work| ≤ {metrics['integration_residual']:.2e} J",
    ]
    circle = contour.points()
    return ScenarioOutput(
        name=f"{arm}-circle",
        result=result,
        metrics=metrics,
        summary=summary,
        plot=lambda folder: task_figures(result, field, circle, desired_speed, folder),
        scene=run_scene(robot, result, name=robot.name, frame=setting.frame, path=circle),
        extras={"tool_position": field.frame_positions(result.q), "contour_points": circle},
    )


def _arm_on_circle(setting: ArmSetting) -> tuple[Robot, np.ndarray, CircleContour, TaskSpaceField]:
    """The arm at its ready pose and the field of a circle through its tool's start, orientation held."""
    robot = Robot.from_example_robot_data(
        setting.example_robot_data, locked_joints=list(setting.locked_joints)
    )
    ready = np.array(setting.ready)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio(ready))
    tool = data.oMf[robot.model.getFrameId(setting.frame)]
    # the circle passes through the tool's start, centred 10 cm behind it in x
    contour = CircleContour(tool.translation - (RADIUS, 0.0, 0.0), RADIUS, normal=(0.0, 0.0, 1.0), speed=1.0)
    field = TaskSpaceField(robot, setting.frame, contour, orientation=tool.rotation, posture=ready)
    return robot, ready, contour, field


def _circle_metrics(
    result: SimulationResult,
    field: TaskSpaceField,
    energy: float,
    energy_needed_peak: float,
    desired_speed: float,
    duration: float,
) -> dict[str, float]:
    """The run's figures after its first half: contour, speed and orientation errors, energies."""
    late = result.t > 0.5 * duration
    assert result.contour_error is not None and result.contouring_speed is not None
    residual = result.energy - result.energy[0] - result.external_work - result.control_work
    return {
        "energy": energy,
        "energy_needed_peak": energy_needed_peak,
        "max_contour_error": float(np.abs(result.contour_error[late]).max()),
        "rms_contour_error": float(np.sqrt(np.mean(result.contour_error[late] ** 2))),
        "mean_speed": float(result.contouring_speed[late].mean()),
        "speed_spread": float(np.ptp(result.contouring_speed[late])),
        "max_orientation_error": float(field.orientation_error(result.q[late]).max()),
        "final_kinetic_energy": float(result.energy[-1]),
        "regulated_kinetic_energy": desired_speed**2 * energy,
        "integration_residual": float(np.abs(residual).max()),
    }


def _prefixed(scenario: str, check: Callable[[], float]) -> float:
    """``check()``, its error told which scenario."""
    try:
        return check()
    except PVFCError as err:
        raise type(err)(f"{scenario}: {err}") from None


def _arm_scenario(arm: str, doc: str) -> Callable[..., ScenarioOutput]:
    """``task_circle`` for one arm, as a scenario (its own docstring for ``pvfc list``)."""
    scenario = functools.partial(task_circle, arm)
    scenario.__doc__ = doc
    return scenario


panda_circle = _arm_scenario(
    "panda",
    "The Panda's hand on a horizontal circle: task-space PVFC, gravity compensation, speed regulation.",
)
ur5_circle = _arm_scenario(
    "ur5", "A UR5's tool0 on a horizontal circle: task-space PVFC, gravity compensation, speed regulation."
)
