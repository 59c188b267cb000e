"""Choosing Ē: the energy the augmented field needs, eq. (11).

``V_F = √((2/M_F)(Ē − ½VᵀM(q)V))`` is real only where Ē > ½VᵀM(q)V, so Ē must exceed the peak
of ½VᵀMV over every configuration the robot may be pushed or coast to.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, InvalidParameterError
from ..model.robot import Robot

if TYPE_CHECKING:
    from pvfc.fields import VelocityField

__all__ = ["EnergySuggestion", "field_energy", "suggest_energy"]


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
) -> EnergySuggestion:
    """Propose Ē for the box ``lower ≤ q ≤ upper``: margin × the peak of ½VᵀMV there.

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
    """
    if not margin > 1.0:
        raise InvalidParameterError(
            f"margin = {margin}; expected > 1 so that Ē exceeds the peak strictly (eq. 11)"
        )
    n = robot.nv
    lower = (
        np.where(np.isfinite(robot.lower), robot.lower, -np.pi) if lower is None else np.asarray(lower, float)
    )
    upper = (
        np.where(np.isfinite(robot.upper), robot.upper, np.pi) if upper is None else np.asarray(upper, float)
    )
    if lower.shape != (n,) or upper.shape != (n,) or np.any(lower > upper):
        raise DimensionError(
            f"region lower = {lower.tolist()}, upper = {upper.tolist()}: expected two ({n},) vectors, lower <= upper"
        )
    from scipy.optimize import minimize  # here: scipy.optimize costs `import pvfc` a quarter second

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
    if not best_value > 0.0:
        raise InvalidParameterError(
            f"the field {type(field).__name__} is zero over the region lower = {lower.tolist()}, upper = "
            f"{upper.tolist()} (½VᵀMV = {best_value:g} J): any Ē > 0 will do, so choose it for the speed you "
            "want (k̄ = β²Ē, eq. 34)"
        )
    return EnergySuggestion(
        energy=margin * best_value, peak=best_value, peak_configuration=best_q, margin=margin
    )
