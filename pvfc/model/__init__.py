"""The model layer: a robot's rigid-body dynamics in local coordinates, and its validation.

A robot is loaded from URDF, xacro, MJCF, a Pinocchio model or example-robot-data; the
description, its inertias and M(q) are checked whichever it came from.
"""

from .loading import LoadOptions
from .robot import Robot
from .urdf_validation import URDFSource, read_urdf, validate_urdf

__all__ = ["LoadOptions", "Robot", "URDFSource", "read_urdf", "validate_urdf"]
