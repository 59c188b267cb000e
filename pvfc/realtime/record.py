"""A real-time run's record: arrays allocated once, rows filled in place, saved as a simulation's ``.npz``.

The loop writes one row per sample into arrays sized for the whole run before it starts, so in
steady state it allocates nothing of its own. Afterwards [`Record.result`][pvfc.realtime.record.Record.result]
gives the same [`SimulationResult`][pvfc.simulation.SimulationResult] a simulation gives (so
``SimulationResult.load``, ``load_runs``, the plots, the viewer and the energy report read it), with the
measured state as ``q, v``, the torque the robot reports it applied as ``tau``, and the loop's own arrays as
extras:

==================  ==============================================================================
``tau_commanded``   the controller's torque at each sample [N·m]
``tau_written``     what was sent, after the passivity controller and the guards [N·m]
``tau_paid``        what the controller's ledger paid for (written, less the passivity damping; the
                    command where a change could not be paid) [N·m]
``latency``         the loop's own time per cycle, from the state's arrival to the write's return [s]
``wall_time``       the state's arrival on this machine's clock, from the first [s]
``lost_commands``   commands the robot reports lost in a row, at each sample
``skipped_states``  robot cycles between this sample and the last beyond one (states missed)
``late``            1 where the loop's own time passed the deadline
``phase``           0 running, 1 stopping (the ramp-down), 2 the final sample
``guard``           what the guards did: 1 clipped, 2 rate-limited
``ledger``          the controller's ledger at each sample: coupling, regulation, friction and
                    gravity compensation [J] (NaN for a controller without one)
``observed_energy``, ``expected_energy``: the passivity observer's sums [J]
``passivity_damping``: the α it added [N·m·s/rad]
``unpaid_work``     the work of changes no controller paid for, so far [J]
==================  ==============================================================================

Not measured on a robot: ``tau_e``, ``external_work`` and ``friction_work`` are zeros, and the
energy report's last line (``discretization``) holds what the measured motion shows beyond the
torques (the environment, friction, the model's error).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from ..control.controller import Controller
from ..control.fixed_rate import EnergyLedger
from ..control.tank import TankLedger
from ..errors import InvalidParameterError
from ..simulation.energy_report import run_energy_report
from ..simulation.plant import PinocchioPlant
from ..simulation.result import SimulationResult, judged

__all__ = ["LEDGER_ENTRIES", "Record", "energy_report_of", "saved_ledger"]

#: the ledger's entries the record keeps at every sample
LEDGER_ENTRIES = ("coupling", "regulation", "friction_compensation", "gravity_compensation")
#: phases
RUNNING, STOPPING, FINAL = 0, 1, 2

_FLOATS = (
    "t",
    "wall_time",
    "latency",
    "observed_energy",
    "expected_energy",
    "passivity_damping",
    "unpaid_work",
)
_INTEGERS = ("lost_commands", "skipped_states", "late", "phase", "guard")
_TORQUES = ("q", "v", "tau_commanded", "tau_written", "tau_paid", "tau_applied")


class Record:
    """Preallocated arrays for ``capacity`` samples of a run (module docstring); ``count`` rows filled.

    Args:
        capacity: the most samples the run can have.
        n: the robot's joints.
        state_size: the controller state's size (positions and velocities).
        state_torques: its number of torques (velocities).
    """

    @staticmethod
    def sample_bytes(n: int, state_size: int, state_torques: int) -> int:
        """The bytes one sample's row takes in the record's arrays (a run keeps about three times that: `pvfc.realtime.run`)."""
        return 8 * (
            len(_FLOATS)
            + len(_INTEGERS)
            + len(_TORQUES) * n
            + state_size
            + state_torques
            + len(LEDGER_ENTRIES)
        )

    def __init__(self, capacity: int, n: int, state_size: int, state_torques: int):
        self.capacity, self.count = capacity, 0
        for name in _FLOATS:
            setattr(self, name, np.full(capacity, np.nan))
        for name in _INTEGERS:
            setattr(self, name, np.zeros(capacity, dtype=np.int64))
        for name in _TORQUES:
            setattr(self, name, np.full((capacity, n), np.nan))
        self.state = np.full((capacity, state_size), np.nan)
        self.state_torque = np.full((capacity, state_torques), np.nan)
        self.ledger = np.full((capacity, len(LEDGER_ENTRIES)), np.nan)
        # typed for mypy: the attributes set above by name
        self.t: np.ndarray
        self.wall_time: np.ndarray
        self.latency: np.ndarray
        self.observed_energy: np.ndarray
        self.expected_energy: np.ndarray
        self.passivity_damping: np.ndarray
        self.unpaid_work: np.ndarray
        self.lost_commands: np.ndarray
        self.skipped_states: np.ndarray
        self.late: np.ndarray
        self.phase: np.ndarray
        self.guard: np.ndarray
        self.q: np.ndarray
        self.v: np.ndarray
        self.tau_commanded: np.ndarray
        self.tau_written: np.ndarray
        self.tau_paid: np.ndarray
        self.tau_applied: np.ndarray

    def extras(self) -> dict[str, np.ndarray]:
        """The loop's own arrays over the filled rows (the module docstring's table)."""
        k = self.count
        names = [*_FLOATS[1:], *_INTEGERS, *_TORQUES[2:]]
        extras = {name: getattr(self, name)[:k].copy() for name in names}
        extras["ledger"] = self.ledger[:k].copy()
        return extras

    def applied(self) -> np.ndarray:
        """The torque over each sample: the robot's report where it gave one, else the torque written, (k, n)."""
        k = self.count
        written, reported = self.tau_written[:k], self.tau_applied[:k]
        applied: np.ndarray = np.where(np.isnan(reported), written, reported)
        if k:  # the final sample's torque is never applied: hold the last one written, as a record reads
            applied[-1] = applied[-2] if k > 1 else 0.0
        return np.nan_to_num(applied)

    def result(
        self, controller: Controller, gravity_compensated: bool, meta: dict[str, Any]
    ) -> SimulationResult:
        """The record as a `SimulationResult` (module docstring), judged as ``simulate`` judges a run.

        ``gravity_compensated``: the robot added g(q) itself, so the torque's work does not include
        the potential energy's change. Adds ``energy_report`` (and ``potential_change``) to
        ``meta`` for a controller with a ledger.
        """
        k = self.count
        robot = controller.robot
        q, v = self.q[:k].copy(), self.v[:k].copy()
        state = self.state[:k]
        p = len(controller.state_position_names)
        stored = np.array([controller.state_energy(row) for row in state])
        energy = np.array([robot.kinetic_energy(q[i], v[i]) for i in range(k)]) + stored
        tau = self.applied()
        mechanical = np.concatenate(([0.0], np.cumsum(np.sum(tau[:-1] * np.diff(q, axis=0), axis=1))))
        potential = np.zeros(k)
        if robot.gravity_does_work and not gravity_compensated:
            model = PinocchioPlant(robot)
            potential = np.array([model.potential_energy(row) for row in q])
        work = mechanical + (stored - stored[0]) - (potential - potential[0])
        zeros = np.zeros(k)
        names = controller.state_names
        result = SimulationResult(
            t=self.t[:k].copy(),
            q=q,
            v=v,
            tau=tau,
            tau_e=np.zeros_like(q),
            energy=energy,
            external_work=zeros,
            friction_work=zeros.copy(),
            control_work=work,
            beta=np.full(k, np.nan),
            state_velocity={name: state[:, p + i].copy() for i, name in enumerate(names)},
            state_position={
                name: state[:, i].copy() for i, name in enumerate(controller.state_position_names)
            },
            state_torque={name: self.state_torque[:k, i].copy() for i, name in enumerate(names)},
            meta=meta,
        )
        judged(result, target_energy=controller.energy, contour=controller.contour)
        ledger = controller.ledger
        if ledger is not None:
            meta["ledger"] = ledger.as_dict()
            meta["potential_change"] = float(potential[-1] - potential[0])
            meta["energy_report"] = energy_report_of(result)
        return result


