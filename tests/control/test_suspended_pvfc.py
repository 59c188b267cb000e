"""PVFC on the suspended system (q, s): Lemma 1, Theorem 1 and its rate, the fixed-rate loop's account."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
from pvfc.control import suspended_robot
from pvfc.errors import InvalidParameterError
from pvfc.fields import SuspendedCurveField, figure_eight
from pvfc.simulation import ForceWindow, SimulationResult, push, simulate

CURVE = figure_eight([0.0, 1.2], 0.8, 0.4)


def _scara_controller(**options):
    robot = load_robot("scara")
    field = SuspendedCurveField(CURVE, speed=1.0, gain=4.0, robot=robot)
    return pvfc.SuspendedPVFC(robot, field, **{"energy": 8.0, "gamma": 1.0, **options})


def test_the_suspended_system_is_the_robot_plus_a_free_mass(rng):
    """M̄ = M(q) ⊕ m_s, and s feels no Coriolis or gravity force: by Pinocchio on the built model."""
    robot = load_robot("panda")
    suspended = suspended_robot(robot, 0.7)
    assert suspended.nv == robot.nv + 1
    for _ in range(3):
        q, v = rng.uniform(-1, 1, 7), rng.normal(size=7)
        q_bar, v_bar = np.r_[q, rng.normal()], np.r_[v, rng.normal()]
        M_bar = pin.crba(suspended.model, suspended.data, suspended.to_pinocchio(q_bar))
        expected = np.zeros((8, 8))
        expected[:7, :7] = pin.crba(robot.model, robot.data, robot.to_pinocchio(q))
        expected[7, 7] = 0.7
        np.testing.assert_allclose(M_bar, expected, atol=1e-12)
        nle = pin.nonLinearEffects(suspended.model, suspended.data, suspended.to_pinocchio(q_bar), v_bar)
        np.testing.assert_allclose(
            nle,
            np.r_[pin.nonLinearEffects(robot.model, robot.data, robot.to_pinocchio(q), v), 0.0],
            atol=1e-9,
        )


def test_the_coupling_does_no_work_on_the_suspended_system(rng):
    """The skew structure of (16) (Section IV-A): τ̄ᵀ[q̇; ṡ; ẋ_F] = 0, the torque being all coupling here."""
    controller = _scara_controller()
    for _ in range(10):
        q, v = rng.uniform(-1, 1, 2) + [0, 1.2], rng.normal(size=2)
        s, s_dot, x_F = rng.uniform(0, 7), rng.normal(), rng.uniform(0.5, 3)
        tau_bar = controller.torque(q, v, s, s_dot, x_F)
        assert abs(tau_bar @ np.r_[v, s_dot, x_F]) <= 1e-12 * np.abs(tau_bar).sum() * (1 + np.abs(v).sum())


def test_the_coupling_does_no_work_with_gravity_on_the_panda(rng):
    robot = load_robot("panda")
    ready = np.array((0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785))
    hand = robot.frame_pose(ready, "panda_hand")
    curve = figure_eight(hand.translation, 0.12, 0.06, axes=[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    field = SuspendedCurveField(curve, speed=0.1, gain=10.0, robot=robot, frame="panda_hand", posture=ready)
    controller = pvfc.SuspendedPVFC(robot, field, parameter_inertia=0.1, energy=2.0, gamma=2.5)
    for _ in range(3):
        q_bar = np.r_[ready + rng.normal(size=7) * 0.05, rng.uniform(0, 6)]
        v_bar = np.r_[rng.normal(size=7) * 0.2, rng.normal()]
        x_F = rng.uniform(0.5, 2.0)
        coupling = controller.law.split_torque(q_bar, v_bar, x_F).coupling  # τ̄ less g(q)
        assert abs(coupling @ np.r_[v_bar, x_F]) <= 1e-12 * np.abs(coupling).sum()


def test_lemma_1_the_inverse_dynamics_term_is_normal_to_the_field(rng):
    """w̄ᵀV̄ = 0 (eq. 26) on the suspended system, where V_F is built to meet eq. (9)."""
    controller = _scara_controller()
    for _ in range(10):
        q_bar = np.r_[rng.uniform(-1, 1, 2) + [0, 1.2], rng.uniform(0, 7)]
        v_bar = rng.normal(size=3)
        aug = controller.law.augmented(q_bar, v_bar, rng.uniform(0.5, 3.0))
        assert abs(aug.w_bar @ aug.V_bar) <= 1e-12 * np.abs(aug.w_bar).sum() * np.abs(aug.V_bar).sum()
        assert 0.5 * aug.V_bar @ aug.M_bar @ aug.V_bar == pytest.approx(controller.energy, rel=1e-12)


def test_theorem_1_the_energy_changes_only_by_the_pushes_work():
    controller = _scara_controller()
    q0 = CURVE.point(1.0)
    rng = np.random.default_rng(3)
    starts = np.sort(rng.uniform(0.0, 5.0, 3))
    pushes = [
        ForceWindow(t, t + rng.uniform(0.05, 0.3), tuple(rng.normal(scale=5.0, size=2))) for t in starts
    ]
    result = simulate(
        controller,
        q0,
        [0.0, 0.0],
        6.0,
        flywheel_velocity=[0.0, controller.flywheel_velocity_on_field(q0, 1.0)],
        forces=pushes,
        progress=False,
    )
    assert abs(result.external_work[-1]) > 0.1  # the pushes did something
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(balance).max() <= 1e-8 * result.energy.max()
    # k̄ counts s: ½m_s ṡ² is in it
    k = [
        controller.kinetic_energy(q, v, s_dot, x_F)
        for q, v, s_dot, x_F in zip(
            result.q,
            result.v,
            result.state_velocity["curve_parameter"],
            result.state_velocity["flywheel"],
            strict=True,
        )
    ]
    np.testing.assert_allclose(result.energy, k, rtol=1e-12)


def test_sampled_loop_pays_exactly_and_the_report_adds_up():
    controller = _scara_controller()
    q0 = CURVE.point(1.0)
    result = simulate(
        controller,
        q0,
        [0.0, 0.0],
        6.0,
        flywheel_velocity=[0.0, controller.flywheel_velocity_on_field(q0, 1.0)],
        forces=[push(2.0, [0.5, 0.2]), push(4.0, [-0.3, 0.4])],
        mode="sampled",
        progress=False,
    )
    report = result.meta["energy_report"]
    scale = result.energy.max()
    assert abs(report["coupling"]) <= 1e-10 * scale
    assert abs(report["plant_clipping"]) <= 1e-10 * scale
    assert report["environment"] == pytest.approx(result.energy[-1] - result.energy[0], rel=1e-8)
    # s advanced as its own mass under the held τ_s: its recorded position integrates its velocity
    s, s_dot = result.state_position["curve_parameter"], result.state_velocity["curve_parameter"]
    assert np.abs(np.diff(s) - 0.5 * (s_dot[1:] + s_dot[:-1]) * np.diff(result.t)).max() < 1e-3


def test_theorem_1_rate_carries_over():
    """√W_β decays at 2γβĒ near the equilibrium, on (q, s, x_F) as on (q, x_F)."""
    gamma, energy = 0.05, 10.0
    controller = _scara_controller(gamma=gamma, energy=energy)
    law = controller.law
    q0, s0 = CURVE.point(0.5) + [0.01, 0.0], 0.5
    V_bar = law.augmented(np.r_[q0, s0], np.zeros(3), 0.0).V_bar
    start = 1.2 * V_bar + np.array([0.02, -0.01, 0.01, 0.0])
    result = simulate(
        pvfc.SuspendedPVFC(
            controller.robot, controller.field, energy=energy, gamma=gamma, curve_parameter=s0
        ),
        q0,
        start[:2],
        3.0,
        flywheel_velocity=start[2:],
        output_rate=200.0,
        progress=False,
    )
    beta = result.beta[0]
    np.testing.assert_allclose(result.beta, beta, rtol=1e-9)
    s, s_dot, x_F = (
        result.state_position["curve_parameter"],
        result.state_velocity["curve_parameter"],
        result.state_velocity["flywheel"],
    )
    W = []
    for k in range(result.t.size):
        aug = law.augmented(np.r_[result.q[k], s[k]], np.r_[result.v[k], s_dot[k]], x_F[k])
        e = aug.q_bar_dot - beta * aug.V_bar
        W.append(0.5 * e @ aug.M_bar @ e)
    W = np.array(W)
    window = (W < 1e-2 * W[0]) & (W > 1e-14 * W[0])
    assert window.sum() > 20
    slope = np.polyfit(result.t[window], 0.5 * np.log(W[window]), 1)[0]
    assert -slope == pytest.approx(2 * gamma * beta * energy, rel=0.03)


def test_results_keep_s_through_a_file(tmp_path):
    controller = _scara_controller()
    q0 = CURVE.point(1.0)
    result = simulate(
        controller, q0, [0.0, 0.0], 1.0, flywheel_velocity=[0.0, 2.0], mode="sampled", progress=False
    )
    loaded = SimulationResult.load(result.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(
        loaded.state_position["curve_parameter"], result.state_position["curve_parameter"]
    )
    np.testing.assert_array_equal(loaded.state_velocity["flywheel"], result.state_velocity["flywheel"])
    assert result.state_position["curve_parameter"][0] == pytest.approx(1.0, abs=1e-9)  # nearest to Q(1)


def test_pvfc_refuses_a_suspended_field_and_says_which_controller():
    robot = load_robot("scara")
    field = SuspendedCurveField(CURVE, robot=robot)
    with pytest.raises(InvalidParameterError, match="SuspendedPVFC"):
        pvfc.PVFC(robot, field, energy=5.0)
    with pytest.raises(InvalidParameterError, match="parameter_inertia"):
        pvfc.SuspendedPVFC(robot, field, energy=5.0, parameter_inertia=0.0)
    with pytest.raises(InvalidParameterError, match="SuspendedCurveField"):
        pvfc.SuspendedPVFC(robot, pvfc.fields.JointCircleField(), energy=5.0)  # type: ignore[arg-type]
    assert math.isfinite(pvfc.SuspendedPVFC(robot, field, energy=5.0).energy)


def test_a_self_crossing_spline_through_the_users_points_is_traced():
    """A bow tie through four points (it crosses itself at the middle) in joint space."""
    from pvfc.fields import SplineCurve

    robot = load_robot("scara")
    points = np.array([[0.5, 1.7], [0.5, 0.7], [-0.5, 1.7], [-0.5, 0.7]])  # the path crosses at (0, 1.2)
    curve = SplineCurve(points)
    field = SuspendedCurveField(curve, speed=1.0, gain=4.0, robot=robot)
    controller = pvfc.SuspendedPVFC(robot, field, energy=10.0, gamma=1.0, speed_gain=0.5, curve_parameter=0.0)
    q0 = curve.point(0.0)
    result = simulate(
        controller,
        q0,
        [0.0, 0.0],
        12.0,
        flywheel_velocity=[0.0, controller.flywheel_velocity_on_field(q0, 0.0)],
        mode="sampled",
        progress=False,
    )
    late = result.t > 4.0
    assert np.abs(result.contour_error[late]).max() < 2e-3
    s = result.state_position["curve_parameter"]
    assert s[-1] > 2 * (2 * math.pi)  # at least two laps, each through the crossing twice
    assert np.all(np.diff(s[late]) > 0.0)  # always forward along the curve


def test_simulate_batch_refuses_a_suspended_controller_by_name():
    from pvfc.simulation import simulate_batch

    controller = _scara_controller()
    with pytest.raises(InvalidParameterError, match="SuspendedPVFC"):
        simulate_batch(controller, np.zeros((2, 2)), np.zeros((2, 2)), 1.0)  # type: ignore[arg-type]


def test_an_outage_stops_s_in_both_modes_and_a_number_is_the_flywheels_velocity():
    from pvfc.simulation import Outage

    controller = _scara_controller()
    q0 = CURVE.point(1.0)
    runs = {
        mode: simulate(
            controller,
            q0,
            [0.0, 0.0],
            2.0,
            flywheel_velocity=controller.flywheel_velocity_on_field(q0, 1.0),  # a number: ẋ_F's
            outages=[Outage(1.0, 1.5)],
            mode=mode,
            progress=False,
        )
        for mode in ("adaptive", "sampled")
    }
    for run in runs.values():
        assert run.state_velocity["curve_parameter"][0] == 0.0  # ṡ starts at rest
        s = run.state_position["curve_parameter"]
        off = (run.t > 1.02) & (run.t < 1.48)
        assert np.ptp(s[off]) == pytest.approx(0.0, abs=1e-12)  # the controller is off: s holds
        assert np.ptp(s) > 0.1  # and moves otherwise
    adaptive, sampled = runs["adaptive"], runs["sampled"]
    np.testing.assert_allclose(
        adaptive.state_position["curve_parameter"], sampled.state_position["curve_parameter"], atol=5e-3
    )


def test_torque_limits_saturate_the_joints_without_overflow_warnings():
    import warnings

    controller = _scara_controller(torque_limit=[3.0, 3.0])
    q0 = CURVE.point(1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = simulate(
            controller, q0, [0.0, 0.0], 1.0, flywheel_velocity=4.0, mode="sampled", progress=False
        )
    assert np.abs(result.tau).max() <= 3.0 + 1e-12
    assert np.isclose(np.abs(result.tau).max(), 3.0)  # it did saturate
    assert abs(result.meta["energy_report"]["coupling"]) < 1e-10 * result.energy.max()


def test_suggest_energy_takes_a_suspended_field_and_covers_every_s():
    robot = load_robot("scara")
    field = SuspendedCurveField(CURVE, speed=1.0, gain=4.0, robot=robot)
    lower, upper = [-1.1, 0.5], [1.1, 1.9]
    suggestion = pvfc.suggest_energy(robot, field, lower, upper, parameter_inertia=2.0, samples=300)
    controller = pvfc.SuspendedPVFC(robot, field, energy=suggestion.energy, parameter_inertia=2.0)
    assert controller.suggest_energy(lower, upper, samples=300).energy == suggestion.energy
    # the peak is ½V̄ᵀ(M ⊕ m_s)V̄ somewhere in the box, and no sample of the box or curve exceeds it
    rng = np.random.default_rng(5)
    for _ in range(200):
        q_bar = np.r_[rng.uniform(lower, upper), rng.uniform(0.0, 2 * math.pi)]
        V = field.value(q_bar)
        kinetic = 0.5 * V[:2] @ robot.mass_matrix(q_bar[:2]) @ V[:2] + 0.5 * 2.0 * V[2] ** 2
        assert kinetic <= suggestion.peak * (1 + 1e-9)
    assert suggestion.peak_configuration.shape == (3,)
    with pytest.raises(pvfc.DimensionError, match="written for 2 coordinates"):
        pvfc.suggest_energy(load_robot("panda"), pvfc.fields.JointCircleField())
