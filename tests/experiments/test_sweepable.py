"""A sweep's settings are checked by name before any case runs: type, range, one of the names."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pvfc.robots
from pvfc.errors import InvalidParameterError
from pvfc.experiments.section_vi import contour_metrics
from pvfc.experiments.sweepable import SWEEPABLE, sweepable
from pvfc.simulation import SimulationResult

BAD_SETTINGS = [
    ("contour-speed", "desired_speed", "fast", "finite number > 0"),
    ("contour-speed", "desired_speed", math.nan, "finite number > 0"),
    ("contour-speed", "desired_speed", True, "finite number > 0"),
    ("contour-speed", "desired_speed", -1.0, "> 0"),
    ("contour-speed", "plant.inertia_scale", "big", "for every joint, or 2 of them"),
    ("contour-speed", "plant.inertia_scale", [1.0, 2.0, 3.0], "2 of them"),
    ("contour-speed", "plant.inertia_scale", [1.0, "a"], "2 of them"),
    ("contour-speed", "plant.inertia_scale", 0.0, "> 0"),
    ("contour-speed", "plant.coulomb", -1.0, "≥ 0"),
    ("contour-speed", "plant.viscous", [0.5, -0.1], "≥ 0"),
    ("contour-speed", "plant.friction_smoothing", -1.0, "≥ 0"),
    ("contour-speed", "plant.kind", "bogus", "'arm', 'exact'"),
    ("contour-speed", "setting", "hardwar", "did you mean 'hardware'"),
    ("contour-speed", "setting", 3, "'paper', 'hardware'"),
    ("contour-speed", "simulation.mode", "fast", "'adaptive', 'sampled'"),
    ("contour-speed", "simulation.duration", 1e9, "≤ 3600"),
    ("contour-speed", "simulation.duration", -1.0, "> 0"),
    ("contour-speed", "simulation.settle", -1.0, "≥ 0"),
    ("contour-speed", "simulation.control_rate", 0, "> 0"),
    ("contour-speed", "controller.compensation_fraction", "x", "≥ 0"),
    ("contour-speed", "controller.energy", -1, "> 0"),
    ("contour-speed", "controller.delay_aware", 1, "true or false"),
    ("contour-speed", "dccl.match_speed", "yes", "true or false"),
    ("contour-speed", "dccl.position_gain", "x", "≥ 0"),
    ("outage", "desired_speed", "x", "> 0"),
    ("contour-push", "field.normal_gain", -3.0, "≥ 0"),
    ("two-task", "initial.q", "x", "2 finite numbers"),
    ("two-task", "initial.q", [1.0], "2 finite numbers"),
    ("two-task", "initial.v", [1.0, math.inf], "2 finite numbers"),
    ("two-task", "controller.gamma", "x", "finite number"),
    ("two-task", "controller.flywheel_update", "bogus", "'energy-consistent', 'explicit'"),
    ("two-task", "plant.kind", "arm", "'pinocchio', 'mujoco'"),
    ("panda-circle", "desired_speed", "x", "> 0"),
    ("ur5-circle", "controller.energy", -2.0, "> 0"),
]


@pytest.mark.parametrize(("scenario", "name", "value", "expected"), BAD_SETTINGS)
def test_a_bad_setting_is_refused_naming_the_scenario_the_setting_and_the_expectation(
    scenario, name, value, expected
):
    with pytest.raises(InvalidParameterError) as caught:
        SWEEPABLE[scenario].complete({name: value}, scenario)
    message = str(caught.value)
    assert f"scenario {scenario!r}: {name} = " in message
    assert expected in message, message


@pytest.mark.parametrize("scenario", sorted(SWEEPABLE))
def test_every_scenarios_defaults_pass_its_own_checks(scenario):
    assert SWEEPABLE[scenario].complete({}, scenario) == dict(SWEEPABLE[scenario].defaults)


def test_good_values_of_each_kind_are_taken():
    study = SWEEPABLE["contour-speed"]
    settings = study.complete(
        {"plant.inertia_scale": [0.8, 1.2], "plant.coulomb": 0, "setting": "hardware", "desired_speed": 3},
        "contour-speed",
    )
    assert settings["plant.inertia_scale"] == [0.8, 1.2]
    assert (
        SWEEPABLE["panda-circle"].complete({"controller.energy": None}, "panda-circle")["controller.energy"]
        is None
    )


def test_a_custom_sweeps_settings_are_checked_as_its_file_is(tmp_path):
    config = tmp_path / "arm.toml"
    scara = pvfc.robots.urdf_path("scara")
    config.write_text(f'[robot]\nurdf = "{scara}"\n[simulation]\nduration = 0.2\n')
    study = sweepable("custom", config)
    with pytest.raises(InvalidParameterError, match=r"\[controller\] gamma = 'x'"):
        study.complete({"controller.gamma": "x"}, "custom")
    with pytest.raises(InvalidParameterError, match=r"\[simulation\] control_rate .* mode 'adaptive'"):
        study.complete({"simulation.control_rate": 500.0}, "custom")
    assert study.complete({"controller.gamma": 2.0}, "custom")["controller.gamma"] == 2.0


def test_a_window_with_no_recorded_sample_is_a_clear_error_not_a_nan():
    zeros, pairs = np.zeros(2), np.zeros((2, 2))
    result = SimulationResult(
        t=np.array([0.0, 0.01]), q=pairs, v=pairs, tau=pairs, tau_e=pairs, energy=zeros,
        external_work=zeros, friction_work=zeros, control_work=zeros, beta=zeros,
        contour_error=zeros, contouring_speed=zeros,
    )  # fmt: skip
    with pytest.raises(InvalidParameterError, match="no sample on 6 < t"):
        contour_metrics(result, 6.0)
