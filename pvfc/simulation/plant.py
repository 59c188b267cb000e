"""The plant contract, the robot being driven, and its Pinocchio implementation.

A [`Plant`][pvfc.simulation.Plant] is the true robot: its dynamics (which may differ from the controller's
model), its joint friction and its actuators' limits. The simulation loop talks to it through
[`Plant.step`][pvfc.simulation.plant.Plant.step] (a fixed interval under a held torque) and, in the adaptive
mode, through [`ContinuousPlant.dynamics`][pvfc.simulation.plant.ContinuousPlant.dynamics] (the right-hand
side an ODE solver integrates). [`PinocchioPlant`][pvfc.simulation.PinocchioPlant] is both;
[`MuJoCoPlant`][pvfc.simulation.mujoco_plant.MuJoCoPlant] steps itself.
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

__all__ = [
    "ContinuousPlant",
    "JointFriction",
    "PinocchioPlant",
    "Plant",
    "PlantDynamics",
    "PlantStep",
    "PlantSteps",
    "RK4Kernels",
    "rk4_kernels",
]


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
    [`HardwarePlant`][pvfc.simulation.HardwarePlant]'s may differ from the command; a
    [`PinocchioPlant`][pvfc.simulation.PinocchioPlant] reports the held command's τᵀΔq, computed with its
    step), or None: the loop then takes the command's τᵀΔq.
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
        """Whether `step` passes its whole torque through actuator effects (delay, lag, clipping).

        Such a plant would delay and lag an environment's torque added to the command as if it were
        the controller's, so the loop refuses force windows on it. False by default: the torque
        given is the torque applied (a [`HardwarePlant`][pvfc.simulation.HardwarePlant] says True).
        """
        return False

    def reset(self) -> None:  # noqa: B027 - a hook: plants without a history have nothing to forget
        """Forget any history (sensor filters, actuator state) before a run."""

    def measure(self, q: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """What the controller measures of the true (q, q̇) at a sample; exact by default."""
        return q, v

    def scene_work(self) -> float:
        """The work the plant's own scene (contacts: a wall in its MuJoCo scene) did on the robot since `reset` [J].

        The environment inside the plant, which no force window carries: the energy report books it
        with the environment's work. 0 for a plant without a scene.
        """
        return 0.0

    def effect_work(self) -> dict[str, float]:
        """The energy each hardware effect put in beyond what the controller paid for, since `reset` [J].

        By name; none for a plant whose sensors and actuators are exact (a
        [`HardwarePlant`][pvfc.simulation.HardwarePlant] has one per effect).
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
    ([`pvfc.jit.compiled`][pvfc.jit.compiled]) on one work array: at n ≤ 7 each numpy call costs more
    than that arithmetic, and a kernel's call costs by the argument. The RK4 is those three row
    kernels ([`rk4_kernels`][pvfc.simulation.plant.rk4_kernels]):
    [`step`][pvfc.simulation.plant.PinocchioPlant.step] calls them for one state,
    [`step_rows`][pvfc.simulation.plant.PinocchioPlant.step_rows] for each of N states
    ([`simulate_batch`][pvfc.simulation.simulate_batch]), so the two cannot differ.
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
        n, nq = self.robot.nv, self.robot.model.nq
        rows = self._new_work(1)[0]
        views = (*(rows[k, :n] for k in range(4)), rows[_TORQUE, :n], rows[_CONFIGURATION, :nq])
        self._buffers.work = (rows, views)
        return rows, views

    def _new_work(self, count: int) -> np.ndarray:
        """``count`` fresh work arrays, (count, rows, width): the joints' layout and friction filled in (rows: _ROWS)."""
        robot, n, nq = self.robot, self.robot.nv, self.robot.model.nq
        rows = np.zeros((count, _ROWS, max(n, nq, 4)))  # at least 4 wide: the four stages' friction powers
        rows[:, _INDEX, :n], rows[:, _WRAPPED, :n] = robot._pinocchio_layout.T
        rows[:, _SMOOTHING] = 1.0  # ε without friction: any positive number, its Coulomb coefficient is 0
        if self.friction is not None:
            rows[:, _COULOMB, :n] = self.friction.coulomb
            rows[:, _VISCOUS, :n] = self.friction.viscous
            rows[:, _SMOOTHING, :n] = self.friction.smoothing
        return rows

    def _rows_work(self, count: int) -> tuple[np.ndarray, ...]:
        """The calling thread's work arrays for ``count`` states, kept for its next call with as many.

        Returns the works (count, rows, width), the accelerations (count, n), and ABA's inputs as
        views of the works, (nq or n, count): the configurations, the four stage velocities, the torques.
        """
        kept: tuple[np.ndarray, ...] | None = getattr(self._buffers, "rows", None)
        if kept is not None and kept[0].shape[0] == count:
            return kept
        n, nq = self.robot.nv, self.robot.model.nq
        works = self._new_work(count)
        velocities = tuple(works[:, k, :n].T for k in range(4))
        views = (works[:, _CONFIGURATION, :nq].T, *velocities, works[:, _TORQUE, :n].T)
        self._buffers.rows = (works, np.empty((count, n)), *views)
        return self._buffers.rows  # type: ignore[no-any-return]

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
        kernels = _KERNELS or _compile_kernels()
        aba, begin, stage, end = pin.aba, kernels.begin, kernels.stage, kernels.end
        try:  # the calling thread's work array, made at its first step
            work, (v1, v2, v3, v4, u, q_pin) = self._buffers.work
        except AttributeError:
            work, (v1, v2, v3, v4, u, q_pin) = self._work()
        q, v, tau = _step_inputs(self.robot, q, v, tau)
        h, empty, n = dt / substeps, np.empty, q.shape[0]
        half, sixth = 0.5 * h, h / 6.0
        friction_work = held_work = 0.0
        for _ in range(substeps):
            # stage k: its configuration q ⊕ c·(stage k−1's velocity) in Pinocchio's form, its
            # velocity q̇ + c·(stage k−1's acceleration), and τ + τ_friction there
            begin(q, v, tau, work)
            a1 = aba(model, data, q_pin, v1, u)
            stage(work, 1, half, a1)
            a2 = aba(model, data, q_pin, v2, u)
            stage(work, 2, half, a2)
            a3 = aba(model, data, q_pin, v3, u)
            stage(work, 3, h, a3)
            a4 = aba(model, data, q_pin, v4, u)
            q, v = empty(n), empty(n)
            friction_piece, held_piece = end(work, a4, sixth, q, v)
            friction_work += friction_piece
            held_work += held_piece
        return _new_tuple(PlantStep, (q, v, friction_work, held_work))  # PlantStep(...), in one C call

    def step_rows(
        self,
        Q: ArrayLike,
        V: ArrayLike,
        U: ArrayLike,
        dt: float,
        substeps: int,
        accelerations: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], object],
    ) -> PlantSteps:
        """`step` of every row of (Q, V) under its own held torque: the same RK4 kernels, row by row.

        Args:
            Q: positions, (N, n) [rad or m].
            V: velocities, (N, n) [rad/s or m/s].
            U: each row's held torque (controller + external), (N, n) [N·m or N].
            dt: the interval [s], in ``substeps`` RK4 steps.
            accelerations: ABA at N states at once: ``accelerations(q_pin, v, tau, out)`` writes the
                q̈ of each column of q_pin (nq, N), v and tau (n, N) into the columns of out (n, N),
                e.g. ``pin.abaInParallel(threads, pool, q_pin, v, tau, out)``.

        Each row's stages run the kernels of [`step`][pvfc.simulation.plant.PinocchioPlant.step]; where
        ``accelerations`` gives ``pin.aba``'s bits, each row equals
        [`step`][pvfc.simulation.plant.PinocchioPlant.step] of that row bit for bit (abaInParallel runs ABA in
        Pinocchio's WORLD convention, ``pin.aba`` in LOCAL: they differ in the last bits).
        """
        kernels = _KERNELS or _compile_kernels()
        Q, V, U = _rows_inputs(self.robot, Q, V, U)
        works, A, q_pin, v1, v2, v3, v4, u = self._rows_work(Q.shape[0])
        h = dt / substeps
        half, sixth = 0.5 * h, h / 6.0
        friction_work, held_work = np.zeros(Q.shape[0]), np.zeros(Q.shape[0])
        for _ in range(substeps):
            kernels.begin_rows(Q, V, U, works)
            accelerations(q_pin, v1, u, A.T)
            kernels.stage_rows(works, 1, half, A)
            accelerations(q_pin, v2, u, A.T)
            kernels.stage_rows(works, 2, half, A)
            accelerations(q_pin, v3, u, A.T)
            kernels.stage_rows(works, 3, h, A)
            accelerations(q_pin, v4, u, A.T)
            Q, V = np.empty_like(Q), np.empty_like(V)
            kernels.end_rows(works, A, sixth, Q, V, friction_work, held_work)
        return PlantSteps(Q, V, friction_work, held_work)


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


