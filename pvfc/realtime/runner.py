"""``run``: any [`Controller`][pvfc.Controller] against any `Backend`, at the robot's rate.

Each cycle, paced by the robot's clock ([`Backend.read`][pvfc.realtime.backend.Backend.read] blocks until its
next state):

1. read the measured state; settle the controller's last torque against it (PVFC's flywheel
   pays its work, [`pvfc.control.fixed_rate`][pvfc.control.fixed_rate]); add the last cycle to the passivity
   observer;
2. check the guards, the watchdog, Ctrl-C and the run's end: any of them starts the ramp-down;
3. the controller's fixed-rate step, ``controller.step(q, q̇, dt, t)``;
4. add the passivity controller's damping, then the torque and rate limits (the rate from the
   torque the robot reports it holds, as libfranka's limiter does: after a lost command the
   robot still holds the one before); the change the limits made is paid in the controller's
   ledger ([`amend`][pvfc.control.controller.Controller.amend]);
5. write the torque; then the rest of the row (the controller's state and ledger, the
   observer's sums), off the read → write path the robot waits on.

In steady state the loop allocates nothing of its own: the record's arrays are allocated for the
whole run before it starts ([`Record`][pvfc.realtime.record.Record]), the guards and the observer
work in place, and the garbage collector is paused while it runs. Ctrl-C (SIGINT, watched from
the main thread) is a request to stop: the run ramps down and returns.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import at_least_one_period, finite_number
from ..control.controller import Controller
from ..errors import BackendError, DimensionError, InvalidParameterError, NonFiniteError, RealtimeError
from ..files import check_writable
from ..simulation.loop import MAX_RECORD_BYTES
from ..simulation.result import SimulationResult, npz_path
from .backend import FRANKA_SUCCESS_RATE, Backend, BackendInfo, Measurement
from .observer import PassivityObserver
from .record import FINAL, RUNNING, STOPPING, Record
from .safety import Safety
from .stopping import GRACEFUL, Stop, brake_torque

__all__ = ["RealtimeRun", "run"]

#: the longest run the record is allocated for [s]
MAX_DURATION = 24 * 3600.0


@dataclass
class RealtimeRun:
    """A finished real-time run: its record, why it stopped, where it was saved.

    Attributes:
        result: the record as a simulation's result ([`pvfc.realtime.record`][pvfc.realtime.record]).
        stop: why and when it stopped.
        path: the ``.npz`` it was saved to, or None.
        extras: the loop's own arrays (latency, commanded and written torque…), as saved.
    """

    result: SimulationResult
    stop: Stop
    path: Path | None
    extras: dict[str, np.ndarray]

    @property
    def completed(self) -> bool:
        """Whether the run lasted its whole duration (and then ramped down)."""
        return self.stop.reason == "completed"

    @property
    def summary(self) -> dict[str, Any]:
        """The figures of the run (latency percentiles, lost cycles, success rate, the observer's excess)."""
        return dict(self.result.meta["summary"])


def run(
    controller: Controller,
    backend: Backend,
    *,
    duration: float,
    rate: float = 1000.0,
    state: ArrayLike | float | None = None,
    safety: Safety | None = None,
    observer: PassivityObserver | None = None,
    out: str | Path | None = None,
) -> RealtimeRun:
    """Drive ``controller`` on ``backend``'s robot for ``duration`` [s] at ``rate`` [Hz] (module docstring).

    Args:
        controller: any [`Controller`][pvfc.Controller] for the robot (its model: ``controller.robot``).
        backend: the robot ([`Backend`][pvfc.realtime.Backend]): connected here, stopped on the way out.
        duration: the run's length on the robot's clock, before the ramp-down [s].
        rate: the loop's rate [Hz].
        state: the controller state to start from (PVFC: the flywheel's velocity), or None for
            its default; see [`Controller.reset`][pvfc.control.controller.Controller.reset].
        safety: the safety layer ([`Safety`][pvfc.realtime.Safety]; None: its defaults, all on).
        observer: the passivity observer (None: observing only, the position form).
        out: where to save the record (``.npz``), also when the run fails; None: not saved.

    Returns:
        the run, when it stopped safely: at its end, on Ctrl-C, on a guard or the watchdog
        (``run.stop`` says which).

    Raises:
        RealtimeError: the controller, the robot or its link failed; the error's ``run`` holds
            the partial record (saved to ``out`` first), its ``reason`` the stop's.
    """
    loop = _Loop.checked(controller, backend, duration, rate, state, safety, observer)
    if out is not None:  # checked before the robot moves: the record is written only at the end
        out = _checked_out(out)
    loop.prepare()
    try:
        loop.start(backend.connect(loop.rate))
        with _interrupts() as interrupted:
            stop = loop.drive(interrupted)
    finally:
        with contextlib.suppress(Exception):  # a robot already gone cannot be stopped twice
            backend.stop()
    finished = loop.finish(stop, backend, out)
    if stop.failed:
        where = f"saved to {finished.path}" if finished.path else "not saved (no out= given)"
        raise RealtimeError(
            f"real-time run stopped at t = {stop.time:.6g} s ({stop.reason}): {stop.message}; "
            f"the partial record of {finished.result.t.size} samples is {where}",
            stop.reason,
            finished,
        ) from loop.error
    return finished


def _check_record_size(duration: float, rate: float, capacity: int, sample_bytes: int) -> None:
    """Refuse a run whose record would not fit in memory, before anything is allocated or connected.

    The record's arrays, and the result and the file's payload made of them: about two copies, in
    at most half of the machine's memory (a robot's hour at 1 kHz is about 1.6 GiB on a 7-joint
    arm). Where the machine's memory is not known, the simulator's fixed cap.
    """
    needed = 2 * capacity * sample_bytes
    limit = MAX_RECORD_BYTES
    with contextlib.suppress(AttributeError, OSError, ValueError):  # unknown here: the fixed cap
        limit = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    if needed > limit:
        raise InvalidParameterError(
            f"duration = {duration:g} s at rate = {rate:g} Hz is {capacity} samples, about {needed / 2**30:.3g} GiB "
            f"of record; expected at most {limit / 2**30:.3g} GiB: a shorter duration (runs of that length in parts)"
        )


def _checked_out(out: object) -> Path:
    """``out`` as the path `SimulationResult.save` writes (``.npz`` appended as numpy does), checked writable."""
    if not isinstance(out, str | os.PathLike):
        raise InvalidParameterError(f"out = {out!r}; expected a path for the record (.npz) or None")
    return check_writable(npz_path(out))


@contextlib.contextmanager
def _interrupts() -> Iterator[list[bool]]:
    """A flag Ctrl-C sets instead of raising, while the loop runs (main thread only)."""
    flag: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def interrupted(signum: int, frame: Any) -> None:
        flag.append(True)

    previous = signal.signal(signal.SIGINT, interrupted)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


class _Loop:
    """One run's state: the controller, the backend, the guards, the observer, the record and the buffers."""

    def __init__(
        self,
        controller: Controller,
        backend: Backend,
        duration: float,
        rate: float,
        state: ArrayLike | float | None,
        safety: Safety,
        observer: PassivityObserver,
    ):
        self.controller, self.backend = controller, backend
        self.duration, self.rate, self.period = duration, rate, 1.0 / rate
        self.initial_state, self.safety, self.observer_settings = state, safety, observer
        robot = controller.robot
        n = robot.nv
        self.guards = safety.guards(robot, rate)
        self.observer = observer.start(self.period)
        stopping = safety.ramp_time + safety.stop_timeout
        capacity = int(math.ceil(duration * rate)) + int(math.ceil(stopping * rate)) + 4
        m = len(controller.state_names)
        state_size = m + len(controller.state_position_names)
        _check_record_size(duration, rate, capacity, Record.sample_bytes(n, state_size, m))
        self.record = Record(capacity, n, state_size, m)
        self.previous = np.zeros(n)  # the last torque written
        self.target, self.damping, self.written, self.change = (np.zeros(n) for _ in range(4))
        self.brake, self.unpaid_change = np.zeros(n), np.zeros(n)
        self.measurement = Measurement.empty(n)  # the backend's, once read
        self.error: BaseException | None = None
        self.healthy = True  # the controller still steps
        self.info: BackendInfo | None = None
        self._unpaid = False  # the last row's change was not paid for
        self._first_time = self._first_wall = math.nan
        self._first_cycle = self._last_cycle = 0
        self._lost_total = 0
        self._booked = -1  # the last sample whose row _book completed

    @classmethod
    def checked(
        cls,
        controller: object,
        backend: object,
        duration: object,
        rate: object,
        state: ArrayLike | float | None,
        safety: object,
        observer: object,
    ) -> _Loop:
        """A loop for valid arguments; each bad one refused by name."""
        if not isinstance(controller, Controller):
            raise InvalidParameterError(f"controller = {controller!r}; expected a pvfc.control.Controller")
        if not isinstance(backend, Backend):
            raise InvalidParameterError(f"backend = {backend!r}; expected a pvfc.realtime.Backend")
        safety = Safety() if safety is None else safety
        observer = PassivityObserver() if observer is None else observer
        if not isinstance(safety, Safety):
            raise InvalidParameterError(f"safety = {safety!r}; expected a pvfc.realtime.Safety or None")
        if not isinstance(observer, PassivityObserver):
            raise InvalidParameterError(
                f"observer = {observer!r}; expected a pvfc.realtime.PassivityObserver or None"
            )
        if state is not None and not controller.state_names:  # it would be dropped without a word
            raise InvalidParameterError(
                f"state = {state!r}; {type(controller).__name__} has no controller state: expected None"
            )
        seconds = finite_number("duration", duration, positive=True, unit="s")
        if seconds > MAX_DURATION:
            raise InvalidParameterError(f"duration = {seconds:g} s; expected at most {MAX_DURATION:g} s")
        hertz = finite_number("rate", rate, positive=True, unit="Hz")
        at_least_one_period(seconds, hertz)
        return cls(controller, backend, seconds, hertz, state, safety, observer)

    def start(self, info: BackendInfo) -> None:
        """Check the robot against the controller's model, and against what the controller adds itself."""
        controller = self.controller
        robot = controller.robot
        if info.joints != robot.nv:
            raise InvalidParameterError(
                f"backend {info.name} has {info.joints} joints; the controller's robot '{robot.name}' has {robot.nv}"
            )
        if info.gravity_compensated and controller.adds_gravity:
            raise InvalidParameterError(
                f"backend {info.name} compensates gravity itself, and {type(controller).__name__} adds g(q) to its "
                "torque too: the robot would get it twice; expected a controller without gravity compensation "
                "(e.g. gravity_compensation=False)"
            )
        self.info = info

    def prepare(self) -> None:
        """Reset the controller; compile (or load) the guards' and the observer's kernels now, not in the first cycles."""
        self.controller.reset(None if self.initial_state is None else np.atleast_1d(self.initial_state))
        zeros = np.zeros(self.controller.robot.nv)
        self.guards.limit(zeros, zeros, self.target)
        self.guards.violation(zeros, zeros)
        scratch = PassivityObserver(act=True).start(self.period)
        scratch.update(zeros, zeros, zeros, zeros, zeros, zeros)
        scratch.sums[0] = 1.0  # an excess, so that the passivity controller's kernel is compiled too
        scratch.passivity_torque(zeros, self.target)
        # and the controller's, before the robot is connected: with a cold cache (a fresh install)
        # each kernel compiles for about a second, and the FCI runs from the start of torque
        # control, so compiling at the first state loses commands (seen on a fresh CI machine:
        # success rate 0.06). Any state compiles them: the middle of the joints' box. What fails
        # there (a field singular at it) is left to the warm-up at the first measured state.
        lower, upper = self.controller.robot.sampling_box()
        with contextlib.suppress(Exception):
            self._warm_up(0.5 * (lower + upper), zeros)

    # ---------------------------------------------------------------- the loop
    def drive(self, interrupted: list[bool]) -> Stop:
        """The run, its ramp-down and its final sample; why it stopped."""
        collecting = gc.isenabled()
        gc.disable()
        try:
            stop = self._run(interrupted)
            if stop.reason != "backend":
                try:
                    stop = self._ramp_down(stop)
                except Exception as error:  # the runner's own, while stopping: the record is kept
                    self.error, self.healthy = error, False
                    message = f"while stopping ({stop.reason}): {type(error).__name__}: {error}"
                    stop = Stop("error", message, self._time(), stop.cycle)
            return stop
        finally:
            if collecting:
                gc.enable()

    def _run(self, interrupted: list[bool]) -> Stop:
        """Cycles until a stop; the stopping sample is read (its row taken) but nothing written for it."""
        controller, period, duration = self.controller, self.period, self.duration - 0.5 * self.period
        try:
            while True:
                measurement = self._read()
                if measurement is None:
                    return self._failed("backend")
                t = self._take(measurement, RUNNING)
                reason = self._check(measurement, t, interrupted, duration)
                if reason is not None:  # this sample's torque is the ramp-down's first
                    self._book()
                    self.record.phase[self.record.count - 1] = STOPPING
                    return Stop(reason[0], reason[1], t, self.record.count - 1)
                try:
                    if self.record.count == 1:  # compiled, then reset to start here: the first row booked so
                        self._warm_up(measurement.q, measurement.v)
                        controller.settle(measurement.q)  # nothing held: a state set by the first q is set
                        self._book()
                        if not self._waits():  # the state went stale meanwhile: hold, start at the next
                            self._write(measurement, None, 0.0, hold=True)
                            continue
                    command = self._checked(controller.step(measurement.q, measurement.v, period, t))
                except Exception as error:  # any: the robot is stopped safely, then it is raised
                    self._book()
                    self.error, self.healthy = error, False
                    self.record.phase[self.record.count - 1] = STOPPING
                    return Stop("controller", f"{type(error).__name__}: {error}", t, self.record.count - 1)
                self._write(measurement, command, 0.0)
                self._book()  # the command is out: the rest of the row
        except Exception as error:  # the runner's own: stop as safely as the robot allows
            self.error, self.healthy = error, False
            return Stop("error", f"{type(error).__name__}: {error}", self._time(), self.record.count - 1)

    def _checked(self, command: object) -> np.ndarray:
        """The controller's torque, if it is n finite numbers: anything else is the controller's failure.

        A NaN would pass every limit (each comparison with it is false) to the robot.
        """
        n = self.controller.robot.nv
        if type(command) is np.ndarray and command.shape == (n,) and math.isfinite(sum(command.tolist())):
            return command
        torque = np.asarray(command, dtype=float)  # refused below if it has another shape or type
        if torque.shape != (n,):
            raise DimensionError(
                f"{type(self.controller).__name__}.step gave a torque of shape {torque.shape}; expected ({n},)"
            )
        if not np.all(np.isfinite(torque)):
            raise NonFiniteError(
                f"{type(self.controller).__name__}.step gave the torque {torque.tolist()}; expected {n} finite numbers"
            )
        return torque

    def _waits(self) -> bool:
        return self.info is None or self.info.waits_for_first_command

    def _warm_up(self, q: np.ndarray, v: np.ndarray) -> None:
        """Two steps and settles at (q, v), then the reset: the controller's kernels compile or load now.

        Called before the robot is connected (a made-up state: `prepare`) and at its first state.
        The first cycles of a controller whose compiled kernels load lazily would otherwise lose
        commands. A robot that waits for its first command (the loopback robot, the in-process
        one) then gets the controller's; one that does not (the FCI runs from the start of torque
        control) gets the torque it holds for this stale state, and the controller starts at the
        next.
        """
        controller = self.controller
        for k in range(2):
            controller.step(q, v, self.period, k * self.period)
            controller.settle(q)
        controller.reset(self._start_state(q))

    def _start_state(self, q: np.ndarray) -> np.ndarray | None:
        """The controller state the run starts from at the measured q: the one given, or the default.

        A default state with positions (a suspended curve's parameter) starts them where the
        controller says for q ([`initial_state_positions`][pvfc.control.controller.Controller.initial_state_positions]:
        the curve point nearest the robot), as `simulate` does; its velocities stay the default's.
        """
        controller = self.controller
        if self.initial_state is not None:
            given = np.atleast_1d(np.asarray(self.initial_state, dtype=float))
            controller.check_state(q, given, "state")  # as simulate checks it: a tank beyond its capacity
            return given
        positions = len(controller.state_position_names)
        if not positions:
            return None
        controller.reset(None)
        state = np.array(controller.state, dtype=float)
        state[:positions] = controller.initial_state_positions(q)
        return state

    def _check(
        self, measurement: Measurement, t: float, interrupted: list[bool], duration: float
    ) -> tuple[str, str] | None:
        """What stops the run at this sample: Ctrl-C, a guard, the watchdog, its end; or None."""
        if interrupted:
            return "interrupted", "Ctrl-C (SIGINT)"
        guards = self.guards
        violation = guards.violation(measurement.q, measurement.v)
        if violation is not None:
            reason, _, message = violation.partition(": ")
            return reason, message
        k = self.record.count - 1
        late = bool(self.record.late[k - 1]) if k else False
        watchdog = guards.watch(late, measurement.lost_commands)
        if watchdog is not None:
            return "watchdog", watchdog.partition(": ")[2]
        if t >= duration:
            return "completed", f"the duration of {self.duration:g} s"
        return None

    def _ramp_down(self, stop: Stop) -> Stop:
        """Blend the controller's torque into the brake until the robot is at rest (`pvfc.realtime.stopping`)."""
        safety, rate = self.safety, self.rate
        graceful = stop.reason in GRACEFUL  # else a guard or a failure: to the brake at once
        ramp = max(1, round(safety.ramp_time * rate)) if graceful else 1
        longest = ramp + round(safety.stop_timeout * rate)
        measurement = self.measurement
        for j in range(1, longest + 1):
            blend = min(1.0, j / ramp)
            t = self.record.t[self.record.count - 1]
            command = None
            if self.healthy:
                try:
                    command = self._checked(
                        self.controller.step(measurement.q, measurement.v, self.period, t)
                    )
                except Exception as error:
                    self.error, self.healthy = error, False
                    stop = Stop(
                        "controller",
                        f"while stopping ({stop.reason}): {type(error).__name__}: {error}",
                        t,
                        stop.cycle,
                    )
            self._write(measurement, command, blend)
            resting = blend == 1.0 and float(np.abs(measurement.v).max()) <= safety.rest_speed
            following = self._read()
            if following is None:
                return self._failed("backend", f"while stopping ({stop.reason})")
            measurement = following
            self._take(measurement, FINAL if resting or j == longest else STOPPING)
            self._book()
            if resting:
                return Stop(stop.reason, stop.message, stop.time, stop.cycle, True)
        return stop

    def _read(self) -> Measurement | None:
        """The robot's next state, or None after a failure (kept in ``error``)."""
        try:
            measurement = self.backend.read()
        except Exception as error:  # BackendError, or anything the link raised
            self.error = error
            return None
        self.measurement = measurement
        return measurement

    def _failed(self, reason: str, context: str = "") -> Stop:
        error = self.error
        why = error.reason if isinstance(error, BackendError) else type(error).__name__
        message = f"{context + ': ' if context else ''}the robot's link failed ({why}): {error}"
        return Stop(reason, message, self._time(), max(0, self.record.count - 1))

    def _time(self) -> float:
        k = self.record.count
        return float(self.record.t[k - 1]) if k else 0.0

    # ---------------------------------------------------------------- one sample
    def _take(self, measurement: Measurement, phase: int) -> float:
        """Record the sample just read (and the last cycle's applied torque, observer, unpaid work); its time [s]."""
        record, controller = self.record, self.controller
        k = record.count
        if k == record.capacity:
            raise RealtimeError(
                f"the record is full ({k} samples); expected the robot's clock to advance", "error"
            )
        record.count = k + 1
        if k == 0:
            self._first_time, self._first_wall = measurement.time, time.perf_counter()
            self._first_cycle = self._last_cycle = measurement.cycle
            record.unpaid_work[0] = 0.0
        t = measurement.time - self._first_time
        record.t[k], record.wall_time[k] = t, time.perf_counter() - self._first_wall
        record.q[k], record.v[k] = measurement.q, measurement.v
        record.lost_commands[k], record.phase[k] = measurement.lost_commands, phase
        record.skipped_states[k] = measurement.cycle - self._last_cycle - 1 if k else 0
        self._last_cycle, self._lost_total = measurement.cycle, measurement.lost_total
        if k:
            self._account(k, measurement)
        if self.healthy:
            controller.settle(measurement.q)
        return float(t)

    def _book(self) -> None:
        """The rest of the last sample's row: the controller's state and ledger, the observer's sums.

        Off the read → write path: in a running cycle it comes after the write (``step`` changes
        neither the state nor the ledger; the next ``settle`` does), elsewhere right after the read.
        """
        record = self.record
        k = record.count - 1
        if k < 0 or k == self._booked:
            return
        self._booked = k
        if self.healthy:
            record.state[k] = self.controller.state
            ledger = self.controller.ledger
            if ledger is not None:  # record.LEDGER_ENTRIES' order
                row = record.ledger[k]
                row[0], row[1] = ledger.coupling, ledger.regulation
                row[2], row[3] = ledger.friction_compensation, ledger.gravity_compensation
        record.observed_energy[k], record.expected_energy[k] = self.observer.sums

    def _account(self, k: int, measurement: Measurement) -> None:
        """The cycle k − 1 → k: the torque the robot applied, the observer, the work no one paid for."""
        record = self.record
        applied = record.tau_applied[k - 1]
        applied[:] = measurement.applied_torque  # (a slice copy: a third of np.copyto's call)
        if np.isnan(applied[0]):  # the robot does not report it: take the torque written
            applied[:] = record.tau_written[k - 1]
        q0, q1 = record.q[k - 1], record.q[k]
        self.observer.update(q0, q1, record.v[k - 1], record.v[k], applied, record.tau_paid[k - 1])
        unpaid = record.unpaid_work[k - 1]
        if self._unpaid:  # the work of what the guards or the brake changed, paid by no one
            unpaid += float(self.unpaid_change @ (q1 - q0))
        record.unpaid_work[k] = unpaid

    def _write(
        self, measurement: Measurement, command: np.ndarray | None, blend: float, hold: bool = False
    ) -> None:
        """Blend, damp, limit, pay and write the torque for the sample just taken; the rest of its row.

        ``command`` None: the brake alone, or with ``hold`` the torque the robot holds.
        """
        record, controller = self.record, self.controller
        k = record.count - 1
        target = self.target
        held = measurement.applied_torque
        # the rate limit's reference: the torque the robot holds, as it reports it (after a lost
        # command, the one before), as libfranka's own limiter takes tau_J_d; else the last written
        reference = self.previous if np.isnan(held[0]) else held
        if hold:
            target[:] = reference
        elif command is None:
            self._brake(measurement)
            np.copyto(target, self.brake)
        elif blend > 0.0:
            self._brake(measurement)
            np.multiply(command, 1.0 - blend, out=target)
            target += blend * self.brake
        else:
            target[:] = command
        record.passivity_damping[k] = self.observer.passivity_torque(measurement.v, self.damping)
        target += self.damping
        flags = self.guards.limit(target, reference, self.written)
        written = self.written
        paid = record.tau_paid[k]
        np.subtract(written, self.damping, out=paid)  # what the controller's ledger pays for
        self._unpaid = False
        if command is None:  # the brake alone: no controller accounts for any of it
            np.copyto(self.unpaid_change, paid)
            paid.fill(0.0)
            self._unpaid = True
        elif flags or blend > 0.0:
            np.subtract(paid, command, out=self.change)
            if not controller.amend(self.change):
                np.copyto(self.unpaid_change, self.change)
                np.copyto(paid, command)
                self._unpaid = True
        self.backend.write(written)
        record.latency[k] = time.perf_counter() - self._first_wall - record.wall_time[k]
        record.late[k] = record.latency[k] > self.guards.deadline
        record.guard[k] = flags
        record.tau_written[k] = written
        if command is not None:
            record.tau_commanded[k] = command
            record.state_torque[k] = controller.last_state_torque
        self.previous[:] = written

    def _brake(self, measurement: Measurement) -> None:
        info = self.info
        gravity = self.controller.robot.gravity_does_work and not (
            info is not None and info.gravity_compensated
        )
        brake_torque(
            self.controller.robot,
            measurement.q,
            measurement.v,
            self.safety.stop_time_constant,
            gravity,
            self.brake,
        )

    # ---------------------------------------------------------------- afterwards
    def finish(self, stop: Stop, backend: Backend, out: str | Path | None) -> RealtimeRun:
        """The record as a result, its summary and ``meta``, saved to ``out`` when given."""
        record = self.record
        info = self.info
        with contextlib.suppress(Exception):  # a row the loop's own failure left unbooked
            self._book()
        meta: dict[str, Any] = {
            "run": "realtime",
            "mode": "realtime",
            "rate": self.rate,
            "duration": self.duration,
            "stop": stop.describe(),
            "backend": {**backend.describe(), "name": None if info is None else info.name},
            "safety": self.safety.describe(),
            "observer": self.observer_settings.describe(),
            "unmeasured": ["tau_e", "external_work", "friction_work"],
            **self.controller.describe(),
        }
        level = getattr(self.controller, "energy", None)  # PVFC's Ē [J], the level k̄ stays under
        if isinstance(level, int | float):
            meta["energy"] = float(level)
        meta["summary"] = self._summary(stop)
        gravity_compensated = bool(info is not None and info.gravity_compensated)
        if record.count == 0:
            raise RealtimeError(
                f"no state was read from the robot: {stop.message}", stop.reason
            ) from self.error
        result = record.result(self.controller, gravity_compensated, meta)
        extras = record.extras()
        path = None if out is None else result.save(out, extras)
        return RealtimeRun(result, stop, path, extras)

    def _summary(self, stop: Stop) -> dict[str, Any]:
        record = self.record
        k = record.count
        running = record.phase[:k] == RUNNING
        latency = record.latency[:k][running & np.isfinite(record.latency[:k])]
        cycles = max(1, self._last_cycle - self._first_cycle)
        percentiles = np.percentile(latency, [50, 99, 99.9]) * 1e6 if latency.size else [math.nan] * 3
        success = 1.0 - self._lost_total / cycles
        return {
            "samples": int(k),
            "robot_cycles": int(cycles),
            "latency_p50_us": float(percentiles[0]),
            "latency_p99_us": float(percentiles[1]),
            "latency_p999_us": float(percentiles[2]),
            "latency_max_us": float(latency.max() * 1e6) if latency.size else math.nan,
            "late_cycles": int(record.late[:k].sum()),
            "lost_commands": int(self._lost_total),
            "skipped_states": int(record.skipped_states[:k].sum()),
            "success_rate": float(success),
            "many_packets_lost": bool(success < FRANKA_SUCCESS_RATE),
            "clipped_cycles": int(np.count_nonzero(record.guard[:k] & 1)),
            "rate_limited_cycles": int(np.count_nonzero(record.guard[:k] & 2)),
            "observed_energy": self.observer.observed,
            "expected_energy": self.observer.expected,
            "observer_excess": self.observer.excess,
            "unpaid_work": float(record.unpaid_work[k - 1]) if k else 0.0,
            "at_rest": stop.at_rest,
        }
