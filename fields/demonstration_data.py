"""Demonstrations as a field fits them: checked (t, x) pairs, their common target and their velocities."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pvfc.arguments import brief
from pvfc.errors import DimensionError, InvalidParameterError, NonFiniteError

__all__ = ["Demonstrations", "checked_demonstrations"]


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Checked demonstrations, stacked.

    Attributes:
        positions: every sample's x, demonstration after demonstration, shape (S, d) [data units].
        velocities: ẋ at each sample (``np.gradient`` along each demonstration's own t), shape (S, d).
        lengths: each demonstration's number of samples, shape (D,).
        target: x*, the mean of the demonstrations' last points, shape (d,).
    """

    positions: np.ndarray
    velocities: np.ndarray
    lengths: np.ndarray
    target: np.ndarray

    @property
    def dimension(self) -> int:
        """The number of coordinates d."""
        return int(self.positions.shape[1])

    @property
    def extent(self) -> float:
        """The largest side of the samples' bounding box [data units]."""
        return float(np.max(self.positions.max(axis=0) - self.positions.min(axis=0)))


def _one(index: int, demonstration: object) -> tuple[np.ndarray, np.ndarray]:
    name = f"demos[{index}]"
    if not isinstance(demonstration, Sequence | np.ndarray) or len(demonstration) != 2:
        raise InvalidParameterError(
            f"{name} = {brief(demonstration)}; expected a pair (t, x): t of shape (T,), x of shape (T, d)"
        )
    t_raw: Any = demonstration[0]
    x_raw: Any = demonstration[1]
    try:
        t, x = np.asarray(t_raw, dtype=float), np.asarray(x_raw, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name}: t and x must be arrays of real numbers") from None
    if t.ndim != 1 or x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise DimensionError(f"{name}: t {t.shape}, x {x.shape}; expected t of shape (T,) and x of shape (T, d)")
    if t.shape[0] < 2:
        raise InvalidParameterError(f"{name} has {t.shape[0]} sample(s); expected at least 2")
    if x.shape[1] < 1:
        raise DimensionError(f"{name}: x {x.shape}; expected at least one coordinate")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        bad = "t" if not np.all(np.isfinite(t)) else "x"
        row = int(np.flatnonzero(~np.isfinite(t if bad == "t" else x).reshape(t.shape[0], -1).all(axis=1))[0])
        raise NonFiniteError(f"{name}: {bad}[{row}] is not finite (NaN or inf); expected finite samples")
    steps = np.diff(t)
    if not np.all(steps > 0.0):
        row = int(np.flatnonzero(~(steps > 0.0))[0])
        raise InvalidParameterError(
            f"{name}: t[{row + 1}] = {t[row + 1]:g} s after t[{row}] = {t[row]:g} s; expected strictly increasing times"
        )
    return t, x


def checked_demonstrations(
    demos: Sequence[tuple[np.ndarray, np.ndarray]], *, target_tolerance: float | None
) -> Demonstrations:
    """The demonstrations checked and stacked, or a named error.

    Refused: not a non-empty sequence of (t, x) pairs; x of different dimensions; fewer than 2
    samples; NaN or inf; t not strictly increasing; last points farther than ``target_tolerance``
    (default: 1 % of the data's extent) from their mean.
    """
    if isinstance(demos, np.ndarray) or not isinstance(demos, Sequence) or len(demos) == 0:
        raise InvalidParameterError(
            f"demos = {brief(demos)}; expected a non-empty sequence of (t, x) pairs"
        )
    pairs = [_one(i, demo) for i, demo in enumerate(demos)]
    dimensions = [x.shape[1] for _, x in pairs]
    if len(set(dimensions)) > 1:
        odd = next(i for i, d in enumerate(dimensions) if d != dimensions[0])
        raise DimensionError(
            f"demos[{odd}] has dimension {dimensions[odd]}, demos[0] has {dimensions[0]}; "
            "expected every demonstration in the same coordinates"
        )
    positions = np.vstack([x for _, x in pairs])
    velocities = np.vstack([np.gradient(x, t, axis=0) for t, x in pairs])
    ends = np.array([x[-1] for _, x in pairs])
    target = ends.mean(axis=0)
    extent = float(np.max(positions.max(axis=0) - positions.min(axis=0)))
    tolerance = 0.01 * extent if target_tolerance is None else float(target_tolerance)
    if not tolerance >= 0.0:
        raise InvalidParameterError(f"target_tolerance = {target_tolerance!r}; expected a number >= 0")
    misses = np.linalg.norm(ends - target, axis=1)
    if np.any(misses > tolerance):
        worst = int(np.argmax(misses))
        raise InvalidParameterError(
            f"demos[{worst}] ends at {np.round(ends[worst], 6).tolist()}, {misses[worst]:.6g} from the "
            f"demonstrations' mean end {np.round(target, 6).tolist()}; expected every demonstration to end "
            f"at one target, within target_tolerance = {tolerance:.6g}"
        )
    return Demonstrations(
        positions=positions,
        velocities=velocities,
        lengths=np.array([t.shape[0] for t, _ in pairs]),
        target=target,
    )
