"""The closed loop: a [`Controller`][pvfc.Controller] driving a [`Plant`][pvfc.simulation.Plant].

Two modes:

- ``"adaptive"``: the controller acts continuously; scipy's DOP853 integrates the robot, the
  controller state (PVFC's flywheel) and the work integrals together, broken at every event (force windows, outages, gain switches) so
  each switch is exact. For checking the theory: the energy balance holds to ~1e-9 relative.
- ``"sampled"``: the controller runs at a fixed rate through its stateful ``step`` (as on
  hardware), its torque held between samples (zero-order hold), the plant stepped by
  [`Plant.step`][pvfc.simulation.plant.Plant.step] (Pinocchio: classic RK4) with ``plant_substeps``
  steps per sample.

Work integrals recorded along every run (each ∫ ... dt, [J]):

- ``external_work`` = ∫τ_eᵀq̇, the environment's supply (Theorem 1: ``k̄(t) − k̄(0)`` equals it
  for PVFC on an exact, frictionless plant);
- ``friction_work`` = ∫τ_frictionᵀq̇ ≤ 0, the plant's friction;
- ``control_work`` = ∫(τᵀq̇ + τ_stateᵀẋ_state − g_plantᵀq̇), what the controller (with gravity) put into
  the augmented system: zero for the coupling law; regulation, friction compensation, gravity
  mismatch, saturation and sampling show up here. So ``k̄(t) − k̄(0) = external + friction + control``
  up to integration error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from ..arguments import at_least_one_period, finite_number, positive_integer
from ..control.controller import Controller
from ..errors import DimensionError, IntegrationError, InvalidParameterError, NonFiniteError
from ..time_limit import current_deadline
from . import sampling
from .disturbances import ForceWindow, Outage
from .energy_report import run_energy_report
from .plant import ContinuousPlant, PinocchioPlant, Plant
from .result import SimulationResult, judged
from .sampling import Schedule, bar_label, control_work, progress_bar, schedule

__all__ = ["MAX_CONTROL_STEPS", "MAX_RECORD_BYTES", "MODES", "simulate"]

MODES = ("adaptive", "sampled")
_SEGMENT_LENGTH = 1.0  # [s] adaptive integration is also cut here, to report progress
#: the most memory a run's record may take while it is made [bytes] (and at most half the machine's):
#: a longer run is refused before anything is allocated, naming its duration, rate and size
MAX_RECORD_BYTES = 4 * 2**30
#: the most controller steps a sampled run may take: beyond it (hours of computing at tens of µs a
#: step) a run would not end in any useful time, and is refused rather than left to hang
MAX_CONTROL_STEPS = 10**9


class _Samples(NamedTuple):
    """The loop's record at the output samples (time-major)."""

    t: np.ndarray
    q: np.ndarray  # (N, n)
    v: np.ndarray  # (N, n)
    state: np.ndarray  # (N, p + m) the controller state: positions, then velocities
    tau: np.ndarray  # (N, n)
    state_torque: np.ndarray  # (N, m)
    works: np.ndarray  # (N, 3): external, friction, control


