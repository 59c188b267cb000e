"""The suspended field V̄(q, s) of (S1): exact rate, the tracking error's law (S2), the judge, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import load_robot
from scipy.integrate import solve_ivp

from pvfc.errors import InvalidParameterError
from pvfc.fields import SplineCurve, SuspendedCurveField, figure_eight

STEP = 1e-6


def _central_rate(field, q_bar, v_bar):
    return (field.value(q_bar + STEP * v_bar) - field.value(q_bar - STEP * v_bar)) / (2 * STEP)


def _panda_field():
    robot = load_robot("panda")
    ready = np.array((0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785))
    hand = robot.frame_pose(ready, "panda_hand")
    curve = figure_eight(hand.translation, 0.12, 0.06, axes=[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    field = SuspendedCurveField(
        curve, speed=0.1, gain=10.0, robot=robot, frame="panda_hand", orientation=hand.rotation, posture=ready
    )
    return field, ready


def test_joint_space_rate_is_the_central_difference(rng):
    field = SuspendedCurveField(figure_eight([0.0, 1.2], 0.8, 0.4), speed=1.0, gain=4.0)
    for _ in range(5):
        q_bar = np.r_[rng.uniform(-1, 1), rng.uniform(0.5, 1.8), rng.uniform(0, 2 * math.pi)]
        v_bar = rng.normal(size=3)
        np.testing.assert_allclose(field.rate(q_bar, v_bar), _central_rate(field, q_bar, v_bar), atol=2e-8)


def test_open_curve_rate_and_taper(rng):
    curve = SplineCurve([[0.0, 0.0], [0.5, 0.4], [1.0, 0.0], [1.5, 0.3]], closed=False)
    field = SuspendedCurveField(curve, speed=0.5, gain=3.0, end_ramp=0.1)
    for s in (0.2, 0.9, 0.99):
        q_bar, v_bar = np.r_[rng.normal(size=2) * 0.1 + curve.point(s), s], rng.normal(size=3)
        np.testing.assert_allclose(field.rate(q_bar, v_bar), _central_rate(field, q_bar, v_bar), atol=1e-7)
    sigma, _ = field.pacing(1.0)
    assert sigma == 0.0  # the curve point comes to rest at the end
    assert field.pacing(1.05)[0] < 0.0  # and is pulled back if it overshoots


def test_task_space_rate_is_the_central_difference(rng):
    field, ready = _panda_field()
    for _ in range(3):
        q_bar = np.r_[ready + rng.normal(size=7) * 0.05, rng.uniform(0, 2 * math.pi)]
        v_bar = rng.normal(size=8) * 0.3
        np.testing.assert_allclose(field.rate(q_bar, v_bar), _central_rate(field, q_bar, v_bar), atol=5e-7)


def test_along_the_flow_the_tracking_error_obeys_its_law():
    """(S2): on the field's flow, e = Q(s) − q satisfies ė = −p(e), whatever the curve does meanwhile."""
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    field = SuspendedCurveField(curve, speed=1.0, gain=4.0, pull_speed=0.5)
    e0 = np.array([0.2, -0.1])
    start = np.r_[curve.point(0.3) - e0, 0.3]
    flow = solve_ivp(
        lambda t, x: field.value(x), (0.0, 2.0), start, rtol=1e-11, atol=1e-12, dense_output=True
    )
    # the same law integrated on its own: ė = −K e/√(1 + (K|e|/v_p)²)
    K, ratio = 4.0, 4.0 / 0.5
    alone = solve_ivp(
        lambda t, e: -K * e / math.sqrt(1.0 + ratio**2 * (e @ e)),
        (0.0, 2.0),
        e0,
        rtol=1e-11,
        atol=1e-12,
        dense_output=True,
    )
    for t in (0.25, 0.5, 1.0, 2.0):
        q, s = flow.sol(t)[:2], flow.sol(t)[2]
        np.testing.assert_allclose(curve.point(s) - q, alone.sol(t), atol=1e-8)
    assert np.linalg.norm(alone.sol(2.0)) < 1e-3 * np.linalg.norm(e0)


def test_the_judge_measures_the_distance_to_the_curve():
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    field = SuspendedCurveField(curve, speed=1.0, gain=4.0)
    on_curve = np.array([curve.point(s) for s in np.linspace(0, 2 * math.pi, 50)])
    assert field.judge.contour_error(on_curve).max() < 1e-12
    # beyond the eight's rightmost point Q(π/2) = c + (w, 0), where the tangent is along q₂
    outside = np.array([curve.point(math.pi / 2) + [d, 0.0] for d in (1e-3, 0.05)])
    np.testing.assert_allclose(field.judge.contour_error(outside), [1e-3, 0.05], rtol=1e-9)


def test_bad_settings_are_refused():
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    with pytest.raises(InvalidParameterError, match="speed"):
        SuspendedCurveField(curve, speed=-1.0)
    with pytest.raises(InvalidParameterError, match="needs the robot"):
        SuspendedCurveField(figure_eight([0, 0, 0], 0.1, 0.1), frame="tool")
    with pytest.raises(InvalidParameterError, match="7 joints"):
        SuspendedCurveField(curve, robot=load_robot("panda"))
    with pytest.raises(InvalidParameterError, match="a Cartesian contour needs 3"):
        SuspendedCurveField(curve, robot=load_robot("panda"), frame="panda_hand")
    field = SuspendedCurveField(curve)
    with pytest.raises(InvalidParameterError, match="curve parameter s"):
        field.value(np.zeros(2))


def test_speed_must_be_a_real_number_and_s_finite():
    from pvfc.errors import NonFiniteError
    from pvfc.fields import NearestPointField

    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    with pytest.raises(InvalidParameterError, match="speed = True"):
        SuspendedCurveField(curve, speed=True)
    with pytest.raises(InvalidParameterError, match="speed = '1'"):
        NearestPointField(curve, speed="1")  # type: ignore[arg-type]
    assert SuspendedCurveField(curve, speed=np.float32(0.5)).speed == 0.5
    with pytest.raises(NonFiniteError, match="curve parameter"):
        SuspendedCurveField(curve).value(np.array([0.0, 1.2, math.nan]))
