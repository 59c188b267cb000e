"""The project's exceptions: one root, one subclass per kind of bad input."""

from __future__ import annotations


class PVFCError(Exception):
    """Root of every error raised by pvfc."""


class URDFError(PVFCError, ValueError):
    """A robot description that cannot give a valid model.

    The message names the file, the element (link or joint) and the bad value.
    """

    def __init__(self, source: str, element: str, problem: str):
        self.source = source
        self.element = element
        self.problem = problem
        super().__init__(f"{source}: {element}: {problem}")


class DimensionError(PVFCError, ValueError):
    """An array argument of the wrong shape or with non-finite entries."""


class EnergyTooLowError(PVFCError, ValueError):
    """The total energy Ē is too small for the field: V_F of eq. (11) is not real.

    Attributes:
        configuration: the joint configuration q where ½VᵀM(q)V ≥ Ē.
        field_energy: ½VᵀM(q)V at that configuration [J].
        energy: the Ē that was given [J].
    """

    def __init__(self, configuration, field_energy: float, energy: float, time: float | None = None):
        self.configuration = configuration
        self.field_energy = float(field_energy)
        self.energy = float(energy)
        when = "" if time is None else f" at t = {time:.6g} s"
        super().__init__(
            f"energy Ē = {energy:.6g} J is too small for the velocity field at q = "
            f"{[round(float(x), 6) for x in configuration]}{when}: ½VᵀM(q)V = {field_energy:.6g} J there, "
            f"and eq. (11) needs Ē > ½VᵀMV; choose energy > {field_energy:.6g} J "
            "(pvfc.suggest_energy proposes a safe value for a region of configurations)"
        )
