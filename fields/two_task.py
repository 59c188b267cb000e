"""The two-task field of Section V (Figs. 4–5) for the two-link SCARA."""

from __future__ import annotations

import math

import numpy as np

from .field import VelocityField

__all__ = ["TwoTaskField"]


class TwoTaskField(VelocityField):
    """One field encoding two tasks, Section V.

    ``V(q) = [−k cos q₁,  s (1 + m cos q₂)]``.

    Followed forward (q̇ = βV, β > 0, i.e. γ > 0) link 1 settles at 1.5π — where −cos q₁ = 0 with
    negative slope — and link 2 spins anticlockwise at V₂ = 1 + 0.5 cos q₂ (Task 1). Followed
    backward (β < 0, γ < 0) the stable rest of link 1 is 0.5π and link 2 spins clockwise (Task 2).

    Args:
        settle_gain: k, the rate of link 1's approach to its rest angle per unit β [1/s].
        spin: s, link 2's mean spin rate per unit β [rad/s].
        modulation: m, link 2's speed modulation (0.5 in the paper).
    """

    dimension = 2

    def __init__(self, settle_gain: float = 1.0, spin: float = 1.0, modulation: float = 0.5):
        self.settle_gain = float(settle_gain)
        self.spin = float(spin)
        self.modulation = float(modulation)

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(q) = [−k cos q₁, s(1 + m cos q₂)]."""
        return self.value_and_rate(q, np.zeros(2), t)[0]

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """(∂V/∂q) v = [k sin q₁ · v₁, −s m sin q₂ · v₂]."""
        return self.value_and_rate(q, v, t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and V̇ from one pass over the two angles, in floats."""
        (q1, q2), (v1, v2) = np.asarray(q, dtype=float).tolist(), np.asarray(v, dtype=float).tolist()
        k, s, m = self.settle_gain, self.spin, self.modulation
        return (
            np.array([-k * math.cos(q1), s * (1.0 + m * math.cos(q2))]),
            np.array([k * math.sin(q1) * v1, -s * m * math.sin(q2) * v2]),
        )

    def link2_speed(self, q2: np.ndarray | float) -> np.ndarray:
        """V₂(q₂) = s(1 + m cos q₂), the spin rate of Figs. 5 and 8."""
        speed: np.ndarray = self.spin * (1.0 + self.modulation * np.cos(q2))
        return speed
