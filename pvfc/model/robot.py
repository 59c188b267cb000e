"""The robot: Pinocchio's rigid-body dynamics in the paper's local coordinates.

Users work with ``q ∈ Rⁿ`` (joint positions: radians for revolute and continuous joints, metres
for prismatic ones; a continuous joint is an unwrapped angle) and ``v = q̇ ∈ Rⁿ``. Pinocchio's
configuration vector, with its (cos, sin) pair for each continuous joint, stays inside this class.

A robot comes from a URDF ([`Robot.from_urdf`][pvfc.model.robot.Robot.from_urdf]), a xacro file
([`Robot.from_xacro`][pvfc.model.robot.Robot.from_xacro]), an MJCF file
([`Robot.from_mjcf`][pvfc.model.robot.Robot.from_mjcf]), a Pinocchio model
([`Robot.from_pinocchio`][pvfc.model.robot.Robot.from_pinocchio]) or example-robot-data
([`Robot.from_example_robot_data`][pvfc.model.robot.Robot.from_example_robot_data]); each is validated the
same way: the description's syntax, each link's and each moving body's inertia, and M(q) at sampled
configurations. Each constructor names its description and hands it, with its keywords as one
`pvfc.model.loading.LoadOptions`, to [`Robot.load`][pvfc.model.robot.Robot.load] (the loading itself is
`pvfc.model.loading`); meshes and visual geometry are `pvfc.model.visuals`'.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..arguments import finite_array, finite_number
from ..errors import DimensionError, InvalidParameterError, NonFiniteError, URDFError
from .inertia_checks import body_findings, check_model_values, check_validation, massless_joints, report
from .loading import (
    Description,
    ExampleRobotDescription,
    LoadOptions,
    LockedJoints,
    MJCFDescription,
    PinocchioDescription,
    URDFDescription,
    XacroDescription,
    load_model,
)
from .urdf_validation import URDFSource
from .visuals import RobotVisuals

_FLOAT = np.dtype(np.float64)

#: |g(q)| below this at every sampled configuration [N·m or N]: gravity does no work on the robot.
GRAVITY_WORKLESS_TOL = 1e-9
#: M(q) counts as singular when its smallest eigenvalue is below this times its largest diagonal entry.
MASS_MATRIX_RTOL = 1e-12
#: Random configurations (within the limits) at which M(q) is checked, besides q = 0.
MASS_MATRIX_SAMPLES = 3
#: Where unbounded or huge limits are replaced by ±π when configurations are sampled [rad or m].
SAMPLING_BOUND = 1e6


class Robot:
    """A fixed-base robot with one coordinate per degree of freedom.

    Build it with [`from_urdf`][pvfc.model.robot.Robot.from_urdf],
    [`from_xacro`][pvfc.model.robot.Robot.from_xacro], [`from_mjcf`][pvfc.model.robot.Robot.from_mjcf],
    [`from_pinocchio`][pvfc.model.robot.Robot.from_pinocchio],
    [`from_example_robot_data`][pvfc.model.robot.Robot.from_example_robot_data] or ``pvfc.robots.scara()``.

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
        source: the URDF the model came from (None when built from MJCF or a bare Pinocchio model).
        description: what messages call the description: its file, or ``model 'name'``.
        package_dirs: folders that ``package://`` mesh paths are resolved against.
        mesh_dirs: real paths of the folders mesh paths must resolve inside (see
            `pvfc.model.mesh_paths`).
        validation: ``"strict"`` or ``"warn"``, as the robot was loaded.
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
        validation: str = "strict",
        mesh_dirs: Sequence[str] | None = None,
        description: str | None = None,
        reported_links: Sequence[str] = (),
    ):
        """Wrap a Pinocchio model, after checking what its dynamics sees.

        Raises [`URDFError`][pvfc.URDFError] for: a joint that is not one-degree-of-freedom (a
        floating base: see ``fixed_base=``), no moving joint at all, a non-finite placement or
        inertia, a negative mass, and M(q) not positive definite at q = 0 and at
        `MASS_MATRIX_SAMPLES` random configurations. A physically impossible moving body
        (as Pinocchio merged its links across fixed joints) is refused with
        ``validation="strict"`` and loaded with a warning with ``validation="warn"``; a body
        holding one of ``reported_links`` (links the URDF check already warned about) is not
        warned about again.
        """
        self.model = model
        self.validation = check_validation(validation)
        self.data = model.createData()
        self.name = name or model.name
        self.source = source
        self.description = description or (source.name if source is not None else f"model '{self.name}'")
        self.package_dirs = tuple(package_dirs)
        self.mesh_dirs = RobotVisuals.allowed_dirs(self.description, source, self.package_dirs, mesh_dirs)
        self.full_model = full_model if full_model is not None else model
        self.locked_configuration = locked_configuration
        self.locked_joint_ids = tuple(int(i) for i in locked_joint_ids)
        #: the meshes and visual geometry (:mod:`pvfc.model.visuals`), apart from the dynamics
        self.visuals = RobotVisuals(
            self.name,
            self.description,
            source,
            self.package_dirs,
            self.mesh_dirs,
            self.full_model,
            self.locked_joint_ids,
            locked_configuration,
        )
        where = self.description
        if model.nv == 0:
            held = " or locked" if self.locked_joint_ids else ""
            raise URDFError(
                where, "robot", f"has no moving joint (every joint is fixed{held}); PVFC needs at least one"
            )
        self._build_coordinate_maps(where)
        check_model_values(model, where)
        report(where, body_findings(model, reported_links), self.validation)
        self.nv = int(model.nv)
        self._vector_shape = (self.nv,)
        self.lower, self.upper = self._position_limits()
        self.effort_limit = np.array(model.effortLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self._zero = np.zeros(self.nv)
        self._check_mass_matrix(where)
        self.gravity_does_work = self._gravity_does_work()

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, description: Description, options: LoadOptions | None = None) -> Robot:
        """The robot of any description (see `pvfc.model.loading`), loaded with ``options``.

        Every ``from_*`` constructor comes here: `pvfc.model.loading.load_model` reads,
        validates and reduces the description, and the constructor checks its dynamics.
        """
        loaded = load_model(description, options if options is not None else LoadOptions())
        return cls(loaded.model, **loaded.keywords())

    @classmethod
    def from_urdf(
        cls,
        path_or_xml: str | os.PathLike[str] | bytes,
        *,
        locked_joints: LockedJoints = None,
        package_dirs: Sequence[str] | None = None,
        name: str | None = None,
        fixed_base: bool = False,
        validation: str = "strict",
        allowed_mesh_dirs: Sequence[str] = (),
        options: LoadOptions | None = None,
    ) -> Robot:
        """Load a fixed-base robot from a URDF file path or a URDF XML string.

        The URDF is validated first (see
        [`pvfc.model.urdf_validation.validate_urdf`][pvfc.model.validate_urdf]); every problem raises
        [`URDFError`][pvfc.URDFError] naming the file, the element and the value.

        Args:
            path_or_xml: path of a ``.urdf`` file, or the XML text itself (str or bytes).
            locked_joints: joints to remove from the model, held fixed: a list of names (held at
                0) or a mapping name → position [rad or m] (e.g. the Panda's fingers).
            package_dirs: folders for ``package://`` mesh paths (default: the file's folder and its
                two parents).
            name: overrides the URDF's robot name.
            fixed_base: weld a ``floating`` joint on the root link in place (the base held at
                that joint's origin); without it such a joint is refused.
            validation: ``"strict"`` refuses a physically impossible link or body inertia;
                ``"warn"`` loads it with a [`URDFWarning`][pvfc.URDFWarning] (M(q) must still be
                positive definite).
            allowed_mesh_dirs: folders besides the URDF's own and the package folders that mesh
                paths may resolve into (see `pvfc.model.mesh_paths`).
            options: the keywords above as one `pvfc.model.loading.LoadOptions`, instead
                of them (InvalidParameterError when both are given); every ``from_*`` takes it.
        """
        keywords = LoadOptions.of(
            options,
            "from_urdf",
            locked_joints=locked_joints,
            package_dirs=package_dirs,
            name=name,
            fixed_base=fixed_base,
            validation=validation,
            allowed_mesh_dirs=allowed_mesh_dirs,
        )
        return cls.load(URDFDescription(path_or_xml), keywords)

    @classmethod
    def from_xacro(
        cls,
        path: str | os.PathLike[str],
        args: Mapping[str, object] | None = None,
        trusted: bool = False,
        *,
        locked_joints: LockedJoints = None,
        package_dirs: Sequence[str] | None = None,
        name: str | None = None,
        fixed_base: bool = False,
        validation: str = "strict",
        allowed_mesh_dirs: Sequence[str] = (),
        options: LoadOptions | None = None,
    ) -> Robot:
        """Load a robot from a ``.urdf.xacro`` file, expanded by the ``xacro`` package with ``args``.

        ``args`` sets the file's ``<xacro:arg>`` values (as ``xacro file.urdf.xacro name:=value``
        does; strings, numbers or bools); ``$(find pkg)`` resolves against ``package_dirs``
        (default: the file's folder and its two parents). The expanded URDF goes through
        [`from_urdf`][pvfc.model.robot.Robot.from_urdf]'s validation; the other arguments are
        [`from_urdf`][pvfc.model.robot.Robot.from_urdf]'s. Needs the optional extra:
        ``pip install "pvfc[xacro]"`` ([`MissingDependencyError`][pvfc.errors.MissingDependencyError]
        otherwise).

        A xacro is a program: xacro evaluates its ``${...}`` as Python, and its ``$(env)``,
        ``$(eval)``, ``xacro.load_yaml`` and ``<xacro:include>`` read the environment and any file.
        By default (``trusted=False``) it is expanded as data: its expressions may use numbers,
        strings, arithmetic, comparisons, conditionals, properties, macro parameters, xacro's
        math (``pi``, ``sin``, ``radians``…) and basic functions (``min``, ``max``, ``len``…);
        ``$(arg)``, ``$(find pkg)`` and ``$(dirname)`` are resolved; and it reads no file outside
        its own folder, its ROS package (the parent folder when it holds a ``package.xml``) and
        the ``package_dirs`` given. Anything else (attribute access, other calls, ``load_yaml``,
        ``$(env)``, ``$(optenv)``, ``$(eval)``, ``$(cwd)``, an include or package elsewhere) is a
        [`UnsafeDescriptionError`][pvfc.errors.UnsafeDescriptionError] naming the file, the expression or
        element and the construct.

        ``trusted=True`` runs the file as xacro itself does: **as a program**, with this
        process's rights. Its expressions can call any Python, read any file and the
        environment, and ``$(find)`` falls back to ROS's package index. Use it only for a xacro
        you would run as a script.
        """
        keywords = LoadOptions.of(
            options,
            "from_xacro",
            locked_joints=locked_joints,
            package_dirs=package_dirs,
            name=name,
            fixed_base=fixed_base,
            validation=validation,
            allowed_mesh_dirs=allowed_mesh_dirs,
        )
        return cls.load(XacroDescription(path, args, trusted), keywords)

    @classmethod
    def from_mjcf(
        cls,
        path_or_xml: str | os.PathLike[str] | bytes,
        *,
        locked_joints: LockedJoints = None,
        name: str | None = None,
        fixed_base: bool = False,
        validation: str = "strict",
        options: LoadOptions | None = None,
    ) -> Robot:
        """Load a robot from a MuJoCo MJCF file (or its XML text), through Pinocchio's MJCF parser.

        MJCF angles follow the file's ``<compiler angle>`` (degrees by default), as MuJoCo reads
        them. A ``<freejoint>`` on a top-level body is a floating base: ``fixed_base=True``
        welds it at the body's pose in the file (``qpos0``); without it the robot is refused.
        The robot has no `source` (no URDF visuals); the other arguments are
        [`from_urdf`][pvfc.model.robot.Robot.from_urdf]'s.
        """
        keywords = LoadOptions.of(
            options,
            "from_mjcf",
            locked_joints=locked_joints,
            name=name,
            fixed_base=fixed_base,
            validation=validation,
        )
        return cls.load(MJCFDescription(path_or_xml), keywords)

    @classmethod
    def from_pinocchio(
        cls,
        model: Any,
        *,
        locked_joints: LockedJoints = None,
        name: str | None = None,
        fixed_base: bool = False,
        validation: str = "strict",
        options: LoadOptions | None = None,
    ) -> Robot:
        """A robot from a ``pinocchio.Model`` or ``pinocchio.RobotWrapper`` you already have (not modified).

        ``fixed_base=True`` welds each free-flyer joint on the world at the identity (the
        model's neutral configuration): the base at the world's origin. The model gets the
        same checks as a loaded one (bodies, M(q)); the other arguments are
        [`from_urdf`][pvfc.model.robot.Robot.from_urdf]'s.
        """
        keywords = LoadOptions.of(
            options,
            "from_pinocchio",
            locked_joints=locked_joints,
            name=name,
            fixed_base=fixed_base,
            validation=validation,
        )
        return cls.load(PinocchioDescription(model), keywords)

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        *,
        locked_joints: LockedJoints = None,
        fixed_base: bool = False,
        validation: str = "strict",
        allowed_mesh_dirs: Sequence[str] = (),
        options: LoadOptions | None = None,
    ) -> Robot:
        """Load a robot shipped by example-robot-data, e.g. ``"panda"``, ``"ur5"``, ``"talos"``.

        The Panda has 9 coordinates (7 arm joints and 2 fingers); lock the fingers with
        ``locked_joints=["panda_finger_joint1", "panda_finger_joint2"]`` for the 7-DoF arm.
        A floating-base robot (quadrupeds, humanoids, the loaders with ``free_flyer``) needs
        ``fixed_base=True``: its base link is welded to the world's origin, and with
        ``locked_joints=`` one limb can be driven with the rest held (Talos's left arm, say).
        ``talos_legs`` keeps the legs only, as its loader does. SDF-only robots (Cassie) are
        refused. The other arguments are [`from_urdf`][pvfc.model.robot.Robot.from_urdf]'s.
        """
        keywords = LoadOptions.of(
            options,
            "from_example_robot_data",
            locked_joints=locked_joints,
            fixed_base=fixed_base,
            validation=validation,
            allowed_mesh_dirs=allowed_mesh_dirs,
        )
        return cls.load(ExampleRobotDescription(name), keywords)

    def _build_coordinate_maps(self, where: str) -> None:
        direct_q, direct_v, wrapped_q, wrapped_v, names = [], [], [], [], [""] * self.model.nv
        for joint_id in range(1, self.model.njoints):
            joint = self.model.joints[joint_id]
            joint_name = self.model.names[joint_id]
            if joint.nv != 1 or joint.nq not in (1, 2):
                floating = joint.shortname() == "JointModelFreeFlyer"
                hint = "; fixed_base=True welds a floating base in place" if floating else ""
                raise URDFError(
                    where,
                    f"joint '{joint_name}'",
                    f"Pinocchio type {joint.shortname()} (nq={joint.nq}, nv={joint.nv}) is not supported: "
                    f"floating, spherical and planar joints have no local coordinates here{hint}",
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
        # the same maps as the kernels read them: per local coordinate, its index in Pinocchio's
        # configuration and 1 for a continuous joint ((cos, sin) from there)
        self._pinocchio_layout = np.zeros((self.model.nv, 2), dtype=np.int64)
        self._pinocchio_layout[self._direct_v, 0] = self._direct_q
        self._pinocchio_layout[self._wrapped_v, 0] = self._wrapped_q
        self._pinocchio_layout[self._wrapped_v, 1] = 1

    def _position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        lower = np.full(self.nv, -np.inf)
        upper = np.full(self.nv, np.inf)
        lower[self._direct_v] = self.model.lowerPositionLimit[self._direct_q]
        upper[self._direct_v] = self.model.upperPositionLimit[self._direct_q]
        return lower, upper

    def sampling_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box (lower, upper) that `random_configuration` draws from [rad or m].

        The position limits, except that an unbounded or huge limit (beyond
        ±`SAMPLING_BOUND`) and a range of zero width (lower = upper, as a URDF's unset
        ``<limit>`` reads) become [-π, π].
        """
        bounded = (np.abs(self.lower) <= SAMPLING_BOUND) & (np.abs(self.upper) <= SAMPLING_BOUND)
        bounded &= self.upper > self.lower
        return np.where(bounded, self.lower, -math.pi), np.where(bounded, self.upper, math.pi)

    def _check_mass_matrix(self, where: str) -> None:
        rng = np.random.default_rng(0)
        samples = [np.zeros(self.nv)] + [self.random_configuration(rng) for _ in range(MASS_MATRIX_SAMPLES)]
        for k, q in enumerate(samples):
            M = self.mass_matrix(q)
            at = "q = 0" if k == 0 else f"q = {_vector_text(q)}"
            if not np.all(np.isfinite(M)):
                raise URDFError(where, "robot", f"M(q) has non-finite entries at {at}")
            eigenvalues, vectors = np.linalg.eigh(M)
            scale = max(float(np.diag(M).max()), 1e-300)
            if eigenvalues[0] > MASS_MATRIX_RTOL * scale:
                continue
            raise self._singular(where, at, eigenvalues, vectors[:, 0])

    def _singular(self, where: str, at: str, eigenvalues: np.ndarray, null: np.ndarray) -> URDFError:
        """The error for a singular M(q): the joints that move no mass, else those along its null vector."""
        smallest = f"smallest eigenvalue {eigenvalues[0]:.3g}, largest {eigenvalues[-1]:.3g}"
        joints = massless_joints(self.model)
        if joints:
            one = len(joints) == 1
            problem = (
                f"{'moves' if one else 'move'} no mass: M(q) is singular at {at} ({smallest}); give the "
                f"links {'it moves' if one else 'they move'} an <inertial> with mass > 0"
            )
        else:
            weights = np.abs(null)
            joints = [self.joint_names[i] for i in np.argsort(-weights) if weights[i] >= 0.5 * weights.max()]
            one = len(joints) == 1
            problem = (
                f"M(q) is singular at {at} ({smallest}): the links {'it moves' if one else 'they move'} have "
                "no inertia about the axis (point masses or rods on it); give them rotational inertia"
            )
        listed = ", ".join(f"'{name}'" for name in joints)
        element = f"joint {listed}" if one else f"joints {listed}"
        return URDFError(
            where, element, f"{problem}, or lock {'it' if one else 'them'}: locked_joints={joints}"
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
        return self._derived(model, f"{self.name} (inertia ×{np.asarray(scale).tolist()})")

    def with_payload(self, mass: float, offset: ArrayLike = (0.0, 0.0, 0.0)) -> Robot:
        """The robot with a point mass [kg] fixed to its last moving body, ``offset`` [m] from its joint.

        An unmodelled payload: give the result to the plant and keep this robot in the controller.
        """
        mass = finite_number("payload mass", mass, nonnegative=True, unit="kg")
        lever = finite_array(
            "payload offset", offset, (3,), "3 finite coordinates [m] in the last body's joint frame"
        )
        model = self.model.copy()
        last = model.njoints - 1
        point = pin.Inertia(mass, lever, np.zeros((3, 3)))
        model.inertias[last] = model.inertias[last] + point
        return self._derived(model, f"{self.name} (+{mass:g} kg payload)")

    def _derived(self, model: pin.Model, name: str) -> Robot:
        """A robot on another model of the same joints (a plant that differs from the controller's model)."""
        return Robot(
            model,
            name=name,
            source=self.source,
            package_dirs=self.package_dirs,
            full_model=self.full_model,
            locked_configuration=self.locked_configuration,
            locked_joint_ids=self.locked_joint_ids,
            validation=self.validation,
            mesh_dirs=self.mesh_dirs,
            description=self.description,
        )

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
            pairs_array: np.ndarray = np.exp(1j * q).view(np.float64)
            return pairs_array
        pairs = np.exp(1j * q[self._wrapped_v]).view(np.float64)
        q_pin = np.empty(self.model.nq)
        q_pin[self._direct_q] = q[self._direct_v]
        q_pin[self._pair_q] = pairs
        return q_pin

    def to_pinocchio_batch(self, Q: np.ndarray) -> np.ndarray:
        """Pinocchio configurations of the rows of Q (shape (N, n)), as the columns of an (nq, N) array."""
        Q = np.asarray(Q, dtype=float)
        if self._identity_map:
            return Q.T  # Fortran order: the column-major layout Pinocchio's batch algorithms take
        # exp(iθ) viewed as floats is the interleaved (cos θ, sin θ) pair, as in to_pinocchio
        if self._all_wrapped:
            all_pairs: np.ndarray = np.exp(1j * Q).view(np.float64).T
            return all_pairs
        Q_pin = np.empty((Q.shape[0], self.model.nq))
        Q_pin[:, self._direct_q] = Q[:, self._direct_v]
        Q_pin[:, self._pair_q] = np.exp(1j * Q[:, self._wrapped_v]).view(np.float64)
        return Q_pin.T

    def to_local(self, q_pin: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Local coordinates of a Pinocchio configuration vector (the inverse of `to_pinocchio`).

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
        if (
            isinstance(dt, bool)
            or not isinstance(dt, (int, float, np.floating, np.integer))
            or not math.isfinite(dt)
        ):
            raise InvalidParameterError(f"dt = {dt!r}; expected a finite number [s]")
        q_pin = pin.integrate(self.model, self.to_pinocchio(q), self.check_vector(v, "v") * dt)
        return self.to_local(q_pin, reference=q + np.asarray(v) * dt)

    def check_vector(self, x: ArrayLike, name: str) -> np.ndarray:
        """``x`` as a float array of shape (n,); DimensionError if the shape is wrong, NonFiniteError for NaN or inf."""
        # the control loop's case first, in the fewest calls: a finite float vector of the right size
        if (
            type(x) is np.ndarray
            and x.dtype is _FLOAT
            and x.shape == self._vector_shape
            and math.isfinite(sum(x.tolist()))
        ):
            return x
        if isinstance(x, np.ndarray) and x.dtype.kind == "c":  # numpy would drop the imaginary part
            raise InvalidParameterError(f"{name} = {x.tolist()!r}; expected {self.nv} real numbers")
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
    # Each method checks its vectors (shape, finite: a NaN in q would give a finite, wrong M);
    # the control law's hot path calls Pinocchio directly on vectors it checked once.
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) ∈ Rⁿˣⁿ (CRBA) [kg·m² / kg]."""
        q = self.check_vector(q, "q")
        M: np.ndarray = pin.crba(self.model, self.data, self.to_pinocchio(q))
        return M

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, v) ∈ Rⁿˣⁿ of eq. (4), the Christoffel form (Ṁ = C + Cᵀ)."""
        q, v = self.check_vector(q, "q"), self.check_vector(v, "v")
        C: np.ndarray = pin.computeCoriolisMatrix(self.model, self.data, self.to_pinocchio(q), v).copy()
        return C

    def coriolis_vector(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v = rnea(q, v, 0) − g(q) ∈ Rⁿ [N·m]."""
        q, v = self.check_vector(q, "q"), self.check_vector(v, "v")
        q_pin = self.to_pinocchio(q)
        c: np.ndarray = pin.rnea(self.model, self.data, q_pin, v, self._zero) - pin.computeGeneralizedGravity(
            self.model, self.data, q_pin
        )
        return c

    def christoffel_product(self, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """C(q, a) b, symmetric in a and b, by polarization: ¼[c(a + b) − c(a − b)] with c(x) = C(q, x)x."""
        q, a, b = self.check_vector(q, "q"), self.check_vector(a, "a"), self.check_vector(b, "b")
        q_pin = self.to_pinocchio(q)
        product: np.ndarray = 0.25 * (
            pin.rnea(self.model, self.data, q_pin, a + b, self._zero)
            - pin.rnea(self.model, self.data, q_pin, a - b, self._zero)
        )
        return product

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity g(q) ∈ Rⁿ [N·m / N], gravity along the URDF world's −z."""
        q = self.check_vector(q, "q")
        g: np.ndarray = pin.computeGeneralizedGravity(self.model, self.data, self.to_pinocchio(q))
        return g

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ vᵀ M(q) v [J]."""
        q, v = self.check_vector(q, "q"), self.check_vector(v, "v")
        return float(pin.computeKineticEnergy(self.model, self.data, self.to_pinocchio(q), v))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹(τ − C(q, v)v − g(q)) by Pinocchio's ABA [rad/s² / m/s²]."""
        q, v, tau = self.check_vector(q, "q"), self.check_vector(v, "v"), self.check_vector(tau, "tau")
        a: np.ndarray = pin.aba(self.model, self.data, self.to_pinocchio(q), v, tau)
        return a

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ = M(q)a + C(q, v)v + g(q) by Pinocchio's RNEA [N·m / N]."""
        q, v, a = self.check_vector(q, "q"), self.check_vector(v, "v"), self.check_vector(a, "a")
        tau: np.ndarray = pin.rnea(self.model, self.data, self.to_pinocchio(q), v, a)
        return tau

    def joint_origins(self, q: np.ndarray) -> np.ndarray:
        """World positions of the joint frames at q, shape (n_joints + 1, 3), the base first [m]."""
        pin.forwardKinematics(self.model, self.data, self.to_pinocchio(self.check_vector(q, "q")))
        return np.array([placement.translation for placement in self.data.oMi])

    def frame_id(self, frame: str) -> int:
        """Pinocchio's index of a URDF link or frame; ValueError listing the frames if there is none."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            names = [f.name for f in self.model.frames]
            raise InvalidParameterError(f"robot '{self.name}' has no frame {frame!r}; frames are {names}")
        return int(self.model.getFrameId(frame))

    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of a URDF link or frame at q [m]."""
        position: np.ndarray = self.frame_pose(q, frame).translation.copy()
        return position

    def frame_pose(self, q: ArrayLike, frame: str) -> pin.SE3:
        """The world placement of a URDF link or frame at q: ``.translation`` [m], ``.rotation`` (3 × 3)."""
        frame_id = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self.to_pinocchio(self.check_vector(q, "q")))
        return pin.SE3(self.data.oMf[frame_id])  # a copy: data.oMf is overwritten by the next call

    def frame_jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Translational Jacobian ∂x/∂q of a frame's origin, world-aligned (3 × n) [m/rad or m/m]."""
        frame_id = self.frame_id(frame)
        J = pin.computeFrameJacobian(
            self.model,
            self.data,
            self.to_pinocchio(self.check_vector(q, "q")),
            frame_id,
            pin.LOCAL_WORLD_ALIGNED,
        )
        linear: np.ndarray = J[:3].copy()
        return linear

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the position limits (see `sampling_box`)."""
        lower, upper = self.sampling_box()
        return rng.uniform(lower, upper)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, joints={list(self.joint_names)})"


def _vector_text(q: np.ndarray, shown: int = 12) -> str:
    """A configuration for a message: rounded, and cut after ``shown`` entries."""
    values = [round(float(x), 3) for x in q]
    if len(values) <= shown:
        return str(values)
    return f"[{', '.join(map(str, values[:shown]))}, … ({len(values)} joints)]"
