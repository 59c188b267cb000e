"""Bad settings and calls of the hardware wrappers and the aware payment: each refused by name."""

from __future__ import annotations

import json
import math
from dataclasses import asdict

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.control.fixed_rate import MAX_DELAY_SAMPLES
from pvfc.fields import JointCircleField
from pvfc.simulation import Actuation, HardwarePlant, JointFriction, PinocchioPlant, Sensing

NOT_NUMBERS = ["abc", "3", None, [1], np.array([1.0, 2.0]), 1 + 2j, True, False]
NOT_FINITE = [math.nan, math.inf, -math.inf, 10**400]


@pytest.mark.parametrize("name", ["counts_per_revolution", "seed"])
@pytest.mark.parametrize("value", [*NOT_NUMBERS, math.nan, math.inf, 2.5, 2.0, np.float64(3.0), -1, 10**400])
def test_sensing_whole_numbers_are_refused_by_name(name, value):
    if name == "seed" and type(value) is int and value > 0:
        pytest.skip("any seed >= 0 is a seed")
    if name == "counts_per_revolution" and value is None:
        pytest.skip("None: exact positions")
    with pytest.raises(pvfc.InvalidParameterError, match=f"^{name} = .*expected a whole number"):
        Sensing(**{name: value})


@pytest.mark.parametrize("value", [*NOT_NUMBERS[:2], [1], 1 + 2j, True, math.nan, 0, -1.0, -math.inf])
def test_a_bad_velocity_cutoff_is_refused(value):
    with pytest.raises(pvfc.InvalidParameterError, match="^velocity_cutoff = .*expected a number > 0"):
        Sensing(velocity_cutoff=value)


@pytest.mark.parametrize("name", ["position_noise", "velocity_noise"])
@pytest.mark.parametrize("value", [*NOT_NUMBERS, *NOT_FINITE, -1e-3])
def test_bad_noise_is_refused(name, value):
    with pytest.raises(pvfc.InvalidParameterError, match=f"^{name} "):
        Sensing(**{name: value})


@pytest.mark.parametrize("name", ["lag", "torque_step", "ripple"])
@pytest.mark.parametrize("value", [*NOT_NUMBERS, *NOT_FINITE, -1e-3])
def test_bad_actuation_numbers_are_refused(name, value):
    with pytest.raises(pvfc.InvalidParameterError, match=f"^{name} "):
        Actuation(**{name: value})


@pytest.mark.parametrize("value", [5e-324, 1e-300, 1e-13])
def test_a_torque_step_too_fine_for_the_arithmetic_is_refused(value):
    """τ/step overflows to inf for such a step: the applied torque would be inf."""
    with pytest.raises(pvfc.InvalidParameterError, match="torque_step = .*a step >= 1e-12"):
        Actuation(torque_step=value)


@pytest.mark.parametrize("name", ["delay_samples", "ripple_periods"])
@pytest.mark.parametrize(
    "value", [*NOT_NUMBERS, math.nan, math.inf, 2.5, 2.0, np.float64(1.0), -1, 10**400, 2**60]
)
def test_actuation_whole_numbers_are_refused(name, value):
    with pytest.raises(pvfc.InvalidParameterError, match=f"^{name} = .*expected a whole number"):
        Actuation(**{name: value})


def test_ripple_periods_must_be_positive_and_a_delay_is_bounded():
    with pytest.raises(
        pvfc.InvalidParameterError, match="ripple_periods = 0; expected a whole number from 1"
    ):
        Actuation(ripple_periods=0)
    with pytest.raises(pvfc.InvalidParameterError, match=f"delay_samples = {MAX_DELAY_SAMPLES + 1};"):
        Actuation(delay_samples=MAX_DELAY_SAMPLES + 1)  # a plant holds that many commands in flight


