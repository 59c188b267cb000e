"""The law's gains as one frozen value (PVFCGains): one home for each gain, a law that cannot go stale."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.control.law import PVFCLaw
from pvfc.fields import TwoTaskField

GAINS = dict(
    energy=40.0, flywheel_inertia=2.0, gamma=0.7, speed_gain=0.3, desired_speed=1.2, torque_limit="urdf"
)
STATE = ([0.3, 0.9], [0.2, -0.5], 1.5, 0.25)


def test_the_keywords_and_the_gains_value_build_the_same_controller():
    robot = load_robot("scara")
    by_keywords = pvfc.PVFC(robot, TwoTaskField(), **GAINS)
    by_value = pvfc.PVFC(robot, TwoTaskField(), gains=pvfc.PVFCGains(**GAINS))
    np.testing.assert_array_equal(by_keywords.torque(*STATE), by_value.torque(*STATE))
    np.testing.assert_array_equal(by_keywords.step(*STATE[:2], 1e-3), by_value.step(*STATE[:2], 1e-3))
    assert by_value.gains is by_value.law.gains
    assert by_keywords.law.flywheel_inertia == by_keywords.gains.flywheel_inertia == 2.0


def test_a_law_cannot_be_changed_after_construction():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), **GAINS)
    law = controller.law
    for name, value in (("flywheel_inertia", 5.0), ("energy", 1.0), ("gains", pvfc.PVFCGains(energy=3.0))):
        with pytest.raises(AttributeError, match=f"PVFCLaw is frozen: {name} cannot be set"):
            setattr(law, name, value)
    with pytest.raises(dataclasses.FrozenInstanceError):
        law.gains.flywheel_inertia = 5.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        law.torque_limit[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        controller.state_inertia[0] = 1.0
    # a new gain is a new law, and every copy (the flywheel's account, the state inertia) comes with it
    heavier = pvfc.PVFC(law.robot, law.field, gains=dataclasses.replace(law.gains, flywheel_inertia=5.0))
    assert heavier.state_inertia.tolist() == [5.0]
    assert heavier.flywheel.law.flywheel_inertia == 5.0
    assert controller.state_inertia.tolist() == [2.0]


def test_the_gains_are_checked_with_the_messages_of_the_keywords():
    for settings, match in (
        (dict(energy=-1.0), r"energy = -1.0; expected Ē > 0"),
        (dict(energy=1.0, flywheel_inertia=0.0), r"flywheel_inertia = 0.0; expected M_F > 0"),
        (dict(energy=1.0, speed_gain=-0.1), r"speed_gain = -0.1; expected δ >= 0"),
        (dict(energy=1.0, torque_limit="effort"), r"torque_limit = 'effort'; expected None, 'urdf'"),
    ):
        with pytest.raises(pvfc.InvalidParameterError, match=match):
            pvfc.PVFCGains(**settings)
        with pytest.raises(pvfc.InvalidParameterError, match=match):
            pvfc.PVFC(load_robot("scara"), TwoTaskField(), **settings)


def test_gains_and_keywords_together_or_neither_are_refused():
    robot = load_robot("scara")
    with pytest.raises(pvfc.InvalidParameterError, match="gains and energy given together"):
        pvfc.PVFC(robot, TwoTaskField(), gains=pvfc.PVFCGains(energy=4.0), energy=5.0)
    with pytest.raises(pvfc.InvalidParameterError, match="expected a pvfc.PVFCGains"):
        PVFCLaw(robot, TwoTaskField(), {"energy": 4.0})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="energy"):
        pvfc.PVFC(robot, TwoTaskField())


def test_suspended_pvfc_takes_the_same_gains_value():
    from pvfc.fields import SuspendedCurveField, figure_eight

    robot = load_robot("scara")
    field = SuspendedCurveField(figure_eight([0.0, 1.2], 0.8, 0.4), speed=1.0, gain=4.0, robot=robot)
    settings = dict(energy=8.0, gamma=1.0, flywheel_inertia=3.0, torque_limit=[50.0, 40.0])
    by_keywords = pvfc.SuspendedPVFC(robot, field, curve_parameter=0.3, **settings)
    by_value = pvfc.SuspendedPVFC(robot, field, curve_parameter=0.3, gains=pvfc.PVFCGains(**settings))
    q, v = np.array([0.1, 1.0]), np.array([0.2, -0.1])
    np.testing.assert_array_equal(
        by_keywords.torque(q, v, 0.3, 0.1, 1.0), by_value.torque(q, v, 0.3, 0.1, 1.0)
    )
    # the law's gains are the value's, with s's entries added to the per-joint vectors
    gains = by_value.law.gains
    assert (gains.energy, gains.flywheel_inertia) == (8.0, 3.0)
    assert by_value.state_inertia[1] == 3.0
    assert by_value.law.torque_limit[:2].tolist() == [50.0, 40.0]
