"""A LASA shape placed on a robot: the data's millimetres to the robot's coordinates, and back.

Two placements, both affine maps p = c + σ(x − m) of the data's plane (x in mm, m the middle of
the shape's bounding box) onto a plane of the robot, σ chosen so the box's longest side fills a
given size:

- ``scara``: joint space. p = (q₁, q₂) in a 2 rad box about (0, π/2) [rad]; the field is learned
  in these coordinates and drives the joints directly. Reached: |q − q*| ≤ 1e-3 rad.
- ``panda``: task space. p = the hand's (x, y) in a 20 cm square about its ready position, in the
  horizontal plane through it [m]; the field is learned there and embedded in the plane by a
  `pvfc.fields.demonstration_contour.DemonstrationContour` (a bounded pull holds the
  height) for a [`TaskSpaceField`][pvfc.fields.TaskSpaceField] with the hand's orientation held.
  Reached: |p − p*| ≤ 1 mm.

A rig also maps paths back (a run's q to p, then to the data's mm, where the LASA scores are
taken), finds the configurations of points of the plane (inverse kinematics for the Panda), and
shapes a push: a generalized force along the plane's direction n, f = m_n a n with
m_n = 1/(nᵀ G⁻¹ n) the robot's inertia along n (G = M(q) for the SCARA's joints; the hand's
translational inertia Λ = (J M⁻¹ Jᵀ)⁻¹ for the Panda, f its force and τ_e = Jᵀf). It gives the
free robot the acceleration a along n, and, with n across the motion, does no work as it starts.
"""

from __future__ import annotations

import difflib
import functools
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pvfc.fields import DemonstrationField, TaskSpaceField, VelocityField
from pvfc.fields.demonstration_contour import DemonstrationContour

from ..errors import InvalidParameterError
from ..model.robot import Robot
from .lasa_data import lasa_demonstrations, lasa_names

__all__ = [
    "JOINT_BOX",
    "ROBOTS",
    "SQUARE",
    "LasaRig",
    "Placement",
    "rig",
    "shape_demonstrations",
]

ROBOTS = ("scara", "panda")
JOINT_BOX = 2.0  # the SCARA's box side [rad]
JOINT_CENTRE = (0.0, 0.5 * math.pi)  # its centre (q₁, q₂) [rad]
SQUARE = 0.2  # the Panda's square side [m]
JOINT_TOLERANCE = 1e-3  # reached, joint space [rad]
TASK_TOLERANCE = 1e-3  # reached, task space [m]


# ---------------------------------------------------------------------------- the data
def shape_demonstrations(shape: str) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The shape's demonstrations (`pvfc.experiments.lasa_data.lasa_demonstrations`: t [s], x (T, 2) [mm]).

    An unknown name is refused with the nearest one.
    """
    names = lasa_names()
    if not isinstance(shape, str) or shape not in names:
        raise InvalidParameterError(f"lasa: shape = {shape!r}{_nearest_shape(str(shape), names)}")
    return tuple(lasa_demonstrations(shape))


def _nearest_shape(shape: str, names: tuple[str, ...]) -> str:
    """`` (did you mean 'GShape'?); the shapes: …``: matched without case (the set writes GShape and Sshape), and the list."""
    by_case = {name.lower(): name for name in names}
    close = difflib.get_close_matches(shape.lower(), list(by_case), n=1, cutoff=0.6)
    guess = f" (did you mean {by_case[close[0]]!r}?)" if close else ""
    return f"{guess}; the shapes: {', '.join(names)}"


# ---------------------------------------------------------------------------- the placement
@dataclass(frozen=True)
class Placement:
    """p = centre + scale · (x − middle): the data's plane [mm] onto the robot's [rad or m]."""

    middle: tuple[float, float]  # [mm]
    centre: tuple[float, float]  # [rad or m]
    scale: float  # [rad/mm or m/mm]

    @classmethod
    def filling(cls, points: np.ndarray, centre: ArrayLike, size: float) -> Placement:
        """The placement whose image of ``points``' bounding box has its longest side ``size``, centred at ``centre``."""
        low, high = points.min(axis=0), points.max(axis=0)
        extent = float(np.max(high - low))
        if not extent > 0.0:
            raise InvalidParameterError(
                "lasa: the demonstrations do not move; expected a shape with extent > 0"
            )
        middle = 0.5 * (low + high)
        c = np.asarray(centre, dtype=float)
        return cls((float(middle[0]), float(middle[1])), (float(c[0]), float(c[1])), size / extent)

    def to_robot(self, x: np.ndarray) -> np.ndarray:
        """Data points (…, 2) [mm] → the robot's plane [rad or m]."""
        return np.asarray(self.centre) + self.scale * (np.asarray(x, dtype=float) - np.asarray(self.middle))

    def to_data(self, p: np.ndarray) -> np.ndarray:
        """The robot's plane (…, 2) → data points [mm]."""
        return np.asarray(self.middle) + (np.asarray(p, dtype=float) - np.asarray(self.centre)) / self.scale


