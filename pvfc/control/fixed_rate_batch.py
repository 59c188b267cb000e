"""N fixed-rate flywheels in lock-step: :class:`~pvfc.control.fixed_rate.FixedRateFlywheel`'s update, row by row.

The same energy-consistent update (the flywheel pays exactly the held torque's work from the
measured positions, scales the torque down when it cannot pay, starts on credit from rest) with
every quantity an array over the runs, so a batch of runs costs a few numpy calls per sample
instead of a Python loop over flywheels. Each run keeps its own energy ledger; a test checks
that the flywheel velocities and the ledgers equal N single :class:`FixedRateFlywheel` runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pvfc.jit import compiled

from ..errors import DimensionError, NonFiniteError
from .batch import _split_torque_batch, _states, common_law, per_row, real_array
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
        velocities = real_array("FixedRateFlywheels", "flywheel_velocities", flywheel_velocities)
        if velocities.ndim != 1:
            raise DimensionError(
                f"FixedRateFlywheels: flywheel_velocities has shape {velocities.shape}; expected (N,), one per run"
            )
        if not np.all(np.isfinite(velocities)):
            row = int(np.argmax(~np.isfinite(velocities)))
            raise NonFiniteError(
                f"flywheel_velocities[{row}] = {velocities[row]}; expected finite values [rad/s] "
                "(the first non-finite one)"
            )
        N = velocities.size
        # what settle() updates, as rows of three arrays its kernel writes in place; the attributes are views
        self._flywheel = np.zeros((3, N))  # velocity, debt, max debt
        self._flywheel[0] = velocities
        self._account = np.zeros((3, N))  # Σ τ_cᵀΔq, Σ τ_reg,F ẋ_F dt, the regulation's work
        self._compensations = np.zeros((2, N))  # the friction and gravity compensation's work
        self.M_F = np.broadcast_to(np.asarray(self.parameters.flywheel_inertia, dtype=float), (N,)).copy()
        self._rows = per_row(self.parameters, N)  # the law's parameters per run, found once
        self._initial_energy = self._energy()
        self.scaled_samples = np.zeros(N, dtype=int)
        self.samples = 0
        self.last_flywheel_torque = np.zeros(N)
        self._held: _Held | None = None

    @property
    def velocity(self) -> np.ndarray:
        """Each flywheel's velocity ẋ_F [rad/s] (a copy: the state is updated in place)."""
        velocity: np.ndarray = self._flywheel[0].copy()
        return velocity

    @property
    def debt(self) -> np.ndarray:
        """What each flywheel owes [J] (a copy)."""
        debt: np.ndarray = self._flywheel[1].copy()
        return debt

    def _energy(self) -> np.ndarray:
        energy: np.ndarray = 0.5 * self.M_F * self._flywheel[0] ** 2
        return energy

    def settle(self, Q: np.ndarray) -> None:
        """Pay each held torque's work up to the measured Q (N, n), as :meth:`FixedRateFlywheel.settle`."""
        if self._held is None:
            return
        Q = real_array("settle", "Q", Q)
        if Q.shape != self._held.q.shape:  # checked before the kernel that indexes both reads them
            raise DimensionError(f"settle: Q has shape {Q.shape}; the held sample's is {self._held.q.shape}")
        held, self._held = self._held, None
        self.samples += 1
        none = np.zeros((0, Q.shape[1]))  # a part that is off: no rows
        compiled(_settle_rows)(
            Q,
            held.q,
            held.coupling_robot,
            none if held.regulation is None else held.regulation,
            none if held.compensation is None else held.compensation,
            none if held.friction is None else held.friction,
            held.v_predicted,
            held.dt,
            self.M_F,
            self._flywheel,
            self._account,
            self._compensations,
        )

    def step(self, Q: np.ndarray, V: np.ndarray, dt: float, t: float = 0.0) -> np.ndarray:
        """Settle, then each run's robot torque to hold for dt: (N, n) [N·m]."""
        Q, V = real_array("step", "Q", Q), real_array("step", "V", V)
        velocity = self._flywheel[0]
        shape = (velocity.size, self.law.robot.nv)
        # shapes first (the kernels index by them), then one sum finds a non-finite entry; _states
        # says which, by name and row
        if Q.shape != shape or V.shape != shape or not math.isfinite(float(Q.sum()) + float(V.sum())):
            _states(self.law, Q, V, velocity, where="FixedRateFlywheels.step")
        self.settle(Q)
        coupling, regulation, friction, gravity = _split_torque_batch(
            self.law, self.parameters, Q, V, velocity, t, self._rows
        )
        scale = self._affordable(coupling, regulation, dt)
        scaled = scale < 1.0
        if scaled.any():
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
        v_predicted = velocity + dt * tau_F / self.M_F
        self._held = _Held(Q.copy(), coupling[:, :-1], regulation, applied, friction, v_predicted, dt)
        self.last_flywheel_torque = tau_F
        return tau_bar[:, :-1]

    def _affordable(self, coupling: np.ndarray, regulation: np.ndarray | None, dt: float) -> np.ndarray:
        """Each row's scale ≤ 1 at which its predicted payment fits its flywheel (FixedRateFlywheel._affordable)."""
        scale = np.empty(len(coupling))
        regulation_F = coupling[:, -1] * 0.0 if regulation is None else regulation[:, -1]
        compiled(_affordable_rows)(coupling[:, -1], regulation_F, self._flywheel, self.M_F, dt, scale)
        return scale

    def ledgers(self) -> list[EnergyLedger]:
        """Each run's :class:`EnergyLedger`, its ``coupling`` entry brought up to date."""
        coupling_work, regulation_flywheel, regulation = self._account
        coupling = coupling_work + self._energy() - self._initial_energy - regulation_flywheel
        friction_compensation, gravity_compensation = self._compensations
        velocity, debt, max_debt = self._flywheel
        return [
            EnergyLedger(
                coupling=float(coupling[i]),
                regulation=float(regulation[i]),
                friction_compensation=float(friction_compensation[i]),
                gravity_compensation=float(gravity_compensation[i]),
                debt=float(debt[i]),
                max_debt=float(max_debt[i]),
                scaled_samples=int(self.scaled_samples[i]),
                samples=self.samples,
            )
            for i in range(velocity.size)
        ]


