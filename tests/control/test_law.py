"""The PVFC law: the paper's identities at random states on every test robot and field kind."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot
from field_cases import FIELD_CASES

import pvfc
from pvfc.control.energy import field_energy
from pvfc.errors import InvalidParameterError, NonFiniteError
from pvfc.fields import JointCircleField, TwoTaskField

REL = 1e-12  # identities that hold exactly, up to rounding


def random_state(robot, field, rng, *, energy_factor=3.0, speed=1.0):
    q = robot.random_configuration(rng)
    v = speed * rng.normal(size=robot.nv)
    t = float(rng.uniform(0, 5))
    energy = energy_factor * field_energy(robot, field, q, t) + 1.0
    return q, v, float(rng.normal()), t, energy


def make(case, rng, **options):
    robot_name, make_field = FIELD_CASES[case]
    robot = load_robot(robot_name)
    field = make_field(robot.nv)
    q, v, vF, t, energy = random_state(robot, field, rng)
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=0.7, flywheel_inertia=2.0, **options)
    return controller, q, v, vF, t


CASES = sorted(FIELD_CASES)


@pytest.mark.parametrize("case", CASES)
def test_coupling_torque_does_zero_power(case, rng):
    """q̄̇ᵀτ̄ = 0 for both terms of (16): the controller neither makes nor burns energy."""
    controller, q, v, vF, t = make(case, rng, gravity_compensation=False)
    terms = controller.terms(q, v, vF, t)
    q_bar_dot = np.append(v, vF)
    for tau in (terms.inverse_dynamics, terms.feedback, controller.torque(q, v, vF, t)):
        scale = np.linalg.norm(q_bar_dot) * np.linalg.norm(tau)
        assert abs(q_bar_dot @ tau) <= REL * 10 * scale


@pytest.mark.parametrize("case", CASES)
def test_lemma_1_and_the_energy_of_the_augmented_field(case, rng):
    """w̄ᵀV̄ = 0 (26) and ½V̄ᵀM̄V̄ = Ē (9)."""
    controller, q, v, vF, t = make(case, rng)
    aug = controller.augmented(q, v, vF, t)
    assert abs(aug.w_bar @ aug.V_bar) <= REL * 10 * np.linalg.norm(aug.w_bar) * np.linalg.norm(aug.V_bar)
    assert 0.5 * aug.V_bar @ aug.M_bar @ aug.V_bar == pytest.approx(controller.energy, rel=REL)
    np.testing.assert_allclose(aug.P_bar, aug.M_bar @ aug.V_bar, rtol=REL)
    np.testing.assert_allclose(aug.p_bar, aug.M_bar @ aug.q_bar_dot, rtol=REL)
    assert aug.kinetic_energy == pytest.approx(0.5 * aug.q_bar_dot @ aug.M_bar @ aug.q_bar_dot, rel=REL)


@pytest.mark.parametrize("case", CASES)
def test_w_matches_an_independent_computation(case, rng):
    """w = M V̇ + C(q, q̇)V with C(q, q̇)V by RNEA polarization; flywheel entry by differentiating V_F."""
    controller, q, v, vF, t = make(case, rng)
    robot, field = controller.robot, controller.field
    aug = controller.augmented(q, v, vF, t)
    expected = robot.mass_matrix(q) @ field.rate(q, v, t) + robot.christoffel_product(q, v, field.value(q, t))
    np.testing.assert_allclose(aug.w_bar[:-1], expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    h = 1e-6
    VF_dot = (
        controller.flywheel_velocity_on_field(robot.integrate(q, v, h), t + h)
        - controller.flywheel_velocity_on_field(robot.integrate(q, v, -h), t - h)
    ) / (2 * h)
    assert aug.w_bar[-1] / controller.flywheel_inertia == pytest.approx(VF_dot, rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("case", CASES)
def test_proposition_2_and_eq_32(case, rng):
    """−αw̄ + τ̄_c = G ē_α (proof of Prop. 2), and ē_αᵀτ̄_f = −αγ[(V̄ᵀM̄V̄)(q̄̇ᵀM̄q̄̇) − (V̄ᵀM̄q̄̇)²] (32)."""
    controller, q, v, vF, t = make(case, rng)
    aug = controller.augmented(q, v, vF, t)
    terms = controller.terms(q, v, vF, t)
    G = (np.outer(aug.w_bar, aug.P_bar) - np.outer(aug.P_bar, aug.w_bar)) / (2 * controller.energy)
    gamma = controller.gamma(t)
    for alpha in (-1.3, 0.4, 2.0):
        e = aug.q_bar_dot - alpha * aug.V_bar
        lhs = -alpha * aug.w_bar + terms.inverse_dynamics
        np.testing.assert_allclose(lhs, G @ e, rtol=0, atol=1e-10 * np.abs(lhs).max())
        M = aug.M_bar
        expected = (
            -alpha
            * gamma
            * (
                (aug.V_bar @ M @ aug.V_bar) * (aug.q_bar_dot @ M @ aug.q_bar_dot)
                - (aug.V_bar @ M @ aug.q_bar_dot) ** 2
            )
        )
        assert e @ terms.feedback == pytest.approx(expected, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(
    "case", ["scara-two-task", "panda-regulation", "rrpc-circle-continuous", "ur5-function"]
)
def test_coupling_is_quadratic_in_velocity(case, rng):
    """τ̄(q, αq̄̇) = α²τ̄(q, q̄̇) for a time-invariant field (Section III-C)."""
    controller, q, v, vF, t = make(case, rng, gravity_compensation=False)
    for alpha in (-2.0, 0.5, 3.0):
        np.testing.assert_allclose(
            controller.torque(q, alpha * v, alpha * vF, t),
            alpha**2 * controller.torque(q, v, vF, t),
            rtol=1e-11,
            atol=1e-11 * np.abs(controller.torque(q, v, vF, t)).max(),
        )


def test_flywheel_inertia_only_scales_the_flywheel_coordinate(rng):
    robot = load_robot("scara")
    field = TwoTaskField()
    q, v = np.array([2.0, 0.4]), np.array([1.0, -3.0])
    small = pvfc.PVFC(robot, field, energy=5.0, gamma=0.3, flywheel_inertia=1.0)
    large = pvfc.PVFC(robot, field, energy=5.0, gamma=0.3, flywheel_inertia=4.0)
    tau_small = small.torque(q, v, 1.2)
    tau_large = large.torque(q, v, 0.6)  # same flywheel energy: ½ 4 0.6² = ½ 1 1.2²
    np.testing.assert_allclose(tau_large[:2], tau_small[:2], rtol=1e-12)
    # the flywheel's acceleration scales by 1/√(M_F ratio), as its coordinate does
    assert tau_large[2] / 4.0 == pytest.approx(tau_small[2] / 1.0 / 2.0, rel=1e-12)


def test_speed_regulation_sign_follows_eq_46(rng):
    """Regulation adds energy when slower than ω_d, removes it when faster, and gives (46)'s last term."""
    robot = load_robot("scara")
    field = JointCircleField()
    controller = pvfc.PVFC(robot, field, energy=4.0, gamma=0.2, speed_gain=0.5, desired_speed=2.0)
    q = np.array([0.9, 0.3])
    V_bar = controller.augmented(q, np.zeros(2), 0.0).V_bar
    for beta in (1.0, 3.0):
        q_bar_dot = beta * V_bar
        reg = controller.terms(q, q_bar_dot[:2], q_bar_dot[2]).regulation
        power = reg @ q_bar_dot
        assert power == pytest.approx(0.5 * 2 * beta * controller.energy * (2.0 - beta), rel=1e-12)
    for _ in range(5):
        v, vF = rng.normal(size=2), float(rng.normal())
        aug = controller.augmented(q, v, vF)
        e = aug.q_bar_dot - 2.0 * aug.V_bar
        reg = controller.terms(q, v, vF).regulation
        assert e @ reg == pytest.approx(-(0.5 / (2 * controller.energy)) * (e @ aug.P_bar) ** 2, rel=1e-10)


