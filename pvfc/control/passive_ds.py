"""Passive interaction control with dynamical systems (Kronander & Billard, IEEE RA-L 1(1), 2016).

The task is a velocity field f(x) (a "DS"); the controller damps the velocity error selectively,

    F = −D(x) ẋ + λ1 f_c(x) + β_R(z, s) λ1 f_r(x),        τ = g(q) + JᵀF,

with D = QΛQᵀ, Λ = diag(λ1, λ2, …, λ2) and Q's first column f/‖f‖: the motion along f is damped
towards f with λ1 (F = λ1(f − ẋ) there), the motion across it with λ2. The rest of Q comes from
Gram–Schmidt on the previous basis, which is kept where ‖f‖ ≤ 10⁻⁶ (``ComputeDamping`` of the
authors' code, epfl-lasa/passive-ds-control, ``src/passive_ds_controller.cpp``). With λ2 on
every other direction, D = λ2 I + (λ1 − λ2) f fᵀ/‖f‖².

**The split of f.** f_c is the conservative part of the field: f_c = −∇φ for a potential φ, whose
drive λ1 ẋᵀf_c = −λ1 dφ/dt is stored in λ1φ. f_r is the rest, whose drive power λ1 ẋᵀf_r may
inject energy with no storage to account for it, so it is gated by a tank. A pvfc
[`VelocityField`][pvfc.fields.VelocityField] (or a Cartesian contour) has no potential at all: a field that
circulates (a contour, a limit cycle) is not a gradient, and a gradient field's φ is not part of
the field's interface. pvfc therefore takes f_c = 0 and f_r = f, as the authors' code does for a
field given whole (``UpdatePassive(vel, ref_vel, dt)``: "assume all of ref_vel is
non-conservative"); the tank then pays for every joule the field's drive puts in.

**The tank**, as published (the code's ``UpdatePassive``): with z = ẋᵀf_r (set to 0 in the dead
band |z| < 0.01 of the code),

    ṡ = α(s) ẋᵀDẋ − β_s(z, s) λ1 z,        s ∈ [0, s_max], s(0) = s_max,

    α(s) = rise(s; 0, ds) · fall(s; s_max − ds, s_max),
    β_R(z, s) = 1 − rise(z; 0, dz) · fall(s; 0, ds),
    β_s(z, s) = 1 − rise(z; −dz, 0) · fall(s; 0, ds) − fall(z; 0, dz) · rise(s; s_max − ds, s_max),

([`smooth_rise`][pvfc.control.tank.smooth_rise], [`smooth_fall`][pvfc.control.tank.smooth_fall]): the tank
stores the damping's dissipation while below s_max, stops paying for the drive when empty, and stops
taking the drive's returns when full. The storage is S = ½q̇ᵀMq̇ + s (f_c = 0), and

    dS/dt = τ_eᵀq̇ − (1 − α) ẋᵀDẋ + λ1 (β_R ẋᵀf_r − β_s z),

so the law is passive when the last term is ≤ 0. Where paper and code part: the code's dead band
sets z = 0 in the gates and the tank but still applies β_R λ1 f_r: up to 0.01 λ1 W is injected
unpaid; and for 0 < z < dz (dz > 0) β_R > β_s near the empty tank, so the drive is paid only in
part. Both are non-passive in continuous time; with ``dead_band=0`` and ``drive_smoothing=0`` the
continuous law is passive (β_R = β_s for z ≥ 0, β_R = 1 ≥ β_s for z < 0). The code's α also
vanishes at s = 0, so an emptied tank refills only from the drive's returns, never from damping.

**The sampled loop.** The code integrates ṡ by explicit Euler, unclamped: s can go negative, and
the held torque's work differs from dt·(power at the sample) at first order in dt, so the loop
creates energy. ``tank_update="energy-consistent"`` (the default) settles the tank from the
measured Δq instead ([`SampledTank`][pvfc.control.tank.SampledTank]): the damping's held work W_D is
stored with α(s_k), the drive's W_R paid in full, whatever the dead band says; the level is
clamped to [0, s_max]. ``"explicit"`` is the published update, kept to show the difference.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import CartesianContour, ContourField, TaskSpaceField, VelocityField
from pvfc.fields.field import checked_field

from ..arguments import finite_number
from ..errors import DimensionError, InvalidParameterError
from ..model.robot import Robot
from .controller import ControlAction, Controller
from .law import check_time
from .tank import (
    TANK_FLOOR,
    SampledTank,
    TankLedger,
    checked_tank,
    checked_tank_state,
    smooth_fall,
    smooth_rise,
    tank_state,
)
from .task_map import TaskMap, TaskPoint

__all__ = ["MIN_FIELD_SPEED", "PassiveDS", "damping_basis"]

#: ‖f‖ at or below which the damping keeps its previous basis (the code's MINSPEED)
MIN_FIELD_SPEED = 1e-6
#: the published dead band on z = ẋᵀf_r (the code's hard-coded 0.01)
DEAD_BAND = 0.01


def damping_basis(direction: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Q: the previous basis with its first column replaced by ``direction``, then Gram–Schmidt.

    ``orthonormalize`` of the authors' code, column by column. A column that Gram–Schmidt empties
    (the previous basis had ``direction`` in a later column) is replaced by the standard unit vector
    least aligned with the columns before it, which the code does not guard.
    """
    basis = previous.copy()
    basis[:, 0] = direction
    for i in range(basis.shape[1]):
        column = basis[:, i]
        for j in range(i):
            column -= (basis[:, j] @ column) * basis[:, j]
        norm = math.sqrt(float(column @ column))
        if norm < 1e-9:
            column[:] = np.eye(basis.shape[0])[int(np.argmin(np.abs(basis[:, :i]).sum(axis=1)))]
            for j in range(i):
                column -= (basis[:, j] @ column) * basis[:, j]
            norm = float(np.linalg.norm(column))
        column /= norm
    return basis