def _settle_rows(
    Q: np.ndarray,
    q_held: np.ndarray,
    coupling: np.ndarray,
    regulation: np.ndarray,
    compensation: np.ndarray,
    friction: np.ndarray,
    v_predicted: np.ndarray,
    dt: float,
    M_F: np.ndarray,
    flywheel: np.ndarray,
    ledger: np.ndarray,
    compensations: np.ndarray,
) -> None:
    """:meth:`FixedRateFlywheel.settle` at each row, in place: one kernel (:func:`pvfc.jit.compiled`).

    ``flywheel`` rows: velocity, debt, max debt; ``ledger``: Σ τ_cᵀΔq, Σ τ_reg,F ẋ_F dt, the
    regulation's work; ``compensations``: the friction and gravity compensation's work. A part
    that is off (regulation, compensation, friction) has no rows.
    """
    N, n = Q.shape
    for r in range(N):
        coupling_work = regulation_work = compensation_work = friction_work = 0.0
        for i in range(n):
            dq = Q[r, i] - q_held[r, i]
            coupling_work += coupling[r, i] * dq
            if regulation.shape[0]:
                regulation_work += regulation[r, i] * dq
            if compensation.shape[0]:
                compensation_work += compensation[r, i] * dq
            if friction.shape[0]:
                friction_work += friction[r, i] * dq
        velocity, predicted, inertia = flywheel[0, r], v_predicted[r], M_F[r]
        ledger[0, r] += coupling_work
        share = 0.0
        if regulation.shape[0]:
            share = regulation[r, n] * velocity * dt
            ledger[1, r] += share
            ledger[2, r] += regulation_work + share
        if compensation.shape[0]:
            compensations[0, r] += friction_work
            compensations[1, r] += compensation_work - friction_work
        tank = 0.5 * inertia * velocity * velocity - flywheel[1, r] - coupling_work + share
        sign = math.copysign(1.0, predicted if predicted != 0.0 else velocity)
        if tank >= 0.0:
            flywheel[0, r] = sign * math.sqrt(2.0 * tank / inertia)
            flywheel[1, r] = 0.0
        else:  # it cannot pay: it moves as the Euler step says, on credit (FixedRateFlywheel.settle)
            flywheel[0, r] = predicted
            flywheel[1, r] = 0.5 * inertia * predicted * predicted - tank
        flywheel[2, r] = max(flywheel[2, r], flywheel[1, r])


def _affordable_rows(
    tau_F: np.ndarray,
    regulation_F: np.ndarray,
    flywheel: np.ndarray,
    M_F: np.ndarray,
    dt: float,
    scale: np.ndarray,
) -> None:
    """``scale`` ← each row's :meth:`FixedRateFlywheel._affordable`, from its coupling's and regulation's flywheel torque.

    ``flywheel`` rows: velocity, debt (as :func:`_settle_rows`). A kernel (:func:`pvfc.jit.compiled`).
    """
    for r in range(tau_F.shape[0]):
        velocity = flywheel[0, r]
        payment = -tau_F[r] * (velocity + 0.5 * dt * tau_F[r] / M_F[r]) * dt
        available = PAYMENT_SHARE * (0.5 * M_F[r] * velocity * velocity - flywheel[1, r])
        available += regulation_F[r] * velocity * dt  # 0 without regulation
        scale[r] = 1.0 if payment <= 0.0 or payment <= available else max(0.0, available) / payment
