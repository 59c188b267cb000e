"""Coulomb friction compensation, eq. (44): ``τᵢ += cᵢ sgn(q̇ᵢ)``, shared by every controller."""

from __future__ import annotations

import math
import numbers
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
        """Checked against the robot, or None when ``coulomb`` is None.

        One finite estimate cᵢ ≥ 0 per joint: eq. (44)'s cᵢ are Coulomb friction magnitudes, and a
        negative one would push each joint along its motion's opposite, adding friction instead of
        compensating it. A refused value is named with its joint.
        """
        if (
            isinstance(smoothing, bool)
            or not isinstance(smoothing, numbers.Real)
            or not math.isfinite(smoothing)
            or not smoothing >= 0.0
        ):
            raise InvalidParameterError(
                f"friction_smoothing = {smoothing!r}; expected a finite ε >= 0 [rad/s]"
            )
        if coulomb is None:
            return None
        c = robot.check_vector(coulomb, "friction_compensation")  # shape and finiteness, named
        negative = np.flatnonzero(c < 0.0)
        if negative.size:
            joints = ", ".join(f"{robot.joint_names[i]!r} = {c[i]:g}" for i in negative)
            raise InvalidParameterError(
                f"friction_compensation: {joints}; expected Coulomb friction estimates c >= 0 [N·m] "
                "(eq. 44), one per joint"
            )
        return cls(c, float(smoothing))

    def torque(self, v: np.ndarray) -> np.ndarray:
        """C sgn(q̇) (or c tanh(q̇/ε)) ∈ Rⁿ [N·m]."""
        if self.smoothing > 0.0:
            smooth: np.ndarray = self.coulomb * np.tanh(v / self.smoothing)
            return smooth
        tau: np.ndarray = self.coulomb * np.sign(v)
        return tau