def test_friction_and_gravity_compensation():
    robot = load_robot("rrpc_arm")
    field = JointCircleField(dimension=4, joints=(0, 3), radius=0.5)
    q, v = np.array([0.2, 0.3, 0.1, 0.4]), np.array([0.5, -0.2, 0.0, 1.0])
    plain = pvfc.PVFC(robot, field, energy=10.0, gamma=0.5, gravity_compensation=False)
    full = pvfc.PVFC(robot, field, energy=10.0, gamma=0.5, friction_compensation=[1.0, 2.0, 3.0, 4.0])
    smooth = pvfc.PVFC(
        robot,
        field,
        energy=10.0,
        gamma=0.5,
        friction_compensation=[1.0, 2.0, 3.0, 4.0],
        friction_smoothing=0.1,
    )
    assert full.gravity_compensation and not plain.gravity_compensation
    base = plain.torque(q, v, 0.3)
    np.testing.assert_allclose(
        full.torque(q, v, 0.3)[:4] - base[:4], robot.gravity(q) + np.array([1.0, -2.0, 0.0, 4.0]), rtol=1e-12
    )
    np.testing.assert_allclose(
        smooth.torque(q, v, 0.3)[:4] - base[:4],
        robot.gravity(q) + np.array([1, 2, 3, 4]) * np.tanh(v / 0.1),
        rtol=1e-12,
    )
    assert full.torque(q, v, 0.3)[4] == base[4]  # the flywheel sees neither
    np.testing.assert_allclose(full.terms(q, v, 0.3).total, full.torque(q, v, 0.3), rtol=1e-12)


