"""The batch path, against the single-state path in the same run.

- torque_batch over 1000 Panda states against a loop of torque(), and that ratio as a share of
  its ceiling (issue 24's target ≥ 75 %);
- simulate_batch of 100 two-task runs (2 s, sampled at 1 kHz) against the same runs one by one
  (timed on 10 of them): target ≥ 5× the throughput on one core.

Beside each ratio, its ceiling in the same run: the single-state path's time over the time of the
Pinocchio passes alone that the batch cannot skip (``rneaInParallel`` and ``abaInParallel`` on the
same batch: five RNEA passes a Panda state for the law with gravity compensation; four RNEA and
four ABA a SCARA run a period). No batch built on Pinocchio's algorithms, with zero overhead of
its own, can beat the single-state path by more than that.

Three repeats each; the median ratio and its range.

    python benchmarks/bench_batch.py
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
from common import panda, panda_circle_field

import pvfc
from pvfc.control.batch import THREADS, _pools
from pvfc.fields import TwoTaskField
from pvfc.simulation import simulate, simulate_batch

STATES = 1000


def pinocchio_passes(
    robot: pvfc.Robot, Q: np.ndarray, V: np.ndarray, rnea: int, aba: int, repeat: int = 1
) -> float:
    """CPU time [s] of ``rnea`` rneaInParallel and ``aba`` abaInParallel passes over the rows of Q, V.

    The mean over ``repeat`` repetitions.
    """
    pool, weightless = _pools(robot.model)
    Q_pin, velocity = np.asfortranarray(robot.to_pinocchio_batch(Q)), V.T
    started = time.process_time()
    for _ in range(repeat):
        for _ in range(rnea):
            pin.rneaInParallel(THREADS, weightless, Q_pin, velocity, velocity)
        for _ in range(aba):
            pin.abaInParallel(THREADS, pool, Q_pin, velocity, velocity)
    return (time.process_time() - started) / repeat


def main() -> None:
    robot = panda()
    controller = pvfc.PVFC(robot, panda_circle_field(), energy=50.0, gamma=1.0, speed_gain=0.5)
    rng = np.random.default_rng(0)
    Q = np.array([robot.random_configuration(rng) for _ in range(STATES)])
    V, F = rng.normal(size=(STATES, 7)), rng.normal(size=STATES)
    controller.torque_batch(Q, V, F)  # builds the model pool once
    controller.torque(Q[0], V[0], F[0])  # and compiles (or loads) the law's kernel once
    ratios, ceilings, batch_times, loop_times, pass_times = [], [], [], [], []
    for _ in range(3):  # CPU time, as below
        started = time.process_time()
        controller.torque_batch(Q, V, F, 0.3)
        batch = (time.process_time() - started) / STATES
        started = time.process_time()
        for q, v, vF in zip(Q, V, F, strict=True):
            controller.torque(q, v, vF, 0.3)
        loop = (time.process_time() - started) / STATES
        passes = pinocchio_passes(robot, Q, V, rnea=5, aba=0) / STATES  # M V, M q̇, 2 for w, g
        batch_times.append(batch)
        loop_times.append(loop)
        pass_times.append(passes)
        ratios.append(loop / batch)
        ceilings.append(loop / passes)
    print(f"torque_batch over {STATES} Panda states (JointCircleField, regulation, gravity compensation)")
    print(f"  torque_batch   {min(batch_times) * 1e6:6.2f} µs per state")
    print(f"  torque() loop  {min(loop_times) * 1e6:6.2f} µs per state")
    print(f"  its 5 RNEA passes alone {min(pass_times) * 1e6:6.2f} µs per state")
    print(f"  ratio {np.median(ratios):.1f}× (three runs: {min(ratios):.1f}–{max(ratios):.1f}×)")
    print(
        f"  ceiling, torque() loop / the passes alone: {np.median(ceilings):.1f}× "
        f"(three runs: {min(ceilings):.1f}–{max(ceilings):.1f}×)"
    )
    shares = [
        100.0 * ratio / ceiling for ratio, ceiling in zip(ratios, ceilings, strict=True)
    ]  # each in one run
    print(
        f"  share of the ceiling, ratio / ceiling in the same run: {np.median(shares):.0f} % "
        f"(three runs: {min(shares):.0f}–{max(shares):.0f} %)"
    )
    runs_ratio, run_ceilings, batch_walls, serial_walls = [], [], [], []
    scara = pvfc.robots.scara()
    two_task = pvfc.PVFC(scara, TwoTaskField(), energy=20.0, gamma=0.1)
    Q0, V0, F0 = rng.uniform(-3, 3, size=(100, 2)), rng.normal(size=(100, 2)), rng.normal(size=100)
    for _ in range(3):  # CPU time (one thread): another process's load does not count against either
        started = time.process_time()
        simulate_batch(two_task, Q0, V0, 2.0, flywheel_velocities=F0, progress=False)
        batch_wall = time.process_time() - started
        started = time.process_time()
        for q0, v0, vF0 in zip(Q0[:10], V0[:10], F0[:10], strict=True):
            simulate(two_task, q0, v0, 2.0, flywheel_velocity=vF0, mode="sampled", progress=False)
        serial_wall = 10.0 * (time.process_time() - started)
        # every period: M V, M q̇ and w in four RNEA passes (no gravity compensation), RK4's four ABA
        passes = 2000 * pinocchio_passes(scara, Q0, V0, rnea=4, aba=4, repeat=200)
        run_ceilings.append(serial_wall / passes)
        batch_walls.append(batch_wall)
        serial_walls.append(serial_wall)
        runs_ratio.append(serial_wall / batch_wall)
    print("simulate_batch of 100 two-task runs (2 s each, sampled 1 kHz), one thread")
    print(f"  batch {min(batch_walls):.2f} s ({200 / min(batch_walls):.0f}× real time over the 100 runs)")
    print(
        f"  serial {min(serial_walls) / 100:.3f} s a run ({2.0 / (min(serial_walls) / 100):.0f}× real time)"
    )
    print(
        f"  throughput ratio {np.median(runs_ratio):.1f}× (three runs: {min(runs_ratio):.1f}–{max(runs_ratio):.1f}×; "
        f"best against best {min(serial_walls) / min(batch_walls):.1f}×)"
    )
    print(
        f"  ceiling, serial / the Pinocchio passes alone: {np.median(run_ceilings):.1f}× "
        f"(three runs: {min(run_ceilings):.1f}–{max(run_ceilings):.1f}×)"
    )


if __name__ == "__main__":
    main()
