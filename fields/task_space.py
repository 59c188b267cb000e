"""Task-space velocity fields: a Cartesian contour for a named frame, mapped to joint space.

``V(q) = J⁺(q) w(q) + (I − J⁺(q)J(q)) v_null(q)``, with

- J the frame's world-aligned Jacobian: its 3 linear rows (orientation free) or all 6 rows
  (orientation held at ``orientation``);
- J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ the damped pseudo-inverse: |J⁺| ≤ 1/(2λ), so V stays finite (and
  bounded) through singularities;
- w = [v(x); k_o log₃(R_d Rᵀ)] the contour's velocity at the frame's position x(q) (and an
  orientation correction);
- v_null = −s tanh(g (q − q_posture)/s) a bounded pull to a posture, in the null space (redundant
  arms; also keeps a 6-DoF arm's elbow and wrist from drifting when orientation is free).

The rate ``(∂V/∂q) q̇`` is exact: J̇ from Pinocchio's ``getFrameJacobianTimeVariation``,
d(J⁺)/dt = J̇ᵀA⁻¹ − JᵀA⁻¹(J̇Jᵀ + JJ̇ᵀ)A⁻¹ with A = JJᵀ + λ²I (used in the equivalent form of
:meth:`TaskSpaceField.value_and_rate`), ẇ = (∂v/∂x) ẋ and d/dt log₃(R_d Rᵀ) = −Jlog₃(R_d Rᵀ) ω
(ẋ, ω from J q̇).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, overload

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pvfc.errors import InvalidParameterError

from .contours import CartesianContour
from .field import ContourField

if TYPE_CHECKING:
    from pvfc.model.robot import Robot

__all__ = ["TaskSpaceField"]

WORLD = pin.LOCAL_WORLD_ALIGNED


class TaskSpaceField(ContourField):
    """A Cartesian contour for one frame of a robot, as a joint-space field (module docstring).

    Args:
        robot: the :class:`pvfc.Robot` whose frame follows the contour.
        frame: the frame (URDF link or joint name), e.g. ``"panda_hand"`` or ``"tool0"``.
        contour: a :class:`~pvfc.fields.contours.CartesianContour` (circle, closed curve, segment loop).
        orientation: the frame's rotation to hold (3 × 3, world), or None to leave it free.
        orientation_gain: k_o [1/s].
        damping: λ of the damped pseudo-inverse [m/rad]; larger is safer near singularities.
        posture: q the null-space term pulls toward (default: the middle of the joint ranges).
        posture_gain: g [1/s]; posture_speed: s, the pull's largest joint speed [rad/s].
    """

    def __init__(
        self,
        robot: Robot,
        frame: str,
        contour: CartesianContour,
        *,
        orientation: ArrayLike | None = None,
        orientation_gain: float = 2.0,
        damping: float = 0.01,
        posture: ArrayLike | None = None,
        posture_gain: float = 1.0,
        posture_speed: float = 0.5,
    ) -> None:
        if not damping > 0.0:
            raise InvalidParameterError(
                f"damping λ = {damping}; expected > 0 (it keeps J⁺ bounded at singularities)"
            )
        self.robot = robot
        self.dimension = robot.nv
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.contour = contour
        self.orientation = None if orientation is None else np.asarray(orientation, dtype=float)
        if self.orientation is not None and self.orientation.shape != (3, 3):
            raise InvalidParameterError(
                f"orientation has shape {self.orientation.shape}; expected a 3 × 3 rotation"
            )
        self.orientation_gain = float(orientation_gain)
        self.damping = float(damping)
        if posture is None:
            finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
            posture = np.where(finite, 0.5 * (robot.lower + robot.upper), 0.0)
        self.posture = robot.check_vector(posture, "posture")
        self.posture_gain = float(posture_gain)
        self.posture_speed = float(posture_speed)
        self._rows = 3 if self.orientation is None else 6
        self._data = robot.model.createData()  # the field's own workspace: the controller's stays intact
        self._damping_matrix = self.damping**2 * np.eye(self._rows)

    # ---- pieces
    @overload
    def _kinematics(self, q: np.ndarray, v: None) -> tuple[pin.SE3, np.ndarray, None]: ...
    @overload
    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[pin.SE3, np.ndarray, np.ndarray]: ...
    def _kinematics(
        self, q: np.ndarray, v: np.ndarray | None
    ) -> tuple[pin.SE3, np.ndarray, np.ndarray | None]:
        model, data = self.robot.model, self._data
        q_pin = self.robot.to_pinocchio(q)
        if v is None:
            pin.computeJointJacobians(model, data, q_pin)
        else:
            pin.computeJointJacobiansTimeVariation(model, data, q_pin, v)
        pin.updateFramePlacement(model, data, self.frame_id)
        J = pin.getFrameJacobian(model, data, self.frame_id, WORLD)[: self._rows]
        J_dot = (
            None
            if v is None
            else pin.getFrameJacobianTimeVariation(model, data, self.frame_id, WORLD)[: self._rows]
        )
        return data.oMf[self.frame_id], J, J_dot

    def _task(self, placement: pin.SE3) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """W (and the pieces of ẇ) at the frame's placement."""
        x = placement.translation
        v_x, dv_dx = self.contour.velocity_and_jacobian(x)
        if self.orientation is None:
            return v_x, dv_dx, None
        error_rotation = self.orientation @ placement.rotation.T
        w = np.concatenate((v_x, self.orientation_gain * pin.log3(error_rotation)))
        return w, dv_dx, error_rotation

    def _null(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s, g = self.posture_speed, self.posture_gain
        z = np.tanh(g * (q - self.posture) / s)
        return -s * z, -g * (1.0 - z * z)  # v_null and its diagonal ∂v_null/∂q

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(q) = J⁺w + (I − J⁺J)v_null = v_null + Jᵀc with c = A⁻¹(w − J v_null) [rad/s]."""
        q = self.robot.check_vector(q, "q")
        placement, J, _ = self._kinematics(q, None)
        w, _, _ = self._task(placement)
        v_null, _ = self._null(q)
        c = np.linalg.solve(J @ J.T + self._damping_matrix, w - J @ v_null)
        V: np.ndarray = v_null + J.T @ c
        return V

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """(∂V/∂q) q̇, exact (module docstring)."""
        return self.value_and_rate(q, v, t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and (∂V/∂q)q̇ from one pass of the kinematics.

        With A = JJᵀ + λ²I and c = A⁻¹(w − J v_null): V = v_null + Jᵀc, and
        V̇ = v̇_null + J̇ᵀc + Jᵀċ, ċ = A⁻¹(ẇ − J̇v_null − Jv̇_null − Ȧc), Ȧ = J̇Jᵀ + JJ̇ᵀ
        (the same as differentiating J⁺ = JᵀA⁻¹, with one matrix inverse).
        """
        q = self.robot.check_vector(q, "q")
        v = self.robot.check_vector(v, "v")
        placement, J, J_dot = self._kinematics(q, v)
        w, dv_dx, error_rotation = self._task(placement)
        twist = J @ v  # [ẋ; ω]
        w_dot = dv_dx @ twist[:3]
        if error_rotation is not None:
            w_dot = np.concatenate((w_dot, -self.orientation_gain * pin.Jlog3(error_rotation) @ twist[3:]))
        v_null, dv_null = self._null(q)
        v_null_dot = dv_null * v
        A_inv = _inverse(J @ J.T + self._damping_matrix)
        c = A_inv @ (w - J @ v_null)
        JdotJT = J_dot @ J.T
        c_dot = A_inv @ (w_dot - J_dot @ v_null - J @ v_null_dot - (JdotJT + JdotJT.T) @ c)
        return v_null + J.T @ c, v_null_dot + J_dot.T @ c + J.T @ c_dot

    # ---- contour quantities of a run (q time-major)
    def frame_positions(self, q: np.ndarray) -> np.ndarray:
        """The frame's world position at each configuration (T × 3) [m]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return np.array([self.robot.frame_position(qk, self.frame) for qk in q])

    def contour_error(self, q: np.ndarray) -> np.ndarray:
        """Distance of the frame from the contour at each configuration [m]."""
        return np.array([self.contour.error(x) for x in self.frame_positions(q)])

    def contouring_speed(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The contour's speed along it (a circle: rad/s about its centre; a curve: m/s)."""
        q, v = np.atleast_2d(q), np.atleast_2d(v)
        speeds = []
        for qk, vk in zip(q, v, strict=True):
            J = self.robot.frame_jacobian(qk, self.frame)
            speeds.append(self.contour.speed_along(self.robot.frame_position(qk, self.frame), J @ vk))
        return np.array(speeds)

    def orientation_error(self, q: np.ndarray) -> np.ndarray:
        """Angle between the frame's rotation and the one held, at each configuration [rad]."""
        if self.orientation is None:
            raise InvalidParameterError("this field leaves the orientation free")
        out = []
        model, data = self.robot.model, self.robot.model.createData()
        for qk in np.atleast_2d(q):
            pin.framesForwardKinematics(model, data, self.robot.to_pinocchio(qk))
            out.append(float(np.linalg.norm(pin.log3(self.orientation @ data.oMf[self.frame_id].rotation.T))))
        return np.array(out)


def _inverse(A: np.ndarray) -> np.ndarray:
    """A⁻¹ of the symmetric positive definite A; a 3 × 3 by its adjugate (LAPACK's call costs more)."""
    if A.shape != (3, 3):
        return np.linalg.inv(A)
    (a, b, c), (_, d, e), (_, _, f) = A.tolist()
    co_a, co_b, co_c = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * co_a + b * co_b + c * co_c
    co_d, co_e, co_f = a * f - c * c, b * c - a * e, a * d - b * b
    inverse: np.ndarray = np.array([[co_a, co_b, co_c], [co_b, co_d, co_e], [co_c, co_e, co_f]]) / det
    return inverse
