"""The model layer: a robot's rigid-body dynamics in local coordinates, and URDF validation."""

from .robot import Robot
from .urdf_validation import URDFSource, read_urdf, validate_urdf

__all__ = ["Robot", "URDFSource", "read_urdf", "validate_urdf"]
