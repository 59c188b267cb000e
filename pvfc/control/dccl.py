"""The paper's comparison controller: DCCL, the desired compensation control law (Sadegh & Horowitz 1990)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import ContourField, Trajectory
from pvfc.fields.trajectory import checked_trajectory

from ..errors import InvalidParameterError
from ..model.robot import Robot
from .friction import FrictionCompensation
from .law import check_time
from .static import StaticController, real_array

__all__ = ["DCCL"]


class DCCL(StaticController):
    """Desired compensation control law (Sadegh & Horowitz 1990), non-adaptive.

    With ``e = q_d − q`` and ``s = ė + λe``:
    ``τ = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d) + K_p e + K_v s + σ‖e‖² s`` (+ c sgn(q̇), eq. 44).

    The model terms are evaluated on the desired trajectory, not the measured state. For the
    circle of Section VI, ``q_d = [cos ωt, sin ωt]`` ([`CircleTrajectory`][pvfc.fields.CircleTrajectory]).

    Args:
        robot: the controller's model.
        trajectory: q_d(t) with velocity and acceleration
            ([`pvfc.fields.trajectory`][pvfc.fields.trajectory]).
        position_gain: K_p [N·m/rad] (scalar or per joint).
        velocity_gain: K_v [N·m·s/rad].
        sliding_gain: λ [1/s].
        nonlinear_gain: σ [N·m·s/rad³].
        friction_compensation: c of eq. (44) [N·m], or None.
        friction_smoothing: ε of tanh(q̇/ε) [rad/s]; 0 keeps the sign.
        contour: a contour field used only to report contour error and speed (optional).
    """

    def __init__(
        self,
        robot: Robot,
        trajectory: Trajectory,
        *,
        position_gain: ArrayLike = 100.0,
        velocity_gain: ArrayLike = 20.0,
        sliding_gain: float = 5.0,
        nonlinear_gain: float = 10.0,
        friction_compensation: ArrayLike | None = None,
        friction_smoothing: float = 0.0,
        contour: ContourField | None = None,
    ):
        n = robot.nv
        if contour is not None and not isinstance(contour, ContourField):
            raise InvalidParameterError(f"contour = {contour!r}; expected a pvfc.fields.ContourField or None")
        self.robot = robot
        self.trajectory = checked_trajectory(trajectory, n, robot.name)
        self.position_gain = _gain(position_gain, n, "position_gain")
        self.velocity_gain = _gain(velocity_gain, n, "velocity_gain")
        self.sliding_gain = float(_gain(sliding_gain, 1, "sliding_gain")[0])
        self.nonlinear_gain = float(_gain(nonlinear_gain, 1, "nonlinear_gain")[0])
        self.friction = FrictionCompensation.for_robot(robot, friction_compensation, friction_smoothing)
        self.contour = contour

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): where gravity does work (the feedforward's inverse dynamics include it)."""
        return self.robot.gravity_does_work

    def torque(self, q: ArrayLike, v: ArrayLike, t: float = 0.0) -> np.ndarray:
        """τ_DCCL ∈ Rⁿ at the measured (q, q̇) and time t on the trajectory [N·m]."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        check_time(t)
        q_d = self.trajectory.position(t)
        v_d = self.trajectory.velocity(t)
        a_d = self.trajectory.acceleration(t)
        e, e_dot = q_d - q, v_d - v
        s = e_dot + self.sliding_gain * e
        tau = robot.inverse_dynamics(q_d, v_d, a_d)  # M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d)
        tau += self.position_gain * e + (self.velocity_gain + self.nonlinear_gain * float(e @ e)) * s
        if self.friction is not None:
            tau += self.friction.torque(v)
        return tau


def _gain(value: ArrayLike, n: int, name: str) -> np.ndarray:
    """A gain ≥ 0, scalar or one per joint, as n values."""
    expected = f"a finite gain >= 0, one number or {n} (one per joint)"
    gain = real_array(value, name, expected)
    if gain.ndim > 1 or gain.size not in (1, n) or not np.all(np.isfinite(gain)) or np.any(gain < 0):
        raise InvalidParameterError(f"{name} = {gain.tolist()}; expected {expected}")
    return np.broadcast_to(gain, (n,)).copy()
