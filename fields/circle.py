"""Joint-space circle contour (Section VI): follow a circle in the plane of two joints."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from pvfc.arguments import brief, finite_array, finite_number, whole_number
from pvfc.errors import InvalidParameterError

from .field import ContourField

__all__ = ["JointCircleField"]

_SQRT2 = math.sqrt(2.0)


class JointCircleField(ContourField):
    """A bounded, smooth field whose integral curves wind onto a circle in (q_i, q_j).

    With ``x = (q_ij − c)/r`` and ``u = σ[−x₂, x₁] + k(1 − |x|²)x`` (σ = sign of the speed),
    ``V_ij = |ω| r √2 · u / √(1 + |u|²)``. On the circle |u| = 1, so ``q̇ = V`` goes round at the
    angular contouring speed |ω| [rad/s]; off it the normal term k(1 − |x|²)x pulls toward it;
    everywhere |V_ij| ≤ √2 |ω| r, so a finite Ē suffices after any push in that plane (a circle
    field whose normal term grows with the distance makes every finite Ē fail).

    Other joints, if any, are pulled to ``rest`` by the linear field ``−g (q − rest)``
    (``g = rest_gain``): unlike the circle part it grows with the distance, so choose Ē for the
    region those joints may be pushed to ([`pvfc.suggest_energy`][pvfc.suggest_energy]).

    Args:
        dimension: number of coordinates n (≥ 2).
        joints: the two coordinates (i, j) spanning the circle's plane.
        center: circle center c in (q_i, q_j) [rad] (``centre=`` is accepted too).
        radius: r [rad].
        speed: ω, angular contouring speed on the circle [rad/s]; > 0 anticlockwise in (q_i, q_j).
        normal_gain: k, rate of convergence onto the circle per unit contouring speed.
        rest: posture of the other coordinates (default 0).
        rest_gain: speed gain of the other coordinates' regulation [1/s].
    """

    def __init__(
        self,
        dimension: int = 2,
        joints: tuple[int, int] = (0, 1),
        center: ArrayLike = (0.0, 0.0),
        radius: float = 1.0,
        speed: float = 1.0,
        normal_gain: float = 1.0,
        rest: ArrayLike | None = None,
        rest_gain: float = 1.0,
        *,
        centre: ArrayLike | None = None,
    ) -> None:
        dimension = whole_number("JointCircleField: dimension", dimension, minimum=2)
        if (
            not isinstance(joints, tuple | list)
            or len(joints) != 2
            or not all(isinstance(j, int | np.integer) and not isinstance(j, bool) for j in joints)
            or len(set(joints)) != 2
            or not all(0 <= j < dimension for j in joints)
        ):
            raise InvalidParameterError(
                f"JointCircleField: joints = {brief(joints)}; expected two distinct coordinates of 0..{dimension - 1}"
            )
        self.dimension = self._n = dimension
        self.joints = (int(joints[0]), int(joints[1]))
        self.center = finite_array(
            "JointCircleField: center",
            center if centre is None else centre,
            (2,),
            "2 finite coordinates (q_i, q_j) [rad]",
        )
        self.radius = finite_number("JointCircleField: radius", radius, positive=True, unit="rad")
        self.speed = finite_number("JointCircleField: speed", speed, unit="rad/s")
        if self.speed == 0.0:
            raise InvalidParameterError(
                "JointCircleField: speed = 0; expected a contouring speed != 0 (its sign sets the direction) [rad/s]"
            )
        # k < 0 would push the curves off the circle (|x| = 1 repelling): the field would not track it
        self.normal_gain = finite_number("JointCircleField: normal_gain", normal_gain, nonnegative=True)
        self._sense = math.copysign(1.0, speed)
        self._scale = abs(speed) * self.radius * _SQRT2
        self._others = [k for k in range(dimension) if k not in self.joints]
        try:
            self.rest = np.zeros(len(self._others)) if rest is None else np.array(rest, dtype=float)
        except (TypeError, ValueError):
            self.rest = np.array([np.nan])  # refused just below, by the value given
        if self.rest.ndim == 0:  # one posture for every other coordinate
            self.rest = np.full(len(self._others), float(self.rest))
        if self.rest.shape != (len(self._others),) or not np.all(np.isfinite(self.rest)):
            raise InvalidParameterError(
                f"JointCircleField: rest = {brief(rest)}; expected {len(self._others)} finite positions, one per "
                f"coordinate off the circle's joints {self.joints} (coordinates {self._others})"
            )
        self.rest_gain = finite_number("JointCircleField: rest_gain", rest_gain, nonnegative=True, unit="1/s")
        # what value_and_rate reads, as center and rest are at construction: floats, one whole vector
        self._center = (float(self.center[0]), float(self.center[1]))
        self._rest_all = np.zeros(self._n)  # the rest posture on every coordinate (the circle's two unused)
        self._rest_all[self._others] = self.rest

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(q): the normalized circle field on (q_i, q_j), regulation on the other coordinates."""
        return self.value_and_rate(q, np.zeros(self._n), t)[0]

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V̇ = s[u̇ − u(u·u̇)/(1 + |u|²)]/√(1 + |u|²), u̇ = σΩẋ + k(1 − |x|²)ẋ − 2k(x·ẋ)x."""
        return self.value_and_rate(q, v, t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and V̇ from one pass: the circle's two coordinates in floats, the rest as arrays.

        The other coordinates' regulation ``−g(q − rest)`` is taken on every coordinate and the
        circle's two entries overwritten: two whole-array operations cost less than indexing.
        """
        i, j = self.joints
        r, k, sense = self.radius, self.normal_gain, self._sense
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        q_list, v_list = q.tolist(), v.tolist()
        x0, x1 = (q_list[i] - self._center[0]) / r, (q_list[j] - self._center[1]) / r
        xd0, xd1 = v_list[i] / r, v_list[j] / r
        radial = k * (1.0 - x0 * x0 - x1 * x1)
        u0, u1 = -sense * x1 + radial * x0, sense * x0 + radial * x1
        k2xxd = 2.0 * k * (x0 * xd0 + x1 * xd1)
        ud0 = -sense * xd1 + radial * xd0 - k2xxd * x0
        ud1 = sense * xd0 + radial * xd1 - k2xxd * x1
        norm2 = 1.0 + u0 * u0 + u1 * u1
        factor = self._scale / math.sqrt(norm2)
        along = (u0 * ud0 + u1 * ud1) / norm2
        V = -self.rest_gain * (q - self._rest_all)
        V_dot = -self.rest_gain * v
        V[i], V[j] = factor * u0, factor * u1
        V_dot[i], V_dot[j] = factor * (ud0 - u0 * along), factor * (ud1 - u1 * along)
        return V, V_dot

    # ---- contour quantities (Section VI, Figs. 10–13)
    @property
    def centre(self) -> np.ndarray:
        """`center`, spelled the British way."""
        return self.center

    def contour_radius(self, q: np.ndarray) -> np.ndarray:
        """Distance |q_ij − c| from the centre [rad]; q may be one configuration or time-major (T, n)."""
        q = np.asarray(q, dtype=float)
        d = q[..., list(self.joints)] - self.center
        radius: np.ndarray = np.sqrt(np.sum(d * d, axis=-1))
        return radius

    def contour_error(self, q: np.ndarray) -> np.ndarray:
        """Contour (radial) error |q_ij − c| − r [rad], Fig. 1's contouring error."""
        error: np.ndarray = self.contour_radius(q) - self.radius
        return error

    def contouring_speed(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """ω = |q̇_ij| / |q_ij − c| [rad/s]; the paper's √(q̇ᵀq̇ / qᵀq) for a circle at the origin."""
        v = np.asarray(v, dtype=float)
        vij = v[..., list(self.joints)]
        speed: np.ndarray = np.sqrt(np.sum(vij * vij, axis=-1)) / self.contour_radius(q)
        return speed
