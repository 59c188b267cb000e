"""Simulated seconds per second of CPU time: two-task (both modes, both flywheel updates) and the Panda.

Target: the sampled two-task run at 1 kHz (SCARA, Pinocchio plant, simulated in-process) ≥ 50× real
time. Each run is timed RUNS times in this one process (CPU time, so another process's load does not
count against it); printed as best and range.

    python benchmarks/bench_simulation.py
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from common import RUNS, panda, panda_circle_field

import pvfc
from pvfc.experiments.two_task import two_task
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


if __name__ == "__main__":
    main()
