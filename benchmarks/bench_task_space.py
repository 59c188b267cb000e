"""PVFC step with a task-space field on the 7-DoF Panda, against the raw Pinocchio calls it needs.

The raw calls: crba, computeCoriolisMatrix, computeGeneralizedGravity for the law, and for the field
computeJointJacobiansTimeVariation + frame placement + the frame Jacobian and its time variation
(value and rate each need the kinematics once). Reports the best-of-repeats time and the ratio.

    python benchmarks/bench_task_space.py
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from common import best

import pvfc
from pvfc.experiments.task_circle import ARMS
from pvfc.fields import CircleContour, TaskSpaceField


def main() -> None:
    setting = ARMS["panda"]
    robot = pvfc.Robot.from_example_robot_data("panda", locked_joints=list(setting.locked_joints))
    q = np.array(setting.ready)
    v = 0.2 * np.random.default_rng(0).normal(size=7)
    frame_id = robot.model.getFrameId(setting.frame)
    x = robot.frame_position(q, setting.frame)
    model, data = robot.model, robot.data
    rotation = np.eye(3)
    print(f"{'PVFC.step with TaskSpaceField (Panda)':44s} {'[us]':>8s} {'raw [us]':>9s} {'ratio':>6s}")
    for hold in (False, True):
        field = TaskSpaceField(
            robot,
            setting.frame,
            CircleContour(x - [0.1, 0, 0], 0.1),
            orientation=rotation if hold else None,
            posture=q,
        )
        controller = pvfc.PVFC(robot, field, energy=2.0, gamma=2.5, flywheel_velocity=1.0)

        def raw():
            for _ in range(2):  # value and rate each need the kinematics
                pin.computeJointJacobiansTimeVariation(model, data, q, v)
                pin.updateFramePlacement(model, data, frame_id)
                pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
            pin.getFrameJacobianTimeVariation(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
            pin.crba(model, data, q)
            pin.computeCoriolisMatrix(model, data, q, v)
            pin.computeGeneralizedGravity(model, data, q)

        def step(controller=controller):
            controller.step(q, v, 1e-3)
            controller.settle(q + 1e-3 * v)

        t_step, t_raw = best(step, 3000), best(raw, 3000)
        name = "orientation held (6-row task)" if hold else "orientation free (3-row task)"
        print(f"{name:44s} {t_step * 1e6:8.2f} {t_raw * 1e6:9.2f} {t_step / t_raw:6.2f}")


if __name__ == "__main__":
    main()
