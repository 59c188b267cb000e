"""How a path reproduces a demonstration: the LASA handwriting set's scores, for any trajectory.

A *reproduction* is a path x(t) (T_r × d, on its own times) started where a demonstration
(t_k, x_k), k = 0…K−1, starts: the field's own kinematic rollout ẋ = V(x), or the path a closed
loop drove. Against the demonstration it is scored as the LASA literature scores learned fields
(Khansari-Zadeh & Billard, RAS 2014, Sec. 6; Figueroa & Billard, CoRL 2018, Sec. 6), on the
demonstration's own time stamps (the reproduction resampled there, linearly, held after its end):

- velocity RMSE  √(1/K Σₖ |ẋ(t_k) − ẋ_k|²) [units/s], ẋ_k by ``np.gradient`` of the demonstration;
- swept error area  Σₖ A(x(t_k), x(t_{k+1}), x_{k+1}, x_k) [units²], A the area of the quadrilateral
  of two consecutive pairs of time-matched points (the shoelace formula on each of its two
  triangles, so a quadrilateral whose sides cross counts both lobes);
- DTW distance: the least sum of |x(s_i) − x_j| over monotone alignments of the two sample
  sequences (dynamic time warping, symmetric step pattern of weight 1, by ``dtw-python``)
  [units]: the shape's error with the timing left out. Here the reproduction is taken at K
  instants s_i evenly spaced from its start to the time it reaches the target (its whole record
  if it never does), so a reproduction that runs slower or faster than the demonstration is not
  cut short or padded: only its path counts;
- final distance to the target |x(T) − x*| [units], and the time to reach it: the first recorded
  time with |x(t) − x*| ≤ ``tolerance`` (NaN when never) [s].

The functions take plain arrays, so the same code scores a rollout in the data's millimetres and
a robot's path mapped back to them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, InvalidParameterError, MissingDependencyError, NonFiniteError

__all__ = [
    "Reproduction",
    "dtw_distance",
    "reach_time",
    "resampled",
    "score",
    "swept_error_area",
    "velocity_rmse",
]


def _path(name: str, value: ArrayLike, rows: int | None = None) -> np.ndarray:
    """``value`` as a finite (T, d) float array, T ≥ 2, or a named error."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name}: expected an array of real numbers of shape (T, d)") from None
    if array.ndim != 2 or array.shape[0] < 2 or (rows is not None and array.shape[0] != rows):
        expected = f"({rows}, d)" if rows is not None else "(T, d) with T >= 2"
        raise DimensionError(f"{name} has shape {array.shape}; expected {expected}")
    if not np.all(np.isfinite(array)):
        row = int(np.flatnonzero(~np.isfinite(array).all(axis=1))[0])
        raise NonFiniteError(f"{name}[{row}] is not finite (NaN or inf); expected a finite path")
    return array


def _times(name: str, value: ArrayLike, rows: int) -> np.ndarray:
    """Strictly increasing finite times, one per row of a path."""
    t = np.asarray(value, dtype=float)
    if t.shape != (rows,):
        raise DimensionError(f"{name} has shape {t.shape}; expected ({rows},), one time per sample")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
        raise InvalidParameterError(f"{name}: expected finite, strictly increasing times [s]")
    return t


def resampled(t: ArrayLike, x: ArrayLike, times: ArrayLike) -> np.ndarray:
    """The path x (T, d) on its times t (T,) at ``times`` (K,), linearly; held at x[0] before t[0], x[-1] after."""
    path = _path("x", x)
    own = _times("t", t, path.shape[0])
    at = np.asarray(times, dtype=float)
    return np.column_stack([np.interp(at, own, path[:, i]) for i in range(path.shape[1])])


def velocity_rmse(demo_t: ArrayLike, demo_x: ArrayLike, t: ArrayLike, v: ArrayLike) -> float:
    """√(1/K Σₖ |v(t_k) − ẋ_k|²) [units/s]: the reproduction's velocity v (on times t) at the demonstration's.

    ẋ_k is ``np.gradient`` of the demonstration along its own times (central differences).
    """
    demo = _path("demo_x", demo_x)
    times = _times("demo_t", demo_t, demo.shape[0])
    velocity = _path("v", v)
    if velocity.shape[1] != demo.shape[1]:
        raise DimensionError(f"v has {velocity.shape[1]} coordinates, the demonstration {demo.shape[1]}")
    error = resampled(t, velocity, times) - np.gradient(demo, times, axis=0)
    return float(np.sqrt(np.mean(np.einsum("ki,ki->k", error, error))))


def _triangle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """|area| of the triangles (a_k, b_k, c_k), rows of (K, 2) arrays."""
    u, w = b - a, c - a
    return 0.5 * np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])


