"""Cost of one PVFC torque() call on the 7-DoF Panda, against the unavoidable work in the same run.

The unavoidable work is what the law cannot skip: Pinocchio's crba (M), computeCoriolisMatrix (C),
computeGeneralizedGravity (g, for gravity compensation) and the field's own value and rate.
Reports the best-of-repeats time per call and the ratio; target ratio ≤ 3.

    python benchmarks/bench_torque.py
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from common import best, panda, panda_circle_field

import pvfc
from pvfc.fields import FunctionField


def main() -> None:
    robot = panda()
    fields = {
        "analytic JointCircleField": panda_circle_field(),
        "FunctionField (central difference)": FunctionField(lambda q: np.tanh(q[::-1] - q)),
    }
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.normal(size=7)
    model, data = robot.model, robot.data
    print(f"{'field':38s} {'torque() [us]':>14s} {'raw calls [us]':>15s} {'ratio':>6s}")
    for name, field in fields.items():
        controller = pvfc.PVFC(robot, field, energy=50.0, gamma=1.0)  # gravity compensation on

        def raw(field=field):
            field.value(q, 0.0)
            field.rate(q, v, 0.0)
            pin.crba(model, data, q)
            pin.computeCoriolisMatrix(model, data, q, v)
            pin.computeGeneralizedGravity(model, data, q)

        t_torque = best(lambda controller=controller: controller.torque(q, v, 0.3, 0.0))
        t_raw = best(raw)
        print(f"{name:38s} {t_torque * 1e6:14.2f} {t_raw * 1e6:15.2f} {t_torque / t_raw:6.2f}")


if __name__ == "__main__":
    main()