def _rows_inputs(robot: Robot, Q: ArrayLike, V: ArrayLike, U: ArrayLike) -> tuple[np.ndarray, ...]:
    """Q, V and U as C-ordered float arrays (N, n), N ≥ 1: checked before the row kernels index them."""
    arrays = tuple(np.ascontiguousarray(x, dtype=float) for x in (Q, V, U))
    shape = arrays[0].shape
    if len(shape) != 2 or shape[0] < 1 or shape[1] != robot.nv or any(x.shape != shape for x in arrays):
        shapes = ", ".join(f"{name} {x.shape}" for name, x in zip(("Q", "V", "U"), arrays, strict=True))
        raise DimensionError(
            f"plant step_rows: {shapes}; expected (N, {robot.nv}) each, N ≥ 1, for robot '{robot.name}'"
        )
    return arrays


_FLOAT = np.dtype(np.float64)
_new_tuple = tuple.__new__


class PlantSteps(NamedTuple):
    """N states after one interval (`PinocchioPlant.step_rows`): each row a `PlantStep`.

    Attributes:
        q, v: positions and velocities, (N, n).
        friction_work: each row's ∫τ_frictionᵀq̇ dt, (N,) [J].
        actuator_work: each row's held torque's work τᵀ(q_end − q_start), (N,) [J].
    """

    q: np.ndarray
    v: np.ndarray
    friction_work: np.ndarray
    actuator_work: np.ndarray


