"""Tracking the field's integrated reference: what a user does with a velocity field and a plain servo.

The field becomes a clock. The reference is the field's own flow from the start,

    q̇_d = V(q_d, t),  q_d(0) = q₀        (or ẋ_d = v(x_d) for a Cartesian contour and a frame),

integrated once ([`FieldReference`][pvfc.control.impedance.FieldReference], DOP853 with its dense
output), with the exact derivatives q̇_d = V(q_d) and q̈_d = (∂V/∂q)q̇_d + ∂V/∂t (the field's rate).
It is a [`Trajectory`][pvfc.fields.Trajectory], so `ComputedTorque` (`pvfc.control.tracking`)
and [`DCCL`][pvfc.control.DCCL] take it as they are; [`FieldImpedance`][pvfc.control.impedance.FieldImpedance]
servoes the robot to it with an impedance, with e = q_d − q:

- ``form="passivity-based"`` (joint space; Paden & Panja 1988, the Slotine–Li form):
  τ = g(q) + M(q)q̈_d + C(q, q̇)q̇_d + K e + D ė, whose error dynamics M ë + (C + D) ė + K e = −τ_e
  make ½ėᵀMė + ½eᵀKe a storage that decreases by ėᵀDė, passive from τ_e to −ė (Ṁ − 2C skew);
- ``form="impedance"``: τ = g(q) + Jᵀ(K e + D ė), the plain impedance (J = I in joint space).

Neither is passive with respect to the environment's work on the robot, τ_eᵀq̇: the reference moves
on whatever the robot meets, and the servo pulls the robot after it, with the energy it takes — a
robot held back stores ½eᵀKe as the reference runs away, and is thrown after it on release.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import CartesianContour, ContourField, Trajectory, VelocityField

from ..arguments import finite_number
from ..errors import DimensionError, IntegrationError, InvalidParameterError
from ..model.robot import Robot
from .energy_tank import diagonal_gain
from .law import check_time
from .static import StaticController
from .task_map import TaskMap

__all__ = ["FORMS", "FieldImpedance", "FieldReference"]

FORMS = ("passivity-based", "impedance")


class FieldReference(Trajectory):
    """q_d(t): the flow of a field from ``start``, for ``duration`` seconds, held at its end after.

    Args:
        field: a [`VelocityField`][pvfc.fields.VelocityField] V(q[, t]), or a
            [`CartesianContour`][pvfc.fields.CartesianContour] v(x) for a frame's position.
        start: q_d(0) (or x_d(0)) [rad, m].
        duration: how long the flow is integrated [s]; after it q_d rests at q_d(duration).
        rtol: the integrator's relative tolerance (its absolute one is rtol/10).
    """

    def __init__(
        self,
        field: VelocityField | CartesianContour,
        start: ArrayLike,
        duration: float,
        *,
        rtol: float = 1e-10,
    ) -> None:
        from scipy.integrate import solve_ivp  # not at import time: `import pvfc` stays light

        self.field = field
        self.end = finite_number("duration", duration, positive=True, unit="s")
        start_point = np.asarray(start, dtype=float).reshape(-1)
        self.dimension = int(start_point.size)
        if not np.all(np.isfinite(start_point)):
            raise InvalidParameterError(f"start = {start!r}; expected finite coordinates")
        solution = solve_ivp(
            lambda t, x: self._velocity(x, t), (0.0, self.end), start_point, method="DOP853",
            dense_output=True, rtol=rtol, atol=0.1 * rtol,
        )  # fmt: skip
        if not solution.success:
            raise IntegrationError(
                f"FieldReference: the field's flow failed on [0, {self.end}] s: {solution.message}"
            )
        self._flow = solution.sol
        self._final: np.ndarray = np.array(solution.y[:, -1], dtype=float)

    def _velocity(self, x: np.ndarray, t: float) -> np.ndarray:
        if isinstance(self.field, CartesianContour):
            return np.asarray(self.field.velocity(x), dtype=float)
        return np.asarray(self.field.value(x, t), dtype=float)

    def position(self, t: float) -> np.ndarray:
        """q_d(t) [rad or m]: the dense output, q_d(duration) after the end (q_d(0) before 0)."""
        if t >= self.end:
            return self._final.copy()
        value: np.ndarray = self._flow(max(float(t), 0.0))
        return value

    def velocity(self, t: float) -> np.ndarray:
        """q̇_d = V(q_d(t), t), exactly the field there [rad/s or m/s]; 0 outside [0, duration]."""
        if not 0.0 <= t < self.end:
            return np.zeros(self.dimension)
        return self._velocity(self.position(t), t)

    def acceleration(self, t: float) -> np.ndarray:
        """q̈_d = (∂V/∂q)q̇_d + ∂V/∂t, the field's rate along its own flow; 0 outside [0, duration]."""
        if not 0.0 <= t < self.end:
            return np.zeros(self.dimension)
        x = self.position(t)
        x_dot = self._velocity(x, t)
        if isinstance(self.field, CartesianContour):
            return np.asarray(self.field.jacobian(x) @ x_dot, dtype=float)
        return np.asarray(self.field.rate(x, x_dot, t), dtype=float)


