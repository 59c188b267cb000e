"""One fixed-rate PVFC step on the 7-DoF Panda against torque() at the same state, and the rate it sustains.

A step of a real loop: settle the held torque against the measured q (the energy-consistent update
pays its work), compute the law at the measured (q, q̇), hold τ. Here each step measures the same
state, so every step settles one sample. Target: step() / torque() ≤ 1.2. Measured in the same run
for both flywheel updates, with the joint-space circle field and gravity compensation.

    python benchmarks/bench_step.py
"""

from __future__ import annotations

import numpy as np
from common import panda, panda_circle_field, report

import pvfc


def main() -> None:
    robot = panda()
    field = panda_circle_field()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = 0.3 * rng.normal(size=7)
    dt = 1e-3
    torque_law = pvfc.PVFC(robot, field, energy=50.0, gamma=1.0)
    calls = {"torque()": lambda: torque_law.torque(q, v, 5.0, 0.0)}
    rows = {}
    for update in ("energy-consistent", "explicit"):
        controller = pvfc.PVFC(
            robot, field, energy=50.0, gamma=1.0, flywheel_update=update, flywheel_velocity=5.0
        )
        calls[f"step(), {update}"] = lambda controller=controller: controller.step(q, v, dt)
        rows[f"step() / torque(), {update}"] = (f"step(), {update}", "torque()")
    times = report(rows, calls, title="fixed-rate step (Panda, gravity compensation)")
    step = times["step(), energy-consistent"]
    print(
        f"highest rate the energy-consistent step sustains (the controller alone, one core): {1e-3 / step:.0f} kHz"
    )


if __name__ == "__main__":
    main()