# the rows of PinocchioPlant's work array: the four stage velocities, then
_ACCELERATION = 4  # 4–6: the first three stages' accelerations
_TORQUE = 7  # a stage's torque, friction included, as ABA takes it
_CONFIGURATION = 8  # a stage's configuration, in Pinocchio's form (nq entries)
_POSITION = 9  # q at the step's start, local coordinates
_HELD = 10  # the held torque τ
_INDEX, _WRAPPED = 11, 12  # each coordinate's index in Pinocchio's configuration, 1.0 if continuous
_COULOMB, _VISCOUS, _SMOOTHING = 13, 14, 15  # the plant's friction, per joint
_POWER = 16  # entries 0–3: each stage's friction power τ_frictionᵀq̇ [W]
_ROWS = 17


class RK4Kernels(NamedTuple):
    """The RK4's compiled kernels: one state's three (the RK4 itself), and three loops calling them row by row."""

    begin: Callable[..., None]
    stage: Callable[..., None]
    end: Callable[..., tuple[float, float]]
    begin_rows: Callable[..., None]
    stage_rows: Callable[..., None]
    end_rows: Callable[..., None]


_KERNELS: RK4Kernels | None = None  # compiled at the first step


def rk4_kernels() -> RK4Kernels:
    """The RK4's kernels, compiled (`pvfc.jit.compiled`) at the first call: what both steps call."""
    return _KERNELS or _compile_kernels()


def _compile_kernels() -> RK4Kernels:
    global _KERNELS, _BEGIN, _STAGE, _END
    # the kernels the others call, in the globals first (numba reads a kernel's globals when it compiles it)
    _BEGIN, _STAGE, _END = compiled(_rk4_begin), compiled(_rk4_stage), compiled(_rk4_end)
    rows = (compiled(_rk4_begin_rows), compiled(_rk4_stage_rows), compiled(_rk4_end_rows))
    _KERNELS = RK4Kernels(_BEGIN, _STAGE, _END, *rows)
    return _KERNELS


