"""The controller contract: what a simulation loop, or a robot's fixed-rate loop, drives.

A controller may own fictitious mechanical coordinates of its own, the *controller state*: PVFC's
flywheel (eq. 6) is one, with inertia M_F. Each has a velocity, an inertia and a torque on it, so
the augmented kinetic energy k̄ = ½q̇ᵀMq̇ + ½Σ Iᵢ ẋᵢ² (eq. 8) is the robot's plus the controller
state's. A controller without such a state (DCCL, law (20)) has none: no fake flywheel.

Some of the state's coordinates may also have a position the law depends on: the curve parameter
s of a suspended configuration space ([`SuspendedPVFC`][pvfc.SuspendedPVFC], Remark 4)
is one. They are named by ``state_position_names``, the first ``p`` of ``state_names``, and the
state vector a controller takes and gives is then ``[positions ∈ Rᵖ; velocities ∈ Rᵐ]`` (just
the velocities when p = 0, as for PVFC's flywheel).

Two ways to drive one:

- continuous time, [`Controller.action`][pvfc.control.controller.Controller.action]: a pure function of (q,
  q̇, the state, t) giving the joint torque and the torque on the controller state (the adaptive simulator
  integrates the state itself);
- fixed rate, [`Controller.step`][pvfc.control.controller.Controller.step]: the controller advances the state
  it owns between samples, as a robot's 1 kHz loop would call it;
  [`Controller.settle`][pvfc.control.controller.Controller.settle] accounts the held torque's work once the
  next measured q is known (a no-op for controllers that do not need it).
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..model.robot import Robot

if TYPE_CHECKING:
    from pvfc.fields import ContourField

    from .fixed_rate import EnergyLedger

__all__ = ["ControlAction", "Controller"]

_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


class ControlAction(NamedTuple):
    """What a controller applies at one instant.

    Attributes:
        torque: τ ∈ Rⁿ on the robot's joints [N·m or N].
        state_torque: the torque on each coordinate of the controller state, ∈ Rᵐ (PVFC: the
            flywheel's τ̄[-1] of eq. 16) [N·m]; empty for controllers without one.
    """

    torque: np.ndarray
    state_torque: np.ndarray


class Controller(abc.ABC):
    """A joint-torque controller for one robot, possibly with a state of its own (see the module docstring).

    Attributes:
        robot: the controller's model of the robot.
        state_names: one name per coordinate of the controller state (PVFC: ``("flywheel",)``).
        state_inertia: the inertia of each, Iᵢ > 0 [kg·m²]; ``state_torque / state_inertia`` is
            the state's acceleration.
        state_position_names: the first p of ``state_names`` whose position the controller also
            carries (a suspended curve's parameter s); ``()`` for a state of velocities only.
        energy: optional, Ē [J] for controllers whose closed loop converges to a multiple
            β = √(k̄/Ē) of a field (eq. 34), else None. No loop needs it:
            [`simulate`][pvfc.simulation.simulate] hands it once to
            [`pvfc.simulation.result.judged`][pvfc.simulation.result.judged], which computes β from the
            result.
        contour: optional, a contour the run is judged against (contour error, contouring speed),
            or None; read the same way, after the run.
        switch_times: times at which the law changes discontinuously (gain switches) [s]; an
            adaptive integrator breaks its steps there.
    """

    robot: Robot
    state_names: tuple[str, ...] = ()
    state_inertia: np.ndarray = _EMPTY
    state_position_names: tuple[str, ...] = ()
    energy: float | None = None
    contour: ContourField | None = None
    switch_times: tuple[float, ...] = ()

    # ---------------------------------------------------------------- continuous time
    @abc.abstractmethod
    def action(self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float = 0.0) -> ControlAction:
        """Torques at one state: a pure function of q, q̇ ∈ Rⁿ, the controller state ∈ Rᵖ⁺ᵐ and t [s]."""

    def state_energy(self, state: np.ndarray) -> float:
        """½Σ Iᵢ ẋᵢ², the kinetic energy stored in the controller state [J] (its velocities' part)."""
        if not self.state_names:
            return 0.0
        # floats: at a state of one or two coordinates numpy's calls cost more than the sum
        velocity: list[float] = np.asarray(state, dtype=float).tolist()[len(self.state_position_names) :]
        inertia: list[float] = self.state_inertia.tolist()
        return 0.5 * sum(i * x * x for i, x in zip(inertia, velocity, strict=True))

    @property
    def adds_gravity(self) -> bool:
        """Whether the torque `step` gives includes g(q) of its model (where gravity does work on it).

        A robot that compensates gravity itself (a Franka: ``BackendInfo.gravity_compensated``)
        would then get g twice, so [`pvfc.realtime.run`][pvfc.realtime.run] refuses the pair. False by
        default.
        """
        return False

    def initial_state_positions(self, q: np.ndarray) -> np.ndarray:
        """Where the state's positions start when a run starts at q (∈ Rᵖ; empty when p = 0)."""
        return _EMPTY

    def start_state(self, q: np.ndarray) -> np.ndarray:
        """The state (∈ Rᵖ⁺ᵐ) a run from q starts with when none is given.

        The positions where
        [`initial_state_positions`][pvfc.control.controller.Controller.initial_state_positions] says, the
        velocities at rest (PVFC's flywheel); a tank controller's is its ``tank`` level.
        """
        return np.concatenate([self.initial_state_positions(q), np.zeros(len(self.state_names))])

    def check_state(self, q: np.ndarray, state: np.ndarray, name: str = "state") -> None:  # noqa: B027 - a hook
        """Refuse a start state (∈ Rᵖ⁺ᵐ) at q that the controller cannot hold (a tank above its capacity).

        ``name`` is what the message calls the state (the argument it came from).
        """

    # ---------------------------------------------------------------- fixed rate
    @abc.abstractmethod
    def reset(self, state: np.ndarray | None = None) -> None:
        """Start a fixed-rate run with the controller state at ``state`` (∈ Rᵖ⁺ᵐ; None: the default)."""

    @abc.abstractmethod
    def step(self, q: np.ndarray, v: np.ndarray, dt: float, t: float = 0.0) -> np.ndarray:
        """One sample of a fixed-rate loop at the measured (q, q̇): the torque τ ∈ Rⁿ to hold for dt [N·m]."""

    def settle(self, q: np.ndarray) -> None:  # noqa: B027 - a hook: most controllers have nothing to settle
        """Account the held torque's work up to the measured q (idempotent); nothing to do by default."""

    def amend(self, change: np.ndarray) -> bool:
        """The robot holds the last `step`'s torque plus ``change`` ∈ Rⁿ [N·m] (a safety layer's limit): pay for it.

        Returns whether the controller pays the change's work from its own state, as PVFC's flywheel
        does ([`FixedRateFlywheel.amend`][pvfc.control.fixed_rate.FixedRateFlywheel.amend]); False by
        default, where nothing can pay and the caller books the work itself (`pvfc.realtime`).
        """
        return False

    @property
    def state(self) -> np.ndarray:
        """The controller state in the fixed-rate loop, ∈ Rᵖ⁺ᵐ (positions, then velocities)."""
        return _EMPTY

    @property
    def last_state_torque(self) -> np.ndarray:
        """The state torque of the last [`step`][pvfc.control.controller.Controller.step], ∈ Rᵐ [N·m]."""
        return _EMPTY

    @property
    def ledger(self) -> EnergyLedger | None:
        """Where the fixed-rate loop's energy came from, for controllers that keep the account."""
        return None

    def describe(self) -> dict[str, object]:
        """Settings worth recording beside a run (``result.meta``)."""
        return {"controller": type(self).__name__}
