"""The wall scene: the SCARA's URDF in MuJoCo with a tip that touches, and a wall that it touches.

Contact in a real physics engine, for the wall task of issue 27 ([`run_wall`][pvfc.experiments.wall.run_wall]).
The robot's URDF is compiled as [`MuJoCoPlant`][pvfc.simulation.mujoco_plant.MuJoCoPlant] compiles it, with
contacts kept on ([`mujoco_model`][pvfc.simulation.mujoco_plant.mujoco_model]'s ``contacts``) and
two geoms added to its [`mujoco_spec`][pvfc.simulation.mujoco_plant.mujoco_spec]:

- the **tip**: a sphere of radius r on the tool frame (the only geom of the robot that collides);
- the **wall**: a box whose face is the plane x = ``Wall.plane`` (world frame, normal −x), at the
  tip's height. ``"rigid"``: the box is fixed in the world. ``"soft"``: the box is a plate of mass
  m_p on a slide joint along x, held by a spring k and a damper b (MJCF joint ``stiffness`` and
  ``damping``): the wall's compliance is a real spring with the potential energy ½kx², x the
  plate's displacement [m].

Why a plate on a spring, not a soft contact (solref/solimp)? MuJoCo's soft constraint is a
spring–damper in the constraint's *acceleration* space, scaled by the contact's effective mass and
its impedance d(r): its force per metre of penetration changes with the arm's configuration and
is not the gradient of a potential, so ``½kδ²`` would not be the energy the wall stores. The
spring is. The tip–wall contact itself is MuJoCo's stiff one (solref time constant
``Wall.contact_time`` with damping ratio 1, frictionless: ``condim = 1``) in both walls.

MuJoCo steps the scene with its semi-implicit Euler integrator (``mjINT_EULER``; the plate's
damping implicit) at ``dt / substeps``: the contact force MuJoCo reports after ``mj_step``
(``mj_contactForce`` on ``data.contact``) is then exactly the one applied over that substep, the
state at its start. [`WallPlant`][pvfc.experiments.wall_scene.WallPlant] records it at every
substep, and removes the wall at ``remove_at`` from its own clock (its ``step``, the Plant hook):
the wall geom's ``conaffinity`` set to 0, so no contact is made with it from then on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..simulation.mujoco_plant import MuJoCoPlant, mujoco_model, mujoco_spec
from ..simulation.plant import PlantStep

__all__ = ["WALLS", "ContactRecord", "Wall", "WallPlant", "wall_scene"]

WALLS = ("rigid", "soft")
_HALF_THICKNESS = 0.05  # [m] the wall box's half-thickness along x
_HALF_WIDTH = (1.0, 0.3)  # [m] its half-extents along y and z


@dataclass(frozen=True)
class Wall:
    """The wall: where its plane is, how stiff it is, and the tip that touches it.

    Attributes:
        kind: ``"rigid"`` (a fixed box) or ``"soft"`` (a plate on a spring).
        plane: the wall's face, the plane x = ``plane`` in the world frame [m]; the wall lies at
            x ≥ plane, its normal (towards the robot) is −x.
        stiffness: the soft wall's spring k [N/m].
        damping: the soft wall's damper b [N·s/m].
        plate_mass: the soft wall plate's mass m_p [kg].
        contact_time: the tip–wall contact's solref time constant [s] (damping ratio 1): the
            stiffness of MuJoCo's "rigid" contact; at least two substeps, as MuJoCo advises.
        tip_radius: the tip sphere's radius r [m].
        tip_frame: the robot's frame the sphere is centred on.
    """

    kind: str = "rigid"
    plane: float = 0.62
    stiffness: float = 2000.0
    damping: float = 20.0
    plate_mass: float = 0.05
    contact_time: float = 0.002
    tip_radius: float = 0.02
    tip_frame: str = "tool"

    def __post_init__(self) -> None:
        """Each number checked by name: finite, and positive where it must be."""
        if self.kind not in WALLS:
            raise InvalidParameterError(f"wall = {self.kind!r}; expected one of {WALLS}")
        checks = {
            "plane": (self.plane, False),
            "stiffness": (self.stiffness, True),
            "damping": (self.damping, False),
            "plate_mass": (self.plate_mass, True),
            "contact_time": (self.contact_time, True),
            "tip_radius": (self.tip_radius, True),
        }
        for name, (value, positive) in checks.items():
            ok = isinstance(value, (int, float)) and math.isfinite(value)
            ok = ok and (value > 0 if positive else name == "plane" or value >= 0)
            if not ok:
                wanted = "> 0" if positive else ">= 0" if name != "plane" else "finite"
                raise InvalidParameterError(f"Wall: {name} = {value!r}; expected a finite number {wanted}")


class ContactRecord(NamedTuple):
    """The wall plant's record, one row per MuJoCo substep (arrays of shape (K,)).

    Attributes:
        t: the substep's start [s] (the plant's clock, from its ``reset``).
        dt: the substep's length [s] (dt / substeps; shorter where a force window cuts a period).
        force: the contact's normal force on the tip, MuJoCo's ``mj_contactForce`` [N] (≥ 0).
        penetration: how deep the tip is in the wall, −dist of MuJoCo's contact (0 without one) [m].
        plate: the soft wall plate's displacement x [m] (0 for the rigid wall).
        plate_velocity: the plate's velocity ẋ [m/s] at the substep's end.
        wall_on: whether the wall was there over the substep.
        q: the robot's joints at the substep's start, (K, n).
        v: their velocities at the substep's start, (K, n).
        q_next: the joints at the substep's end, (K, n).
        v_next: their velocities at the substep's end, (K, n).
        tau: the generalized force applied to the joints over the substep, (K, n) [N·m].
    """

    t: np.ndarray
    dt: np.ndarray
    force: np.ndarray
    penetration: np.ndarray
    plate: np.ndarray
    plate_velocity: np.ndarray
    wall_on: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_next: np.ndarray
    v_next: np.ndarray
    tau: np.ndarray


def wall_scene(robot: Robot, wall: Wall) -> Any:
    """The ``mujoco.MjModel`` of the robot with its tip sphere and the wall (see the module docstring)."""
    import mujoco

    spec = mujoco_spec(robot)
    frame_body = wall.tip_frame
    if frame_body not in [body.name for body in spec.bodies]:
        raise InvalidParameterError(
            f"Wall: tip_frame = {frame_body!r} is no body of '{robot.name}' in MuJoCo; "
            f"expected one of {[body.name for body in spec.bodies]}"
        )
    for geom in spec.geoms:  # the robot's own geoms collide with nothing: the tip alone touches
        geom.contype = geom.conaffinity = 0
    solref = [wall.contact_time, 1.0]
    spec.body(frame_body).add_geom(
        name="tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[wall.tip_radius, 0.0, 0.0],
        contype=1, conaffinity=0, condim=1, solref=solref, mass=0.0,
    )  # fmt: skip
    height = float(robot.frame_position(np.zeros(robot.nv), wall.tip_frame)[2])
    centre = [wall.plane + _HALF_THICKNESS, 0.0, height]
    box = {
        "name": "wall", "type": mujoco.mjtGeom.mjGEOM_BOX, "size": [_HALF_THICKNESS, *_HALF_WIDTH],
        "contype": 0, "conaffinity": 1, "condim": 1, "solref": solref,
    }  # fmt: skip
    if wall.kind == "rigid":
        spec.worldbody.add_geom(pos=centre, **box)
    else:
        plate = spec.worldbody.add_body(name="plate", pos=centre)
        joint = plate.add_joint(name="plate", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
        # a number in older MuJoCo, a polynomial's coefficients (linear first) in 4.x
        joint.stiffness = _coefficients(joint.stiffness, wall.stiffness)
        joint.damping = _coefficients(joint.damping, wall.damping)
        plate.add_geom(mass=wall.plate_mass, **box)
    model = mujoco_model(robot, contacts=True, spec=spec)
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_EULER)
    # the Newton solver to convergence: its forces (efc_force, what mj_contactForce reads) are then
    # the ones its accelerations applied (at MuJoCo's default 1e-8 they differed by up to 3e-4 N·m)
    model.opt.tolerance = 1e-14
    model.opt.iterations = 200
    return model


def _coefficients(current: Any, linear: float) -> Any:
    """``linear`` in the form MuJoCo's spec holds ``current`` in: a number, or [linear, 0, …]."""
    if np.ndim(current) == 0:
        return float(linear)
    values = np.zeros(np.shape(current))
    values[0] = linear
    return values


