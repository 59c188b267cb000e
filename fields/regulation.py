"""Regulation: go to a posture and stay there."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from pvfc.errors import InvalidParameterError

from .field import VelocityField

__all__ = ["RegulationField"]


class RegulationField(VelocityField):
    """``V(q) = −k e / √(1 + (k|e| / v_max)²)`` with ``e = q − q*``: toward the target posture q*.

    Near q* it is the linear field −k e (speed gain k); far from it the speed saturates at
    v_max, so the field stays bounded, as PVFC's energy budget Ē needs (eq. 11).
    With ``max_speed=None`` the field is the plain linear −k e.

    Args:
        target: the posture q* ∈ Rⁿ.
        gain: k [1/s].
        max_speed: v_max [rad/s or m/s], or None.
    """

    def __init__(self, target: ArrayLike, gain: float = 1.0, max_speed: float | None = 1.0) -> None:
        self.target = np.array(target, dtype=float)
        if self.target.ndim != 1 or not np.all(np.isfinite(self.target)):
            raise InvalidParameterError(
                f"target = {self.target.tolist()}; expected a vector of finite positions"
            )
        self.dimension = self.target.size
        self.gain = float(gain)
        self.max_speed = None if max_speed is None else float(max_speed)
        # k ≤ 0 or v_max ≤ 0 would point the field away from q* (or divide by zero)
        if not (0.0 < self.gain < math.inf) or (
            self.max_speed is not None and not 0.0 < self.max_speed < math.inf
        ):
            raise InvalidParameterError(
                f"gain = {gain!r}, max_speed = {max_speed!r}; expected a finite gain > 0 and a finite max_speed > 0 "
                "(or None)"
            )

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(q) = −k e s(e), s = (1 + k²|e|²/v_max²)^(−½)."""
        return self.value_and_rate(q, np.zeros_like(q, dtype=float), t)[0]

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V̇ = −ẏ s + y s³ (y·ẏ)/v_max², with y = k e and ẏ = k v."""
        return self.value_and_rate(q, v, t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and V̇ sharing y, |y|² and s."""
        y: np.ndarray = self.gain * (q - self.target)
        y_dot: np.ndarray = self.gain * v
        if self.max_speed is None:
            return -y, -y_dot
        s = 1.0 / math.sqrt(1.0 + y.dot(y) / self.max_speed**2)
        V: np.ndarray = y * -s
        V_dot: np.ndarray = -s * y_dot + (s**3 * y.dot(y_dot) / self.max_speed**2) * y
        return V, V_dot