class FieldImpedance(StaticController):
    """Impedance tracking of the field's integrated reference (module docstring).

    Args:
        robot: the controller's model.
        field: V(q[, t]) in joint space, or with ``frame`` a Cartesian contour v(x).
        start: where the reference starts, q_d(0) (joint space) or x_d(0) [rad, m]; None: the
            robot's configuration ``start_configuration`` mapped to the task (see below).
        duration: how long the reference runs [s].
        stiffness: K ≥ 0, one number or one per coordinate [N·m/rad, or N/m].
        damping: D ≥ 0, one number or one per coordinate [N·m·s/rad, or N·s/m].
        form: ``"passivity-based"`` (joint space only) or ``"impedance"``.
        frame: the frame that tracks the reference (task space), or None.
        start_configuration: with ``start`` None in task space, x_d(0) is the frame's position there.
    """

    def __init__(
        self,
        robot: Robot,
        field: VelocityField | CartesianContour,
        start: ArrayLike | None,
        duration: float,
        *,
        stiffness: ArrayLike = 400.0,
        damping: ArrayLike = 40.0,
        form: str = "passivity-based",
        frame: str | None = None,
        start_configuration: ArrayLike | None = None,
    ) -> None:
        if not isinstance(form, str) or form not in FORMS:
            raise InvalidParameterError(f"form = {form!r}; expected one of {FORMS}")
        if form == "passivity-based" and frame is not None:
            raise InvalidParameterError(
                f"form = 'passivity-based' with frame = {frame!r}: its M q̈_d + C q̇_d is a joint-space "
                "feedforward; expected form = 'impedance' in task space"
            )
        self.robot = robot
        self.space = TaskMap(robot, frame)
        d = self.space.dimension
        if frame is None and not isinstance(field, VelocityField):
            raise InvalidParameterError(
                f"field = {field!r}; expected a pvfc.fields.VelocityField in joint space"
            )
        if frame is not None and not isinstance(field, CartesianContour):
            raise InvalidParameterError(
                f"field = {field!r} with frame = {frame!r}; expected a CartesianContour"
            )
        if start is None:
            if frame is None or start_configuration is None:
                raise InvalidParameterError(
                    "start = None; expected q_d(0), or in task space a start_configuration"
                )
            q0 = robot.check_vector(start_configuration, "start_configuration")
            start = robot.frame_position(q0, frame)
        if np.asarray(start, dtype=float).size != d:
            raise DimensionError(f"start = {start!r}; expected {d} coordinates")
        self.reference = FieldReference(field, start, duration)
        self.stiffness = diagonal_gain(stiffness, d, "stiffness")
        self.damping = diagonal_gain(damping, d, "damping")
        self.form = form
        self.contour = field if isinstance(field, ContourField) else None

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): always, where gravity does work (the law adds it)."""
        return self.robot.gravity_does_work

    def torque(self, q: ArrayLike, v: ArrayLike, t: float = 0.0) -> np.ndarray:
        """τ at the measured (q, q̇) and time t on the reference [N·m]."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        check_time(t)
        point = self.space.point(q, v)
        reference = self.reference
        x_d, x_dot_d = reference.position(t), reference.velocity(t)
        force = self.stiffness * (x_d - point.x) + self.damping * (x_dot_d - point.x_dot)
        torque: np.ndarray = TaskMap.torque(point, force) + robot.gravity(q)
        if self.form == "passivity-based":
            torque += robot.mass_matrix(q) @ reference.acceleration(t) + robot.coriolis_matrix(q, v) @ x_dot_d
        return torque

    def error_storage(self, q: ArrayLike, v: ArrayLike, t: float) -> float:
        """½ėᵀM(q)ė + ½eᵀKe [J], the passivity-based form's storage (joint space)."""
        q = self.robot.check_vector(q, "q")
        e = self.reference.position(t) - q
        e_dot = self.reference.velocity(t) - self.robot.check_vector(v, "v")
        return 0.5 * float(e_dot @ self.robot.mass_matrix(q) @ e_dot) + 0.5 * float(e @ (self.stiffness * e))

    def describe(self) -> dict[str, object]:
        """The law and its gains, for ``result.meta``."""
        return {
            "controller": "FieldImpedance",
            "form": self.form,
            "stiffness": self.stiffness.tolist(),
            "damping": self.damping.tolist(),
            "frame": self.space.frame,
            "duration": self.reference.end,
        }
