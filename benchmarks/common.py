"""What the benchmarks share: the robot they time, its fields, the raw Pinocchio work, and a fair timer.

Every figure is a ratio of two timings taken in the same run. On a shared machine the load changes
while a benchmark runs, so :func:`measure` interleaves the callables it compares (each round times
each of them once) and counts CPU time, not wall time; :func:`report` repeats the whole measurement
:data:`RUNS` times and prints the best ratio and the range over the runs.
"""

from __future__ import annotations

import math
import time
import timeit
from collections.abc import Callable, Mapping

import numpy as np
import pinocchio as pin

import pvfc
from pvfc.fields import JointCircleField

RUNS = 3  # independent repetitions of each measurement: a figure is printed as best (range)
ROUNDS = 15  # interleaved rounds within one measurement
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
#: The C++ PVFC law (Pinocchio + Eigen, regulation field, 7-DoF Panda) as the issue measured it [s].
CPP_LAW = 3.8e-6


def best(fn: Callable[[], object], number: int = 5000) -> float:
    """The best of 7 wall-clock timings of ``number`` calls, per call [s] (bench_robots.py's timer)."""
    return min(timeit.repeat(fn, number=number, repeat=7)) / number


def measure(
    calls: Mapping[str, Callable[[], object]], number: int = 2000, rounds: int = ROUNDS
) -> dict[str, float]:
    """Per-call CPU time of each callable [s], the best of ``rounds`` interleaved rounds."""
    for call in calls.values():  # warm up: compile kernels, fill caches
        call()
    best = dict.fromkeys(calls, math.inf)
    for _ in range(rounds):
        for name, call in calls.items():
            best[name] = min(best[name], timeit.timeit(call, number=number, timer=time.process_time) / number)
    return best


def report(
    rows: Mapping[str, tuple[str, str]],
    calls: Mapping[str, Callable[[], object]],
    *,
    number: int = 2000,
    runs: int = RUNS,
    title: str = "",
) -> dict[str, float]:
    """Print each row's ratio ``calls[a] / calls[b]`` for ``rows[name] = (a, b)``: best and range over ``runs``.

    Also prints the best time of every callable, and returns those [s].
    """
    timings = [measure(calls, number) for _ in range(runs)]
    ratios = {name: [t[a] / t[b] for t in timings] for name, (a, b) in rows.items()}
    width = max(len(name) for name in [*rows, *calls, title])
    print(f"{title:{width}s}  {'best':>8s}  range over {runs} runs")
    for name in calls:
        times = [t[name] * 1e6 for t in timings]
        print(f"{name:{width}s}  {min(times):6.2f} µs  {min(times):.2f}–{max(times):.2f}")
    for name, values in ratios.items():
        print(f"{name:{width}s}  {min(values):7.2f}×  {min(values):.2f}–{max(values):.2f}")
    return {name: min(t[name] for t in timings) for name in calls}


def panda() -> pvfc.Robot:
    """The 7-DoF Panda (fingers locked)."""
    return pvfc.Robot.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)


def panda_circle_field() -> JointCircleField:
    """A joint-space circle on the Panda's joints 2 and 4, the others held."""
    return JointCircleField(
        dimension=7, joints=(1, 3), centre=(0.0, -1.5), radius=0.4, rest=np.array([0.0, 0.0, 1.5, 0.7, 0.0])
    )


def raw_law_work(robot: pvfc.Robot, q: np.ndarray, v: np.ndarray) -> Callable[[], None]:
    """The Pinocchio work any PVFC torque needs: M (crba), C(q, q̇)V (by polarization, two nle) and g."""
    model, data = robot.model, robot.data
    q_pin = robot.to_pinocchio(q)

    def work() -> None:
        pin.crba(model, data, q_pin)
        pin.nonLinearEffects(model, data, q_pin, v)
        pin.nonLinearEffects(model, data, q_pin, v)
        pin.computeGeneralizedGravity(model, data, q_pin)

    return work


def law_calls(robot: pvfc.Robot, q: np.ndarray, v: np.ndarray) -> Callable[[], None]:
    """The Pinocchio calls :meth:`pvfc.control.law.PVFCLaw.torque` makes: crba, the Coriolis matrix and g."""
    model, data = robot.model, robot.model.createData()
    q_pin = robot.to_pinocchio(q)

    def work() -> None:
        pin.crba(model, data, q_pin)
        pin.computeCoriolisMatrix(model, data, q_pin, v)
        pin.computeGeneralizedGravity(model, data, q_pin)

    return work


def function_field_work(
    robot: pvfc.Robot, q: np.ndarray, v: np.ndarray, fn: Callable[[np.ndarray], np.ndarray]
) -> Callable[[], None]:
    """The unavoidable work of a FunctionField torque: :func:`raw_law_work`'s calls and 3 of ``fn``, in one body.

    Called directly, not through :func:`together`, whose loop and lambdas would add Python work of
    their own to the denominator.
    """
    model, data = robot.model, robot.data
    q_pin = robot.to_pinocchio(q)

    def work() -> None:
        pin.crba(model, data, q_pin)
        pin.nonLinearEffects(model, data, q_pin, v)
        pin.nonLinearEffects(model, data, q_pin, v)
        pin.computeGeneralizedGravity(model, data, q_pin)
        fn(q)
        fn(q)
        fn(q)

    return work


def frame_kinematics(robot: pvfc.Robot, frame: str, q: np.ndarray, v: np.ndarray) -> Callable[[], None]:
    """One pass of the kinematics a task-space field needs: the frame's pose, its Jacobian and J̇."""
    model, data = robot.model, robot.model.createData()
    frame_id, q_pin, world = robot.frame_id(frame), robot.to_pinocchio(q), pin.LOCAL_WORLD_ALIGNED

    def work() -> None:
        pin.computeJointJacobiansTimeVariation(model, data, q_pin, v)
        pin.updateFramePlacement(model, data, frame_id)
        pin.getFrameJacobian(model, data, frame_id, world)
        pin.getFrameJacobianTimeVariation(model, data, frame_id, world)

    return work


def together(*calls: Callable[[], object]) -> Callable[[], None]:
    """One callable doing ``calls`` in turn."""

    def work() -> None:
        for call in calls:
            call()

    return work