@dataclass(frozen=True)
class WallPlant(MuJoCoPlant):
    """The wall scene as a [`Plant`][pvfc.simulation.Plant]: MuJoCo's contacts, recorded per substep.

    Attributes:
        wall: the wall (its kind, plane, stiffness, the tip).
        remove_at: when the wall goes away [s, on the plant's clock from ``reset``], or None (it stays).
    """

    wall: Wall = Wall()
    remove_at: float | None = None
    _log: list[tuple[Any, ...]] = field(default_factory=list, init=False, repr=False, compare=False)
    _clock: list[float] = field(default_factory=lambda: [0.0], init=False, repr=False, compare=False)
    # Σ qfrc_constraintᵀΔq since reset: the contacts' work on the robot (scene_work)
    _contact_work: list[float] = field(default_factory=lambda: [0.0], init=False, repr=False, compare=False)
    _wall_geom: int = field(default=-1, init=False, repr=False, compare=False)
    _tip_geom: int = field(default=-1, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Compile the scene (unless a model is given) and check ``remove_at``."""
        if self.model is None:
            import mujoco

            model = wall_scene(self.robot, self.wall)
            object.__setattr__(self, "model", model)
            object.__setattr__(self, "data", mujoco.MjData(model))
        super().__post_init__()
        if self.remove_at is not None and not (
            isinstance(self.remove_at, (int, float)) and math.isfinite(self.remove_at) and self.remove_at >= 0
        ):
            raise InvalidParameterError(
                f"remove_at = {self.remove_at!r}; expected None or a finite time >= 0 [s]"
            )
        import mujoco

        object.__setattr__(
            self, "_wall_geom", mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "wall")
        )
        object.__setattr__(self, "_tip_geom", mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "tip"))
        self.reset()

    def reset(self) -> None:
        """The wall back in place, the plate at rest, the clock at 0 and the record emptied."""
        import mujoco

        mujoco.mj_resetData(self.model, self.data)
        self.model.geom_conaffinity[self._wall_geom] = 1
        self._log.clear()
        self._clock[0] = 0.0
        self._contact_work[0] = 0.0

    @property
    def wall_on(self) -> bool:
        """Whether the wall is there now."""
        return bool(self.model.geom_conaffinity[self._wall_geom])

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Advance by ``dt`` in ``substeps`` MuJoCo steps, the wall removed at ``remove_at``, each contact recorded."""
        h = dt / substeps
        friction_work = 0.0
        for _ in range(substeps):
            t = self._clock[0]
            if (
                self.remove_at is not None and self.wall_on and t >= self.remove_at - 1e-6 * h
            ):  # the clock sums substeps: rounding
                self.model.geom_conaffinity[self._wall_geom] = 0
            wall_on = self.wall_on
            q_next, v_next, work, _ = super().step(q, v, tau, h, 1)
            friction_work += work
            # the constraint force of the step just taken (semi-implicit Euler holds it over the step)
            self._contact_work[0] += float(self.data.qfrc_constraint[: q.size] @ (q_next - q))
            force, penetration = self._contact()
            plate, plate_velocity = (
                (float(self.data.qpos[-1]), float(self.data.qvel[-1]))
                if self.wall.kind == "soft"
                else (0.0, 0.0)
            )
            self._log.append(
                (t, h, force, penetration, plate, plate_velocity, wall_on, q, v, q_next, v_next, tau)
            )
            q, v = q_next, v_next
            self._clock[0] = t + h
        return PlantStep(q, v, friction_work)

    def scene_work(self) -> float:
        """The wall's work on the robot since `reset`, Σ qfrc_constraintᵀΔq over the substeps [J] (≤ 0 on contact)."""
        return self._contact_work[0]

    def _contact(self) -> tuple[float, float]:
        """The normal force [N] and the penetration [m] of the tip–wall contact of the last substep."""
        import mujoco

        model, data = self.model, self.data
        wrench = np.zeros(6)
        force = penetration = 0.0
        for i in range(data.ncon):
            contact = data.contact[i]
            if {int(contact.geom1), int(contact.geom2)} != {self._wall_geom, self._tip_geom}:
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            force += float(wrench[0])
            penetration = max(penetration, -float(contact.dist))
        return force, penetration

    def record(self) -> ContactRecord:
        """The contacts since ``reset``, one row per substep."""
        if not self._log:
            n = self.robot.nv
            empty, joints = np.zeros(0), np.zeros((0, n))
            return ContactRecord(
                empty, empty, empty, empty, empty, empty, empty.astype(bool), *([joints] * 5)
            )
        columns = [np.array(column) for column in zip(*self._log, strict=True)]
        return ContactRecord(*columns)
