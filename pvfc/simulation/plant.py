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
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pvfc.jit import compiled

from ..errors import DimensionError, InvalidParameterError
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

    @property
    def delays_torque(self) -> bool:
        """Whether :meth:`step` passes its whole torque through actuator effects (delay, lag, clipping).

        Such a plant would delay and lag an environment's torque added to the command as if it were
        the controller's, so the loop refuses force windows on it. False by default: the torque
        given is the torque applied (a :class:`~pvfc.simulation.HardwarePlant` says True).
        """
        return False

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
    Pinocchio's form, its velocity and friction) runs in small kernels
    (:func:`pvfc.jit.compiled`) on one work array: at n ≤ 7 each numpy call costs more
    than that arithmetic, and a kernel's call costs by the argument.
    """

    # each thread's work array (rows: see _ROWS) and the views of it ABA takes, made at its first step:
    # a step's stages live there between Python calls, so two threads stepping one plant must not share it
    _buffers: threading.local = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "_buffers", threading.local())

    def __getstate__(self) -> dict[str, Any]:
        """The plant without its work buffers (a copy or an unpickled plant makes its own)."""
        state = dict(self.__dict__)
        del state["_buffers"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_buffers", threading.local())

    def _work(self) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """The calling thread's work array and its views, made at its first step."""
        try:
            work: tuple[np.ndarray, tuple[np.ndarray, ...]] = self._buffers.work
            return work
        except AttributeError:
            pass
        robot, n, nq = self.robot, self.robot.nv, self.robot.model.nq
        rows = np.zeros((_ROWS, max(n, nq)))
        rows[_INDEX, :n], rows[_WRAPPED, :n] = robot._pinocchio_layout.T
        rows[_SMOOTHING] = 1.0  # ε without friction: any positive number, its Coulomb coefficient is 0
        if self.friction is not None:
            rows[_COULOMB, :n] = self.friction.coulomb
            rows[_VISCOUS, :n] = self.friction.viscous
            rows[_SMOOTHING, :n] = self.friction.smoothing
        views = (*(rows[k, :n] for k in range(4)), rows[_TORQUE, :n], rows[_CONFIGURATION, :nq])
        self._buffers.work = (rows, views)
        return rows, views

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
        aba, (begin, stage, end) = pin.aba, _KERNELS or _compile_kernels()
        work, (v1, v2, v3, v4, u, q_pin) = self._work()
        q, v, tau = _step_inputs(self.robot, q, v, tau)
        h = dt / substeps
        half, sixth = 0.5 * h, h / 6.0
        friction_work = held_work = 0.0
        for _ in range(substeps):
            # stage k: its configuration q ⊕ c·(stage k−1's velocity) in Pinocchio's form, its
            # velocity q̇ + c·(stage k−1's acceleration), and τ + τ_friction there
            p1 = begin(q, v, tau, work)
            a1 = aba(model, data, q_pin, v1, u)
            p2 = stage(work, 1, half, a1)
            a2 = aba(model, data, q_pin, v2, u)
            p3 = stage(work, 2, half, a2)
            a3 = aba(model, data, q_pin, v3, u)
            p4 = stage(work, 3, h, a3)
            a4 = aba(model, data, q_pin, v4, u)
            friction_work += sixth * (p1 + 2.0 * (p2 + p3) + p4)
            q, v = np.empty_like(q), np.empty_like(q)
            held_work += end(work, a4, sixth, q, v)
        return PlantStep(q, v, friction_work, held_work)


