"""DemonstrationField: stable from every start, V decreasing, exact rate, GMR's own prediction, files, bad input."""

from __future__ import annotations

import os

import numpy as np
import pytest

from pvfc.errors import DimensionError, InvalidParameterError, NonFiniteError, ResourceNotFoundError
from pvfc.experiments.lasa_data import lasa_demonstrations
from pvfc.fields import DemonstrationField
from pvfc.fields.batch import value_and_rate_batch

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

COMPONENTS = 4
FD_STEP = 1e-6  # [mm]: the central difference's step along v, |v| ~ 1
FD_RTOL = 1e-6  # the difference's truncation and rounding, relative to the rate's size
REACH = 1e-3  # [mm]: every start ends this near the target
LYAPUNOV_SLACK = 1e-12  # V may rise by rounding only, relative to V
KERNEL_RTOL = 1e-12  # the compiled rows against numpy's vectorized steps: rounding only
ROLLOUT_CHUNKS = 120  # [s] of flow at most


@pytest.fixture(scope="module")
def angle() -> DemonstrationField:
    return DemonstrationField.fit(lasa_demonstrations("Angle"), components=COMPONENTS, random_state=0)


@pytest.fixture(scope="module")
def gshape() -> DemonstrationField:
    """A shape that climbs any quadratic V somewhere: the asymmetric terms and the correction act."""
    return DemonstrationField.fit(lasa_demonstrations("GShape"), components=COMPONENTS, random_state=0)


def workspace_box(field: DemonstrationField, pad: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    low, high = field.points.min(axis=0), field.points.max(axis=0)
    return low - pad * (high - low), high + pad * (high - low)


@pytest.mark.parametrize("name", ["angle", "gshape"])
def test_every_start_in_the_workspace_reaches_the_target_and_never_climbs_v(name, request):
    """1000 starts in the data's box (padded 20 %), integrated by RK4 (20 ms) until each is within 1e-3 mm."""
    field = request.getfixturevalue(name)
    low, high = workspace_box(field)
    X = np.random.default_rng(7).uniform(low, high, size=(1000, 2))
    V = field.lyapunov_value(X)
    lowest, highest = X.min(axis=0), X.max(axis=0)
    active = np.ones(len(X), dtype=bool)
    for _ in range(ROLLOUT_CHUNKS):  # a second of flow at a time, each start until it is home
        paths = field.rollout(X[active], np.linspace(0.0, 1.0, 11), substeps=5)  # (11, N, 2)
        values = field.lyapunov_value(paths.reshape(-1, 2)).reshape(paths.shape[:2])
        values = np.vstack((V[active][None], values[1:]))
        assert np.all(np.diff(values, axis=0) <= LYAPUNOV_SLACK * values[:-1]), "V rose along a path"
        lowest, highest = (
            np.minimum(lowest, paths.min(axis=(0, 1))),
            np.maximum(highest, paths.max(axis=(0, 1))),
        )
        X[active], V[active] = paths[-1], values[-1]
        active = np.linalg.norm(X - field.target, axis=1) > REACH
        if not active.any():
            break
    assert not active.any(), (
        f"{int(active.sum())} of 1000 starts farther than {REACH} mm after {ROLLOUT_CHUNKS} s"
    )
    box_low, box_high = workspace_box(field, pad=1.0)  # the data's box, one extent wider on every side
    assert np.all(lowest >= box_low) and np.all(highest <= box_high), (lowest, highest)


@pytest.mark.parametrize("name", ["angle", "gshape"])
def test_v_falls_along_the_field_at_random_points(name, request):
    field = request.getfixturevalue(name)
    low, high = workspace_box(field, pad=2.0)  # far beyond the data too
    X = np.random.default_rng(3).uniform(low, high, size=(20000, 2))
    assert np.all(field.lyapunov_rate(X) < 0.0)
    assert np.all(np.linalg.norm(field.evaluate(X)[0], axis=1) < field.max_speed)  # bounded


def test_at_the_target_the_field_is_zero_and_its_jacobian_minus_k(angle):
    F, J = angle.evaluate(angle.target[None, :])
    np.testing.assert_array_equal(F[0], np.zeros(2))
    np.testing.assert_allclose(J[0], -angle.anchor_rate * np.eye(2), rtol=1e-12, atol=0)


@pytest.mark.parametrize("name", ["angle", "gshape"])
def test_rate_equals_central_differences(name, request):
    field = request.getfixturevalue(name)
    rng = np.random.default_rng(11)
    low, high = workspace_box(field)
    for x in rng.uniform(low, high, size=(40, 2)):
        v = rng.normal(size=2)
        expected = (field.value(x + FD_STEP * v) - field.value(x - FD_STEP * v)) / (2 * FD_STEP)
        np.testing.assert_allclose(
            field.rate(x, v), expected, rtol=0, atol=FD_RTOL * max(1.0, float(np.abs(expected).max()))
        )


def test_the_mixture_mean_is_gmr_s_own_prediction(angle):
    gmr = pytest.importorskip("gmr")
    r = angle.regression
    model = gmr.GMM(n_components=r.priors.size, priors=r.priors, means=r.means, covariances=r.covariances)
    Y = np.random.default_rng(5).uniform(-1.0, 0.3, size=(500, 2))
    expected = model.predict(np.array([0, 1]), Y) / r.time_scale
    np.testing.assert_allclose(r.evaluate(Y)[0], expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["angle", "gshape"])
def test_the_compiled_kernel_equals_the_documented_numpy_steps(name, request):
    field = request.getfixturevalue(name)
    low, high = workspace_box(field, pad=1.0)
    X = np.vstack(
        (np.random.default_rng(6).uniform(low, high, size=(3000, 2)), field.target, field.points[::97])
    )
    for kernel, steps in zip(field.evaluate(X), field.evaluate_steps(X), strict=True):
        np.testing.assert_allclose(kernel, steps, rtol=KERNEL_RTOL, atol=KERNEL_RTOL * np.abs(steps).max())


def test_fitting_is_deterministic_for_a_seed():
    demos = lasa_demonstrations("Angle")
    X = np.random.default_rng(2).uniform(-50, 10, size=(50, 2))
    first = DemonstrationField.fit(demos, components=COMPONENTS, random_state=4).evaluate(X)
    again = DemonstrationField.fit(demos, components=COMPONENTS, random_state=4).evaluate(X)
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])


