"""The reach bound: no configuration takes a frame out of it, and a task-space contour beyond it is warned of."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
from pvfc.fields import CircleContour, TaskSpaceField
from pvfc.model.reach import reach

FRAMES = {"panda": "panda_hand", "ur5": "tool0", "rrpc_arm": None, "scara": None}  # None: the last frame


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_no_configuration_takes_the_frame_out_of_its_reach(name, rng):
    """Independent check: the frame's distance from the first joint at 2000 random configurations ≤ the bound.

    The rrpc arm has a prismatic joint (its travel counts); the bound is also approached
    (within 30 %) by the farthest sample: not so loose that it would never warn.
    """
    robot = load_robot(name)
    model, data = robot.model, robot.model.createData()
    frame = model.nframes - 1 if FRAMES[name] is None else robot.frame_id(FRAMES[name])
    centre, radius = reach(model, frame)
    farthest = 0.0
    for _ in range(2000):
        pin.framesForwardKinematics(model, data, robot.to_pinocchio(robot.random_configuration(rng)))
        farthest = max(farthest, float(np.linalg.norm(data.oMf[frame].translation - centre)))
    assert farthest <= radius * (1 + 1e-12)
    assert farthest >= 0.7 * radius


def test_a_contour_out_of_reach_is_warned_of_and_one_within_is_not():
    robot = load_robot("panda")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        TaskSpaceField(robot, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1))  # the shipped circle
    with pytest.warns(
        pvfc.errors.ReachWarning, match=r"is 1.501 m from the first moving joint of 'panda'.*0.986 m"
    ):
        TaskSpaceField(robot, "panda_hand", CircleContour([1.4, 0.0, 0.4], 0.1))


def test_a_contour_of_your_own_without_points_is_not_checked_and_still_works():
    """points() is for drawing: a contour that leaves it out made TaskSpaceField raise a bare NotImplementedError."""
    from pvfc.fields import CartesianContour

    class Line(CartesianContour):
        def velocity_and_jacobian(self, x):
            return np.array([0.1, 0.0, -(x[2] - 0.4)]), np.diag([0.0, 0.0, -1.0])

        def error(self, x):
            return abs(float(x[2]) - 0.4)

        def speed_along(self, x, x_dot):
            return float(x_dot[0])

    robot = load_robot("panda")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        field = TaskSpaceField(robot, "panda_hand", Line())
    q = np.array([0.0, 0.4, 0.0, -1.5, 0.0, 1.5, 0.7])
    assert np.all(np.isfinite(field.value(q)))
