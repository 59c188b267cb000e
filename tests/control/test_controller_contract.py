"""The Controller contract: every controller honours it, and the loop needs nothing else."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.control import DCCL, ControlAction, Controller, ReferenceVelocityControl, StaticController
from pvfc.fields import CircleTrajectory, JointCircleField, TwoTaskField
from pvfc.simulation import PinocchioPlant, PlantStep, push, simulate


def shipped_controllers() -> dict[str, Controller]:
    robot = load_robot("scara")
    return {
        "PVFC": pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1, speed_gain=0.3),
        "DCCL": DCCL(robot, CircleTrajectory(speed=1.0)),
        "law (20)": ReferenceVelocityControl(robot, JointCircleField()),
    }


@pytest.mark.parametrize("name", ["PVFC", "DCCL", "law (20)"])
def test_action_has_the_contracts_shapes(name, rng):
    controller = shipped_controllers()[name]
    n, m = controller.robot.nv, len(controller.state_names)
    assert controller.state_inertia.shape == (m,)
    q, v = rng.normal(size=n), rng.normal(size=n)
    action = controller.action(q, v, np.full(m, 1.5), 0.3)
    assert isinstance(action, ControlAction)
    assert action.torque.shape == (n,) and action.state_torque.shape == (m,)
    controller.reset(np.full(m, 1.5))
    np.testing.assert_array_equal(controller.state, np.full(m, 1.5))
    tau = controller.step(q, v, 1e-3, 0.3)
    np.testing.assert_array_equal(tau, action.torque)  # the first sample holds the law's torque
    np.testing.assert_array_equal(controller.last_state_torque, action.state_torque)


def test_baselines_have_no_flywheel():
    for name in ("DCCL", "law (20)"):
        controller = shipped_controllers()[name]
        assert isinstance(controller, StaticController)
        assert controller.state_names == () and controller.state.shape == (0,)
        assert controller.ledger is None and controller.state_energy(controller.state) == 0.0


def test_pvfc_torque_is_pure_and_the_step_owns_the_flywheel(rng):
    """torque() leaves no trace: it gives the same τ̄ before and after steps, which move only the flywheel."""
    controller = shipped_controllers()["PVFC"]
    q, v = np.array([2.0, 0.3]), np.array([1.0, 2.0])
    before = controller.torque(q, v, 0.7)
    controller.reset(0.7)
    for _ in range(3):
        controller.step(q, v, 1e-3)
        controller.settle(q + 1e-3 * v)
    assert controller.flywheel_velocity != 0.7  # the step moved its own state
    np.testing.assert_array_equal(controller.torque(q, v, 0.7), before)
    np.testing.assert_array_equal(controller.law.torque(q, v, 0.7), before)
    assert controller.flywheel.law is controller.law  # the wrapper calls the law, not its owner


class Damper(StaticController):
    """A user's own law: τ = −D q̇, which can only take energy out."""

    def __init__(self, robot: pvfc.Robot, damping: float):
        self.robot, self.damping = robot, damping

    def torque(self, q, v, t=0.0):
        return -self.damping * np.asarray(v)


@pytest.mark.parametrize("mode", ["adaptive", "sampled"])
def test_a_users_controller_runs_in_the_loop(mode):
    """Through the contract alone: k̄ − k̄(0) = ∫τ_eᵀq̇ + ∫τᵀq̇, the damper's share negative."""
    robot = load_robot("scara")
    controller = Damper(robot, damping=2.0)
    result = simulate(
        controller, [0.5, 0.0], [1.0, -1.0], 2.0, mode=mode, forces=[push(1.0, [0.5, 0.0])], progress=False
    )
    assert result.flywheel_velocity is None and result.state_velocity == {}
    assert np.all(np.isnan(result.beta))
    damper_work = result.energy[-1] - result.energy[0] - result.external_work[-1]
    assert damper_work < 0.0  # the damper took energy out
    np.testing.assert_allclose(damper_work, result.control_work[-1], rtol=1e-6, atol=1e-9)


class CountingPlant(PinocchioPlant):
    """A user's plant: the Pinocchio plant, counting the steps it is asked for."""

    def step(self, q, v, tau, dt, substeps=1) -> PlantStep:
        object.__setattr__(self, "calls", getattr(self, "calls", 0) + 1)
        return super().step(q, v, tau, dt, substeps)


def test_the_sampled_loop_steps_the_plant_once_per_period():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    plant = CountingPlant(robot)
    simulate(controller, [np.pi, 0.0], [1.0, 0.0], 0.5, plant=plant, mode="sampled", progress=False)
    assert plant.calls == 500  # 0.5 s at 1 kHz, no force window to split a period


def test_a_plant_that_only_steps_is_refused_in_adaptive_mode():
    pytest.importorskip("mujoco")
    from pvfc.simulation.mujoco_plant import MuJoCoPlant

    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    with pytest.raises(pvfc.InvalidParameterError, match="MuJoCoPlant steps itself"):
        simulate(controller, [np.pi, 0.0], [1.0, 0.0], 0.5, plant=MuJoCoPlant(robot), progress=False)


