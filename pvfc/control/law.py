"""The PVFC law, Sections III–IV and VI of Li & Horowitz (1999): a pure function of the state.

Augmented system (6)–(8): the robot's n coordinates plus a fictitious flywheel of inertia M_F,
``M̄ = diag(M, M_F)``, ``C̄ = diag(C, 0)``. Augmented field (10)–(11): ``V̄ = [V; V_F]`` with
``V_F = √((2/M_F)(Ē − ½VᵀMV))`` so that ``½V̄ᵀM̄V̄ = Ē`` (9). With ``P̄ = M̄V̄``, ``p̄ = M̄q̄̇`` and
``w̄ = M̄ dV̄/dt + C̄V̄`` (12)–(15), the coupling law (16) is

    τ̄ = (1/2Ē)(w̄P̄ᵀ − P̄w̄ᵀ) q̄̇ + γ (P̄p̄ᵀ − p̄P̄ᵀ) q̄̇,

with the skew-symmetric ``R = P̄p̄ᵀ − p̄P̄ᵀ`` of eq. (22) in the second term. (Eq. (18) as printed
reads ``P̄P̄ᵀ − p̄P̄ᵀ``, which is not skew symmetric: (23), (32) and Theorem 1 rest on (22).)
Both terms do zero power, ``q̄̇ᵀτ̄ = 0``: the controller stores and releases energy, never makes it.

Optional terms, each doing work on purpose: speed regulation (Section VI, sign derived from
(46), not the printed (45); see :meth:`PVFC.terms`), friction compensation (44), gravity
compensation ``τ += g(q)``.

:class:`PVFCLaw` holds the law and nothing that changes: every method is a pure function of its
arguments. The flywheel's state lives in :class:`~pvfc.control.fixed_rate.FixedRateFlywheel`
(fixed-rate loops) or in the integrator (continuous time); :class:`~pvfc.PVFC` puts the two
together as a :class:`~pvfc.control.Controller`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pvfc.fields import VelocityField

from ..arguments import finite_number
from ..errors import DimensionError, EnergyTooLowError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from .friction import FrictionCompensation
from .schedule import PiecewiseConstant, as_schedule

__all__ = [
    "AugmentedQuantities",
    "PVFCLaw",
    "Saturation",
    "SaturatedTorque",
    "TorqueParts",
    "TorqueTerms",
    "saturation_scale",
]


@dataclass(frozen=True)
class AugmentedQuantities:
    """The augmented system's quantities at one state, eqs. (9)–(15); vectors in Rⁿ⁺¹.

    Attributes:
        q: the configuration, as checked.
        V_bar: augmented desired velocity [V; V_F], eqs. (10)–(11).
        P_bar: desired momentum M̄V̄, eq. (13).
        p_bar: momentum M̄q̄̇, eq. (12).
        w_bar: M̄ dV̄/dt + C̄V̄, eq. (14); its flywheel entry is M_F dV_F/dt = −Vᵀw / V_F.
        q_bar_dot: augmented velocity [q̇; flywheel velocity].
        M_bar: augmented inertia diag(M, M_F).
        kinetic_energy: k̄ = ½q̄̇ᵀM̄q̄̇, eq. (8) [J].
        field_energy: ½VᵀMV, the robot's share of Ē on the field [J].
    """

    q: np.ndarray
    V_bar: np.ndarray
    P_bar: np.ndarray
    p_bar: np.ndarray
    w_bar: np.ndarray
    q_bar_dot: np.ndarray
    M_bar: np.ndarray
    kinetic_energy: float
    field_energy: float


@dataclass(frozen=True)
class TorqueTerms:
    """The parts of τ̄ ∈ Rⁿ⁺¹, so the energy each one puts in can be accounted for [N·m].

    Attributes:
        inverse_dynamics: τ̄_c = (1/2Ē)(w̄P̄ᵀ − P̄w̄ᵀ)q̄̇, eq. (17); zero power.
        feedback: τ̄_f = γ(P̄p̄ᵀ − p̄P̄ᵀ)q̄̇, eqs. (18), (22); zero power.
        regulation: δP̄[ω_d − P̄ᵀq̄̇/(2Ē)], Section VI; power δ(P̄ᵀq̄̇)(ω_d − P̄ᵀq̄̇/2Ē).
        friction: c sgn(q̇), eq. (44), on the robot's coordinates; power Σcᵢ|q̇ᵢ| ≥ 0.
        gravity: g(q) on the robot's coordinates (cancels the plant's gravity).
    """

    inverse_dynamics: np.ndarray
    feedback: np.ndarray
    regulation: np.ndarray
    friction: np.ndarray
    gravity: np.ndarray

    @property
    def coupling(self) -> np.ndarray:
        """τ̄_c + τ̄_f, the coupling law (16)."""
        coupling: np.ndarray = self.inverse_dynamics + self.feedback
        return coupling

    @property
    def total(self) -> np.ndarray:
        """Everything the controller applies."""
        total: np.ndarray = (
            self.inverse_dynamics + self.feedback + self.regulation + self.friction + self.gravity
        )
        return total


class TorqueParts(NamedTuple):
    """The parts of τ̄ before saturation [N·m].

    Attributes:
        coupling: the law (16) ∈ Rⁿ⁺¹ (flywheel entry last); zero power.
        regulation: the speed-regulation term ∈ Rⁿ⁺¹, or None when δ = 0.
        friction: the compensation of eq. (44) ∈ Rⁿ, or None when off.
        gravity: g(q) ∈ Rⁿ, or None when off.
    """

    coupling: np.ndarray
    regulation: np.ndarray | None
    friction: np.ndarray | None
    gravity: np.ndarray | None


class SaturatedTorque(NamedTuple):
    """τ̄ ∈ Rⁿ⁺¹ as applied, and the factor s ∈ [0, 1] its coupling and regulation were scaled by."""

    tau_bar: np.ndarray
    scale: float


class Saturation(NamedTuple):
    """The result of :func:`saturation_scale`: the factor s, and the compensation clipped to the limits."""

    scale: float
    compensation: np.ndarray | None


class _Evaluation(NamedTuple):
    """What :meth:`PVFCLaw.torque`, :meth:`~PVFCLaw.terms` and :meth:`~PVFCLaw.augmented` share at one state."""

    q: np.ndarray
    q_pin: np.ndarray  # Pinocchio's configuration vector of q
    v: np.ndarray
    vF: float  # flywheel velocity ẋ_F
    M: np.ndarray
    V: np.ndarray
    VF: float  # V_F of eq. (11)
    MX: np.ndarray  # rows [MV; w; Mv], w of eq. (14) (robot part)
    wF: float  # M_F dV_F/dt
    vMV: float  # q̇ᵀMV
    vw: float  # q̇ᵀw
    vMv: float  # q̇ᵀMq̇
    field_energy: float  # ½VᵀMV


class PVFCLaw:
    """The passive velocity field control law for a robot and a velocity field (pure; module docstring).

    Args:
        robot: the controller's model of the robot.
        field: the desired velocity field V(q[, t]), a :class:`~pvfc.fields.VelocityField`.
        flywheel_inertia: M_F > 0 of the fictitious flywheel, eq. (6) [kg·m²]. It only scales the
            flywheel's coordinate: the robot's closed-loop motion does not depend on it.
        energy: Ē > 0, the augmented kinetic energy on the field, eq. (9) [J]; must exceed
            ½VᵀM(q)V wherever the robot goes (:func:`pvfc.suggest_energy` proposes one).
        gamma: γ, feedback gain of eq. (18) [1/(J·s)]; a float or a
            :class:`~pvfc.PiecewiseConstant` of time. Its sign picks the sense in which the field
            is followed; near the equilibrium ē_β decays at 2γβĒ (Theorem 1).
        speed_gain: δ ≥ 0 of the speed regulation term (Section VI); 0 turns it off.
        desired_speed: ω_d, the multiple of V̄ the regulation drives q̄̇ to (eq. 46).
        friction_compensation: c ∈ Rⁿ, estimates of the joints' Coulomb friction for eq. (44)
            [N·m], or None.
        friction_smoothing: ε ≥ 0 replaces sgn(q̇) by tanh(q̇/ε) [rad/s]; 0 keeps the sign.
        gravity_compensation: add g(q) to τ; None turns it on when gravity does work on the robot.
        torque_limit: actuator limits |τᵢ| ≤ Lᵢ the law respects: None, ``"urdf"`` (the URDF's
            ``effort``) or one limit per joint [N·m or N]; see :meth:`saturate`.
    """

    def __init__(
        self,
        robot: Robot,
        field: VelocityField,
        *,
        flywheel_inertia: float = 1.0,
        energy: float,
        gamma: float | PiecewiseConstant = 1.0,
        speed_gain: float = 0.0,
        desired_speed: float = 1.0,
        friction_compensation: ArrayLike | None = None,
        friction_smoothing: float = 0.0,
        gravity_compensation: bool | None = None,
        torque_limit: ArrayLike | str | None = None,
    ):
        flywheel_inertia = finite_number("flywheel_inertia", flywheel_inertia)
        energy = finite_number("energy", energy)
        desired_speed = finite_number("desired_speed", desired_speed)
        speed_gain = finite_number("speed_gain", speed_gain)
        if not flywheel_inertia > 0.0:
            raise InvalidParameterError(f"flywheel_inertia = {flywheel_inertia}; expected M_F > 0 (eq. 6)")
        if not energy > 0.0:
            raise InvalidParameterError(f"energy = {energy}; expected Ē > 0 (eq. 9)")
        if not speed_gain >= 0.0:
            raise InvalidParameterError(f"speed_gain = {speed_gain}; expected δ >= 0 (a damping coefficient)")
        if not isinstance(field, VelocityField):
            raise InvalidParameterError(
                f"field = {field!r}; expected a pvfc.fields.VelocityField "
                "(wrap a plain function as pvfc.fields.FunctionField(fn))"
            )
        if field.dimension is not None and field.dimension != robot.nv:
            raise DimensionError(
                f"field {type(field).__name__} is written for {field.dimension} coordinates; robot "
                f"'{robot.name}' has {robot.nv}"
            )
        self.robot = robot
        self.field = field
        self.flywheel_inertia = flywheel_inertia
        self.energy = energy
        self.gamma = as_schedule(gamma)
        for value in self.gamma.values:
            finite_number("gamma", value)
        self.speed_gain = speed_gain
        self.desired_speed = desired_speed
        self.friction = FrictionCompensation.for_robot(robot, friction_compensation, friction_smoothing)
        self.gravity_compensation = (
            robot.gravity_does_work if gravity_compensation is None else bool(gravity_compensation)
        )
        if isinstance(torque_limit, str):
            if torque_limit != "urdf":
                raise InvalidParameterError(
                    f"torque_limit = {torque_limit!r}; expected None, 'urdf' or one limit per joint"
                )
            torque_limit = robot.effort_limit
        self.torque_limit = None if torque_limit is None else robot.check_vector(torque_limit, "torque_limit")
        if self.torque_limit is not None and not np.all(self.torque_limit > 0.0):
            raise InvalidParameterError(
                f"torque_limit = {self.torque_limit.tolist()}; expected every limit > 0"
            )

    # ------------------------------------------------------------------ the law
    def _evaluate(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float) -> _Evaluation:
        """The shared core: V, V̇, M, C at one state and the inner products the law needs.

        The products are batched into a few matrix calls: at n ≤ 7 each numpy call costs about as
        much as a Pinocchio algorithm.
        """
        robot = self.robot
        q = robot.check_vector(q, "q")
        v = robot.check_vector(v, "v")
        vF = float(flywheel_velocity)
        if not math.isfinite(vF):
            raise NonFiniteError(f"flywheel_velocity = {flywheel_velocity}; expected a finite number")
        model, data = robot.model, robot.data
        q_pin = robot.to_pinocchio(q)
        V, V_dot = self.field.value_and_rate(q, v, t)
        X = np.array((V, V_dot, v))  # (3, n): rows V, V̇, v
        M = pin.crba(model, data, q_pin)
        C = pin.computeCoriolisMatrix(model, data, q_pin, v)
        MX = X @ M  # (3, n): rows MV, MV̇, Mv (M is symmetric)
        MX[1] += C @ V  # w = MV̇ + C(q, q̇)V, eq. (14)
        (VMV, Vw, _), _, (vMV, vw, vMv) = (X @ MX.T).tolist()
        field_energy = 0.5 * VMV
        slack = self.energy - field_energy
        if not slack > 0.0:
            if not math.isfinite(field_energy):
                raise NonFiniteError(
                    f"field {type(self.field).__name__} returned {V.tolist()} at q = {q.tolist()}"
                )
            raise EnergyTooLowError(q, field_energy, self.energy, t)
        VF = math.sqrt(2.0 * slack / self.flywheel_inertia)  # eq. (11)
        wF = -Vw / VF  # M_F dV_F/dt: d/dt of (11) with Ṁ = C + Cᵀ; gives Lemma 1 exactly
        return _Evaluation(q, q_pin, v, vF, M, V, VF, MX, wF, vMV, vw, vMv, field_energy)

    def torque(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0) -> np.ndarray:
        """Control torque τ̄ ∈ Rⁿ⁺¹ at one state, eqs. (16)–(17) with R of (22) [N·m].

        The first n entries go to the robot's joints (with friction and gravity compensation
        when enabled), the last one to the flywheel: ``M_F ẍ_F = τ̄[-1]`` (eq. 6). A pure
        function of (q, q̇, flywheel velocity, t); saturated as :meth:`saturate` says.
        """
        return self.saturate(self.split_torque(q, v, flywheel_velocity, t)).tau_bar

    def split_torque(
        self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0
    ) -> TorqueParts:
        """The parts of τ̄ before saturation (:class:`TorqueParts`)."""
        e = self._evaluate(q, v, flywheel_velocity, t)
        M_F, two_E = self.flywheel_inertia, 2.0 * self.energy
        vF, MX, wF = e.vF, e.MX, e.wF
        PF, pF = M_F * e.VF, M_F * vF
        a = e.vMV + PF * vF  # P̄ᵀq̄̇
        b = e.vw + wF * vF  # w̄ᵀq̄̇
        c = e.vMv + pF * vF  # p̄ᵀq̄̇ = 2k̄
        # coupling (16): τ̄ = (a/2Ē) w̄ + (γc − b/2Ē) P̄ − γa p̄, rows of MX = [P; w; p] (robot part)
        gamma = self.gamma(t)
        k_w = a / two_E
        k_P = gamma * c - b / two_E
        k_p = -gamma * a
        coupling = np.empty(self.robot.nv + 1)
        coupling[:-1] = np.array((k_P, k_w, k_p)) @ MX
        coupling[-1] = k_w * wF + k_P * PF + k_p * pF
        if not math.isfinite(sum(coupling.tolist())):  # summing a list beats a numpy reduction here
            raise NonFiniteError(
                f"the coupling torque is not finite at q = {e.q.tolist()}, v = {e.v.tolist()}, "
                f"flywheel_velocity = {vF}: the state overflows the law's products (|q̇| or ẋ_F too large)"
            )
        regulation = None
        if self.speed_gain:
            k_reg = self.speed_gain * (self.desired_speed - k_w)  # δ(ω_d − P̄ᵀq̄̇/2Ē), sign from (46)
            regulation = np.append(k_reg * MX[0], k_reg * PF)
        friction = None if self.friction is None else self.friction.torque(e.v)
        gravity = (
            pin.computeGeneralizedGravity(self.robot.model, self.robot.data, e.q_pin)
            if self.gravity_compensation
            else None
        )
        return TorqueParts(coupling, regulation, friction, gravity)

    def saturate(self, parts: TorqueParts) -> SaturatedTorque:
        """τ̄ from its parts, within ``torque_limit``.

        The coupling and regulation part is scaled by the largest s ≤ 1 that keeps every joint
        within its limit once the compensation is added; scaling keeps ``q̄̇ᵀτ̄_coupling = 0``, so
        the closed loop stays passive under saturation (clipping each joint on its own would not).
        Compensation that alone exceeds a limit is clipped there.
        """
        coupling, regulation, friction, gravity = parts
        compensation = friction if gravity is None else (gravity if friction is None else friction + gravity)
        tau_bar = coupling if regulation is None else coupling + regulation
        scale = 1.0
        if self.torque_limit is not None:
            scale, compensation = saturation_scale(tau_bar[:-1], compensation, self.torque_limit)
            if scale < 1.0:
                tau_bar = scale * tau_bar
        if compensation is not None:
            tau_bar = tau_bar.copy()
            tau_bar[:-1] += compensation
        return SaturatedTorque(tau_bar, scale)

    def terms(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0) -> TorqueTerms:
        """The parts of :meth:`torque`, each in Rⁿ⁺¹.

        Speed regulation: ``τ̄_reg = δP̄[ω_d − P̄ᵀq̄̇/(2Ē)]``. Eq. (45) prints a leading minus; with
        it the term adds energy when the robot is too fast, and (46) — whose last term
        −(δ/2Ē)(ē_{ω_d}ᵀP̄)² needs exactly this sign — does not hold. The sign here is derived
        from (46): ē_{ω_d}ᵀτ̄_reg = δ(P̄ᵀq̄̇ − 2Ēω_d)(ω_d − P̄ᵀq̄̇/2Ē) = −(δ/2Ē)(ē_{ω_d}ᵀP̄)².
        """
        aug = self.augmented(q, v, flywheel_velocity, t)
        P, p, w, qd = aug.P_bar, aug.p_bar, aug.w_bar, aug.q_bar_dot
        two_E = 2.0 * self.energy
        a, b, c = P @ qd, w @ qd, p @ qd
        n = self.robot.nv
        friction = np.zeros(n + 1)
        gravity = np.zeros(n + 1)
        if self.friction is not None:
            friction[:n] = self.friction.torque(qd[:n])
        if self.gravity_compensation:
            gravity[:n] = self.robot.gravity(aug.q)
        return TorqueTerms(
            inverse_dynamics=(a * w - b * P) / two_E,
            feedback=self.gamma(t) * (c * P - a * p),
            regulation=self.speed_gain * (self.desired_speed - a / two_E) * P,
            friction=friction,
            gravity=gravity,
        )

    def augmented(
        self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float, t: float = 0.0
    ) -> AugmentedQuantities:
        """V̄, P̄, p̄, w̄, q̄̇, M̄ and k̄ at one state, eqs. (8)–(15)."""
        e = self._evaluate(q, v, flywheel_velocity, t)
        MV, w, Mv = e.MX
        M_F, vF = self.flywheel_inertia, e.vF
        n = self.robot.nv
        M_bar = np.zeros((n + 1, n + 1))
        M_bar[:n, :n] = e.M
        M_bar[n, n] = M_F
        return AugmentedQuantities(
            q=e.q,
            V_bar=np.append(e.V, e.VF),
            P_bar=np.append(MV, M_F * e.VF),
            p_bar=np.append(Mv, M_F * vF),
            w_bar=np.append(w, e.wF),
            q_bar_dot=np.append(e.v, vF),
            M_bar=M_bar,
            kinetic_energy=0.5 * float(e.v @ Mv) + 0.5 * M_F * vF * vF,
            field_energy=e.field_energy,
        )

    # ------------------------------------------------------------------ energy, eqs. (8), (11)
    def kinetic_energy(self, q: ArrayLike, v: ArrayLike, flywheel_velocity: float) -> float:
        """Augmented kinetic energy k̄ = ½q̇ᵀMq̇ + ½M_F ẋ_F², eq. (8) [J]."""
        robot = self.robot
        q, v = robot.check_vector(q, "q"), robot.check_vector(v, "v")
        return robot.kinetic_energy(q, v) + 0.5 * self.flywheel_inertia * flywheel_velocity**2

    def flywheel_velocity_on_field(self, q: ArrayLike, t: float = 0.0) -> float:
        """V_F(q), eq. (11): the flywheel's share of the augmented field [rad/s]."""
        q = self.robot.check_vector(q, "q")
        V = self.field.value(q, t)
        field_energy = 0.5 * float(V @ self.robot.mass_matrix(q) @ V)
        if not field_energy < self.energy:
            raise EnergyTooLowError(q, field_energy, self.energy, t)
        return math.sqrt(2.0 * (self.energy - field_energy) / self.flywheel_inertia)


def saturation_scale(active: np.ndarray, compensation: np.ndarray | None, limit: np.ndarray) -> Saturation:
    """The largest s ∈ [0, 1] with ``|s·activeᵢ + compensationᵢ| ≤ limitᵢ`` for every joint.

    Returns s and the compensation, clipped to the limits where it alone exceeds
    them (there no s would do).
    """
    c = np.zeros_like(active) if compensation is None else compensation
    total = active + c
    if np.all(np.abs(total) <= limit):
        return Saturation(1.0, compensation)
    c = np.clip(c, -limit, limit)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(
            active > 0.0, (limit - c) / active, np.where(active < 0.0, (-limit - c) / active, np.inf)
        )
    scale = float(min(1.0, max(0.0, room.min())))
    return Saturation(scale, None if compensation is None else c)
