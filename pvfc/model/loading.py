"""Loading a robot: one function from a description and its `LoadOptions` to a Pinocchio model.

Each ``Robot.from_*`` constructor names its description (`URDFDescription`,
`XacroDescription`, `MJCFDescription`, `PinocchioDescription`,
`ExampleRobotDescription`) and hands it, with the options, to `load_model`. That
function reads the description (`pvfc.model.loaders`), hands the URDF to its validation
([`urdf_validation`][pvfc.model.urdf_validation]), welds a floating base, removes the locked joints and
returns a `LoadedModel`: what ``Robot`` checks (bodies, M(q)) and wraps.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidParameterError, URDFError
from .inertia_checks import check_validation
from .loaders import (
    example_robot,
    expand_xacro,
    floating_root_joints,
    mjcf_model,
    mjcf_reference,
    parents,
    urdf_model,
    weld_floating_root,
)
from .mesh_paths import default_mesh_dirs
from .urdf_validation import URDFSource, check_urdf, read_urdf

__all__ = [
    "Description",
    "ExampleRobotDescription",
    "LoadOptions",
    "LoadedModel",
    "LockedJoints",
    "MJCFDescription",
    "PinocchioDescription",
    "URDFDescription",
    "XacroDescription",
    "load_model",
]

LockedJoints = Sequence[str] | Mapping[str, float] | None


def _frozen(value: Any) -> Any:
    """A list as a tuple and a mapping as a read-only copy; anything else as given (refused where it is read)."""
    if isinstance(value, Mapping):
        return MappingProxyType(dict(value))
    if isinstance(value, list):
        return tuple(value)
    return value


def _is_default(value: Any, default: Any) -> bool:
    """Whether a keyword was left at its default (an empty list counts as the default ``()``)."""
    if default is None or isinstance(default, bool):
        return value is default
    if isinstance(default, tuple):
        return isinstance(value, (list, tuple)) and len(value) == 0
    return isinstance(value, str) and value == default


@dataclass(frozen=True)
class LoadOptions:
    """How a description is loaded: the keywords the ``Robot.from_*`` constructors take, as one value.

    Attributes:
        locked_joints: joints removed from the model, held fixed: names (held at 0) or a mapping
            name → position [rad or m].
        package_dirs: folders for ``package://`` mesh paths and ``$(find pkg)`` (None: the
            description's folder and its two parents).
        name: overrides the description's robot name.
        fixed_base: weld a floating base in place (refused without it).
        validation: ``"strict"`` refuses a physically impossible link or body inertia; ``"warn"``
            loads it with a [`URDFWarning`][pvfc.URDFWarning].
        allowed_mesh_dirs: folders besides the description's own and the package folders that
            mesh paths may resolve into (see `pvfc.model.mesh_paths`).
    """

    locked_joints: LockedJoints = None
    package_dirs: Sequence[str] | None = None
    name: str | None = None
    fixed_base: bool = False
    validation: str = "strict"
    allowed_mesh_dirs: Sequence[str] = ()

    def __post_init__(self) -> None:
        for name in ("locked_joints", "package_dirs", "allowed_mesh_dirs"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @classmethod
    def of(cls, options: LoadOptions | None, constructor: str, **keywords: Any) -> LoadOptions:
        """``options``, or the keywords as options; InvalidParameterError when both are given.

        A keyword left at its default beside ``options`` is no conflict.
        """
        if options is None:
            return cls(**keywords)
        if not isinstance(options, LoadOptions):
            raise InvalidParameterError(
                f"{constructor}: options = {options!r}; expected a pvfc.model.LoadOptions"
            )
        defaults = {f.name: f.default for f in fields(cls)}
        given = [key for key, value in keywords.items() if not _is_default(value, defaults[key])]
        if given:
            raise InvalidParameterError(
                f"{constructor}: options= and the keywords {given} both given; put them in the options"
            )
        return options


@dataclass(frozen=True)
class URDFDescription:
    """A URDF file path, or its XML text (str or bytes)."""

    path_or_xml: str | os.PathLike[str] | bytes


@dataclass(frozen=True)
class XacroDescription:
    """A ``.urdf.xacro`` file, its ``<xacro:arg>`` values, and whether it may run as a program."""

    path: str | os.PathLike[str]
    args: Mapping[str, object] | None = None
    trusted: bool = False


@dataclass(frozen=True)
class MJCFDescription:
    """A MuJoCo MJCF file path, or its XML text."""

    path_or_xml: str | os.PathLike[str] | bytes


@dataclass(frozen=True)
class PinocchioDescription:
    """A ``pinocchio.Model`` or ``pinocchio.RobotWrapper`` (copied, not modified)."""

    model: Any


@dataclass(frozen=True)
class ExampleRobotDescription:
    """A robot example-robot-data ships, by its loader's name."""

    name: str


