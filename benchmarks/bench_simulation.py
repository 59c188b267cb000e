"""Simulated seconds per second of CPU time: two-task (both modes, both flywheel updates) and the Panda.

Target: the sampled two-task run at 1 kHz (SCARA, Pinocchio plant, simulated in-process) ≥ 50× real
time. Each run is timed RUNS times in this one process (CPU time, so another process's load does not
count against it); printed as best and range.

Then issue 24's row: the sampled two-task loop (``simulate``, 1 s at 1 kHz: 1000 periods, the
record and the result included) over the raw Pinocchio calls it needs, 1000 periods of them: the
law's M (crba) and C (the Coriolis matrix), the plant's four ABA a RK4 step; target ≤ 2.0×. Both
timed in the same run, interleaved (:func:`common.report`), beside what a period of the loop's two
halves costs alone (the controller's settle and step, the plant's step) and the kernel call every
compiled kernel costs (numba's dispatch, with an RK4 stage's arguments).

And the floor under that target: a period of the fewest calls any loop that steps Pinocchio's ABA
from Python can make: the six Pinocchio calls, the field's ``value_and_rate`` and six compiled
kernels that do nothing (one for the law and the payment together, one before each ABA, one
after the last: the RK4's stages need their arithmetic between the calls), with no checks, no
clock and no record. It is measured beside the loop; what it leaves for everything else is the
distance of the target from it.

    python benchmarks/bench_simulation.py
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from common import RUNS, panda, panda_circle_field, report

import pvfc
from pvfc.experiments.two_task import two_task
from pvfc.jit import compiled
from pvfc.simulation import simulate


def speeds(simulated: float, run: Callable[[], object]) -> list[float]:
    """Simulated seconds per CPU second of each of RUNS runs."""
    out = []
    for _ in range(RUNS):
        started = time.process_time()
        run()
        out.append(simulated / (time.process_time() - started))
    return out


def main() -> None:
    duration = 10.0
    rows = {}
    runs = {
        "SCARA two-task, sampled 1 kHz": dict(mode="sampled"),
        "SCARA two-task, sampled 1 kHz, explicit": dict(mode="sampled", flywheel_update="explicit"),
        "SCARA two-task, sampled 1 kHz, MuJoCo plant": dict(mode="sampled", plant="mujoco"),
        "SCARA two-task, adaptive": dict(mode="adaptive"),
    }
    two_task(duration=0.1, mode="sampled", progress=False)  # warm up: compile the kernels
    for name, options in runs.items():
        rows[name] = speeds(
            duration, lambda options=options: two_task(duration=duration, progress=False, **options)
        )
    robot = panda()
    controller = pvfc.PVFC(robot, panda_circle_field(), energy=20.0, gamma=0.5)
    q0 = np.array([0.0, 0.4, 0.0, -1.5, 0.0, 1.5, 0.7])
    short = 2.0
    for mode in ("sampled", "adaptive"):
        name = f"Panda 7-DoF circle, {mode}" + (" 1 kHz" if mode == "sampled" else "")
        rows[name] = speeds(
            short,
            lambda mode=mode: simulate(
                controller, q0, np.zeros(7), short, flywheel_velocity=1.0, mode=mode, progress=False
            ),
        )
    width = max(map(len, rows))
    print(f"{'run':{width}s}  {'× real time':>11s}  range over {RUNS} runs")
    for name, values in rows.items():
        print(f"{name:{width}s}  {max(values):11.1f}  {min(values):.1f}–{max(values):.1f}")


def loop_row() -> None:
    """The sampled two-task loop / its raw Pinocchio calls, per period, in one run (RUNS times)."""
    from pvfc.experiments.two_task import TWO_TASK
    from pvfc.fields import TwoTaskField
    from pvfc.simulation import PinocchioPlant
    from pvfc.simulation.plant import _ROWS, rk4_kernels

    setting, robot = TWO_TASK, pvfc.robots.scara()
    controller = pvfc.PVFC(
        robot,
        TwoTaskField(),
        energy=setting.energy,
        gamma=setting.gamma,
        flywheel_inertia=setting.flywheel_inertia,
    )
    plant = PinocchioPlant(robot)
    periods, dt = 1000, 1e-3
    q0, v0 = np.array(setting.q0), np.array(setting.v0)  # the force window (8–12 s) lies beyond 1 s
    model, law_data, plant_data = robot.model, robot.model.createData(), robot.model.createData()
    q_pin, tau = robot.to_pinocchio(q0), controller.torque(q0, v0, 0.0)[:-1]

    def loop() -> None:
        simulate(controller, q0, v0, periods * dt, mode="sampled", plant=plant, progress=False)

    def pinocchio_calls() -> None:
        for _ in range(periods):
            pin.crba(model, law_data, q_pin)
            pin.computeCoriolisMatrix(model, law_data, q_pin, v0)
            pin.aba(model, plant_data, q_pin, v0, tau)
            pin.aba(model, plant_data, q_pin, v0, tau)
            pin.aba(model, plant_data, q_pin, v0, tau)
            pin.aba(model, plant_data, q_pin, v0, tau)

    def controller_steps() -> None:
        for _ in range(periods):
            controller.settle(q0)
            controller.step(q0, v0, dt)

    def plant_steps() -> None:
        for _ in range(periods):
            plant.step(q0, v0, tau, dt)

    # a stage's arguments: a work array (every coordinate continuous, ε = 1), k, c, an acceleration
    stage, work, acceleration = rk4_kernels().stage, np.ones((_ROWS, 4)), np.zeros(2)

    def kernel_calls() -> None:
        for _ in range(periods):
            stage(work, 1, 0.5, acceleration)

    field, nothing = controller.law.field, compiled(_nothing)
    law_arguments = (np.eye(2), np.eye(2), v0, v0, v0, v0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, work)

    def floor() -> None:
        for _ in range(periods):
            pin.crba(model, law_data, q_pin)
            pin.computeCoriolisMatrix(model, law_data, q_pin, v0)
            field.value_and_rate(q0, v0, 0.0)
            nothing(*law_arguments)  # the law and the payment, one kernel
            nothing(work, 0, 0.0, acceleration)
            pin.aba(model, plant_data, q_pin, v0, tau)
            nothing(work, 1, 0.5, acceleration)
            pin.aba(model, plant_data, q_pin, v0, tau)
            nothing(work, 2, 0.5, acceleration)
            pin.aba(model, plant_data, q_pin, v0, tau)
            nothing(work, 3, 1.0, acceleration)
            pin.aba(model, plant_data, q_pin, v0, tau)
            nothing(work, 4, 1.0, acceleration)

    controller.reset(np.array([1.0]))
    calls = {
        "sampled two-task loop, 1000 periods": loop,
        "its Pinocchio calls, 1000 periods": pinocchio_calls,
        "controller settle + step ×1000": controller_steps,
        "plant step ×1000": plant_steps,
        "one RK4 stage kernel call ×1000": kernel_calls,
        "the floor: Pinocchio, field, six empty kernels ×1000": floor,
    }
    names = list(calls)
    rows = {
        "loop / its Pinocchio calls (≤ 2.0)": (names[0], names[1]),
        "the floor / its Pinocchio calls": (names[5], names[1]),
        "controller settle + step / the loop": (names[2], names[0]),
        "plant step / the loop": (names[3], names[0]),
    }
    report(rows, calls, number=1, title="sampled two-task loop, SCARA at 1 kHz (µs per 1000 periods)")


def _nothing(*arguments: object) -> None:
    """A kernel that does nothing: what calling one costs (numba's dispatch of its arguments)."""


if __name__ == "__main__":
    main()
    loop_row()
