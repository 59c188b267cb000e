"""The sampled loops' one clock and one stepping core (pvfc.simulation.sampling).

``schedule`` says which samples a run records; ``run_periods`` is the zero-order hold's order
(settle and hold → record → step the plant; the last sample settled and recorded without a step).
``simulate`` and ``simulate_batch`` both run on it: with the core marked (every call it makes
logged), both make the same calls, in the same order, for the same run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import load_robot
from tqdm import tqdm

import pvfc
from pvfc.fields import TwoTaskField
from pvfc.simulation import sampling, simulate, simulate_batch
from pvfc.simulation.sampling import run_periods, schedule


class Logged:
    """A SampledLoop that only writes down what it is asked to do."""

    def __init__(self):
        self.calls = []

    def hold(self, k, t, recorded):
        self.calls.append(("hold", k, t, recorded))

    def final(self, t):
        self.calls.append(("final", t))

    def record(self, t):
        self.calls.append(("record", t))

    def advance(self, k, t):
        self.calls.append(("advance", k, t))


class Marked:
    """A SampledLoop's steps, each written down before the loop's own runs (the mark)."""

    def __init__(self, loop, log):
        self.loop, self.log = loop, log

    def __getattr__(self, name):
        method = getattr(self.loop, name)
        return lambda *args: (self.log.append((name, *args)), method(*args))


@pytest.mark.parametrize(
    ("duration", "control_rate", "output_rate", "steps", "every"),
    [
        (1.0, 1000.0, 100.0, 1000, 10),
        (0.505, 1000.0, 100.0, 505, 10),  # the end off the output grid
        (0.01, 1000.0, 300.0, 10, 3),  # an output rate rounded to a divisor of the control rate
        (0.05, 1000.0, 1e-310, 50, 51),  # below one sample a run: the first and the last
        (0.003, 1000.0, 1e6, 3, 1),  # above the control rate: every sample
    ],
)
def test_the_clock_and_the_core_record_what_schedule_says(duration, control_rate, output_rate, steps, every):
    clock = schedule(duration, control_rate, output_rate)
    assert (clock.steps, clock.every) == (steps, every)
    loop = Logged()
    with tqdm(disable=True) as bar:
        run_periods(loop, clock, bar)
    recorded = [call[1] for call in loop.calls if call[0] == "record"]
    expected = [k / control_rate for k in range(0, steps, every)] + [steps / control_rate]
    assert recorded == expected
    assert clock.samples == len(recorded)
    assert math.isclose(recorded[-1], duration, rel_tol=1e-12)


def test_the_core_holds_records_then_steps_each_period_and_ends_on_the_last_sample():
    loop = Logged()
    with tqdm(disable=True) as bar:
        run_periods(loop, schedule(0.004, 1000.0, 500.0), bar)
    assert loop.calls == [
        ("hold", 0, 0.0, True), ("record", 0.0), ("advance", 0, 0.0),
        ("hold", 1, 0.001, False), ("advance", 1, 0.001),
        ("hold", 2, 0.002, True), ("record", 0.002), ("advance", 2, 0.002),
        ("hold", 3, 0.003, False), ("advance", 3, 0.003),
        ("final", 0.004), ("record", 0.004),
    ]  # fmt: skip


def test_simulate_and_simulate_batch_run_on_the_one_core(monkeypatch):
    """The core marked: both loops ask it for the same calls, and what they record follows it."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0, gamma=0.1)
    original, logs = sampling.run_periods, []

    def marked(loop, clock, bar):
        log = []
        logs.append(log)
        original(Marked(loop, log), clock, bar)

    monkeypatch.setattr(sampling, "run_periods", marked)
    options = dict(output_rate=200.0, progress=False)
    single = simulate(
        controller, [0.3, 0.1], [1.0, 0.0], 0.0123, flywheel_velocity=1.0, mode="sampled", **options
    )
    (batch,) = simulate_batch(
        controller, [[0.3, 0.1]], [[1.0, 0.0]], 0.0123, flywheel_velocities=1.0, **options
    )
    assert len(logs) == 2 and logs[0] == logs[1]
    assert [call[0] for call in logs[0]].count("advance") == 12
    assert len(single.t) == len(batch.t) == [call[0] for call in logs[0]].count("record") == 4
    np.testing.assert_array_equal(single.t, [0.0, 0.005, 0.01, 0.012])
    np.testing.assert_array_equal(batch.t, single.t)
