"""A robot without visuals drawn as its skeleton: what the viewer shows for a URDF of inertias only."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["STICK_COLOUR", "stick_figure"]


#: the stick figure's colour (RGBA): a mid grey, as a bare kinematic drawing
STICK_COLOUR = (0.55, 0.57, 0.6, 1.0)


def stick_figure(model: pin.Model) -> pin.GeometryModel:
    """The skeleton of a robot without visuals: a ball at each joint, a rod to each child joint and to each body's centre of mass.

    Sized from the robot: the rods' radius is 4 % of its longest segment (at least 5 mm), the balls'
    twice that. Pinocchio's geometry objects, so the viewer places them as it places meshes.
    """
    import coal

    segments = [
        (j, np.asarray(model.jointPlacements[j].translation)) for j in range(1, model.njoints)
    ]  # joint j's origin in its parent's frame
    levers = [(j, np.asarray(model.inertias[j].lever)) for j in range(1, model.njoints)]  # its body's COM
    lengths = [float(np.linalg.norm(p)) for _, p in segments + levers]
    radius = max(0.005, 0.04 * max(lengths, default=0.1))
    geometry = pin.GeometryModel()

    def add(name: str, joint: int, placement: pin.SE3, shape: object) -> None:
        item = pin.GeometryObject(name, joint, placement, shape)
        item.meshColor = np.array(STICK_COLOUR)
        geometry.addGeometryObject(item)

    for j in range(1, model.njoints):
        add(f"stick_joint_{j}", j, pin.SE3.Identity(), coal.Sphere(2.0 * radius))
    for kind, pieces in (
        ("link", [(model.parents[j], p, j) for j, p in segments]),
        ("com", [(j, p, j) for j, p in levers]),
    ):
        for parent, offset, j in pieces:
            length = float(np.linalg.norm(offset))
            if length < 1e-6:  # joints at one point, or a body's COM on its joint: no rod
                continue
            # a cylinder along z, turned onto the offset and centred on its middle
            axis = offset / length
            rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
            add(f"stick_{kind}_{j}", parent, pin.SE3(rotation, 0.5 * offset), coal.Cylinder(radius, length))
    return geometry
