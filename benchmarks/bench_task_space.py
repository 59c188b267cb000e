"""PVFC with a task-space field on the 7-DoF Panda, against the raw Pinocchio work it needs, in the same run.

The raw work: the law's (crba, C(q, q̇)V by two nonLinearEffects, gravity: common.raw_law_work)
and the field's one pass of kinematics (computeJointJacobiansTimeVariation, the frame's placement,
its Jacobian and J̇: common.frame_kinematics). Rows, with the hand's orientation free (a 3-row task)
and held (6 rows):

- torque() / the raw work (target ≤ 3);
- the field's value_and_rate() / the kinematics it uses;
- step() / torque() at the same state;
- torque() with the orientation held, speed regulation and the URDF's torque limits / the
  Pinocchio calls it makes (crba, the Coriolis matrix, gravity: common.law_calls; the kinematics,
  the frame's Jacobian and its rate: common.frame_kinematics) (issue 24's target ≤ 3.0).

    python benchmarks/bench_task_space.py
"""

from __future__ import annotations

import numpy as np
from common import frame_kinematics, law_calls, raw_law_work, report, together

import pvfc
from pvfc.experiments.task_circle import ARMS
from pvfc.fields import CircleContour, TaskSpaceField


def main() -> None:
    setting = ARMS["panda"]
    robot = pvfc.Robot.from_example_robot_data("panda", locked_joints=list(setting.locked_joints))
    q = np.array(setting.ready)
    v = 0.2 * np.random.default_rng(0).normal(size=7)
    hand = robot.frame_pose(q, setting.frame)
    kinematics = frame_kinematics(robot, setting.frame, q, v)
    calls = {
        "raw: law + kinematics": together(raw_law_work(robot, q, v), kinematics),
        "kinematics": kinematics,
        "its Pinocchio calls: law + kinematics": together(law_calls(robot, q, v), kinematics),
    }
    rows = {}
    for task, orientation in (("orientation free", None), ("orientation held", hand.rotation)):
        field = TaskSpaceField(
            robot,
            setting.frame,
            CircleContour(hand.translation - [0.1, 0, 0], 0.1),
            orientation=orientation,
            posture=q,
        )
        controller = pvfc.PVFC(robot, field, energy=2.0, gamma=2.5, flywheel_velocity=1.0)
        calls[f"{task}: torque()"] = lambda controller=controller: controller.torque(q, v, 1.0)
        calls[f"{task}: step()"] = lambda controller=controller: controller.step(q, v, 1e-3)
        calls[f"{task}: value_and_rate()"] = lambda field=field: field.value_and_rate(q, v)
        rows[f"{task}: torque() / raw"] = (f"{task}: torque()", "raw: law + kinematics")
        rows[f"{task}: value_and_rate() / kinematics"] = (f"{task}: value_and_rate()", "kinematics")
        rows[f"{task}: step() / torque()"] = (f"{task}: step()", f"{task}: torque()")
    limited = pvfc.PVFC(
        robot,
        TaskSpaceField(
            robot,
            setting.frame,
            CircleContour(hand.translation - [0.1, 0, 0], 0.1),
            orientation=hand.rotation,
            posture=q,
        ),
        energy=2.0,
        gamma=2.5,
        speed_gain=0.5,
        torque_limit="urdf",
        flywheel_velocity=1.0,
    )
    calls["held, regulated, URDF limits: torque()"] = lambda: limited.torque(q, v, 1.0)
    rows["held, regulated, URDF limits: torque() / its Pinocchio calls"] = (
        "held, regulated, URDF limits: torque()",
        "its Pinocchio calls: law + kinematics",
    )
    report(rows, calls, number=1000, title="task-space field on the Panda (panda_hand on a circle)")


if __name__ == "__main__":
    main()
