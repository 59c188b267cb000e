"""N closed-loop runs in lock-step: the sampled loop of :func:`pvfc.simulation.simulate`, over a batch.

Every period, the N controllers' law is one :func:`~pvfc.control.batch.split_torque_batch`, their
flywheels one :class:`~pvfc.control.fixed_rate_batch.FixedRateFlywheels` update, and the plant one
RK4 step whose accelerations come from Pinocchio's ``abaInParallel`` over the batch. Each run keeps
its own energy ledger and report. The runs equal :func:`simulate`'s sampled runs to rounding (the
RK4 stages here add h·q̇ in local coordinates where the single plant uses ``pin.integrate``).

Scope: PVFC controllers with the energy-consistent update that share the robot, the field and the
compensation (they may differ in Ē, M_F, γ, δ, ω_d), a :class:`PinocchioPlant` of the same robot
shared by every run, no force windows or outages.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from tqdm import tqdm

from ..arguments import finite_number, positive_integer
from ..control.batch import THREADS
from ..control.fixed_rate_batch import FixedRateFlywheels
from ..control.pvfc_controller import PVFC
from ..errors import DimensionError, InvalidParameterError
from .energy_report import energy_report
from .plant import PinocchioPlant
from .result import SimulationResult

__all__ = ["simulate_batch"]


def simulate_batch(
    controllers: PVFC | Sequence[PVFC],
    Q0: ArrayLike,
    V0: ArrayLike,
    duration: float,
    *,
    flywheel_velocities: ArrayLike = 0.0,
    plant: PinocchioPlant | None = None,
    control_rate: float = 1000.0,
    output_rate: float = 100.0,
    plant_substeps: int = 1,
    progress: bool | None = None,
) -> list[SimulationResult]:
    """Run N sampled closed loops in lock-step; one :class:`SimulationResult` per run.

    Args:
        controllers: one PVFC for every run (N initial conditions), or one per run (parameter sets).
        Q0: initial joint positions, (N, n) [rad or m].
        V0: initial joint velocities, (N, n) [rad/s or m/s].
        duration: simulated time [s].
        flywheel_velocities: each flywheel's velocity at the start, a number or (N,) [rad/s].
        plant: the robot driven, shared by the runs (default: the controllers' model).
        control_rate: the controllers' rate [Hz].
        output_rate: recording rate [Hz], rounded to a divisor of control_rate.
        plant_substeps: RK4 steps per control period.
        progress: a progress bar; None shows it only on a terminal.
    """
    runs = list(controllers) if isinstance(controllers, Sequence) else [controllers]
    for controller in runs:
        if not isinstance(controller, PVFC):
            raise InvalidParameterError(
                f"simulate_batch runs pvfc.PVFC controllers; got {type(controller).__name__} "
                "(run it with pvfc.simulation.simulate)"
            )
    if not runs:
        raise InvalidParameterError("simulate_batch: no controllers; expected one PVFC, or one per run")
    robot = runs[0].robot
    Q = np.array(Q0, dtype=float)
    V = np.array(V0, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.nv or V.shape != Q.shape or (len(runs) > 1 and len(runs) != len(Q)):
        raise DimensionError(
            f"simulate_batch: Q0 {Q.shape}, V0 {V.shape} for {len(runs)} controller(s); expected (N, {robot.nv}) "
            "each, and one controller or N"
        )
    for controller in runs:
        if controller.flywheel_update != "energy-consistent":
            raise InvalidParameterError(
                "simulate_batch runs the energy-consistent flywheel update only; got "
                f"flywheel_update = {controller.flywheel_update!r}"
            )
    N = len(Q)
    duration = finite_number("duration", duration, positive=True, unit="s")
    control_rate = finite_number("control_rate", control_rate, positive=True, unit="Hz")
    output_rate = finite_number("output_rate", output_rate, positive=True, unit="Hz")
    substeps = positive_integer("plant_substeps", plant_substeps)
    plant = plant or PinocchioPlant(robot)
    if plant.robot.nv != robot.nv:
        raise DimensionError(
            f"plant '{plant.robot.name}' has {plant.robot.nv} joints; the controllers' model has {robot.nv}"
        )
    laws = runs[0].law if len(runs) == 1 else [controller.law for controller in runs]
    flywheels = FixedRateFlywheels(laws, np.broadcast_to(np.asarray(flywheel_velocities, dtype=float), (N,)))
    steps = int(round(duration * control_rate))
    every = max(1, int(round(control_rate / output_rate)))
    dt = 1.0 / control_rate
    pool = pin.ModelPool(plant.robot.model, THREADS)
    gravity = plant.robot.gravity_does_work
    works = np.zeros((3, N))  # external (none here), friction, control
    potential = _potentials(plant, Q) if gravity else np.zeros(N)
    stored = flywheels._energy()
    record: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    bar = tqdm(
        total=duration,
        desc="simulating (batch)",
        unit="s",
        disable=None if progress is None else not progress,
        leave=False,
    )
    try:
        for k in range(steps + 1):
            t = k / control_rate
            flywheels.settle(Q)
            stored, previous = flywheels._energy(), stored
            works[2] += stored - previous
            if k == steps:  # the last sample: record the torque without advancing the controllers
                tau, tau_F = _last_torque(runs, laws, Q, V, flywheels.velocity, t, plant)
            else:
                tau = plant.saturate(flywheels.step(Q, V, dt, t))
                tau_F = flywheels.last_flywheel_torque
            if k % every == 0:
                record.append(
                    (t, Q.copy(), V.copy(), flywheels.velocity.copy(), tau.copy(), tau_F.copy(), works.copy())
                )
                bar.update(every * dt)
            if k == steps:
                break
            Q_next, V, friction_work = _rk4(plant, pool, Q, V, tau, dt, substeps)
            works[1] += friction_work
            works[2] += np.einsum("ij,ij->i", tau, Q_next - Q)
            Q = Q_next
            if gravity:
                potential, previous_potential = _potentials(plant, Q), potential
                works[2] -= potential - previous_potential
    finally:
        bar.close()
    return _results(runs, plant, record, flywheels, control_rate, output_rate, substeps, duration)


def _last_torque(
    runs: list[PVFC], laws: Any, Q: np.ndarray, V: np.ndarray, F: np.ndarray, t: float, plant: PinocchioPlant
) -> tuple[np.ndarray, np.ndarray]:
    from ..control.batch import torque_batch

    law = laws if not isinstance(laws, list) else None
    tau_bar = (
        torque_batch(law, Q, V, F, t)
        if law is not None
        else np.array([run.torque(q, v, f, t) for run, q, v, f in zip(runs, Q, V, F, strict=True)])
    )
    return plant.saturate(tau_bar[:, :-1]), tau_bar[:, -1]


def _potentials(plant: PinocchioPlant, Q: np.ndarray) -> np.ndarray:
    return np.array([plant.potential_energy(q) for q in Q])


def _rk4(
    plant: PinocchioPlant, pool: Any, Q: np.ndarray, V: np.ndarray, U: np.ndarray, dt: float, substeps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Classic RK4 of every run under its held torque U (N, n) plus friction, as PinocchioPlant.step."""
    robot, friction = plant.robot, plant.friction
    h = dt / substeps
    weights = (h / 6.0) * np.array((1.0, 2.0, 2.0, 1.0))
    friction_work = np.zeros(len(Q))

    def aba(q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        out: np.ndarray = pin.abaInParallel(THREADS, pool, robot.to_pinocchio_batch(q), v.T, u.T).T
        return out

    for _ in range(substeps):
        if friction is None:
            a1 = aba(Q, V, U)
            V2 = V + 0.5 * h * a1
            a2 = aba(Q + 0.5 * h * V, V2, U)
            V3 = V + 0.5 * h * a2
            a3 = aba(Q + 0.5 * h * V2, V3, U)
            V4 = V + h * a3
            a4 = aba(Q + h * V3, V4, U)
        else:
            f1 = friction.torque(V)
            a1 = aba(Q, V, U + f1)
            V2 = V + 0.5 * h * a1
            f2 = friction.torque(V2)
            a2 = aba(Q + 0.5 * h * V, V2, U + f2)
            V3 = V + 0.5 * h * a2
            f3 = friction.torque(V3)
            a3 = aba(Q + 0.5 * h * V2, V3, U + f3)
            V4 = V + h * a3
            f4 = friction.torque(V4)
            a4 = aba(Q + h * V3, V4, U + f4)
            powers = np.stack(
                [np.einsum("ij,ij->i", f, v) for f, v in ((f1, V), (f2, V2), (f3, V3), (f4, V4))]
            )
            friction_work += weights @ powers
        Q = Q + np.einsum("s,sij->ij", weights, np.stack((V, V2, V3, V4)))
        V = V + np.einsum("s,sij->ij", weights, np.stack((a1, a2, a3, a4)))
    return Q, V, friction_work


def _results(
    runs: list[PVFC],
    plant: PinocchioPlant,
    record: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    flywheels: FixedRateFlywheels,
    control_rate: float,
    output_rate: float,
    substeps: int,
    duration: float,
) -> list[SimulationResult]:
    t = np.array([sample[0] for sample in record])
    q, v, vF, tau, tau_F = (
        np.stack([sample[i] for sample in record], axis=1) for i in range(1, 6)
    )  # (N, T, …)
    works = np.stack([sample[6] for sample in record], axis=2)  # (3, N, T)
    ledgers = flywheels.ledgers()
    results = []
    for i in range(q.shape[0]):
        controller = runs[0] if len(runs) == 1 else runs[i]
        energy = (
            np.array([plant.kinetic_energy(q[i, k], v[i, k]) for k in range(t.size)])
            + 0.5 * flywheels.M_F[i] * vF[i] ** 2
        )
        contour = controller.contour
        result = SimulationResult(
            t=t,
            q=q[i],
            v=v[i],
            tau=tau[i],
            tau_e=np.zeros_like(tau[i]),
            energy=energy,
            external_work=works[0, i],
            friction_work=works[1, i],
            control_work=works[2, i],
            beta=np.sqrt(energy / controller.law.energy),
            state_velocity={"flywheel": vF[i]},
            state_torque={"flywheel": tau_F[i]},
            contour_error=None if contour is None else contour.contour_error(q[i]),
            contouring_speed=None if contour is None else contour.contouring_speed(q[i], v[i]),
            meta={
                **controller.describe(),
                "mode": "sampled",
                "batch": {"run": i, "runs": q.shape[0]},
                "robot": controller.robot.name,
                "plant": plant.robot.name,
                "duration": duration,
                "output_rate": output_rate,
                "control_rate": control_rate,
                "plant_substeps": substeps,
            },
        )
        result.meta["energy_report"] = energy_report(
            ledgers[i],
            energy_change=float(energy[-1] - energy[0]),
            external_work=0.0,
            friction_work=float(result.friction_work[-1]),
            control_work=float(result.control_work[-1]),
            potential_change=plant.potential_energy(q[i, -1]) - plant.potential_energy(q[i, 0]),
        )
        results.append(result)
    return results
