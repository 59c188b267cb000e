"""A variable-impedance tracker whose non-passive part an energy tank pays (Ferraguti, Secchi, Fantuzzi).

After Ferraguti, Secchi & Fantuzzi, "A tank-based approach to impedance control with variable
stiffness", ICRA 2013 (and the T-RO 2015 journal version): a reference x_d(t), a stiffness K(t)
that varies in time, a constant damping D, and the impedance force, with ẽ = x_d − x,

    F = K(t) ẽ + D (ẋ_d − ẋ),        τ = g(q) + JᵀF        (J = I in joint space).

The spring's potential V = ½ẽᵀK(t)ẽ is a storage; what makes the impedance non-passive is
(d/dt of V) − (the robot's work on the spring): the stiffness change ½ẽᵀK̇ẽ (Ferraguti's tank
port), and, with a moving reference, the reference's own motion ẽᵀKẋ_d + ẋᵀDẋ_d, which with
respect to the environment's work on the true robot is non-passive too. The tank pays both:

    ṡ = α(s) ẋᵀDẋ − ½ẽᵀK̇ẽ − ẽᵀK ẋ_d − ẋᵀD ẋ_d,        α(s) = fall(s; s_max − ds, s_max),

so the controller's storage H = s + V obeys dH/dt = −ẋᵀF − (1 − α)ẋᵀDẋ and the closed loop's
½q̇ᵀMq̇ + H changes by the environment's work less what is dissipated: it is passive.

**The controller state** is one unit-inertia coordinate x_t with ½x_t² = H, the tank *and* the
spring (so the energy report and k̄ cover both; [`tank_level`][pvfc.control.energy_tank.EnergyTankImpedance.tank_level]
is s alone). In continuous time ([`action`][pvfc.control.energy_tank.EnergyTankImpedance.action]) its
power is dH/dt above.

**The sampled loop** settles H from the held force's work, H_{k+1} = H_k − τ_ctrl,kᵀΔq − (1 − α_k)
× the damping's dissipation, and then chooses K_{k+1}, the tank rule: the stiffness K(t_{k+1}) is
accepted when s_{k+1} = H_{k+1} − ½ẽ_{k+1}ᵀK(t_{k+1})ẽ_{k+1} stays ≥ 0; otherwise the stiffness
change is refused (K_{k+1} = K_k) and, when even that would overdraw the tank (a reference moving
away with the tank empty), the spring relaxes to c·K_k, c ∈ [0, 1], with s_{k+1} = 0: the tank never
goes negative and the loop creates no energy. Above s_max the overflow is dissipated.
``tank_update="explicit"`` is Euler on ṡ instead (K̇ by a forward difference over the period).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import Trajectory

from ..arguments import finite_number
from ..errors import DimensionError, IntegrationError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from .controller import ControlAction, Controller
from .law import check_time
from .static import real_array
from .tank import (
    PAYMENT_SHARE,
    TANK_FLOOR,
    TANK_UPDATES,
    TankLedger,
    checked_tank,
    checked_tank_state,
    smooth_fall,
    tank_state,
)
from .task_map import TaskMap, TaskPoint

__all__ = ["EnergyTankImpedance", "diagonal_gain"]

Stiffness = float | ArrayLike | Callable[[float], ArrayLike]


class EnergyTankImpedance(Controller):
    """Impedance tracking of x_d(t) with a time-varying stiffness K(t), passive through a tank (module docstring).

    Args:
        robot: the controller's model.
        reference: x_d(t) with its velocity: a [`Trajectory`][pvfc.fields.Trajectory] of the
            robot's n coordinates, or with ``frame`` of the frame's 3 world coordinates [m].
        stiffness: K(t) ≥ 0, diagonal: one number, one per coordinate, or a function of t giving
            either [N·m/rad, or N/m in task space].
        damping: D ≥ 0, one number or one per coordinate [N·m·s/rad, or N·s/m].
        tank_capacity: s_max > 0 [J].
        tank: the tank's level s at the start, 0 ≤ s ≤ s_max [J]; None: half full.
        tank_smoothing: ds, the width over which α falls to 0 below s_max, 0 ≤ ds ≤ s_max [J];
            None: s_max/20.
        frame: the frame that tracks x_d (task space), or None (joint space).
        gravity_compensation: add g(q) to τ.
        tank_update: ``"energy-consistent"`` or ``"explicit"``.
    """

    state_names = ("tank",)

    def __init__(
        self,
        robot: Robot,
        reference: Trajectory,
        *,
        stiffness: Stiffness = 100.0,
        damping: ArrayLike = 20.0,
        tank_capacity: float = 10.0,
        tank: float | None = None,
        tank_smoothing: float | None = None,
        frame: str | None = None,
        gravity_compensation: bool = True,
        tank_update: str = "energy-consistent",
    ) -> None:
        self.robot = robot
        self.space = TaskMap(robot, frame)
        d = self.space.dimension
        if not isinstance(reference, Trajectory):
            raise InvalidParameterError(
                f"reference = {reference!r}; expected a pvfc.fields.Trajectory x_d(t)"
            )
        if getattr(reference, "dimension", d) != d:
            raise DimensionError(
                f"reference {type(reference).__name__} is written for {reference.dimension} coordinates; "
                f"expected {d} ({'the joints' if frame is None else 'a frame position'})"
            )
        self.reference = reference
        self._stiffness = stiffness
        self.stiffness(0.0)  # checked by name now, as every time it is read
        self.damping = diagonal_gain(damping, d, "damping")
        s0, self.tank_capacity = checked_tank(
            0.5 * float(tank_capacity) if tank is None else tank, tank_capacity
        )
        self.tank_level0 = s0
        smoothing = 0.05 * self.tank_capacity if tank_smoothing is None else tank_smoothing
        self.tank_smoothing = finite_number("tank_smoothing", smoothing, nonnegative=True, unit="J")
        if self.tank_smoothing > self.tank_capacity:
            raise InvalidParameterError(
                f"tank_smoothing = {self.tank_smoothing:g} J; expected at most tank_capacity = {self.tank_capacity:g} J"
            )
        if not isinstance(gravity_compensation, bool):
            raise InvalidParameterError(
                f"gravity_compensation = {gravity_compensation!r}; expected True or False"
            )
        self.gravity_compensation = gravity_compensation
        self._gravity_works = gravity_compensation and robot.gravity_does_work
        if not isinstance(tank_update, str) or tank_update not in TANK_UPDATES:
            raise InvalidParameterError(f"tank_update = {tank_update!r}; expected one of {TANK_UPDATES}")
        self.tank_update = tank_update
        self.state_inertia = np.ones(1)
        self.state_inertia.setflags(write=False)
        self.reset()

    # ------------------------------------------------------------------ the law (pure)
    def stiffness(self, t: float) -> np.ndarray:
        """K(t) as its diagonal, ≥ 0 [N·m/rad or N/m]; refused by name when negative or not finite."""
        value = self._stiffness(t) if callable(self._stiffness) else self._stiffness
        return diagonal_gain(value, self.space.dimension, f"stiffness K(t = {t:g} s)")

    def point(self, q: ArrayLike, v: ArrayLike, t: float) -> tuple[TaskPoint, np.ndarray, np.ndarray]:
        """(x, ẋ, J), the error ẽ = x_d − x and the reference velocity ẋ_d at (q, q̇, t)."""
        check_time(t)
        point = self.space.point(self.robot.check_vector(q, "q"), self.robot.check_vector(v, "v"))
        return point, np.asarray(self.reference.position(t)) - point.x, np.asarray(self.reference.velocity(t))

    def force(
        self, point: TaskPoint, error: np.ndarray, reference_velocity: np.ndarray, K: np.ndarray
    ) -> np.ndarray:
        """F = Kẽ + D(ẋ_d − ẋ) [N·m or N]."""
        result: np.ndarray = K * error + self.damping * (reference_velocity - point.x_dot)
        return result

    def spring_energy(self, error: np.ndarray, K: np.ndarray) -> float:
        """V = ½ẽᵀKẽ [J]."""
        return 0.5 * float(error @ (K * error))

    def fill_gate(self, level: float) -> float:
        """α(s) = fall(s; s_max − ds, s_max): the share of the damping's dissipation the tank keeps."""
        return smooth_fall(level, self.tank_capacity - self.tank_smoothing, self.tank_capacity)

    def torque(self, q: ArrayLike, v: ArrayLike, t: float = 0.0) -> np.ndarray:
        """τ = g(q) + JᵀF with K = K(t) [N·m]."""
        point, error, reference_velocity = self.point(q, v, t)
        force = self.force(point, error, reference_velocity, self.stiffness(t))
        return self._joint_torque(point, force, self.robot.check_vector(q, "q"))

    def action(self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float = 0.0) -> ControlAction:
        """τ and the storage coordinate's torque (dH/dt)/x_t, dH/dt = −ẋᵀF − (1 − α(s))ẋᵀDẋ, s = H − V.

        Passive while the storage H = ½x_t² lasts. The tank's rule that keeps it (refuse the
        stiffness change, relax the spring: the sampled loop's) needs the stiffness as a state, which
        the continuous law does not have; at an empty storage still paid from, x_t runs through 0 and
        ½x_t² would grow again, the controller making energy. So a state with x_t < 0 is refused:
        `IntegrationError` naming t, and the sampled loop's rule to use instead.
        """
        point, error, reference_velocity = self.point(q, v, t)
        K = self.stiffness(t)
        force = self.force(point, error, reference_velocity, K)
        if np.shape(state) != (1,):  # a longer state's other entries were ignored
            raise DimensionError(
                f"EnergyTankImpedance.action: state has shape {np.shape(state)}; expected (1,), [x_t]"
            )
        x_t = float(state[0])
        level = 0.5 * x_t * x_t - self.spring_energy(error, K)
        x_dot = point.x_dot
        power = -float(x_dot @ force) - (1.0 - self.fill_gate(level)) * float(x_dot @ (self.damping * x_dot))
        if x_t < 0.0:  # through 0: H was empty and still paid from (a sampled record's x_t = √(2H) never is)
            raise IntegrationError(
                f"EnergyTankImpedance: the storage H = s + ½ẽᵀKẽ ran empty at t = {t:.6g} s while the force "
                f"still drew from it (dH/dt = {power:.3g} W); in continuous time nothing can hold the tank's rule (it "
                "refuses the stiffness change and relaxes the spring on a fixed-rate loop): run it sampled "
                "(mode='sampled'), or give it a larger tank"
            )
        torque = self._joint_torque(point, force, q)
        return ControlAction(torque, np.array([power / max(x_t, TANK_FLOOR)]))

    def tank_rate(self, q: ArrayLike, v: ArrayLike, level: float, t: float, dt: float) -> float:
        """ṡ = α ẋᵀDẋ − ½ẽᵀK̇ẽ − ẽᵀKẋ_d − ẋᵀDẋ_d [W], K̇ by a forward difference over dt (Ferraguti's rate)."""
        point, error, reference_velocity = self.point(q, v, t)
        K = self.stiffness(t)
        K_dot = (self.stiffness(t + dt) - K) / dt
        x_dot = point.x_dot
        stored = self.fill_gate(level) * float(x_dot @ (self.damping * x_dot))
        return (
            stored
            - 0.5 * float(error @ (K_dot * error))
            - float(error @ (K * reference_velocity) + x_dot @ (self.damping * reference_velocity))
        )

    def start_state(self, q: ArrayLike, t: float = 0.0) -> np.ndarray:
        """[√(2H)], H = s₀ + ½ẽᵀK(t)ẽ at q: the state a run from q starts with (simulate's ``flywheel_velocity``)."""
        error = (
            np.asarray(self.reference.position(t))
            - self.space.point(self.robot.check_vector(q, "q"), np.zeros(self.robot.nv)).x
        )
        return tank_state(self.tank_level0 + self.spring_energy(error, self.stiffness(t)))

    def check_state(self, q: np.ndarray, state: np.ndarray, name: str = "state") -> None:
        """Refuse a start state at q that is not [x_t], x_t ≥ 0, whose tank s = ½x_t² − ½ẽᵀK(0)ẽ is off [0, s_max]."""
        storage = checked_tank_state(state, name)
        spring = 0.5 * float(self.start_state(q)[0]) ** 2 - self.tank_level0  # ½ẽᵀK(0)ẽ at q
        level = storage - spring
        tolerance = 1e-12 * max(1.0, storage)
        if not -tolerance <= level <= self.tank_capacity + tolerance:
            raise InvalidParameterError(
                f"{name} = {np.asarray(state).tolist()} at q = {q.tolist()} leaves EnergyTankImpedance's tank "
                f"s = ½x_t² − ½ẽᵀKẽ = {level:g} J; expected 0 ≤ s ≤ tank_capacity = {self.tank_capacity:g} J "
                "(start_state(q) gives the tank's level at q)"
            )

    def _joint_torque(self, point: TaskPoint, force: np.ndarray, q: np.ndarray) -> np.ndarray:
        torque = TaskMap.torque(point, force)
        if self._gravity_works:  # g ≡ 0 on a level arm: not computed
            torque += self.robot.gravity(q)
        return torque

    # ------------------------------------------------------------------ fixed-rate loop
    @property
    def state(self) -> np.ndarray:
        """[x_t] = [√(2H)], H = s + V, in the fixed-rate loop."""
        return tank_state(self._storage)

    @property
    def tank_level(self) -> float:
        """The tank's level s = H − V at the last sample [J] (s₀ before the first)."""
        return self._level

    @property
    def held_stiffness(self) -> np.ndarray:
        """The stiffness K_k of the last sample, after the tank's rule [N·m/rad or N/m]."""
        return self._K.copy()

    @property
    def last_state_torque(self) -> np.ndarray:
        """The storage coordinate's torque at the last sample."""
        return self._last_state_torque.copy()

    @property
    def ledger(self) -> TankLedger:
        """The account of the fixed-rate run ([`TankLedger`][pvfc.control.tank.TankLedger])."""
        return self._ledger

    def reset(self, state: np.ndarray | None = None) -> None:
        """Start afresh: H = ½x_t² for ``state`` = [x_t], or s = ``tank`` at the first sample (None)."""
        self._storage = math.nan  # H, known at the first sample when state is None
        if state is not None:
            self._storage = checked_tank_state(state, "EnergyTankImpedance.reset: state")
        self._level = self.tank_level0
        self._K = self.stiffness(0.0)
        self._started = False
        # the held sample: q_k, v_k, τ_ctrl (the impedance's joint torque), the damping's, g(q_k), dt, t_k
        self._held: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float] | None = (
            None
        )
        self._last_state_torque = np.zeros(1)
        self._ledger = TankLedger()
        self._last_sample: tuple[float, float] | None = None  # (t, dt) of the last step
        self._limited = False  # this sample's stiffness change refused (or the spring relaxed)

    def step(self, q: ArrayLike, v: ArrayLike, dt: float, t: float = 0.0) -> np.ndarray:
        """The torque to hold for dt [N·m]: settles the last one, then F with the stiffness the tank allows."""
        dt = finite_number("dt", dt, positive=True, unit="s")
        q = self.robot.check_vector(q, "q")
        v = self.robot.check_vector(v, "v")
        if self._last_sample is not None and t < self._last_sample[0] + 0.5 * self._last_sample[1]:
            # x_d(t) and K(t) are read at each sample's time: a clock left at 0 drove the tank negative
            raise InvalidParameterError(
                f"EnergyTankImpedance.step: t = {t:g} s is not after the last sample's t = "
                f"{self._last_sample[0]:g} s (dt = {self._last_sample[1]:g} s); expected each sample's own time, "
                "step(q, v, dt, t)"
            )
        self._last_sample = (float(t), dt)
        self._settle_held(q)  # not settle(): a first step sets H up at its own t, below
        point, error, reference_velocity = self.point(q, v, t)
        if not self._started:  # the first sample: K(t), and H from s₀ unless the state gave it
            self._started = True
            self._K = self.stiffness(t)
            if math.isnan(self._storage):
                self._storage = self._level + self.spring_energy(error, self._K)
        self._level = self._storage - self.spring_energy(error, self._K)
        force = self.force(point, error, reference_velocity, self._K)
        feedforward = self.damping * reference_velocity  # Dẋ_d: the tank pays its work in full
        predicted = float(point.x_dot @ feedforward) * dt
        allowance = PAYMENT_SHARE * max(self._level, 0.0)
        scaled = self.tank_update == "energy-consistent" and predicted > allowance
        if scaled:  # cannot pay Dẋ_d: scaled down
            force -= (1.0 - allowance / predicted) * feedforward
        if scaled or self._limited:  # a sample the tank limited, counted once however it did
            self._ledger.scaled_samples += 1
        self._limited = False
        impedance = TaskMap.torque(point, force)
        gravity = self.robot.gravity(q) if self._gravity_works else np.zeros(self.robot.nv)
        damping = TaskMap.torque(point, -(self.damping * point.x_dot))
        # copies: a robot's interface refills one measurement array in place, so the caller's q would
        # be the next sample's by the time it is settled (and the tank would pay for no motion)
        self._held = (q.copy(), v.copy(), impedance, damping, gravity, dt, t)
        x_dot = point.x_dot
        power = -float(x_dot @ force) - (1.0 - self.fill_gate(self._level)) * float(
            x_dot @ (self.damping * x_dot)
        )
        self._last_state_torque = np.array([power / max(tank_state(self._storage)[0], TANK_FLOOR)])
        torque: np.ndarray = impedance + gravity
        return torque

    def settle(self, q: ArrayLike) -> None:
        """Settle the held force's work up to the measured q and choose the next stiffness (idempotent).

        Before the first sample, with H not given (``reset(None)``), the first measured q fixes it
        (H = s₀ + V at t = 0, as the first `step` at t = 0 would): a loop that records the state
        before it steps (a robot's run) then records H, not NaN.
        """
        if self._held is None and not self._started and math.isnan(self._storage):
            _, error, _ = self.point(q, np.zeros(self.robot.nv), 0.0)
            self._storage = self._level + self.spring_energy(error, self.stiffness(0.0))
        self._settle_held(q)

    def _settle_held(self, q: ArrayLike) -> None:
        """`settle`'s payment: the held force's work up to q, and the next stiffness."""
        if self._held is None:
            return
        q_k, v_k, impedance, damping, gravity, dt, t = self._held
        self._held = None
        q = self.robot.check_vector(q, "q")
        dq = q - q_k
        work = float(impedance @ dq)
        self._ledger.gravity_compensation += float(gravity @ dq)
        alpha = self.fill_gate(self._level)
        if self.tank_update == "explicit":
            rate = self.tank_rate(q_k, v_k, self._level, t, dt)
            lost = dt * (1.0 - alpha) * float(v_k @ -damping)  # the continuous law's (1 − α)ẋᵀDẋ, held
            self._settle_explicit(q, t + dt, work, rate * dt, lost)
            return
        lost = (1.0 - alpha) * max(-float(damping @ dq), 0.0)
        self._choose_stiffness(q, t + dt, self._storage - work - lost, work, lost)

    def _choose_stiffness(self, q: np.ndarray, t: float, storage: float, work: float, lost: float) -> None:
        """The tank's rule (module docstring): K(t), else K held, else the spring relaxed; then the books."""
        ledger = self._ledger
        if storage < 0.0:  # paid more than H held (second order in dt): on credit
            ledger.debt -= storage
            storage = 0.0
        error = np.asarray(self.reference.position(t)) - self.space.point(q, np.zeros(self.robot.nv)).x
        wanted = self.stiffness(t)
        held_spring = self.spring_energy(error, self._K)
        self._limited = storage - self.spring_energy(error, wanted) < 0.0
        if not self._limited:
            self._K = wanted
        elif storage < held_spring:  # the change refused, and even the held spring would overdraw: relax it
            self._K = self._K * (storage / held_spring)
        level = storage - self.spring_energy(error, self._K)
        if level > self.tank_capacity:  # the overflow is dissipated
            lost += level - self.tank_capacity
            storage -= level - self.tank_capacity
        ledger.max_debt = max(ledger.max_debt, ledger.debt)
        self._book(storage, work, lost)

    def _settle_explicit(self, q: np.ndarray, t: float, work: float, change: float, lost: float) -> None:
        """s_{k+1} = s_k + dt·ṡ_k (Euler, unclamped), K_{k+1} = K(t_{k+1}); H = s + V."""
        error = np.asarray(self.reference.position(t)) - self.space.point(q, np.zeros(self.robot.nv)).x
        self._K = self.stiffness(t)
        storage = self._level + change + self.spring_energy(error, self._K)
        self._book(storage, work, lost)

    def _book(self, storage: float, work: float, lost: float) -> None:
        ledger = self._ledger
        ledger.coupling += work + storage - self._storage
        ledger.dissipated += lost
        ledger.created = ledger.coupling + ledger.dissipated
        ledger.drawn += max(work, 0.0)
        ledger.stored += max(-work, 0.0)
        ledger.samples += 1
        self._storage = storage

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): gravity compensation on, where gravity does work."""
        return self._gravity_works

    def describe(self) -> dict[str, object]:
        """The law's settings, for ``result.meta``."""
        return {
            "controller": "EnergyTankImpedance",
            "damping": self.damping.tolist(),
            "tank_capacity": self.tank_capacity,
            "tank_smoothing": self.tank_smoothing,
            "frame": self.space.frame,
            "tank_update": self.tank_update,
        }


def diagonal_gain(value: object, d: int, name: str) -> np.ndarray:
    """A gain ≥ 0 and finite, one number or d, as d values; refused by name otherwise."""
    expected = f"a finite gain >= 0, one number or {d} (one per coordinate)"
    gain = real_array(value, name, expected)  # type: ignore[arg-type]
    if gain.ndim > 1 or gain.size not in (1, d):
        raise InvalidParameterError(f"{name} = {gain.tolist()}; expected {expected}")
    if not np.all(np.isfinite(gain)):
        raise NonFiniteError(f"{name} = {gain.tolist()}; expected {expected}")
    if np.any(gain < 0):
        raise InvalidParameterError(f"{name} = {gain.tolist()}; expected {expected}")
    return np.broadcast_to(gain, (d,)).copy()