class _Parts(NamedTuple):
    """The law at one state, before the hold."""

    point: TaskPoint
    field: np.ndarray  # f ∈ Rᵈ
    basis: np.ndarray  # Q (d × d)
    damping: np.ndarray  # D (d × d)
    power: float  # z_raw = ẋᵀf_r
    z: float  # z after the dead band
    drive_gate: float  # β_R(z, s)
    tank_gate: float  # β_s(z, s)
    fill_gate: float  # α(s)
    damping_torque: np.ndarray  # −JᵀDẋ
    drive_torque: np.ndarray  # Jᵀ β_R λ1 f_r
    gravity: np.ndarray  # g(q), or zeros


class PassiveDS(Controller):
    """Kronander & Billard's passive-DS controller with its energy tank (see the module docstring).

    Args:
        robot: the controller's model.
        field: the task: a [`VelocityField`][pvfc.fields.VelocityField] V(q[, t]) in joint space, or, with
            ``frame``, a [`CartesianContour`][pvfc.fields.CartesianContour] v(x) [m/s] for that frame.
        damping_along: λ1 > 0, the damping along f [N·m·s/rad, or N·s/m in task space]; it also
            scales the drive λ1 f.
        damping_across: λ2 ≥ 0, the damping across f (same unit).
        tank_capacity: s_max > 0 [J].
        tank: the level s the fixed-rate loop starts at, 0 ≤ s ≤ s_max [J]; None: full, as the
            code's ``reset_storage``. A simulation starts the tank where its ``flywheel_velocity``
            says: pass [`initial_state`][pvfc.control.passive_ds.PassiveDS.initial_state].
        tank_smoothing: ds, the width of α's and β's transitions at the tank's ends,
            0 ≤ ds ≤ s_max/2 [J]; None: s_max/10.
        drive_smoothing: dz ≥ 0, the width of β's transitions in z = ẋᵀf_r [same unit as z];
            the code's constructor default 0.
        dead_band: |z| below which z counts as 0 (the code's hard-coded 0.01).
        frame: the frame whose position follows ``field`` (task space), or None (joint space).
        gravity_compensation: add g(q) to τ.
        tank_update: ``"energy-consistent"`` or ``"explicit"`` (module docstring).
    """

    state_names = ("tank",)

    def __init__(
        self,
        robot: Robot,
        field: VelocityField | CartesianContour,
        *,
        damping_along: float = 20.0,
        damping_across: float = 20.0,
        tank_capacity: float = 10.0,
        tank: float | None = None,
        tank_smoothing: float | None = None,
        drive_smoothing: float = 0.0,
        dead_band: float = DEAD_BAND,
        frame: str | None = None,
        gravity_compensation: bool = True,
        tank_update: str = "energy-consistent",
    ) -> None:
        self.robot = robot
        self.space = TaskMap(robot, frame)
        self.field = _checked_field(field, robot, frame)
        self.damping_along = finite_number("damping_along", damping_along, positive=True, unit="N·m·s/rad")
        self.damping_across = finite_number(
            "damping_across", damping_across, nonnegative=True, unit="N·m·s/rad"
        )
        self.tank_level0, self.tank_capacity = checked_tank(tank, tank_capacity)
        smoothing = 0.1 * self.tank_capacity if tank_smoothing is None else tank_smoothing
        self.tank_smoothing = finite_number("tank_smoothing", smoothing, nonnegative=True, unit="J")
        if self.tank_smoothing > 0.5 * self.tank_capacity:
            raise InvalidParameterError(
                f"tank_smoothing = {self.tank_smoothing:g} J; expected at most tank_capacity/2 = "
                f"{0.5 * self.tank_capacity:g} J (α's rise and fall would overlap)"
            )
        self.drive_smoothing = finite_number("drive_smoothing", drive_smoothing, nonnegative=True)
        self.dead_band = finite_number("dead_band", dead_band, nonnegative=True)
        if not isinstance(gravity_compensation, bool):
            raise InvalidParameterError(
                f"gravity_compensation = {gravity_compensation!r}; expected True or False"
            )
        self.gravity_compensation = gravity_compensation
        self._gravity_works = gravity_compensation and robot.gravity_does_work
        d = self.space.dimension
        self.eigenvalues = np.array([self.damping_along] + [self.damping_across] * (d - 1))
        self.tank = SampledTank(self.tank_level0, self.tank_capacity, tank_update)
        self.state_inertia = np.ones(1)
        self.state_inertia.setflags(write=False)
        self._start_basis = np.eye(d)
        self._basis = self._start_basis.copy()
        self._held: tuple[np.ndarray, _Parts, float] | None = None  # q_k, the parts, dt
        self._last_state_torque = np.zeros(1)
        self.contour = _judged_contour(robot, self.field, frame)

    @property
    def frame(self) -> str | None:
        """The frame following the field, or None (joint space)."""
        return self.space.frame

    @property
    def initial_state(self) -> np.ndarray:
        """[√(2s₀)]: the controller state of a run that starts with the tank at ``tank`` (simulate's ``flywheel_velocity``)."""
        return tank_state(self.tank_level0)

    def start_state(self, q: ArrayLike | None = None) -> np.ndarray:
        """[`initial_state`][pvfc.control.passive_ds.PassiveDS.initial_state], whatever q (the tank's level does not depend on it)."""
        return self.initial_state

    def check_state(self, q: np.ndarray, state: np.ndarray, name: str = "state") -> None:
        """Refuse a start state that is not [x_t], x_t ≥ 0, with ½x_t² at most ``tank_capacity``."""
        self._checked_level(state, name)

    def _checked_level(self, state: object, name: str) -> float:
        """The tank level ½x_t² of ``state`` = [x_t], refused by ``name`` unless within the tank (it ran 50 J in a 1 J one)."""
        level = checked_tank_state(state, name)
        if level > self.tank_capacity * (1.0 + 1e-12):
            raise InvalidParameterError(
                f"{name} = {np.asarray(state).tolist()} stores ½x_t² = {level:g} J in PassiveDS's tank; expected at "
                f"most tank_capacity = {self.tank_capacity:g} J (start_state() gives the tank's level)"
            )
        return min(level, self.tank_capacity)

    # ------------------------------------------------------------------ the law (pure)
    def gates(self, z: float, level: float) -> tuple[float, float, float]:
        """(α(s), β_R(z, s), β_s(z, s)) as published (module docstring); z after the dead band."""
        ds, dz, s_max = self.tank_smoothing, self.drive_smoothing, self.tank_capacity
        empty = smooth_fall(level, 0.0, ds)
        full = smooth_rise(level, s_max - ds, s_max)
        alpha = smooth_rise(level, 0.0, ds) * smooth_fall(level, s_max - ds, s_max)
        beta_r = 1.0 - smooth_rise(z, 0.0, dz) * empty
        beta_s = 1.0 - smooth_rise(z, -dz, 0.0) * empty - smooth_fall(z, 0.0, dz) * full
        return alpha, beta_r, beta_s

    def parts(
        self, q: ArrayLike, v: ArrayLike, level: float, t: float = 0.0, basis: np.ndarray | None = None
    ) -> _Parts:
        """The law's pieces at (q, q̇), the tank at ``level`` s [J] and the previous ``basis`` Q."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        check_time(t)
        point = self.space.point(q, v)
        f = self._field_value(point, q, t)
        previous = self._basis if basis is None else basis
        speed = math.sqrt(float(f @ f))
        Q = damping_basis(f / speed, previous) if speed > MIN_FIELD_SPEED else previous
        D = (Q * self.eigenvalues) @ Q.T
        power = float(point.x_dot @ f)
        z = 0.0 if abs(power) < self.dead_band else power
        alpha, beta_r, beta_s = self.gates(z, level)
        damping_torque = TaskMap.torque(point, -(D @ point.x_dot))
        drive_torque = TaskMap.torque(point, (beta_r * self.damping_along) * f)
        gravity = robot.gravity(q) if self._gravity_works else np.zeros(robot.nv)  # g ≡ 0 on a level arm
        return _Parts(point, f, Q, D, power, z, beta_r, beta_s, alpha, damping_torque, drive_torque, gravity)

    def tank_rate(self, parts: _Parts) -> float:
        """ṡ = α ẋᵀDẋ − β_s λ1 z [W], the published tank rate."""
        x_dot = parts.point.x_dot
        return (
            parts.fill_gate * float(x_dot @ parts.damping @ x_dot)
            - parts.tank_gate * self.damping_along * parts.z
        )

    def loss_rate(self, parts: _Parts) -> float:
        """What the continuous law dissipates, (1 − α)ẋᵀDẋ − λ1(β_R ẋᵀf_r − β_s z) [W]; < 0 where it creates."""
        x_dot = parts.point.x_dot
        dissipation = (1.0 - parts.fill_gate) * float(x_dot @ parts.damping @ x_dot)
        return dissipation - self.damping_along * (parts.drive_gate * parts.power - parts.tank_gate * parts.z)

    def action(self, q: np.ndarray, v: np.ndarray, state: np.ndarray, t: float = 0.0) -> ControlAction:
        """τ = g + JᵀF and the tank coordinate's torque ṡ/x_t (s = ½x_t², unit inertia).

        The tank coordinate is floored at 10⁻⁶ √J in that division (ṡ/x_t is singular at an empty
        tank): an adaptive run is exact while the tank stays off empty. The damping basis is the
        controller's current one (only [`step`][pvfc.control.passive_ds.PassiveDS.step] advances it); with λ2 on every direction but
        f's, D does not depend on it where ‖f‖ > 10⁻⁶.
        """
        if np.shape(state) != (1,):  # a longer state's other entries were ignored
            raise DimensionError(f"PassiveDS.action: state has shape {np.shape(state)}; expected (1,), [x_t]")
        x_t = float(state[0])
        parts = self.parts(q, v, 0.5 * x_t * x_t, t)
        torque = parts.gravity + parts.damping_torque + parts.drive_torque
        return ControlAction(torque, np.array([self.tank_rate(parts) / max(x_t, TANK_FLOOR)]))

    def _field_value(self, point: TaskPoint, q: np.ndarray, t: float) -> np.ndarray:
        if isinstance(self.field, CartesianContour):
            return np.asarray(self.field.velocity(point.x), dtype=float)
        return np.asarray(self.field.value(q, t), dtype=float)

    # ------------------------------------------------------------------ fixed-rate loop
    @property
    def tank_update(self) -> str:
        """``"energy-consistent"`` or ``"explicit"``."""
        return self.tank.update

    @property
    def tank_level(self) -> float:
        """The tank level s in the fixed-rate loop [J] (the explicit update's may be negative)."""
        return self.tank.level

    @property
    def state(self) -> np.ndarray:
        """[x_t] = [√(2s)] in the fixed-rate loop (0 where the explicit update took s below 0)."""
        return np.array([self.tank.velocity])

    @property
    def last_state_torque(self) -> np.ndarray:
        """[ṡ/x_t] at the last [`step`][pvfc.control.passive_ds.PassiveDS.step]."""
        return self._last_state_torque.copy()

    @property
    def ledger(self) -> TankLedger:
        """The tank's account of the fixed-rate run ([`TankLedger`][pvfc.control.tank.TankLedger])."""
        return self.tank.ledger

    def reset(self, state: np.ndarray | None = None) -> None:
        """Start a fixed-rate run with the tank at ½x_t² for ``state`` = [x_t] (None: ``tank``)."""
        level = self.tank_level0 if state is None else self._checked_level(state, "PassiveDS.reset: state")
        self.tank.reset(level)
        self._basis = self._start_basis.copy()
        self._held = None

    def step(self, q: ArrayLike, v: ArrayLike, dt: float, t: float = 0.0) -> np.ndarray:
        """The torque to hold for dt [N·m]: settles the last one, then the law at the measured (q, q̇)."""
        dt = finite_number("dt", dt, positive=True, unit="s")
        q = self.robot.check_vector(q, "q")
        self.settle(q)
        parts = self.parts(q, v, self.tank.level, t)
        self._basis = parts.basis  # the history the published basis keeps
        if self.tank.update == "energy-consistent":
            predicted = float(parts.drive_torque @ self.robot.check_vector(v, "v")) * dt  # W_R ≈ τ_Rᵀq̇ dt
            allowance = self.tank.allowance()
            if predicted > allowance:
                parts = parts._replace(drive_torque=parts.drive_torque * (allowance / predicted))
                self.tank.ledger.scaled_samples += 1
        # a copy: a robot's interface refills one measurement array in place, so the caller's q would
        # be the next sample's by the time it is settled (and the tank would pay for no motion)
        self._held = (q.copy(), parts, dt)
        x_t = self.tank.velocity
        self._last_state_torque = np.array([self.tank_rate(parts) / max(x_t, TANK_FLOOR)])
        torque: np.ndarray = parts.gravity + parts.damping_torque + parts.drive_torque
        return torque

    def settle(self, q: ArrayLike) -> None:
        """Settle the held torque's work up to the measured q: the tank pays it (idempotent)."""
        if self._held is None:
            return
        q_k, parts, dt = self._held
        self._held = None
        dq = self.robot.check_vector(q, "q") - q_k
        damping_work = float(parts.damping_torque @ dq)
        drive_work = float(parts.drive_torque @ dq)
        self.tank.ledger.gravity_compensation += float(parts.gravity @ dq)
        if self.tank.update == "energy-consistent":
            self.tank.pay(damping_work, parts.fill_gate, drive_work, parts.tank_gate)
        else:
            self.tank.integrate(
                self.tank_rate(parts), dt, damping_work + drive_work, dt * self.loss_rate(parts)
            )

    def amend(self, change: np.ndarray) -> bool:
        """The robot holds the last torque plus ``change`` [N·m]: the tank pays its work as the drive's (True)."""
        if self._held is not None:
            q_k, parts, dt = self._held
            self._held = (
                q_k,
                parts._replace(drive_torque=parts.drive_torque + np.asarray(change, float)),
                dt,
            )
        return True

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): gravity compensation on, where gravity does work."""
        return self._gravity_works

    def describe(self) -> dict[str, object]:
        """The law's settings, for ``result.meta``."""
        return {
            "controller": "PassiveDS",
            "damping_along": self.damping_along,
            "damping_across": self.damping_across,
            "tank_capacity": self.tank_capacity,
            "tank_smoothing": self.tank_smoothing,
            "drive_smoothing": self.drive_smoothing,
            "dead_band": self.dead_band,
            "frame": self.frame,
            "tank_update": self.tank.update,
        }


def _checked_field(field: object, robot: Robot, frame: str | None) -> VelocityField | CartesianContour:
    if frame is None:
        if not isinstance(field, VelocityField):
            raise InvalidParameterError(
                f"field = {field!r}; expected a pvfc.fields.VelocityField in joint space (frame=None), or "
                "a CartesianContour with a frame"
            )
        return checked_field(field, robot.nv, robot.name)
    if not isinstance(field, CartesianContour):
        raise InvalidParameterError(
            f"field = {field!r} with frame = {frame!r}; expected a pvfc.fields.CartesianContour v(x) [m/s]"
        )
    return field


def _judged_contour(
    robot: Robot, field: VelocityField | CartesianContour, frame: str | None
) -> ContourField | None:
    if isinstance(field, CartesianContour):
        assert frame is not None
        # judged in task space, the frame's distance [m]; the posture is the field's null-space pull, unused here
        return TaskSpaceField(robot, frame, field, posture=np.zeros(robot.nv))
    return field if isinstance(field, ContourField) else None
