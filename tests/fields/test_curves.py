"""Curves for suspended fields: exact derivatives, the crossing, the nearest point, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvfc.errors import InvalidParameterError
from pvfc.fields import LissajousCurve, SplineCurve, figure_eight

STEP = 1e-6


def _curves():
    points = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [1.0, -1.0], [0.0, 0.5], [-1.0, 0.0]])
    return [
        figure_eight([0.1, 1.2], 0.8, 0.4),
        LissajousCurve([0.0, 0.0, 0.5], (0.2, 0.1), (3, 2), 0.5, axes=[[1.0, 0.0, 0.0], [0.0, 0.6, 0.8]]),
        SplineCurve(points),
        SplineCurve(points, closed=False),
    ]


@pytest.mark.parametrize("curve", _curves(), ids=repr)
def test_derivatives_match_central_differences(curve, rng):
    start, end = curve.domain
    for s in rng.uniform(start + 0.01, end - 0.01, 7):
        _, first, second = curve.derivatives(s)
        point_ahead, first_ahead, _ = curve.derivatives(s + STEP)
        point_behind, first_behind, _ = curve.derivatives(s - STEP)
        np.testing.assert_allclose(first, (point_ahead - point_behind) / (2 * STEP), atol=1e-7)
        np.testing.assert_allclose(second, (first_ahead - first_behind) / (2 * STEP), atol=2e-6)


def test_closed_curves_are_periodic():
    for curve in _curves()[:3]:
        for a, b in zip(curve.derivatives(0.3), curve.derivatives(0.3 + 2 * math.pi), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)


def test_figure_eight_crosses_itself_at_its_center_in_two_directions():
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    for s in (0.0, math.pi):
        np.testing.assert_allclose(curve.point(s), [0.0, 1.2], atol=1e-15)
    heading_0, heading_pi = curve.derivatives(0.0)[1], curve.derivatives(math.pi)[1]
    np.testing.assert_allclose(heading_0, [0.8, 0.8])
    np.testing.assert_allclose(heading_pi, [-0.8, 0.8])
    assert abs(heading_0 @ heading_pi) < 1e-12  # here the two branches cross at right angles


def test_spline_passes_through_the_points_and_may_cross_itself():
    points = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])  # a bow tie
    curve = SplineCurve(points)
    for p in points:
        assert curve.distance(p) < 1e-12
    curve_points = curve.points(2000)
    # the bow tie's path passes the origin twice, once going each way
    near = np.where(np.linalg.norm(curve_points, axis=1) < 0.02)[0]
    assert np.ptp(near) > 500


def test_nearest_point_beats_the_grid_near_a_crossing():
    curve = figure_eight([0.0, 0.0], 0.12, 0.06)
    # a point on the branch through the crossing at s = 0, close to it: the grid's nearest sample
    # may belong to the other branch; Newton from several samples finds the right one
    for s in (0.001, 0.003, -0.002 % (2 * math.pi), math.pi + 0.002):
        x = curve.point(s) + 1e-6 * np.array([0.3, -0.2])
        assert curve.distance(x) < 1e-6
        dense = np.array([curve.point(u) for u in np.linspace(0, 2 * math.pi, 200001)])
        assert curve.distance(x) <= np.min(np.linalg.norm(dense - x, axis=1)) + 1e-12


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: LissajousCurve([0, 0], (0.0, 1.0)), "amplitudes"),
        (lambda: LissajousCurve([0, 0], (1.0, 1.0), (1.5, 2)), "frequencies"),
        (lambda: LissajousCurve([0, math.nan], (1.0, 1.0)), "center"),
        (lambda: LissajousCurve([0, 0, 0], (1.0, 1.0), axes=[[1, 0, 0], [2, 0, 0]]), "parallel"),
        (lambda: SplineCurve([[0, 0], [1, 1], [1, 1], [0, 1]]), "coincide"),
        (lambda: SplineCurve([[0, 0], [1, 1]]), "k ≥ 4"),
        (lambda: LissajousCurve([0, 0], (1.0, 1.0), (1, 1), 0.0), "regular"),  # a segment, back and forth
    ],
)
def test_bad_curves_are_refused_with_the_reason(make, words):
    with pytest.raises(InvalidParameterError, match=words):
        make()


def test_an_open_spline_goes_on_straight_beyond_its_ends():
    curve = SplineCurve([[0.0, 0.0], [0.5, 0.4], [1.0, 0.0], [1.5, 0.3]], closed=False)
    for end, beyond in ((1.0, 1.3), (0.0, -0.2)):
        point, tangent, curvature = curve.derivatives(beyond)
        end_point, end_tangent, _ = curve.derivatives(end)
        np.testing.assert_allclose(point, end_point + (beyond - end) * end_tangent, atol=1e-14)
        np.testing.assert_allclose(tangent, end_tangent)
        assert not curvature.any()


def test_a_cusp_between_grid_samples_is_found():
    # |Q'| vanishes at s = π/14 only, between the regularity grid's samples
    with pytest.raises(InvalidParameterError, match="regular"):
        LissajousCurve([0.0, 0.0], (1.0, 1.0), (1, 7), 3 * math.pi / 7)


def test_numpy_numbers_are_numbers_and_booleans_are_not():
    curve = LissajousCurve(np.zeros(2), (np.float32(1.0), 2), (np.int64(1), np.int64(2)))
    assert curve.frequencies == (1, 2)
    with pytest.raises(InvalidParameterError, match="frequencies"):
        LissajousCurve([0, 0], (1.0, 1.0), (True, 2))
    with pytest.raises(InvalidParameterError, match="amplitudes = 1.0"):
        LissajousCurve([0, 0], 1.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="width = -1"):
        figure_eight([0, 0], -1, 1)
