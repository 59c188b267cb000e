"""Cartesian contours for an end-effector: bounded velocity fields v(x) on R³ that wind onto a curve.

Each contour gives ``velocity(x)``, its Jacobian ``jacobian(x) = ∂v/∂x`` (analytic, so the
joint-space field of [`TaskSpaceField`][pvfc.fields.TaskSpaceField] has an exact rate), the distance to
the curve ``error(x)`` [m] and the contouring speed ``speed_along(x, ẋ)``. A closed curve
through your points and a segment loop are in [`pvfc.fields.nearest_point`][pvfc.fields.nearest_point].

All three are bounded like the joint-space circle ([`JointCircleField`][pvfc.fields.JointCircleField]): with a
dimensionless direction u (|u| = 1 on the curve), ``v = s √2 u / √(1 + |u|²)``, so |v| ≤ √2 s everywhere and a
finite Ē suffices after any push.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from pvfc.errors import InvalidParameterError
from pvfc.jit import compiled

__all__ = ["CartesianContour", "CircleContour"]

_SQRT2 = math.sqrt(2.0)


def _bounded(u: np.ndarray, du_dx: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """V = s√2 u/√(1 + |u|²) and ∂v/∂x from ∂u/∂x."""
    norm2 = 1.0 + float(u @ u)
    factor = scale * _SQRT2 / math.sqrt(norm2)
    dv_du = factor * (np.eye(u.size) - np.outer(u, u) / norm2)
    return factor * u, dv_du @ du_dx


class CartesianContour:
    """A velocity field on R³ [m/s] whose integral curves wind onto a closed curve."""

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """v(x) [m/s]."""
        return self.velocity_and_jacobian(x)[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂v/∂x (3 × 3) [1/s]."""
        return self.velocity_and_jacobian(x)[1]

    def velocity_and_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v(x), ∂v/∂x) together (they share most of their work)."""
        raise NotImplementedError

    def stacked(self, x: np.ndarray) -> np.ndarray:
        """[v(x); ∂v/∂x] as one 4 × 3 array: what a task-space field's kernel takes."""
        velocity, jacobian = self.velocity_and_jacobian(x)
        stacked: np.ndarray = np.vstack((velocity, jacobian)).astype(float)
        return stacked

    def error(self, x: np.ndarray) -> float:
        """Distance from x to the curve [m]."""
        raise NotImplementedError

    def speed_along(self, x: np.ndarray, x_dot: np.ndarray) -> float:
        """Contouring speed at x moving at ẋ."""
        raise NotImplementedError

    def points(self, count: int = 200) -> np.ndarray:
        """Points on the curve (count × 3) [m], for drawing it."""
        raise NotImplementedError


