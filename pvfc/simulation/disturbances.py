"""What the environment does to a run: external force windows, pushes, and torque outages."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameterError
from ..model.robot import Robot

__all__ = ["ForceWindow", "MotionPush", "Outage", "push"]


@dataclass(frozen=True)
class ForceWindow:
    """A constant external joint torque τ_e on ``start ≤ t < end`` [s, N·m].

    A subclass may make τ_e depend on the state (``torque_at(q, v)``, as `MotionPush` does). The
    adaptive mode evaluates it at every step of its integrator; the sampled mode once per period
    piece (at the piece's middle time, the state at its start) and holds it over the piece, as it
    holds the controller's torque. An environment that stores energy (a spring, a wall) is then
    sampled, not integrated, and can do net work on the robot: put it in the plant (a MuJoCo
    scene's contacts, `pvfc.experiments.wall_scene.WallPlant`) instead.
    """

    start: float
    end: float
    torque: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque", tuple(float(x) for x in self.torque))
        if not self.end > self.start:
            raise InvalidParameterError(
                f"ForceWindow end = {self.end} s must be after start = {self.start} s"
            )
        if not all(math.isfinite(x) for x in self.torque):
            raise InvalidParameterError(
                f"ForceWindow torque = {list(self.torque)}: expected finite values [N·m]"
            )

    def check(self, n: int) -> None:
        """Raise if this window does not fit a robot with n joints."""
        if len(self.torque) != n:
            raise InvalidParameterError(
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
            raise InvalidParameterError(f"MotionPush magnitude = {self.magnitude}: expected a finite value")
        if self.magnitude < 0.0:  # a brake −|a| q̇/|q̇| flips at rest every step: a sliding mode, not a push
            raise InvalidParameterError(
                f"MotionPush magnitude = {self.magnitude:g}; expected >= 0 (it pushes along the motion); "
                "a brake against it switches sign at rest: use plant friction (JointFriction) or a ForceWindow"
            )
        if self.robot is not None and self.robot.nv != n:
            raise InvalidParameterError(
                f"MotionPush weighs by robot '{self.robot.name}' ({self.robot.nv} joints); the robot has {n}"
            )

    def torque_at(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The push ``magnitude · q̇/|q̇|`` or ``magnitude · M q̇/|q̇|`` (zero at rest) [N·m]."""
        speed = float(np.sqrt(v @ v))
        if speed == 0.0:
            return np.zeros_like(v)
        direction = v / speed
        force: np.ndarray = self.magnitude * (
            self.robot.mass_matrix(q) @ direction if self.robot else direction
        )
        return force


def push(time: float, impulse: Sequence[float], duration: float = 0.1) -> ForceWindow:
    """A manual push: a force pulse of the given joint impulse ∫τ_e dt [N·m·s] spread over ``duration``."""
    if not duration > 0.0:
        raise InvalidParameterError(f"push duration = {duration} s; expected > 0")
    return ForceWindow(time, time + duration, tuple(float(x) / duration for x in impulse))


@dataclass(frozen=True)
class Outage:
    """Controller torques are zero on ``start ≤ t < end`` (a power outage) [s].

    The whole controller is off: its flywheel is frozen, so the outage itself neither puts energy
    into nor takes it out of the augmented system; the arm coasts under friction and external forces.
    """

    start: float
    end: float

    def __post_init__(self) -> None:
        if not self.end > self.start:
            raise InvalidParameterError(f"Outage end = {self.end} s must be after start = {self.start} s")

    def active(self, t: float) -> bool:
        """True while the torques are cut."""
        return self.start <= t < self.end
