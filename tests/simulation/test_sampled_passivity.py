"""PVFC sampled at a fixed rate stays lossless (issue: hardware-grade loop); torque limits keep passivity."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.experiments.two_task import two_task
from pvfc.fields import JointCircleField
from pvfc.simulation import ForceWindow, JointFriction, PinocchioPlant, simulate

RATES = (1000.0, 500.0, 250.0)


@pytest.fixture(scope="module")
def two_task_runs():
    return {
        (update, rate): two_task(mode="sampled", control_rate=rate, flywheel_update=update, progress=False)
        for update in ("energy-consistent", "explicit")
        for rate in RATES
    }


@pytest.mark.parametrize("rate", RATES)
def test_energy_consistent_controller_creates_no_energy_at_any_rate(two_task_runs, rate):
    """Over the whole two-task run, from a flywheel at rest: Σ τᵀΔq + ΔE_F at rounding level."""
    output = two_task_runs[("energy-consistent", rate)]
    result, report = output.result, output.result.meta["energy_report"]
    scale = result.energy.max()
    assert result.flywheel_velocity[0] == 0.0
    assert abs(result.control_work[-1]) <= 1e-10 * scale  # the simulator's own count
    assert abs(report["coupling"]) <= 1e-10 * scale  # the controller's ledger agrees
    assert report["flywheel_debt"] == 0.0  # whatever it borrowed to start, it repaid


def test_explicit_update_creates_energy_first_order_in_the_period(two_task_runs):
    created = [two_task_runs[("explicit", rate)].result.meta["energy_report"]["coupling"] for rate in RATES]
    consistent = [abs(two_task_runs[("energy-consistent", rate)].result.control_work[-1]) for rate in RATES]
    for made, lossless in zip(created, consistent, strict=True):
        assert made > 1e8 * max(lossless, 1e-15)  # the plain update's figure beside the lossless one
    assert created[2] > created[1] > created[0] > 1.0  # J, over 30 s
    for coarse, fine in zip(created[1:], created[:-1], strict=True):  # halving the period halves it
        assert coarse / fine == pytest.approx(2.0, rel=0.3)


@pytest.mark.parametrize("rate", RATES)
def test_two_task_outcomes_hold_with_the_energy_consistent_loop(two_task_runs, rate):
    m = two_task_runs[("energy-consistent", rate)].metrics
    assert m["link1_before_force_over_pi"] == pytest.approx(1.5, abs=1e-3)
    assert m["link1_before_switch_over_pi"] == pytest.approx(1.5, abs=1e-3)
    assert m["link1_end_over_pi"] == pytest.approx(0.5, abs=1e-3)
    assert m["task2_velocity_error"] < 1e-3 * (1000.0 / rate)


def test_energy_report_adds_up_on_a_run_with_every_source():
    """Panda, gravity + friction compensation, speed regulation, a force, plant friction: each source apart."""
    robot = load_robot("panda")
    field = JointCircleField(
        dimension=7, joints=(1, 3), centre=(0.3, -1.8), radius=0.3, rest=[0.0, 0.0, 1.6, 0.8, 0.0]
    )
    controller = pvfc.PVFC(
        robot,
        field,
        energy=10.0,
        gamma=0.5,
        speed_gain=0.5,
        desired_speed=1.5,
        friction_compensation=[0.5] * 7,
        friction_smoothing=0.05,
    )
    q0 = np.array([0.0, 0.6, 0.0, -1.8, 0.0, 1.6, 0.8])
    plant = PinocchioPlant(robot, JointFriction(coulomb=[0.5] * 7, viscous=[0.1] * 7, smoothing=0.05))
    force = ForceWindow(1.0, 1.2, tuple([0.0, 2.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
    result = simulate(
        controller,
        q0,
        np.zeros(7),
        3.0,
        flywheel_velocity=controller.flywheel_velocity_on_field(q0),
        plant=plant,
        forces=[force],
        mode="sampled",
        progress=False,
    )
    report = result.meta["energy_report"]
    scale = result.energy.max()
    assert abs(report["coupling"]) <= 1e-10 * scale
    assert report["regulation"] != 0.0 and report["friction_compensation"] > 0.0
    assert report["environment"] == pytest.approx(result.external_work[-1])
    assert (
        report["plant_friction"] == pytest.approx(result.friction_work[-1]) and report["plant_friction"] < 0.0
    )
    assert abs(report["plant_clipping"]) <= 1e-10 * scale  # no saturation here
    # what is left is the plant integrator's and the held g(q)'s: small next to every real source
    assert abs(report["discretization"]) < 1e-3 * abs(report["plant_friction"])
    assert abs(report["gravity_compensation"]) < 1e-2 * abs(report["plant_friction"])
    total = sum(
        report[k]
        for k in (
            "coupling",
            "regulation",
            "friction_compensation",
            "gravity_compensation",
            "plant_clipping",
            "environment",
            "plant_friction",
            "discretization",
        )
    )
    assert total == pytest.approx(result.energy[-1] - result.energy[0], rel=1e-12)


@pytest.fixture
def saturating_setup():
    robot = load_robot("scara")
    field = JointCircleField(normal_gain=3.0)
    limit = (8.0, 2.0)  # well below what the law asks for at the start
    return robot, field, limit


def test_scaled_saturation_keeps_the_energy_balance(saturating_setup):
    """Adaptive mode: with |τᵢ| ≤ Lᵢ enforced by scaling the coupling, k̄ − k̄(0) = ∫τ_eᵀq̇ still."""
    robot, field, limit = saturating_setup
    controller = pvfc.PVFC(robot, field, energy=5.0, gamma=5.0, torque_limit=limit)
    result = simulate(
        controller,
        [1.4, 0.0],
        [0.0, 0.0],
        3.0,
        flywheel_velocity=3.0,
        forces=[ForceWindow(1.0, 1.5, (3.0, -1.0))],
        progress=False,
    )
    usage = np.abs(result.tau) / np.array(limit)
    assert usage.max() == pytest.approx(1.0, rel=1e-9)  # a limit was reached, none passed
    assert (usage.max(axis=1) > 1.0 - 1e-9).sum() > 10  # and held for a while
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(balance).max() <= 1e-8 * result.energy.max()


def test_clipping_each_joint_breaks_the_energy_balance(saturating_setup):
    """The same limits applied by the plant, joint by joint: the controller makes (or burns) energy."""
    robot, field, limit = saturating_setup
    controller = pvfc.PVFC(robot, field, energy=5.0, gamma=5.0)
    result = simulate(
        controller,
        [1.4, 0.0],
        [0.0, 0.0],
        3.0,
        flywheel_velocity=3.0,
        plant=PinocchioPlant(robot, torque_limit=limit),
        forces=[ForceWindow(1.0, 1.5, (3.0, -1.0))],
        progress=False,
    )
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(balance).max() > 1e-3 * result.energy.max()


def test_torque_limits_from_the_urdf_hold_in_the_sampled_loop(saturating_setup):
    robot, field, _ = saturating_setup
    controller = pvfc.PVFC(robot, field, energy=5.0, gamma=200.0, torque_limit="urdf")
    np.testing.assert_array_equal(controller.torque_limit, robot.effort_limit)
    result = simulate(
        controller, [1.4, 0.0], [0.0, 0.0], 2.0, flywheel_velocity=3.0, mode="sampled", progress=False
    )
    usage = np.abs(result.tau) / robot.effort_limit
    assert usage.max() == pytest.approx(1.0, rel=1e-12)  # saturated, never beyond
    assert abs(result.meta["energy_report"]["coupling"]) <= 1e-10 * result.energy.max()


def test_saturation_scale_is_the_largest_that_fits():
    from pvfc.control.law import saturation_scale

    limit = np.array([10.0, 5.0])
    scale, compensation = saturation_scale(np.array([20.0, -1.0]), np.array([2.0, 0.0]), limit)
    assert scale == pytest.approx(0.4)  # 0.4·20 + 2 = 10
    scale, compensation = saturation_scale(np.array([1.0, 1.0]), np.array([0.0, 7.0]), limit)
    assert scale == 0.0 and compensation[1] == 5.0  # gravity alone beyond the limit: clipped, nothing left


def test_credit_a_flywheel_takes_at_rest_is_second_order_in_the_period_and_repaid(two_task_runs):
    """Starting at rest (and reversing at the γ switch) the flywheel moves on credit; how much, and that it is repaid."""
    reports = [two_task_runs[("energy-consistent", rate)].result.meta["energy_report"] for rate in RATES]
    credit = [report["flywheel_max_debt"] for report in reports]
    assert all(report["flywheel_debt"] == 0.0 for report in reports)
    assert 0.0 < credit[0] < 1e-3 * two_task_runs[("energy-consistent", 1000.0)].result.energy.max()
    for coarse, fine in zip(credit[1:], credit[:-1], strict=True):  # halving the period quarters it
        assert coarse / fine == pytest.approx(4.0, rel=0.3)
