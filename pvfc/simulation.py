"""Closed-loop simulation on Pinocchio's forward dynamics (ABA), with the flywheel as controller state.

Two modes:

- ``"adaptive"``: the controller acts continuously; scipy's DOP853 integrates robot, flywheel and
  the work integrals together, broken at every event (force windows, outages, gain switches) so
  each switch is exact. For checking the theory: the energy balance holds to ~1e-9 relative.
- ``"sampled"``: the controller runs at a fixed rate through its stateful ``step`` (as on
  hardware), its torque held between samples (zero-order hold), the plant integrated by classic
  RK4 with ``plant_substeps`` steps per sample.

Work integrals recorded along every run (each ∫ ... dt, [J]):

- ``external_work`` = ∫τ_eᵀq̇, the environment's supply (Theorem 1: ``k̄(t) − k̄(0)`` equals it
  for PVFC on an exact, frictionless plant);
- ``friction_work`` = ∫τ_frictionᵀq̇ ≤ 0, the plant's friction;
- ``control_work`` = ∫(τᵀq̇ + τ_F ẋ_F − g_plantᵀq̇), what the controller (with gravity) put into
  the augmented system: zero for the coupling law; regulation, friction compensation, gravity
  mismatch, saturation and sampling show up here. So ``k̄(t) − k̄(0) = external + friction + control``
  up to integration error.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from tqdm import tqdm

from .disturbances import ForceWindow, Outage, Plant
from .energy_report import energy_report

__all__ = ["UNITS", "SimulationResult", "simulate"]

#: Units of the recorded arrays.
UNITS = {
    "t": "s",
    "q": "rad (m for prismatic joints)",
    "v": "rad/s (m/s)",
    "flywheel_velocity": "rad/s",
    "tau": "N·m (N)",
    "flywheel_torque": "N·m",
    "tau_e": "N·m (N)",
    "energy": "J",
    "external_work": "J",
    "friction_work": "J",
    "control_work": "J",
    "beta": "1",
    "contour_error": "rad",
    "contouring_speed": "rad/s",
}

_CORE = ("t", "q", "v", "flywheel_velocity", "tau", "flywheel_torque", "tau_e", "energy")
_WORK = ("external_work", "friction_work", "control_work")
_SEGMENT_LENGTH = 1.0  # [s] adaptive integration is also cut here, to report progress


@dataclass
class SimulationResult:
    """A recorded run; arrays are time-major (``q`` has shape ``(len(t), n)``), units in :data:`UNITS`.

    Attributes:
        t, q, v, flywheel_velocity: the state at the output samples.
        tau: torque applied to the robot (after outages and saturation); flywheel_torque: τ̄[-1].
        tau_e: external torque.
        energy: augmented kinetic energy k̄ = ½q̇ᵀM_plant q̇ + ½M_F ẋ_F², eq. (8).
        external_work, friction_work, control_work: the work integrals (module docstring).
        beta: |β| = √(k̄/Ē), eq. (34) (NaN for controllers without Ē).
        contour_error, contouring_speed: for fields that define them (else None).
        meta: how the run was made (mode, rates, controller, scenario parameters).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    flywheel_velocity: np.ndarray
    tau: np.ndarray
    flywheel_torque: np.ndarray
    tau_e: np.ndarray
    energy: np.ndarray
    external_work: np.ndarray
    friction_work: np.ndarray
    control_work: np.ndarray
    beta: np.ndarray
    contour_error: np.ndarray | None = None
    contouring_speed: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    @property
    def balance_residual(self) -> np.ndarray:
        """k̄(t) − k̄(0) − ∫τ_eᵀq̇ − ∫τ_frictionᵀq̇ [J]: the energy the controller and discretization made."""
        return self.energy - self.energy[0] - self.external_work - self.friction_work

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded arrays by name (those that exist)."""
        names = _CORE + _WORK + ("beta", "contour_error", "contouring_speed")
        return {name: getattr(self, name) for name in names if getattr(self, name) is not None}

    def save(self, path: str | Path, extras: dict[str, np.ndarray] | None = None) -> Path:
        """Write the arrays to ``path`` (.npz) under their names, with ``meta`` and ``units`` as JSON.

        ``extras`` adds further named arrays (e.g. a comparison run's, prefixed by its label).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload: dict = {
            **self.arrays(),
            **(extras or {}),
            "meta": json.dumps(self.meta),
            "units": json.dumps(UNITS),
        }
        np.savez(path, **payload)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`."""
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files if name not in ("meta", "units")}
            meta = json.loads(str(data["meta"])) if "meta" in data.files else {}
        known = {
            name: arrays.pop(name, None)
            for name in _CORE + _WORK + ("beta", "contour_error", "contouring_speed")
        }
        meta.setdefault("extras", sorted(arrays))
        return cls(**known, meta=meta)  # type: ignore[arg-type]


def simulate(
    controller,
    q0,
    v0,
    duration: float,
    *,
    flywheel_velocity: float = 0.0,
    plant: Plant | None = None,
    forces: Sequence[ForceWindow] = (),
    outages: Sequence[Outage] = (),
    mode: str = "adaptive",
    control_rate: float = 1000.0,
    output_rate: float = 100.0,
    rtol: float = 1e-11,
    atol: float = 1e-11,
    plant_substeps: int = 1,
    progress: bool = True,
    meta: dict | None = None,
) -> SimulationResult:
    """Run the closed loop from (q0, q̇0, flywheel velocity) for ``duration`` seconds.

    Args:
        controller: a :class:`~pvfc.PVFC` or a baseline with the same interface
            (``torque(q, v, flywheel_velocity, t)``, ``step(q, v, dt, t)``, ``flywheel_inertia``).
        q0, v0: initial joint positions and velocities.
        duration: simulated time [s].
        flywheel_velocity: initial flywheel velocity [rad/s].
        plant: the robot driven (default: the controller's own model, frictionless, unlimited).
        forces: external force windows (and pushes).
        outages: intervals with the controller's torques cut.
        mode: ``"adaptive"`` or ``"sampled"``.
        control_rate: sampled mode's controller rate [Hz].
        output_rate: recording rate [Hz] (sampled mode: rounded to a divisor of control_rate).
        rtol, atol: adaptive mode's integrator tolerances.
        plant_substeps: sampled mode's RK4 steps per control period.
        progress: show a progress bar (it appears only for runs longer than a second).
        meta: extra entries for ``result.meta``.
    """
    robot = controller.robot
    plant = plant or Plant(robot)
    if plant.robot.nv != robot.nv:
        raise ValueError(
            f"plant '{plant.robot.name}' has {plant.robot.nv} joints; the controller's model has {robot.nv}"
        )
    q0 = robot.check_vector(q0, "q0")
    v0 = robot.check_vector(v0, "v0")
    if not duration > 0:
        raise ValueError(f"duration = {duration} s; expected > 0")
    if mode not in ("adaptive", "sampled"):
        raise ValueError(f"mode {mode!r}; expected 'adaptive' or 'sampled'")
    if mode == "adaptive" and hasattr(plant, "step"):
        raise ValueError(f"{type(plant).__name__} steps itself at a fixed rate: use mode='sampled'")
    for window in forces:
        window.check(robot.nv)
    loop = _Loop(controller, plant, list(forces), list(outages))
    bar = tqdm(
        total=duration,
        desc=f"simulating ({mode})",
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]",
        delay=1.0,
        disable=not progress,
        leave=False,
    )
    try:
        if mode == "adaptive":
            samples = loop.run_adaptive(
                q0, v0, float(flywheel_velocity), duration, output_rate, rtol, atol, bar
            )
        else:
            samples = loop.run_sampled(
                q0, v0, float(flywheel_velocity), duration, control_rate, output_rate, plant_substeps, bar
            )
    finally:
        bar.close()
    info = {
        "mode": mode,
        "controller": type(controller).__name__,
        "robot": robot.name,
        "plant": plant.robot.name,
        "duration": duration,
        "output_rate": output_rate,
    }
    if mode == "sampled":
        info.update(control_rate=control_rate, plant_substeps=plant_substeps)
    else:
        info.update(rtol=rtol, atol=atol)
    info.update(meta or {})
    result = loop.result(samples, info)
    ledger = getattr(controller, "ledger", None)
    if mode == "sampled" and ledger is not None:
        result.meta["flywheel_update"] = controller.flywheel_update
        result.meta["energy_report"] = energy_report(
            ledger,
            energy_change=float(result.energy[-1] - result.energy[0]),
            external_work=float(result.external_work[-1]),
            friction_work=float(result.friction_work[-1]),
            control_work=float(result.control_work[-1]),
            potential_change=loop.potential_energy(result.q[-1]) - loop.potential_energy(result.q[0]),
        )
    return result


def _clamp(t: float, start: float, end: float) -> float:
    """T moved just inside (start, end), so modes switching at the ends are seen on the right side."""
    tiny = 1e-12 * max(1.0, abs(end))
    return min(max(t, start + tiny), end - tiny)


def _pieces(start: float, end: float, edges: list[float]) -> list[tuple[float, float]]:
    """[start, end] cut at the edges strictly inside it."""
    cuts = [start, *(e for e in edges if start < e < end), end]
    return list(zip(cuts[:-1], cuts[1:], strict=True))


class _Loop:
    """The closed loop's pieces, shared by both integration modes."""

    def __init__(self, controller, plant: Plant, forces: list[ForceWindow], outages: list[Outage]):
        self.controller = controller
        self.plant = plant
        self.forces = forces
        self.outages = outages
        self.n = controller.robot.nv
        self.M_F = float(controller.flywheel_inertia)
        self.limit = None if plant.torque_limit is None else np.asarray(plant.torque_limit)
        self.friction = plant.friction
        self.plant_gravity = plant.robot.gravity_does_work
        self._zero_torque = np.zeros(self.n)
        # a plant with its own engine (MuJoCo) steps itself; otherwise RK4 on Pinocchio's ABA
        self.plant_step = getattr(plant, "step", None) or self._rk4

    # ---- the pieces at one instant
    def external(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau_e = np.zeros(self.n)
        for window in self.forces:
            if window.active(t):
                tau_e += window.torque_at(q, v)
        return tau_e

    def powered(self, t: float) -> bool:
        return not any(outage.active(t) for outage in self.outages)

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)

    def plant_acceleration(self, q, v, tau, tau_e):
        """q̈ of the plant, friction torque, and the plant's gravity power term g_plantᵀq̇."""
        robot = self.plant.robot
        tau_friction = self.friction.torque(v) if self.friction is not None else self._zero_torque
        q_pin = robot.to_pinocchio(q)
        a = pin.aba(robot.model, robot.data, q_pin, v, tau + tau_e + tau_friction)
        gravity_power = (
            float(pin.computeGeneralizedGravity(robot.model, robot.data, q_pin) @ v)
            if self.plant_gravity
            else 0.0
        )
        return a, tau_friction, gravity_power

    def event_times(self, duration: float) -> list[float]:
        times = {0.0, duration}
        for window in self.forces:
            times.update((window.start, window.end))
        for outage in self.outages:
            times.update((outage.start, outage.end))
        times.update(getattr(getattr(self.controller, "gamma", None), "switch_times", ()))
        times.update(np.arange(_SEGMENT_LENGTH, duration, _SEGMENT_LENGTH).tolist())
        return sorted(t for t in times if 0.0 <= t <= duration)

    # ---- adaptive mode
    def run_adaptive(self, q0, v0, vF0, duration, output_rate, rtol, atol, bar):
        n = self.n
        t_out = np.linspace(0.0, duration, int(round(duration * output_rate)) + 1)
        y = np.concatenate([q0, v0, [vF0, 0.0, 0.0, 0.0]])
        times = self.event_times(duration)
        ts, ys = [], []
        for start, end in zip(times[:-1], times[1:], strict=True):
            middle = 0.5 * (start + end)
            pushing = [window for window in self.forces if window.active(middle)]
            powered = self.powered(middle)

            def rhs(t, y, start=start, end=end, pushing=pushing, powered=powered):
                q, v, vF = y[:n], y[n : 2 * n], y[2 * n]
                tau_e = sum((window.torque_at(q, v) for window in pushing), self._zero_torque)
                if powered:
                    tau_bar = self.controller.torque(q, v, vF, _clamp(t, start, end))
                    tau, tau_F = self.saturate(tau_bar[:n]), tau_bar[n]
                else:
                    tau, tau_F = self._zero_torque, 0.0
                a, tau_friction, gravity_power = self.plant_acceleration(q, v, tau, tau_e)
                dy = np.empty_like(y)
                dy[:n] = v
                dy[n : 2 * n] = a
                dy[2 * n] = tau_F / self.M_F
                dy[2 * n + 1] = tau_e @ v
                dy[2 * n + 2] = tau_friction @ v
                dy[2 * n + 3] = tau @ v + tau_F * vF - gravity_power
                return dy

            inside = t_out[(t_out >= start) & (t_out < end)]
            t_eval = np.append(
                inside, end
            )  # the segment's end carries the state on; recorded only at the run's end
            solution = solve_ivp(rhs, (start, end), y, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
            if not solution.success:
                raise RuntimeError(f"integration failed on [{start}, {end}] s: {solution.message}")
            keep = solution.t.size if end == duration else solution.t.size - 1
            ts.append(solution.t[:keep])
            ys.append(solution.y.T[:keep])
            y = solution.y[:, -1]
            bar.update(end - start)
        t = np.concatenate(ts)
        Y = np.concatenate(ys)
        taus = np.array(
            [self._applied_torque(Y[k, :n], Y[k, n : 2 * n], Y[k, 2 * n], t[k], times) for k in range(t.size)]
        )
        return t, Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n], taus[:, :n], taus[:, n], Y[:, 2 * n + 1 :]

    def _applied_torque(self, q, v, vF, t, times):
        index = max(0, min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2))
        start, end = times[index], times[index + 1]
        if not self.powered(0.5 * (start + end)):
            return np.zeros(self.n + 1)
        tau_bar = self.controller.torque(q, v, vF, _clamp(t, start, end))
        tau_bar[: self.n] = self.saturate(tau_bar[: self.n])
        return tau_bar

    # ---- sampled mode
    def run_sampled(self, q0, v0, vF0, duration, control_rate, output_rate, substeps, bar):
        n = self.n
        steps = int(round(duration * control_rate))
        every = max(1, int(round(control_rate / output_rate)))
        dt = 1.0 / control_rate
        controller = self.controller
        controller.reset(vF0)
        q, v = q0.copy(), v0.copy()
        external_work = friction_work = control_work = 0.0  # plain floats: this loop is the hot path
        potential = self._potential(q)
        edges = sorted({edge for window in self.forces for edge in (window.start, window.end)})
        # the periods a force window touches, found once: the others skip the window logic
        touched = {
            k
            for window in self.forces
            for k in range(
                max(0, int(window.start * control_rate) - 1),
                min(steps, int(window.end * control_rate) + 1) + 1,
            )
        }
        record = []
        settle = getattr(controller, "settle", None)  # PVFC: pay the held torque's work (see fixed_rate)
        M_F = self.M_F
        flywheel_energy = 0.5 * M_F * controller.flywheel_velocity**2
        zero = self._zero_torque
        for k in range(steps + 1):
            t = k / control_rate
            if settle is not None:
                settle(q)
            vF = controller.flywheel_velocity
            flywheel_energy, previous = 0.5 * M_F * vF * vF, flywheel_energy
            control_work += flywheel_energy - previous
            powered = not self.outages or self.powered(t + 0.5 * dt)
            tau_F = 0.0
            if k == steps:  # the last sample: record the torque without advancing the controller
                if powered:
                    tau_bar = controller.torque(q, v, vF, t)
                    tau, tau_F = self.saturate(tau_bar[:n]), float(tau_bar[n])
                else:
                    tau = zero
            elif powered:
                tau = self.saturate(controller.step(q, v, dt, t))
                tau_F = getattr(controller, "last_flywheel_torque", 0.0)
            else:
                tau = zero
            if k % every == 0:
                record.append((t, q, v, vF, tau, tau_F, (external_work, friction_work, control_work)))
                if k % (10 * every) == 0 and k:
                    bar.update(10 * every * dt)
            if k == steps:
                break
            # the held torque is constant over the period, so its work is exactly τᵀ(q_{k+1} − q_k)
            if k not in touched:
                q_next, v, friction_piece = self.plant_step(q, v, tau, dt, substeps)
                friction_work += friction_piece
                control_work += float(tau @ (q_next - q))
                q = q_next
            else:
                for start, end in _pieces(t, t + dt, edges):
                    tau_e = self.external(0.5 * (start + end), q, v)  # held over the piece, like the torque
                    pieces = max(1, int(round(substeps * (end - start) / dt)))
                    q_next, v, friction_piece = self.plant_step(q, v, tau + tau_e, end - start, pieces)
                    dq = q_next - q
                    external_work += float(tau_e @ dq)
                    friction_work += friction_piece
                    control_work += float(tau @ dq)
                    q = q_next
            if self.plant_gravity:
                potential, previous = self._potential(q), potential
                control_work -= potential - previous
        t_out, qs, vs, vFs, taus, tau_Fs, ws = (np.array(column) for column in zip(*record, strict=True))
        return t_out, qs, vs, vFs, taus, tau_Fs, ws

    def potential_energy(self, q) -> float:
        """The plant's potential energy at q (0 when gravity does no work on it) [J]."""
        return self._potential(q)

    def _potential(self, q) -> float:
        robot = self.plant.robot
        if not self.plant_gravity:
            return 0.0
        return float(pin.computePotentialEnergy(robot.model, robot.data, robot.to_pinocchio(q)))

    def _rk4(self, q, v, u, duration, steps):
        """Classic RK4 of the plant under the constant torque u (controller + external) plus friction.

        Returns q, q̇ at the end and the friction work ∫τ_frictionᵀq̇ dt over the interval.
        """
        robot = self.plant.robot
        model, data = robot.model, robot.data
        integrate, aba = pin.integrate, pin.aba
        friction = self.friction
        h = duration / steps
        weights = (h / 6.0) * np.array((1.0, 2.0, 2.0, 1.0))
        friction_work = 0.0
        for _ in range(steps):
            # stage configurations by pin.integrate from q's Pinocchio form: exact on the circle of
            # a continuous joint, and one call instead of a conversion per stage
            q_pin = robot.to_pinocchio(q)
            if friction is None:
                a1 = aba(model, data, q_pin, v, u)
                v2 = v + 0.5 * h * a1
                a2 = aba(model, data, integrate(model, q_pin, 0.5 * h * v), v2, u)
                v3 = v + 0.5 * h * a2
                a3 = aba(model, data, integrate(model, q_pin, 0.5 * h * v2), v3, u)
                v4 = v + h * a3
                a4 = aba(model, data, integrate(model, q_pin, h * v3), v4, u)
            else:
                f1 = friction.torque(v)
                a1 = aba(model, data, q_pin, v, u + f1)
                v2 = v + 0.5 * h * a1
                f2 = friction.torque(v2)
                a2 = aba(model, data, integrate(model, q_pin, 0.5 * h * v), v2, u + f2)
                v3 = v + 0.5 * h * a2
                f3 = friction.torque(v3)
                a3 = aba(model, data, integrate(model, q_pin, 0.5 * h * v2), v3, u + f3)
                v4 = v + h * a3
                f4 = friction.torque(v4)
                a4 = aba(model, data, integrate(model, q_pin, h * v3), v4, u + f4)
                friction_work += float(weights @ np.array((f1 @ v, f2 @ v2, f3 @ v3, f4 @ v4)))
            q = q + weights @ np.array((v, v2, v3, v4))
            v = v + weights @ np.array((a1, a2, a3, a4))
        return q, v, friction_work

    # ---- the record
    def result(self, samples, info: dict) -> SimulationResult:
        t, q, v, vF, tau, tau_F, works = samples
        plant_robot = self.plant.robot
        energy = (
            np.array([plant_robot.kinetic_energy(q[k], v[k]) for k in range(t.size)]) + 0.5 * self.M_F * vF**2
        )
        controller = self.controller
        E = getattr(controller, "energy", None)
        beta = np.sqrt(energy / E) if E else np.full(t.size, np.nan)
        field = getattr(controller, "contour", None) or getattr(controller, "field", None)
        contour_error = contouring_speed = None
        if field is not None and hasattr(field, "contour_error"):
            contour_error = field.contour_error(q)
            contouring_speed = field.contouring_speed(q, v)
        return SimulationResult(
            t=t,
            q=q,
            v=v,
            flywheel_velocity=vF,
            tau=tau,
            flywheel_torque=tau_F,
            tau_e=np.array([self.external(_clamp(tk, tk, tk + 1e-9), q[k], v[k]) for k, tk in enumerate(t)]),
            energy=energy,
            external_work=works[:, 0],
            friction_work=works[:, 1],
            control_work=works[:, 2],
            beta=beta,
            contour_error=contour_error,
            contouring_speed=contouring_speed,
            meta=info,
        )
