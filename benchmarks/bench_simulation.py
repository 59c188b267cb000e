"""Simulated seconds per wall second: two-task (both modes) and the 7-DoF Panda arm.

Target: ≥ 20× real time in sampled mode at 1 kHz on the SCARA. Each figure is the best of three
runs, measured in this one process, so the ratios between them are meaningful on a noisy machine.

    python benchmarks/bench_simulation.py
"""

from __future__ import annotations

import time

import numpy as np
from common import panda, panda_circle_field

import pvfc
from pvfc.experiments.two_task import two_task
from pvfc.simulation import simulate


def best_of(runs: int, fn) -> float:
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return min(times)


def main() -> None:
    duration = 10.0
    rows = []
    runs = {
        "SCARA two-task, adaptive": dict(mode="adaptive"),
        "SCARA two-task, sampled 1 kHz": dict(mode="sampled"),
        "SCARA two-task, sampled 1 kHz, explicit": dict(mode="sampled", flywheel_update="explicit"),
        "SCARA two-task, sampled 1 kHz, MuJoCo plant": dict(mode="sampled", plant="mujoco"),
    }
    for name, options in runs.items():
        wall = best_of(3, lambda options=options: two_task(duration=duration, progress=False, **options))
        rows.append((name, duration / wall))
    robot = panda()
    field = panda_circle_field()
    q0 = np.array([0.0, 0.4, 0.0, -1.5, 0.0, 1.5, 0.7])
    controller = pvfc.PVFC(robot, field, energy=20.0, gamma=0.5)
    short = 2.0
    for mode in ("adaptive", "sampled"):
        wall = best_of(
            3,
            lambda mode=mode: simulate(
                controller, q0, np.zeros(7), short, flywheel_velocity=1.0, mode=mode, progress=False
            ),
        )
        rows.append((f"Panda 7-DoF circle, {mode}" + (" 1 kHz" if mode == "sampled" else ""), short / wall))
    print(f"{'run':46s} {'simulated s / wall s':>22s}")
    for name, speed in rows:
        print(f"{name:46s} {speed:22.1f}")


if __name__ == "__main__":
    main()