class CircleContour(CartesianContour):
    """A circle of radius r about ``center`` in the plane normal to ``normal``, at angular speed ω.

    In the plane's frame (e₁, e₂, n) with y = in-plane offset / r and z = out-of-plane offset / r:
    ``u = σ[−y₂, y₁] + k(1 − |y|²)y − k_n z n``; on the circle |u| = 1 and the point moves at
    ω r [m/s], i.e. angular contouring speed |ω| [rad/s] about the centre (σ = sign ω,
    counter-clockwise about ``normal``).

    Args:
        center: [m] ([`centre`][pvfc.fields.contours.CircleContour.centre] is the same).
        radius: r [m].
        normal: the plane's normal (a horizontal circle: (0, 0, 1)).
        speed: ω [rad/s].
        normal_gain: k, the in-plane pull.
        plane_gain: k_n, the pull into the plane.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        *,
        speed: float = 1.0,
        normal_gain: float = 2.0,
        plane_gain: float = 2.0,
    ) -> None:
        if not (0.0 < radius < math.inf) or speed == 0.0 or not math.isfinite(speed):
            raise InvalidParameterError(
                f"radius = {radius} m and speed = {speed} rad/s: expected a finite radius > 0 and a finite speed != 0"
            )
        centre = np.asarray(center, dtype=float)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise InvalidParameterError(f"center = {centre.tolist()}; expected 3 finite coordinates [m]")
        n = np.asarray(normal, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or not np.linalg.norm(n) > 0.0:
            raise InvalidParameterError(f"normal = {n.tolist()}: expected a non-zero vector")
        n = n / np.linalg.norm(n)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = helper - (helper @ n) * n
        e1 /= np.linalg.norm(e1)
        self.basis = np.array([e1, np.cross(n, e1), n])  # rows: e₁, e₂, n
        self.center = np.asarray(center, dtype=float)
        self.radius = float(radius)
        self.speed = float(speed)
        self.normal_gain = float(normal_gain)
        self.plane_gain = float(plane_gain)
        self._sense = math.copysign(1.0, speed)

    @property
    def centre(self) -> np.ndarray:
        """`center`, spelled the British way."""
        return self.center

    def velocity_and_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: D102
        stacked = self.stacked(x)
        return stacked[0], stacked[1:]

    def stacked(self, x: np.ndarray) -> np.ndarray:  # noqa: D102
        out = np.empty((4, 3))  # this runs at every control step of a task-space field: one kernel
        compiled(_circle_kernel)(
            np.asarray(x, dtype=float),
            self.center,
            self.basis,
            self.radius,
            self.speed,
            self.normal_gain,
            self.plane_gain,
            out,
        )
        return out

    def error(self, x: np.ndarray) -> float:  # noqa: D102
        y1, y2, z = self.basis @ (np.asarray(x, dtype=float) - self.center)
        return math.hypot(math.hypot(y1, y2) - self.radius, z)

    def speed_along(self, x: np.ndarray, x_dot: np.ndarray) -> float:
        """Angular speed about the centre, in the plane [rad/s] (the paper's ω of Section VI)."""
        d = self.basis[:2] @ (np.asarray(x, dtype=float) - self.center)
        d_dot = self.basis[:2] @ np.asarray(x_dot, dtype=float)
        return float(d[0] * d_dot[1] - d[1] * d_dot[0]) / float(d @ d) * self._sense

    def points(self, count: int = 200) -> np.ndarray:  # noqa: D102
        angle = np.linspace(0.0, 2.0 * math.pi, count)
        points: np.ndarray = self.center + self.radius * (
            np.outer(np.cos(angle), self.basis[0]) + np.outer(np.sin(angle), self.basis[1])
        )
        return points


def _circle_kernel(
    x: np.ndarray,
    center: np.ndarray,
    basis: np.ndarray,
    radius: float,
    speed: float,
    normal_gain: float,
    plane_gain: float,
    out: np.ndarray,
) -> None:
    """``out`` (4 × 3) ← [v(x); ∂v/∂x] of `CircleContour`, worked in the plane's frame.

    The plane's frame is ``basis``' rows, B. B is orthonormal, so |u| is the same in either frame; v = Bᵀ(f u) and ∂v/∂x = (f/r) Bᵀ G B
    with f = |ω| r √2/√(1 + |u|²) and G = (I − u uᵀ/(1 + |u|²)) ∂u/∂y. A kernel
    ([`compiled`][pvfc.jit.compiled]).
    """
    y = np.zeros(3)  # (y₁, y₂, z): in-plane offset / r, out-of-plane offset / r
    for a in range(3):
        for b in range(3):
            y[a] += basis[a, b] * (x[b] - center[b])
        y[a] /= radius
    k, kn, sigma = normal_gain, plane_gain, math.copysign(1.0, speed)
    radial = k * (1.0 - y[0] * y[0] - y[1] * y[1])
    u = np.array([-sigma * y[1] + radial * y[0], sigma * y[0] + radial * y[1], -kn * y[2]])
    du_dy = np.zeros((3, 3))
    du_dy[0, 0], du_dy[0, 1] = radial - 2.0 * k * y[0] * y[0], -sigma - 2.0 * k * y[0] * y[1]
    du_dy[1, 0], du_dy[1, 1] = sigma - 2.0 * k * y[0] * y[1], radial - 2.0 * k * y[1] * y[1]
    du_dy[2, 2] = -kn
    norm2 = 1.0 + u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    factor = abs(speed) * radius * _SQRT2 / math.sqrt(norm2)
    GB = np.zeros((3, 3))  # G B
    for j in range(3):
        along = (u[0] * du_dy[0, j] + u[1] * du_dy[1, j] + u[2] * du_dy[2, j]) / norm2
        for a in range(3):
            for d in range(3):
                GB[a, d] += (du_dy[a, j] - u[a] * along) * basis[j, d]
    out[:] = 0.0
    for c in range(3):
        for a in range(3):
            out[0, c] += basis[a, c] * u[a] * factor
            for d in range(3):
                out[1 + c, d] += basis[a, c] * GB[a, d] * (factor / radius)
