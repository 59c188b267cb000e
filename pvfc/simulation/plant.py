"""The plant contract, the robot being driven, and its Pinocchio implementation.

A :class:`Plant` is the true robot: its dynamics (which may differ from the controller's model),
its joint friction and its actuators' limits. The simulation loop talks to it through
:meth:`Plant.step` (a fixed interval under a held torque) and, in the adaptive mode, through
:meth:`ContinuousPlant.dynamics` (the right-hand side an ODE solver integrates).
:class:`PinocchioPlant` is both; :class:`~pvfc.simulation.mujoco_plant.MuJoCoPlant` steps itself.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidParameterError
from ..model.robot import Robot

__all__ = ["ContinuousPlant", "JointFriction", "PinocchioPlant", "Plant", "PlantDynamics", "PlantStep"]


@dataclass(frozen=True)
class JointFriction:
    """Plant friction ``τ_friction = −(c tanh(q̇/ε) + b q̇)``: Coulomb c and viscous b per joint.

    The Coulomb term is regularized over ε [rad/s] so the plant's ODE stays smooth for the adaptive
    integrator (a sign function would make it stiff at every velocity reversal).
    """

    coulomb: tuple[float, ...]
    viscous: tuple[float, ...]
    smoothing: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "coulomb", tuple(float(x) for x in self.coulomb))
        object.__setattr__(self, "viscous", tuple(float(x) for x in self.viscous))
        values = self.coulomb + self.viscous
        if not all(math.isfinite(x) and x >= 0 for x in values):
            raise InvalidParameterError(
                f"friction coefficients must be finite and >= 0; got coulomb={self.coulomb}, viscous={self.viscous}"
            )
        if not (math.isfinite(self.smoothing) and self.smoothing > 0):
            raise InvalidParameterError(
                f"friction smoothing ε = {self.smoothing}; expected a finite ε > 0 [rad/s]"
            )

    def torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torque at joint velocity v [N·m]."""
        tau: np.ndarray = -(
            np.asarray(self.coulomb) * np.tanh(v / self.smoothing) + np.asarray(self.viscous) * v
        )
        return tau


class PlantStep(NamedTuple):
    """The plant after one interval: positions, velocities and the friction work ∫τ_frictionᵀq̇ dt [J].

    ``actuator_work`` is ∫τ_appliedᵀq̇ dt when the actuators did not apply the commanded torque
    (a :class:`~pvfc.simulation.hardware.HardwarePlant`), else None: the command's work, τᵀΔq.
    """

    q: np.ndarray
    v: np.ndarray
    friction_work: float
    actuator_work: float | None = None


class PlantDynamics(NamedTuple):
    """The plant's right-hand side at one state.

    Attributes:
        acceleration: q̈ ∈ Rⁿ.
        friction_torque: τ_friction ∈ Rⁿ [N·m].
        gravity_power: g_plant(q)ᵀq̇, the rate at which the plant's potential energy grows [W].
    """

    acceleration: np.ndarray
    friction_torque: np.ndarray
    gravity_power: float