# ---------------------------------------------------------------------------- the robots
@dataclass(frozen=True, eq=False)
class LasaRig:
    """A shape on a robot (module docstring).

    Attributes:
        name: ``"scara"`` or ``"panda"``.
        robot: the robot driven.
        placement: the data's plane onto the robot's.
        tolerance: how near the target counts as reached [rad or m].
        units: the plane's unit (``"rad"`` or ``"m"``).
        frame, ready, height: the Panda's hand, its ready posture and the plane's height (unused
            for the SCARA).
    """

    name: str
    robot: Robot
    placement: Placement
    tolerance: float
    units: str
    frame: str = ""
    ready: tuple[float, ...] = ()
    height: float = 0.0

    @property
    def task_space(self) -> bool:
        """Whether the field lives in the hand's plane (else in the joints)."""
        return bool(self.frame)

    @functools.cached_property
    def orientation(self) -> np.ndarray:
        """The hand's rotation at the ready posture, held (3 × 3)."""
        return self.robot.frame_pose(np.array(self.ready), self.frame).rotation.copy()

    def field(self, planar: DemonstrationField) -> VelocityField:
        """The joint-space field PVFC drives: the planar field itself, or it embedded for the hand."""
        if not self.task_space:
            return planar
        # the plane's coordinates are the hand's (x, y) [m]: the origin below the world's, scale 1
        contour = DemonstrationContour(planar, (0.0, 0.0, self.height), scale=1.0)
        return TaskSpaceField(
            self.robot, self.frame, contour, orientation=self.orientation, posture=np.array(self.ready)
        )

    def plane(self, Q: np.ndarray) -> np.ndarray:
        """The plane's coordinates p of configurations Q (T, n): (T, 2)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if not self.task_space:
            return Q[:, :2].copy()
        return np.array([self.robot.frame_position(q, self.frame)[:2] for q in Q])

    def plane_velocity(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """ṗ at (Q, V) (T, n): (T, 2)."""
        Q, V = np.atleast_2d(Q), np.atleast_2d(V)
        if not self.task_space:
            return V[:, :2].copy()
        return np.array([self.robot.frame_jacobian(q, self.frame)[:2] @ v for q, v in zip(Q, V, strict=True)])

    def configurations(self, P: np.ndarray) -> np.ndarray:
        """Configurations (T, n) putting p at each point of P (T, 2), each solved from the previous one."""
        P = np.atleast_2d(np.asarray(P, dtype=float))
        if not self.task_space:
            return P.copy()
        Q, q = np.empty((len(P), self.robot.nv)), np.array(self.ready)
        for k, p in enumerate(P):
            q = self._inverse_kinematics(p, q)
            Q[k] = q
        return Q

    def _inverse_kinematics(self, p: np.ndarray, q: np.ndarray, iterations: int = 100) -> np.ndarray:
        """The configuration with the hand at (p, height) and the held orientation: Gauss–Newton on log₆."""
        robot, frame = self.robot, self.robot.frame_id(self.frame)
        goal = pin.SE3(self.orientation, np.array([p[0], p[1], self.height]))
        data = robot.model.createData()
        for _ in range(iterations):
            pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio(q))
            error = pin.log6(data.oMf[frame].actInv(goal)).vector
            if float(np.linalg.norm(error)) < 1e-12:
                return q
            J = pin.computeFrameJacobian(robot.model, data, robot.to_pinocchio(q), frame, pin.LOCAL)
            q = robot.integrate(q, J.T @ np.linalg.solve(J @ J.T + 1e-10 * np.eye(6), error))
        raise InvalidParameterError(
            f"lasa: the Panda's hand cannot reach ({p[0]:.4f}, {p[1]:.4f}, {self.height:.4f}) m with its "
            "orientation held; expected a point of the 20 cm square"
        )

    def push_torque(self, q: np.ndarray, direction: np.ndarray, acceleration: float) -> np.ndarray:
        """τ_e at q of a push along the plane's ``direction`` n giving the free robot ``acceleration`` a along it.

        f = m_n a n with m_n = 1/(nᵀG⁻¹n) (module docstring): parallel to n, so across a motion
        it does no work at first [N·m].
        """
        unit = np.zeros(3)
        unit[:2] = np.asarray(direction, dtype=float) / float(np.linalg.norm(direction))
        M = self.robot.mass_matrix(q)
        if not self.task_space:
            n = np.concatenate((unit[:2], np.zeros(self.robot.nv - 2)))
            return acceleration * n / float(n @ np.linalg.solve(M, n))
        J = self.robot.frame_jacobian(q, self.frame)  # (3, n)
        mobility = J @ np.linalg.solve(M, J.T)  # Λ⁻¹
        force = acceleration * unit / float(unit @ mobility @ unit)
        return J.T @ force

    def energy_box(self, Q: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """The joint box Ē is checked over: the configurations Q met, widened by ``margin`` [rad]."""
        return Q.min(axis=0) - margin, Q.max(axis=0) + margin


def rig(name: str, points: np.ndarray) -> LasaRig:
    """The rig of robot ``name`` for a shape whose samples are ``points`` (S, 2) [mm]."""
    if name not in ROBOTS:
        raise InvalidParameterError(f"lasa: robot = {name!r}; expected one of {', '.join(ROBOTS)}")
    if name == "scara":
        from pvfc.robots import scara

        placement = Placement.filling(points, JOINT_CENTRE, JOINT_BOX)
        return LasaRig("scara", scara(), placement, JOINT_TOLERANCE, "rad")
    from .task_circle import ARMS

    arm = ARMS["panda"]
    robot = Robot.from_example_robot_data(arm.example_robot_data, locked_joints=list(arm.locked_joints))
    hand = robot.frame_position(np.array(arm.ready), arm.frame)
    placement = Placement.filling(points, hand[:2], SQUARE)
    return LasaRig("panda", robot, placement, TASK_TOLERANCE, "m", arm.frame, arm.ready, float(hand[2]))
