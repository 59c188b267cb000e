"""A contour run that oscillates or sits at its torque limit is reported as such, not as a contour error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvfc.experiments.section_vi import (
    OSCILLATION_FLOOR,
    ContourRig,
    servo_metrics,
    speed_table,
)
from pvfc.experiments.sweepable import _section_vi_setting, sweepable
from pvfc.robots import scara
from pvfc.simulation import SimulationResult


def _result(error: np.ndarray, tau: np.ndarray, rate: float = 100.0) -> SimulationResult:
    n = len(error)
    t = np.arange(n) / rate
    zeros = np.zeros(n)
    return SimulationResult(
        t=t,
        q=np.zeros((n, 2)),
        v=np.zeros((n, 2)),
        tau=tau,
        tau_e=np.zeros((n, 2)),
        energy=zeros,
        external_work=zeros,
        friction_work=zeros,
        control_work=zeros,
        beta=zeros,
        contour_error=error,
        contouring_speed=np.ones(n),
    )


T = np.arange(1200) / 100.0
SLOW = 0.01 * np.sin(2 * math.pi * 0.32 * T) + 0.004 * np.sin(2 * math.pi * 2.5 * T)  # the lap's harmonics
LIMIT = (200.0, 50.0)


def test_a_limit_cycle_is_found_at_its_frequency_and_its_torque_limit_time_counted():
    error = SLOW + 0.015 * np.sin(2 * math.pi * 27.0 * T)  # 66 % of the variance, as seen
    tau = np.zeros((len(T), 2))
    tau[::4, 1] = 50.0  # every fourth sample at joint 2's limit …
    tau[1::4, 1] = -50.0 * (1 - 1e-12)  # … and every fourth at minus it, to rounding
    tau[2::4, 0] = 199.0  # near the limit is not at it
    m = servo_metrics(_result(error, tau), since=6.0, torque_limit=LIMIT, speed=2.0)
    assert m["oscillation_hz"] == pytest.approx(27.0, abs=0.2)
    assert m["oscillation_rms"] == pytest.approx(0.015 / math.sqrt(2), rel=0.05)
    assert m["torque_limit_fraction"] == pytest.approx(0.5, abs=0.01)


def test_a_steady_run_whose_error_varies_with_the_lap_does_not_oscillate():
    m = servo_metrics(_result(SLOW, np.zeros((len(T), 2))), since=6.0, torque_limit=LIMIT, speed=3.0)
    assert m["oscillation_hz"] == 0.0
    assert m["torque_limit_fraction"] == 0.0
    assert 0.0 <= m["oscillation_rms"] < OSCILLATION_FLOOR


def test_a_near_perfect_run_with_only_rounding_noise_does_not_oscillate():
    noise = 1e-6 * np.random.default_rng(0).standard_normal(len(T))
    m = servo_metrics(_result(noise, np.zeros((len(T), 2))), since=6.0, torque_limit=None)
    assert m["oscillation_hz"] == 0.0  # all of it is in the band, but far below the floor
    assert m["oscillation_rms"] > 0.5e-6


def test_a_fast_lap_moves_the_band_up_so_its_own_harmonics_are_not_an_oscillation():
    lap = 0.02 * np.sin(2 * math.pi * 6.0 * T)  # ω_d = 2π·6 rad/s: the lap itself at 6 Hz
    m = servo_metrics(
        _result(lap, np.zeros((len(T), 2))), since=6.0, torque_limit=None, speed=2 * math.pi * 6
    )
    assert m["oscillation_hz"] == 0.0
    assert (
        servo_metrics(_result(lap, np.zeros((len(T), 2))), since=6.0, torque_limit=None)["oscillation_hz"] > 0
    )


def test_a_window_too_short_for_a_spectrum_gives_zeros_not_nan():
    m = servo_metrics(_result(SLOW[:5], np.zeros((5, 2))), since=0.02, torque_limit=LIMIT)
    assert m == {"torque_limit_fraction": 0.0, "oscillation_hz": 0.0, "oscillation_rms": 0.0}


def test_the_speed_table_shows_the_limit_time_and_the_oscillation():
    m = {"rms_contour_error": 0.01, "max_contour_error": 0.02, "mean_speed": 2.0}
    m_osc = {**m, "torque_limit_fraction": 0.24, "oscillation_hz": 26.8}
    rows = speed_table([("DCCL", 2.0, m_osc), ("PVFC", 2.0, m)], 6.0).splitlines()
    assert rows[1].split()[-2:] == ["24.0%", "26.8"]
    assert rows[2].split()[-2:] == ["0.0%", "0.0"]


def _hardware_dccl(delay: int) -> dict[str, float]:
    """DCCL at 2 rad/s, hardware setting, plant inertia ×0.8, 20 Hz velocity filter, ``delay`` samples."""
    settings = sweepable("contour-speed").complete(
        {
            "setting": "hardware",
            "desired_speed": 2.0,
            "plant.inertia_scale": 0.8,
            "sensing.velocity_cutoff": 20.0,
            "actuation.delay_samples": delay,
        },
        "contour-speed",
    )
    setting = _section_vi_setting(settings)
    rig = ContourRig(scara(), "arm", "sampled", setting.duration, setting)
    return rig.metrics(rig.regulated_run("dccl", 2.0, progress=False), 2.0, setting.settle)


def test_dccl_on_a_lighter_arm_with_a_slow_filter_and_three_samples_of_delay_is_in_a_limit_cycle():
    """The hardware map's corner the README misread as "hurt by delay": a 25–28 Hz cycle at joint 2's limit."""
    oscillating, steady = _hardware_dccl(3), _hardware_dccl(0)
    assert 24.0 < oscillating["oscillation_hz"] < 29.0
    assert oscillating["torque_limit_fraction"] > 0.1
    assert steady["oscillation_hz"] == 0.0
    assert steady["torque_limit_fraction"] == 0.0
