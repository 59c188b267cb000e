"""The fixed-rate loop: the flywheel a PVFC step owns, and the energy it pays for the held torque."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.fields import TwoTaskField


def test_explicit_step_integrates_the_flywheel_by_euler_and_returns_the_robot_torque():
    robot = load_robot("scara")
    controller = pvfc.PVFC(
        robot, TwoTaskField(), energy=5.0, gamma=0.1, flywheel_velocity=0.5, flywheel_update="explicit"
    )
    q, v = np.array([np.pi, 0.0]), np.array([3.0, 0.0])
    expected = controller.torque(q, v, 0.5)
    tau = controller.step(q, v, dt=1e-3)
    np.testing.assert_array_equal(tau, expected[:2])
    assert controller.flywheel_velocity == 0.5  # paid at the next sample
    controller.settle(q + 1e-3 * v)
    assert controller.flywheel_velocity == pytest.approx(
        0.5 + 1e-3 * expected[2] / controller.flywheel_inertia
    )
    controller.reset()
    assert controller.flywheel_velocity == 0.0


def test_energy_consistent_step_pays_exactly_the_work_of_the_held_torque():
    """½M_F ẋ_F² after the sample = before − τ_kᵀ(q_{k+1} − q_k), from the measured positions."""
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=5.0, gamma=0.1, flywheel_velocity=2.0)
    q, v = np.array([np.pi, 0.3]), np.array([1.0, 0.5])
    tau = controller.step(q, v, dt=1e-3)
    q_next = q + np.array([1.1e-3, 0.4e-3])  # where the arm really went
    controller.settle(q_next)
    paid = 0.5 * controller.flywheel_inertia * (2.0**2 - controller.flywheel_velocity**2)
    assert paid == pytest.approx(float(tau @ (q_next - q)), rel=1e-12)
    assert controller.ledger.coupling == pytest.approx(0.0, abs=1e-15)
    controller.settle(q_next + 1.0)  # idempotent: nothing is held any more
    assert 0.5 * controller.flywheel_inertia * (2.0**2 - controller.flywheel_velocity**2) == pytest.approx(
        paid
    )


def test_energy_consistent_step_scales_the_torque_when_the_flywheel_cannot_pay():
    """A near-empty flywheel asked (in one sample) for more than half its energy: τ̄ is scaled, as a whole."""
    robot = load_robot("scara")
    field = TwoTaskField()
    q = np.array([1.0, 0.3])
    v = 1e-3 * field.value(q)  # the arm far below its share: the flywheel pays it
    controller = pvfc.PVFC(robot, field, energy=20.0, gamma=1e6, flywheel_velocity=0.05)
    full = controller.torque(q, v, 0.05)
    dt = 1e-3
    flywheel_energy = 0.5 * controller.flywheel_inertia * 0.05**2
    wanted = -full[2] * (0.05 + 0.5 * dt * full[2] / controller.flywheel_inertia) * dt
    assert wanted > 0.5 * flywheel_energy  # more than the flywheel may spend in one sample
    tau = controller.step(q, v, dt)
    scale = tau / full[:2]
    assert 0.0 < scale[0] < 1.0 and scale[1] == pytest.approx(scale[0], rel=1e-12)
    assert controller.last_flywheel_torque == pytest.approx(scale[0] * full[2], rel=1e-12)
    assert controller.ledger.scaled_samples == 1
    # the coupling's zero power survives the scaling
    power = controller.last_flywheel_torque * 0.05
    assert float(tau @ v) + power == pytest.approx(0.0, abs=1e-10 * abs(power))