def test_numpy_integers_are_whole_numbers_stored_as_python_ints():
    sensing = Sensing(counts_per_revolution=np.int64(4096), seed=np.uint32(7), velocity_cutoff=np.int32(50))
    actuation = Actuation(delay_samples=np.int16(2), ripple_periods=np.int64(32), lag=np.float32(1e-3))
    assert sensing == Sensing(counts_per_revolution=4096, seed=7, velocity_cutoff=50.0)
    assert type(sensing.seed) is int and type(actuation.ripple_periods) is int
    json.dumps([asdict(sensing), asdict(actuation)])  # the run's meta stays JSON
    assert (
        Sensing(velocity_cutoff=10**400).velocity_cutoff == math.inf
    )  # beyond float range: the raw difference


def plant_with(sensing=None, actuation=None):
    return HardwarePlant.around(
        PinocchioPlant(load_robot("scara")), sensing or Sensing(), actuation or Actuation()
    )


@pytest.mark.parametrize("dt", [0, 0.0, -1e-3, math.nan, math.inf, "1e-3", None, True])
@pytest.mark.parametrize(
    "sensing", [Sensing(velocity_cutoff=50.0), Sensing(velocity_cutoff=math.inf), Sensing()]
)
def test_measure_refuses_a_bad_period_by_name(dt, sensing):
    """measure(dt=0) divided by zero in the backward difference."""
    plant = plant_with(sensing)
    with pytest.raises(pvfc.InvalidParameterError, match="^dt = "):
        plant.measure(np.zeros(2), np.zeros(2), dt)


@pytest.mark.parametrize(
    ("q", "error"),
    [
        (np.zeros(3), pvfc.DimensionError),  # the compiled kernel would index past the estimator's memory
        (np.zeros((2, 1)), pvfc.DimensionError),
        ([math.nan, 0.0], pvfc.NonFiniteError),
        ("ab", pvfc.InvalidParameterError),
    ],
)
def test_measure_refuses_bad_positions(q, error):
    for plant in (plant_with(Sensing(counts_per_revolution=4096, velocity_cutoff=50.0)), plant_with()):
        with pytest.raises(error, match="measure: q"):
            plant.measure(q, np.zeros(2), 1e-3)
        with pytest.raises(error, match="measure: v"):
            plant.measure(np.zeros(2), q, 1e-3)


@pytest.mark.parametrize(
    ("dt", "substeps", "named"),
    [(0, 1, "dt"), (-1e-3, 1, "dt"), (math.nan, 1, "dt"), (math.inf, 1, "dt"), ("x", 1, "dt")]
    + [(1e-3, 0, "substeps"), (1e-3, 2.5, "substeps"), (1e-3, True, "substeps"), (1e-3, "2", "substeps")],
)
def test_step_refuses_a_bad_period_or_substeps(dt, substeps, named):
    for actuation in (Actuation(lag=1e-3), Actuation(torque_step=0.1), Actuation()):
        with pytest.raises(pvfc.InvalidParameterError, match=f"^{named} = "):
            plant_with(actuation=actuation).step(np.zeros(2), np.zeros(2), np.ones(2), dt, substeps)


def test_the_hardware_plants_own_fields_are_checked():
    robot = load_robot("scara")
    bare = PinocchioPlant(robot)
    with pytest.raises(pvfc.InvalidParameterError, match="needs the plant it wraps"):
        HardwarePlant(robot)
    with pytest.raises(pvfc.InvalidParameterError, match="plant = 'x'; expected a pvfc.simulation.Plant"):
        HardwarePlant(robot, plant="x")
    with pytest.raises(pvfc.InvalidParameterError, match="is a HardwarePlant already"):
        HardwarePlant.around(plant_with())
    with pytest.raises(pvfc.InvalidParameterError, match="is not the wrapped plant's robot"):
        HardwarePlant(load_robot("scara").with_payload(1.0, (0.1, 0.0, 0.0)), plant=bare)
    with pytest.raises(pvfc.InvalidParameterError, match="sensing = {}; expected a pvfc.simulation.Sensing"):
        HardwarePlant(robot, plant=bare, sensing={})
    with pytest.raises(
        pvfc.InvalidParameterError, match="actuation = .*expected a pvfc.simulation.Actuation"
    ):
        HardwarePlant(robot, plant=bare, actuation=Sensing())
    # friction and limits are the wrapped plant's: given here they would be silently replaced
    with pytest.raises(
        pvfc.InvalidParameterError, match="torque_limit = .*expected it set on the wrapped plant"
    ):
        HardwarePlant(robot, plant=bare, torque_limit=(1.0, 1.0))
    with pytest.raises(pvfc.InvalidParameterError, match="friction = .*expected it set on the wrapped plant"):
        HardwarePlant(robot, plant=bare, friction=JointFriction((1.0, 1.0), (0.0, 0.0)))
    limited = PinocchioPlant(robot, torque_limit=(5.0, 2.0))
    same = HardwarePlant(robot, plant=limited, torque_limit=(5, 2))  # the plant's own: accepted
    assert same.torque_limit == (5.0, 2.0)


