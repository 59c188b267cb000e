"""The comparison's wall task: the circle driven into MuJoCo's rigid wall, which goes away mid-contact.

The task of [`pvfc.experiments.wall`][pvfc.experiments.wall]: Section VI's joint-space circle started on it at
θ₀ = 1.4 rad with q̇ = V (1 rad/s), the SCARA's tip meeting the rigid wall x = 0.62 m about 0.2 s
in, the wall removed at 0.8 s, the run 1.4 s long unless told. Every controller starts there:
PVFC (δ = 0, Ē = 5 J) and PassiveDS on the circle's field, the trackers on the circle's timed
reference q_d = [cos(t + θ₀), sin(t + θ₀)], which runs through the wall.

The plant is the wall scene ([`WallPlant`][pvfc.experiments.wall_scene.WallPlant], MuJoCo, four
substeps a period) of the condition's robot: its inertias scaled or its payload added
([`WallPlant`][pvfc.experiments.wall_scene.WallPlant] copies Pinocchio's inertias into MuJoCo's
bodies), wrapped in Section VI's hardware effects under ``hardware``, pushed under ``pushes``.
Beside the comparison's figures, each run gets the wall experiment's contact figures
(peak and mean contact force [N], the energy injected while in contact [J], the overshoot past
the wall's plane after the contact is lost [m]).
"""

from __future__ import annotations

import functools
from typing import Any

from numpy.typing import ArrayLike

from pvfc.fields import CircleTrajectory

from ..model.robot import Robot
from ..simulation import HardwarePlant, SimulationResult, simulate
from .compare_tasks import SPEED, CompareTask

__all__ = ["CONTACT_FIGURES", "MIN_WALL_DURATION", "WALL_SUBSTEPS", "run_on_wall", "wall_task"]

#: MuJoCo steps per 1 ms control period (the wall experiment's)
WALL_SUBSTEPS = 4
#: the contact figures a wall run adds, from [`WallRun`][pvfc.experiments.wall.WallRun]: name → unit
CONTACT_FIGURES = {
    "peak_contact_force": "N",
    "mean_contact_force": "N",
    "injected_energy": "J",
    "overshoot": "m",
}


#: the shortest wall run whose figures mean something: the wall goes at REMOVE_AT (0.8 s), and the
#: overshoot past its plane is measured in the 0.2 s after it
MIN_WALL_DURATION = 1.0


@functools.lru_cache(maxsize=4)
def wall_task(duration: float | None = None) -> CompareTask:
    """The wall task: the wall experiment's robot, field, start and reference (module docstring)."""
    from .wall import ENERGY, START_ANGLE, WALL_DURATION, wall_field, wall_pvfc, wall_robot, wall_start

    robot = wall_robot()
    start, _ = wall_start(robot)

    def pvfc() -> tuple[Any, float]:
        return wall_pvfc(robot), 0.0  # the flywheel's start is the wall run's: k̄(0) = Ē

    return CompareTask(
        "wall",
        robot,
        wall_field(robot),
        CircleTrajectory(speed=SPEED, phase=START_ANGLE),
        start,
        WALL_DURATION if duration is None else duration,
        0.0,
        ENERGY,
        pvfc,
        speed=SPEED,
    )


def run_on_wall(
    task: CompareTask,
    controller: Any,
    state_velocity: ArrayLike,
    plant_robot: Robot,
    condition: str,
    forces: list[Any],
    duration: float,
) -> SimulationResult:
    """One run against the rigid wall; the contact figures go into ``result.meta["contact"]``.

    The robot starts moving on the field (q̇₀ = V(q₀)); a flywheel starts holding what the
    robot does not of Ē (k̄(0) = Ē, β = 1), a tank full, DCCL with nothing.
    """
    from . import wall as experiment
    from .section_vi import HARDWARE
    from .wall_scene import Wall, WallPlant

    wall = Wall(kind="rigid")
    q0, v0 = experiment.wall_start(task.robot)
    scene = WallPlant(plant_robot, wall=wall, remove_at=experiment.REMOVE_AT)
    plant = (
        HardwarePlant.around(scene, HARDWARE.sensing, HARDWARE.actuation)
        if condition == "hardware"
        else scene
    )
    if "flywheel" in controller.state_names:
        state_velocity = experiment.state_start(controller, q0, v0)
    result = simulate(
        controller,
        q0,
        v0,
        duration,
        flywheel_velocity=state_velocity,
        plant=plant,
        forces=forces,
        mode="sampled",
        control_rate=1000.0,
        output_rate=1000.0,
        plant_substeps=WALL_SUBSTEPS,
        progress=False,
        meta={"scenario": "compare", "task": "wall", "condition": condition},
    )
    run = experiment.contact_figures(result, scene.record(), wall, experiment.REMOVE_AT, task.robot)
    result.meta["contact"] = {name: float(getattr(run, name)) for name in CONTACT_FIGURES}
    return result
