"""The issue-13 ratios in instructions executed, counted by valgrind's callgrind: the same to 1–3% every run.

Timings on a shared machine swing by 1.5× from minute to minute; the instructions a call executes
do not. Each callable runs in a child process under callgrind twice, with K calls and with none
(after a warm-up call in both), and its cost is the difference over K: interpreter start, imports
and numba's cache load cancel. Instructions are not time (Python's code runs at fewer
instructions per cycle than Pinocchio's C++, so a wall-clock ratio of Python-heavy work over
C++-heavy work comes out a few per cent higher), but they are what a change to the code changes,
and a ratio of them moves by 1–3% from run to run (memory layout, the collector's timing).

- FunctionField ``torque()`` / its unavoidable work (bench_torque.py's definition); target ≤ 2.0.
- ``step()`` / ``torque()`` on the Panda (bench_step.py's); target ≤ 1.2.
- ``torque_batch`` over 1000 states / a loop of ``torque()``, and its ceiling, the five RNEA passes
  alone (bench_batch.py's); target ≥ 5.
- a sample of the sampled two-task run (SCARA at 1 kHz, the whole loop: controller, plant,
  record), in instructions.

Needs valgrind (about ten minutes on two cores; skipped without it).

    python benchmarks/bench_instructions.py
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CALLS = {  # callable → how many calls the counted run makes (the other makes none)
    "FunctionField torque()": 10000,
    "FunctionField unavoidable work": 10000,
    "step()": 10000,
    "torque()": 10000,
    "torque_batch, 1000 states": 10,
    "torque() loop, 1000 states": 10,
    "5 RNEA passes, 1000 states": 10,
    "two-task sample": 2000,
}


def callables() -> dict[str, Callable[[], object]]:
    """What CALLS names, built as bench_torque.py, bench_step.py and bench_batch.py build them."""
    import pinocchio as pin
    from common import function_field_work, panda, panda_circle_field

    import pvfc
    from pvfc.control.batch import THREADS, _pools
    from pvfc.fields import FunctionField

    def user_function(q: np.ndarray) -> np.ndarray:
        return np.tanh(q[::-1] - q)

    robot = panda()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.normal(size=7)
    slow = 0.3 * v  # bench_step.py's velocity
    function_law = pvfc.PVFC(robot, FunctionField(user_function), energy=50.0, gamma=1.0)
    circle = panda_circle_field()
    circle_law = pvfc.PVFC(robot, circle, energy=50.0, gamma=1.0)
    stepper = pvfc.PVFC(robot, circle, energy=50.0, gamma=1.0, flywheel_velocity=5.0)
    batch_law = pvfc.PVFC(robot, circle, energy=50.0, gamma=1.0, speed_gain=0.5)
    Q = np.array([robot.random_configuration(rng) for _ in range(1000)])
    V, F = rng.normal(size=(1000, 7)), rng.normal(size=1000)
    _, weightless = _pools(robot.model)
    Q_pin = np.asfortranarray(robot.to_pinocchio_batch(Q))

    def passes() -> None:
        for _ in range(5):
            pin.rneaInParallel(THREADS, weightless, Q_pin, V.T, V.T)

    def loop() -> None:
        for q_row, v_row, f_row in zip(Q, V, F, strict=True):
            batch_law.torque(q_row, v_row, f_row, 0.3)

    return {
        "FunctionField torque()": lambda: function_law.torque(q, v, 0.3, 0.0),
        "FunctionField unavoidable work": function_field_work(robot, q, v, user_function),
        "step()": lambda: stepper.step(q, slow, 1e-3),
        "torque()": lambda: circle_law.torque(q, slow, 5.0, 0.0),
        "torque_batch, 1000 states": lambda: batch_law.torque_batch(Q, V, F, 0.3),
        "torque() loop, 1000 states": loop,
        "5 RNEA passes, 1000 states": passes,
    }


def child(name: str, count: int) -> None:
    """Run ``name`` once to warm up, then ``count`` times; the two-task sample: one run of 200 + ``count`` samples.

    The two-task run's fixed costs (set-up, the record's assembly per recorded sample) are in
    both runs or scale with the samples: the difference over ``count`` is a sample's share.
    """
    sys.path.insert(0, str(HERE))
    if name == "all":  # the warm-up: every kernel compiled (or loaded) once
        for call in callables().values():
            call()
        name = "two-task sample"
    if name == "two-task sample":
        from pvfc.experiments.two_task import two_task

        two_task(duration=0.05, mode="sampled", progress=False)
        two_task(duration=0.2 + count * 1e-3, mode="sampled", progress=False)
        return
    call = callables()[name]
    call()
    for _ in range(count):
        call()


def instructions(name: str, count: int, valgrind: str) -> int:
    """Instructions a child process running ``name`` ``count`` times executes, by callgrind."""
    # no BLAS threads spinning, one hash seed: what would make two runs of the same code differ
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
    result = subprocess.run(
        [valgrind, "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, __file__]
        + ["--child", name, str(count)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    match = re.search(r"Collected : (\d+)", result.stderr)
    if result.returncode != 0 or match is None:
        raise RuntimeError(
            f"the {name!r} child under callgrind exited {result.returncode}:\n{result.stderr[-2000:]}"
        )
    return int(match.group(1))


def main() -> None:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        print("bench_instructions.py needs valgrind (apt-get install valgrind): skipped")
        return
    # numba caches kernels per CPU, and valgrind's emulated CPU is another one: one run per
    # callable first compiles (or loads) its kernels for it, so the counted runs only load them
    with ThreadPoolExecutor(max_workers=2) as pool:
        instructions("all", 0, valgrind)
        jobs = {
            (name, k): pool.submit(instructions, name, k, valgrind)
            for name in CALLS
            for k in (0, CALLS[name])
        }
        per_call = {
            name: (jobs[name, CALLS[name]].result() - jobs[name, 0].result()) / CALLS[name] for name in CALLS
        }
    print("instructions per call (callgrind; the difference of a run with K calls and one with none)")
    for name, value in per_call.items():
        print(f"  {name:32s} {value / 1e3:10.1f} k")
    ratios = {
        "FunctionField torque() / unavoidable work (≤ 2.0)": per_call["FunctionField torque()"]
        / per_call["FunctionField unavoidable work"],
        "step() / torque() (≤ 1.2)": per_call["step()"] / per_call["torque()"],
        "torque() loop / torque_batch (≥ 5)": per_call["torque() loop, 1000 states"]
        / per_call["torque_batch, 1000 states"],
        "  its ceiling, torque() loop / the 5 RNEA passes": per_call["torque() loop, 1000 states"]
        / per_call["5 RNEA passes, 1000 states"],
    }
    for name, value in ratios.items():
        print(f"{name:52s} {value:6.2f}×")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2], int(sys.argv[3]))
    else:
        main()
