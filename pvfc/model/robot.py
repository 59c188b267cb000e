"""The robot: Pinocchio's rigid-body dynamics in the paper's local coordinates.

Users work with ``q ∈ Rⁿ`` (joint positions: radians for revolute and continuous joints, metres
for prismatic ones; a continuous joint is an unwrapped angle) and ``v = q̇ ∈ Rⁿ``. Pinocchio's
configuration vector, with its (cos, sin) pair for each continuous joint, stays inside this class.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from os.path import join
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import DimensionError, InvalidParameterError, NonFiniteError, URDFError
from .urdf_validation import URDFSource, read_urdf, validate_urdf

#: |g(q)| below this at every sampled configuration [N·m or N]: gravity does no work on the robot.
GRAVITY_WORKLESS_TOL = 1e-9


class Robot:
    """A fixed-base robot with one coordinate per degree of freedom.

    Build it with :meth:`from_urdf`, :meth:`from_example_robot_data` or ``pvfc.robots.scara()``.

    Attributes:
        model, data: the Pinocchio model and its workspace (joints locked already removed).
        name: the robot's name.
        nv: number of degrees of freedom n.
        joint_names: the name of the joint behind each coordinate, in coordinate order.
        continuous: boolean mask, True where the coordinate is an unwrapped continuous-joint angle.
        lower, upper: position limits in local coordinates (±inf for continuous joints) [rad or m].
        effort_limit: actuator limits from the URDF ``effort`` [N·m or N].
        velocity_limit: from the URDF ``velocity`` [rad/s or m/s].
        gravity_does_work: False when g(q) ≡ 0 (e.g. the SCARA in the horizontal plane).
        source: the URDF the model came from (None when built from a bare Pinocchio model).
        package_dirs: folders that ``package://`` mesh paths are resolved against.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str | None = None,
        source: URDFSource | None = None,
        package_dirs: Sequence[str] = (),
        full_model: pin.Model | None = None,
        locked_configuration: np.ndarray | None = None,
        locked_joint_ids: Sequence[int] = (),
    ):
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.source = source
        self.package_dirs = tuple(package_dirs)
        self.full_model = full_model if full_model is not None else model
        self.locked_configuration = locked_configuration
        self.locked_joint_ids = tuple(int(i) for i in locked_joint_ids)
        where = source.name if source is not None else f"model '{self.name}'"
        self._build_coordinate_maps(where)
        self.nv = int(model.nv)
        self.lower, self.upper = self._position_limits()
        self.effort_limit = np.array(model.effortLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self._zero = np.zeros(self.nv)
        self._check_mass_matrix(where)
        self.gravity_does_work = self._gravity_does_work()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike,
        *,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        package_dirs: Sequence[str] | None = None,
        name: str | None = None,
    ) -> Robot:
        """Load a fixed-base robot from a URDF file path or a URDF XML string.

        The URDF is validated first (see :func:`pvfc.urdf_validation.validate_urdf`); every problem
        raises :class:`~pvfc.errors.URDFError` naming the file, the element and the value.

        Args:
            path_or_xml: path of a ``.urdf`` file, or the XML text itself.
            locked_joints: joints to remove from the model, held fixed: a list of names (held at
                0) or a mapping name → position [rad or m] (e.g. the Panda's fingers).
            package_dirs: folders for ``package://`` mesh paths (default: the file's folder and its
                two parents).
            name: overrides the URDF's robot name.
        """
        source = read_urdf(path_or_xml)
        validate_urdf(source)
        try:
            model = pin.buildModelFromXML(source.xml)
        except (RuntimeError, ValueError) as err:
            raise URDFError(source.name, "robot", f"Pinocchio could not build a model: {err}") from None
        if package_dirs is None:
            package_dirs = _default_package_dirs(source)
        return cls._with_locked_joints(
            model, locked_joints, name=name, source=source, package_dirs=package_dirs
        )

    @classmethod
    def from_example_robot_data(
        cls, name: str, *, locked_joints: Sequence[str] | Mapping[str, float] | None = None
    ) -> Robot:
        """Load a fixed-base robot shipped by example-robot-data, e.g. ``"panda"``, ``"ur5"``.

        The Panda has 9 coordinates (7 arm joints and 2 fingers); lock the fingers with
        ``locked_joints=["panda_finger_joint1", "panda_finger_joint2"]`` for the 7-DoF arm.
        Floating-base robots (quadrupeds, humanoids) are refused.
        """
        from example_robot_data.robots_loader import ROBOTS
        from example_robot_data.utils import getModelPath

        if name not in ROBOTS:
            raise InvalidParameterError(
                f"example-robot-data has no robot {name!r}; available: {', '.join(sorted(ROBOTS))}"
            )
        loader = ROBOTS[name]
        if loader.free_flyer:
            raise URDFError(
                f"example-robot-data '{name}'",
                "root joint",
                "is a floating base; pvfc drives fixed-base robots only",
            )
        if not loader.urdf_filename:
            raise URDFError(
                f"example-robot-data '{name}'", "description", "is not a URDF (SDF models are not supported)"
            )
        relative = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
        model_path = loader.model_path or getModelPath(relative)
        return cls.from_urdf(
            join(model_path, relative),
            locked_joints=locked_joints,
            package_dirs=[os.path.normpath(join(model_path, "..", ".."))],
            name=name,
        )

    @classmethod
    def _with_locked_joints(
        cls,
        model: pin.Model,
        locked_joints: Sequence[str] | Mapping[str, float] | None,
        **kwargs: Any,
    ) -> Robot:
        if not locked_joints:
            return cls(model, **kwargs)
        positions = (
            dict(locked_joints) if isinstance(locked_joints, Mapping) else dict.fromkeys(locked_joints, 0.0)
        )
        where = kwargs["source"].name if kwargs.get("source") else model.name
        q_ref = pin.neutral(model)
        ids = []
        for joint_name, position in positions.items():
            if not model.existJointName(joint_name):
                moving = [model.names[j] for j in range(1, model.njoints)]
                raise URDFError(where, f"locked joint '{joint_name}'", f"does not exist; joints are {moving}")
            joint_id = model.getJointId(joint_name)
            joint = model.joints[joint_id]
            if joint.nq == 2:
                q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(position), math.sin(position))
            else:
                q_ref[joint.idx_q] = position
            ids.append(joint_id)
        reduced = pin.buildReducedModel(model, ids, q_ref)
        return cls(reduced, full_model=model, locked_configuration=q_ref, locked_joint_ids=ids, **kwargs)

    def _build_coordinate_maps(self, where: str) -> None:
        direct_q, direct_v, wrapped_q, wrapped_v, names = [], [], [], [], [""] * self.model.nv
        for joint_id in range(1, self.model.njoints):
            joint = self.model.joints[joint_id]
            joint_name = self.model.names[joint_id]
            if joint.nv != 1 or joint.nq not in (1, 2):
                raise URDFError(
                    where,
                    f"joint '{joint_name}'",
                    f"Pinocchio type {joint.shortname()} (nq={joint.nq}, nv={joint.nv}) is not supported: "
                    "floating, spherical and planar joints have no local coordinates here",
                )
            names[joint.idx_v] = joint_name
            if joint.nq == 1:
                direct_q.append(joint.idx_q)
                direct_v.append(joint.idx_v)
            else:  # continuous joint: (cos θ, sin θ) in Pinocchio
                wrapped_q.append(joint.idx_q)
                wrapped_v.append(joint.idx_v)
        self.joint_names = tuple(names)
        self._direct_q = np.array(direct_q, dtype=int)
        self._direct_v = np.array(direct_v, dtype=int)
        self._wrapped_q = np.array(wrapped_q, dtype=int)
        self._wrapped_v = np.array(wrapped_v, dtype=int)
        self.continuous = np.zeros(self.model.nv, dtype=bool)
        self.continuous[self._wrapped_v] = True
        self._identity_map = not wrapped_q and np.array_equal(self._direct_q, np.arange(self.model.nv))
        self._pair_q = np.stack([self._wrapped_q, self._wrapped_q + 1], axis=1).ravel()
        self._all_wrapped = not direct_q and np.array_equal(self._wrapped_v, np.arange(self.model.nv))
        self._all_wrapped &= np.array_equal(self._pair_q, np.arange(self.model.nq))

    def _position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        lower = np.full(self.nv, -np.inf)
        upper = np.full(self.nv, np.inf)
        lower[self._direct_v] = self.model.lowerPositionLimit[self._direct_q]
        upper[self._direct_v] = self.model.upperPositionLimit[self._direct_q]
        return lower, upper

    def _check_mass_matrix(self, where: str) -> None:
        rng = np.random.default_rng(0)
        for q in (np.zeros(self.nv), rng.uniform(-1.0, 1.0, self.nv)):
            M = self.mass_matrix(q)
            diagonal = np.diag(M)
            if diagonal.min() <= 0.0 or np.linalg.eigvalsh(M).min() <= 1e-12 * max(diagonal.max(), 1e-300):
                light = self.joint_names[int(np.argmin(diagonal))]
                raise URDFError(
                    where,
                    f"joint '{light}'",
                    f"M(q) is singular at q = {q.round(3).tolist()} (smallest eigenvalue "
                    f"{np.linalg.eigvalsh(M).min():.3g}): a joint moves no mass; give the links it moves an "
                    "<inertial> with mass > 0",
                )

    def _gravity_does_work(self) -> bool:
        rng = np.random.default_rng(1)
        samples = [np.zeros(self.nv)] + [rng.uniform(-math.pi, math.pi, self.nv) for _ in range(3)]
        return any(np.abs(self.gravity(q)).max() > GRAVITY_WORKLESS_TOL for q in samples)

    def with_scaled_inertia(self, scale: ArrayLike) -> Robot:
        """A copy whose links' masses and inertias are multiplied by ``scale`` (a float, or one per joint).

        For plant/model mismatch: the per-joint factor scales every link that joint moves directly
        (the joint's own body in Pinocchio's model).
        """
        model = self.model.copy()
        factors = np.broadcast_to(np.asarray(scale, dtype=float), (model.njoints - 1,))
        if np.any(factors <= 0):
            raise InvalidParameterError(f"inertia scale {np.asarray(scale).tolist()}: expected factors > 0")
        for joint_id in range(1, model.njoints):
            inertia = model.inertias[joint_id]
            factor = float(factors[joint_id - 1])
            model.inertias[joint_id] = pin.Inertia(
                inertia.mass * factor, inertia.lever.copy(), inertia.inertia * factor
            )
        return Robot(
            model,
            name=f"{self.name} (inertia ×{np.asarray(scale).tolist()})",
            source=self.source,
            package_dirs=self.package_dirs,
            full_model=self.full_model,
            locked_configuration=self.locked_configuration,
            locked_joint_ids=self.locked_joint_ids,
        )

    def visual_model(self) -> pin.GeometryModel:
        """The URDF's ``<visual>`` geometry on this model (locked joints removed, meshes resolved).

        ``package://`` mesh paths are resolved against :attr:`package_dirs`, as Pinocchio does.
        """
        if self.source is None:
            raise InvalidParameterError(
                f"robot '{self.name}' was not built from a URDF: it has no visual geometry"
            )
        try:
            geometry = pin.buildGeomFromUrdfString(
                self.full_model,
                self.source.xml,
                pin.GeometryType.VISUAL,
                package_dirs=list(self.package_dirs),
            )
        except (RuntimeError, ValueError) as err:
            raise URDFError(
                self.source.name,
                "visual",
                f"could not be loaded (package_dirs {list(self.package_dirs)}): {err}",
            ) from None
        if self.locked_joint_ids:
            _, geometry = pin.buildReducedModel(
                self.full_model, geometry, list(self.locked_joint_ids), self.locked_configuration
            )
        return geometry

    # ------------------------------------------------------------------ coordinates
    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration vector for local coordinates q (cos/sin for continuous joints)."""
        if self._identity_map:
            return q
        # exp(iθ) viewed as floats is the interleaved (cos θ, sin θ) pair Pinocchio stores
        if self._all_wrapped:
            if self.nv <= 8:  # Python's math beats numpy's dispatch on a handful of angles
                pairs: list[float] = []
                for angle in q.tolist():
                    pairs.append(math.cos(angle))
                    pairs.append(math.sin(angle))
                return np.array(pairs)
            return np.exp(1j * q).view(np.float64)
        pairs = np.exp(1j * q[self._wrapped_v]).view(np.float64)
        q_pin = np.empty(self.model.nq)
        q_pin[self._direct_q] = q[self._direct_v]
        q_pin[self._pair_q] = pairs
        return q_pin

    def from_pinocchio(self, q_pin: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Local coordinates of a Pinocchio configuration.

        Continuous-joint angles are taken in (-π, π], or, with ``reference``, unwrapped to the
        angle nearest to the reference's.
        """
        q_pin = np.asarray(q_pin, dtype=float)
        q = np.empty(self.nv)
        q[self._direct_v] = q_pin[self._direct_q]
        angles = np.arctan2(q_pin[self._wrapped_q + 1], q_pin[self._wrapped_q])
        if reference is not None:
            ref = np.asarray(reference, dtype=float)[self._wrapped_v]
            angles = ref + np.remainder(angles - ref + math.pi, 2.0 * math.pi) - math.pi
        q[self._wrapped_v] = angles
        return q

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float = 1.0) -> np.ndarray:
        """Configuration reached from q moving at constant velocity v for dt, via ``pin.integrate``."""
        q = self.check_vector(q, "q")
        q_pin = pin.integrate(self.model, self.to_pinocchio(q), self.check_vector(v, "v") * dt)
        return self.from_pinocchio(q_pin, reference=q + np.asarray(v) * dt)

    def check_vector(self, x: ArrayLike, name: str) -> np.ndarray:
        """``x`` as a float array of shape (n,); DimensionError if the shape is wrong, NonFiniteError for NaN or inf."""
        try:
            array = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise InvalidParameterError(f"{name} = {x!r}; expected {self.nv} real numbers") from None
        if array.shape != (self.nv,):
            raise DimensionError(
                f"{name} has shape {array.shape}; expected ({self.nv},) for robot '{self.name}'"
            )
        # a NaN or ±inf entry makes the sum non-finite (a finite sum that overflows is let through
        # below); summing a list beats a numpy reduction at these sizes
        if not math.isfinite(sum(array.tolist())):
            bad = np.flatnonzero(~np.isfinite(array))
            if bad.size:
                raise NonFiniteError(
                    f"{name} has non-finite entries {array[bad].tolist()} at indices {bad.tolist()} "
                    f"(joints {[self.joint_names[i] for i in bad]})"
                )
        return array

    # ------------------------------------------------------------------ dynamics, eq. (4)
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) ∈ Rⁿˣⁿ (CRBA) [kg·m² / kg]."""
        M: np.ndarray = pin.crba(self.model, self.data, self.to_pinocchio(q))
        return M

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, v) ∈ Rⁿˣⁿ of eq. (4), the Christoffel form (Ṁ = C + Cᵀ)."""
        C: np.ndarray = pin.computeCoriolisMatrix(self.model, self.data, self.to_pinocchio(q), v).copy()
        return C

    def coriolis_vector(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v = rnea(q, v, 0) − g(q) ∈ Rⁿ [N·m]."""
        q_pin = self.to_pinocchio(q)
        c: np.ndarray = pin.rnea(self.model, self.data, q_pin, v, self._zero) - pin.computeGeneralizedGravity(
            self.model, self.data, q_pin
        )
        return c

    def christoffel_product(self, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """C(q, a) b, symmetric in a and b, by polarization: ¼[c(a + b) − c(a − b)] with c(x) = C(q, x)x."""
        q_pin = self.to_pinocchio(q)
        product: np.ndarray = 0.25 * (
            pin.rnea(self.model, self.data, q_pin, a + b, self._zero)
            - pin.rnea(self.model, self.data, q_pin, a - b, self._zero)
        )
        return product

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity g(q) ∈ Rⁿ [N·m / N], gravity along the URDF world's −z."""
        g: np.ndarray = pin.computeGeneralizedGravity(self.model, self.data, self.to_pinocchio(q))
        return g

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ vᵀ M(q) v [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, self.to_pinocchio(q), v))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹(τ − C(q, v)v − g(q)) by Pinocchio's ABA [rad/s² / m/s²]."""
        a: np.ndarray = pin.aba(self.model, self.data, self.to_pinocchio(q), v, tau)
        return a

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ = M(q)a + C(q, v)v + g(q) by Pinocchio's RNEA [N·m / N]."""
        tau: np.ndarray = pin.rnea(self.model, self.data, self.to_pinocchio(q), v, a)
        return tau

    def joint_origins(self, q: np.ndarray) -> np.ndarray:
        """World positions of the joint frames at q, shape (n_joints + 1, 3), the base first [m]."""
        pin.forwardKinematics(self.model, self.data, self.to_pinocchio(q))
        return np.array([placement.translation for placement in self.data.oMi])

    def frame_id(self, frame: str) -> int:
        """Pinocchio's index of a URDF link or frame; ValueError listing the frames if there is none."""
        if not self.model.existFrame(frame):
            names = [f.name for f in self.model.frames]
            raise InvalidParameterError(f"robot '{self.name}' has no frame {frame!r}; frames are {names}")
        return int(self.model.getFrameId(frame))

    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of a URDF link or frame at q [m]."""
        frame_id = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self.to_pinocchio(q))
        position: np.ndarray = self.data.oMf[frame_id].translation.copy()
        return position

    def frame_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Translational Jacobian ∂x/∂q of a frame's origin, world-aligned (3 × n) [m/rad or m/m]."""
        frame_id = self.frame_id(frame)
        J = pin.computeFrameJacobian(
            self.model, self.data, self.to_pinocchio(q), frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        linear: np.ndarray = J[:3].copy()
        return linear

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the position limits (continuous joints in [-π, π])."""
        lower = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, math.pi)
        return rng.uniform(lower, upper)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, joints={list(self.joint_names)})"


def _default_package_dirs(source: URDFSource) -> list[str]:
    if source.directory is None:
        return []
    here = source.directory
    return [here, os.path.dirname(here), os.path.dirname(os.path.dirname(here))]
