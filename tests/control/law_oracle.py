"""A plain-numpy transcription of the PVFC law, Li & Horowitz (1999), written from the paper: a test oracle.

Nothing here is imported by the library: it is the independent check that the one row kernel
(:func:`pvfc.control.law._law_row`) computes the paper's equations. Each quantity is built as the
paper writes it, one matrix at a time, with the robot's own M(q), C(q, q̇) and g(q) and the field's
own ``value`` and ``rate`` (not ``value_and_rate``):

- augmented inertia and Coriolis matrices, eq. (7): M̄ = diag(M, M_F), C̄ = diag(C, 0);
- the flywheel's share of the field, eq. (11): V_F = √((2/M_F)(Ē − ½VᵀMV));
- P̄ = M̄V̄ (13), p̄ = M̄q̄̇ (12), w̄ = M̄ dV̄/dt + C̄V̄ (14), with dV_F/dt from differentiating (11)
  along the motion (Ṁ = C + Cᵀ): M_F dV_F/dt = −Vᵀ(MV̇ + CV)/V_F;
- τ̄_c = (1/2Ē)(w̄P̄ᵀ − P̄w̄ᵀ)q̄̇ (17) and τ̄_f = γ(P̄p̄ᵀ − p̄P̄ᵀ)q̄̇ with R of (22), as outer products;
- the speed regulation δP̄(ω_d − P̄ᵀq̄̇/2Ē), with the sign (46) requires (Section VI);
- friction compensation c sgn(q̇) (or c tanh(q̇/ε)), eq. (44), and g(q).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class OracleLaw(NamedTuple):
    """Every quantity of the law at one state, in Rⁿ⁺¹ (the flywheel last) unless said otherwise."""

    V_bar: np.ndarray
    P_bar: np.ndarray
    p_bar: np.ndarray
    w_bar: np.ndarray
    q_bar_dot: np.ndarray
    M_bar: np.ndarray
    C_bar: np.ndarray
    inverse_dynamics: np.ndarray
    feedback: np.ndarray
    regulation: np.ndarray
    friction: np.ndarray
    gravity: np.ndarray
    field_energy: float

    @property
    def coupling(self) -> np.ndarray:
        return self.inverse_dynamics + self.feedback

    @property
    def total(self) -> np.ndarray:
        return self.inverse_dynamics + self.feedback + self.regulation + self.friction + self.gravity


def oracle(law, q, v, flywheel_velocity: float, t: float = 0.0) -> OracleLaw:
    """The law (16)–(18), (22), (44), Section VI at (q, q̇, ẋ_F, t), from ``law``'s robot, field and gains."""
    robot, field = law.robot, law.field
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    n = robot.nv
    M, C = robot.mass_matrix(q), robot.coriolis_matrix(q, v)
    V, V_dot = np.asarray(field.value(q, t), dtype=float), np.asarray(field.rate(q, v, t), dtype=float)
    M_F, E = law.flywheel_inertia, law.energy
    M_bar = np.zeros((n + 1, n + 1))  # eq. (7)
    M_bar[:n, :n], M_bar[n, n] = M, M_F
    C_bar = np.zeros((n + 1, n + 1))
    C_bar[:n, :n] = C
    field_energy = 0.5 * V @ M @ V
    V_F = math.sqrt(2.0 / M_F * (E - field_energy))  # eq. (11)
    V_F_dot = -(V @ (M @ V_dot + C @ V)) / (M_F * V_F)  # d/dt of (11), Ṁ = C + Cᵀ
    V_bar, V_bar_dot = np.append(V, V_F), np.append(V_dot, V_F_dot)
    q_bar_dot = np.append(v, flywheel_velocity)
    P_bar = M_bar @ V_bar  # (13)
    p_bar = M_bar @ q_bar_dot  # (12)
    w_bar = M_bar @ V_bar_dot + C_bar @ V_bar  # (14)
    gamma = law.gamma(t)
    inverse_dynamics = (np.outer(w_bar, P_bar) - np.outer(P_bar, w_bar)) @ q_bar_dot / (2.0 * E)  # (17)
    R = np.outer(P_bar, p_bar) - np.outer(p_bar, P_bar)  # (22)
    feedback = gamma * R @ q_bar_dot  # (18) with R of (22)
    regulation = law.speed_gain * P_bar * (law.desired_speed - P_bar @ q_bar_dot / (2.0 * E))  # sign of (46)
    friction = np.zeros(n + 1)
    if law.friction is not None:
        c, epsilon = law.friction.coulomb, law.friction.smoothing
        friction[:n] = c * (np.tanh(v / epsilon) if epsilon > 0.0 else np.sign(v))  # (44)
    gravity = np.zeros(n + 1)
    if law.gravity_compensation:
        gravity[:n] = robot.gravity(q)
    return OracleLaw(
        V_bar,
        P_bar,
        p_bar,
        w_bar,
        q_bar_dot,
        M_bar,
        C_bar,
        inverse_dynamics,
        feedback,
        regulation,
        friction,
        gravity,
        float(field_energy),
    )
