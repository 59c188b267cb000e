"""A wall-time limit stops the simulation loops between their steps, and changes nothing else."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.errors import InvalidParameterError, TimeLimitError
from pvfc.fields import TwoTaskField
from pvfc.simulation import simulate, simulate_batch
from pvfc.simulation.sampling import CHECK_PERIODS
from pvfc.time_limit import current_deadline, time_limit


@pytest.fixture(scope="module")
def controller():
    return pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0, gamma=1.0)


def run(controller, duration, mode="sampled"):
    return simulate(
        controller, [0.5, 0.0], [0.0, 0.0], duration, flywheel_velocity=1.0, mode=mode, progress=False
    )


@pytest.mark.parametrize(("mode", "where"), [("sampled", "sampled run"), ("adaptive", "adaptive run")])
def test_a_run_past_its_limit_stops_soon_after_with_the_error_that_says_so(controller, mode, where):
    run(controller, 0.01, mode)  # compiled and warm: the limit measures the run alone
    started = time.monotonic()
    with pytest.raises(
        TimeLimitError, match=rf"ran past its time limit of 0.2 s \(at t = .* s of a 3600 s {where}\)"
    ):
        with time_limit(0.2):
            run(controller, 3600.0, mode)  # an hour of simulated time: minutes of computing
    assert time.monotonic() - started < 0.2 + 2.0  # a check every few hundred periods, or every rhs
    assert current_deadline() is None  # the limit ends with its block


def test_the_batch_stops_too(controller):
    with pytest.raises(TimeLimitError, match="sampled run"), time_limit(0.1):
        simulate_batch(
            controller, np.zeros((4, 2)), np.zeros((4, 2)), 3600.0, flywheel_velocities=1.0, progress=False
        )


def test_a_run_within_its_limit_is_the_run_without_one_bit_for_bit(controller):
    duration = 3 * CHECK_PERIODS / 1000.0 + 0.0123  # several looks at the clock, and a part-chunk
    free = run(controller, duration)
    with time_limit(600.0):
        limited = run(controller, duration)
    for name in ("t", "q", "v", "tau", "energy", "control_work", "flywheel_velocity"):
        np.testing.assert_array_equal(getattr(limited, name), getattr(free, name))
    assert limited.meta["energy_report"] == free.meta["energy_report"]


def test_nested_limits_keep_the_earlier_deadline():
    with time_limit(10.0):
        outer = current_deadline()
        with time_limit(1000.0):
            assert current_deadline() == outer
        with time_limit(1.0):
            inner = current_deadline()
            assert inner is not None and outer is not None and inner.end < outer.end and inner.seconds == 1.0
        assert current_deadline() == outer


@pytest.mark.parametrize("seconds", [0.0, -1.0, math.nan, math.inf, "10", True])
def test_a_limit_that_is_not_a_positive_number_of_seconds_is_refused(seconds):
    with pytest.raises(
        InvalidParameterError, match=r"time limit = .*; expected a finite number of seconds > 0"
    ):
        with time_limit(seconds):
            pass
