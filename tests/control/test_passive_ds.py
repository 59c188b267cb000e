"""PassiveDS (Kronander & Billard 2016): torques against a transcription of the authors' C++, its tank, its passivity."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pvfc
from pvfc.control.passive_ds import PassiveDS
from pvfc.errors import InvalidParameterError, PVFCError
from pvfc.fields import CircleContour, FunctionField, JointCircleField
from pvfc.simulation import ForceWindow, format_energy_report, push, simulate

TORQUE_TOL = 1e-12  # N·m: the same arithmetic, reordered
PASSIVITY_TOL = 1e-9  # J per J handled: what an exact claim allows (the plant's RK4 included)
BOUND_TOL = 1e-12  # J: the tank's level at its bounds

SECTION_VI_FIELD = JointCircleField(normal_gain=3.0)  # the circle field of the Section VI scenario


# ---------------------------------------------------------------- a plain transcription of the C++
def _rise(val, lo, hi):
    if val >= hi:
        return 1.0
    if val < lo:
        return 0.0
    T = 2 * (hi - lo)
    return 0.5 + 0.5 * math.sin(2 * math.pi * (val - lo) / T - math.pi * 0.5)


def _fall(val, hi, lo):
    if val >= lo:
        return 0.0
    if val < hi:
        return 1.0
    T = 2 * (lo - hi)
    return 0.5 + 0.5 * math.sin(2 * math.pi * (val - lo) / T - math.pi * 0.5)


def _orthonormalize(basis):
    basis = basis.copy()
    basis[:, 0] /= np.linalg.norm(basis[:, 0])
    for i in range(1, basis.shape[0]):
        for j in range(i):
            basis[:, i] -= basis[:, j].dot(basis[:, i]) * basis[:, j]
        basis[:, i] /= np.linalg.norm(basis[:, i])
    return basis


def _update_passive(vel, ref_vel, s, basis, l0, l1, s_max, ds, dz):
    """PassiveDSController::UpdatePassive(vel, ref_vel, dt) with ref_vel all non-conservative: (F, ṡ, basis)."""
    if np.linalg.norm(ref_vel) > 1e-6:
        basis = basis.copy()
        basis[:, 0] = ref_vel
        basis = _orthonormalize(basis)
    eig = np.diag([l0] + [l1] * (len(vel) - 1))
    damping = basis @ eig @ basis.T
    out = -damping @ vel
    z = vel.dot(ref_vel)
    if abs(z) < 0.01:
        z = 0.0
    beta_r = 1 - _rise(z, 0.0, 0.0 + dz) * _fall(s, 0.0, 0.0 + ds)  # SmoothRise2d(0, dz, 0, ds)
    h1 = _rise(z, 0.0 - dz, 0.0) * _fall(s, 0.0, 0.0 + ds)  # SmoothRiseFall2d(0, 0, dz, 0, s_max, ds)
    h2 = _fall(z, 0.0, 0.0 + dz) * _rise(s, s_max - ds, s_max)
    beta_s = 1.0 - h1 - h2
    alpha = _rise(s, 0.0, ds) * _fall(s, s_max - ds, s_max)  # SmoothRiseFall(0, ds, s_max − ds, s_max)
    out += l0 * beta_r * ref_vel
    sdot = alpha * vel @ damping @ vel - beta_s * l0 * z
    return out, sdot, basis


def _circle_arm():
    """A 4-joint arm with gravity and a bounded field that turns joints 1–2 and pulls 3–4 home."""
    robot = pvfc.robots.rrpc_arm()
    field = FunctionField(
        lambda q: np.tanh(np.array([-q[1] + q[0] * (1 - q[0] ** 2 - q[1] ** 2), q[0], -q[2], 0.3 - q[3]])),
        dimension=4,
    )
    return robot, field


@pytest.mark.parametrize("level", [10.0, 9.5, 5.0, 0.4, 0.0])
def test_joint_space_torque_and_tank_rate_match_a_transcription_of_the_authors_code(level):
    robot, field = _circle_arm()
    rng = np.random.default_rng(3)
    controller = PassiveDS(
        robot, field, damping_along=30.0, damping_across=12.0, tank_smoothing=1.0, drive_smoothing=0.05
    )
    for _ in range(5):
        q, v = rng.uniform(-0.6, 0.6, 4), rng.uniform(-1.0, 1.0, 4)
        parts = controller.parts(q, v, level)
        force, sdot, _ = _update_passive(v, field.value(q), level, np.eye(4), 30.0, 12.0, 10.0, 1.0, 0.05)
        expected = force + robot.gravity(q)
        np.testing.assert_allclose(
            parts.gravity + parts.damping_torque + parts.drive_torque, expected, atol=TORQUE_TOL
        )
        np.testing.assert_allclose(controller.tank_rate(parts), sdot, atol=TORQUE_TOL)
        action = controller.action(q, v, np.array([math.sqrt(2 * level)]))
        np.testing.assert_allclose(action.torque, expected, atol=TORQUE_TOL)


def test_damping_has_f_as_its_first_eigenvector_and_keeps_its_basis_where_f_vanishes():
    robot = pvfc.robots.scara()
    f = np.array([0.3, -0.4])
    field = FunctionField(lambda q: f * np.tanh(10 * (q[0] - 0.5)), dimension=2)  # 0 at q₁ = 0.5
    controller = PassiveDS(robot, field, damping_along=40.0, damping_across=5.0)
    q, v = np.array([1.0, 0.2]), np.array([0.5, 0.1])
    controller.reset()
    controller.step(q, v, 1e-3)
    direction = field.value(q) / np.linalg.norm(field.value(q))
    D = controller.parts(q, v, 5.0).damping
    np.testing.assert_allclose(D, 5.0 * np.eye(2) + 35.0 * np.outer(direction, direction), atol=TORQUE_TOL)
    kept = controller.parts(np.array([0.5, 0.2]), v, 5.0)  # ‖f‖ = 0: the last basis, as the code's MINSPEED
    np.testing.assert_allclose(kept.damping, D, atol=TORQUE_TOL)


def test_task_space_torque_is_the_jacobian_transpose_of_the_transcribed_force():
    robot = pvfc.robots.scara()
    contour = CircleContour([0.5, 0.2, 0.38], 0.15, speed=0.3)
    controller = PassiveDS(robot, contour, frame="tool", damping_along=200.0, damping_across=80.0)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, v = rng.uniform(-1.0, 1.0, 2), rng.uniform(-1.0, 1.0, 2)
        J = robot.frame_jacobian(q, "tool")
        x, x_dot = robot.frame_position(q, "tool"), J @ v
        force, sdot, _ = _update_passive(
            x_dot, contour.velocity(x), 7.0, np.eye(3), 200.0, 80.0, 10.0, 1.0, 0.0
        )
        parts = controller.parts(q, v, 7.0)
        np.testing.assert_allclose(parts.damping_torque + parts.drive_torque, J.T @ force, atol=1e-10)
        np.testing.assert_allclose(controller.tank_rate(parts), sdot, atol=1e-10)


# ---------------------------------------------------------------- passivity
def _balance(result, controller):
    """(created, scale): ΔK + Δs − W_env + dissipated, and the energy handled, from the run and the ledger."""
    created = result.energy[-1] - result.energy[0] - result.external_work[-1] + controller.ledger.dissipated
    scale = controller.ledger.drawn + controller.ledger.stored + abs(result.external_work[-1]) + 1.0
    return created, scale


def test_sampled_tank_creates_no_energy_and_explicit_euler_does():
    """1 kHz on the true states, a lossless setting (α = β = 1, no dead band): ΔK + Δs = W_env exactly.

    The published explicit Euler tank books dt·ṡ at the sample instead of the held torque's work: it
    creates energy at first order in dt, shown here beside the energy-consistent update's rounding.
    """
    robot = pvfc.robots.scara()
    created = {}
    for update in ("energy-consistent", "explicit"):
        controller = PassiveDS(
            robot, SECTION_VI_FIELD, tank_capacity=1000.0, tank=500.0, tank_smoothing=0.0, dead_band=0.0,
            tank_update=update,
        )  # fmt: skip
        result = simulate(
            controller, [1.2, 0.0], [0.0, 0.0], 2.0, flywheel_velocity=controller.initial_state, mode="sampled",
            forces=[push(1.0, [1.5, -0.5])], progress=False,
        )  # fmt: skip
        assert controller.ledger.dissipated == 0.0  # α = β_s = 1: the continuous law is lossless
        created[update], scale = _balance(result, controller)
    assert abs(created["energy-consistent"]) <= PASSIVITY_TOL * scale
    assert created["explicit"] > 1e3 * PASSIVITY_TOL * scale  # the published update's violation
    print(
        f"energy created at 1 kHz: consistent {created['energy-consistent']:+.2e} J, explicit {created['explicit']:+.2e} J"
    )


def test_sampled_passivity_with_the_published_gates_under_pushes():
    """Default gains, the tank full as the code starts it: storage change ≤ the environment's work, to 1e-9."""
    robot = pvfc.robots.scara()
    controller = PassiveDS(robot, SECTION_VI_FIELD)
    forces = [push(0.5, [2.0, 0.0]), ForceWindow(1.2, 1.6, (-3.0, 1.0))]
    result = simulate(
        controller, [1.2, 0.0], [0.0, 0.0], 2.5, flywheel_velocity=controller.initial_state, mode="sampled",
        forces=forces, progress=False,
    )  # fmt: skip
    created, scale = _balance(result, controller)
    assert abs(created) <= PASSIVITY_TOL * scale
    storage_change = result.energy[-1] - result.energy[0]
    assert storage_change <= result.external_work[-1] + PASSIVITY_TOL * scale
    assert controller.ledger.dissipated > 0.0
    # the energy report covers the tank: its coupling line is the law's net
    report = result.meta["energy_report"]
    np.testing.assert_allclose(report["coupling"], -controller.ledger.dissipated, atol=PASSIVITY_TOL * scale)
    assert abs(report["discretization"]) <= PASSIVITY_TOL * scale
    assert report["tank_dissipated"] == controller.ledger.dissipated > 0.0
    assert abs(report["tank_created"]) <= PASSIVITY_TOL * scale
    # and its summary speaks of the tank: no flywheel, no coupling law (16)
    lines = format_energy_report(report, controller.tank_update)
    assert lines[0] == "  energy report (energy-consistent tank update) [J]:"
    assert not [line for line in lines if "flywheel" in line or "(16)" in line]
    dissipated = [line for line in lines if "dissipated by the controller (≥ 0)" in line]
    assert len(dissipated) == 1 and float(dissipated[0].split()[-1]) == pytest.approx(
        report["tank_dissipated"], rel=1e-3
    )


