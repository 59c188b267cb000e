"""Hardware effects around any plant: what the sensors give the controller, what the actuators give the robot.

:class:`HardwarePlant` wraps a :class:`~pvfc.simulation.Plant` (Pinocchio or MuJoCo) with

- :class:`Sensing`: encoder quantization, a velocity estimate (backward difference of the
  measured positions through a first-order low-pass), position and velocity noise (seeded);
- :class:`Actuation`: a computation delay of whole samples, a first-order actuator lag, torque
  quantization, and a position-dependent torque ripple, as direct-drive motors have.

Each effect is off by default, and a HardwarePlant with every effect off gives the wrapped plant's
trajectories exactly. The controller sees only :meth:`HardwarePlant.measure`; the energy the
actuators really deliver, ``∫τ_appliedᵀq̇ dt``, is reported by :meth:`HardwarePlant.step`, so the
simulator's energy balance uses the true torque and the true motion, not the controller's view.
An unmodelled payload is a change of the plant's model: :meth:`pvfc.Robot.with_payload`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..arguments import finite_number
from ..errors import InvalidParameterError
from .plant import Plant, PlantStep

__all__ = ["Actuation", "HardwarePlant", "Sensing"]


@dataclass(frozen=True)
class Sensing:
    """What the controller measures (every effect off by default).

    Attributes:
        counts_per_revolution: encoder counts per revolution; positions are rounded to
            2π/counts [rad] (prismatic joints to 1/counts of a metre). None: exact positions.
        velocity_cutoff: the velocity is estimated by a backward difference of the measured
            positions, low-passed at this cutoff [Hz] (first order, exact discretization); ``inf``
            keeps the raw difference. None: the true velocity is measured.
        position_noise: standard deviation of white noise added to each position [rad or m].
        velocity_noise: standard deviation of white noise added to each velocity [rad/s or m/s].
        seed: the noise generator's seed.
    """

    counts_per_revolution: int | None = None
    velocity_cutoff: float | None = None
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.counts_per_revolution is not None and not (
            isinstance(self.counts_per_revolution, int) and self.counts_per_revolution >= 1
        ):
            raise InvalidParameterError(
                f"counts_per_revolution = {self.counts_per_revolution!r}; expected a whole number >= 1, or None"
            )
        if self.velocity_cutoff is not None and not self.velocity_cutoff > 0:
            raise InvalidParameterError(
                f"velocity_cutoff = {self.velocity_cutoff!r}; expected > 0 [Hz] (or None)"
            )
        finite_number("position_noise", self.position_noise, nonnegative=True, unit="rad")
        finite_number("velocity_noise", self.velocity_noise, nonnegative=True, unit="rad/s")


@dataclass(frozen=True)
class Actuation:
    """What the actuators do to the commanded torque (every effect off by default).

    Attributes:
        delay_samples: the torque computed at sample k is applied from sample k + d (a
            computation delay of d whole periods); until then the previous one is held.
        lag: time constant T of a first-order actuator lag, dτ/dt = (τ_cmd − τ)/T [s]; 0: none.
        torque_step: torque quantization [N·m]; 0: none.
        ripple: amplitude of a position-dependent torque ripple, τ += ripple · sin(periods · q)
            [N·m]; 0: none.
        ripple_periods: ripple periods per revolution.
    """

    delay_samples: int = 0
    lag: float = 0.0
    torque_step: float = 0.0
    ripple: float = 0.0
    ripple_periods: int = 16

    def __post_init__(self) -> None:
        if not (isinstance(self.delay_samples, int) and self.delay_samples >= 0):
            raise InvalidParameterError(
                f"delay_samples = {self.delay_samples!r}; expected a whole number >= 0"
            )
        finite_number("lag", self.lag, nonnegative=True, unit="s")
        finite_number("torque_step", self.torque_step, nonnegative=True, unit="N·m")
        finite_number("ripple", self.ripple, nonnegative=True, unit="N·m")


@dataclass(frozen=True)
class HardwarePlant(Plant):
    """A plant with sensing and actuation effects (module docstring); ``robot`` is the wrapped plant's.

    Args:
        plant: the plant wrapped (its friction and torque limits stay its own).
        sensing: what the controller measures.
        actuation: what the actuators apply.
    """

    plant: Plant | None = None
    sensing: Sensing = Sensing()
    actuation: Actuation = Actuation()
    _state: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.plant is None:
            raise InvalidParameterError(
                "HardwarePlant needs the plant it wraps: HardwarePlant(robot, plant=...)"
            )
        object.__setattr__(self, "friction", self.plant.friction)
        object.__setattr__(self, "torque_limit", self.plant.torque_limit)
        super().__post_init__()
        self.reset()

    @classmethod
    def around(
        cls, plant: Plant, sensing: Sensing = Sensing(), actuation: Actuation = Actuation()
    ) -> HardwarePlant:
        """``plant`` with these effects."""
        return cls(plant.robot, plant=plant, sensing=sensing, actuation=actuation)

    # ---------------------------------------------------------------- sensing
    def reset(self) -> None:
        """Forget the estimator's and the actuators' history (the simulator calls it before a run)."""
        self._state.clear()
        self._state["rng"] = np.random.default_rng(self.sensing.seed)
        self._state["queue"] = deque()
        if self.sensing.counts_per_revolution is not None:
            counts = self.sensing.counts_per_revolution
            model = self.robot.model
            prismatic = np.zeros(self.robot.nv, dtype=bool)
            for joint in model.joints[1:]:
                prismatic[joint.idx_v] = "Prismatic" in joint.shortname()
            self._state["resolution"] = np.where(prismatic, 1.0 / counts, 2.0 * math.pi / counts)

    def measure(self, q: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The positions and velocities the controller sees at this sample (one call per sample)."""
        sensing, state = self.sensing, self._state
        q_m = q
        if sensing.counts_per_revolution is not None:
            resolution = state["resolution"]
            q_m = np.round(q / resolution) * resolution
        if sensing.position_noise:
            q_m = q_m + state["rng"].normal(0.0, sensing.position_noise, size=q.shape)
        if sensing.velocity_cutoff is None:
            v_m = v
        else:
            previous = state.get("q_previous")
            raw = v if previous is None else (q_m - previous) / dt  # the first sample has no difference yet
            if math.isinf(sensing.velocity_cutoff):
                v_m = raw
            else:
                alpha = 1.0 - math.exp(-2.0 * math.pi * sensing.velocity_cutoff * dt)
                filtered = state.get("v_filtered", raw)
                v_m = filtered + alpha * (raw - filtered)
            state["v_filtered"] = v_m
            state["q_previous"] = q_m
        if sensing.velocity_noise:
            v_m = v_m + state["rng"].normal(0.0, sensing.velocity_noise, size=v.shape)
        return q_m, v_m

    # ---------------------------------------------------------------- actuation
    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Apply the commanded ``tau`` through the actuators for ``dt``; the work they did is reported.

        Each substep holds the actuators' torque (lagged, quantized, with ripple at the substep's
        start) and steps the wrapped plant; ``PlantStep.actuator_work`` = Σ τ_appliedᵀΔq.
        """
        actuation, state, plant = self.actuation, self._state, self.plant
        assert plant is not None  # __post_init__ refuses a HardwarePlant without one
        queue: deque[np.ndarray] = state["queue"]
        queue.append(np.array(tau, dtype=float))
        command = (
            queue.popleft() if len(queue) > actuation.delay_samples else state.get("held", np.zeros_like(tau))
        )
        state["held"] = command
        applied = state.get("applied", command if actuation.lag == 0.0 else np.zeros_like(tau))
        h = dt / substeps
        decay = math.exp(-h / actuation.lag) if actuation.lag > 0.0 else 0.0
        friction_work = actuator_work = 0.0
        for _ in range(substeps):
            applied = command + (applied - command) * decay  # exact first-order lag over the substep, held
            torque = applied
            if actuation.ripple:
                torque = torque + actuation.ripple * np.sin(actuation.ripple_periods * q)
            if actuation.torque_step:
                torque = np.round(torque / actuation.torque_step) * actuation.torque_step
            q_next, v, work, _ = plant.step(q, v, torque, h, 1)
            friction_work += work
            actuator_work += float(torque @ (q_next - q))
            q = q_next
        state["applied"] = applied
        return PlantStep(q, v, friction_work, actuator_work)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """The wrapped plant's kinetic energy [J]."""
        return self.plant.kinetic_energy(q, v) if self.plant is not None else 0.0

    def potential_energy(self, q: np.ndarray) -> float:
        """The wrapped plant's potential energy [J]."""
        return self.plant.potential_energy(q) if self.plant is not None else 0.0
