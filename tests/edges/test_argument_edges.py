"""Bad arguments to the library end in a pvfc error naming the argument, its value and what was expected."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.fields import RegulationField, TwoTaskField
from pvfc.simulation import simulate


@pytest.fixture
def controller():
    return pvfc.PVFC(load_robot("scara"), RegulationField([0.0, 0.0]), energy=5.0)


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"duration": math.inf}, pvfc.NonFiniteError, r"duration = inf; expected a finite number \[s\]"),
        ({"duration": -1.0}, pvfc.InvalidParameterError, r"duration = -1; expected a number > 0"),
        ({"duration": "10"}, pvfc.InvalidParameterError, r"duration = '10'; expected a real number"),
        (
            {"mode": "sampled", "control_rate": 0.0},
            pvfc.InvalidParameterError,
            "control_rate = 0; expected a number > 0",
        ),
        ({"mode": "sampled", "control_rate": -1000.0}, pvfc.InvalidParameterError, "control_rate = -1000"),
        ({"mode": "sampled", "control_rate": math.nan}, pvfc.NonFiniteError, "control_rate = nan"),
        (
            {"mode": "sampled", "plant_substeps": 0},
            pvfc.InvalidParameterError,
            "plant_substeps = 0; expected a whole",
        ),
        ({"mode": "sampled", "plant_substeps": 2.5}, pvfc.InvalidParameterError, "plant_substeps = 2.5"),
        ({"output_rate": -5.0}, pvfc.InvalidParameterError, "output_rate = -5; expected a number > 0"),
        ({"output_rate": 0.0}, pvfc.InvalidParameterError, "output_rate = 0"),
        ({"rtol": -1.0}, pvfc.InvalidParameterError, "rtol = -1; expected a number > 0"),
        ({"flywheel_velocity": math.nan}, pvfc.NonFiniteError, "flywheel_velocity = nan"),
        (
            {"mode": "sampled", "duration": 1e-4},
            pvfc.InvalidParameterError,
            "shorter than one control period",
        ),
    ],
)
def test_bad_simulation_arguments_are_refused(controller, options, error, match):
    arguments = {"duration": 1.0, **options}
    duration = arguments.pop("duration")
    with pytest.raises(error, match=match):
        simulate(controller, [0.5, 0.0], [0.0, 0.0], duration, progress=False, **arguments)


@pytest.mark.parametrize(
    ("q", "error", "match"),
    [
        ([1.0 + 2.0j, 0.0], pvfc.InvalidParameterError, "expected 2 real numbers"),
        (["a", 0.0], pvfc.InvalidParameterError, "expected 2 real numbers"),
        ([0.0, math.inf], pvfc.NonFiniteError, "q has non-finite entries"),
    ],
)
def test_bad_states_are_refused(controller, q, error, match):
    with pytest.raises(error, match=match):
        controller.torque(q, [0.0, 0.0], 1.0)


def test_a_torque_that_overflows_names_the_state(controller):
    with pytest.raises(
        pvfc.NonFiniteError, match=r"not finite at q = \[1.0, 0.0\], v = \[1e\+300, 1e\+300\]"
    ):
        controller.torque([1.0, 0.0], [1e300, 1e300], 2.0)


@pytest.mark.parametrize("gamma", [math.nan, math.inf, "fast"])
def test_non_finite_or_non_numeric_gains_are_refused(gamma):
    with pytest.raises(pvfc.InvalidParameterError, match="gamma = "):
        pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, gamma=gamma)


@pytest.mark.parametrize("update", ["energy-consistent", "explicit"])
@pytest.mark.parametrize("dt", [math.nan, -1e-3, 0.0, math.inf])
def test_step_refuses_a_bad_period_and_keeps_its_flywheel(update, dt):
    controller = pvfc.PVFC(
        load_robot("scara"), TwoTaskField(), energy=5.0, flywheel_velocity=1.0, flywheel_update=update
    )
    controller.step([1.0, 0.0], [0.0, 1.0], 1e-3)
    with pytest.raises(pvfc.InvalidParameterError, match=f"dt = {dt}; expected a sample period > 0"):
        controller.step([1.0, 0.0], [0.0, 1.0], dt)
    controller.settle([1.0, 1e-3])
    assert math.isfinite(controller.flywheel_velocity)


def test_a_nan_measurement_does_not_corrupt_the_flywheel():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, flywheel_velocity=1.0)
    controller.step([1.0, 0.0], [0.0, 1.0], 1e-3)
    with pytest.raises(pvfc.NonFiniteError, match="measured q"):
        controller.settle([np.nan, 0.0])
    assert controller.flywheel_velocity == 1.0  # nothing was paid from a bad measurement
    controller.settle([1.0, 1e-3])
    assert controller.flywheel_velocity != 1.0 and math.isfinite(controller.flywheel_velocity)


def test_every_error_is_a_pvfc_error_and_the_matching_builtin():
    assert issubclass(pvfc.InvalidParameterError, ValueError)
    assert issubclass(pvfc.NonFiniteError, pvfc.InvalidParameterError)
    assert issubclass(pvfc.errors.OutputError, OSError)
    assert issubclass(pvfc.errors.ResourceNotFoundError, FileNotFoundError)
    for name in pvfc.errors.__all__:
        assert issubclass(getattr(pvfc.errors, name), pvfc.PVFCError), name


def test_suggest_energy_refuses_a_field_that_is_zero_everywhere():
    from pvfc.fields import FunctionField

    with pytest.raises(pvfc.InvalidParameterError, match="is zero over the region"):
        pvfc.suggest_energy(load_robot("scara"), FunctionField(lambda q: np.zeros(2)), samples=50)


def test_frame_pose_is_the_frames_placement(rng):
    robot = load_robot("panda")
    q = robot.random_configuration(rng)
    pose = robot.frame_pose(q, "panda_hand")
    np.testing.assert_allclose(pose.translation, robot.frame_position(q, "panda_hand"), atol=1e-15)
    np.testing.assert_allclose(pose.rotation.T @ pose.rotation, np.eye(3), atol=1e-12)
    robot.frame_pose(robot.random_configuration(rng), "panda_hand")
    np.testing.assert_allclose(pose.translation, robot.frame_position(q, "panda_hand"), atol=1e-15)  # a copy
    with pytest.raises(pvfc.InvalidParameterError, match="has no frame 'panda_hnd'"):
        robot.frame_pose(q, "panda_hnd")