def simulate(
    controller: Controller,
    q0: ArrayLike,
    v0: ArrayLike,
    duration: float,
    *,
    flywheel_velocity: float | ArrayLike | None = None,
    plant: Plant | None = None,
    forces: Sequence[ForceWindow] = (),
    outages: Sequence[Outage] = (),
    mode: str = "adaptive",
    control_rate: float = 1000.0,
    output_rate: float = 100.0,
    rtol: float = 1e-11,
    atol: float = 1e-11,
    plant_substeps: int = 1,
    progress: bool | None = None,
    meta: dict[str, Any] | None = None,
) -> SimulationResult:
    """Run the closed loop from (q0, q̇0, the controller state) for ``duration`` seconds.

    Args:
        controller: any [`Controller`][pvfc.Controller] (PVFC, DCCL, law (20), your own).
        q0: initial joint positions [rad or m].
        v0: initial joint velocities [rad/s or m/s].
        duration: simulated time [s].
        flywheel_velocity: the controller state's initial velocity: PVFC's flywheel [rad/s]
            (ignored by controllers without a state); one per state coordinate
            ([`SuspendedPVFC`][pvfc.SuspendedPVFC]: the curve parameter's, then the flywheel's), or a
            number: the flywheel's, the other coordinates at rest. A state with positions starts
            them where
            [`Controller.initial_state_positions`][pvfc.control.controller.Controller.initial_state_positions]
            says. None (the default): the controller's own start,
            [`Controller.start_state`][pvfc.control.controller.Controller.start_state] (PVFC's flywheel at
            rest; a tank controller's tank at its ``tank`` level, which a 0 here would empty).
        plant: the robot driven (default: a [`PinocchioPlant`][pvfc.simulation.PinocchioPlant] of the
            controller's own model, frictionless, unlimited).
        forces: external force windows (and pushes).
        outages: intervals with the controller's torques cut.
        mode: ``"adaptive"`` (needs a [`ContinuousPlant`][pvfc.simulation.ContinuousPlant]) or ``"sampled"``.
        control_rate: sampled mode's controller rate [Hz].
        output_rate: recording rate [Hz] (sampled mode: rounded to a divisor of control_rate).
        rtol: adaptive mode's relative integrator tolerance.
        atol: adaptive mode's absolute integrator tolerance.
        plant_substeps: sampled mode's plant steps per control period.
        progress: show a progress bar; None (the default) shows it only on a terminal, and only for
            runs longer than a second.
        meta: extra entries for ``result.meta``.
    """
    plant = plant or PinocchioPlant(controller.robot)
    run = _checked(
        controller, plant, q0, v0, duration, flywheel_velocity, forces, mode, control_rate, output_rate,
        rtol, atol, plant_substeps,
    )  # fmt: skip
    loop = _Loop(controller, plant, list(forces), list(outages))
    with progress_bar(run.duration, bar_label(controller, mode, meta), progress) as bar:
        if mode == "adaptive":
            samples = loop.run_adaptive(
                run.q0, run.v0, run.state0, run.duration, run.output_rate, run.rtol, run.atol, bar
            )
        else:
            samples = loop.run_sampled(
                run.q0, run.v0, run.state0, run.duration, run.control_rate, run.output_rate,
                run.plant_substeps, bar,
            )  # fmt: skip
    info = {**_info(controller, plant, mode, run), **(meta or {})}
    # what the run is judged against (Ē of eq. 34, a contour) is declared beside the controller,
    # optional: the loop itself never asks for it
    result = judged(loop.result(samples, info), target_energy=controller.energy, contour=controller.contour)
    ledger = controller.ledger
    if mode == "sampled" and ledger is not None:
        result.meta["energy_report"] = run_energy_report(result, ledger, plant)
    return result


def _info(controller: Controller, plant: Plant, mode: str, run: _Run) -> dict[str, Any]:
    """How the run was made, for ``result.meta``: the controller's settings, the mode, robots and rates."""
    info: dict[str, Any] = {
        **controller.describe(),
        "mode": mode,
        "robot": controller.robot.name,
        "plant": plant.robot.name,
        "duration": run.duration,
        "output_rate": run.output_rate,
    }
    if mode == "sampled":
        info.update(control_rate=run.control_rate, plant_substeps=run.plant_substeps)
    else:
        info.update(rtol=run.rtol, atol=run.atol)
    return info


class _Run(NamedTuple):
    """A run's arguments, checked."""

    q0: np.ndarray
    v0: np.ndarray
    state0: np.ndarray
    duration: float
    output_rate: float
    control_rate: float
    plant_substeps: int
    rtol: float
    atol: float