def pvfc_with(**options):
    return pvfc.PVFC(load_robot("scara"), JointCircleField(), energy=5.0, **options)


@pytest.mark.parametrize(
    "value", [*NOT_NUMBERS, math.nan, math.inf, -1, 2.5, np.float64(1.0), 10**400, MAX_DELAY_SAMPLES + 1]
)
def test_a_bad_actuation_delay_is_refused(value):
    with pytest.raises(pvfc.InvalidParameterError, match="^actuation_delay = .*expected a whole number"):
        pvfc_with(actuation_delay=value)


@pytest.mark.parametrize("value", [*NOT_NUMBERS, *NOT_FINITE, -1e-3])
def test_a_bad_actuation_lag_is_refused(value):
    with pytest.raises(pvfc.InvalidParameterError, match="^actuation_lag "):
        pvfc_with(actuation_lag=value)


def test_the_aware_payments_good_values():
    controller = pvfc_with(actuation_delay=np.int64(2), actuation_lag=np.float32(1e-3))
    assert controller.flywheel.delay_samples == 2 and type(controller.flywheel.delay_samples) is int
    assert controller.flywheel.lag == pytest.approx(1e-3)
    # a lag far longer or far shorter than the period: finite torques (the lag's mean is T/h or 1)
    for lag in (1e300, 5e-324):
        tau = pvfc_with(actuation_lag=lag).step(np.array([1.0, 0.0]), np.array([0.0, 1.0]), 1e-3)
        assert np.all(np.isfinite(tau))


@pytest.mark.parametrize("value", [np.array(["energy-consistent", "explicit"]), None, 1, "Explicit"])
def test_a_bad_flywheel_update_is_refused(value):
    with pytest.raises(pvfc.InvalidParameterError, match="^flywheel_update = "):
        pvfc_with(flywheel_update=value)


@pytest.mark.parametrize("value", ["abc", None, True, [1.0], math.nan, math.inf, 10**400, 1e308])
def test_a_bad_flywheel_velocity_is_refused(value):
    with pytest.raises(pvfc.InvalidParameterError, match="^flywheel_velocity "):
        pvfc_with(flywheel_velocity=value)


@pytest.mark.parametrize("state", ["abc", [1.0, 2.0], np.array([]), np.array([math.nan]), True])
def test_a_bad_flywheel_state_on_reset_is_refused(state):
    controller = pvfc_with()
    with pytest.raises(pvfc.InvalidParameterError, match="flywheel_velocity|PVFC.reset: state"):
        controller.reset(state)
    controller.reset(np.array([2.0]))
    assert controller.flywheel_velocity == 2.0


@pytest.mark.parametrize("dt", [0, True, math.nan, -1e-3, "1e-3"])
def test_a_bad_period_for_the_fixed_rate_loop_is_refused(dt):
    with pytest.raises(pvfc.InvalidParameterError, match="^dt = "):
        pvfc_with().step(np.array([1.0, 0.0]), np.zeros(2), dt)
