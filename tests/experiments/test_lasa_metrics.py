"""The LASA scores against hand-computable curves and an independent DTW."""

from __future__ import annotations

import math

import numpy as np
import pytest
import similaritymeasures

from pvfc.errors import DimensionError, InvalidParameterError, NonFiniteError
from pvfc.experiments.lasa_metrics import (
    dtw_distance,
    reach_time,
    resampled,
    score,
    swept_error_area,
    velocity_rmse,
)

EXACT = 1e-12  # sums of a few thousand exact terms
GRID = 1e-3  # relative: a polyline's area against the exact one, K = 1001 samples


def _line(K=1001, offset=0.0, length=2.0):
    s = np.linspace(0.0, 1.0, K)
    return np.column_stack((length * s, np.full(K, offset)))


def test_the_swept_area_of_two_parallel_segments_is_length_times_gap():
    assert swept_error_area(_line(), _line(offset=0.3)) == pytest.approx(2.0 * 0.3, rel=EXACT)


def test_the_swept_area_of_a_crossing_counts_both_lobes():
    """y = h(1 − 2s) against y = 0 over x ∈ [0, L]: two triangles of area ½ · L/2 · h each."""
    K, h, L = 1001, 0.4, 2.0
    demo = _line(K, length=L)
    s = np.linspace(0.0, 1.0, K)
    path = np.column_stack((L * s, h * (1.0 - 2.0 * s)))
    np.testing.assert_allclose(swept_error_area(demo, path), 0.5 * L * h, rtol=GRID)
    # the area of two time-matched copies is zero, whatever their shape
    loop = np.column_stack((np.cos(2 * np.pi * s), np.sin(4 * np.pi * s)))
    assert swept_error_area(loop, loop) == 0.0


def test_the_swept_area_between_a_circle_and_its_centre_is_the_disc():
    """The path resting at the centre while the demonstration goes round: the fan of triangles is πr²."""
    K, r = 2001, 1.5
    s = np.linspace(0.0, 2 * np.pi, K)
    circle = r * np.column_stack((np.cos(s), np.sin(s)))
    np.testing.assert_allclose(swept_error_area(circle, np.zeros((K, 2))), np.pi * r * r, rtol=GRID)


def test_dtw_of_a_shifted_copy_is_samples_times_shift():
    K, h = 400, 0.25
    assert dtw_distance(_line(K), _line(K, offset=h)) == pytest.approx(K * h, rel=EXACT)
    assert dtw_distance(_line(K), _line(K)) == 0.0


def test_dtw_agrees_with_an_independent_implementation():
    """similaritymeasures' plain O(KM) recursion with the same step pattern (symmetric, weight 1)."""
    rng = np.random.default_rng(7)
    a = np.cumsum(rng.normal(size=(120, 2)), axis=0)
    b = np.cumsum(rng.normal(size=(90, 2)), axis=0)
    expected, _ = similaritymeasures.dtw(b, a)
    np.testing.assert_allclose(dtw_distance(a, b), expected, rtol=EXACT)


def test_velocity_rmse_of_a_constant_offset_is_the_offset():
    """A demonstration x = a t has exact central differences; a velocity off by c gives RMSE |c|."""
    t = np.linspace(0.0, 1.0, 51)
    a, c = np.array([2.0, -1.0]), np.array([0.3, 0.4])
    demo = t[:, None] * a
    own_t = np.linspace(0.0, 1.0, 17)  # the reproduction on other times: resampled at the demo's
    v = np.tile(a + c, (own_t.size, 1))
    np.testing.assert_allclose(velocity_rmse(t, demo, own_t, v), 0.5, rtol=EXACT)


def test_reach_time_is_the_first_sample_within_the_tolerance():
    t = np.linspace(0.0, 5.0, 5001)
    x = np.column_stack((np.exp(-t), np.zeros_like(t)))
    expected = t[np.searchsorted(-np.exp(-t), -0.1)]  # first t with e^{-t} <= 0.1
    assert reach_time(t, x, [0.0, 0.0], 0.1) == expected
    assert abs(expected - math.log(10.0)) <= t[1]
    assert math.isnan(reach_time(t, x, [0.0, 0.0], 1e-3))


