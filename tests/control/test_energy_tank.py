"""The energy-tank variable-impedance tracker (Ferraguti et al. 2013): torques, the tank's rule, passivity."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pvfc
from pvfc.control.energy_tank import EnergyTankImpedance
from pvfc.errors import IntegrationError, InvalidParameterError, NonFiniteError
from pvfc.fields import CircleTrajectory, FunctionTrajectory
from pvfc.simulation import ForceWindow, JointFriction, PinocchioPlant, push, simulate

TORQUE_TOL = 1e-12  # N·m: the same arithmetic, reordered
RATE_TOL = 1e-6  # W: a central difference of V over h = 1e-6
PASSIVITY_TOL = 1e-9  # J per J handled: an exact claim, the plant's RK4 included
BOUND_TOL = 1e-12  # J


def _varying(t):
    """K(t) = 100 + 80 sin 3t [N·m/rad]: the stiffness swings, its change paid by the tank."""
    return 100.0 + 80.0 * math.sin(3.0 * t)


def _wave(n):
    a, w = 0.3 + 0.1 * np.arange(n), 1.0 + 0.4 * np.arange(n)
    return FunctionTrajectory(
        lambda t: a * np.sin(w * t), lambda t: a * w * np.cos(w * t), lambda t: -a * w * w * np.sin(w * t), n
    )


def test_joint_space_torque_matches_the_impedance_law_with_gravity():
    robot = pvfc.robots.rrpc_arm()
    reference = _wave(robot.nv)
    K, D = np.array([80.0, 60.0, 40.0, 20.0]), np.array([9.0, 7.0, 5.0, 3.0])
    controller = EnergyTankImpedance(robot, reference, stiffness=lambda t: K * (1 + t), damping=D)
    rng = np.random.default_rng(2)
    for t in (0.0, 0.7, 1.3):
        q, v = rng.uniform(-0.5, 0.5, 4), rng.uniform(-1.0, 1.0, 4)
        expected = (
            K * (1 + t) * (reference.position(t) - q) + D * (reference.velocity(t) - v) + robot.gravity(q)
        )
        np.testing.assert_allclose(controller.torque(q, v, t), expected, atol=TORQUE_TOL)
        action = controller.action(q, v, np.array([3.0]), t)
        np.testing.assert_allclose(action.torque, expected, atol=TORQUE_TOL)


def test_task_space_torque_is_the_jacobian_transpose_of_the_impedance_force():
    robot = pvfc.robots.scara()
    center = np.array([0.5, 0.2, 0.38])
    reference = FunctionTrajectory(
        lambda t: center + 0.1 * np.array([math.cos(t), math.sin(t), 0.0]),
        lambda t: 0.1 * np.array([-math.sin(t), math.cos(t), 0.0]),
        lambda t: -0.1 * np.array([math.cos(t), math.sin(t), 0.0]),
        3,
    )
    controller = EnergyTankImpedance(robot, reference, stiffness=500.0, damping=40.0, frame="tool")
    q, v, t = np.array([0.4, 0.9]), np.array([0.3, -0.2]), 0.4
    J = robot.frame_jacobian(q, "tool")
    x = robot.frame_position(q, "tool")
    force = 500.0 * (reference.position(t) - x) + 40.0 * (reference.velocity(t) - J @ v)
    np.testing.assert_allclose(controller.torque(q, v, t), J.T @ force, atol=1e-10)


def test_tank_rate_plus_the_springs_rate_is_the_storage_power():
    """ṡ (Ferraguti's rate) + dV/dt = −ẋᵀF − (1 − α)ẋᵀDẋ: the identity the passivity argument rests on."""
    robot = pvfc.robots.scara()
    reference = CircleTrajectory()
    controller = EnergyTankImpedance(robot, reference, stiffness=_varying, damping=15.0, tank_capacity=10.0)
    q, v, t, h = np.array([1.1, 0.2]), np.array([0.4, 0.9]), 0.3, 1e-6

    def spring(step):
        error = reference.position(t + step) - (q + step * v)
        return controller.spring_energy(error, controller.stiffness(t + step))

    spring_rate = (spring(h) - spring(-h)) / (2 * h)
    level = 6.0  # well below s_max − ds: α = 1
    rate = controller.tank_rate(q, v, level, t, 1e-8)  # K̇ by a forward difference over 10 ns
    storage = level + spring(0.0)
    x_t = math.sqrt(2 * storage)
    power = controller.action(q, v, np.array([x_t]), t).state_torque[0] * x_t
    np.testing.assert_allclose(rate + spring_rate, power, atol=RATE_TOL)
    assert controller.fill_gate(level) == 1.0


@pytest.mark.parametrize("mode", ["sampled", "adaptive"])
def test_passivity_under_pushes_and_a_swinging_stiffness(mode):
    """Storage ½q̇ᵀMq̇ + s + ½ẽᵀKẽ changes by the environment's work less what is dissipated, to 1e-9."""
    robot = pvfc.robots.scara()
    controller = EnergyTankImpedance(robot, CircleTrajectory(), stiffness=_varying, damping=20.0, tank=5.0)
    q0 = [1.1, 0.0]
    forces = [push(0.6, [2.0, 0.0]), ForceWindow(1.0, 1.4, (-2.0, 1.0))]
    settings = {"mode": mode} if mode == "sampled" else {"rtol": 1e-10, "atol": 1e-10}
    result = simulate(
        controller, q0, [0.0, 0.0], 2.0, flywheel_velocity=controller.start_state(q0), forces=forces,
        progress=False, **settings,
    )  # fmt: skip
    created = result.energy[-1] - result.energy[0] - result.external_work[-1]
    if mode == "sampled":
        created += controller.ledger.dissipated
        assert abs(controller.ledger.created) <= PASSIVITY_TOL * (controller.ledger.drawn + 1.0)
    assert abs(created) <= PASSIVITY_TOL * (np.abs(result.energy).max() + abs(result.external_work[-1]) + 1.0)


def test_an_empty_storage_in_continuous_time_ends_the_run_instead_of_making_energy():
    """A new user's run: a 0.1 J tank, a reference at 2 rad/s against 5 N·m·s/rad of plant friction.

    In continuous time x_t ran through 0 and H = ½x_t² grew to 1.5e17 J; now the run stops where
    H empties, naming t and the sampled loop, whose tank rule relaxes the spring and stays passive.
    """
    robot = pvfc.robots.scara()
    plant = PinocchioPlant(robot, friction=JointFriction(coulomb=(0.0, 0.0), viscous=(5.0, 5.0)))
    controller = EnergyTankImpedance(
        robot, CircleTrajectory(speed=2.0), stiffness=400.0, damping=40.0, tank_capacity=0.2, tank=0.1
    )
    q0, v0 = [1.0, 0.0], [0.0, 2.0]
    run = {"flywheel_velocity": controller.start_state(q0), "plant": plant, "progress": False}
    with pytest.raises(IntegrationError, match=r"ran empty at t = 0\.0\d+ s .*run it sampled"):
        simulate(controller, q0, v0, 3.0, mode="adaptive", **run)
    sampled = simulate(controller, q0, v0, 3.0, mode="sampled", **run)
    assert sampled.state_velocity["tank"].min() >= 0.0
    # the control work Σ τᵀΔq + ΔH: what the controller gave the robot beyond what it holds, never > 0
    assert sampled.control_work.max() <= PASSIVITY_TOL * (np.abs(sampled.energy).max() + 1.0)
    assert abs(controller.ledger.created) <= PASSIVITY_TOL * (controller.ledger.drawn + 1.0)


def test_explicit_euler_tank_creates_energy_where_the_consistent_one_does_not():
    robot = pvfc.robots.scara()
    created = {}
    for update in ("energy-consistent", "explicit"):
        controller = EnergyTankImpedance(
            robot, CircleTrajectory(), stiffness=_varying, damping=20.0, tank=5.0, tank_update=update
        )
        q0 = [1.1, 0.0]
        result = simulate(
            controller, q0, [0.0, 0.0], 2.0, flywheel_velocity=controller.start_state(q0), mode="sampled",
            forces=[push(0.6, [2.0, 0.0])], progress=False,
        )  # fmt: skip
        created[update] = (
            result.energy[-1] - result.energy[0] - result.external_work[-1] + controller.ledger.dissipated
        )
    assert abs(created["energy-consistent"]) <= PASSIVITY_TOL * 10.0
    assert abs(created["explicit"]) > 1e-4  # first order in dt: about 9e-3 J over 2 s at 1 kHz
    print(
        f"created at 1 kHz: consistent {created['energy-consistent']:+.2e} J, explicit {created['explicit']:+.2e} J"
    )


def test_an_empty_tank_refuses_the_stiffness_change_and_a_full_one_accepts_it():
    """The arm held off a fixed reference: a stiffer spring would store energy the tank must give."""
    robot = pvfc.robots.scara()
    rest = FunctionTrajectory(lambda t: np.zeros(2), lambda t: np.zeros(2), lambda t: np.zeros(2), 2)
    q, v, dt = np.array([0.2, 0.1]), np.zeros(2), 1e-3
    held = {}
    for level in (0.0, 5.0):
        controller = EnergyTankImpedance(robot, rest, stiffness=lambda t: 100.0 + 1000.0 * t, tank=level)
        controller.reset()
        for k in range(100):
            controller.step(q, v, dt, k * dt)
            assert controller.tank_level >= -BOUND_TOL
        held[level] = controller.held_stiffness
    np.testing.assert_allclose(held[0.0], 100.0, rtol=1e-12)  # refused: K stays at K(0)
    np.testing.assert_allclose(held[5.0], 100.0 + 1000.0 * 99 * dt, rtol=1e-12)  # paid: K(t) followed


def test_the_tank_never_goes_negative_and_saturates_at_its_capacity():
    robot = pvfc.robots.scara()
    reference = CircleTrajectory()
    low = EnergyTankImpedance(robot, reference, stiffness=_varying, damping=20.0, tank=0.05)
    q0 = [1.1, 0.0]
    low_run = simulate(
        low, q0, [0.0, 0.0], 2.0, flywheel_velocity=low.start_state(q0), mode="sampled", progress=False
    )
    assert low.ledger.debt <= BOUND_TOL and low.tank_level >= 0.0
    assert (
        abs(low_run.energy[-1] - low_run.energy[0] - low_run.external_work[-1] + low.ledger.dissipated)
        <= 1e-9
    )
    full = EnergyTankImpedance(robot, reference, stiffness=100.0, damping=20.0, tank_capacity=1.0, tank=1.0)
    levels = []
    full.reset(full.start_state(q0))
    q, v = np.array(q0), np.zeros(2)
    for k in range(300):  # the arm pushed hard against the damper: its dissipation fills the tank
        full.step(q, v, 1e-3, 1e-3 * k)
        levels.append(full.tank_level)
        v = np.array([3.0, -3.0])
        q = q + 1e-3 * v
    assert max(levels) <= 1.0 + BOUND_TOL
    assert full.ledger.dissipated > 0.0  # α fell to 0 and the overflow went out


@pytest.mark.parametrize(
    ("settings", "name", "error"),
    [
        ({"stiffness": -1.0}, "stiffness", InvalidParameterError),
        ({"stiffness": lambda t: float("nan")}, "stiffness", NonFiniteError),
        ({"stiffness": [1.0, 2.0, 3.0]}, "stiffness", InvalidParameterError),
        ({"damping": -0.5}, "damping", InvalidParameterError),
        ({"tank_capacity": 0.0}, "tank_capacity", InvalidParameterError),
        ({"tank": 20.0}, "tank", InvalidParameterError),
        ({"tank_smoothing": 11.0}, "tank_smoothing", InvalidParameterError),
        ({"tank_update": "rk4"}, "tank_update", InvalidParameterError),
    ],
)
def test_bad_settings_are_refused_by_name(settings, name, error):
    with pytest.raises(error, match=name):
        EnergyTankImpedance(pvfc.robots.scara(), CircleTrajectory(), **settings)


def test_a_reference_of_the_wrong_size_is_refused():
    with pytest.raises(InvalidParameterError, match="reference"):
        EnergyTankImpedance(pvfc.robots.scara(), CircleTrajectory(), frame="tool")  # 2 coordinates, not 3
    with pytest.raises(InvalidParameterError, match="Trajectory"):
        EnergyTankImpedance(pvfc.robots.scara(), lambda t: t)  # type: ignore[arg-type]


def test_task_space_tracker_is_passive_at_1_khz():
    robot = pvfc.robots.scara()
    center = np.array([0.5, 0.2, 0.38])
    reference = FunctionTrajectory(
        lambda t: center + 0.1 * np.array([math.cos(t), math.sin(t), 0.0]),
        lambda t: 0.1 * np.array([-math.sin(t), math.cos(t), 0.0]),
        lambda t: -0.1 * np.array([math.cos(t), math.sin(t), 0.0]),
        3,
    )
    controller = EnergyTankImpedance(
        robot,
        reference,
        stiffness=lambda t: 800.0 + 400.0 * math.sin(2.0 * t),
        damping=60.0,
        frame="tool",
        tank=3.0,
    )
    q0 = [0.4, 0.9]
    result = simulate(
        controller, q0, [0.0, 0.0], 1.5, flywheel_velocity=controller.start_state(q0), mode="sampled",
        forces=[push(0.7, [1.0, 0.5])], progress=False,
    )  # fmt: skip
    created = result.energy[-1] - result.energy[0] - result.external_work[-1] + controller.ledger.dissipated
    assert abs(created) <= PASSIVITY_TOL * (controller.ledger.drawn + controller.ledger.stored + 1.0)


def test_a_clock_that_does_not_advance_is_refused_and_a_limited_sample_counted_once():
    """Driven without t (t = 0 every sample) the tank went to −6e-6 J; and scaled_samples counted a
    sample twice when the tank both refused the stiffness change and scaled the drag (5973 of 3000)."""
    robot = pvfc.robots.scara()
    controller = EnergyTankImpedance(
        robot, CircleTrajectory(speed=2.0), stiffness=_varying, damping=20.0, tank_capacity=0.05, tank=0.0
    )
    q, v = np.array([1.0, 0.0]), np.array([0.0, 0.0])
    controller.reset(None)
    controller.step(q, v, 1e-3)
    with pytest.raises(InvalidParameterError, match=r"t = 0 s is not after the last sample's t = 0 s"):
        controller.step(q, v, 1e-3)
    run = simulate(
        controller, q, v, 1.0, flywheel_velocity=controller.start_state(q), mode="sampled", progress=False
    )
    ledger = controller.ledger
    assert 0 < ledger.scaled_samples <= ledger.samples  # an empty tank limits samples, each once
    assert run.state_velocity["tank"].min() >= 0.0
