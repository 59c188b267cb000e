"""Kinematic rollouts of a field: ẋ = V(x) integrated from many starts at once (classical RK4)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from pvfc.arguments import positive_integer
from pvfc.errors import DimensionError, InvalidParameterError

__all__ = ["rollout"]


def rollout(
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    dimension: int,
    start: ArrayLike,
    times: ArrayLike,
    *,
    substeps: int = 1,
) -> np.ndarray:
    """ẋ = V(x) from ``start`` ((d,) or (N, d)) sampled at ``times`` (M,) [s]: shape (M, d) or (M, N, d).

    ``evaluate(X)`` gives (V(X), ∂V/∂x) at the rows of X (a field's ``evaluate``; d = ``dimension``).
    Fixed-step RK4, ``substeps`` steps between consecutive times, every start in one batch: how
    LASA's reproductions are scored, on the demonstration's own time stamps.
    """
    substeps = positive_integer("substeps", substeps)
    x0 = np.asarray(start, dtype=float)
    single = x0.ndim == 1
    X = np.atleast_2d(x0).copy()
    if X.ndim != 2 or X.shape[1] != dimension or not np.all(np.isfinite(X)):
        raise DimensionError(f"start has shape {x0.shape}; expected finite ({dimension},) or (N, {dimension})")
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise InvalidParameterError(f"times has shape {t.shape}; expected finite, strictly increasing times (M,)")
    out = np.empty((t.size, *X.shape))
    out[0] = X
    for i, step in enumerate(np.diff(t)):
        h = step / substeps
        for _ in range(substeps):
            k1 = evaluate(X)[0]
            k2 = evaluate(X + 0.5 * h * k1)[0]
            k3 = evaluate(X + 0.5 * h * k2)[0]
            k4 = evaluate(X + h * k3)[0]
            X = X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[i + 1] = X
    return out[:, 0] if single else out