Description = (
    URDFDescription | XacroDescription | MJCFDescription | PinocchioDescription | ExampleRobotDescription
)


@dataclass(frozen=True)
class LoadedModel:
    """A loaded description, as ``Robot`` takes it: the model and what messages and visuals need.

    The fields after ``model`` are ``Robot``'s keyword arguments (see `keywords`).
    """

    model: pin.Model
    name: str | None = None
    source: URDFSource | None = None
    package_dirs: Sequence[str] = ()
    full_model: pin.Model | None = None
    locked_configuration: np.ndarray | None = None
    locked_joint_ids: Sequence[int] = ()
    validation: str = "strict"
    mesh_dirs: Sequence[str] | None = None
    description: str | None = None
    reported_links: Sequence[str] = field(default=())

    def keywords(self) -> dict[str, Any]:
        """Every field but ``model``, by name (not copied: the models are Pinocchio's)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "model"}


def load_model(description: Description, options: LoadOptions) -> LoadedModel:
    """The model of ``description`` loaded with ``options``: read, validated, welded, locked joints removed.

    Every error names the description; see the ``Robot.from_*`` constructors for what each
    format checks.
    """
    if isinstance(description, URDFDescription):
        return _urdf(read_urdf(description.path_or_xml), options)
    if isinstance(description, XacroDescription):
        source = expand_xacro(
            description.path, description.args, options.package_dirs, trusted=description.trusted
        )
        return _urdf(source, options)
    if isinstance(description, MJCFDescription):
        return _mjcf(description, options)
    if isinstance(description, PinocchioDescription):
        return _pinocchio(description, options)
    if isinstance(description, ExampleRobotDescription):
        return _example_robot_data(description.name, options)
    raise InvalidParameterError(
        f"description = {description!r}; expected one of pvfc.model.loading's descriptions"
    )


def _urdf(source: URDFSource, options: LoadOptions) -> LoadedModel:
    """A URDF (read, or expanded from xacro) validated, welded and reduced."""
    check_validation(options.validation)
    if options.fixed_base:
        source = weld_floating_root(source)
    _, findings = check_urdf(source, options.validation)
    model = urdf_model(source)
    package_dirs = options.package_dirs
    search = list(package_dirs) if package_dirs is not None else _default_package_dirs(source)
    mesh_dirs = default_mesh_dirs(source.directory, package_dirs) + [
        os.fspath(d) for d in options.allowed_mesh_dirs
    ]
    return _with_locked_joints(
        model,
        options.locked_joints,
        name=options.name,
        source=source,
        package_dirs=search,
        validation=options.validation,
        mesh_dirs=mesh_dirs,
        reported_links=[link for finding in findings for link in finding.links],
    )


def _no_mesh_options(options: LoadOptions, constructor: str) -> None:
    """InvalidParameterError for mesh options given to a description without URDF visuals."""
    given = [key for key in ("package_dirs", "allowed_mesh_dirs") if getattr(options, key)]
    if given:
        raise InvalidParameterError(
            f"{constructor} takes no {' or '.join(given)}: its robot has no URDF meshes"
        )


def _mjcf(description: MJCFDescription, options: LoadOptions) -> LoadedModel:
    _no_mesh_options(options, "from_mjcf")
    check_validation(options.validation)
    model, text, reported = mjcf_model(description.path_or_xml, options.validation)
    welded = floating_root_joints(model) if options.fixed_base else []
    return _with_locked_joints(
        model,
        options.locked_joints,
        welded=welded,
        reference=mjcf_reference(model),
        name=options.name,
        description=text.name,
        validation=options.validation,
        reported_links=reported,
    )


def _pinocchio(description: PinocchioDescription, options: LoadOptions) -> LoadedModel:
    _no_mesh_options(options, "from_pinocchio")
    check_validation(options.validation)
    model = description.model
    inner = model if isinstance(model, pin.Model) else getattr(model, "model", None)
    if not isinstance(inner, pin.Model):
        raise InvalidParameterError(
            f"from_pinocchio takes a pinocchio.Model or RobotWrapper; got {type(model).__name__}"
        )
    inner = inner.copy()
    welded = floating_root_joints(inner) if options.fixed_base else []
    return _with_locked_joints(
        inner, options.locked_joints, welded=welded, name=options.name, validation=options.validation
    )


def _example_robot_data(name: str, options: LoadOptions) -> LoadedModel:
    """example-robot-data's URDF of ``name``, loaded as a URDF with its loader's package folder and locked joints."""
    given = [key for key in ("package_dirs", "name") if getattr(options, key) is not None]
    if given:
        raise InvalidParameterError(
            f"from_example_robot_data takes no {' or '.join(given)}: example-robot-data sets them"
        )
    robot = example_robot(name)
    where = f"example-robot-data '{name}'"
    if robot.urdf is None:
        raise URDFError(
            where,
            "description",
            "is an SDF model (Cassie's legs are closed kinematic loops, which a tree model of "
            "independent joints cannot hold); pvfc loads URDF, xacro and MJCF",
        )
    if robot.free_flyer and not options.fixed_base:
        raise URDFError(
            where,
            "root joint",
            "is a floating base; pass fixed_base=True to weld the base in place (and locked_joints= "
            "to hold the joints you do not drive)",
        )
    urdf = LoadOptions(
        locked_joints=_merge_locked(robot.locked, options.locked_joints),
        package_dirs=list(robot.package_dirs),
        name=name,
        fixed_base=options.fixed_base,
        validation=options.validation,
        allowed_mesh_dirs=options.allowed_mesh_dirs,
    )
    return _urdf(read_urdf(robot.urdf), urdf)


def _with_locked_joints(
    model: pin.Model,
    locked_joints: LockedJoints,
    *,
    welded: Sequence[int] = (),
    reference: np.ndarray | None = None,
    **kwargs: Any,
) -> LoadedModel:
    """The model with ``locked_joints`` held at their positions and the ``welded`` joints at ``reference``."""
    if not locked_joints and not welded:
        return LoadedModel(model, **kwargs)
    if isinstance(locked_joints, str | bytes) or not (
        isinstance(locked_joints, Mapping) or hasattr(locked_joints, "__iter__") or locked_joints is None
    ):  # a lone name would be read as its letters
        raise InvalidParameterError(
            f"locked_joints = {locked_joints!r}; expected joint names (a list) or a mapping of names to positions"
        )
    positions = (
        dict(locked_joints) if isinstance(locked_joints, Mapping) else dict.fromkeys(locked_joints or (), 0.0)
    )
    where = kwargs.get("description") or (kwargs["source"].name if kwargs.get("source") else model.name)
    for joint_name, position in positions.items():
        if not isinstance(joint_name, str):
            raise InvalidParameterError(
                f"locked_joints: {joint_name!r} is not a joint name; expected names (str)"
            )
        value: object = position
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
            raise InvalidParameterError(
                f"locked_joints[{joint_name!r}] = {position!r}; expected a finite position [rad or m]"
            )
    q_ref = np.array(reference if reference is not None else pin.neutral(model), dtype=float)
    ids = [int(i) for i in welded]
    for joint_name, position in positions.items():
        if not model.existJointName(joint_name):
            moving = [model.names[j] for j in range(1, model.njoints)]
            raise URDFError(where, f"locked joint '{joint_name}'", f"does not exist; joints are {moving}")
        joint_id = model.getJointId(joint_name)
        joint = model.joints[joint_id]
        lower = float(model.lowerPositionLimit[joint.idx_q]) if joint.nq == 1 else -math.inf
        upper = float(model.upperPositionLimit[joint.idx_q]) if joint.nq == 1 else math.inf
        if lower < upper and not lower - 1e-9 <= position <= upper + 1e-9:  # [0, 0]: limits unset
            raise InvalidParameterError(
                f"locked_joints[{joint_name!r}] = {position:g} is outside the joint's limits [{lower:g}, {upper:g}] "
                f"({where}); expected a position within them"
            )
        if joint.nq == 2 and joint.nv == 1:
            q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(position), math.sin(position))
        elif joint.nq == 1:
            q_ref[joint.idx_q] = position
        else:
            raise URDFError(
                where,
                f"locked joint '{joint_name}'",
                f"has {joint.nq} coordinates; only 1-DoF joints lock at a position",
            )
        ids.append(joint_id)
    reduced = pin.buildReducedModel(model, sorted(set(ids)), q_ref)
    return LoadedModel(reduced, full_model=model, locked_configuration=q_ref, locked_joint_ids=ids, **kwargs)


def _default_package_dirs(source: URDFSource) -> list[str]:
    return [] if source.directory is None else parents(source.directory)


def _merge_locked(base: Sequence[str], locked_joints: LockedJoints) -> LockedJoints:
    """``locked_joints`` plus the joints in ``base`` (held at 0 unless ``locked_joints`` says otherwise)."""
    if not base:
        return locked_joints
    merged = dict.fromkeys(base, 0.0)
    if isinstance(locked_joints, Mapping):
        merged.update(locked_joints)
    else:
        merged.update(dict.fromkeys(locked_joints or (), 0.0))
    return merged