def energy_report_of(result: SimulationResult) -> dict[str, float]:
    """[`run_energy_report`][pvfc.simulation.energy_report.run_energy_report] of a real-time record, from its arrays and ``meta``.

    Works on a record loaded back from its file (``SimulationResult.load``, ``load_runs``). The
    plant line (``plant_clipping``) is Σ(τ_applied − τ_paid)ᵀΔq_m, what the passivity observer
    sees (its position form) plus the work no controller paid for; the last line holds what the
    measured motion shows beyond the torques.
    """
    meta = result.meta
    if "ledger" not in meta or "potential_change" not in meta:
        controller = meta.get("controller", "its controller")
        raise InvalidParameterError(
            f"the record has no controller ledger ({controller} keeps none, or it is not a robot's record): "
            "expected a record of pvfc.realtime.run with a controller that has a ledger (PVFC, SuspendedPVFC, "
            "PassiveDS, EnergyTankImpedance)"
        )
    return run_energy_report(
        result, saved_ledger(meta["ledger"]), potential_change=float(meta["potential_change"])
    )


def saved_ledger(entries: dict[str, Any]) -> EnergyLedger:
    """The ledger a record saved (``meta["ledger"]``, its ``as_dict``): a flywheel's or a tank's, by its entries.

    Raises:
        InvalidParameterError: the entries are neither an `EnergyLedger`'s nor a
            [`TankLedger`][pvfc.control.tank.TankLedger]'s (a damaged or foreign file).
    """
    for kind in (EnergyLedger, TankLedger):
        if set(entries) == {field.name for field in fields(kind)}:
            return kind(**entries)
    raise InvalidParameterError(
        f"the record's meta['ledger'] has the entries {sorted(entries)}; expected those of an EnergyLedger "
        f"({[field.name for field in fields(EnergyLedger)]}) or a TankLedger (those and "
        f"{[field.name for field in fields(TankLedger)][len(fields(EnergyLedger)) :]})"
    )
