"""What the environment and the hardware do to a run: forces, outages, plant friction, the plant itself."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .robot import Robot

__all__ = ["ForceWindow", "JointFriction", "MotionPush", "Outage", "Plant", "push"]


@dataclass(frozen=True)
class ForceWindow:
    """A constant external joint torque τ_e on ``start ≤ t < end`` [s, N·m]."""

    start: float
    end: float
    torque: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "torque", tuple(float(x) for x in self.torque))
        if not self.end > self.start:
            raise ValueError(f"ForceWindow end = {self.end} s must be after start = {self.start} s")
        if not all(math.isfinite(x) for x in self.torque):
            raise ValueError(f"ForceWindow torque = {list(self.torque)}: expected finite values [N·m]")

    def check(self, n: int) -> None:
        """Raise if this window does not fit a robot with n joints."""
        if len(self.torque) != n:
            raise ValueError(
                f"ForceWindow on [{self.start:g}, {self.end:g}) s has {len(self.torque)} torques "
                f"{list(self.torque)}; the robot has {n} joints"
            )

    def active(self, t: float) -> bool:
        """True while the force acts."""
        return self.start <= t < self.end

    def torque_at(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """τ_e while active [N·m]; constant here."""
        return np.asarray(self.torque)


@dataclass(frozen=True)
class MotionPush(ForceWindow):
    """A push along the current motion on ``start ≤ t < end``: it always does positive work.

    How a person speeds an arm up by hand. Without ``robot``, ``τ_e = magnitude · q̇/|q̇|``
    (``magnitude`` in N·m). With ``robot``, ``τ_e = magnitude · M(q) q̇/|q̇|``: the push
    accelerates the arm along its own motion at ``magnitude`` [rad/s²] whatever the posture, so
    a push along a contour stays along it. ``torque`` is unused (empty).
    """

    torque: tuple[float, ...] = ()
    magnitude: float = 1.0
    robot: Robot | None = None

    def check(self, n: int) -> None:
        """Raise if this push does not fit a robot with n joints."""
        if not math.isfinite(self.magnitude):
            raise ValueError(f"MotionPush magnitude = {self.magnitude}: expected a finite value")
        if self.robot is not None and self.robot.nv != n:
            raise ValueError(
                f"MotionPush weighs by robot '{self.robot.name}' ({self.robot.nv} joints); the robot has {n}"
            )

    def torque_at(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The push ``magnitude · q̇/|q̇|`` or ``magnitude · M q̇/|q̇|`` (zero at rest) [N·m]."""
        speed = float(np.sqrt(v @ v))
        if speed == 0.0:
            return np.zeros_like(v)
        direction = v / speed
        return self.magnitude * (self.robot.mass_matrix(q) @ direction if self.robot else direction)


def push(time: float, impulse: Sequence[float], duration: float = 0.1) -> ForceWindow:
    """A manual push: a force pulse of the given joint impulse ∫τ_e dt [N·m·s] spread over ``duration``."""
    if not duration > 0.0:
        raise ValueError(f"push duration = {duration} s; expected > 0")
    return ForceWindow(time, time + duration, tuple(float(x) / duration for x in impulse))


@dataclass(frozen=True)
class Outage:
    """Controller torques are zero on ``start ≤ t < end`` (a power outage) [s].

    The whole controller is off: its flywheel is frozen, so the outage itself neither puts energy
    into nor takes it out of the augmented system; the arm coasts under friction and external forces.
    """

    start: float
    end: float

    def __post_init__(self):
        if not self.end > self.start:
            raise ValueError(f"Outage end = {self.end} s must be after start = {self.start} s")

    def active(self, t: float) -> bool:
        """True while the torques are cut."""
        return self.start <= t < self.end


@dataclass(frozen=True)
class JointFriction:
    """Plant friction ``τ_friction = −(c tanh(q̇/ε) + b q̇)``: Coulomb c and viscous b per joint.

    The Coulomb term is regularized over ε [rad/s] so the plant's ODE stays smooth for the adaptive
    integrator (a sign function would make it stiff at every velocity reversal).
    """

    coulomb: tuple[float, ...]
    viscous: tuple[float, ...]
    smoothing: float = 0.01

    def __post_init__(self):
        object.__setattr__(self, "coulomb", tuple(float(x) for x in self.coulomb))
        object.__setattr__(self, "viscous", tuple(float(x) for x in self.viscous))
        if any(c < 0 for c in self.coulomb) or any(b < 0 for b in self.viscous):
            raise ValueError(
                f"friction coefficients must be >= 0; got coulomb={self.coulomb}, viscous={self.viscous}"
            )
        if not self.smoothing > 0:
            raise ValueError(f"friction smoothing ε = {self.smoothing}; expected > 0")

    def torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torque at joint velocity v [N·m]."""
        return -(np.asarray(self.coulomb) * np.tanh(v / self.smoothing) + np.asarray(self.viscous) * v)


@dataclass(frozen=True)
class Plant:
    """The robot being driven, which may differ from the controller's model.

    Attributes:
        robot: the true dynamics (its gravity included).
        friction: joint friction, or None.
        torque_limit: per-joint actuator saturation |τᵢ| ≤ limitᵢ [N·m], or None. An actuator clips
            each joint's torque on its own.
    """

    robot: Robot
    friction: JointFriction | None = None
    torque_limit: tuple[float, ...] | None = field(default=None)

    def __post_init__(self):
        n = self.robot.nv
        if self.friction is not None and (len(self.friction.coulomb) != n or len(self.friction.viscous) != n):
            raise ValueError(
                f"plant friction needs {n} coefficients per kind, one per joint of '{self.robot.name}'"
            )
        if self.torque_limit is not None:
            limit = tuple(float(x) for x in self.torque_limit)
            if len(limit) != n or any(not x > 0 for x in limit):
                raise ValueError(f"torque_limit {limit}: expected {n} positive limits")
            object.__setattr__(self, "torque_limit", limit)
