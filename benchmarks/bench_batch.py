"""The batch path: torque_batch over 1000 Panda states against a loop of torque(), in the same run.

Target: ≥ 5× less time per state. Best of three repeats each, with the spread of the ratio.

    python benchmarks/bench_batch.py
"""

from __future__ import annotations

import time

import numpy as np

import pvfc
from common import panda, panda_circle_field

STATES = 1000


def main() -> None:
    robot = panda()
    controller = pvfc.PVFC(robot, panda_circle_field(), energy=50.0, gamma=1.0, speed_gain=0.5)
    rng = np.random.default_rng(0)
    Q = np.array([robot.random_configuration(rng) for _ in range(STATES)])
    V, F = rng.normal(size=(STATES, 7)), rng.normal(size=STATES)
    controller.torque_batch(Q, V, F)  # builds the model pool once
    ratios, batch_times, loop_times = [], [], []
    for _ in range(3):
        started = time.perf_counter()
        controller.torque_batch(Q, V, F, 0.3)
        batch = (time.perf_counter() - started) / STATES
        started = time.perf_counter()
        for q, v, vF in zip(Q, V, F, strict=True):
            controller.torque(q, v, vF, 0.3)
        loop = (time.perf_counter() - started) / STATES
        batch_times.append(batch)
        loop_times.append(loop)
        ratios.append(loop / batch)
    print(f"torque_batch over {STATES} Panda states (JointCircleField, regulation, gravity compensation)")
    print(f"  torque_batch   {min(batch_times) * 1e6:6.2f} µs per state")
    print(f"  torque() loop  {min(loop_times) * 1e6:6.2f} µs per state")
    print(f"  ratio {np.median(ratios):.1f}× (three runs: {min(ratios):.1f}–{max(ratios):.1f}×)")


if __name__ == "__main__":
    main()
