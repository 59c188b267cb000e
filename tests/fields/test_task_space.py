"""Task-space fields: exact rates on real arms, bounded near singularities, and the Panda drawing a circle."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
from pvfc.experiments.task_circle import ARMS, task_circle
from pvfc.fields import CircleContour, ClosedCurveContour, TaskSpaceField, segment_loop
from pvfc.simulation import push, simulate

FRAMES = {"panda": "panda_hand", "ur5": "tool0"}


def contours_near(x0):
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    wavy = x0 + 0.1 * np.array([[np.cos(a), np.sin(a), 0.3 * np.sin(2 * a)] for a in angles])
    return {
        "circle": CircleContour(x0 + [0.05, 0.02, 0.0], 0.1, normal=(0.2, 0.1, 1.0), speed=1.5),
        "closed curve": ClosedCurveContour(wavy, speed=0.1),
        "segment loop": segment_loop(x0 - [0.1, 0.0, 0.0], x0 + [0.1, 0.05, 0.0]),
    }


@pytest.mark.parametrize("contour_name", ["circle", "closed curve", "segment loop"])
def test_contour_jacobian_equals_finite_differences(contour_name, rng):
    contour = contours_near(np.array([0.4, 0.0, 0.5]))[contour_name]
    for _ in range(5):
        x = np.array([0.4, 0.0, 0.5]) + rng.normal(scale=0.03, size=3)
        h = 1e-6
        numeric = np.array(
            [(contour.velocity(x + h * e) - contour.velocity(x - h * e)) / (2 * h) for e in np.eye(3)]
        ).T
        np.testing.assert_allclose(contour.jacobian(x), numeric, atol=1e-7 * max(1.0, np.abs(numeric).max()))


@pytest.mark.parametrize("robot_name", ["panda", "ur5"])
@pytest.mark.parametrize("contour_name", ["circle", "closed curve", "segment loop"])
@pytest.mark.parametrize("hold_orientation", [False, True])
def test_task_space_rate_equals_finite_differences(robot_name, contour_name, hold_orientation, rng):
    """(∂V/∂q)q̇ from J̇, d(J⁺)/dt, ∂v/∂x and Jlog₃, against central differences of V along q̇."""
    robot = load_robot(robot_name)
    frame = FRAMES[robot_name]
    q0 = robot.random_configuration(rng)
    contour = contours_near(robot.frame_position(q0, frame))[contour_name]
    orientation = pin.rpy.rpyToMatrix(0.1, 0.2, 0.3) if hold_orientation else None
    field = TaskSpaceField(robot, frame, contour, orientation=orientation, posture=q0)
    for _ in range(3):
        q = q0 + rng.normal(scale=0.2, size=robot.nv)
        v = rng.normal(size=robot.nv)
        h = 1e-6
        numeric = (field.value(q + h * v) - field.value(q - h * v)) / (2 * h)
        np.testing.assert_allclose(field.rate(q, v), numeric, atol=1e-7 * max(1.0, np.abs(numeric).max()))


def test_field_stays_finite_and_controller_passive_at_a_singularity_and_at_joint_limits(rng):
    ur5 = load_robot("ur5")
    singular = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])  # arm stretched up, wrist aligned
    x = ur5.frame_position(singular, "tool0")
    J = ur5.frame_jacobian(singular, "tool0")
    assert np.linalg.svd(J, compute_uv=False).min() < 1e-9  # really singular
    field = TaskSpaceField(ur5, "tool0", CircleContour(x + [0.3, 0.0, -0.3], 0.1), posture=singular)
    V = field.value(singular)
    # |J⁺| ≤ 1/(2λ), |w| ≤ √2 ω r, |I − J⁺J| ≤ 1, |v_null| ≤ s√n: V is bounded whatever the posture
    bound = np.sqrt(2) * 0.1 / (2 * field.damping) + field.posture_speed * np.sqrt(6)
    assert np.all(np.isfinite(V)) and np.linalg.norm(V) <= bound
    controller = pvfc.PVFC(ur5, field, energy=50.0, gamma=1.0)
    for q in (singular, np.clip(ur5.random_configuration(rng), ur5.lower, ur5.upper)):
        v = rng.normal(size=6)
        terms = controller.terms(q, v, 2.0)
        q_bar_dot = np.append(v, 2.0)
        assert np.all(np.isfinite(terms.coupling))
        assert (
            abs(terms.coupling @ q_bar_dot) <= 1e-10 * np.abs(terms.coupling).max() * np.abs(q_bar_dot).max()
        )
    panda = load_robot("panda")
    at_limits = np.where(rng.random(7) < 0.5, panda.lower, panda.upper)
    field = TaskSpaceField(panda, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1))
    assert np.all(np.isfinite(field.value(at_limits))) and np.all(
        np.isfinite(field.rate(at_limits, np.ones(7)))
    )


def test_energy_balance_holds_with_a_task_space_field():
    """Theorem 1 part 1 on the Panda with gravity compensation, no regulation, a push: k̄ − k̄(0) = ∫τ_eᵀq̇."""
    robot = load_robot("panda")
    ready = np.array(ARMS["panda"].ready)
    x = robot.frame_position(ready, "panda_hand")
    field = TaskSpaceField(robot, "panda_hand", CircleContour(x - [0.1, 0.0, 0.0], 0.1), posture=ready)
    controller = pvfc.PVFC(robot, field, energy=2.0, gamma=2.5)
    result = simulate(
        controller,
        ready,
        np.zeros(7),
        3.0,
        flywheel_velocity=controller.flywheel_velocity_on_field(ready),
        forces=[push(1.0, [0.0, 0.5, 0.0, -0.5, 0.0, 0.0, 0.0])],
        progress=False,
    )
    assert result.external_work[-1] != 0.0
    balance = result.energy - result.energy[0] - result.external_work
    assert np.abs(balance).max() <= 1e-8 * result.energy.max()


@pytest.fixture(scope="module")
def panda_circle_run():
    return task_circle("panda", progress=False)


def test_panda_hand_draws_the_circle_at_the_commanded_speed(panda_circle_run):
    m = panda_circle_run.metrics
    assert m["max_contour_error"] < 0.5e-3  # [m], after t = 5 s
    assert m["mean_speed"] == pytest.approx(2.0, rel=0.01)
    assert m["speed_spread"] < 0.05
    assert m["max_orientation_error"] < 1e-3
    assert m["final_kinetic_energy"] == pytest.approx(m["regulated_kinetic_energy"], rel=1e-3)  # q̄̇ → ω_d V̄
    assert m["integration_residual"] < 1e-8 * m["final_kinetic_energy"]


def test_ur5_tool_draws_the_circle_too():
    m = task_circle("ur5", duration=6.0, progress=False).metrics
    assert m["max_contour_error"] < 0.5e-3
    assert m["mean_speed"] == pytest.approx(2.0, rel=0.01)


def test_too_little_energy_is_caught_before_the_run():
    with pytest.raises(pvfc.EnergyTooLowError, match="choose energy >"):
        task_circle("panda", energy=1e-3, progress=False)


def test_bad_inputs_name_what_is_wrong():
    robot = load_robot("panda")
    with pytest.raises(ValueError, match="has no frame 'hand'"):
        TaskSpaceField(robot, "hand", CircleContour([0.4, 0.0, 0.4], 0.1))
    with pytest.raises(ValueError, match="damping"):
        TaskSpaceField(robot, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1), damping=0.0)
    with pytest.raises(ValueError, match="radius = -0.1"):
        CircleContour([0.4, 0.0, 0.4], -0.1)
    field = TaskSpaceField(robot, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1))
    with pytest.raises(pvfc.DimensionError, match=r"q has shape \(6,\)"):
        field.value(np.zeros(6))
    with pytest.raises(ValueError, match="expected \\(k ≥ 4, 3\\)"):
        ClosedCurveContour(np.zeros((3, 3)))


@pytest.mark.parametrize(
    ("options", "match"),
    [
        # log₃ of a scaled or reflected matrix is no orientation error: these steered to no pose
        (dict(orientation=2.0 * np.eye(3)), r"is not a rotation \(\|RᵀR − I\| = 3"),
        (dict(orientation=np.diag([1.0, 1.0, -1.0])), r"is not a rotation .*det R = -1"),
        (dict(orientation=np.eye(2)), r"orientation = .*expected a 3 × 3 rotation matrix"),
        (dict(orientation=np.full((3, 3), np.nan)), r"expected a 3 × 3 rotation matrix of finite numbers"),
        # s divides the null-space pull's argument: 0 gave NaN torques
        (dict(posture_speed=0.0), r"posture_speed = 0; expected a number > 0 \[rad/s\]"),
        (dict(posture_gain=-1.0), r"posture_gain = -1; expected a number >= 0"),
        (dict(orientation_gain=np.nan), r"orientation_gain = nan; expected a finite number"),
    ],
)
def test_a_held_orientation_must_be_a_rotation_and_the_gains_numbers(options, match):
    robot = load_robot("panda")
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        TaskSpaceField(robot, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1), **options)


def test_a_rotation_printed_to_six_digits_is_held():
    """A pose copied from a log (six digits) is a rotation to the tolerance, and is kept as given."""
    robot = load_robot("panda")
    rotation = pin.rpy.rpyToMatrix(0.3, -0.2, 1.1)
    printed = np.round(rotation, 6)
    field = TaskSpaceField(robot, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1), orientation=printed)
    np.testing.assert_array_equal(field.orientation, printed)