def test_the_vectorized_form_equals_the_loop(gshape):
    rng = np.random.default_rng(9)
    Q, V = rng.uniform(-60, 30, size=(25, 2)), rng.normal(size=(25, 2))
    values, rates = value_and_rate_batch(gshape, Q, V)
    for q, v, value, rate in zip(Q, V, values, rates, strict=True):
        expected_value, expected_rate = gshape.value_and_rate(q, v)
        np.testing.assert_allclose(value, expected_value, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(rate, expected_rate, rtol=1e-13, atol=1e-13)
    with pytest.raises(DimensionError, match=r"Q \(25, 3\)"):
        value_and_rate_batch(gshape, np.zeros((25, 3)), np.zeros((25, 3)))


def test_error_is_the_distance_to_the_nearest_sample(angle):
    X = np.random.default_rng(1).uniform(-50, 10, size=(30, 2))
    brute = np.min(np.linalg.norm(X[:, None, :] - angle.points[None], axis=2), axis=1)
    np.testing.assert_allclose(angle.error(X), brute, rtol=1e-12)
    assert angle.error(angle.points[:5]).max() == 0.0


# ---- files
def test_save_and_load_round_trip(gshape, tmp_path):
    path = tmp_path / "g.npz"
    gshape.save(str(path))
    with np.load(path, allow_pickle=False) as archive:  # plain arrays: no pickle needed
        assert "priors" in archive.files
    loaded = DemonstrationField.load(str(path))
    X = np.random.default_rng(0).uniform(-40, 30, size=(40, 2))
    for got, expected in zip(loaded.evaluate(X), gshape.evaluate(X), strict=True):
        np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(loaded.error(X), gshape.error(X))
    assert path.stat().st_size < 200_000
    assert [p.name for p in tmp_path.iterdir()] == ["g.npz"]  # no temporary left behind


def test_bad_files_are_refused_by_name(angle, tmp_path):
    with pytest.raises(ResourceNotFoundError, match="missing.npz"):
        DemonstrationField.load(str(tmp_path / "missing.npz"))
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(InvalidParameterError, match="garbage.npz.*not a demonstration field file"):
        DemonstrationField.load(str(garbage))
    good = tmp_path / "good.npz"
    angle.save(str(good))
    with np.load(good) as archive:
        arrays = dict(archive)
    for key, value, message in [
        ("format", np.array("something else"), "'format' is"),
        ("priors", None, "'priors' is missing"),
        (
            "covariances",
            np.full_like(arrays["covariances"], np.nan),
            "'covariances' is not an array of finite",
        ),
        ("quadratic", -np.eye(2), "'quadratic' is not positive definite"),
        ("means", arrays["means"][:, :3], r"'means' has shape"),
        ("least_rate", None, "'least_rate' is missing"),
        ("least_rate", np.array(-0.1), "'least_rate' is negative"),
        ("speed_floor", np.array(0.0), "'speed_floor' is not positive"),
    ]:
        broken = {k: v for k, v in arrays.items() if k != key}
        if value is not None:
            broken[key] = value
        np.savez(tmp_path / "broken.npz", **broken)
        with pytest.raises(InvalidParameterError, match=message):
            DemonstrationField.load(str(tmp_path / "broken.npz"))


def test_a_first_version_file_loads_as_the_field_without_a_least_rate(angle, tmp_path):
    good = tmp_path / "good.npz"
    angle.save(str(good))
    with np.load(good) as archive:
        arrays = {k: v for k, v in archive.items() if k != "least_rate"}
    arrays["format"] = np.array("pvfc.DemonstrationField/1")
    np.savez(tmp_path / "v1.npz", **arrays)
    loaded = DemonstrationField.load(str(tmp_path / "v1.npz"))
    assert loaded.least_rate == 0.0 and angle.least_rate > 0.0
    X = np.random.default_rng(1).uniform(-40, 30, size=(20, 2))
    without = DemonstrationField.load(str(good))
    without.least_rate = 0.0
    np.testing.assert_array_equal(loaded.evaluate(X)[0], without.evaluate(X)[0])


def test_the_least_rate_gets_a_start_between_the_demonstrations_off_the_slow_regression():
    """NShape's 4th demonstration held out: its start sits where the regression is nearly still
    (every demonstration starts at rest); without the floor κ|x − x*| the field is still far
    from the target after 5 of the demonstration's durations (benchmarks/bench_demonstration.py's
    run), with it the target is reached."""
    demos = lasa_demonstrations("NShape")
    t, x = demos[3]
    others = demos[:3] + demos[4:]
    times = np.linspace(0.0, 5.0 * t[-1], 5001)
    reached = {}
    for least_rate in (0.0, 0.03):
        field = DemonstrationField.fit(others, least_rate=least_rate)
        path = field.rollout(x[0], times, substeps=5)
        reached[least_rate] = float(np.linalg.norm(path[-1] - field.target))
        lyapunov = field.lyapunov_value(path)
        assert np.all(np.diff(lyapunov) <= LYAPUNOV_SLACK * lyapunov[:-1] + 1e-300)  # still stable
    assert reached[0.0] > 10.0 and reached[0.03] < 1.0, reached


# ---- bad input
def _line(n=50, end=(0.0, 0.0), start=(1.0, 2.0), d=2):
    t = np.linspace(0.0, 1.0, n)
    s = np.linspace(0.0, 1.0, n)[:, None]
    a, b = np.resize(np.asarray(start, float), d), np.resize(np.asarray(end, float), d)
    return t, (1 - s) * a + s * b


@pytest.mark.parametrize(
    ("demos", "options", "error", "match"),
    [
        ([_line(), _line(d=3)], {}, DimensionError, r"demos\[1\] has dimension 3, demos\[0\] has 2"),
        (
            [_line(), _line(n=1)],
            {},
            InvalidParameterError,
            r"demos\[1\] has 1 sample\(s\); expected at least 2",
        ),
        (
            [_line(), (_line()[0], np.where(np.arange(100).reshape(50, 2) == 7, np.nan, _line()[1]))],
            {},
            NonFiniteError,
            r"demos\[1\]: x\[3\] is not finite",
        ),
        (
            [_line(), (np.r_[0.0, 0.5, 0.5, np.linspace(0.6, 1, 47)], _line()[1])],
            {},
            InvalidParameterError,
            r"demos\[1\]: t\[2\] = 0.5 s after t\[1\] = 0.5 s",
        ),
        (
            [_line(), _line(end=(0.5, 0.0))],
            {"target_tolerance": 0.1},
            InvalidParameterError,
            r"expected every demonstration to end at one target, within target_tolerance = 0.1",
        ),
        (
            [_line(n=5), _line(n=5)],
            {"components": 6, "stride": 1},
            InvalidParameterError,
            r"components = 6 with 10 samples",
        ),
        ([_line()], {"lyapunov": "sos"}, InvalidParameterError, r"lyapunov = 'sos'"),
        ([_line()], {"components": 0}, InvalidParameterError, r"components = 0"),
        (
            [_line()],
            {"decrease": 1.5},
            InvalidParameterError,
            r"decrease = 1.5; expected a number in \(0, 4/3\)",
        ),
        ([_line()], {"least_rate": -0.1}, InvalidParameterError, r"least_rate"),
        ([], {}, InvalidParameterError, r"expected a non-empty sequence of \(t, x\) pairs"),
        ([(np.zeros(3),)], {}, InvalidParameterError, r"demos\[0\] = .*expected a pair \(t, x\)"),
        ([(np.linspace(0, 1, 4), np.zeros((5, 2)))], {}, DimensionError, r"demos\[0\]: t \(4,\), x \(5, 2\)"),
    ],
)
def test_bad_demonstrations_are_refused_by_name(demos, options, error, match):
    with pytest.raises(error, match=match):
        DemonstrationField.fit(demos, **options)


def test_a_point_of_the_wrong_size_is_refused(angle):
    with pytest.raises(DimensionError, match=r"q has shape \(3,\); expected \(2,\)"):
        angle.value(np.zeros(3))


def test_a_point_that_is_not_finite_or_too_far_is_named_not_a_silent_nan(angle):
    with pytest.raises(NonFiniteError, match=r"q = \[nan, 0.0\]; expected 2 finite numbers"):
        angle.value([np.nan, 0.0])
    with pytest.raises(NonFiniteError, match=r"q = \[inf, 0.0\]"):
        angle.value_and_rate([np.inf, 0.0], [0.0, 0.0])
    far = np.array([1e300, 0.0])
    assert not np.all(np.isfinite(angle.evaluate(far[None, :])[0]))  # what the regression gives there
    with pytest.raises(
        NonFiniteError, match=r"the field is not finite at x = \[1e\+300, 0.0\]: a point that far"
    ):
        angle.value(far)
