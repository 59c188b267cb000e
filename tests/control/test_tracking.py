"""Computed-torque tracking and the sampled reference: exact tracking, the PD gains' decay, splines."""

from __future__ import annotations

import numpy as np
import pytest

from pvfc.control.tracking import ComputedTorque, SampledTrajectory
from pvfc.errors import DimensionError, InvalidParameterError, NonFiniteError, PVFCError
from pvfc.fields import CircleTrajectory, FunctionTrajectory
from pvfc.robots import rrpc_arm, scara
from pvfc.simulation import simulate

TRACKING_TOL = 1e-6  # rad: the adaptive integrator's error over a few seconds
DECAY_TOL = 1e-6  # rad: the error against the closed form of ë + K_v ė + K_p e = 0
SPLINE_TOL = 1e-6  # a cubic spline through 2001 samples of a sine: O(h⁴) in position
SPLINE_RATE_TOL = 1e-4  # and O(h²) in its second derivative


def _wave(n: int) -> FunctionTrajectory:
    """q_d(t) = a sin(ωt) + b per joint, with its exact derivatives."""
    a, w, b = 0.4 + 0.1 * np.arange(n), 1.0 + 0.5 * np.arange(n), 0.2 * np.ones(n)
    return FunctionTrajectory(
        lambda t: a * np.sin(w * t) + b,
        lambda t: a * w * np.cos(w * t),
        lambda t: -a * w * w * np.sin(w * t),
        n,
    )


@pytest.mark.parametrize("robot_factory", [scara, rrpc_arm], ids=["scara", "rrpc-gravity"])
def test_an_exact_start_on_a_reachable_reference_is_tracked_exactly(robot_factory):
    robot = robot_factory()
    reference = _wave(robot.nv)
    controller = ComputedTorque(robot, reference)
    result = simulate(controller, reference.position(0.0), reference.velocity(0.0), 2.0, progress=False)
    desired = np.array([reference.position(t) for t in result.t])
    np.testing.assert_allclose(result.q, desired, atol=TRACKING_TOL)


def test_the_error_decays_as_the_pd_gains_say():
    """K_p = ω², K_v = 2ω: e(t) = (e₀ + (ė₀ + ωe₀)t) e^{−ωt}, joint by joint, on a moving reference."""
    robot = scara()
    reference = CircleTrajectory(speed=1.0)
    omega = 6.0
    controller = ComputedTorque(robot, reference, position_gain=omega**2, velocity_gain=2 * omega)
    e0, e_dot0 = np.array([0.05, -0.03]), np.array([0.0, 0.2])
    q0 = reference.position(0.0) - e0
    v0 = reference.velocity(0.0) - e_dot0
    result = simulate(controller, q0, v0, 1.5, progress=False)
    t = result.t[:, None]
    expected = (e0 + (e_dot0 + omega * e0) * t) * np.exp(-omega * t)
    actual = np.array([reference.position(tk) for tk in result.t]) - result.q
    np.testing.assert_allclose(actual, expected, atol=DECAY_TOL)


def test_the_torque_is_rnea_at_the_reference_acceleration_plus_pd():
    """An independent computation: M(q)a_ref + C(q, q̇)q̇ + g(q) from the model's matrices."""
    robot = rrpc_arm()
    reference = _wave(robot.nv)
    controller = ComputedTorque(robot, reference, position_gain=[10, 20, 30, 40], velocity_gain=3.0)
    rng = np.random.default_rng(3)
    q, v, t = rng.uniform(-1, 1, robot.nv), rng.uniform(-1, 1, robot.nv), 0.7
    a_ref = (
        reference.acceleration(t)
        + 3.0 * (reference.velocity(t) - v)
        + np.array([10, 20, 30, 40]) * (reference.position(t) - q)
    )
    expected = robot.mass_matrix(q) @ a_ref + robot.coriolis_matrix(q, v) @ v + robot.gravity(q)
    np.testing.assert_allclose(controller.torque(q, v, t), expected, rtol=1e-10, atol=1e-10)


def test_a_sampled_trajectory_follows_its_samples_and_their_derivatives():
    t = np.linspace(0.0, 2.0, 2001)
    q = np.column_stack((np.sin(np.pi * t) ** 2, 1.0 - np.cos(np.pi * t)))  # at rest at both ends
    trajectory = SampledTrajectory(t, q)
    probe = np.linspace(0.0, 2.0, 37)
    position = np.array([trajectory.position(s) for s in probe])
    velocity = np.array([trajectory.velocity(s) for s in probe])
    acceleration = np.array([trajectory.acceleration(s) for s in probe])
    pi = np.pi
    np.testing.assert_allclose(
        position, np.column_stack((np.sin(pi * probe) ** 2, 1 - np.cos(pi * probe))), atol=SPLINE_TOL
    )
    np.testing.assert_allclose(
        velocity,
        np.column_stack((pi * np.sin(2 * pi * probe), pi * np.sin(pi * probe))),
        atol=SPLINE_RATE_TOL,
    )
    np.testing.assert_allclose(
        acceleration,
        np.column_stack((2 * pi**2 * np.cos(2 * pi * probe), pi**2 * np.cos(pi * probe))),
        atol=1e2 * SPLINE_RATE_TOL,
    )


def test_a_sampled_trajectory_holds_its_ends():
    trajectory = SampledTrajectory([1.0, 2.0, 3.0], [[0.0, 1.0], [1.0, 2.0], [2.0, 0.0]])
    np.testing.assert_allclose(trajectory.position(0.0), [0.0, 1.0])
    np.testing.assert_allclose(trajectory.position(10.0), [2.0, 0.0])
    for t in (0.0, 10.0):
        np.testing.assert_array_equal(trajectory.velocity(t), [0.0, 0.0])
        np.testing.assert_array_equal(trajectory.acceleration(t), [0.0, 0.0])


@pytest.mark.parametrize(
    ("t", "q", "error", "named"),
    [
        ([0.0], [[0.0, 0.0]], InvalidParameterError, "at least 2"),
        ([0.0, 1.0], [0.0, 1.0], DimensionError, "(T, n)"),
        ([0.0, 1.0, 2.0], [[0.0], [1.0]], DimensionError, "(T, n)"),
        ([0.0, np.nan], [[0.0], [1.0]], NonFiniteError, "NaN"),
        ([1.0, 0.0], [[0.0], [1.0]], InvalidParameterError, "strictly increasing"),
        (["a", "b"], [[0.0], [1.0]], InvalidParameterError, "t ="),
    ],
)
def test_bad_samples_are_refused_by_name(t, q, error, named):
    with pytest.raises(error, match=None) as caught:
        SampledTrajectory(t, q)
    assert named in str(caught.value)


def test_bad_controller_arguments_are_refused_by_name():
    robot = scara()
    with pytest.raises(InvalidParameterError, match="trajectory"):
        ComputedTorque(robot, lambda t: t)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="3 coordinates"):
        ComputedTorque(robot, _wave(3))
    with pytest.raises(InvalidParameterError, match="position_gain"):
        ComputedTorque(robot, _wave(2), position_gain=-1.0)
    with pytest.raises(PVFCError, match="t = "):
        ComputedTorque(robot, _wave(2)).torque([0, 0], [0, 0], float("nan"))
