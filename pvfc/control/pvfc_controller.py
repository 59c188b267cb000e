"""PVFC as a [`Controller`][pvfc.Controller]: the pure law and the flywheel a fixed-rate loop owns."""

from __future__ import annotations

from typing import Unpack

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import ContourField, SuspendedCurveField, VelocityField

from ..errors import InvalidParameterError
from ..model.robot import Robot
from .batch import torque_batch
from .controller import ControlAction, Controller
from .fixed_rate import EnergyLedger, FixedRateFlywheel
from .law import AugmentedQuantities, GainSettings, PVFCGains, PVFCLaw, TorqueParts, TorqueTerms, gains_from
from .schedule import PiecewiseConstant

__all__ = ["PVFC"]


class PVFC(Controller):
    """Passive velocity field controller for a robot and a velocity field.

    The law ([`PVFCLaw`][pvfc.control.PVFCLaw], available as `law`) is a pure function of
    the state; its state, the flywheel, is `flywheel` in a fixed-rate loop
    ([`FixedRateFlywheel`][pvfc.control.FixedRateFlywheel]) and the integrator's in continuous time.

    Args:
        robot: the controller's model of the robot.
        field: the desired velocity field V(q[, t]).
        gains: the law's gains as one value, [`PVFCGains`][pvfc.PVFCGains] (Ē, M_F, γ, δ, ω_d, the
            compensation and the torque limits); or, instead, its fields as keyword arguments:
            ``PVFC(robot, field, energy=…, flywheel_inertia=…, gamma=…)`` (not both).
        flywheel_velocity: the flywheel's velocity at the start of
            [`step`][pvfc.control.pvfc_controller.PVFC.step] [rad/s].
        flywheel_update: how [`step`][pvfc.control.pvfc_controller.PVFC.step] advances the flywheel between
            samples: ``"energy-consistent"`` (the flywheel pays exactly the work the held torque did,
            lossless in discrete time, [`pvfc.control.fixed_rate`][pvfc.control.fixed_rate]) or ``"explicit"``
            (explicit Euler on M_F ẍ_F = τ_F, which creates energy at first order in the period).
        actuation_delay: d ≥ 0 whole samples after which the actuators apply a commanded torque (a
            computation delay). The flywheel then pays for the torque actually applied, the
            command of d samples ago, so the delay creates no energy (a delay-aware payment).
        actuation_lag: the actuators' first-order time constant T ≥ 0 [s]; the flywheel then pays
            for the lagged torque, the exact mean of the lag's response over each sample
            ([`lag_response`][pvfc.control.fixed_rate.lag_response]), which is what a drive whose output is
            held over the sample applies. A continuous drive's torque also varies within the
            sample; that part of its work (second order in the period) no sampled payment sees.
        **settings: the fields of [`PVFCGains`][pvfc.PVFCGains] (``energy`` [J, required without
            ``gains``], ``flywheel_inertia`` [kg·m²], ``gamma`` [1/(J·s)], ``speed_gain``,
            ``desired_speed``, ``friction_compensation`` [N·m], ``friction_smoothing`` [rad/s],
            ``gravity_compensation``, ``torque_limit``).
    """

    state_names = ("flywheel",)

    def __init__(
        self,
        robot: Robot,
        field: VelocityField,
        *,
        gains: PVFCGains | None = None,
        flywheel_velocity: float = 0.0,
        flywheel_update: str = "energy-consistent",
        actuation_delay: int = 0,
        actuation_lag: float = 0.0,
        **settings: Unpack[GainSettings],
    ):
        if isinstance(field, SuspendedCurveField) and field.dimension == robot.nv + 1:
            raise InvalidParameterError(
                "a SuspendedCurveField lives on (q, s), the robot's joints and the curve parameter: "
                "drive it with pvfc.SuspendedPVFC(robot, field, ...)"
            )
        self.law = PVFCLaw(robot, field, gains_from(gains, settings))
        self.flywheel = FixedRateFlywheel(
            self.law, flywheel_velocity, flywheel_update, actuation_delay, actuation_lag
        )
        self.robot = robot
        self.energy = self.law.energy  # the frozen law's: cannot go stale
        self.state_inertia = np.array([self.law.flywheel_inertia])
        self.state_inertia.setflags(write=False)  # M_F's home is the gains; this is a read-only view of it
        self.switch_times = self.law.gamma.switch_times

    @property
    def gains(self) -> PVFCGains:
        """The law's gains ([`PVFCGains`][pvfc.PVFCGains]), their one home."""
        return self.law.gains

    # ------------------------------------------------------------------ the law's settings
    @property
    def field(self) -> VelocityField:
        """The velocity field V(q[, t])."""
        return self.law.field

    @property
    def contour(self) -> ContourField | None:  # type: ignore[override]
        """The field, when it is a contour (the runs are judged by its contour error)."""
        return self.law.field if isinstance(self.law.field, ContourField) else None

    @property
    def flywheel_inertia(self) -> float:
        """M_F [kg·m²]."""
        return self.law.flywheel_inertia

    @property
    def gamma(self) -> PiecewiseConstant:
        """γ(t), eq. (18)."""
        return self.law.gamma

    @property
    def torque_limit(self) -> np.ndarray | None:
        """|τᵢ| ≤ limitᵢ the law respects [N·m or N], or None."""
        return self.law.torque_limit

    @property
    def gravity_compensation(self) -> bool:
        """Whether g(q) is added to τ."""
        return self.law.gravity_compensation

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): gravity compensation on, on a robot where gravity does work."""
        return self.law.gravity_compensation and self.robot.gravity_does_work

    # ------------------------------------------------------------------ the law (pure)
    def torque(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0) -> np.ndarray:
        """τ̄ ∈ Rⁿ⁺¹ at one state, eqs. (16)–(17) with R of (22) [N·m]; see `PVFCLaw.torque`."""
        return self.law.torque(q, v, flywheel_velocity, t)

    def torque_batch(
        self, Q: ArrayLike, V: ArrayLike, flywheel_velocities: ArrayLike, t: float = 0.0
    ) -> np.ndarray:
        """`torque` at N states at once: Q, V of shape (N, n), flywheel velocities (N,) → (N, n + 1).

        The same τ̄ row by row, to rounding, for a fraction of the cost per state
        ([`pvfc.control.batch`][pvfc.control.batch]: Pinocchio's RNEA over the batch in C++, the law's scalars
        in one compiled kernel). The first row whose Ē ≤ ½VᵀMV raises
        [`EnergyTooLowError`][pvfc.EnergyTooLowError] naming it.
        """
        return torque_batch(self.law, Q, V, flywheel_velocities, t)

    def split_torque(
        self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0
    ) -> TorqueParts:
        """The parts of τ̄ before saturation; see `PVFCLaw.split_torque`."""
        return self.law.split_torque(q, v, flywheel_velocity, t)

    def terms(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0) -> TorqueTerms:
        """The parts of `torque`, each in Rⁿ⁺¹; see `PVFCLaw.terms`."""
        return self.law.terms(q, v, flywheel_velocity, t)

    def augmented(
        self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0
    ) -> AugmentedQuantities:
        """V̄, P̄, p̄, w̄, q̄̇, M̄ and k̄ at one state, eqs. (8)–(15)."""
        return self.law.augmented(q, v, flywheel_velocity, t)

    def kinetic_energy(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float) -> float:
        """Augmented kinetic energy k̄ = ½q̇ᵀMq̇ + ½M_F ẋ_F², eq. (8) [J]."""
        return self.law.kinetic_energy(q, v, flywheel_velocity)

    def flywheel_velocity_on_field(self, q: ArrayLike, t: float = 0.0) -> float:
        """V_F(q), eq. (11): the flywheel's share of the augmented field [rad/s]."""
        return self.law.flywheel_velocity_on_field(q, t)

    def action(self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float = 0.0) -> ControlAction:
        """τ̄ split into the joints' torque and the flywheel's, at flywheel velocity ``state[0]``."""
        tau_bar = self.law.torque(q, v, state[0], t)
        return ControlAction(tau_bar[:-1], tau_bar[-1:])

    # ------------------------------------------------------------------ fixed-rate loop
    @property
    def flywheel_velocity(self) -> float:
        """The flywheel state of the fixed-rate loop (`step`) [rad/s]."""
        return self.flywheel.flywheel_velocity

    @property
    def flywheel_update(self) -> str:
        """``"energy-consistent"`` or ``"explicit"`` (see the constructor)."""
        return self.flywheel.update

    @property
    def state(self) -> np.ndarray:
        """[ẋ_F], the flywheel's velocity in the fixed-rate loop [rad/s]."""
        return np.array([self.flywheel.flywheel_velocity])

    @property
    def last_flywheel_torque(self) -> float:
        """τ̄[-1] of the last [`step`][pvfc.control.pvfc_controller.PVFC.step] [N·m]."""
        return self.flywheel.last_flywheel_torque

    @property
    def last_state_torque(self) -> np.ndarray:
        """[τ̄[-1]] of the last [`step`][pvfc.control.pvfc_controller.PVFC.step] [N·m]."""
        return np.array([self.flywheel.last_flywheel_torque])

    @property
    def ledger(self) -> EnergyLedger:
        """Where the energy of the fixed-rate loop came from ([`EnergyLedger`][pvfc.control.EnergyLedger])."""
        return self.flywheel.ledger

    def reset(self, state: np.ndarray | float | None = None) -> None:
        """Set the flywheel's velocity for `step` (default 0) and clear its energy ledger.

        ``state``: ẋ_F [rad/s], or [ẋ_F] as [`state`][pvfc.control.pvfc_controller.PVFC.state] gives it.
        """
        velocity: object = 0.0 if state is None else state
        if isinstance(velocity, np.ndarray | list | tuple):
            entries = np.asarray(velocity, dtype=object).reshape(-1)
            if entries.size != 1:
                raise InvalidParameterError(
                    f"PVFC.reset: state = {state!r}; expected the flywheel's velocity, one number [rad/s]"
                )
            velocity = entries[0]
        self.flywheel.reset(velocity)  # type: ignore[arg-type]  # checked there, by name

    def step(self, q: ArrayLike, v: ArrayLike, dt: float, t: float = 0.0) -> np.ndarray:
        """One sample of a fixed-rate loop: the robot torque τ ∈ Rⁿ to hold for dt [N·m].

        Settles the previous sample's torque against the measured q (the flywheel pays the work
        it did), then computes τ̄ at the measured (q, q̇) and the flywheel state. See
        [`FixedRateFlywheel`][pvfc.control.FixedRateFlywheel].
        """
        return self.flywheel.step(q, v, dt, t)

    def settle(self, q: ArrayLike) -> None:
        """Pay the held torque's work up to the measured q (idempotent); see `step`."""
        self.flywheel.settle(q)

    def amend(self, change: np.ndarray) -> bool:
        """The robot holds the last command plus ``change`` ∈ Rⁿ [N·m]: the flywheel pays its work (True).

        See
        [`pvfc.control.fixed_rate.FixedRateFlywheel.amend`][pvfc.control.fixed_rate.FixedRateFlywheel.amend].
        """
        self.flywheel.amend(change)
        return True

    def describe(self) -> dict[str, object]:
        """The controller's name and its flywheel update."""
        return {"controller": "PVFC", "flywheel_update": self.flywheel.update}
