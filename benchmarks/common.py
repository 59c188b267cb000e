"""What the benchmarks share: the robot they time, its joint-space field, and a best-of-repeats timer."""

from __future__ import annotations

import timeit
from collections.abc import Callable

import numpy as np

import pvfc
from pvfc.fields import JointCircleField

REPEAT = 7
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def best(fn: Callable[[], object], number: int = 5000) -> float:
    """The best of REPEAT timings of ``number`` calls, per call [s]."""
    return min(timeit.repeat(fn, number=number, repeat=REPEAT)) / number


def panda() -> pvfc.Robot:
    """The 7-DoF Panda (fingers locked)."""
    return pvfc.Robot.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)


def panda_circle_field() -> JointCircleField:
    """A joint-space circle on the Panda's joints 2 and 4, the others held."""
    return JointCircleField(
        dimension=7, joints=(1, 3), centre=(0.0, -1.5), radius=0.4, rest=np.array([0.0, 0.0, 1.5, 0.7, 0.0])
    )
