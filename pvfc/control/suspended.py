"""PVFC on a suspended configuration space: the curve parameter s as a controller coordinate (Remark 4).

The suspended mechanical system is (q, s) with inertia M̄_s(q) = M(q) ⊕ m_s: s is a fictitious
mass the controller carries, like the flywheel, with no Coriolis or gravity terms of its own. Its
field [`SuspendedCurveField`][pvfc.fields.SuspendedCurveField] lives on (q, s).
[`SuspendedPVFC`][pvfc.SuspendedPVFC] applies the *unchanged* PVFC law (16)–(17) to it, with its flywheel: it
builds the suspended system as a Pinocchio model — the robot's, plus one prismatic joint on the world carrying
the mass m_s, moving across gravity ([`suspended_robot`][pvfc.control.suspended_robot]) — so M, C and g of (q,
s) come from Pinocchio's own algorithms (M = M(q) ⊕ m_s exactly: the extra body shares no chain with the
robot's).

What carries over, and why (docs/suspended.md derives it):

- the coupling torque, skew (Section IV-A), does no work on (q, s, x_F): τ_cᵀ[q̇; ṡ] + τ_F ẋ_F = 0
  (S5); Lemma 1, w̄ᵀV̄ = 0, holds as V_F is built to satisfy eq. (9);
- Proposition 1 and Theorem 1: k̄ = ½q̇ᵀMq̇ + ½m_s ṡ² + ½M_F ẋ_F² changes only by the environment's work on q,
  Δk̄ = ∫τ_eᵀq̇ dt (no force acts on s but the controller's) (S6): passive, as PVFC is;
- the convergence of [q̇; ṡ; ẋ_F] to β V̄, near it at the rate 2γβĒ of Theorem 1, part 4 (S7), in M̄'s metric; then
  the tracking error e = Q(s) − q decays as ė = −β p(e) (S2), so q → Q(s(t)) with ṡ → βσ(s) (S8).

In a fixed-rate loop the flywheel pays the held torque's work on [q; s] from the measured q and
the controller's own s ([`pvfc.control.fixed_rate`][pvfc.control.fixed_rate]); s itself, a free mass under a
held torque, is integrated exactly, s_{k+1} = s_k + dt ṡ_k + ½dt² τ_s/m_s, so that its kinetic
energy changes by exactly τ_s(s_{k+1} − s_k): the suspension adds no energy in discrete time.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Unpack

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import SuspendedCurveField

from ..arguments import finite_number
from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..model.suspended import PARAMETER_JOINT, suspended_robot
from .controller import ControlAction, Controller
from .energy import EnergySuggestion, suggest_energy
from .fixed_rate import EnergyLedger
from .law import GainSettings, PVFCGains, gains_from
from .pvfc_controller import PVFC

__all__ = ["SuspendedPVFC", "suspended_robot"]

_UNLIMITED = float(np.finfo(float).max)  # the torque limit of s: none (Pinocchio's own default)


class SuspendedPVFC(Controller):
    """PVFC on (q, s) for a [`SuspendedCurveField`][pvfc.fields.SuspendedCurveField] (module docstring).

    The controller state is the curve parameter (its position s and velocity ṡ) and the flywheel:
    ``state_names = ("curve_parameter", "flywheel")``, the state vector [s, ṡ, ẋ_F]. ``gains`` (a
    [`PVFCGains`][pvfc.PVFCGains]) or its fields as keyword arguments (``flywheel_inertia``,
    ``energy``, ``gamma``, ``speed_gain``, ``desired_speed``, ``friction_compensation``,
    ``friction_smoothing``, ``gravity_compensation``, ``torque_limit``), ``flywheel_velocity`` and
    ``flywheel_update`` are [`PVFC`][pvfc.PVFC]'s, for the robot's n joints: s has no friction
    and no torque limit (the law's gains are these, with s's entries added).

    Args:
        robot: the controller's model of the robot.
        field: the suspended field V̄(q, s).
        parameter_inertia: m_s > 0, the curve parameter's fictitious inertia [kg·m², i.e. J·s²].
        curve_parameter: s at the start of a run; None: the curve point nearest the start.
    """

    state_names = (PARAMETER_JOINT, "flywheel")
    state_position_names = (PARAMETER_JOINT,)

    def __init__(
        self,
        robot: Robot,
        field: SuspendedCurveField,
        *,
        parameter_inertia: float = 1.0,
        curve_parameter: float | None = None,
        gains: PVFCGains | None = None,
        flywheel_velocity: float = 0.0,
        flywheel_update: str = "energy-consistent",
        **settings: Unpack[GainSettings],
    ):
        if not isinstance(field, SuspendedCurveField):
            raise InvalidParameterError(
                f"field = {field!r}; SuspendedPVFC drives a pvfc.fields.SuspendedCurveField (use pvfc.PVFC for others)"
            )
        if field.dimension != robot.nv + 1:
            raise InvalidParameterError(
                f"the field is written for {field.dimension - 1} joints; robot '{robot.name}' has {robot.nv}"
            )
        self.robot = robot
        self.field = field
        self.parameter_inertia = finite_number(
            "parameter_inertia", parameter_inertia, positive=True, unit="kg·m²"
        )
        self.suspended = suspended_robot(robot, self.parameter_inertia)
        self.curve_parameter = (
            None if curve_parameter is None else finite_number("curve_parameter", curve_parameter)
        )
        gains = gains_from(gains, settings)
        torque_limit, friction_compensation = gains.torque_limit, gains.friction_compensation
        if isinstance(torque_limit, str) and torque_limit == "urdf":
            torque_limit = robot.effort_limit
        if torque_limit is not None and not isinstance(torque_limit, str):
            torque_limit = np.r_[robot.check_vector(torque_limit, "torque_limit"), _UNLIMITED]
        if friction_compensation is not None:
            friction_compensation = np.r_[
                robot.check_vector(friction_compensation, "friction_compensation"), 0.0
            ]
        # the unchanged law and flywheel, on the suspended system: the same gains, s given no
        # friction and no torque limit
        suspended_gains = replace(
            gains, torque_limit=torque_limit, friction_compensation=friction_compensation
        )
        self.pvfc = PVFC(
            self.suspended,
            field,
            gains=suspended_gains,
            flywheel_velocity=flywheel_velocity,
            flywheel_update=flywheel_update,
        )
        self.law = self.pvfc.law
        self.energy = self.law.energy
        self.state_inertia = np.array([self.parameter_inertia, self.law.flywheel_inertia])
        self.switch_times = self.law.gamma.switch_times
        self.contour = field.judge
        self._s, self._s_dot = 0.0, 0.0
        self._last_parameter_torque = 0.0

    # ---- the law at one suspended state (pure)
    def torque(
        self,
        q: ArrayLike,
        v: ArrayLike,
        curve_parameter: float,
        curve_velocity: float,
        flywheel_velocity: float,
        t: float = 0.0,
    ) -> np.ndarray:
        """τ̄ ∈ Rⁿ⁺² = [τ (joints); τ_s; τ_F], eqs. (16)–(17) on (q, s) [N·m]."""
        q_bar, v_bar = self._suspended_state(q, v, curve_parameter, curve_velocity)
        return self.law.torque(q_bar, v_bar, flywheel_velocity, t)

    def kinetic_energy(
        self, q: ArrayLike, v: ArrayLike, curve_velocity: float, flywheel_velocity: float
    ) -> float:
        """k̄ = ½q̇ᵀM(q)q̇ + ½m_s ṡ² + ½M_F ẋ_F², eq. (8) on the suspended system [J]."""
        q_bar, v_bar = self._suspended_state(q, v, 0.0, curve_velocity)
        return self.law.kinetic_energy(q_bar, v_bar, flywheel_velocity)

    def flywheel_velocity_on_field(self, q: ArrayLike, curve_parameter: float, t: float = 0.0) -> float:
        """V_F(q, s), eq. (11): the flywheel's share of the augmented field [rad/s]."""
        q_bar, _ = self._suspended_state(q, np.zeros(self.robot.nv), curve_parameter, 0.0)
        return self.law.flywheel_velocity_on_field(q_bar, t)

    def action(self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float = 0.0) -> ControlAction:
        """τ̄ at the state [s, ṡ, ẋ_F]: the joints' torque, and [τ_s, τ_F] on the controller state."""
        tau_bar = self.torque(q, v, state[0], state[1], state[2], t)
        n = self.robot.nv
        return ControlAction(tau_bar[:n], tau_bar[n:])

    def _suspended_state(
        self, q: ArrayLike, v: ArrayLike, s: float, s_dot: float
    ) -> tuple[np.ndarray, np.ndarray]:
        robot = self.robot
        return (
            np.r_[robot.check_vector(q, "q"), float(s)],
            np.r_[robot.check_vector(v, "v"), float(s_dot)],
        )

    def initial_state_positions(self, q: np.ndarray) -> np.ndarray:
        """[s₀]: ``curve_parameter``, or the parameter of the curve point nearest q."""
        s0 = self.curve_parameter if self.curve_parameter is not None else self.field.nearest_parameter(q)
        return np.array([s0])

    def suggest_energy(
        self, lower: ArrayLike, upper: ArrayLike, *, margin: float = 1.5, samples: int = 2000
    ) -> EnergySuggestion:
        """Ē for the joints' box ``lower ≤ q ≤ upper`` and every s of the curve, with this m_s.

        The same as ``pvfc.suggest_energy(robot, field, lower, upper, parameter_inertia=m_s)``.
        """
        return suggest_energy(
            self.robot,
            self.field,
            lower,
            upper,
            margin=margin,
            samples=samples,
            parameter_inertia=self.parameter_inertia,
        )

    # ---- fixed-rate loop
    def reset(self, state: np.ndarray | None = None) -> None:
        """Start a fixed-rate run at the state [s, ṡ, ẋ_F] (None: s = ``curve_parameter`` or 0, at rest)."""
        if state is None:
            state = np.array([self.curve_parameter or 0.0, 0.0, 0.0])
        state = np.asarray(state, dtype=float).reshape(-1)
        if state.shape != (3,) or not np.all(np.isfinite(state)):
            raise InvalidParameterError(f"state = {state.tolist()}; expected 3 finite numbers [s, ṡ, ẋ_F]")
        self._s, self._s_dot = float(state[0]), float(state[1])
        self._last_parameter_torque = 0.0
        self.pvfc.reset(state[2:])

    def step(self, q: ArrayLike, v: ArrayLike, dt: float, t: float = 0.0) -> np.ndarray:
        """One sample of a fixed-rate loop: the robot torque τ ∈ Rⁿ to hold for dt [N·m].

        Settles the last sample against [q; s], evaluates the law at the measured (q, q̇) and the
        controller's (s, ṡ), then advances s exactly under the held τ_s (module docstring).
        """
        q_bar, v_bar = self._suspended_state(q, v, self._s, self._s_dot)
        command = self.pvfc.step(q_bar, v_bar, dt, t)
        n = self.robot.nv
        tau_s = float(command[n])
        acceleration = tau_s / self.parameter_inertia
        self._s += dt * self._s_dot + 0.5 * dt * dt * acceleration
        self._s_dot += dt * acceleration
        self._last_parameter_torque = tau_s
        return command[:n]

    def settle(self, q: ArrayLike) -> None:
        """The flywheel pays the held torque's work on [q; s] up to the measured q."""
        self.pvfc.settle(np.r_[self.robot.check_vector(q, "q"), self._s])

    def amend(self, change: np.ndarray) -> bool:
        """The robot holds the last command plus ``change`` ∈ Rⁿ [N·m]: the flywheel pays its work on [q; s] (True).

        The torque on s is the law's, unchanged; see
        [`pvfc.control.fixed_rate.FixedRateFlywheel.amend`][pvfc.control.fixed_rate.FixedRateFlywheel.amend].
        """
        self.pvfc.amend(np.r_[self.robot.check_vector(change, "change"), 0.0])
        return True

    @property
    def state(self) -> np.ndarray:
        """[s, ṡ, ẋ_F] of the fixed-rate loop."""
        return np.array([self._s, self._s_dot, self.pvfc.flywheel_velocity])

    @property
    def last_state_torque(self) -> np.ndarray:
        """[τ_s, τ_F] of the last [`step`][pvfc.control.suspended.SuspendedPVFC.step] [N·m]."""
        return np.array([self._last_parameter_torque, self.pvfc.last_flywheel_torque])

    @property
    def ledger(self) -> EnergyLedger:
        """The flywheel's energy ledger, on the suspended system."""
        return self.pvfc.ledger

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q) (the inner PVFC's gravity compensation)."""
        return self.pvfc.adds_gravity

    def describe(self) -> dict[str, object]:
        """The controller's name, its flywheel update, m_s and M_F."""
        return {
            "controller": "SuspendedPVFC",
            "flywheel_update": self.pvfc.flywheel_update,
            "parameter_inertia": self.parameter_inertia,
            "flywheel_inertia": self.law.flywheel_inertia,
        }
