"""MuJoCo as an independent plant: the same URDF, stepped by MuJoCo instead of Pinocchio's ABA.

Needs the optional extra: ``pip install -e ".[mujoco]"``. The model is compiled from the robot's
own URDF: ``<visual>`` elements are discarded, ``package://`` mesh paths of the collision geometry
are resolved against the robot's package folders (as Pinocchio does), locked joints become fixed
joints, and contacts and joint-limit constraints are switched off — the Pinocchio plant has
neither, and a free-space arm needs neither; URDF ``<dynamics>`` damping and friction are not
applied either, as in Pinocchio's dynamics. MuJoCo integrates with its RK4 integrator at
``dt / substeps``; plant friction (:class:`~pvfc.simulation.JointFriction`) is applied as a
generalized force held over each substep. The controller sees only the measured q, q̇.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lxml import etree

from ..errors import InvalidParameterError, MissingDependencyError, URDFError
from ..model.robot import Robot
from .plant import Plant, PlantStep

__all__ = ["MuJoCoPlant", "mujoco_model"]


def mujoco_model(robot: Robot) -> Any:
    """A ``mujoco.MjModel`` of the robot's URDF, with visuals dropped and meshes resolved."""
    try:
        import mujoco
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            'the MuJoCo plant needs the mujoco package: pip install "pvfc[mujoco]" (or pip install mujoco)'
        ) from err
    if robot.source is None:
        raise InvalidParameterError(f"robot '{robot.name}' was not built from a URDF; MuJoCo needs one")
    tree = etree.fromstring(robot.source.xml.encode())
    for visual in tree.iter("visual"):
        visual.getparent().remove(visual)
    for mesh in tree.iter("mesh"):
        mesh.set("filename", _resolve(mesh.get("filename", ""), robot))
    locked = {robot.full_model.names[i] for i in robot.locked_joint_ids}
    for joint in tree.iter("joint"):
        if joint.get("name") in locked:
            if _locked_position(robot, joint.get("name")) != 0.0:
                raise URDFError(
                    robot.source.name,
                    f"locked joint '{joint.get('name')}'",
                    "is locked away from 0; the MuJoCo plant only fixes joints at 0",
                )
            joint.set("type", "fixed")
    try:
        model = mujoco.MjModel.from_xml_string(etree.tostring(tree, encoding="unicode"))
    except ValueError as err:
        raise URDFError(robot.source.name, "robot", f"MuJoCo could not compile it: {err}") from None
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT
    )
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    # URDF <dynamics damping/friction> (the Panda declares damping 0.003): Pinocchio's dynamics do
    # not apply them, so neither does this plant; give plant friction as JointFriction instead
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    names = [model.joint(i).name for i in range(model.njnt)]
    if tuple(names) != robot.joint_names or model.nq != robot.nv:
        raise URDFError(
            robot.source.name, "joints", f"MuJoCo orders them {names}; Pinocchio {list(robot.joint_names)}"
        )
    return model


def _resolve(filename: str, robot: Robot) -> str:
    # the model layer's confinement: package folders, the URDF's own folder, allowed_mesh_dirs
    return robot.visuals.resolve_mesh(filename)


def _locked_position(robot: Robot, name: str) -> float:
    model = robot.full_model
    joint = model.joints[model.getJointId(name)]
    assert robot.locked_configuration is not None  # the robot has locked joints
    return float(robot.locked_configuration[joint.idx_q])


@dataclass(frozen=True)
class MuJoCoPlant(Plant):
    """A plant stepped by MuJoCo (see the module docstring); ``robot`` is the same URDF in Pinocchio.

    The Pinocchio ``robot`` is kept for what the simulator records (kinetic and potential energy);
    the motion is MuJoCo's.
    """

    model: Any = field(default=None, compare=False)  # mujoco.MjModel
    data: Any = field(default=None, compare=False)  # mujoco.MjData

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model is None:
            import mujoco

            model = mujoco_model(self.robot)
            object.__setattr__(self, "model", model)
            object.__setattr__(self, "data", mujoco.MjData(model))

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Advance (q, q̇) by ``dt`` under the generalized force ``tau``, in ``substeps`` RK4 steps of MuJoCo's."""
        import mujoco

        model, data, friction = self.model, self.data, self.friction
        model.opt.timestep = dt / substeps
        u = tau
        data.qpos[:] = q
        data.qvel[:] = v
        friction_work = 0.0
        for _ in range(substeps):
            if friction is None:
                data.qfrc_applied[:] = u
                mujoco.mj_step(model, data)
            else:
                before, f = data.qpos.copy(), friction.torque(data.qvel)
                data.qfrc_applied[:] = u + f
                mujoco.mj_step(model, data)
                friction_work += float(f @ (data.qpos - before))
        return PlantStep(data.qpos.copy(), data.qvel.copy(), friction_work)