def test_score_resamples_the_reproduction_on_the_demonstration_times():
    """A reproduction on a finer grid, offset by h, scores the offset whatever its own sampling."""
    demo_t = np.linspace(0.0, 2.0, 201)
    demo = np.column_stack((demo_t, np.zeros_like(demo_t)))
    t = np.linspace(0.0, 3.0, 3001)
    h = 0.05
    x = np.column_stack((np.minimum(t, 2.0), np.full_like(t, h)))
    v = np.column_stack(((t <= 2.0).astype(float), np.zeros_like(t)))
    scores = score(demo_t, demo, t, x, v, target=[2.0, 0.0], tolerance=0.1)
    np.testing.assert_allclose(scores.swept_error_area, 2.0 * h, rtol=1e-9)
    np.testing.assert_allclose(scores.final_distance, h, rtol=EXACT)
    assert scores.reached  # |x − x*| = √((2 − t)² + h²) first ≤ 0.1 at t = 2 − √(0.1² − h²)
    assert scores.reach_time == pytest.approx(2.0 - math.sqrt(0.1**2 - h * h), abs=t[1])
    assert set(scores.as_dict("pvfc_")) == {
        "pvfc_velocity_rmse",
        "pvfc_swept_error_area",
        "pvfc_dtw",
        "pvfc_final_distance",
        "pvfc_reach_time",
    }


def test_dtw_takes_the_path_up_to_its_reach_time_whatever_its_speed():
    """The same path at half the speed (reaching at 4 s, not 2 s) has the same DTW: K·h for an offset h."""
    demo_t = np.linspace(0.0, 2.0, 201)
    demo = np.column_stack((demo_t, np.zeros_like(demo_t)))
    h = 0.05
    for speed in (1.0, 0.5):
        t = np.linspace(0.0, 6.0, 6001)
        x = np.column_stack((np.minimum(speed * t, 2.0), np.full_like(t, h)))
        v = np.gradient(x, t, axis=0)
        scores = score(demo_t, demo, t, x, v, target=[2.0, 0.0], tolerance=h * (1 + 1e-9))
        np.testing.assert_allclose(scores.reach_time, 2.0 / speed, atol=t[1])
        np.testing.assert_allclose(scores.dtw, demo_t.size * h, rtol=1e-6)


def test_resampled_holds_the_ends():
    out = resampled([0.0, 1.0], [[0.0, 0.0], [1.0, 2.0]], [-1.0, 0.5, 3.0])
    np.testing.assert_allclose(out, [[0.0, 0.0], [0.5, 1.0], [1.0, 2.0]])


@pytest.mark.parametrize(
    ("call", "error", "named"),
    [
        (lambda: swept_error_area(_line(10), _line(11)), DimensionError, "x has shape"),
        (lambda: swept_error_area(np.zeros((5, 3)), np.zeros((5, 3))), DimensionError, "planar"),
        (lambda: dtw_distance([[0.0, np.nan], [1, 1]], _line(4)), NonFiniteError, "demo_x[0]"),
        (lambda: dtw_distance(_line(4), np.zeros((4, 3))), DimensionError, "coordinates"),
        (lambda: reach_time([0.0, 1.0], _line(2), [0.0, 0.0], -1.0), InvalidParameterError, "tolerance"),
        (lambda: reach_time([1.0, 0.0], _line(2), [0.0, 0.0], 1.0), InvalidParameterError, "increasing"),
        (lambda: reach_time([0.0, 1.0], _line(2), [0.0], 1.0), DimensionError, "target"),
        (lambda: velocity_rmse([0.0, 1.0], _line(2), [0.0, 1.0], "fast"), InvalidParameterError, "v:"),
    ],
)
def test_bad_input_is_refused_by_name(call, error, named):
    with pytest.raises(error) as caught:
        call()
    assert named in str(caught.value)
