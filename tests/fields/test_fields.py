"""Velocity fields: analytic rates against finite differences on the manifold, and shape properties."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot
from field_cases import FIELD_CASES
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import pvfc
from pvfc.fields import CircleContour, FunctionField, JointCircleField, RegulationField, TwoTaskField

FD_STEP = 1e-5
FD_RTOL = 1e-7


def manifold_rate(robot, field, q, v, t):
    """d/dt V(q(t), t) by central differences along pin.integrate (the manifold for continuous joints)."""
    h = FD_STEP
    return (field.value(robot.integrate(q, v, h), t + h) - field.value(robot.integrate(q, v, -h), t - h)) / (
        2 * h
    )


@pytest.mark.parametrize("case", sorted(FIELD_CASES))
def test_rate_equals_finite_differences_on_the_manifold(case, rng):
    robot_name, make = FIELD_CASES[case]
    robot = load_robot(robot_name)
    field = make(robot.nv)
    for _ in range(5):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        t = float(rng.uniform(0, 5))
        rate = field.rate(q, v, t)
        expected = manifold_rate(robot, field, q, v, t)
        assert rate.shape == (robot.nv,)
        np.testing.assert_allclose(rate, expected, rtol=0, atol=FD_RTOL * max(1.0, np.abs(expected).max()))


def test_function_field_rate_matches_the_analytic_two_task_rate(rng):
    analytic = TwoTaskField()
    central = FunctionField(lambda q: np.array([-np.cos(q[0]), 1.0 + 0.5 * np.cos(q[1])]))
    complex_step = FunctionField(
        lambda q: np.array([-np.cos(q[0]), 1.0 + 0.5 * np.cos(q[1])]), method="complex"
    )
    for _ in range(10):
        q, v = rng.normal(size=(2, 2)) * 3
        np.testing.assert_allclose(
            central.rate(q, v), analytic.rate(q, v), rtol=0, atol=1e-8 * np.abs(v).max()
        )
        np.testing.assert_allclose(complex_step.rate(q, v), analytic.rate(q, v), rtol=1e-13, atol=1e-15)
        np.testing.assert_array_equal(central.value(q), analytic.value(q))


def test_function_field_detects_time_and_adds_the_time_derivative():
    field = FunctionField(lambda q, t: q * t)
    assert field.time_varying
    q, v = np.array([1.0, 2.0]), np.array([0.5, -1.0])
    # d/dt (q t) = v t + q
    np.testing.assert_allclose(field.rate(q, v, 3.0), v * 3.0 + q, rtol=1e-9)
    assert not FunctionField(lambda q: q).time_varying
    with pytest.raises(ValueError, match="method 'forward'"):
        FunctionField(lambda q: q, method="forward")


def test_two_task_field_encodes_both_tasks():
    field = TwoTaskField()
    # link 1 rests where V1 = 0; forward (β > 0) is stable at 1.5π, backward at 0.5π
    for rest, sense in ((1.5 * np.pi, 1.0), (0.5 * np.pi, -1.0)):
        assert field.value(np.array([rest, 0.0]))[0] == pytest.approx(0.0, abs=1e-15)
        slope = field.rate(np.array([rest, 0.0]), np.array([1.0, 0.0]))[0]
        assert sense * slope < 0  # q̇1 = βV1 contracts toward the rest angle
    np.testing.assert_allclose(field.link2_speed(np.array([0.0, np.pi])), [1.5, 0.5])


unit = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    x=arrays(float, 2, elements=unit), speed=st.sampled_from([-3.0, -1.0, 0.5, 2.0]), gain=st.floats(0.1, 5)
)
def test_circle_field_is_bounded_and_points_to_the_circle(x, speed, gain):
    field = JointCircleField(centre=(0.2, -0.1), radius=0.8, speed=speed, normal_gain=gain)
    q = field.centre + field.radius * x
    V = field.value(q)
    assert np.linalg.norm(V) <= np.sqrt(2) * abs(speed) * field.radius * (1 + 1e-12)
    radial = V @ x
    distance = np.linalg.norm(x)
    if abs(distance - 1) > 1e-6:
        assert np.sign(radial) == np.sign(1 - distance) or abs(radial) < 1e-12


@pytest.mark.parametrize("speed", [-2.0, 1.0, 3.0])
def test_circle_field_goes_round_at_the_contouring_speed_on_the_circle(speed):
    field = JointCircleField(centre=(0.2, -0.1), radius=0.8, speed=speed, normal_gain=2.0)
    for angle in np.linspace(0, 2 * np.pi, 13):
        q = field.centre + field.radius * np.array([np.cos(angle), np.sin(angle)])
        V = field.value(q)
        assert field.contour_error(q) == pytest.approx(0.0, abs=1e-15)
        assert field.contouring_speed(q, V) == pytest.approx(abs(speed), rel=1e-12)
        assert V @ (q - field.centre) == pytest.approx(0.0, abs=1e-12)  # tangent
        d = q - field.centre
        assert (d[0] * V[1] - d[1] * V[0]) * speed > 0  # sense of rotation


@settings(max_examples=100, deadline=None)
@given(e=arrays(float, 3, elements=st.floats(-50, 50, allow_nan=False)))
def test_regulation_field_is_bounded_and_points_to_the_target(e):
    target = np.array([0.1, -0.2, 0.3])
    field = RegulationField(target, gain=2.0, max_speed=1.5)
    V = field.value(target + e)
    assert np.linalg.norm(V) <= 1.5 * (1 + 1e-12)
    assert V @ e <= 0


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: CircleContour([0.3, 0.1], 0.05), r"center = \[0.3, 0.1\]; expected 3 finite coordinates"),
        (lambda: CircleContour([np.nan, 0.0, 0.0], 0.05), r"center = \[nan, 0.0, 0.0\]"),
        (lambda: CircleContour([0.3, 0.1, 0.2], np.inf), r"expected a finite radius > 0"),
        (lambda: CircleContour([0.3, 0.1, 0.2], 0.1, speed=np.inf), r"a finite speed != 0"),
        (
            lambda: RegulationField([np.nan, 0.0]),
            r"target = \[nan, 0.0\]; expected a vector of finite positions",
        ),
        (lambda: RegulationField([0.0, 0.0], gain=-1.0), r"gain = -1.0, .*expected a finite gain > 0"),
        (lambda: RegulationField([0.0, 0.0], max_speed=0.0), r"max_speed = 0.0; expected .*max_speed > 0"),
        # a JointCircleField's NaN centre gave NaN torques; a 3-entry one was cut to 2 silently;
        # k < 0 makes the circle repel (the radial term k(1 − |x|²)x points away from it)
        (lambda: JointCircleField(center=(np.nan, 0.0)), r"center = \(nan, 0.0\); expected 2 finite"),
        (lambda: JointCircleField(center=(0.0, 0.1, 0.2)), r"center = \(0.0, 0.1, 0.2\); expected 2"),
        (lambda: JointCircleField(normal_gain=-1.0), r"normal_gain = -1; expected a number >= 0"),
        (lambda: JointCircleField(radius=np.inf), r"radius = inf; expected a finite number \[rad\]"),
        (lambda: JointCircleField(speed=0.0), r"speed = 0; expected a contouring speed != 0"),
        (lambda: JointCircleField(rest_gain=-2.0), r"rest_gain = -2; expected a number >= 0"),
        (lambda: JointCircleField(dimension=3, rest="up"), r"rest = 'up'; expected 1 finite positions"),
    ],
)
def test_a_field_that_would_point_away_or_give_nan_is_refused_when_made(make, match):
    """Each was accepted, then failed in a run (a raw broadcast error), gave NaN, or pointed away from q*."""
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        make()
