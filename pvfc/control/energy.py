"""Choosing Ē: the energy the augmented field needs, eq. (11).

``V_F = √((2/M_F)(Ē − ½VᵀM(q)V))`` is real only where Ē > ½VᵀM(q)V, so Ē must exceed the peak
of ½VᵀMV over every configuration the robot may be pushed or coast to.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import SuspendedCurveField
from pvfc.fields.field import checked_field

from ..arguments import finite_number
from ..errors import DimensionError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from ..model.suspended import suspended_robot

if TYPE_CHECKING:
    from pvfc.fields import VelocityField

__all__ = ["EnergySuggestion", "field_energy", "gamma_for_rate", "suggest_energy"]


def gamma_for_rate(rate: float, energy: float) -> float:
    """γ = rate / (2Ē): the gain of eq. (18) whose loop decays ē_β at ``rate`` [1/s] near the field.

    Theorem 1's rate is 2γβĒ, so this is the rate at β = 1 (k̄ = Ē: the energy on the field, no
    push); a fixed γ would not carry over from one robot to another (γ = 1 is 0.25/s on an arm
    with Ē = 0.12 J, 44/s on a Panda with 22 J). ``rate`` and ``energy`` are finite and > 0.
    """
    rate = finite_number("convergence rate 2γĒ", rate, positive=True, unit="1/s")
    energy = finite_number("energy Ē", energy, positive=True, unit="J")
    return rate / (2.0 * energy)


def field_energy(robot: Robot, field: VelocityField, q: ArrayLike, t: float = 0.0) -> float:
    """½V(q, t)ᵀM(q)V(q, t), the robot's kinetic energy on the field [J]."""
    q = robot.check_vector(q, "q")
    V = field.value(q, t)
    return 0.5 * float(V @ robot.mass_matrix(q) @ V)


@dataclass(frozen=True)
class EnergySuggestion:
    """A safe Ē for a region, and where the field needs the most.

    Attributes:
        energy: the suggested Ē = margin × peak [J].
        peak: the largest ½VᵀMV found in the region [J].
        peak_configuration: where it was found.
        margin: the factor applied.
    """

    energy: float
    peak: float
    peak_configuration: np.ndarray
    margin: float


def _region(robot: Robot, lower: ArrayLike | None, upper: ArrayLike | None) -> tuple[np.ndarray, np.ndarray]:
    """The box of configurations: the given corners, or the joint limits (±π where there are none)."""
    n = robot.nv
    low = (
        np.where(np.isfinite(robot.lower), robot.lower, -np.pi) if lower is None else np.asarray(lower, float)
    )
    high = (
        np.where(np.isfinite(robot.upper), robot.upper, np.pi) if upper is None else np.asarray(upper, float)
    )
    if low.shape != (n,) or high.shape != (n,) or np.any(low > high):
        raise DimensionError(
            f"region lower = {low.tolist()}, upper = {high.tolist()}: expected two ({n},) vectors, lower <= upper"
        )
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):  # a continuous joint's own ±inf limits
        raise NonFiniteError(
            f"region lower = {low.tolist()}, upper = {high.tolist()}: expected a finite box to sample (a continuous "
            "joint's limits are ±inf: give it a range, e.g. ±π, or leave lower and upper out)"
        )
    return low, high


def suggest_energy(
    robot: Robot,
    field: VelocityField,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    *,
    margin: float = 1.5,
    samples: int = 2000,
    times: Iterable[float] = (0.0,),
    rng: np.random.Generator | None = None,
    parameter_inertia: float = 1.0,
) -> EnergySuggestion:
    """Propose Ē for the box ``lower ≤ q ≤ upper``: margin × the peak of ½VᵀMV there.

    For a [`SuspendedCurveField`][pvfc.fields.SuspendedCurveField] the peak is of ½V̄ᵀ(M ⊕ m_s)V̄ over the box
    and every s of the curve (``peak_configuration`` is then [q; s]).

    The peak is searched by uniform sampling, then refined by bounded local maximisation
    (L-BFGS-B) from the five best samples, at each of ``times`` for a time-varying field.

    Args:
        robot: the controller's model of the robot.
        field: the velocity field.
        lower: the region's lower corner [rad or m]; default the robot's position limits, with
            −π for continuous joints.
        upper: its upper corner; default the position limits, with π for continuous joints.
        margin: factor > 1 on the peak, to leave room for pushes and model error.
        samples: number of random configurations.
        times: instants at which a time-varying field is evaluated [s].
        rng: random generator (default seeded, so the answer is reproducible).
        parameter_inertia: m_s, for a suspended field ([`SuspendedPVFC`][pvfc.SuspendedPVFC]'s).
    """
    if not margin > 1.0:
        raise InvalidParameterError(
            f"margin = {margin}; expected > 1 so that Ē exceeds the peak strictly (eq. 11)"
        )
    if isinstance(field, SuspendedCurveField) and field.dimension == robot.nv + 1:
        # a field on (q, s): the same search on the suspended system, over every s of the curve

        start, end = field.curve.domain
        joints = _region(robot, lower, upper)
        return suggest_energy(
            suspended_robot(robot, parameter_inertia),
            field,
            np.r_[joints[0], start],
            np.r_[joints[1], end],
            margin=margin,
            samples=samples,
            times=times,
            rng=rng,
        )
    checked_field(field, robot.nv, robot.name)
    lower, upper = _region(robot, lower, upper)
    if isinstance(samples, bool) or not isinstance(samples, numbers.Integral) or samples < 1:
        raise InvalidParameterError(
            f"samples = {samples!r}; expected a whole number ≥ 1 of configurations to sample"
        )
    best_value, best_q = _peak(robot, field, lower, upper, samples, times, rng)
    if not best_value > 0.0:
        raise InvalidParameterError(
            f"the field {type(field).__name__} is zero over the region lower = {lower.tolist()}, upper = "
            f"{upper.tolist()} (½VᵀMV = {best_value:g} J): any Ē > 0 will do, so choose it for the speed you "
            "want (k̄ = β²Ē, eq. 34)"
        )
    return EnergySuggestion(
        energy=margin * best_value, peak=best_value, peak_configuration=best_q, margin=margin
    )


def _peak(
    robot: Robot,
    field: VelocityField,
    lower: np.ndarray,
    upper: np.ndarray,
    samples: int,
    times: Iterable[float],
    rng: np.random.Generator | None,
) -> tuple[float, np.ndarray]:
    """The peak of ½VᵀMV over the box and ``times`` and where it is: uniform samples, then L-BFGS-B from the five best."""
    from scipy.optimize import minimize  # here: scipy.optimize costs `import pvfc` a quarter second

    n = robot.nv
    rng = np.random.default_rng(0) if rng is None else rng
    best_value, best_q = -np.inf, lower.copy()
    for t in times:
        points = rng.uniform(lower, upper, size=(samples, n))
        values = np.array([field_energy(robot, field, q, t) for q in points])
        for start in points[np.argsort(values)[-5:]]:
            result = minimize(
                lambda q, t=t: -field_energy(robot, field, q, t),
                start,
                method="L-BFGS-B",
                bounds=list(zip(lower, upper, strict=True)),
            )
            value, q = -float(result.fun), result.x
            if value > best_value:
                best_value, best_q = value, q
    return best_value, best_q