def stateful_controllers() -> dict[str, Controller]:
    """The controllers that keep something of a sample until the next one settles it."""
    from pvfc.control import EnergyTankImpedance, PassiveDS
    from pvfc.fields import SuspendedCurveField, figure_eight

    robot = load_robot("scara")
    curve = SuspendedCurveField(figure_eight([0.0, 1.2], 0.8, 0.4), speed=1.0, gain=4.0, robot=robot)
    return {
        "PVFC": pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1, speed_gain=0.3),
        "SuspendedPVFC": pvfc.SuspendedPVFC(robot, curve, energy=10.0, gamma=1.0, speed_gain=0.5),
        "PassiveDS": PassiveDS(robot, JointCircleField(normal_gain=3.0)),
        "EnergyTankImpedance": EnergyTankImpedance(robot, CircleTrajectory(), stiffness=100.0, damping=20.0),
    }


@pytest.mark.parametrize("name", ["PVFC", "SuspendedPVFC", "PassiveDS", "EnergyTankImpedance"])
def test_a_measurement_refilled_in_place_is_a_fresh_one(name):
    """A robot's interface refills one q and one q̇ array each cycle: the controller must keep copies.

    The same 50 samples, once in fresh arrays and once in one pair refilled in place: the torques,
    the state and the ledger are the same (a controller that kept the caller's q paid for no motion).
    """
    path = [(np.array([1.0 + 0.002 * k, 0.3 - 0.001 * k]), np.array([2.0, -1.0])) for k in range(50)]
    runs = {}
    for refilled in (False, True):
        controller = stateful_controllers()[name]
        controller.reset(None)
        q, v = np.empty(2), np.empty(2)
        torques = []
        for k, (q_k, v_k) in enumerate(path):
            if refilled:
                q[:], v[:] = q_k, v_k
            else:
                q, v = q_k.copy(), v_k.copy()
            controller.settle(q)
            torques.append(controller.step(q, v, 1e-3, 1e-3 * k).copy())
        runs[refilled] = (np.array(torques), controller.state.copy(), controller.ledger.as_dict())
    np.testing.assert_array_equal(runs[True][0], runs[False][0])
    np.testing.assert_array_equal(runs[True][1], runs[False][1])
    assert runs[True][2] == runs[False][2]
    assert any(value != 0.0 for value in runs[False][2].values())  # the ledger booked the motion


@pytest.mark.parametrize("name", ["PVFC", "SuspendedPVFC", "PassiveDS", "EnergyTankImpedance"])
def test_a_run_given_no_start_state_starts_where_the_controller_says(name):
    """simulate's default is the controller's start_state: a tank at its tank= level (a 0 emptied it).

    The state is p positions then one velocity per state name; the run records those velocities.
    """
    controller = stateful_controllers()[name]
    q0 = np.array([1.1, 0.2])
    start = controller.start_state(q0)
    p = len(controller.state_position_names)
    assert start.shape == (p + len(controller.state_names),)
    run = simulate(controller, q0, np.zeros(2), 0.01, mode="sampled", output_rate=1000.0, progress=False)
    recorded = np.array([run.state_velocity[name][0] for name in controller.state_names])
    np.testing.assert_allclose(recorded, start[p:], rtol=1e-12)
    if name in ("PassiveDS", "EnergyTankImpedance"):
        assert start[0] > 0.0  # half full by default, not empty
        fresh = stateful_controllers()[name]
        fresh.reset(None)
        fresh.settle(q0)  # the fixed-rate loop's own default start at q0: the same state
        np.testing.assert_allclose(fresh.state, start, rtol=1e-12)


@pytest.mark.parametrize("name", ["PassiveDS", "EnergyTankImpedance"])
def test_a_start_state_beyond_the_tank_is_refused_in_both_modes(name):
    """flywheel_velocity=[10] put 50 J in a 10 J tank in an adaptive run (the sampled reset refused it);
    a negative x_t squared to a storage in a reset but ran away in continuous time (H to 4e11 J)."""
    controller = stateful_controllers()[name]
    for mode in ("adaptive", "sampled"):
        for velocity, match in (
            ([10.0], r"= \[10.0\].*tank_capacity = 10 J"),
            ([-1.0], r"= \[-1.0\]; expected \[x_t\], one finite x_t = √\(2H\) ≥ 0"),
        ):
            with pytest.raises(
                pvfc.InvalidParameterError, match=r"flywheel_velocity \(the state \('tank',\)\) " + match
            ):
                simulate(
                    controller,
                    [1.0, 0.0],
                    [0.0, 0.0],
                    0.1,
                    flywheel_velocity=velocity,
                    mode=mode,
                    progress=False,
                )


@pytest.mark.parametrize("name", ["PassiveDS", "EnergyTankImpedance"])
def test_a_tank_controllers_action_takes_its_one_coordinate_only(name):
    """A two-entry state was read for its first entry, the second ignored."""
    controller = stateful_controllers()[name]
    with pytest.raises(pvfc.DimensionError, match=r"action: state has shape \(2,\); expected \(1,\)"):
        controller.action(np.array([1.0, 0.0]), np.zeros(2), np.array([1.0, 2.0]), 0.0)
