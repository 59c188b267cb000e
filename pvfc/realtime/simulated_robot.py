"""A simulated robot: a [`Plant`][pvfc.simulation.Plant] stepped one cycle at a time, with a robot's link.

What the robot does between its state k and its state k + 1
([`SimulatedRobot.advance`][pvfc.realtime.simulated_robot.SimulatedRobot.advance]):

1. The command answering state k arrives, or it is lost. With a link delay of d cycles the
   command received is the one sent d cycles earlier (zero torque until the first arrives).
2. A lost command: the robot holds the torque it applied last. After ``reflex_after``
   consecutive lost commands it stops with ``communication_constraints_violation``, as the Franka
   robot does after 20.
3. A received command that moved by more than ``torque_rate`` · dt per cycle since the last one
   on some joint: the robot stops with ``controller_torque_discontinuity`` (Franka's check, on
   with ``torque_rate``; off by default).
4. The plant saturates the torque, steps dt under it held (its RK4 substeps) and measures the
   new state (its sensing, [`measure`][pvfc.simulation.plant.Plant.measure]).

The robot reports the torque it applied over each cycle (what a torque-controlled robot reports
of its command as received) and keeps, for tests and benchmarks only, the true-state account a
real robot never gives: the applied torque's work on the true motion, the plant's friction work
and its energy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import finite_number, positive_integer, whole_number
from ..errors import BackendError, InvalidParameterError
from ..simulation.plant import Plant
from .backend import FRANKA_REFLEX_AFTER, Measurement

__all__ = ["SimulatedRobot"]

#: the discontinuity check's allowance for rounding, relative to the step allowed
_RATE_TOLERANCE = 1e-6


class SimulatedRobot:
    """A plant behind a robot's link (module docstring); the in-process and the loopback backends step it.

    Args:
        plant: the true robot (dynamics, friction, actuator limits, sensing).
        q0: its positions when a motion starts [rad or m].
        v0: its velocities then [rad/s or m/s].
        substeps: RK4 steps of the plant per cycle.
        delay_cycles: d ≥ 0: the command answering state k is applied over cycle k + d.
        lost: the cycles k whose command is lost on the way (deterministic, for tests).
        reflex_after: consecutive lost commands that stop the robot (Franka: 20).
        torque_rate: the commanded torque's largest rate of change before the robot stops
            [N·m/s], or None for no such check.
        gravity_compensated: the robot adds its own g(q) to the torque it is given (Franka does).
    """

    def __init__(
        self,
        plant: Plant,
        q0: ArrayLike,
        v0: ArrayLike,
        *,
        substeps: int = 1,
        delay_cycles: int = 0,
        lost: Collection[int] = (),
        reflex_after: int = FRANKA_REFLEX_AFTER,
        torque_rate: float | None = None,
        gravity_compensated: bool = False,
    ):
        if not isinstance(plant, Plant):
            raise InvalidParameterError(f"plant = {plant!r}; expected a pvfc.simulation.Plant")
        self.plant = plant
        robot = plant.robot
        self.q0 = robot.check_vector(q0, "q0").copy()
        self.v0 = robot.check_vector(v0, "v0").copy()
        self.substeps = positive_integer("substeps", substeps)
        self.delay_cycles = whole_number("delay_cycles", delay_cycles, maximum=100_000)
        if isinstance(lost, str | int | float) or not hasattr(lost, "__iter__"):
            raise InvalidParameterError(
                f"lost = {lost!r}; expected the cycles whose command is lost, e.g. (5, 6)"
            )
        self.lost = frozenset(whole_number("lost cycle", k) for k in lost)
        self.reflex_after = positive_integer("reflex_after", reflex_after)
        self.torque_rate = (
            None
            if torque_rate is None
            else finite_number("torque_rate", torque_rate, positive=True, unit="N·m/s")
        )
        self.gravity_compensated = bool(gravity_compensated)
        self.n = robot.nv
        self.period = float("nan")
        self.reflex: str | None = None
        self.cycle = 0

    @property
    def name(self) -> str:
        """``simulated <robot>``."""
        return f"simulated {self.plant.robot.name}"

    def start(self, rate: float) -> None:
        """Start a motion from (q0, v0) with cycles of 1/``rate`` [Hz]."""
        rate = finite_number("rate", rate, positive=True, unit="Hz")
        self.period = 1.0 / rate
        n = self.n
        self.plant.reset()
        self.q, self.v = self.q0.copy(), self.v0.copy()
        self.measured_q, self.measured_v = (
            np.array(x, dtype=float) for x in self.plant.measure(self.q, self.v, self.period)
        )
        self.cycle, self.reflex = 0, None
        self.applied = np.zeros(n)  # over the last cycle
        self._last_received = np.zeros(n)
        self._since_received = 1  # cycles since a command last arrived
        self._pending: deque[np.ndarray | None] = deque([np.zeros(n)] * self.delay_cycles)
        self.lost_commands = self.lost_total = 0
        # the true-state account (a real robot gives none of it)
        self.actuator_work = self.friction_work = 0.0

    def fill(self, measurement: Measurement) -> None:
        """Write the current state into ``measurement`` (in place)."""
        measurement.time = self.cycle * self.period
        measurement.cycle = self.cycle
        np.copyto(measurement.q, self.measured_q)
        np.copyto(measurement.v, self.measured_v)
        np.copyto(measurement.applied_torque, self.applied)
        measurement.lost_commands, measurement.lost_total = self.lost_commands, self.lost_total

    def advance(self, command: np.ndarray | None) -> None:
        """One cycle: ``command`` answers the current state (None: nothing was sent). Raises on a reflex."""
        if self.reflex is not None:
            raise BackendError(f"{self.name}: stopped by {self.reflex}; expected a new motion", self.reflex)
        if command is not None and self.cycle in self.lost:
            command = None
        if self.delay_cycles:
            self._pending.append(None if command is None else command.copy())
            command = self._pending.popleft()
        if command is None:
            self.lost_commands += 1
            self.lost_total += 1
            self._since_received += 1
            if self.lost_commands >= self.reflex_after:
                self._stop("communication_constraints_violation")
        else:
            self._receive(command)
        if self.reflex is None:
            self._step()

    def _receive(self, command: np.ndarray) -> None:
        """Take a command: the discontinuity check, then it is the torque held."""
        if self.torque_rate is not None:
            allowed = self.torque_rate * self.period * self._since_received
            jump = np.abs(command - self._last_received)
            if float(jump.max()) > allowed * (1.0 + _RATE_TOLERANCE):
                self._stop("controller_torque_discontinuity")
                return
        np.copyto(self._last_received, command)
        self._since_received = 1
        self.lost_commands = 0
        np.copyto(self.applied, self.plant.saturate(command))

    def _step(self) -> None:
        tau = self.applied
        if self.gravity_compensated:
            tau = tau + self.plant.robot.gravity(self.q)
        q_next, v_next, friction_work, actuator_work = self.plant.step(
            self.q, self.v, tau, self.period, self.substeps
        )
        self.actuator_work += (
            float(self.applied @ (q_next - self.q)) if actuator_work is None else float(actuator_work)
        )
        self.friction_work += friction_work
        self.q, self.v = np.array(q_next, dtype=float), np.array(v_next, dtype=float)
        self.cycle += 1
        measured_q, measured_v = self.plant.measure(self.q, self.v, self.period)
        np.copyto(self.measured_q, measured_q)
        np.copyto(self.measured_v, measured_v)

    def _stop(self, reflex: str) -> None:
        """The reflex: the robot brakes to rest where it is and takes no command until a new motion."""
        self.reflex = reflex
        self.v = np.zeros(self.n)
        np.copyto(self.measured_v, self.v)
        self.applied[:] = 0.0

    # ---- the true state, for tests and benchmarks
    def energy(self) -> float:
        """The plant's kinetic plus potential energy at its true state [J]."""
        return float(self.plant.kinetic_energy(self.q, self.v) + self.plant.potential_energy(self.q))