def test_energy_too_low_names_the_configuration_and_the_energy_needed():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=1.0, gamma=0.1)
    q = np.array([np.pi, 0.0])
    needed = field_energy(robot, TwoTaskField(), q)
    with pytest.raises(pvfc.EnergyTooLowError) as info:
        controller.torque(q, np.zeros(2), 0.0)
    assert info.value.field_energy == pytest.approx(needed)
    assert "q = [3.141593, 0.0]" in str(info.value) and f"energy > {needed:.6g} J" in str(info.value)


def test_suggest_energy_covers_the_region():
    robot = load_robot("scara")
    field = TwoTaskField()
    suggestion = pvfc.suggest_energy(robot, field, margin=1.5, samples=300)
    grid = np.linspace(-np.pi, np.pi, 61)
    peak = max(field_energy(robot, field, np.array([a, b])) for a in grid for b in grid)
    assert suggestion.peak == pytest.approx(peak, rel=1e-6)
    assert suggestion.energy == pytest.approx(1.5 * suggestion.peak)
    controller = pvfc.PVFC(robot, field, energy=suggestion.energy, gamma=0.1)
    for a in grid[::6]:
        for b in grid[::6]:
            controller.torque(np.array([a, b]), np.zeros(2), 0.0)  # never raises inside the region


@pytest.mark.parametrize(
    ("q", "v", "vF", "error", "match"),
    [
        ([0.0, 0.0, 0.0], [0.0, 0.0], 0.0, pvfc.DimensionError, r"q has shape \(3,\); expected \(2,\)"),
        (
            [0.0, np.nan],
            [0.0, 0.0],
            0.0,
            pvfc.NonFiniteError,
            r"q has non-finite entries \[nan\] at indices \[1\] \(joints \['joint2'\]\)",
        ),
        ([0.0, 0.0], [np.inf, 0.0], 0.0, pvfc.NonFiniteError, "v has non-finite entries"),
        ([0.0, 0.0], [0.0, 0.0], np.nan, pvfc.NonFiniteError, "flywheel_velocity = nan"),
    ],
)
def test_bad_inputs_raise_instead_of_returning_nan(q, v, vF, error, match):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, gamma=0.1)
    with pytest.raises(error, match=match):
        controller.torque(q, v, vF)


def test_bad_construction_arguments_raise():
    robot = load_robot("scara")
    with pytest.raises(pvfc.DimensionError, match="written for 7 coordinates"):
        pvfc.PVFC(robot, JointCircleField(dimension=7), energy=5.0)
    with pytest.raises(ValueError, match="flywheel_inertia = 0"):
        pvfc.PVFC(robot, TwoTaskField(), energy=5.0, flywheel_inertia=0)
    with pytest.raises(ValueError, match="energy = -1"):
        pvfc.PVFC(robot, TwoTaskField(), energy=-1)
    with pytest.raises(pvfc.DimensionError, match="friction_compensation has shape"):
        pvfc.PVFC(robot, TwoTaskField(), energy=5.0, friction_compensation=[1.0])


