"""The paper's comparison controllers, with PVFC's interface so a scenario can swap them.

- :class:`DCCL`: the non-adaptive desired compensation control law of Sadegh & Horowitz (1990),
  the timed-trajectory controller of Section VI.
- :class:`ReferenceVelocityControl`: the passivity-based law (20) (Slotine–Li form), tracking a
  velocity field without the augmented state (footnote 1).

Both return ``τ̄ ∈ Rⁿ⁺¹`` from ``torque(q, v, flywheel_velocity, t)`` with a zero flywheel entry;
they have no flywheel, so the argument is ignored and ``flywheel_velocity`` stays 0.
"""

from __future__ import annotations

import numpy as np

from .robot import Robot

__all__ = ["DCCL", "ReferenceVelocityControl"]


class _NoFlywheel:
    """The flywheel half of the controller interface, for controllers that have none."""

    flywheel_inertia = 1.0
    flywheel_velocity = 0.0
    friction_compensation: np.ndarray | None = None
    friction_smoothing: float = 0.0

    def reset(self, flywheel_velocity: float = 0.0) -> None:
        """Nothing to reset: these controllers are static."""

    def step(self, q, v, dt: float, t: float = 0.0) -> np.ndarray:
        """One sample of a fixed-rate loop: the torque to hold for dt [N·m]."""
        return self.torque(q, v, 0.0, t)[:-1]

    def torque(self, q, v, flywheel_velocity: float = 0.0, t: float = 0.0) -> np.ndarray:
        """τ̄ ∈ Rⁿ⁺¹ with a zero flywheel entry [N·m]."""
        raise NotImplementedError

    def _friction(self, v: np.ndarray) -> np.ndarray:
        """Friction compensation (44): c sgn(q̇), or c tanh(q̇/ε)."""
        if self.friction_compensation is None:
            return np.zeros_like(v)
        if self.friction_smoothing > 0.0:
            return self.friction_compensation * np.tanh(v / self.friction_smoothing)
        return self.friction_compensation * np.sign(v)


class DCCL(_NoFlywheel):
    """Desired compensation control law (Sadegh & Horowitz 1990), non-adaptive.

    With ``e = q_d − q`` and ``s = ė + λe``:
    ``τ = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d) + K_p e + K_v s + σ‖e‖² s`` (+ c sgn(q̇), eq. 44).

    The model terms are evaluated on the desired trajectory, not the measured state. For the
    circle of Section VI, ``q_d = [cos ωt, sin ωt]`` (:class:`~pvfc.fields.CircleTrajectory`).

    Args:
        robot: the controller's model.
        trajectory: q_d(t) with velocity and acceleration (:mod:`pvfc.fields.trajectory`).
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
        trajectory,
        *,
        position_gain=100.0,
        velocity_gain=20.0,
        sliding_gain: float = 5.0,
        nonlinear_gain: float = 10.0,
        friction_compensation=None,
        friction_smoothing: float = 0.0,
        contour=None,
    ):
        n = robot.nv
        self.robot = robot
        self.trajectory = trajectory
        self.position_gain = np.broadcast_to(np.asarray(position_gain, dtype=float), (n,)).copy()
        self.velocity_gain = np.broadcast_to(np.asarray(velocity_gain, dtype=float), (n,)).copy()
        self.sliding_gain = float(sliding_gain)
        self.nonlinear_gain = float(nonlinear_gain)
        self.friction_compensation = (
            None
            if friction_compensation is None
            else robot.check_vector(friction_compensation, "friction_compensation")
        )
        self.friction_smoothing = float(friction_smoothing)
        self.contour = contour

    def torque(self, q, v, flywheel_velocity: float = 0.0, t: float = 0.0) -> np.ndarray:
        """τ̄ = [τ_DCCL; 0] ∈ Rⁿ⁺¹ [N·m]."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        q_d = self.trajectory.position(t)
        v_d = self.trajectory.velocity(t)
        a_d = self.trajectory.acceleration(t)
        e, e_dot = q_d - q, v_d - v
        s = e_dot + self.sliding_gain * e
        tau = robot.inverse_dynamics(q_d, v_d, a_d)  # M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d)
        tau += self.position_gain * e + (self.velocity_gain + self.nonlinear_gain * float(e @ e)) * s
        tau += self._friction(v)
        return np.append(tau, 0.0)


class ReferenceVelocityControl(_NoFlywheel):
    """Passivity-based velocity-field tracking, eq. (20) without the augmented state (footnote 1).

    ``τ = M(q)V̇ + C(q, q̇)V + K(V(q, t) − q̇) + g(q)`` (+ c sgn(q̇)): drives q̇ → V(q, t), at the
    field's own speed, whatever the energy; the closed loop is not passive w.r.t. τ_eᵀq̇.

    Args:
        robot: the controller's model.
        field: the velocity field (time-varying fields give the Slotine–Li law with eq. 2).
        gain: K, positive definite [N·m·s/rad] (scalar, per joint, or a matrix).
        gravity_compensation: add g(q); default when gravity does work.
        friction_compensation, friction_smoothing: as for :class:`DCCL`.
    """

    def __init__(
        self,
        robot: Robot,
        field,
        *,
        gain=20.0,
        gravity_compensation: bool | None = None,
        friction_compensation=None,
        friction_smoothing: float = 0.0,
    ):
        n = robot.nv
        K = np.asarray(gain, dtype=float)
        self.gain = K * np.eye(n) if K.ndim < 2 else K
        if self.gain.shape != (n, n) or np.linalg.eigvalsh(0.5 * (self.gain + self.gain.T)).min() <= 0:
            raise ValueError(
                f"gain K must be positive definite of shape ({n}, {n}); got {np.asarray(gain).tolist()}"
            )
        self.robot = robot
        self.field = field
        self.gravity_compensation = (
            robot.gravity_does_work if gravity_compensation is None else bool(gravity_compensation)
        )
        self.friction_compensation = (
            None
            if friction_compensation is None
            else robot.check_vector(friction_compensation, "friction_compensation")
        )
        self.friction_smoothing = float(friction_smoothing)

    def torque(self, q, v, flywheel_velocity: float = 0.0, t: float = 0.0) -> np.ndarray:
        """τ̄ = [τ; 0] ∈ Rⁿ⁺¹ [N·m], eq. (20)."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        V = self.field.value(q, t)
        tau = robot.mass_matrix(q) @ self.field.rate(q, v, t) + robot.coriolis_matrix(q, v) @ V
        tau += self.gain @ (V - v) + self._friction(v)
        if self.gravity_compensation:
            tau += robot.gravity(q)
        return np.append(tau, 0.0)
