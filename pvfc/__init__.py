"""pvfc: Passive Velocity Field Control (Li & Horowitz, IEEE T-RA 1999) on Pinocchio."""

from .controller import PVFC, AugmentedQuantities, TorqueTerms
from .energy import EnergySuggestion, field_energy, suggest_energy
from .errors import DimensionError, EnergyTooLowError, PVFCError, URDFError
from .robot import Robot
from .schedule import PiecewiseConstant

__all__ = [
    "PVFC",
    "AugmentedQuantities",
    "DimensionError",
    "EnergySuggestion",
    "EnergyTooLowError",
    "PVFCError",
    "PiecewiseConstant",
    "Robot",
    "TorqueTerms",
    "URDFError",
    "field_energy",
    "suggest_energy",
]
__version__ = "0.1.0"

from . import fields, robots  # noqa: E402, F401  (the shipped fields and robots: pvfc.fields, pvfc.robots)
