"""How far a frame can be from the robot's first moving joint: a bound on its workspace.

The distance between two consecutive joints' origins on a chain does not change as revolute and
continuous joints turn (it is the fixed offset of one in the other's frame); a prismatic joint
adds at most its travel. So by the triangle inequality, the frame stays within Σ|offsetᵢ| +
Σ travel + |the frame's offset| of the first moving joint's origin, which does not move. A point
farther than that is out of reach in any configuration (the bound is not tight: a point inside it
may be unreachable too).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

__all__ = ["Reach", "reach"]

_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


class Reach(NamedTuple):
    """A ball the frame never leaves: its centre (the first moving joint's origin, world) [m] and radius [m]."""

    centre: np.ndarray
    radius: float


def reach(model: pin.Model, frame_id: int) -> Reach:
    """The ball around the chain's first moving joint that frame ``frame_id`` of ``model`` stays in.

    The radius is inf where a prismatic joint on the chain has no finite travel.
    """
    frame = model.frames[frame_id]
    chain = []
    joint = frame.parentJoint
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    if not chain:  # a frame on the fixed base: it is where it is
        return Reach(np.array(model.frames[frame_id].placement.translation), 0.0)
    first = chain[-1]  # its parent is the universe: its origin never moves
    radius = float(np.linalg.norm(frame.placement.translation))
    for joint in chain:
        if joint != first:
            radius += float(np.linalg.norm(model.jointPlacements[joint].translation))
        if model.joints[joint].shortname() in _PRISMATIC:  # its travel
            index = model.joints[joint].idx_q
            travel = max(abs(model.lowerPositionLimit[index]), abs(model.upperPositionLimit[index]))
            radius += float(travel)
    return Reach(np.array(model.jointPlacements[first].translation), radius)
