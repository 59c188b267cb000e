"""Tracking a timed reference: computed torque, and a reference replayed from samples.

What a user does without a field: record a motion q_d(t), replay it in time, and servo the robot
to it. [`ComputedTorque`][pvfc.ComputedTorque] is the textbook law (e.g. Siciliano et al., *Robotics*, eq.
8.57): with e = q_d − q,

    τ = M(q) (q̈_d + K_v ė + K_p e) + C(q, q̇) q̇ + g(q),

one call of Pinocchio's RNEA at (q, q̇, a_ref), a_ref = q̈_d + K_v ė + K_p e. On an exact model
the closed loop is then ë + K_v ė + K_p e = 0 (eq. 4 with τ_e = 0): the reference is tracked
exactly from an exact start, and any error decays as that linear system does (with K_p = ω²,
K_v = 2ω: e(t) = (e₀ + (ė₀ + ωe₀)t) e^{−ωt}). It is a clock: after a push it chases where the
reference *now* is, not where the motion left off.

[`SampledTrajectory`][pvfc.control.SampledTrajectory] turns samples (t_k, q_k) into a
[`Trajectory`][pvfc.fields.Trajectory] (a cubic spline, with its first and second derivatives), held at its
ends outside [t₀, t_end].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import Trajectory
from pvfc.fields.trajectory import checked_trajectory

from ..arguments import brief
from ..errors import DimensionError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from .dccl import _gain
from .law import check_time
from .static import StaticController, real_array

__all__ = ["ComputedTorque", "SampledTrajectory"]


class SampledTrajectory(Trajectory):
    """A trajectory through samples: Q(t) a cubic spline through (t_k, q_k), held outside [t₀, t_end].

    Before t₀ it rests at q₀ and after t_end at q_end (velocity and acceleration 0 there), as a
    replayed recording does once it has played.

    Args:
        t: the sample times, strictly increasing, shape (T,), T ≥ 2 [s].
        q: the samples, shape (T, n) [rad or m].
        boundary: the spline's end conditions (`scipy.interpolate.CubicSpline`'s
            ``bc_type``): ``"clamped"`` (the default) starts and ends at rest, as a recording of
            a motion from rest to rest does, so the held ends join it smoothly.
    """

    def __init__(self, t: ArrayLike, q: ArrayLike, *, boundary: str = "clamped") -> None:
        from scipy.interpolate import CubicSpline

        times = real_array(t, "t", "sample times, a 1-D array of real numbers [s]")
        samples = real_array(q, "q", "samples, a (T, n) array of real numbers")
        if times.ndim != 1 or samples.ndim != 2 or samples.shape[0] != times.shape[0]:
            raise DimensionError(
                f"SampledTrajectory: t {times.shape}, q {samples.shape}; expected t of shape (T,) and q of "
                "shape (T, n)"
            )
        if times.shape[0] < 2:
            raise InvalidParameterError(f"SampledTrajectory: {times.shape[0]} sample(s); expected at least 2")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(samples))):
            raise NonFiniteError("SampledTrajectory: t or q has NaN or inf; expected finite samples")
        if not np.all(np.diff(times) > 0.0):
            raise InvalidParameterError(
                f"SampledTrajectory: t = {brief(times)}; expected strictly increasing sample times"
            )
        if boundary not in ("clamped", "natural", "not-a-knot"):
            raise InvalidParameterError(
                f"SampledTrajectory: boundary = {boundary!r}; expected 'clamped', 'natural' or 'not-a-knot'"
            )
        self.dimension = int(samples.shape[1])
        self.start, self.end = float(times[0]), float(times[-1])
        self._spline = CubicSpline(times, samples, axis=0, bc_type=boundary)
        self._first = self._spline.derivative(1)
        self._second = self._spline.derivative(2)
        self._ends = (samples[0].copy(), samples[-1].copy())

    def _clipped(self, t: float) -> float:
        return min(max(float(t), self.start), self.end)

    def position(self, t: float) -> np.ndarray:
        """Q(t) [rad or m]; q₀ before t₀, q_end after t_end."""
        value: np.ndarray = self._spline(self._clipped(t))
        return value

    def velocity(self, t: float) -> np.ndarray:
        """Q̇(t) [rad/s or m/s]; zero outside [t₀, t_end]."""
        if not self.start <= t <= self.end:
            return np.zeros(self.dimension)
        value: np.ndarray = self._first(float(t))
        return value

    def acceleration(self, t: float) -> np.ndarray:
        """Q̈(t) [rad/s² or m/s²]; zero outside [t₀, t_end]."""
        if not self.start <= t <= self.end:
            return np.zeros(self.dimension)
        value: np.ndarray = self._second(float(t))
        return value


class ComputedTorque(StaticController):
    """Computed-torque tracking of a timed reference: τ = M(q)(q̈_d + K_v ė + K_p e) + C(q, q̇)q̇ + g(q).

    See the module docstring: on an exact model the error obeys ë + K_v ė + K_p e = 0.

    Args:
        robot: the controller's model (M, C, g through Pinocchio's RNEA).
        trajectory: q_d(t) with its velocity and acceleration (a [`Trajectory`][pvfc.fields.Trajectory],
            e.g. [`SampledTrajectory`][pvfc.control.SampledTrajectory] of a recording).
        position_gain: K_p ≥ 0 [1/s²] (one number or one per joint); default 400/s² (ω = 20 rad/s).
        velocity_gain: K_v ≥ 0 [1/s]; default 40/s (critically damped with the default K_p).
    """

    def __init__(
        self,
        robot: Robot,
        trajectory: Trajectory,
        *,
        position_gain: ArrayLike = 400.0,
        velocity_gain: ArrayLike = 40.0,
    ) -> None:
        n = robot.nv
        self.robot = robot
        self.trajectory = checked_trajectory(trajectory, n, robot.name)
        self.position_gain = _gain(position_gain, n, "position_gain")
        self.velocity_gain = _gain(velocity_gain, n, "velocity_gain")

    @property
    def adds_gravity(self) -> bool:
        """Whether τ includes g(q): where gravity does work (RNEA's q̈_ref term includes it)."""
        return self.robot.gravity_does_work

    def torque(self, q: ArrayLike, v: ArrayLike, t: float = 0.0) -> np.ndarray:
        """τ ∈ Rⁿ at the measured (q, q̇) and time t on the reference [N·m]: RNEA(q, q̇, a_ref)."""
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        check_time(t)
        e = self.trajectory.position(t) - q
        e_dot = self.trajectory.velocity(t) - v
        a_ref = self.trajectory.acceleration(t) + self.velocity_gain * e_dot + self.position_gain * e
        return robot.inverse_dynamics(q, v, a_ref)

    def describe(self) -> dict[str, object]:
        """The law and its gains, for ``result.meta``."""
        return {
            "controller": "ComputedTorque",
            "position_gain": self.position_gain.tolist(),
            "velocity_gain": self.velocity_gain.tolist(),
        }