def test_continuous_law_is_passive_without_the_dead_band_and_is_not_with_it():
    """Adaptive runs: the code's dead band applies β_R λ1 f_r while booking z = 0; a slow field lives in it.

    With |f| = 0.05 rad/s, z = ẋᵀf ≈ 0.0025 < 0.01 all along: the drive puts λ1 z ≈ 0.05 W in unpaid.
    Without the band (and dz = 0) the continuous law is passive, a push included.
    """
    robot = pvfc.robots.scara()
    slow = JointCircleField(speed=0.05, normal_gain=3.0)
    created = {}
    for band in (0.01, 0.0):
        controller = PassiveDS(robot, slow, tank=5.0, dead_band=band)
        result = simulate(
            controller, [1.0, 0.0], [0.0, 0.05], 2.0, flywheel_velocity=controller.initial_state,
            forces=[push(1.0, [0.3, 0.0])], rtol=1e-10, atol=1e-10, progress=False,
        )  # fmt: skip
        created[band] = result.energy[-1] - result.energy[0] - result.external_work[-1]
    assert created[0.0] <= PASSIVITY_TOL * 10.0  # J: the tank's 5 J and the push's work handled
    assert created[0.01] > 0.05  # about λ1 z T = 20 · 0.0025 · 2 = 0.1 J
    print(
        f"continuous law: energy created in 2 s with the dead band {created[0.01]:.3e} J, without {created[0.0]:.1e} J"
    )