def _checked(
    controller: Controller,
    plant: Plant,
    q0: ArrayLike,
    v0: ArrayLike,
    duration: float,
    flywheel_velocity: float | ArrayLike | None,
    forces: Sequence[ForceWindow],
    mode: str,
    control_rate: float,
    output_rate: float,
    rtol: float,
    atol: float,
    plant_substeps: int,
) -> _Run:
    """[`simulate`][pvfc.simulation.simulate]'s arguments checked, in the order it has always checked them."""
    robot = controller.robot
    if plant.robot.nv != robot.nv:
        raise DimensionError(
            f"plant '{plant.robot.name}' has {plant.robot.nv} joints; the controller's model has {robot.nv}"
        )
    q0 = robot.check_vector(q0, "q0")
    v0 = robot.check_vector(v0, "v0")
    size = len(controller.state_position_names) + len(controller.state_names)
    if flywheel_velocity is None:  # the controller's own start: PVFC's flywheel at rest, a tank at its level
        state0 = np.asarray(controller.start_state(q0), dtype=float).reshape(-1)
        if state0.shape != (size,):
            raise DimensionError(
                f"{type(controller).__name__}.start_state(q0) gave {state0.size} numbers; expected {size} "
                f"(positions {controller.state_position_names}, velocities {controller.state_names})"
            )
        controller.check_state(q0, state0, f"{type(controller).__name__}.start_state(q0)")
    else:
        state0 = np.concatenate(
            [
                controller.initial_state_positions(q0),
                _initial_state(flywheel_velocity, controller.state_names),
            ]
        )
        controller.check_state(q0, state0, f"flywheel_velocity (the state {controller.state_names})")
    duration = finite_number("duration", duration, positive=True, unit="s")
    output_rate = finite_number("output_rate", output_rate, positive=True, unit="Hz")
    if mode not in MODES:
        raise InvalidParameterError(f"mode = {mode!r}; expected one of {MODES}")
    if mode == "sampled":
        control_rate = finite_number("control_rate", control_rate, positive=True, unit="Hz")
        plant_substeps = positive_integer("plant_substeps", plant_substeps)
        at_least_one_period(duration, control_rate)
    else:
        rtol = finite_number("rtol", rtol, positive=True)
        atol = finite_number("atol", atol, positive=True)
    if mode == "adaptive" and not isinstance(plant, ContinuousPlant):
        raise InvalidParameterError(
            f"{type(plant).__name__} steps itself at a fixed rate: use mode='sampled'"
        )
    _check_record_size(controller, mode, duration, output_rate, control_rate)
    for window in forces:
        window.check(robot.nv)
    if forces and plant.delays_torque:
        raise InvalidParameterError(
            f"force windows on a {type(plant).__name__} are not supported: its actuators would delay and lag the "
            "environment's torque as if it were the controller's"
        )
    return _Run(q0, v0, state0, duration, output_rate, control_rate, plant_substeps, rtol, atol)


def _check_record_size(
    controller: Controller, mode: str, duration: float, output_rate: float, control_rate: float
) -> None:
    """Refuse a run whose record would not fit in memory, or a sampled run of more than `MAX_CONTROL_STEPS`.

    Checked before the run starts: the record is made as it runs.

    The record holds, per sample, t, q, q̇, τ, τ_e (n each), the controller state and its torque,
    three works, k̄, β and the contour's two; while it is made the adaptive mode keeps it about four
    times over (the integrator's output, the stacked arrays, the result) and the sampled mode one
    Python row per sample (about 1 kB besides the numbers). The adaptive mode also keeps its
    segments' ends (one per `_SEGMENT_LENGTH`).
    """
    n, m, p = controller.robot.nv, len(controller.state_names), len(controller.state_position_names)
    numbers = 1 + 4 * n + p + 2 * m + 3 + 2 + 2
    if mode == "sampled":
        steps = duration * control_rate  # a float, inf past 1.8e308: compared before it is rounded
        if steps > MAX_CONTROL_STEPS:
            raise InvalidParameterError(
                f"duration = {duration:g} s at control_rate = {control_rate:g} Hz is {steps:.3g} "
                f"controller steps; expected at most {MAX_CONTROL_STEPS:.3g}: a shorter duration or a "
                "lower control_rate"
            )
        every = max(1, round(min(control_rate / output_rate, 2.0 * steps + 1.0)))
        samples: float = round(steps) // every + 2
        needed: float = samples * (8 * numbers * 2 + 1000)
        rate = f"output_rate = {output_rate:g} Hz (control_rate = {control_rate:g} Hz: one sample in {every})"
    else:
        samples = duration * output_rate + 1.0  # a float: it may be beyond any int's use
        needed = samples * 8 * numbers * 4 + 100.0 * (duration / _SEGMENT_LENGTH + 1.0)
        rate = f"output_rate = {output_rate:g} Hz"
    limit = MAX_RECORD_BYTES
    try:
        limit = min(limit, os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2)
    except (AttributeError, OSError, ValueError):  # not on this platform: the fixed cap alone
        pass
    if needed > limit:
        segments = (
            f" and {math.ceil(duration / _SEGMENT_LENGTH):.3g} integration segments of {_SEGMENT_LENGTH:g} s"
            if mode == "adaptive"
            else ""
        )
        raise InvalidParameterError(
            f"duration = {duration:g} s at {rate} is {float(samples):.3g} recorded samples{segments}, about "
            f"{needed / 2**30:.3g} GiB of memory; expected at most {limit / 2**30:.3g} GiB: a shorter "
            "duration or a lower output_rate"
        )


