"""Validation of a URDF before Pinocchio sees it.

Pinocchio's parser accepts negative masses, indefinite inertias and zero axes silently, and on a
malformed file says only "does not contain a valid URDF model". Each check here raises a
:class:`~pvfc.errors.URDFError` naming the file, the element and the bad value.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import yourdfpy
from lxml import etree

from ..errors import URDFError

#: Joint types a fixed-base manipulator model may use.
SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
_KNOWN_JOINT_TYPES = SUPPORTED_JOINT_TYPES + ("floating", "planar")

#: Relative tolerance of the inertia checks (URDF files often carry 6 significant digits).
INERTIA_RTOL = 1e-9


@dataclass(frozen=True)
class URDFSource:
    """A URDF's text and where it came from.

    Attributes:
        xml: the URDF document.
        name: what error messages call it: the file path, or ``"<URDF string>"``.
        directory: folder that relative mesh paths are resolved against (None for a string).
    """

    xml: str
    name: str
    directory: str | None


def read_urdf(path_or_xml: str | os.PathLike) -> URDFSource:
    """Read a URDF from a file path, or take it as given when it is the XML text itself."""
    text = os.fspath(path_or_xml)
    if text.lstrip().startswith("<"):
        return URDFSource(xml=text, name="<URDF string>", directory=None)
    if not os.path.isfile(text):
        raise URDFError(text, "file", "does not exist (expected a path to a .urdf file or the URDF XML text)")
    with open(text, encoding="utf-8") as stream:
        return URDFSource(xml=stream.read(), name=text, directory=os.path.dirname(os.path.abspath(text)))


def validate_urdf(source: URDFSource) -> yourdfpy.URDF:
    """Check a URDF for everything that would make a garbage or unsupported model.

    Returns the parsed description (yourdfpy, no meshes loaded). Raises :class:`URDFError` on:
    malformed XML, a root element other than ``<robot>``, duplicate names, a joint naming an
    undeclared link, a link with two parents, more than one root link, an unsupported joint type
    (floating, planar or unknown), a zero joint axis, a revolute/prismatic joint with lower > upper
    or a negative effort, a negative or zero mass carrying inertia, and an inertia that is not
    symmetric positive definite or breaks the triangle inequality.

    A link whose ``<inertial>`` has mass 0 and inertia 0 is a massless frame (common for tool
    frames, e.g. ``panda_hand_tcp``) and is accepted. Mimic joints are kept as independent joints,
    as Pinocchio's parser does by default.
    """
    name = source.name
    try:
        root = etree.fromstring(source.xml.encode("utf-8"), parser=etree.XMLParser(remove_blank_text=True))
    except etree.XMLSyntaxError as err:
        raise URDFError(name, f"line {err.lineno}", f"malformed XML: {err.msg}") from None
    etree.strip_tags(root, etree.Comment)  # as yourdfpy's own loader does
    if root.tag != "robot":
        raise URDFError(name, f"root element <{root.tag}>", "expected <robot>")

    _check_joint_types(name, root)
    try:
        urdf = yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=root),
            build_scene_graph=False,
            load_meshes=False,
        )
    except Exception as err:  # yourdfpy raises bare Python errors on bad attributes
        raise URDFError(name, "robot", f"cannot be parsed: {type(err).__name__}: {err}") from None

    _check_tree(name, urdf.robot)
    for joint in urdf.robot.joints:
        _check_joint(name, joint)
    for link in urdf.robot.links:
        _check_inertial(name, link)
    return urdf


def _check_joint_types(name: str, root: etree._Element) -> None:
    for joint in root.iter("joint"):
        if joint.getparent() is not root:
            continue  # <joint> inside <transmission> is a reference, not a joint
        joint_name = joint.get("name")
        joint_type = joint.get("type")
        if joint_name is None:
            raise URDFError(name, "joint", "has no name attribute")
        if joint_type not in _KNOWN_JOINT_TYPES:
            raise URDFError(
                name,
                f"joint '{joint_name}'",
                f"unknown type {joint_type!r}; expected one of {_KNOWN_JOINT_TYPES}",
            )
        if joint_type not in SUPPORTED_JOINT_TYPES:
            raise URDFError(
                name,
                f"joint '{joint_name}'",
                f"type '{joint_type}' is not supported: pvfc drives fixed-base robots whose joints are "
                f"{', '.join(SUPPORTED_JOINT_TYPES)}",
            )


def _check_tree(name: str, robot: yourdfpy.Robot) -> None:
    link_names = [link.name for link in robot.links]
    _check_unique(name, "link", link_names)
    _check_unique(name, "joint", [joint.name for joint in robot.joints])
    declared = set(link_names)
    parent_of: dict[str, str] = {}
    for joint in robot.joints:
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in declared:
                raise URDFError(name, f"joint '{joint.name}'", f"{role} link '{link}' is not declared")
        if joint.child in parent_of:
            raise URDFError(
                name,
                f"link '{joint.child}'",
                f"is the child of two joints ('{parent_of[joint.child]}' and '{joint.name}'); a URDF is a tree",
            )
        parent_of[joint.child] = joint.name
    roots = [link for link in link_names if link not in parent_of]
    if len(roots) != 1:
        raise URDFError(
            name, "robot", f"has {len(roots)} root links {roots}; expected exactly one (a tree of joints)"
        )


def _check_unique(name: str, kind: str, names: list[str]) -> None:
    seen: set[str] = set()
    for item in names:
        if item in seen:
            raise URDFError(name, f"{kind} '{item}'", f"is declared twice; {kind} names must be unique")
        seen.add(item)


def _check_joint(name: str, joint: yourdfpy.Joint) -> None:
    element = f"joint '{joint.name}'"
    if joint.type == "fixed":
        return
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-12:
        raise URDFError(
            name, element, f"axis {axis.tolist()} is zero or not finite; expected a non-zero axis"
        )
    limit = joint.limit
    if limit is None:
        if joint.type in ("revolute", "prismatic"):
            raise URDFError(name, element, f"a {joint.type} joint needs a <limit> element")
        return
    if joint.type in ("revolute", "prismatic"):
        lower, upper = limit.lower, limit.upper
        if lower is not None and upper is not None and lower > upper:
            raise URDFError(name, element, f"limit lower = {lower} > upper = {upper}")
    if limit.effort is not None and not limit.effort >= 0:
        raise URDFError(name, element, f"limit effort = {limit.effort}; expected effort >= 0")
    if limit.velocity is not None and not limit.velocity >= 0:
        raise URDFError(name, element, f"limit velocity = {limit.velocity}; expected velocity >= 0")


def _check_inertial(name: str, link: yourdfpy.Link) -> None:
    inertial = link.inertial
    if inertial is None:
        return
    element = f"link '{link.name}'"
    mass = inertial.mass
    inertia = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)
    if mass is None or not np.isfinite(mass):
        raise URDFError(name, element, f"mass {mass!r} is missing or not finite")
    if not np.all(np.isfinite(inertia)):
        raise URDFError(name, element, f"inertia {inertia.tolist()} has non-finite entries")
    scale = max(np.abs(inertia).max(), 1e-300)
    if mass == 0.0 and np.abs(inertia).max() == 0.0:
        return  # a massless frame
    if mass <= 0.0:
        raise URDFError(name, element, f"mass = {mass} kg; expected mass > 0")
    if np.abs(inertia - inertia.T).max() > INERTIA_RTOL * scale:
        raise URDFError(name, element, f"inertia {inertia.tolist()} is not symmetric")
    moments = np.linalg.eigvalsh(inertia)
    if moments.min() <= INERTIA_RTOL * scale:
        raise URDFError(
            name,
            element,
            f"inertia {_inertia_text(inertia)} has principal moments {moments.tolist()}; "
            "expected a symmetric positive definite matrix",
        )
    total = moments.sum()
    for moment in moments:
        if moment > total - moment + INERTIA_RTOL * scale:
            raise URDFError(
                name,
                element,
                f"inertia {_inertia_text(inertia)} has principal moments {moments.tolist()}, which break the "
                "triangle inequality (each moment must not exceed the sum of the other two): no rigid body has it",
            )


def _inertia_text(inertia: np.ndarray) -> str:
    i = inertia
    return f"(ixx={i[0, 0]:g}, ixy={i[0, 1]:g}, ixz={i[0, 2]:g}, iyy={i[1, 1]:g}, iyz={i[1, 2]:g}, izz={i[2, 2]:g})"
