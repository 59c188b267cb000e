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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pvfc.fields.field import compiled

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

    ``actuator_work`` is ∫τ_appliedᵀq̇ dt, the work of the torque the actuators applied (a
    :class:`~pvfc.simulation.hardware.HardwarePlant`'s may differ from the command; a
    :class:`PinocchioPlant` reports the held command's τᵀΔq, computed with its step), or None: the
    loop then takes the command's τᵀΔq.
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
    """The plant on Pinocchio's forward dynamics (ABA), stepped by classic RK4.

    Between the four ABA calls of a step, the stage arithmetic (each stage's configuration in
    Pinocchio's form, its velocity and friction) runs in two small kernels
    (:func:`pvfc.fields.field.compiled`): at n ≤ 7 each numpy call costs more than that arithmetic.
    """

    # the stage arithmetic's constants, (5, n): Pinocchio index, continuous?, Coulomb, viscous, ε
    _constants: np.ndarray = field(init=False, repr=False, compare=False)
    # its work rows: the four stage velocities, a stage's torque (friction in), a stage's configuration
    _work: np.ndarray = field(init=False, repr=False, compare=False)
    _views: tuple[np.ndarray, ...] = field(
        init=False, repr=False, compare=False
    )  # those rows, as ABA takes them

    def __post_init__(self) -> None:
        super().__post_init__()
        robot, n, nq = self.robot, self.robot.nv, self.robot.model.nq
        constants = np.zeros((5, n))
        constants[0, robot._direct_v] = robot._direct_q
        constants[0, robot._wrapped_v] = robot._wrapped_q
        constants[1, robot._wrapped_v] = 1.0
        constants[4] = 1.0  # ε without friction: any positive number, its Coulomb coefficient is 0
        if self.friction is not None:
            constants[2], constants[3], constants[4] = (
                self.friction.coulomb,
                self.friction.viscous,
                self.friction.smoothing,
            )
        work = np.zeros((6, max(n, nq)))
        views = (*(work[k, :n] for k in range(5)), work[5, :nq])
        object.__setattr__(self, "_constants", constants)
        object.__setattr__(self, "_work", work)
        object.__setattr__(self, "_views", views)

    def dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> PlantDynamics:
        """q̈ = ABA(q, q̇, τ + τ_friction), τ_friction and g_plantᵀq̇."""
        robot = self.robot
        tau_friction = self.friction.torque(v) if self.friction is not None else np.zeros(robot.nv)
        q_pin = robot.to_pinocchio(q)
        a = pin.aba(robot.model, robot.data, q_pin, v, tau + tau_friction)
        gravity_power = (
            float(pin.computeGeneralizedGravity(robot.model, robot.data, q_pin) @ v)
            if robot.gravity_does_work
            else 0.0
        )
        return PlantDynamics(a, tau_friction, gravity_power)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Classic RK4 under the constant torque ``tau`` (controller + external) plus friction.

        ``actuator_work`` is the held torque's exact work τᵀ(q_end − q_start).
        """
        model, data = self.robot.model, self.robot.data
        aba, (stage, combine) = pin.aba, _KERNELS or _compile_kernels()
        constants, rows = self._constants, self._work
        v1, v2, v3, v4, u, q_pin = self._views
        tau = np.asarray(tau, dtype=float)
        h = dt / substeps
        half, sixth = 0.5 * h, h / 6.0
        friction_work = work = 0.0
        for _ in range(substeps):
            # stage k: its configuration q ⊕ c·(stage k−1's velocity) in Pinocchio's form, its
            # velocity q̇ + c·(stage k−1's acceleration), and τ + τ_friction there
            p1 = stage(q, v, 0.0, 0, v, tau, constants, rows)
            a1 = aba(model, data, q_pin, v1, u)
            p2 = stage(q, v, half, 1, a1, tau, constants, rows)
            a2 = aba(model, data, q_pin, v2, u)
            p3 = stage(q, v, half, 2, a2, tau, constants, rows)
            a3 = aba(model, data, q_pin, v3, u)
            p4 = stage(q, v, h, 3, a3, tau, constants, rows)
            a4 = aba(model, data, q_pin, v4, u)
            friction_work += sixth * (p1 + 2.0 * (p2 + p3) + p4)
            q_next, v_next = np.empty_like(q), np.empty_like(q)
            work += combine(q, sixth, rows, a1, a2, a3, a4, tau, q_next, v_next)
            q, v = q_next, v_next
        return PlantStep(q, v, friction_work, work)


_KERNELS: tuple[Callable[..., float], Callable[..., float]] | None = None  # compiled at the first step


def _compile_kernels() -> tuple[Callable[..., float], Callable[..., float]]:
    global _KERNELS
    _KERNELS = (compiled(_rk4_stage), compiled(_rk4_combine))
    return _KERNELS


def _rk4_stage(
    q: np.ndarray,
    v: np.ndarray,
    c: float,
    k: int,
    acceleration: np.ndarray,
    tau: np.ndarray,
    constants: np.ndarray,
    rows: np.ndarray,
) -> float:
    """RK4's stage k (0–3) from stage k − 1: its velocity, configuration and torque, into ``rows``.

    ``rows[k]`` ← q̇ + c·acceleration; ``rows[5]`` ← q ⊕ c·rows[k − 1], Pinocchio's configuration
    at the local coordinates q + c·rows[k − 1] (``pin.integrate`` for every 1-DoF joint:
    (cos, sin) of a continuous joint, the coordinate itself otherwise); ``rows[4]`` ← τ +
    τ_friction(rows[k]). Stage 0 is (q, q̇) itself. Returns the friction power τ_frictionᵀrows[k] [W].
    A kernel (:func:`pvfc.fields.field.compiled`).
    """
    power = 0.0
    for i in range(q.shape[0]):
        vi = v[i] + c * acceleration[i] if k else v[i]
        rows[k, i] = vi
        x = q[i] + c * rows[k - 1, i] if k else q[i]
        j = int(constants[0, i])
        if constants[1, i]:
            rows[5, j] = math.cos(x)
            rows[5, j + 1] = math.sin(x)
        else:
            rows[5, j] = x
        f = -(constants[2, i] * math.tanh(vi / constants[4, i]) + constants[3, i] * vi)
        rows[4, i] = tau[i] + f
        power += f * vi
    return power


def _rk4_combine(
    q: np.ndarray,
    sixth: float,
    rows: np.ndarray,
    a1: np.ndarray,
    a2: np.ndarray,
    a3: np.ndarray,
    a4: np.ndarray,
    tau: np.ndarray,
    q_next: np.ndarray,
    v_next: np.ndarray,
) -> float:
    """RK4's weighted sum of the four stages (velocities ``rows[:4]``) into (q_next, v_next); returns τᵀ(q_next − q).

    A kernel (:func:`pvfc.fields.field.compiled`).
    """
    work = 0.0
    for i in range(q.shape[0]):
        q_next[i] = q[i] + sixth * (rows[0, i] + 2.0 * (rows[1, i] + rows[2, i]) + rows[3, i])
        v_next[i] = rows[0, i] + sixth * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i])
        work += tau[i] * (q_next[i] - q[i])
    return work