def _initial_state(velocity: float | ArrayLike, names: tuple[str, ...]) -> np.ndarray:
    """The controller state's initial velocity, one per state coordinate.

    A number is the flywheel's where the state has one (its other coordinates start at rest), else
    every coordinate's.
    """
    size = len(names)
    try:
        given = np.asarray(velocity, dtype=float)
        if given.ndim == 0 and size > 1 and "flywheel" in names:
            state = np.zeros(size)
            state[names.index("flywheel")] = float(given)
        else:
            state = np.broadcast_to(given, (size,)).copy()
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"flywheel_velocity = {velocity!r}; expected a number or {size} (one per controller state {names})"
        ) from None
    if not np.all(np.isfinite(state)):
        raise NonFiniteError(f"flywheel_velocity = {velocity!r}; expected finite values [rad/s]")
    return state


def _clamp(t: float, start: float, end: float) -> float:
    """T moved just inside (start, end), so modes switching at the ends are seen on the right side."""
    tiny = 1e-12 * max(1.0, abs(end))
    return min(max(t, start + tiny), end - tiny)


def _merged(ranges: Any) -> list[tuple[int, int]]:
    """Closed integer ranges (lo, hi), sorted and merged where they overlap; empty ones dropped."""
    merged: list[tuple[int, int]] = []
    for lo, hi in sorted(r for r in ranges if r[0] <= r[1]):
        if merged and lo <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _pieces(start: float, end: float, edges: list[float]) -> list[tuple[float, float]]:
    """[start, end] cut at the edges strictly inside it."""
    cuts = [start, *(e for e in edges if start < e < end), end]
    return list(zip(cuts[:-1], cuts[1:], strict=True))


