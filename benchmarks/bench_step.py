"""Cost of one fixed-rate PVFC step on the 7-DoF Panda, and the highest control rate it sustains.

One step of a real loop: settle the held torque against the measured q (the energy-consistent
update pays its work), compute the law at the measured (q, q̇), return τ. Measured against the raw
Pinocchio calls the law needs (crba, computeCoriolisMatrix, computeGeneralizedGravity) plus the
field's value and rate, in the same run; the plain explicit update is timed beside it.

    python benchmarks/bench_step.py
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from common import best, panda, panda_circle_field

import pvfc


def main() -> None:
    robot = panda()
    field = panda_circle_field()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = 0.3 * rng.normal(size=7)
    dt = 1e-3
    model, data = robot.model, robot.data

    def raw():
        field.value(q, 0.0)
        field.rate(q, v, 0.0)
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)

    t_raw = best(raw)
    print(
        f"{'fixed-rate step (Panda, gravity compensation)':48s} {'[us]':>8s} {'ratio':>6s} {'max rate [kHz]':>15s}"
    )
    print(f"{'raw Pinocchio calls + field':48s} {t_raw * 1e6:8.2f} {1.0:6.2f} {1e-3 / t_raw:15.1f}")
    for update in ("energy-consistent", "explicit"):
        controller = pvfc.PVFC(
            robot, field, energy=50.0, gamma=1.0, flywheel_update=update, flywheel_velocity=5.0
        )
        q_next = q + dt * v  # the loop measures a new q each sample

        def step(controller=controller, q_next=q_next):
            controller.step(q, v, dt)
            controller.settle(q_next)

        t_step = best(step)
        print(f"{'PVFC.step, ' + update:48s} {t_step * 1e6:8.2f} {t_step / t_raw:6.2f} {1e-3 / t_step:15.1f}")
    print("max rate: 1 / (step time), the controller alone on one core (no I/O, no plant)")


if __name__ == "__main__":
    main()