# ---------------------------------------------------------------- the tank's bounds
def test_tank_never_goes_negative_and_explicit_euler_does():
    """A near-empty tank asked to drive against a steady load: the consistent tank stays ≥ 0 (and pays)."""
    robot = pvfc.robots.scara()
    levels = {}
    for update in ("energy-consistent", "explicit"):
        controller = PassiveDS(
            robot, SECTION_VI_FIELD, tank_capacity=2.0, tank=0.3, tank_smoothing=0.0, tank_update=update
        )  # step gates (ds = 0): the drive is paid for until the tank is empty
        controller.reset()
        q, v = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        lowest = math.inf
        for k in range(3000):  # a load holds the arm back: it moves at half the field's speed
            controller.step(q, v, 1e-3, 1e-3 * k)
            q = q + 1e-3 * 0.5 * SECTION_VI_FIELD.value(q)
            v = 0.5 * SECTION_VI_FIELD.value(q)
            lowest = min(lowest, controller.tank_level)
        controller.settle(q)
        levels[update] = lowest
        if update == "energy-consistent":
            assert controller.ledger.debt <= BOUND_TOL
            assert abs(controller.ledger.created) <= PASSIVITY_TOL * (controller.ledger.drawn + 1.0)
    assert levels["energy-consistent"] >= 0.0
    assert levels["explicit"] < 0.0  # the published update, unclamped, overdraws the tank
    print(
        f"lowest tank level: consistent {levels['energy-consistent']:.2e} J, explicit {levels['explicit']:.2e} J"
    )