def swept_error_area(demo_x: ArrayLike, x: ArrayLike) -> float:
    """Σₖ area of (x_k, x_{k+1}, d_{k+1}, d_k) [units²] for two planar paths of time-matched samples (K × 2).

    Each quadrilateral is split along its diagonal x_k–d_{k+1} into two triangles whose areas
    add, so where the paths cross between two samples both lobes count (module docstring).
    """
    demo = _path("demo_x", demo_x)
    path = _path("x", x, rows=demo.shape[0])
    if demo.shape[1] != 2 or path.shape[1] != 2:
        raise DimensionError(
            f"swept_error_area: paths of {demo.shape[1]} and {path.shape[1]} coordinates; expected planar (K, 2)"
        )
    first = _triangle(path[:-1], path[1:], demo[1:])
    second = _triangle(path[:-1], demo[1:], demo[:-1])
    return float(np.sum(first + second))


def dtw_distance(demo_x: ArrayLike, x: ArrayLike) -> float:
    """The DTW distance [units]: least Σ |x_i − d_j| over monotone alignments (symmetric1 steps).

    Computed by ``dtw-python``; the sums are of Euclidean distances.
    """
    demo, path = _path("demo_x", demo_x), _path("x", x)
    if demo.shape[1] != path.shape[1]:
        raise DimensionError(f"dtw_distance: paths of {demo.shape[1]} and {path.shape[1]} coordinates")
    try:
        import dtw
    except ImportError as err:
        raise MissingDependencyError("the DTW distance needs dtw-python: pip install dtw-python") from err
    alignment = dtw.dtw(path, demo, step_pattern=dtw.symmetric1, distance_only=True)
    return float(alignment.distance)


def reach_time(t: ArrayLike, x: ArrayLike, target: ArrayLike, tolerance: float) -> float:
    """The first of the times t (T,) at which |x(t) − target| ≤ ``tolerance``; NaN if none [s]."""
    path = _path("x", x)
    times = _times("t", t, path.shape[0])
    goal = np.asarray(target, dtype=float)
    if goal.shape != (path.shape[1],):
        raise DimensionError(f"target has shape {goal.shape}; expected ({path.shape[1]},)")
    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance > 0.0):
        raise InvalidParameterError(f"tolerance = {tolerance!r}; expected a finite number > 0")
    within = np.flatnonzero(np.linalg.norm(path - goal, axis=1) <= tolerance)
    return float(times[within[0]]) if within.size else math.nan


@dataclass(frozen=True)
class Reproduction:
    """One reproduction's scores against its demonstration (module docstring); lengths in the data's units.

    Attributes:
        velocity_rmse: [units/s].
        swept_error_area: [units²].
        dtw: the DTW distance [units].
        final_distance: |x(T) − x*| at the end of the record [units].
        reach_time: first time within the tolerance of x* [s]; NaN when never.
    """

    velocity_rmse: float
    swept_error_area: float
    dtw: float
    final_distance: float
    reach_time: float

    @property
    def reached(self) -> bool:
        """Whether the path came within the tolerance of the target."""
        return math.isfinite(self.reach_time)

    def as_dict(self, prefix: str = "") -> dict[str, float]:
        """The scores by name, ``prefix`` before each (for a scenario's metrics)."""
        return {f"{prefix}{name}": value for name, value in asdict(self).items()}


def score(
    demo_t: ArrayLike,
    demo_x: ArrayLike,
    t: ArrayLike,
    x: ArrayLike,
    v: ArrayLike,
    target: ArrayLike,
    tolerance: float,
) -> Reproduction:
    """A reproduction (x, v on times t) scored against a demonstration (demo_t, demo_x) and the target x*.

    ``tolerance`` is the reach tolerance in the same units as x. The velocity RMSE and the swept
    error area take the reproduction at the demonstration's times; the DTW distance takes it at
    as many instants from its start to its reach time (module docstring).
    """
    demo = _path("demo_x", demo_x)
    times = _times("demo_t", demo_t, demo.shape[0])
    path = _path("x", x)
    own = _times("t", t, path.shape[0])
    on_demo = resampled(own, path, times)
    goal = np.asarray(target, dtype=float)
    reached = reach_time(own, path, goal, tolerance)
    end = reached if math.isfinite(reached) else float(own[-1])
    along = resampled(own, path, np.linspace(float(own[0]), end, demo.shape[0]))
    return Reproduction(
        velocity_rmse=velocity_rmse(times, demo, own, v),
        swept_error_area=swept_error_area(demo, on_demo) if demo.shape[1] == 2 else math.nan,
        dtw=dtw_distance(demo, along),
        final_distance=float(np.linalg.norm(path[-1] - goal)),
        reach_time=reached,
    )
