"""Fields of every kind on every test robot, shared by the field and controller tests."""

from __future__ import annotations

import numpy as np

from pvfc.fields import (
    CircleTrajectory,
    FunctionField,
    FunctionTrajectory,
    JointCircleField,
    RegulationField,
    TrajectoryField,
    TwoTaskField,
)


def _smooth_function_field(n: int):
    A = np.random.default_rng(n).normal(size=(n, n)) / n
    b = np.linspace(-0.5, 0.5, n)
    return FunctionField(lambda q: np.tanh(A @ q + b) + 0.2 * np.sin(q))


def _timed_field(n: int):
    w = np.linspace(0.5, 1.5, n)
    trajectory = FunctionTrajectory(
        position_fn=lambda t: 0.3 * np.sin(w * t),
        velocity_fn=lambda t: 0.3 * w * np.cos(w * t),
        acceleration_fn=lambda t: -0.3 * w**2 * np.sin(w * t),
        dimension=n,
    )
    return TrajectoryField(trajectory, gain=2.0)


FIELD_CASES = {
    "scara-two-task": ("scara", lambda n: TwoTaskField()),
    "scara-function-two-task": (
        "scara",
        lambda n: FunctionField(lambda q: np.array([-np.cos(q[0]), 1.0 + 0.5 * np.cos(q[1])])),
    ),
    "scara-circle": ("scara", lambda n: JointCircleField(speed=1.0, normal_gain=2.0)),
    "scara-circle-off-centre": (
        "scara",
        lambda n: JointCircleField(centre=(0.5, -0.3), radius=0.7, speed=-2.0, normal_gain=1.0),
    ),
    "scara-regulation": ("scara", lambda n: RegulationField([1.0, -0.5], gain=2.0, max_speed=1.5)),
    "scara-circle-trajectory": ("scara", lambda n: TrajectoryField(CircleTrajectory(speed=2.0), gain=3.0)),
    "scara-function-timed": (
        "scara",
        lambda n: FunctionField(lambda q, t: np.array([np.cos(t) - q[0], np.sin(2 * t) * q[1] + 1.0])),
    ),
    "panda-circle": (
        "panda",
        lambda n: JointCircleField(
            dimension=n, joints=(1, 3), centre=(0.0, -1.5), radius=0.4, rest=[0.0, 0.0, 1.5, 0.7, 0.0]
        ),
    ),
    "panda-regulation": ("panda", lambda n: RegulationField(np.linspace(-0.5, 0.5, n), gain=1.5)),
    "panda-function": ("panda", _smooth_function_field),
    "panda-timed": ("panda", _timed_field),
    "ur5-regulation": ("ur5", lambda n: RegulationField(np.full(n, 0.3), gain=1.0, max_speed=None)),
    "ur5-function": ("ur5", _smooth_function_field),
    "rrpc-circle-continuous": (
        "rrpc_arm",
        lambda n: JointCircleField(dimension=n, joints=(0, 3), radius=0.5),
    ),
    "rrpc-function": ("rrpc_arm", _smooth_function_field),
}