def _step_inputs(robot: Robot, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> tuple[np.ndarray, ...]:
    """q, q̇ and τ as float vectors of the robot's size: checked before kernels that index them read them."""
    shape = (robot.nv,)
    if (  # the loop's case first, in the fewest calls
        type(q) is np.ndarray
        and type(v) is np.ndarray
        and type(tau) is np.ndarray
        and q.dtype is _FLOAT
        and v.dtype is _FLOAT
        and tau.dtype is _FLOAT
        and q.shape == v.shape == tau.shape == shape
    ):
        return q, v, tau
    arrays = tuple(np.asarray(x, dtype=float) for x in (q, v, tau))
    if any(x.shape != (robot.nv,) for x in arrays):
        shapes = ", ".join(f"{name} {x.shape}" for name, x in zip(("q", "v", "tau"), arrays, strict=True))
        raise DimensionError(f"plant step: {shapes}; expected ({robot.nv},) each for robot '{robot.name}'")
    return arrays


_FLOAT = np.dtype(np.float64)

# the rows of PinocchioPlant's work array: the four stage velocities, then
_ACCELERATION = 4  # 4–6: the first three stages' accelerations
_TORQUE = 7  # a stage's torque, friction included, as ABA takes it
_CONFIGURATION = 8  # a stage's configuration, in Pinocchio's form (nq entries)
_POSITION = 9  # q at the step's start, local coordinates
_HELD = 10  # the held torque τ
_INDEX, _WRAPPED = 11, 12  # each coordinate's index in Pinocchio's configuration, 1.0 if continuous
_COULOMB, _VISCOUS, _SMOOTHING = 13, 14, 15  # the plant's friction, per joint
_ROWS = 16

_KERNELS: tuple[Callable[..., float], ...] | None = None  # compiled at the first step


def _compile_kernels() -> tuple[Callable[..., float], ...]:
    global _KERNELS, _STAGE
    _STAGE = compiled(_rk4_stage)
    _KERNELS = (compiled(_rk4_begin), _STAGE, compiled(_rk4_end))
    return _KERNELS


def _rk4_begin(q: np.ndarray, v: np.ndarray, tau: np.ndarray, work: np.ndarray) -> float:
    """RK4's first stage, at (q, q̇): copies q, q̇ and τ into ``work`` and prepares ABA's input.

    Returns the friction power τ_friction(q̇)ᵀq̇ [W]. A kernel (:func:`pvfc.jit.compiled`).
    """
    for i in range(q.shape[0]):
        work[_POSITION, i] = q[i]
        work[_HELD, i] = tau[i]
        work[0, i] = v[i]
    return _STAGE(work, 0, 0.0, v)


def _rk4_stage(work: np.ndarray, k: int, c: float, acceleration: np.ndarray) -> float:
    """RK4's stage k (1–3) from stage k − 1 and its ``acceleration``, into ``work``; k = 0 the first.

    Velocity ← q̇ + c·acceleration; configuration ← q ⊕ c·(stage k − 1's velocity), Pinocchio's
    configuration at the local coordinates q + c·v (``pin.integrate`` for every 1-DoF joint:
    (cos, sin) of a continuous joint, the coordinate itself otherwise); torque ← τ +
    τ_friction(velocity). Returns the friction power τ_frictionᵀ(velocity) [W]. A kernel.
    """
    power = 0.0
    for i in range(acceleration.shape[0]):
        if k:
            work[_ACCELERATION + k - 1, i] = acceleration[i]
            velocity = work[0, i] + c * acceleration[i]
            x = work[_POSITION, i] + c * work[k - 1, i]
        else:
            velocity = work[0, i]
            x = work[_POSITION, i]
        work[k, i] = velocity
        j = int(work[_INDEX, i])
        if work[_WRAPPED, i]:
            work[_CONFIGURATION, j] = math.cos(x)
            work[_CONFIGURATION, j + 1] = math.sin(x)
        else:
            work[_CONFIGURATION, j] = x
        f = -(work[_COULOMB, i] * math.tanh(velocity / work[_SMOOTHING, i]) + work[_VISCOUS, i] * velocity)
        work[_TORQUE, i] = work[_HELD, i] + f
        power += f * velocity
    return power


def _rk4_end(work: np.ndarray, a4: np.ndarray, sixth: float, q_next: np.ndarray, v_next: np.ndarray) -> float:
    """RK4's weighted sum of the four stages into (q_next, v_next); returns τᵀ(q_next − q). A kernel."""
    held_work = 0.0
    for i in range(a4.shape[0]):
        q = work[_POSITION, i]
        q_next[i] = q + sixth * (work[0, i] + 2.0 * (work[1, i] + work[2, i]) + work[3, i])
        a1, a2, a3 = work[_ACCELERATION, i], work[_ACCELERATION + 1, i], work[_ACCELERATION + 2, i]
        v_next[i] = work[0, i] + sixth * (a1 + 2.0 * (a2 + a3) + a4[i])
        held_work += work[_HELD, i] * (q_next[i] - q)
    return held_work


#: the stage kernel _rk4_begin calls: the function itself until _compile_kernels puts its compiled
#: form here, before _rk4_begin compiles (numba reads the globals a kernel calls when it compiles it)
_STAGE: Callable[..., float] = _rk4_stage