@dataclass(frozen=True)
class Plant(abc.ABC):
    """The robot being driven, which may differ from the controller's model.

    Attributes:
        robot: the true dynamics (its gravity included), in Pinocchio: what the simulator records
            k̄ and the potential energy with.
        friction: joint friction, or None.
        torque_limit: per-joint actuator saturation |τᵢ| ≤ limitᵢ [N·m], or None. An actuator clips
            each joint's torque on its own.
    """

    robot: Robot
    friction: JointFriction | None = None
    torque_limit: tuple[float, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        n = self.robot.nv
        if self.friction is not None and (len(self.friction.coulomb) != n or len(self.friction.viscous) != n):
            raise InvalidParameterError(
                f"plant friction has {len(self.friction.coulomb)} Coulomb and {len(self.friction.viscous)} "
                f"viscous coefficients; '{self.robot.name}' needs {n} of each, one per joint"
            )
        if self.torque_limit is not None:
            limit = tuple(float(x) for x in self.torque_limit)
            if len(limit) != n or any(not x > 0 for x in limit):
                raise InvalidParameterError(f"plant torque_limit = {limit}; expected {n} limits > 0")
            object.__setattr__(self, "torque_limit", limit)

    @abc.abstractmethod
    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Advance (q, q̇) by ``dt`` under the generalized force ``tau`` held constant, in ``substeps`` steps."""

    def reset(self) -> None:  # noqa: B027 - a hook: plants without a history have nothing to forget
        """Forget any history (sensor filters, actuator state) before a run."""

    def measure(self, q: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """What the controller measures of the true (q, q̇) at a sample; exact by default."""
        return q, v

    def effect_work(self) -> dict[str, float]:
        """The energy each hardware effect put in beyond what the controller paid for, since :meth:`reset` [J].

        By name; none for a plant whose sensors and actuators are exact (a
        :class:`~pvfc.simulation.HardwarePlant` has one per effect).
        """
        return {}

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """What the actuators apply of ``tau``: each joint clipped to its limit."""
        if self.torque_limit is None:
            return tau
        limit = np.asarray(self.torque_limit)
        applied: np.ndarray = np.clip(tau, -limit, limit)
        return applied

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½q̇ᵀM_plant(q)q̇ [J]."""
        return self.robot.kinetic_energy(q, v)

    def potential_energy(self, q: np.ndarray) -> float:
        """The plant's potential energy at q (0 when gravity does no work on it) [J]."""
        robot = self.robot
        if not robot.gravity_does_work:
            return 0.0
        return float(pin.computePotentialEnergy(robot.model, robot.data, robot.to_pinocchio(q)))


class ContinuousPlant(Plant):
    """A plant whose dynamics an ODE solver can integrate (the simulator's adaptive mode)."""

    @abc.abstractmethod
    def dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> PlantDynamics:
        """q̈, the friction torque and the gravity power at (q, q̇) under the generalized force ``tau``."""


@dataclass(frozen=True)
class PinocchioPlant(ContinuousPlant):
    """The plant on Pinocchio's forward dynamics (ABA), stepped by classic RK4."""

    _zero: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "_zero", np.zeros(self.robot.nv))

    def dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> PlantDynamics:
        """q̈ = ABA(q, q̇, τ + τ_friction), τ_friction and g_plantᵀq̇."""
        robot = self.robot
        tau_friction = self.friction.torque(v) if self.friction is not None else self._zero
        q_pin = robot.to_pinocchio(q)
        a = pin.aba(robot.model, robot.data, q_pin, v, tau + tau_friction)
        gravity_power = (
            float(pin.computeGeneralizedGravity(robot.model, robot.data, q_pin) @ v)
            if robot.gravity_does_work
            else 0.0
        )
        return PlantDynamics(a, tau_friction, gravity_power)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Classic RK4 under the constant torque ``tau`` (controller + external) plus friction."""
        robot = self.robot
        model, data = robot.model, robot.data
        integrate, aba = pin.integrate, pin.aba
        friction = self.friction
        h = dt / substeps
        weights = (h / 6.0) * np.array((1.0, 2.0, 2.0, 1.0))
        friction_work = 0.0
        u = tau
        for _ in range(substeps):
            # stage configurations by pin.integrate from q's Pinocchio form: exact on the circle of
            # a continuous joint, and one call instead of a conversion per stage
            q_pin = robot.to_pinocchio(q)
            if friction is None:  # the hot path: plain array arithmetic, no stacking
                half = 0.5 * h
                a1 = aba(model, data, q_pin, v, u)
                v2 = v + half * a1
                a2 = aba(model, data, integrate(model, q_pin, half * v), v2, u)
                v3 = v + half * a2
                a3 = aba(model, data, integrate(model, q_pin, half * v2), v3, u)
                v4 = v + h * a3
                a4 = aba(model, data, integrate(model, q_pin, h * v3), v4, u)
                sixth = h / 6.0
                q = q + sixth * (v + 2.0 * (v2 + v3) + v4)
                v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
                continue
            else:
                f1 = friction.torque(v)
                a1 = aba(model, data, q_pin, v, u + f1)
                v2 = v + 0.5 * h * a1
                f2 = friction.torque(v2)
                a2 = aba(model, data, integrate(model, q_pin, 0.5 * h * v), v2, u + f2)
                v3 = v + 0.5 * h * a2
                f3 = friction.torque(v3)
                a3 = aba(model, data, integrate(model, q_pin, 0.5 * h * v2), v3, u + f3)
                v4 = v + h * a3
                f4 = friction.torque(v4)
                a4 = aba(model, data, integrate(model, q_pin, h * v3), v4, u + f4)
                friction_work += float(weights @ np.array((f1 @ v, f2 @ v2, f3 @ v3, f4 @ v4)))
            q = q + weights @ np.array((v, v2, v3, v4))
            v = v + weights @ np.array((a1, a2, a3, a4))
        return PlantStep(q, v, friction_work)
