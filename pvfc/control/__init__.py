"""The control layer: the Controller contract, the PVFC law and its fixed-rate flywheel, the baselines."""

from .controller import ControlAction, Controller
from .dccl import DCCL
from .energy import EnergySuggestion, field_energy, gamma_for_rate, suggest_energy
from .energy_tank import EnergyTankImpedance
from .fixed_rate import EnergyLedger, FixedRateFlywheel
from .friction import FrictionCompensation
from .impedance import FieldImpedance, FieldReference
from .law import AugmentedQuantities, PVFCGains, PVFCLaw, TorqueParts, TorqueTerms
from .passive_ds import PassiveDS
from .pvfc_controller import PVFC
from .reference_velocity import ReferenceVelocityControl
from .schedule import PiecewiseConstant
from .static import StaticController
from .suspended import SuspendedPVFC, suspended_robot
from .tank import TankLedger
from .tracking import ComputedTorque, SampledTrajectory

__all__ = [
    "DCCL",
    "PVFC",
    "AugmentedQuantities",
    "ComputedTorque",
    "ControlAction",
    "Controller",
    "EnergyLedger",
    "EnergySuggestion",
    "EnergyTankImpedance",
    "FieldImpedance",
    "FieldReference",
    "FixedRateFlywheel",
    "FrictionCompensation",
    "PVFCGains",
    "PVFCLaw",
    "PassiveDS",
    "PiecewiseConstant",
    "ReferenceVelocityControl",
    "SampledTrajectory",
    "StaticController",
    "SuspendedPVFC",
    "TankLedger",
    "TorqueParts",
    "TorqueTerms",
    "field_energy",
    "gamma_for_rate",
    "suggest_energy",
    "suspended_robot",
]
