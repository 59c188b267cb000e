"""Closed-loop simulation: Section V's outcomes, the energy balance (Theorem 1, part 1) and the rate of part 4."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.experiments.two_task import two_task
from pvfc.fields import JointCircleField, RegulationField, TwoTaskField
from pvfc.simulation import (
    ForceWindow,
    JointFriction,
    Outage,
    PinocchioPlant,
    SimulationResult,
    push,
    simulate,
)

ANGLE_TOL = 1e-3  # [rad/π] how close link 1 must settle to its task's angle


@pytest.fixture(scope="module")
def two_task_run():
    return two_task(progress=False)


def test_two_task_reproduces_section_v(two_task_run):
    m = two_task_run.metrics
    assert m["link1_before_force_over_pi"] == pytest.approx(1.5, abs=ANGLE_TOL)
    assert m["link1_before_switch_over_pi"] == pytest.approx(1.5, abs=ANGLE_TOL)
    assert m["link1_end_over_pi"] == pytest.approx(0.5, abs=ANGLE_TOL)
    # q̇2/|β| follows +V2 (Task 1) before the force and −V2 (Task 2) at the end, Fig. 8
    assert m["task1_velocity_error"] < 1e-3
    assert m["task2_velocity_error"] < 1e-3


def test_two_task_energy_is_constant_outside_the_force_and_jumps_by_its_work(two_task_run):
    m = two_task_run.metrics
    energy = two_task_run.result.energy
    assert m["energy_drift_before_force"] <= 1e-9 * energy.max()
    assert m["energy_drift_after_force"] <= 1e-9 * energy.max()
    assert m["external_work"] > 1.0  # the force did real work on the arm
    assert m["energy_jump"] == pytest.approx(m["external_work"], rel=1e-8)
    # Task 2 runs faster than Task 1 did: the energy went up (Section V)
    result = two_task_run.result
    assert result.beta[-1] > result.beta[0]


def random_windows(rng, n, duration, count=3, scale=5.0):
    starts = np.sort(rng.uniform(0, duration * 0.8, count))
    return [
        ForceWindow(s, s + rng.uniform(0.05, 0.3), tuple(rng.normal(scale=scale, size=n))) for s in starts
    ]


@pytest.mark.parametrize("robot_name", ["scara", "panda"])
def test_energy_balance_under_random_forces_adaptive(robot_name, rng):
    """k̄(t) − k̄(0) = ∫τ_eᵀq̇ dt (Theorem 1, part 1) to ~1e-8 relative; the Panda with gravity compensation."""
    robot = load_robot(robot_name)
    if robot_name == "scara":
        field = JointCircleField(normal_gain=2.0)
        q0, v0, duration = np.array([0.8, 0.2]), np.array([0.5, 1.0]), 4.0
    else:
        field = JointCircleField(
            dimension=7, joints=(1, 3), centre=(0.0, -1.5), radius=0.4, rest=[0.0, 0.0, 1.5, 0.7, 0.0]
        )
        q0 = np.array([0.0, 0.4, 0.0, -1.5, 0.0, 1.5, 0.7])
        v0, duration = np.zeros(7), 1.5
    energy = 3.0 * pvfc.suggest_energy(robot, field, q0 - 0.5, q0 + 0.5, samples=200).peak + 1.0
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=0.5)
    assert controller.gravity_compensation == robot.gravity_does_work
    result = simulate(
        controller,
        q0,
        v0,
        duration,
        flywheel_velocity=1.0,
        forces=random_windows(rng, robot.nv, duration),
        progress=False,
    )
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(result.external_work).max() > 1e-2  # the forces did work
    assert np.abs(balance).max() <= 1e-8 * result.energy.max()
    assert np.abs(result.control_work).max() <= 1e-8 * result.energy.max()


def test_energy_balance_holds_with_a_mismatched_plant(rng):
    """τ̄ᵀq̄̇ = 0 whatever the model: PVFC stays passive when its model of M is 25 % off."""
    robot = load_robot("scara")
    plant = PinocchioPlant(robot.with_scaled_inertia([1.25, 0.8]))
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    result = simulate(
        controller,
        [np.pi, 0.0],
        [10.0, 0.0],
        3.0,
        plant=plant,
        forces=random_windows(rng, 2, 3.0),
        progress=False,
    )
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(balance).max() <= 1e-8 * result.energy.max()


@pytest.mark.parametrize("update", ["energy-consistent", "explicit"])
def test_sampled_mode_reaches_task_1(update):
    run = two_task(duration=8.0, mode="sampled", control_rate=1000.0, flywheel_update=update, progress=False)
    assert np.remainder(run.result.q[-1, 0], 2 * np.pi) / np.pi == pytest.approx(1.5, abs=ANGLE_TOL)


def test_theorem_1_convergence_rate_near_equilibrium():
    """√W_β decays at 2γβĒ near ē_β = 0 (Theorem 1, part 4; W_β itself at 4γβĒ, eq. 41 with μ → 1)."""
    robot = load_robot("scara")
    field = JointCircleField(normal_gain=1.0)
    gamma, energy = 0.05, 10.0
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=gamma)
    q0 = np.array([1.0, 0.0])
    V_bar = controller.augmented(q0, np.zeros(2), 0.0).V_bar
    start = 1.5 * V_bar + np.array([0.02, -0.01, 0.0])  # near the equilibrium q̄̇ = βV̄
    result = simulate(
        controller, q0, start[:2], 3.0, flywheel_velocity=start[2], output_rate=200.0, progress=False
    )
    beta = result.beta[0]
    np.testing.assert_allclose(result.beta, beta, rtol=1e-9)  # no external force: β is constant
    W = np.array(
        [
            0.5 * (e := aug.q_bar_dot - beta * aug.V_bar) @ aug.M_bar @ e
            for aug in (
                controller.augmented(q, v, vF)
                for q, v, vF in zip(result.q, result.v, result.flywheel_velocity, strict=True)
            )
        ]
    )
    window = (W < 1e-2 * W[0]) & (W > 1e-14 * W[0])  # close to the equilibrium, where μ → 1
    slope = np.polyfit(result.t[window], 0.5 * np.log(W[window]), 1)[0]
    assert window.sum() > 20
    assert -slope == pytest.approx(2 * gamma * beta * energy, rel=0.03)


def test_outage_zeroes_the_torque_and_freezes_the_flywheel():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, JointCircleField(), energy=10.0, gamma=0.2)
    friction = JointFriction(coulomb=(0.5, 0.2), viscous=(0.1, 0.05))
    result = simulate(
        controller,
        [1.0, 0.0],
        [0.0, 1.0],
        2.0,
        flywheel_velocity=2.0,
        plant=PinocchioPlant(robot, friction=friction),
        outages=[Outage(0.5, 1.0)],
        progress=False,
    )
    off = (result.t >= 0.5) & (result.t < 1.0)
    assert np.all(result.tau[off] == 0.0) and np.all(result.flywheel_torque[off] == 0.0)
    assert np.ptp(result.flywheel_velocity[off]) == 0.0
    assert np.abs(result.tau[~off]).max() > 0
    assert result.friction_work[-1] < 0  # friction only takes energy
    np.testing.assert_allclose(
        result.energy - result.energy[0],
        result.external_work + result.friction_work + result.control_work,
        atol=1e-8 * result.energy.max(),
    )


def test_torque_limits_clip_the_applied_torque():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    limit = (5.0, 1.0)
    result = simulate(
        controller,
        [np.pi, 0.0],
        [10.0, 0.0],
        1.0,
        plant=PinocchioPlant(robot, torque_limit=limit),
        progress=False,
    )
    assert np.all(np.abs(result.tau) <= np.array(limit) + 1e-12)
    assert np.any(np.isclose(np.abs(result.tau), limit).any(axis=1))  # the limit was reached


def test_push_is_a_force_pulse_of_the_given_impulse():
    window = push(2.0, (1.0, -0.5), duration=0.2)
    assert (window.start, window.end) == (2.0, 2.2)
    np.testing.assert_allclose(np.array(window.torque) * 0.2, (1.0, -0.5))
    with pytest.raises(ValueError, match="duration"):
        push(1.0, (1.0,), duration=0.0)


def test_result_round_trips_through_npz(tmp_path, two_task_run):
    path = two_task_run.save(tmp_path / "run.npz")
    loaded = SimulationResult.load(path)
    for name, array in two_task_run.result.arrays().items():
        np.testing.assert_array_equal(getattr(loaded, name), array)
    assert loaded.meta["scenario"] == "two-task"
    assert loaded.meta["metrics"]["link1_end_over_pi"] == pytest.approx(0.5, abs=ANGLE_TOL)


def test_bad_simulation_arguments():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, RegulationField([0.0, 0.0]), energy=5.0)
    with pytest.raises(pvfc.DimensionError, match="q0 has shape"):
        simulate(controller, [0.0], [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="mode = 'euler'"):
        simulate(controller, [0.0, 0.0], [0.0, 0.0], 1.0, mode="euler")
    with pytest.raises(ValueError, match="ForceWindow end"):
        ForceWindow(2.0, 1.0, (0.0, 0.0))
    assert math.isfinite(simulate(controller, [0.1, 0.0], [0.0, 0.0], 0.1, progress=False).energy[-1])


@pytest.mark.parametrize(
    "window, message",
    [
        (lambda: ForceWindow(0.0, 1.0, (1.0,)), "has 1 torques"),
        (lambda: ForceWindow(0.0, 1.0, (float("nan"), 0.0)), "expected finite values"),
        (lambda: ForceWindow(1.0, 0.5, (1.0, 0.0)), "must be after start"),
        # a brake −|a|q̇/|q̇| flips at rest: it stalled the adaptive integrator and fed the sampled loop
        (lambda: pvfc.simulation.MotionPush(0.0, 1.0, magnitude=-3.0), r"magnitude = -3; expected >= 0"),
    ],
)
def test_bad_force_windows_are_refused_with_what_is_wrong(window, message):
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, JointCircleField(), energy=5.0)
    with pytest.raises(ValueError, match=message):
        simulate(controller, [1.0, 0.0], [0.0, 0.0], 1.0, forces=[window()], progress=False)


@pytest.mark.parametrize("delta", [0.5, 2.0])
def test_speed_regulation_converges_at_the_rate_eq_46_predicts(delta):
    """On the field (q̄̇ = βV̄), τ̄_reg = δP̄(ω_d − β) gives β̇ = δ(ω_d − β): β(t) = ω_d − (ω_d − β₀)e^{−δt}.

    The coupling keeps q̄̇ on βV̄ (its feedback term vanishes there and the inverse-dynamics term
    is β w̄), so the regulation alone moves β, at exactly the rate δ.
    """
    robot = load_robot("scara")
    field = JointCircleField(normal_gain=3.0)
    omega, beta0 = 1.5, 0.5
    controller = pvfc.PVFC(robot, field, energy=5.0, gamma=1.0, speed_gain=delta, desired_speed=omega)
    q0 = np.array([1.0, 0.0])
    result = simulate(
        controller,
        q0,
        beta0 * field.value(q0),
        4.0,
        flywheel_velocity=beta0 * controller.flywheel_velocity_on_field(q0),
        progress=False,
    )
    predicted = omega - (omega - beta0) * np.exp(-delta * result.t)
    np.testing.assert_allclose(result.beta, predicted, atol=1e-7)


def test_a_comparison_run_comes_back_with_its_state_and_its_meta(tmp_path):
    """A run saved beside the main one (prefixed) loads with its tank's arrays and its energy report.

    They were lost: only a state named "flywheel" was found, and the run's meta was its label alone.
    """
    from pvfc.control import PassiveDS
    from pvfc.experiments.output import prefixed
    from pvfc.simulation import load_runs

    robot = load_robot("scara")
    main = simulate(pvfc.PVFC(robot, JointCircleField(), energy=5.0), [1.0, 0.0], [0.0, 0.0], 0.05,
                    mode="sampled", progress=False)  # fmt: skip
    tank = simulate(PassiveDS(robot, JointCircleField()), [1.0, 0.0], [0.0, 0.0], 0.05, mode="sampled",
                    progress=False)  # fmt: skip
    path = main.save(tmp_path / "runs.npz", extras=prefixed("passive_ds", tank))
    loaded = load_runs(path)["passive_ds"]
    assert list(loaded.state_velocity) == ["tank"]
    np.testing.assert_array_equal(loaded.state_velocity["tank"], tank.state_velocity["tank"])
    assert loaded.meta["energy_report"] == tank.meta["energy_report"]
    assert loaded.meta["run"] == "passive_ds"