def test_gain_schedule_switches_gamma():
    schedule = pvfc.PiecewiseConstant(values=(0.1, -0.1), switch_times=(20.0,))
    assert schedule(0.0) == 0.1 and schedule(20.0) == 0.1 and schedule(20.0001) == -0.1
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=5.0, gamma=schedule)
    q, v = np.array([2.0, 0.3]), np.array([1.0, 2.0])
    before, after = controller.terms(q, v, 0.5, t=10.0), controller.terms(q, v, 0.5, t=25.0)
    np.testing.assert_allclose(after.feedback, -before.feedback, rtol=1e-12)
    with pytest.raises(ValueError, match="one more value"):
        pvfc.PiecewiseConstant(values=(0.1,), switch_times=(1.0,))


@pytest.mark.parametrize("argument", ["energy", "flywheel_inertia", "desired_speed"])
def test_non_finite_construction_arguments_raise(argument):
    robot = load_robot("scara")
    options = {"energy": 5.0, argument: float("inf")}
    with pytest.raises(ValueError, match=f"{argument} = inf; expected a finite number"):
        pvfc.PVFC(robot, TwoTaskField(), **options)


@pytest.mark.parametrize(
    ("t", "error"),
    [
        (float("nan"), pvfc.errors.NonFiniteError),
        (float("inf"), pvfc.errors.NonFiniteError),
        (np.float64("-inf"), pvfc.errors.NonFiniteError),
        ("abc", pvfc.errors.InvalidParameterError),
        (None, pvfc.errors.InvalidParameterError),
        (np.array([0.0, 1.0]), pvfc.errors.InvalidParameterError),
    ],
)
def test_a_time_that_is_not_finite_is_refused_by_every_entry_of_the_law(t, error):
    """A NaN t passes every comparison of a gain schedule silently; refused, naming t."""
    robot = load_robot("scara")
    gamma = pvfc.PiecewiseConstant(values=(1.0, -1.0), switch_times=(5.0,))
    controller = pvfc.PVFC(robot, JointCircleField(), energy=5.0, gamma=gamma)
    state = ([1.0, 0.0], [0.0, 1.0], 1.0)
    for call in (
        lambda: controller.torque(*state, t),
        lambda: controller.split_torque(*state, t),
        lambda: controller.terms(*state, t),
        lambda: controller.augmented(*state, t),
        lambda: controller.flywheel_velocity_on_field(state[0], t),
        lambda: controller.step(state[0], state[1], 1e-3, t),
    ):
        with pytest.raises(error, match=r"^t = "):
            call()


def test_a_finite_time_of_any_real_type_is_taken():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, JointCircleField(), energy=5.0)
    reference = controller.torque([1.0, 0.0], [0.0, 1.0], 1.0, 2.0)
    for t in (2, np.float32(2.0), np.int64(2), np.array(2.0)):
        np.testing.assert_array_equal(controller.torque([1.0, 0.0], [0.0, 1.0], 1.0, t), reference)


@pytest.mark.parametrize(
    ("compensation", "smoothing", "error", "match"),
    [
        ([-1.0, 0.5], 0.0, pvfc.errors.InvalidParameterError, r"'joint1' = -1; expected Coulomb friction"),
        ([1.0, -0.2], 0.0, pvfc.errors.InvalidParameterError, r"'joint2' = -0.2"),
        ([np.nan, 0.5], 0.0, pvfc.errors.NonFiniteError, r"friction_compensation .*nan"),
        ([np.inf, 0.5], 0.0, pvfc.errors.NonFiniteError, r"friction_compensation .*inf"),
        ([1.0, 0.5, 0.1], 0.0, pvfc.errors.DimensionError, r"friction_compensation"),
        ("ab", 0.0, pvfc.errors.InvalidParameterError, r"friction_compensation"),
        ([1.0, 0.5], -0.01, pvfc.errors.InvalidParameterError, r"friction_smoothing = -0.01"),
        ([1.0, 0.5], float("nan"), pvfc.errors.InvalidParameterError, r"friction_smoothing = nan"),
        ([1.0, 0.5], float("inf"), pvfc.errors.InvalidParameterError, r"friction_smoothing = inf"),
        ([1.0, 0.5], True, pvfc.errors.InvalidParameterError, r"friction_smoothing = True"),
        ([1.0, 0.5], "0.1", pvfc.errors.InvalidParameterError, r"friction_smoothing = '0.1'"),
    ],
)
def test_friction_compensation_of_eq_44_is_a_finite_coulomb_estimate_per_joint(
    compensation, smoothing, error, match
):
    """Eq. (44)'s cᵢ ≥ 0: a negative one would add friction; refused naming the joint and the value."""
    robot = load_robot("scara")
    with pytest.raises(error, match=match):
        pvfc.PVFC(
            robot,
            JointCircleField(),
            energy=5.0,
            friction_compensation=compensation,
            friction_smoothing=smoothing,
        )


