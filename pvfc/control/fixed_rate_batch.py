"""N fixed-rate flywheels in lock-step: :class:`~pvfc.control.fixed_rate.FixedRateFlywheel`'s update, row by row.

The same energy-consistent update (the flywheel pays exactly the held torque's work from the
measured positions, scales the torque down when it cannot pay, starts on credit from rest) with
every quantity an array over the runs, so a batch of runs costs a few numpy calls per sample
instead of a Python loop over flywheels. Each run keeps its own energy ledger; a test checks
that the flywheel velocities and the ledgers equal N single :class:`FixedRateFlywheel` runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..errors import NonFiniteError
from .batch import common_law, split_torque_batch
from .fixed_rate import PAYMENT_SHARE, EnergyLedger
from .law import PVFCLaw, saturation_scale

__all__ = ["FixedRateFlywheels"]


class _Held(NamedTuple):
    q: np.ndarray  # (N, n) where the samples were taken
    coupling_robot: np.ndarray  # (N, n) as applied
    regulation: np.ndarray | None  # (N, n + 1) as applied
    compensation: np.ndarray | None  # (N, n) friction + gravity as applied
    friction: np.ndarray | None  # (N, n)
    v_predicted: np.ndarray  # (N,)
    dt: float


class FixedRateFlywheels:
    """The flywheels of N PVFC runs at one rate (energy-consistent update).

    Args:
        laws: one law for every run, or one per run sharing robot, field and compensation.
        flywheel_velocities: each flywheel's velocity at the start [rad/s], shape (N,).
    """

    def __init__(self, laws: PVFCLaw | Sequence[PVFCLaw], flywheel_velocities: np.ndarray):
        self.laws = laws
        self.law, self.parameters = common_law(laws)
        velocities = np.array(flywheel_velocities, dtype=float)
        if not np.all(np.isfinite(velocities)):
            raise NonFiniteError(
                f"flywheel_velocities = {velocities.tolist()}; expected finite values [rad/s]"
            )
        self.velocity = velocities
        N = velocities.size
        self.M_F = np.broadcast_to(np.asarray(self.parameters.flywheel_inertia, dtype=float), (N,)).copy()
        self._initial_energy = self._energy()
        self._coupling_work = np.zeros(N)
        self._regulation_flywheel = np.zeros(N)
        self.regulation = np.zeros(N)
        self.friction_compensation = np.zeros(N)
        self.gravity_compensation = np.zeros(N)
        self.debt = np.zeros(N)
        self.max_debt = np.zeros(N)
        self.scaled_samples = np.zeros(N, dtype=int)
        self.samples = 0
        self.last_flywheel_torque = np.zeros(N)
        self._held: _Held | None = None

    def _energy(self) -> np.ndarray:
        energy: np.ndarray = 0.5 * self.M_F * self.velocity**2
        return energy

    def settle(self, Q: np.ndarray) -> None:
        """Pay each held torque's work up to the measured Q (N, n), as :meth:`FixedRateFlywheel.settle`."""
        if self._held is None:
            return
        held, self._held = self._held, None
        dq = Q - held.q
        self.samples += 1
        coupling_work = np.einsum("ij,ij->i", held.coupling_robot, dq)
        self._coupling_work += coupling_work
        share = np.zeros_like(coupling_work)
        if held.regulation is not None:
            share = held.regulation[:, -1] * self.velocity * held.dt
            self._regulation_flywheel += share
            self.regulation += np.einsum("ij,ij->i", held.regulation[:, :-1], dq) + share
        if held.compensation is not None:
            friction_work = 0.0 if held.friction is None else np.einsum("ij,ij->i", held.friction, dq)
            self.friction_compensation += friction_work
            self.gravity_compensation += np.einsum("ij,ij->i", held.compensation, dq) - friction_work
        tank = self._energy() - self.debt - coupling_work + share
        sign = np.copysign(1.0, np.where(held.v_predicted != 0.0, held.v_predicted, self.velocity))
        paid = tank >= 0.0
        # a flywheel that cannot pay moves as the Euler step says, on credit (FixedRateFlywheel.settle)
        self.velocity = np.where(
            paid, sign * np.sqrt(2.0 * np.maximum(tank, 0.0) / self.M_F), held.v_predicted
        )
        self.debt = np.where(paid, 0.0, self._energy() - tank)
        self.max_debt = np.maximum(self.max_debt, self.debt)

    def step(self, Q: np.ndarray, V: np.ndarray, dt: float, t: float = 0.0) -> np.ndarray:
        """Settle, then each run's robot torque to hold for dt: (N, n) [N·m]."""
        self.settle(Q)
        coupling, regulation, friction, gravity = split_torque_batch(self.laws, Q, V, self.velocity, t)
        scale = self._affordable(coupling, regulation, dt)
        scaled = scale < 1.0
        if np.any(scaled):
            coupling = coupling * scale[:, None]
            regulation = None if regulation is None else regulation * scale[:, None]
            self.scaled_samples += scaled
        active = coupling if regulation is None else coupling + regulation
        compensation = friction if gravity is None else (gravity if friction is None else friction + gravity)
        tau_bar = active.copy() if compensation is not None else active
        if compensation is not None:
            tau_bar[:, :-1] += compensation
        limit = self.law.torque_limit
        if limit is not None:  # saturation as PVFCLaw.saturate: one factor per row, compensation clipped
            for row in np.flatnonzero((np.abs(tau_bar[:, :-1]) > limit).any(axis=1)):
                comp = None if compensation is None else compensation[row]
                factor, clipped = saturation_scale(active[row, :-1], comp, limit)
                coupling[row] *= factor
                if regulation is not None:
                    regulation[row] *= factor
                tau_bar[row] = factor * active[row]
                if clipped is not None:
                    tau_bar[row, :-1] += clipped
        applied = None
        if compensation is not None:
            applied = tau_bar[:, :-1] - coupling[:, :-1] - (0.0 if regulation is None else regulation[:, :-1])
        tau_F = tau_bar[:, -1].copy()
        v_predicted = self.velocity + dt * tau_F / self.M_F
        self._held = _Held(Q.copy(), coupling[:, :-1], regulation, applied, friction, v_predicted, dt)
        self.last_flywheel_torque = tau_F
        return tau_bar[:, :-1]

    def _affordable(self, coupling: np.ndarray, regulation: np.ndarray | None, dt: float) -> np.ndarray:
        """Each row's scale ≤ 1 at which its predicted payment fits its flywheel (FixedRateFlywheel._affordable)."""
        tau_F = coupling[:, -1]
        payment = -tau_F * (self.velocity + 0.5 * dt * tau_F / self.M_F) * dt
        available = PAYMENT_SHARE * (self._energy() - self.debt)
        if regulation is not None:
            available = available + regulation[:, -1] * self.velocity * dt
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(
                (payment <= 0.0) | (payment <= available), 1.0, np.maximum(0.0, available) / payment
            )
        return scale

    def ledgers(self) -> list[EnergyLedger]:
        """Each run's :class:`EnergyLedger`, its ``coupling`` entry brought up to date."""
        coupling = self._coupling_work + self._energy() - self._initial_energy - self._regulation_flywheel
        return [
            EnergyLedger(
                coupling=float(coupling[i]),
                regulation=float(self.regulation[i]),
                friction_compensation=float(self.friction_compensation[i]),
                gravity_compensation=float(self.gravity_compensation[i]),
                debt=float(self.debt[i]),
                max_debt=float(self.max_debt[i]),
                scaled_samples=int(self.scaled_samples[i]),
                samples=self.samples,
            )
            for i in range(self.velocity.size)
        ]
