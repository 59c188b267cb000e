"""One PVFC torque() on the 7-DoF Panda against the work it cannot skip, measured in the same run.

- FunctionField: torque() / its unavoidable work, the raw Pinocchio calls (crba, 2 × nonLinearEffects,
  gravity: see common.raw_law_work) plus 3 raw evaluations of the user's function (V at q and at
  q ± hq̇ for the central difference). Target ≤ 2.0.
- JointCircleField (analytic): torque() / the same Pinocchio calls plus the field's own value_and_rate.
- RegulationField: torque() / the Pinocchio calls plus the field, and beside it the C++ law (Pinocchio
  and Eigen, the same controller) the issue measured, 3.8 µs, on its machine: a reference point.

Gravity compensation is on (the Panda's default). ``PVFC_JIT=0`` times the interpreted kernels.

    python benchmarks/bench_torque.py
"""

from __future__ import annotations

import numpy as np
from common import (
    CPP_LAW,
    function_field_work,
    measure,
    panda,
    panda_circle_field,
    raw_law_work,
    report,
    together,
)

import pvfc
from pvfc.fields import FunctionField, RegulationField


def user_function(q: np.ndarray) -> np.ndarray:
    return np.tanh(q[::-1] - q)


def main() -> None:
    robot = panda()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.normal(size=7)
    raw = raw_law_work(robot, q, v)
    fields = {
        "FunctionField": FunctionField(user_function),
        "JointCircleField": panda_circle_field(),
        "RegulationField": RegulationField(robot.random_configuration(rng), gain=2.0, max_speed=1.0),
    }
    calls = {}
    for name, field in fields.items():
        controller = pvfc.PVFC(robot, field, energy=50.0, gamma=1.0)
        calls[f"{name}: torque()"] = lambda controller=controller: controller.torque(q, v, 0.3, 0.0)
        if isinstance(field, FunctionField):  # the Pinocchio calls and 3 of the function, in one body
            calls[f"{name}: unavoidable work"] = function_field_work(robot, q, v, user_function)
        else:
            own = lambda field=field: field.value_and_rate(q, v, 0.0)  # noqa: E731
            calls[f"{name}: unavoidable work"] = together(raw, own)
    rows = {f"{name}: ratio": (f"{name}: torque()", f"{name}: unavoidable work") for name in fields}
    report(rows, calls, title="torque() on the Panda")
    regulation = measure({"": calls["RegulationField: torque()"]})[""]
    print(
        f"RegulationField torque() / the C++ law the issue measured ({CPP_LAW * 1e6:.1f} µs, on its "
        f"machine): {regulation / CPP_LAW:.2f}×"
    )


if __name__ == "__main__":
    main()