def test_a_zero_or_numpy_typed_friction_estimate_is_taken():
    robot = load_robot("scara")
    controller = pvfc.PVFC(
        robot,
        JointCircleField(),
        energy=5.0,
        friction_compensation=np.array([0.0, 1.5], dtype=np.float32),
        friction_smoothing=np.float32(0.02),
    )
    np.testing.assert_allclose(controller.law.friction.coulomb, [0.0, 1.5])


@pytest.mark.parametrize(
    ("values", "switch_times", "match"),
    [
        ((1.0, -1.0, 1.0), (5.0, 2.0), "increasing"),
        ((1.0, -1.0), (float("nan"),), "switch time = nan"),
        ((1.0, -1.0), (float("inf"),), "switch time = inf"),
        ((1.0, -1.0), (), "one more value than switch times"),
        ((1.0,), (1.0, 2.0), "one more value than switch times"),
        ((float("nan"), 1.0), (1.0,), "schedule value = nan"),
        (("a", 1.0), (1.0,), "schedule value = 'a'"),
    ],
)
def test_a_gain_schedule_that_cannot_mean_one_value_at_each_time_is_refused(values, switch_times, match):
    with pytest.raises(pvfc.errors.InvalidParameterError, match=match):
        pvfc.PiecewiseConstant(values=values, switch_times=switch_times)


def test_suspended_pvfc_refuses_a_time_that_is_not_finite_and_a_negative_compensation():
    """SuspendedPVFC runs the same law on (q, s): the same checks hold there, before s moves."""
    from pvfc.fields import SuspendedCurveField, figure_eight

    robot = load_robot("scara")
    field = SuspendedCurveField(figure_eight([0.0, 1.2], 0.8, 0.4), speed=1.0, gain=4.0, robot=robot)
    controller = pvfc.SuspendedPVFC(robot, field, energy=8.0)
    q = [0.0, 1.6]  # near the curve (centre (0, 1.2), half-widths 0.8 and 0.4)
    with pytest.raises(pvfc.errors.NonFiniteError, match=r"^t = nan"):
        controller.torque(q, [0.0, 0.0], 0.0, 0.0, 1.0, float("nan"))
    controller.reset()
    state_before = controller.state.copy()
    with pytest.raises(pvfc.errors.NonFiniteError, match=r"^t = nan"):
        controller.step(q, [0.0, 0.0], 1e-3, float("nan"))
    np.testing.assert_array_equal(controller.state, state_before)
    with pytest.raises(pvfc.errors.InvalidParameterError, match=r"'joint1' = -1"):
        pvfc.SuspendedPVFC(robot, field, energy=8.0, friction_compensation=[-1.0, 0.0])


def test_a_field_that_returns_nan_is_named_not_reported_as_an_energy_too_low():
    """Before, V_F(q) of a NaN field asked for 'energy > nan J'."""
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, JointCircleField(), energy=5.0)
    with pytest.raises(pvfc.errors.NonFiniteError, match=r"field JointCircleField returned \[nan"):
        controller.flywheel_velocity_on_field([1e308, 0.0])
    assert controller.flywheel_velocity_on_field([1.0, 0.0]) > 0


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        (
            {"lower": [-np.inf, -1.0], "upper": [1.0, 1.0]},
            NonFiniteError,
            r"expected a finite box to sample \(a continuous joint's limits are ±inf",
        ),
        ({"samples": 0}, InvalidParameterError, r"samples = 0; expected a whole number ≥ 1"),
    ],
)
def test_suggest_energy_names_a_region_it_cannot_sample(options, error, match):
    """A continuous joint's own limits (±inf) once reached numpy's sampler (a raw OverflowError)."""
    robot = load_robot("scara")
    with pytest.raises(error, match=match):
        pvfc.suggest_energy(robot, JointCircleField(), **options)
    assert pvfc.suggest_energy(robot, JointCircleField(), samples=np.int64(50)).energy > 0.0
