"""Coulomb friction compensation, eq. (44): ``τᵢ += cᵢ sgn(q̇ᵢ)``, shared by every controller."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidParameterError
from ..model.robot import Robot

__all__ = ["FrictionCompensation"]


@dataclass(frozen=True)
class FrictionCompensation:
    """The compensating torque ``c sgn(q̇)`` of eq. (44), or ``c tanh(q̇/ε)`` when smoothed.

    Its power ``Σ cᵢ|q̇ᵢ|`` is never negative: it puts energy in on purpose, to make up for the
    joints' Coulomb friction.

    Attributes:
        coulomb: c ∈ Rⁿ, the estimates of each joint's Coulomb friction [N·m or N].
        smoothing: ε ≥ 0 [rad/s]; 0 keeps the sign function.
    """

    coulomb: np.ndarray
    smoothing: float = 0.0

    @classmethod
    def for_robot(
        cls, robot: Robot, coulomb: ArrayLike | None, smoothing: float = 0.0
    ) -> FrictionCompensation | None:
        """Checked against the robot (one estimate per joint), or None when ``coulomb`` is None."""
        if not (isinstance(smoothing, int | float) and math.isfinite(smoothing) and smoothing >= 0.0):
            raise InvalidParameterError(f"friction_smoothing = {smoothing}; expected a finite ε >= 0 [rad/s]")
        if coulomb is None:
            return None
        return cls(robot.check_vector(coulomb, "friction_compensation"), float(smoothing))

    def torque(self, v: np.ndarray) -> np.ndarray:
        """C sgn(q̇) (or c tanh(q̇/ε)) ∈ Rⁿ [N·m]."""
        if self.smoothing > 0.0:
            return self.coulomb * np.tanh(v / self.smoothing)
        tau: np.ndarray = self.coulomb * np.sign(v)
        return tau
