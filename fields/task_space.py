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
[`TaskSpaceField.value_and_rate`][pvfc.fields.task_space.TaskSpaceField.value_and_rate]), ẇ = (∂v/∂x) ẋ and
d/dt log₃(R_d Rᵀ) = −Jlog₃(R_d Rᵀ) ω (ẋ, ω from J q̇).

One pass of Pinocchio's kinematics gives the frame's pose, J and J̇; the contour gives w and
the pieces of ẇ, a small kernel log₃ and Jlog₃ of the orientation error (Pinocchio's own
formulas); the rest (the pull, A's Cholesky factor, two solves, V and V̇) is one kernel
([`compiled`][pvfc.jit.compiled]).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pvfc.arguments import finite_array, finite_number
from pvfc.errors import InvalidParameterError, ReachWarning
from pvfc.jit import compiled
from pvfc.model.reach import reach

from .contours import CartesianContour
from .field import ContourField

if TYPE_CHECKING:
    from pvfc.model.robot import Robot

__all__ = ["TaskSpaceField"]

WORLD = pin.LOCAL_WORLD_ALIGNED


class TaskSpaceField(ContourField):
    """A Cartesian contour for one frame of a robot, as a joint-space field (module docstring).

    Args:
        robot: the [`pvfc.Robot`][pvfc.Robot] whose frame follows the contour.
        frame: the frame (URDF link or joint name), e.g. ``"panda_hand"`` or ``"tool0"``.
        contour: a [`CartesianContour`][pvfc.fields.CartesianContour] (circle, closed curve, segment loop).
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
        # λ > 0 keeps J⁺ bounded at singularities
        self.damping = finite_number("TaskSpaceField: damping λ", damping, positive=True, unit="m/rad")
        self.robot = robot
        self.dimension = robot.nv
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.contour = contour
        _warn_if_out_of_reach(robot, frame, self.frame_id, contour)
        self.orientation = (
            None if orientation is None else _rotation("TaskSpaceField: orientation", orientation)
        )
        self.orientation_gain = finite_number(
            "TaskSpaceField: orientation_gain", orientation_gain, nonnegative=True, unit="1/s"
        )
        if posture is None:
            finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
            posture = np.where(finite, 0.5 * (robot.lower + robot.upper), 0.0)
        self.posture = robot.check_vector(posture, "posture")
        self.posture_gain = finite_number(
            "TaskSpaceField: posture_gain", posture_gain, nonnegative=True, unit="1/s"
        )
        # s divides the pull's argument: 0 would make it NaN
        self.posture_speed = finite_number(
            "TaskSpaceField: posture_speed", posture_speed, positive=True, unit="rad/s"
        )
        self._rows = 3 if self.orientation is None else 6
        self._data = robot.model.createData()  # the field's own workspace: the controller's stays intact
        self._no_rotation = (np.zeros(3), np.zeros((3, 3)))  # log₃, Jlog₃ where the orientation is free
        self._rotation = (np.empty(3), np.empty((3, 3)))  # log₃, Jlog₃ of the held orientation's error

    @functools.cached_property
    def _kernel(self) -> Callable[..., None]:
        global _SOLVE
        _SOLVE = compiled(_solve_kernel)
        return compiled(_task_space_kernel)

    @functools.cached_property
    def _log_kernel(self) -> Callable[..., bool]:
        return compiled(_rotation_error_kernel)

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(q) = J⁺w + (I − J⁺J)v_null = v_null + Jᵀc with c = A⁻¹(w − J v_null) [rad/s]."""
        return self.value_and_rate(self.robot.check_vector(q, "q"), np.zeros(self.robot.nv), t)[0]

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """(∂V/∂q) q̇, exact (module docstring)."""
        robot = self.robot
        return self.value_and_rate(robot.check_vector(q, "q"), robot.check_vector(v, "v"), t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and (∂V/∂q)q̇ from one pass of the kinematics.

        With A = JJᵀ + λ²I and c = A⁻¹(w − J v_null): V = v_null + Jᵀc, and
        V̇ = v̇_null + J̇ᵀc + Jᵀċ, ċ = A⁻¹(ẇ − J̇v_null − Jv̇_null − Ȧc), Ȧ = J̇Jᵀ + JJ̇ᵀ
        (the same as differentiating J⁺ = JᵀA⁻¹, with one Cholesky factor of A for both solves).

        q and q̇ are checked unless they are float arrays of the robot's size already, as the
        controller passes them (it has checked them); as with any field, nan in gives nan out.
        """
        robot = self.robot
        if not (_is_vector(q, robot.nv) and _is_vector(v, robot.nv)):
            q, v = robot.check_vector(q, "q"), robot.check_vector(v, "v")
        return self.mapped(q, v, self.contour.stacked)

    def mapped(
        self, q: np.ndarray, v: np.ndarray, task_velocity: Callable[[np.ndarray], np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """V and V̇ for any task velocity: ``task_velocity(x)`` gives [w(x); ∂w/∂x] (4 × 3) at the frame's x.

        A fifth row, when given, is added to ẇ: the part of the task velocity's rate that does not
        come from the frame's motion (a suspended field's ∂w/∂s ṡ). q and q̇ are checked already.
        """
        robot = self.robot
        model, data, frame = robot.model, self._data, self.frame_id
        pin.computeJointJacobiansTimeVariation(model, data, robot.to_pinocchio(q), v)
        pose = pin.updateFramePlacement(model, data, frame).homogeneous
        J = pin.getFrameJacobian(model, data, frame, WORLD)
        J_dot = pin.getFrameJacobianTimeVariation(model, data, frame, WORLD)
        if self.orientation is None:
            log_error, log_jacobian = self._no_rotation
        else:
            log_error, log_jacobian = self._rotation
            if not self._log_kernel(self.orientation, pose, log_error, log_jacobian):
                error_rotation = self.orientation.dot(pose[:3, :3].T)  # R_d Rᵀ, turned by about π
                log_error, log_jacobian = pin.log3(error_rotation), pin.Jlog3(error_rotation)
        rows = np.empty((2, robot.nv))  # V, V̇: filled by the kernel
        self._kernel(
            J,
            J_dot,
            q,
            v,
            self._rows,
            task_velocity(pose[:3, 3]),
            log_error,
            log_jacobian,
            self.orientation_gain,
            self.posture,
            self.posture_gain,
            self.posture_speed,
            self.damping,
            rows,
        )
        return rows[0], rows[1]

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


#: how far from orthonormal (|RᵀR − I|, |det R − 1|) a held orientation may be: a rotation read
#: from a file or a pose printed to six digits, not a scaled or skewed matrix
ROTATION_TOLERANCE = 1e-6


def _rotation(name: str, value: ArrayLike) -> np.ndarray:
    """``value`` as a 3 × 3 rotation matrix, refused by ``name`` unless it is one (to `ROTATION_TOLERANCE`).

    log₃ of a matrix that is not a rotation is not an orientation error: the field would steer
    the frame to no orientation at all.
    """
    R = finite_array(name, value, (3, 3), "a 3 × 3 rotation matrix of finite numbers")
    orthogonality = float(np.abs(R.T @ R - np.eye(3)).max())
    determinant = float(np.linalg.det(R))
    if orthogonality > ROTATION_TOLERANCE or abs(determinant - 1.0) > ROTATION_TOLERANCE:
        raise InvalidParameterError(
            f"{name} = {R.tolist()} is not a rotation (|RᵀR − I| = {orthogonality:.3g}, det R = {determinant:.6g}); "
            f"expected an orthonormal matrix with det +1, to {ROTATION_TOLERANCE:g}"
        )
    return R


def _warn_if_out_of_reach(robot: Robot, frame: str, frame_id: int, contour: CartesianContour) -> None:
    """A `ReachWarning` where a point of the contour lies beyond the farthest the frame can be ([`reach`][pvfc.model.reach.reach])."""
    try:
        points = np.asarray(contour.points(), dtype=float)
    except NotImplementedError:  # a contour of your own need not be drawable: nothing to check it by
        return
    centre, radius = reach(robot.model, frame_id)
    distances = np.linalg.norm(points - centre, axis=1)
    farthest = int(np.argmax(distances))
    if distances[farthest] > radius + 1e-9:
        warnings.warn(
            ReachWarning(
                f"TaskSpaceField: the contour's point {np.round(points[farthest], 4).tolist()} is "
                f"{distances[farthest]:.3f} m from the first moving joint of '{robot.name}' at "
                f"{np.round(centre, 4).tolist()}, beyond the {radius:.3f} m its links can stretch to '{frame}': "
                "the frame cannot follow the contour there (move or shrink it)"
            ),
            stacklevel=3,
        )


def _is_vector(x: object, n: int) -> bool:
    """Whether x is a float array of n entries (what a controller passes, checked)."""
    return type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,)


_EPS = float(np.finfo(float).eps)
_PRECISION_2 = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()
_PRECISION_3 = _EPS ** (1.0 / 4.0)  # and precision<3>()


def _rotation_error_kernel(
    held: np.ndarray, pose: np.ndarray, log_error: np.ndarray, log_jacobian: np.ndarray
) -> bool:
    """log₃(R_d Rᵀ) and Jlog₃(R_d Rᵀ) as Pinocchio computes them (spatial/log.hxx), R = pose[:3, :3].

    The nominal branch of Pinocchio's ``log3`` and its ``Jlog3``, on the product itself (Pinocchio
    first renormalizes it: the results differ by rounding). Returns False, writing nothing useful,
    where the rotation is within Pinocchio's precision of a half turn: the caller then asks
    Pinocchio (its singular branch). A kernel ([`compiled`][pvfc.jit.compiled]): it replaces
    two Pinocchio calls and a numpy product.
    """
    E = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            E[a, b] = held[a, 0] * pose[b, 0] + held[a, 1] * pose[b, 1] + held[a, 2] * pose[b, 2]
    trace = E[0, 0] + E[1, 1] + E[2, 2]
    cos_value = min(1.0, 0.5 * (trace - 1.0))  # rounding can put the trace above 3 (Pinocchio renormalizes)
    if cos_value < -1.0 + _PRECISION_2:
        return False
    expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
    theta = math.acos(cos_value) if trace <= 3.0 - _PRECISION_2 else expansion
    a0, a1, a2 = 0.5 * (E[2, 1] - E[1, 2]), 0.5 * (E[0, 2] - E[2, 0]), 0.5 * (E[1, 0] - E[0, 1])
    if theta >= _PRECISION_2:
        t = theta / math.sin(theta)
    else:
        squared = a0 * a0 + a1 * a1 + a2 * a2
        t = 1.0 + squared / 6.0 + squared * squared * 3.0 / 40.0
    w0, w1, w2 = t * a0, t * a1, t * a2
    log_error[0], log_error[1], log_error[2] = w0, w1, w2
    # Jlog₃ = α ωωᵀ + d I + [ω/2]×
    st, ct = math.sin(theta), math.cos(theta)
    if theta < _PRECISION_3:
        alpha, diagonal = 1.0 / 12.0 + theta * theta / 720.0, 0.5 * (2.0 - theta * theta / 6.0)
    else:
        st_1mct = st / (1.0 - ct)
        alpha, diagonal = 1.0 / (theta * theta) - st_1mct / (2.0 * theta), 0.5 * (theta * st_1mct)
    w = (w0, w1, w2)
    for a in range(3):
        for b in range(3):
            log_jacobian[a, b] = alpha * w[a] * w[b]
        log_jacobian[a, a] += diagonal
    log_jacobian[0, 1] -= 0.5 * w2
    log_jacobian[0, 2] += 0.5 * w1
    log_jacobian[1, 0] += 0.5 * w2
    log_jacobian[1, 2] -= 0.5 * w0
    log_jacobian[2, 0] -= 0.5 * w1
    log_jacobian[2, 1] += 0.5 * w0
    return True


def _task_space_kernel(
    J: np.ndarray,
    J_dot: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    rows: int,
    contour: np.ndarray,
    log_error: np.ndarray,
    log_jacobian: np.ndarray,
    orientation_gain: float,
    posture: np.ndarray,
    posture_gain: float,
    posture_speed: float,
    damping: float,
    out: np.ndarray,
) -> None:
    """``out`` (2 × n) ← [V; V̇] of `TaskSpaceField.value_and_rate`, from the frame's J and J̇ (6 × n).

    ``rows`` of the task are used: 3 (position) or 6 (orientation too, from ``log_error`` =
    log₃(R_d Rᵀ) and ``log_jacobian`` = Jlog₃(R_d Rᵀ)); ``contour`` holds the contour's v(x) and
    ∂v/∂x ([`stacked`][pvfc.fields.contours.CartesianContour.stacked]), and optionally a fifth row
    added to ẇ ([`TaskSpaceField.mapped`][pvfc.fields.task_space.TaskSpaceField.mapped]). A kernel
    ([`compiled`][pvfc.jit.compiled]): plain loops over the r ≤ 6 task rows and n joints.
    """
    n = q.shape[0]
    # out's rows V, V̇ start as the pull v_null and its rate
    for j in range(n):
        z = math.tanh(posture_gain * (q[j] - posture[j]) / posture_speed)
        out[0, j] = -posture_speed * z
        out[1, j] = -posture_gain * (1.0 - z * z) * v[j]
    # the twist [ẋ; ω] = Jq̇, A = JJᵀ + λ²I, B = J̇Jᵀ (so Ȧ = B + Bᵀ), and the right-hand sides
    # w − J v_null and ẇ − J̇ v_null − J v̇_null
    twist = np.zeros(rows)
    A = np.empty((rows, rows))
    B = np.empty((rows, rows))
    rhs = np.empty((2, rows))
    for a in range(rows):
        twist_a = rhs_a = rhs_dot_a = 0.0
        for j in range(n):
            twist_a += J[a, j] * v[j]
            rhs_a -= J[a, j] * out[0, j]
            rhs_dot_a -= J_dot[a, j] * out[0, j] + J[a, j] * out[1, j]
        twist[a], rhs[0, a], rhs[1, a] = twist_a, rhs_a, rhs_dot_a
        for b in range(rows):
            A_ab = B_ab = 0.0
            for j in range(n):
                A_ab += J[a, j] * J[b, j]
                B_ab += J_dot[a, j] * J[b, j]
            A[a, b], B[a, b] = A_ab, B_ab
        A[a, a] += damping * damping
    # w = [v(x); k_o log₃(R_d Rᵀ)], ẇ = [(∂v/∂x)ẋ (+ contour's fifth row); −k_o Jlog₃(R_d Rᵀ) ω]
    for a in range(3):
        rhs[0, a] += contour[0, a]
        if contour.shape[0] > 4:
            rhs[1, a] += contour[4, a]
        for b in range(3):
            rhs[1, a] += contour[1 + a, b] * twist[b]
    for a in range(3, rows):
        rhs[0, a] += orientation_gain * log_error[a - 3]
        for b in range(3):
            rhs[1, a] -= orientation_gain * log_jacobian[a - 3, b] * twist[3 + b]
    _SOLVE(A, B, rhs, rows)
    # V = v_null + Jᵀc, V̇ = v̇_null + J̇ᵀc + Jᵀċ
    for j in range(n):
        for a in range(rows):
            out[0, j] += J[a, j] * rhs[0, a]
            out[1, j] += J_dot[a, j] * rhs[0, a] + J[a, j] * rhs[1, a]


def _solve_kernel(A: np.ndarray, B: np.ndarray, rhs: np.ndarray, rows: int) -> None:
    """``rhs`` ← [c; ċ] with c = A⁻¹rhs₀ and ċ = A⁻¹(rhs₁ − (B + Bᵀ)c), factoring A in place. A kernel.

    A = JJᵀ + λ²I is symmetric positive definite (λ > 0), so its Cholesky factor exists; one factor
    serves both solves.
    """
    # A = LLᵀ (Cholesky; A is symmetric positive definite, λ > 0), L in A's lower triangle
    for a in range(rows):
        for b in range(a + 1):
            s = A[a, b]
            for k in range(b):
                s -= A[a, k] * A[b, k]
            A[a, b] = math.sqrt(s) if a == b else s / A[b, b]
    # c = A⁻¹rhs₀, then ċ = A⁻¹(rhs₁ − Ȧc): two solves with the one factor, each L then Lᵀ
    for k in range(2):
        if k == 1:
            for a in range(rows):
                for b in range(rows):
                    rhs[1, a] -= (B[a, b] + B[b, a]) * rhs[0, b]
        for a in range(rows):
            s = rhs[k, a]
            for b in range(a):
                s -= A[a, b] * rhs[k, b]
            rhs[k, a] = s / A[a, a]
        for a in range(rows - 1, -1, -1):
            s = rhs[k, a]
            for b in range(a + 1, rows):
                s -= A[b, a] * rhs[k, b]
            rhs[k, a] = s / A[a, a]


#: the solve _task_space_kernel calls: the function itself until TaskSpaceField._kernel puts its
#: compiled form here, before _task_space_kernel compiles (numba reads the globals a kernel calls
#: when it compiles it)
_SOLVE: Callable[..., None] = _solve_kernel