class _Loop:
    """The closed loop's pieces, shared by both integration modes; it talks to a Controller and a Plant only."""

    def __init__(
        self, controller: Controller, plant: Plant, forces: list[ForceWindow], outages: list[Outage]
    ):
        self.controller = controller
        self.plant = plant
        self.forces = forces
        self.outages = outages
        self.n = controller.robot.nv
        self.m = len(controller.state_names)
        self.p = len(controller.state_position_names)  # the state's leading coordinates with a position
        self.state_inertia = np.asarray(controller.state_inertia, dtype=float)
        self.plant_gravity = plant.robot.gravity_does_work
        self._zero_torque = np.zeros(self.n)
        self._zero_state = np.zeros(self.m)

    # ---- the pieces at one instant
    def external(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau_e = np.zeros(self.n)
        for window in self.forces:
            if window.active(t):
                tau_e += window.torque_at(q, v)
        return tau_e

    def powered(self, t: float) -> bool:
        return not any(outage.active(t) for outage in self.outages)

    def event_times(self, duration: float) -> list[float]:
        times = {0.0, duration}
        for window in self.forces:
            times.update((window.start, window.end))
        for outage in self.outages:
            times.update((outage.start, outage.end))
        times.update(self.controller.switch_times)
        times.update(np.arange(_SEGMENT_LENGTH, duration, _SEGMENT_LENGTH).tolist())
        return sorted(t for t in times if 0.0 <= t <= duration)

    # ---- adaptive mode
    def run_adaptive(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        state0: np.ndarray,
        duration: float,
        output_rate: float,
        rtol: float,
        atol: float,
        bar: tqdm,
    ) -> _Samples:
        from scipy.integrate import solve_ivp  # not at import time: `import pvfc` stays light

        n, m, p = self.n, self.m, self.p
        r = p + m  # the state vector's size: positions, then velocities
        plant = self.plant
        assert isinstance(plant, ContinuousPlant)  # simulate() checked
        controller, inertia = self.controller, self.state_inertia
        t_out = np.linspace(0.0, duration, int(round(duration * output_rate)) + 1)
        y = np.concatenate([q0, v0, state0, [0.0, 0.0, 0.0]])  # q, q̇, controller state, work integrals
        times = self.event_times(duration)
        deadline = current_deadline()  # read once: the right-hand side only compares the clock with it
        ts, ys = [], []
        for start, end in zip(times[:-1], times[1:], strict=True):
            middle = 0.5 * (start + end)
            pushing = [window for window in self.forces if window.active(middle)]
            powered = self.powered(middle)

            def rhs(
                t: float,
                y: np.ndarray,
                start: float = start,
                end: float = end,
                pushing: list[ForceWindow] = pushing,
                powered: bool = powered,
            ) -> np.ndarray:
                if deadline is not None:
                    deadline.check(f"at t = {t:.6g} s of a {duration:g} s adaptive run")
                q, v, state = y[:n], y[n : 2 * n], y[2 * n : 2 * n + r]
                velocity = state[p:]
                tau_e = sum((window.torque_at(q, v) for window in pushing), self._zero_torque)
                if powered:
                    action = controller.action(q, v, state, _clamp(t, start, end))
                    tau, state_torque = plant.saturate(action.torque), action.state_torque
                else:
                    tau, state_torque = self._zero_torque, self._zero_state
                a, tau_friction, gravity_power = plant.dynamics(q, v, tau + tau_e)
                dy = np.empty_like(y)
                dy[:n] = v
                dy[n : 2 * n] = a
                # the state's positions move with the controller: an outage stops them, as in sampled mode
                dy[2 * n : 2 * n + p] = velocity[:p] if powered else 0.0
                dy[2 * n + p : 2 * n + r] = state_torque / inertia
                dy[2 * n + r] = tau_e @ v
                dy[2 * n + r + 1] = tau_friction @ v
                dy[2 * n + r + 2] = tau @ v + state_torque @ velocity - gravity_power
                return dy

            inside = t_out[(t_out >= start) & (t_out < end)]
            t_eval = np.append(
                inside, end
            )  # the segment's end carries the state on; recorded only at the run's end
            solution = solve_ivp(rhs, (start, end), y, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
            if not solution.success:
                raise IntegrationError(f"integration failed on [{start}, {end}] s: {solution.message}")
            keep = solution.t.size if end == duration else solution.t.size - 1
            ts.append(solution.t[:keep])
            ys.append(solution.y.T[:keep])
            y = solution.y[:, -1]
            bar.update(end - start)
        t = np.concatenate(ts)
        Y = np.concatenate(ys)
        q, v, state = Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n : 2 * n + r]
        applied = [self._applied_action(q[k], v[k], state[k], t[k], times) for k in range(t.size)]
        tau = np.array([torque for torque, _ in applied])
        state_torque = np.array([torque for _, torque in applied]).reshape(t.size, m)
        return _Samples(t, q, v, state, tau, state_torque, Y[:, 2 * n + r :])

    def _applied_action(
        self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float, times: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        index = max(0, min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2))
        start, end = times[index], times[index + 1]
        if not self.powered(0.5 * (start + end)):
            return self._zero_torque, self._zero_state
        action = self.controller.action(q, v, state, _clamp(t, start, end))
        return self.plant.saturate(action.torque), action.state_torque

    # ---- sampled mode
    def run_sampled(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        state0: np.ndarray,
        duration: float,
        control_rate: float,
        output_rate: float,
        substeps: int,
        bar: tqdm,
    ) -> _Samples:
        """The controller's fixed-rate ``step`` every 1/control_rate, its torque held over the period."""
        clock = schedule(duration, control_rate, output_rate)
        self.controller.reset(state0)
        self.plant.reset()
        run = _SampledRun(self, q0.copy(), v0.copy(), clock, substeps, self._touched(clock, duration))
        sampling.run_periods(run, clock, bar)  # looked up here: one core, which a test can mark
        return self._stacked(run.rows)

    def _touched(self, clock: Schedule, duration: float) -> list[tuple[int, int]]:
        """The periods k a force window touches, as ranges found once: the others skip the window logic.

        Ranges, not a set of every k: a set would grow with a long window.
        """
        rate, steps = clock.control_rate, clock.steps
        return _merged(
            (max(0, int(window.start * rate) - 1), min(steps, int(min(window.end, duration) * rate) + 1))
            for window in self.forces
            if window.start <= duration
        )

    def _final_action(
        self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float, powered: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The torques at the run's last sample, recorded without advancing the controller."""
        if not powered:
            return self._zero_torque, self._zero_state
        action = self.controller.action(q, v, state, t)
        return self.plant.saturate(action.torque), action.state_torque

    def _pushed_period(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        t: float,
        dt: float,
        substeps: int,
        edges: list[float],
        works: tuple[float, float, float],
    ) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
        """One period a force window touches, cut at the windows' edges: q, q̇ at its end and the works.

        ``works`` (external, friction, the held torque's Σ τᵀΔq) are the running totals, added to
        piece by piece as the loop always has (the same sums, in the same order).
        """
        external_work, friction_work, mechanical_work = works
        for start, end in _pieces(t, t + dt, edges):
            tau_e = self.external(0.5 * (start + end), q, v)  # held over the piece, like the torque
            pieces = max(1, int(round(substeps * (end - start) / dt)))
            q_next, v, friction_piece, _ = self.plant.step(q, v, tau + tau_e, end - start, pieces)
            dq = q_next - q
            external_work += float(tau_e @ dq)
            friction_work += friction_piece
            mechanical_work += float(tau @ dq)
            q = q_next
        return q, v, (external_work, friction_work, mechanical_work)

    def _stacked(self, record: list[tuple[Any, ...]]) -> _Samples:
        """The sampled loop's record, one row per sample, as time-major arrays."""
        columns = [np.array(column) for column in zip(*record, strict=True)]
        t_out, qs, vs, states, taus, state_torques, works = columns
        count = t_out.size
        return _Samples(
            t_out,
            qs,
            vs,
            states.reshape(count, self.p + self.m),
            taus,
            state_torques.reshape(count, self.m),
            works,
        )

    # ---- the record
    def result(self, samples: _Samples, info: dict[str, Any]) -> SimulationResult:
        t, q, v = samples.t, samples.q, samples.v
        controller, plant = self.controller, self.plant
        energy = np.array([plant.kinetic_energy(q[k], v[k]) for k in range(t.size)])
        positions, velocities = samples.state[:, : self.p], samples.state[:, self.p :]
        if self.m:
            energy = energy + 0.5 * (velocities**2) @ self.state_inertia
        names = controller.state_names
        return SimulationResult(
            t=t,
            q=q,
            v=v,
            tau=samples.tau,
            tau_e=np.array([self.external(_clamp(tk, tk, tk + 1e-9), q[k], v[k]) for k, tk in enumerate(t)]),
            energy=energy,
            external_work=samples.works[:, 0],
            friction_work=samples.works[:, 1],
            control_work=samples.works[:, 2],
            beta=np.full(t.size, np.nan),  # judged() fills it in, with the contour's figures
            state_velocity={name: velocities[:, i] for i, name in enumerate(names)},
            state_position={name: positions[:, i] for i, name in enumerate(controller.state_position_names)},
            state_torque={name: samples.state_torque[:, i] for i, name in enumerate(names)},
            meta=info,
        )


class _SampledRun:
    """One sampled run's state between the steps of `pvfc.simulation.sampling.run_periods`.

    Plain floats for the works: this is the hot path. ``mechanical_work`` is the control work's
    Σ τᵀΔq; its other two terms, the state's energy change and minus the plant's potential energy
    change, are sums of differences that telescope: they are taken at the recorded samples only.
    """

    __slots__ = (
        "controller", "dt", "edges", "external_work", "friction_work", "loop", "mechanical_work", "plant",
        "potential0", "q", "rows", "state", "state_torque", "stored0", "substeps", "tau",
        "v", "window", "windows",
    )  # fmt: skip

    def __init__(
        self,
        loop: _Loop,
        q: np.ndarray,
        v: np.ndarray,
        clock: Schedule,
        substeps: int,
        touched: list[tuple[int, int]],
    ):
        self.loop, self.controller, self.plant = loop, loop.controller, loop.plant
        self.q, self.v, self.dt, self.substeps = q, v, 1.0 / clock.control_rate, substeps
        self.external_work = self.friction_work = self.mechanical_work = 0.0
        self.potential0 = self.plant.potential_energy(q) if loop.plant_gravity else None
        self.stored0 = self.controller.state_energy(self.controller.state)
        self.edges = sorted({edge for window in loop.forces for edge in (window.start, window.end)})
        # the periods force windows touch, as ranges: the first not yet left behind, and the rest
        self.windows: Iterator[tuple[float, float]] = iter(touched)
        self.window = next(self.windows, _NO_WINDOW)
        self.tau, self.state, self.state_torque = loop._zero_torque, self.controller.state, loop._zero_state
        self.rows: list[tuple[Any, ...]] = []

    def hold(self, k: int, t: float, recorded: bool) -> None:
        """Settle the held torque's work at the measured q (PVFC: the flywheel pays it), hold the next torque."""
        controller, plant, dt = self.controller, self.plant, self.dt
        q_measured, v_measured = plant.measure(self.q, self.v, dt)  # the controller sees only what is sensed
        controller.settle(q_measured)
        if recorded:
            self.state = controller.state
        outages = self.loop.outages
        if not outages or self.loop.powered(t + 0.5 * dt):
            self.tau = plant.saturate(controller.step(q_measured, v_measured, dt, t))
            if recorded:  # asked only for the record: it is the hot path
                self.state_torque = controller.last_state_torque
        else:
            self.tau = self.loop._zero_torque
            self.state_torque = self.loop._zero_state

    def final(self, t: float) -> None:
        """The last sample: settled, its torque recorded without advancing the controller."""
        controller, loop = self.controller, self.loop
        q_measured, v_measured = self.plant.measure(self.q, self.v, self.dt)
        controller.settle(q_measured)
        self.state = controller.state
        powered = not loop.outages or loop.powered(t + 0.5 * self.dt)
        self.tau, self.state_torque = loop._final_action(q_measured, v_measured, self.state, t, powered)

    def record(self, t: float) -> None:
        potential = None if self.potential0 is None else self.plant.potential_energy(self.q)
        stored = self.controller.state_energy(self.state)
        work = control_work(self.mechanical_work, stored, self.stored0, potential, self.potential0)
        works = (self.external_work, self.friction_work, work)
        self.rows.append((t, self.q, self.v, self.state, self.tau, self.state_torque, works))

    def advance(self, k: int, t: float) -> None:
        """The plant over period k; the held torque is constant over it, so its work is exactly τᵀ(q_{k+1} − q_k)."""
        if k >= self.window[0]:  # a force window may touch period k: the ranges left behind dropped first
            while k > self.window[1]:
                self.window = next(self.windows, _NO_WINDOW)
            if k >= self.window[0]:
                works = (self.external_work, self.friction_work, self.mechanical_work)
                self.q, self.v, works = self.loop._pushed_period(
                    self.q, self.v, self.tau, t, self.dt, self.substeps, self.edges, works
                )
                self.external_work, self.friction_work, self.mechanical_work = works
                return
        q, tau = self.q, self.tau
        q_next, self.v, friction_piece, actuator_work = self.plant.step(
            q, self.v, tau, self.dt, self.substeps
        )
        self.friction_work += friction_piece
        self.mechanical_work += float(tau @ (q_next - q)) if actuator_work is None else actuator_work
        self.q = q_next


#: past the last force window's periods
_NO_WINDOW = (math.inf, math.inf)