def _rk4_begin(q: np.ndarray, v: np.ndarray, tau: np.ndarray, work: np.ndarray) -> None:
    """RK4's first stage, at (q, q̇): copies q, q̇ and τ into ``work`` and prepares ABA's input. A kernel."""
    for i in range(q.shape[0]):
        work[_POSITION, i] = q[i]
        work[_HELD, i] = tau[i]
        work[0, i] = v[i]
    _STAGE(work, 0, 0.0, v)


def _rk4_stage(work: np.ndarray, k: int, c: float, acceleration: np.ndarray) -> None:
    """RK4's stage k (1–3) from stage k − 1 and its ``acceleration``, into ``work``; k = 0 the first.

    Velocity ← q̇ + c·acceleration; configuration ← q ⊕ c·(stage k − 1's velocity), Pinocchio's
    configuration at the local coordinates q + c·v (``pin.integrate`` for every 1-DoF joint:
    (cos, sin) of a continuous joint, the coordinate itself otherwise); torque ← τ +
    τ_friction(velocity); the stage's friction power τ_frictionᵀ(velocity) [W]. A kernel.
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
    work[_POWER, k] = power


def _rk4_end(
    work: np.ndarray, a4: np.ndarray, sixth: float, q_next: np.ndarray, v_next: np.ndarray
) -> tuple[float, float]:
    """RK4's weighted sums of the four stages into (q_next, v_next). A kernel.

    Returns the step's friction work h/6·(P₁ + 2P₂ + 2P₃ + P₄) [J] and the held torque's τᵀ(q_next − q) [J].
    """
    held_work = 0.0
    for i in range(a4.shape[0]):
        q = work[_POSITION, i]
        q_next[i] = q + sixth * (work[0, i] + 2.0 * (work[1, i] + work[2, i]) + work[3, i])
        a1, a2, a3 = work[_ACCELERATION, i], work[_ACCELERATION + 1, i], work[_ACCELERATION + 2, i]
        v_next[i] = work[0, i] + sixth * (a1 + 2.0 * (a2 + a3) + a4[i])
        held_work += work[_HELD, i] * (q_next[i] - q)
    friction_work = sixth * (work[_POWER, 0] + 2.0 * (work[_POWER, 1] + work[_POWER, 2]) + work[_POWER, 3])
    return friction_work, held_work


def _rk4_begin_rows(Q: np.ndarray, V: np.ndarray, U: np.ndarray, works: np.ndarray) -> None:
    """`_rk4_begin` at every row of (Q, V, U), each into its own work array. A kernel."""
    for r in range(Q.shape[0]):
        _BEGIN(Q[r], V[r], U[r], works[r])


def _rk4_stage_rows(works: np.ndarray, k: int, c: float, A: np.ndarray) -> None:
    """`_rk4_stage` k at every row, from the rows' accelerations A (N, n). A kernel."""
    for r in range(A.shape[0]):
        _STAGE(works[r], k, c, A[r])


def _rk4_end_rows(
    works: np.ndarray,
    A4: np.ndarray,
    sixth: float,
    Q_next: np.ndarray,
    V_next: np.ndarray,
    friction_work: np.ndarray,
    held_work: np.ndarray,
) -> None:
    """`_rk4_end` at every row into (Q_next, V_next); adds each row's works to ``friction_work`` and ``held_work``. A kernel."""
    for r in range(A4.shape[0]):
        friction, held = _END(works[r], A4[r], sixth, Q_next[r], V_next[r])
        friction_work[r] += friction
        held_work[r] += held


#: the kernels the others call: the functions themselves until _compile_kernels puts their compiled
#: forms here, before those that call them compile
_BEGIN: Callable[..., None] = _rk4_begin
_STAGE: Callable[..., None] = _rk4_stage
_END: Callable[..., tuple[float, float]] = _rk4_end
