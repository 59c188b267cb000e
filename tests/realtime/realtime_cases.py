"""What the real-time tests share: the SCARA on the joint-space circle, and small controllers that misbehave on purpose."""

from __future__ import annotations

import time

import numpy as np
from conftest import load_robot

import pvfc
from pvfc.control import StaticController
from pvfc.fields import JointCircleField
from pvfc.realtime import SimulatedBackend
from pvfc.simulation import PinocchioPlant

START = (1.0, 0.0)  # on the unit circle, at rest
FLYWHEEL = 2.5  # [rad/s]: the flywheel's start, as the hardware tests' circle run
ENERGY = 5.0


def scara() -> pvfc.Robot:
    return load_robot("scara")


def circle_pvfc(robot: pvfc.Robot | None = None, **options) -> pvfc.PVFC:
    """PVFC on the unit circle of joints 1–2 (Section VI's field, k = 3)."""
    return pvfc.PVFC(robot or scara(), JointCircleField(normal_gain=3.0), energy=ENERGY, gamma=1.0, **options)


def simulated(robot: pvfc.Robot | None = None, start=START, **options) -> SimulatedBackend:
    """The exact plant of ``robot``, in process, from ``start`` at rest."""
    robot = robot or scara()
    return SimulatedBackend(PinocchioPlant(robot), start, np.zeros(robot.nv), **options)


def ledger_total(controller) -> float:
    ledger = controller.ledger
    return ledger.coupling + ledger.regulation + ledger.friction_compensation + ledger.gravity_compensation


def created_beyond_ledger(backend: SimulatedBackend, controller, stored0: float) -> float:
    """True-state energy the loop made beyond the ledger: Σ τ_appliedᵀΔq (true) + ΔE_state − the ledger's entries [J]."""
    stored = controller.state_energy(controller.state)
    return backend.robot.actuator_work + stored - stored0 - ledger_total(controller)


class Step(StaticController):
    """A damper, −D q̇, plus a torque step of ``size`` on one joint from ``at`` [s]."""

    def __init__(self, robot, size: float, at: float, joint: int = 0, damping: float = 5.0):
        self.robot, self.size, self.at, self.joint, self.damping = robot, size, at, joint, damping

    def torque(self, q, v, t=0.0):
        tau = -self.damping * np.asarray(v, dtype=float)
        if t >= self.at:
            tau[self.joint] += self.size
        return tau


class Push(StaticController):
    """A constant torque on one joint."""

    def __init__(self, robot, size: float, joint: int = 0):
        self.robot, self.size, self.joint = robot, size, joint

    def torque(self, q, v, t=0.0):
        tau = np.zeros(self.robot.nv)
        tau[self.joint] = self.size
        return tau


class FailsAt(pvfc.PVFC):
    """PVFC on the circle that raises at t ≥ ``at`` [s], as a controller bug would."""

    def __init__(self, at: float):
        super().__init__(scara(), JointCircleField(normal_gain=3.0), energy=ENERGY, gamma=1.0)
        self.at = at

    def step(self, q, v, dt, t=0.0):
        if t >= self.at:
            raise ZeroDivisionError("a bug in the controller")
        return super().step(q, v, dt, t)


class SlowFrom(pvfc.PVFC):
    """PVFC on the circle whose steps take ``seconds`` each from t ≥ ``at`` [s] on."""

    def __init__(self, at: float, seconds: float):
        super().__init__(scara(), JointCircleField(normal_gain=3.0), energy=ENERGY, gamma=1.0)
        self.at, self.seconds = at, seconds

    def step(self, q, v, dt, t=0.0):
        if t >= self.at:
            time.sleep(self.seconds)
        return super().step(q, v, dt, t)


class Unpaying(pvfc.PVFC):
    """PVFC whose flywheel is never told of a guard's change (the layer's payment switched off)."""

    def amend(self, change):
        return False
