"""An energy tank a controller owns, and the smooth gates of Kronander & Billard's passive-DS tank.

A tank is a storage s ∈ [0, s_max], in joules, that pays for what a controller does that is not
passive. pvfc models it as Ferraguti's fictitious unit-inertia coordinate x_t with s = ½x_t²
(Ferraguti, Secchi, Fantuzzi, ICRA 2013, eq. 10; T-RO 2015): it is then one more coordinate of the
controller state ([`Controller`][pvfc.control.Controller], ``state_names = ("tank",)``,
``state_inertia = [1]``), so the augmented kinetic energy k̄ that [`simulate`][pvfc.simulation.simulate]
records — the robot's plus ½ Σ Iᵢẋᵢ² — holds the tank's level as it holds PVFC's flywheel.

**The sampled tank** ([`SampledTank`][pvfc.control.tank.SampledTank]). On a fixed-rate loop the controller's torque τ_k is
held over the period, and its work on the robot is τ_kᵀ(q_{k+1} − q_k), known once the next q is
measured. Integrating the tank's published rate by explicit Euler, s_{k+1} = s_k + dt·ṡ(t_k),
books the power at the sample, not the work held: the loop then creates (or destroys) energy at
first order in dt, as PVFC's explicit flywheel does ([`pvfc.control.fixed_rate`][pvfc.control.fixed_rate]). The
energy-consistent update pays exactly that work instead, split by the controller into the port
that fills the tank and the port that draws on it:

    s_{k+1} = s_k + a_k·max(−W_in, 0) − max(W_in, 0) + b_k·max(−W_out, 0) − max(W_out, 0)

where W_in is the work of the part of τ_k that normally takes energy from the robot (damping:
stored with the gain a_k = α(s_k) ≤ 1) and W_out the part that normally gives it (the tank-powered
drive: returned with b_k ≤ 1); a sign against the normal one is always paid in full. The level is
then clamped to s_max (the overflow is dissipated) and kept ≥ 0: a shortfall is booked as a debt,
repaid from the next income, as PVFC's flywheel does when it starts on credit. The controller
scales its drive down before the hold whenever the drive's work predicted from q̇_k would exceed
`PAYMENT_SHARE` of what the tank holds, so the drive's debt stays at rounding. The damping's is
not predictable from q̇_k: where the velocity reverses within a period, the held −Dq̇_k does positive
work, and an empty tank can only book it as a debt (the ledger's ``created``).

The ledger ([`TankLedger`][pvfc.control.tank.TankLedger]) splits what the controller made of the energy it handled:
``coupling`` = Σ τ_ctrlᵀΔq + Δs, its net effect on k̄ (≤ 0: the dissipation), ``dissipated``
(≥ 0) and ``created`` = coupling + dissipated (0 for the energy-consistent update; first order in
dt for the explicit one). [`energy_report`][pvfc.simulation.energy_report.energy_report] reads it as it reads
PVFC's, so a run's report covers the tank.

**The smooth gates** are transcribed from the authors' code (epfl-lasa/passive-ds-control,
``include/smooth_truncation.h``): [`smooth_rise`][pvfc.control.tank.smooth_rise] and [`smooth_fall`][pvfc.control.tank.smooth_fall] are half sine waves
between two levels, exactly 0 or 1 outside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameterError
from .fixed_rate import EnergyLedger

__all__ = [
    "PAYMENT_SHARE",
    "TANK_UPDATES",
    "SampledTank",
    "TankLedger",
    "checked_tank_state",
    "smooth_fall",
    "smooth_rise",
    "tank_velocity",
]

#: of the tank's level one period's predicted payment may take; beyond it the drive is scaled down
PAYMENT_SHARE = 0.5
TANK_UPDATES = ("energy-consistent", "explicit")
#: the tank coordinate's floor in continuous time: ṡ/x_t is its acceleration, singular at x_t = 0
TANK_FLOOR = 1e-6


def smooth_rise(value: float, low: float, high: float) -> float:
    """0 below ``low``, 1 from ``high`` on, ½ + ½ sin(π(value − low)/(high − low) − π/2) between.

    ``smooth_rise`` of the authors' ``smooth_truncation.h``; ``low == high`` is a step.
    """
    if value >= high:
        return 1.0
    if value < low:
        return 0.0
    return 0.5 + 0.5 * math.sin(math.pi * (value - low) / (high - low) - 0.5 * math.pi)


def smooth_fall(value: float, high: float, low: float) -> float:
    """1 below ``high``, 0 from ``low`` on (``high`` ≤ ``low``), a half sine between (``smooth_fall``)."""
    if value >= low:
        return 0.0
    if value < high:
        return 1.0
    return 0.5 + 0.5 * math.sin(math.pi * (value - low) / (low - high) - 0.5 * math.pi)


def checked_tank_state(state: object, name: str) -> float:
    """The storage ½x_t² [J] of a tank state [x_t], refused by ``name`` unless it is one finite x_t ≥ 0.

    x_t = √(2H) is never negative: a negative one squares to the same storage in a sampled reset
    but runs the other way in continuous time (its ½x_t² grows as ẋ_t = Ḣ/x_t drives it down).
    """
    entries = np.asarray(state, dtype=float).reshape(-1)
    if entries.size != 1 or not math.isfinite(float(entries[0])) or float(entries[0]) < 0.0:
        raise InvalidParameterError(
            f"{name} = {np.asarray(state).tolist()!r}; expected [x_t], one finite x_t = √(2H) ≥ 0"
        )
    return 0.5 * float(entries[0]) ** 2


def tank_velocity(level: float) -> float:
    """x_t = √(2s): the tank coordinate that stores ``level`` s ≥ 0 [J] as ½x_t² (unit inertia)."""
    return math.sqrt(2.0 * max(level, 0.0))


@dataclass
class TankLedger(EnergyLedger):
    """A tank controller's account of a sampled run [J] (see the module docstring).

    Beside [`EnergyLedger`][pvfc.control.fixed_rate.EnergyLedger]'s fields (``coupling``: the controller's
    net Σ τ_ctrlᵀΔq + Δs; ``gravity_compensation``; ``debt``, ``max_debt``, ``scaled_samples``):

    Attributes:
        dissipated: energy the controller took out for good (damping not stored, returns refused,
            the tank's overflow at s_max), ≥ 0.
        created: coupling + dissipated: the energy the controller made. 0 to rounding for the
            energy-consistent update (plus any debt still owed); first order in dt for explicit Euler.
        drawn: the tank's payments to the robot.
        stored: the tank's income from the robot.
    """

    dissipated: float = 0.0
    created: float = 0.0
    drawn: float = 0.0
    stored: float = 0.0


class SampledTank:
    """A tank's level between the samples of a fixed-rate loop, with its ledger (module docstring).

    Args:
        level: s at the start [J], 0 ≤ s ≤ ``capacity``.
        capacity: s_max [J].
        update: ``"energy-consistent"`` (the tank pays the held torque's work) or ``"explicit"``
            (explicit Euler on the published ṡ, unclamped, as the authors' code does).
    """

    def __init__(self, level: float, capacity: float, update: str = "energy-consistent") -> None:
        if not isinstance(update, str) or update not in TANK_UPDATES:
            raise InvalidParameterError(f"tank_update = {update!r}; expected one of {TANK_UPDATES}")
        self.capacity = capacity
        self.update = update
        self.level = level
        self.ledger = TankLedger()
        self.reset(level)

    def reset(self, level: float) -> None:
        """Start afresh at ``level`` [J] with an empty ledger."""
        self.level = float(level)
        self.ledger = TankLedger()

    @property
    def velocity(self) -> float:
        """x_t = √(2s), the tank as the controller state's coordinate [√J] (0 when s ≤ 0)."""
        return tank_velocity(self.level)

    def allowance(self) -> float:
        """What one period may draw: `PAYMENT_SHARE` of the level [J]."""
        return PAYMENT_SHARE * max(self.level, 0.0)

    def pay(self, fill_work: float, fill_gain: float, draw_work: float, draw_gain: float) -> None:
        """Settle one period, energy-consistently: W_in (``fill_work``) and W_out (``draw_work``) [J].

        ``fill_gain`` a_k and ``draw_gain`` b_k ∈ [0, 1] are the shares of the robot's energy, taken
        by each port, that the tank keeps (module docstring).
        """
        ledger = self.ledger
        income = fill_gain * max(-fill_work, 0.0) + draw_gain * max(-draw_work, 0.0)
        payment = max(fill_work, 0.0) + max(draw_work, 0.0)
        lost = (1.0 - fill_gain) * max(-fill_work, 0.0) + (1.0 - draw_gain) * max(-draw_work, 0.0)
        level = self.level + income - payment
        if level > self.capacity:
            lost += level - self.capacity
            level = self.capacity
        if level < 0.0:  # the tank could not pay: on credit, repaid from its next income
            ledger.debt -= level
            level = 0.0
        elif ledger.debt > 0.0:
            repaid = min(ledger.debt, level)
            ledger.debt -= repaid
            level -= repaid
        ledger.max_debt = max(ledger.max_debt, ledger.debt)
        self._book(level, fill_work + draw_work, lost, income, payment)

    def integrate(self, rate: float, dt: float, work: float, lost: float) -> None:
        """Settle one period by explicit Euler: s += dt·ṡ(t_k), no clamping (the published update).

        ``work`` is the held torque's Σ τ_ctrlᵀΔq [J] and ``lost`` what the continuous law would have
        dissipated over the period at its rate at the sample, dt·(loss rate) [J].
        """
        self._book(self.level + dt * rate, work, lost, max(dt * rate, 0.0), max(-dt * rate, 0.0))

    def _book(self, level: float, work: float, lost: float, income: float, payment: float) -> None:
        ledger = self.ledger
        change = level - self.level
        self.level = level
        ledger.coupling += work + change
        ledger.dissipated += lost
        ledger.created = ledger.coupling + ledger.dissipated
        ledger.stored += income
        ledger.drawn += payment
        ledger.samples += 1


def checked_tank(level: object, capacity: object, name: str = "tank") -> tuple[float, float]:
    """(s₀, s_max) checked: 0 < s_max finite, 0 ≤ s₀ ≤ s_max [J]; refused by name otherwise."""
    from ..arguments import finite_number

    s_max = finite_number("tank_capacity", capacity, positive=True, unit="J")
    s0 = s_max if level is None else finite_number(name, level, nonnegative=True, unit="J")
    if s0 > s_max:
        raise InvalidParameterError(
            f"{name} = {s0:g} J; expected a level between 0 and tank_capacity = {s_max:g} J"
        )
    return s0, s_max


def tank_state(level: float) -> np.ndarray:
    """[x_t] = [√(2s)]: the controller state that starts a run with the tank at ``level`` [J]."""
    return np.array([tank_velocity(level)])
