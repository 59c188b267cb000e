"""The passivity-based reference-velocity law (20) (Slotine–Li form), a second baseline."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import VelocityField
from pvfc.fields.field import checked_field

from ..errors import InvalidParameterError
from ..model.robot import Robot
from .friction import FrictionCompensation
from .law import check_time
from .static import StaticController, real_array

__all__ = ["ReferenceVelocityControl"]


class ReferenceVelocityControl(StaticController):
    """Passivity-based velocity-field tracking, eq. (20) without the augmented state (footnote 1).

    ``τ = M(q)V̇ + C(q, q̇)V + K(V(q, t) − q̇) + g(q)`` (+ c sgn(q̇)): drives q̇ → V(q, t), at the
    field's own speed, whatever the energy; the closed loop is not passive w.r.t. τ_eᵀq̇.

    Args:
        robot: the controller's model.
        field: the velocity field (time-varying fields give the Slotine–Li law with eq. 2).
        gain: K, positive definite [N·m·s/rad] (scalar, per joint, or a matrix).
        gravity_compensation: add g(q); default when gravity does work.
        friction_compensation: c of eq. (44) [N·m], or None.
        friction_smoothing: ε of tanh(q̇/ε) [rad/s]; 0 keeps the sign.
    """

    def __init__(
        self,
        robot: Robot,
        field: VelocityField,
        *,
        gain: ArrayLike = 20.0,
        gravity_compensation: bool | None = None,
        friction_compensation: ArrayLike | None = None,
        friction_smoothing: float = 0.0,
    ):
        n = robot.nv
        expected = f"a positive definite ({n}, {n}) matrix, a positive number or one per joint"
        K = real_array(gain, "gain K", expected)
        if K.ndim > 2 or (K.ndim == 1 and K.shape != (n,)) or not np.all(np.isfinite(K)):
            raise InvalidParameterError(f"gain K = {K.tolist()}; expected {expected}")
        self.gain = K * np.eye(n) if K.ndim < 2 else K
        if self.gain.shape != (n, n) or np.linalg.eigvalsh(0.5 * (self.gain + self.gain.T)).min() <= 0:
            raise InvalidParameterError(f"gain K = {K.tolist()}; expected {expected}")
        field = checked_field(field, n, robot.name)
        self.robot = robot
        self.field = field
        self.gravity_compensation = (
            robot.gravity_does_work if gravity_compensation is None else bool(gravity_compensation)
        )
        self.friction = FrictionCompensation.for_robot(robot, friction_compensation, friction_smoothing)

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): gravity compensation on, where gravity does work."""
        return self.gravity_compensation and self.robot.gravity_does_work

    def torque(self, q: ArrayLike, v: ArrayLike, t: float = 0.0) -> np.ndarray:
        """τ ∈ Rⁿ of eq. (20) [N·m]."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        check_time(t)
        V = self.field.value(q, t)
        tau: np.ndarray = robot.mass_matrix(q) @ self.field.rate(q, v, t) + robot.coriolis_matrix(q, v) @ V
        tau += self.gain @ (V - v)
        if self.friction is not None:
            tau += self.friction.torque(v)
        if self.gravity_compensation:
            tau += robot.gravity(q)
        return tau