def test_tank_saturates_at_its_capacity():
    """Pushes put energy in, damping returns it to the tank: the level reaches s_max and never exceeds it."""
    robot = pvfc.robots.scara()
    controller = PassiveDS(robot, SECTION_VI_FIELD, tank_capacity=1.0, tank=0.9, tank_smoothing=0.0)
    result = simulate(
        controller, [1.2, 0.0], [0.0, 0.0], 1.5, flywheel_velocity=controller.initial_state, mode="sampled",
        forces=[push(0.2, [4.0, 1.0]), push(0.8, [-4.0, 1.0])], output_rate=1000.0, progress=False,
    )  # fmt: skip
    level = 0.5 * result.state_velocity["tank"] ** 2
    assert level.max() <= 1.0 + BOUND_TOL
    assert level.max() >= 1.0 - BOUND_TOL
    assert controller.ledger.dissipated > 0.0  # the overflow is dissipated, never stored


# ---------------------------------------------------------------- the Section VI circle
def test_default_gains_follow_the_section_vi_circle_on_the_scara():
    robot = pvfc.robots.scara()
    controller = PassiveDS(robot, SECTION_VI_FIELD)
    result = simulate(
        controller, [1.3, 0.0], [0.0, 0.0], 6.0, flywheel_velocity=controller.initial_state, mode="sampled",
        progress=False,
    )  # fmt: skip
    late = result.t > 4.0
    error = float(np.abs(result.contour_error[late]).max())
    assert error < 0.03  # rad: |‖q‖ − 1| once settled
    np.testing.assert_allclose(result.contouring_speed[late].mean(), 1.0, atol=0.02)
    print(f"Section VI circle, default gains, 1 kHz: contour error ≤ {error:.4f} rad after 4 s")


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("settings", "name"),
    [
        ({"damping_along": 0.0}, "damping_along"),
        ({"damping_along": -1.0}, "damping_along"),
        ({"damping_across": -2.0}, "damping_across"),
        ({"damping_across": math.nan}, "damping_across"),
        ({"tank_capacity": 0.0}, "tank_capacity"),
        ({"tank": 11.0}, "tank"),
        ({"tank": -1.0}, "tank"),
        ({"tank_smoothing": 6.0}, "tank_smoothing"),
        ({"drive_smoothing": -0.1}, "drive_smoothing"),
        ({"dead_band": -0.1}, "dead_band"),
        ({"tank_update": "euler"}, "tank_update"),
        ({"frame": "nowhere"}, "nowhere"),
    ],
)
def test_bad_settings_are_refused_by_name(settings, name):
    with pytest.raises(InvalidParameterError, match=name):
        PassiveDS(pvfc.robots.scara(), SECTION_VI_FIELD, **settings)


def test_a_task_space_controller_wants_a_cartesian_contour_and_reset_wants_a_level_it_can_hold():
    robot = pvfc.robots.scara()
    with pytest.raises(InvalidParameterError, match="CartesianContour"):
        PassiveDS(robot, SECTION_VI_FIELD, frame="tool")
    controller = PassiveDS(robot, SECTION_VI_FIELD, tank_capacity=2.0)
    with pytest.raises(InvalidParameterError, match="tank_capacity"):
        controller.reset(np.array([3.0]))  # ½ · 9 J > 2 J
    with pytest.raises(PVFCError, match="dt"):
        controller.step([1.0, 0.0], [0.0, 0.0], 0.0)


def test_task_space_passive_ds_is_passive_at_1_khz():
    """The tool on a Cartesian circle, pushed: the tank pays the drive's work through Jᵀ as in joint space."""
    robot = pvfc.robots.scara()
    contour = CircleContour([0.5, 0.2, 0.38], 0.15, speed=0.3)
    controller = PassiveDS(robot, contour, frame="tool", damping_along=200.0, damping_across=200.0)
    result = simulate(
        controller, [0.4, 0.9], [0.0, 0.0], 1.5, flywheel_velocity=controller.initial_state, mode="sampled",
        forces=[push(0.7, [1.0, 0.5])], progress=False,
    )  # fmt: skip
    created, scale = _balance(result, controller)
    assert abs(created) <= PASSIVITY_TOL * scale
    assert controller.ledger.drawn > 0.1  # J: the tank did pay for the drive
