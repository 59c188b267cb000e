"""Validation of a URDF before Pinocchio sees it.

Pinocchio's parser accepts negative masses, impossible inertias, NaN origins and zero axes
silently, and on a malformed file says only "does not contain a valid URDF model". Each check
here raises a [`URDFError`][pvfc.URDFError] naming the file, the element and the bad value.

Two kinds of check: what makes a description meaningless (malformed XML, a broken tree, a
non-finite number, a negative mass, a mimic joint naming nothing) is always refused; a
physically impossible inertia (not positive semidefinite, or breaking the triangle inequality)
is refused by ``validation="strict"`` and loaded with a warning by ``validation="warn"``.
What the dynamics finally sees (the bodies as Pinocchio merges them across fixed joints, and
M(q)) is checked by [`Robot`][pvfc.Robot].
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

from ..errors import URDFError
from .description_text import check_size, parse_xml, read_description
from .inertia_checks import (
    Finding,
    check_validation,
    inertia_problem,
    inertia_text,
    magnitude_problem,
    report,
)

if TYPE_CHECKING:
    import yourdfpy

__all__ = [
    "SUPPORTED_JOINT_TYPES",
    "URDFSource",
    "URDFTree",
    "check_urdf",
    "read_urdf",
    "urdf_tree",
    "validate_urdf",
]

#: Joint types a fixed-base manipulator model may use.
SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
_KNOWN_JOINT_TYPES = SUPPORTED_JOINT_TYPES + ("floating", "planar")

#: element tag → its numeric attributes and how many numbers each holds
_NUMBERS = {
    "origin": (("xyz", 3), ("rpy", 3)),
    "axis": (("xyz", 3),),
    "limit": (("lower", 1), ("upper", 1), ("effort", 1), ("velocity", 1)),
    "mass": (("value", 1),),
    "inertia": tuple((name, 1) for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
    "mimic": (("multiplier", 1), ("offset", 1)),
    "mesh": (("scale", 3),),
    "box": (("size", 3),),
    "cylinder": (("radius", 1), ("length", 1)),
    "sphere": (("radius", 1),),
    "color": (("rgba", 4),),
    "dynamics": (("damping", 1), ("friction", 1)),
    "safety_controller": tuple(
        (name, 1) for name in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")
    ),
    "calibration": (("rising", 1), ("falling", 1)),
}
#: element tag → the attributes urdfdom cannot do without (it drops the visual or the link)
_REQUIRED = {
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
    # urdfdom drops the whole <inertial> (the link becomes massless) without any of these
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
}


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


def read_urdf(path_or_xml: str | os.PathLike[str] | bytes) -> URDFSource:
    """Read a URDF from a file path, or take it as given when it is the XML text itself.

    The file may be UTF-8, UTF-16 or UTF-32 (with or without a byte-order mark) or any encoding
    its XML declaration names; anything else is a [`URDFError`][pvfc.URDFError] naming the line.
    """
    text = read_description(path_or_xml, "URDF")
    return URDFSource(xml=text.text, name=text.name, directory=text.directory)


def urdf_tree(source: URDFSource) -> etree._Element:
    """The URDF's ``<robot>`` element, parsed safely (see `pvfc.model.description_text.parse_xml`)."""
    root = parse_xml(source.xml, source.name)
    if root.tag != "robot":
        raise URDFError(source.name, f"root element <{root.tag}>", "expected <robot>")
    check_size(source.name, root, ("link",), ("joint",))
    return root


def validate_urdf(source: URDFSource, validation: str = "strict") -> yourdfpy.URDF:
    """Check a URDF (see `check_urdf`) and return it parsed by yourdfpy (no meshes loaded)."""
    check_urdf(source, validation)
    import yourdfpy  # here, not at import: it pulls in trimesh, a second of `import pvfc`

    try:
        return yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=urdf_tree(source)),
            build_scene_graph=False,
            load_meshes=False,
        )
    except Exception as err:  # yourdfpy raises bare Python errors on what the checks do not read
        raise URDFError(source.name, "robot", f"cannot be parsed: {type(err).__name__}: {err}") from None


def check_urdf(source: URDFSource, validation: str = "strict") -> tuple[URDFTree, list[Finding]]:
    """Check a URDF for everything that would make a garbage or unsupported model.

    Returns its links and joints (`URDFTree`) and what ``validation="warn"`` warned about (empty
    with ``"strict"``, which raises instead). Always raises [`URDFError`][pvfc.URDFError] on:
    malformed XML, a DTD or entity, a root element other than ``<robot>``, duplicate names, a
    link or joint without a name, a joint without its ``<parent link>`` or ``<child link>``, a
    joint naming an undeclared link, a link with two parents,
    more than one root link, an unsupported joint type (floating, planar or unknown), an
    ``<origin>``, ``<axis>``, ``<limit>``, ``<mass>``, ``<inertia>``, ``<mimic>`` or mesh
    ``scale`` that is not the right count of finite numbers, a zero axis, a revolute or
    prismatic joint with lower > upper or without a ``<limit>``, a prismatic joint of zero
    range (lower = upper, the defaults 0 included) and a revolute one other than the unset
    ``0 0``, a negative effort or velocity limit, a negative mass, and a mass or inertia entry
    beyond `pvfc.model.inertia_checks.MAX_INERTIA`.

    A link whose inertia is physically impossible (mass 0 with rotational inertia, a negative
    principal moment, or moments breaking the triangle inequality, each within the tolerances
    of `pvfc.model.inertia_checks`), and a mimic joint naming a joint that does not
    exist, itself or a fixed joint, are refused with ``validation="strict"`` and loaded with a
    [`URDFWarning`][pvfc.URDFWarning] each with ``validation="warn"`` (mimic joints are kept
    independent anyway, as Pinocchio's parser does by default). A point mass
    or a rod (positive semidefinite inertia) is possible, and so is a massless frame (mass 0,
    inertia 0, e.g. ``panda_hand_tcp``), whatever joint carries it.
    """
    check_validation(validation)
    name = source.name
    root = urdf_tree(source)
    _check_raw_attributes(name, source.xml)
    _check_joint_types(name, root)
    _check_numbers(name, root)
    tree = URDFTree.read(name, root)
    _check_tree(name, tree)
    joints = {joint.name: joint for joint in tree.joints}
    for joint in tree.joints:
        _check_joint(name, joint)
    findings = [finding for joint in tree.joints if (finding := _mimic_finding(joint, joints))]
    findings += [finding for link in tree.links if (finding := _check_inertial(name, link))]
    report(name, findings, validation)
    return tree, findings


@dataclass(frozen=True)
class Limit:
    """A joint's ``<limit>``: each bound None where the attribute is absent."""

    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class Joint:
    """What the checks read of a ``<joint>``; ``mimic``: the joint it follows ("" without a name, None without ``<mimic>``)."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, ...]
    limit: Limit | None
    mimic: str | None


@dataclass(frozen=True)
class Link:
    """What the checks read of a ``<link>``: ``inertial`` False without one, ``mass`` None without ``<mass>``."""

    name: str
    inertial: bool
    mass: float | None
    inertia: np.ndarray


@dataclass(frozen=True)
class URDFTree:
    """A URDF's links and joints as the checks read them: a few attributes read off lxml's tree.

    Not yourdfpy's parse (`validate_urdf` gives that): importing yourdfpy imports trimesh and
    scipy.spatial, more than a second of every process that loads a robot, for six attributes a
    joint. Read after `_check_numbers`, so every number here is finite and of the right count.
    The defaults are yourdfpy's (an axis 1 0 0, a ``<mass>`` without value 0, an ``<inertia>``
    attribute left out 1 on the diagonal and 0 off it).
    """

    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    @classmethod
    def read(cls, name: str, root: etree._Element) -> URDFTree:
        """The links and joints of ``root`` (the ``<robot>``), or a URDFError naming what is missing."""
        if root.get("name") is None:
            raise URDFError(name, "robot", "has no name attribute (urdfdom refuses a nameless robot)")
        return cls(
            tuple(_read_link(name, link) for link in root.iterchildren("link")),
            tuple(_read_joint(name, joint) for joint in root.iterchildren("joint")),
        )


def _number(element: etree._Element | None, attribute: str, default: float | None = None) -> float | None:
    text = None if element is None else element.get(attribute)
    return default if text is None else float(text)


def _read_link(name: str, element: etree._Element) -> Link:
    link_name = element.get("name")
    if link_name is None:
        raise URDFError(name, "link", "has no name attribute")
    inertial = element.find("inertial")
    if inertial is None:
        return Link(link_name, False, None, np.zeros((3, 3)))
    mass = inertial.find("mass")
    found = inertial.find("inertia")
    inertia = np.zeros((3, 3))
    if found is not None:
        (xx, xy, xz, yy, yz, zz) = (
            _number(found, key, 1.0 if key in ("ixx", "iyy", "izz") else 0.0)
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        )
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)
    return Link(link_name, True, None if mass is None else _number(mass, "value", 0.0), inertia)


def _read_joint(name: str, element: etree._Element) -> Joint:
    joint_name = element.get("name")  # present: _check_joint_types refused a joint without one
    ends = []
    for role in ("parent", "child"):
        end = element.find(role)
        link = None if end is None else end.get("link")
        if link is None:
            raise URDFError(name, f"joint '{joint_name}'", f'has no <{role} link="..."/>')
        ends.append(link)
    axis = element.find("axis")
    limit = element.find("limit")
    mimic = element.find("mimic")
    return Joint(
        name=str(joint_name),
        type=str(element.get("type")),
        parent=ends[0],
        child=ends[1],
        axis=tuple(float(v) for v in (axis.get("xyz", "1 0 0") if axis is not None else "1 0 0").split()),
        limit=None
        if limit is None
        else Limit(*(_number(limit, key) for key in ("lower", "upper", "effort", "velocity"))),
        mimic=None if mimic is None else mimic.get("joint", ""),
    )


def _check_joint_types(name: str, root: etree._Element) -> None:
    for joint in root.iterchildren("joint"):  # <joint> inside <transmission> is a reference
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
            hint = (
                "; fixed_base=True welds a floating root joint in place" if joint_type == "floating" else ""
            )
            raise URDFError(
                name,
                f"joint '{joint_name}'",
                f"type '{joint_type}' is not supported: pvfc drives fixed-base robots whose joints are "
                f"{', '.join(SUPPORTED_JOINT_TYPES)}{hint}",
            )


def _elements(root: etree._Element) -> Iterator[tuple[str, str, etree._Element]]:
    """(what owns it, its path below the owner, element) for every element under a link, a joint or a material."""
    for owner in root.iterchildren("link", "joint", "material"):
        label = f"{owner.tag} '{owner.get('name')}'"
        for element in owner.iterdescendants():
            if not isinstance(element.tag, str):
                continue  # processing instructions
            path = []
            node: etree._Element | None = element
            while node is not None and node is not owner:
                path.append(f"<{node.tag}>")
                node = node.getparent()
            yield label, "".join(reversed(path)), element


#: A number as the C++ parsers (urdfdom, Pinocchio's MJCF reader) read one: ASCII digits, no
#: underscores, no hexadecimal. Python's float() also takes "1_000" and "١" (Arabic-Indic one),
#: which those parsers read as 0: a value checked here would not be the value used.
_NUMBER = re.compile(
    r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.IGNORECASE | re.ASCII
)
#: Characters a link, joint or body name may not hold: control characters (a newline or a tab
#: in a name forges lines of a log or a table).
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def check_name(name: str, what: str, value: str | None) -> None:
    """URDFError when a link, joint or body name holds a control character (a newline, a tab, NUL)."""
    if value is not None and _CONTROL.search(value):
        raise URDFError(name, f"{what} {value!r}", "the name holds a control character (a newline, a tab...)")


#: urdfdom reads a lone number strictly (a trailing space or newline fails, and the inertial or
#: the joint's limit is then 0 or refused) and splits a vector on spaces only (a tab, a newline or
#: a no-break space between components reads as 0): so a lone number is refused padded, and a
#: vector's components may be separated by spaces (U+0020) only, any number of them
_PADDING = re.compile(r"\s")
_NOT_A_SPACE = re.compile(r"[^\S ]")


def finite_numbers(
    name: str, where: str, element: etree._Element, attribute: str, count: int, *, urdf: bool = False
) -> list[float] | None:
    """The ``count`` finite numbers of an attribute (None when it is absent), else a URDFError naming it.

    With ``urdf``, also the spacing urdfdom reads right: a lone number without whitespace around
    it, a vector's components separated by spaces only.
    """
    text = element.get(attribute)
    if text is None:
        return None
    if urdf and count == 1 and _PADDING.search(text):
        raise URDFError(
            name,
            where,
            f"{attribute}={text!r}; expected a number with no space, tab or newline around it "
            "(urdfdom reads a padded number as 0)",
        )
    if urdf and count > 1 and _NOT_A_SPACE.search(text):
        raise URDFError(
            name,
            where,
            f"{attribute}={text!r}; expected {count} numbers separated by spaces only (urdfdom reads "
            "components split by a tab, a newline or another blank as 0)",
        )
    items = text.split()
    values = [float(item) for item in items] if all(_NUMBER.fullmatch(item) for item in items) else []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        what = "a finite number" if count == 1 else f"{count} finite numbers"
        raise URDFError(name, where, f"{attribute}={text!r}; expected {what}")
    return values


def _check_numbers(name: str, root: etree._Element) -> None:
    """Every attribute of `_NUMBERS` the right count of finite numbers, and those of `_REQUIRED` present."""
    for owner, path, element in _elements(root):
        for attribute in _REQUIRED.get(element.tag, ()):
            if element.get(attribute) is None:
                raise URDFError(name, f"{owner} {path}", f"has no {attribute} attribute; urdfdom needs it")
        if element.tag == "inertial" and element.find("inertia") is None:
            raise URDFError(
                name, f"{owner} {path}", "has no <inertia>; urdfdom needs it (without it the link loads massless)"
            )
        for attribute, count in _NUMBERS.get(element.tag, ()):
            finite_numbers(name, f"{owner} {path}", element, attribute, count, urdf=True)


#: a comment, CDATA section or processing instruction of the raw text (not markup to scan)
_NOT_MARKUP = re.compile(r"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>", re.DOTALL)
#: a start tag of an element whose attributes urdfdom reads, up to its end
_TAG = re.compile(r"<(" + "|".join(sorted({*_NUMBERS, "link", "joint", "parent", "child"})) + r")(\s[^>]*)?>")
_ATTRIBUTE = re.compile(r"""([^\s=]+)\s*=\s*(?:"([^"]*)"|'([^']*)')""")


def _check_raw_attributes(name: str, xml: str) -> None:
    """Refuse a tab, newline or carriage return written as such inside an attribute urdfdom reads.

    An XML parser (lxml here) turns each into a space, as the XML standard says, so the checks on
    the parsed tree see spaces; urdfdom's parser keeps them, and reads a number split by one as 0
    and a name holding one as another name. Written as ``&#9;`` they reach the tree, and the
    checks there refuse them.
    """
    text = _NOT_MARKUP.sub("", xml)
    for tag in _TAG.finditer(text):
        for attribute in _ATTRIBUTE.finditer(tag.group(2) or ""):
            value = attribute.group(2) if attribute.group(2) is not None else attribute.group(3)
            if any(blank in value for blank in "\t\n\r"):
                line = xml.count("\n", 0, xml.find(tag.group(0))) + 1 if tag.group(0) in xml else 0
                where = f"<{tag.group(1)}> on line {line}" if line else f"<{tag.group(1)}>"
                raise URDFError(
                    name,
                    where,
                    f"{attribute.group(1)}={value!r} holds a tab or a line break; expected spaces only "
                    "(an XML reader sees a space there, urdfdom the tab or line break itself)",
                )


def _check_tree(name: str, robot: URDFTree) -> None:
    link_names = [link.name for link in robot.links]
    for link_name in link_names:
        check_name(name, "link", link_name)
    for joint in robot.joints:
        check_name(name, "joint", joint.name)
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


def _check_joint(name: str, joint: Joint) -> None:
    element = f"joint '{joint.name}'"
    for attribute in ("effort", "velocity"):  # urdfdom refuses a <limit> without either, on any joint
        if joint.limit is not None and getattr(joint.limit, attribute) is None:
            raise URDFError(
                name,
                f"{element} <limit>",
                f'has no {attribute} attribute; URDF requires effort="..." and velocity="..." on every <limit>',
            )
    if joint.type == "fixed":
        return
    axis = np.asarray(joint.axis, dtype=float)
    if np.linalg.norm(axis) < 1e-12:
        raise URDFError(name, element, f"axis {axis.tolist()} is zero; expected a non-zero axis")
    limit = joint.limit
    if limit is None:
        if joint.type in ("revolute", "prismatic"):
            raise URDFError(name, element, f"a {joint.type} joint needs a <limit> element")
        return
    if joint.type in ("revolute", "prismatic"):
        lower = 0.0 if limit.lower is None else limit.lower  # URDF's defaults
        upper = 0.0 if limit.upper is None else limit.upper
        if lower > upper:
            raise URDFError(name, f"{element} <limit>", f"lower = {lower} > upper = {upper}")
        # a revolute 0 0 is how exporters write an unset range (example-robot-data's double
        # pendulum): read as unbounded; any other zero width is a joint that cannot move
        if lower == upper and (joint.type == "prismatic" or lower != 0.0):
            raise URDFError(
                name,
                f"{element} <limit>",
                f"lower = upper = {lower}: a {joint.type} joint of zero range cannot move; make it "
                "fixed, or give it lower < upper",
            )
    if limit.effort is not None and not limit.effort >= 0:
        raise URDFError(name, f"{element} <limit>", f"effort = {limit.effort}; expected effort >= 0")
    if limit.velocity is not None and not limit.velocity >= 0:
        raise URDFError(name, f"{element} <limit>", f"velocity = {limit.velocity}; expected velocity >= 0")


def _mimic_finding(joint: Joint, joints: dict[str, Joint]) -> Finding | None:
    """A ``<mimic>`` that follows nothing; pvfc keeps mimic joints independent, so "warn" may load it."""
    target = joint.mimic
    if target is None:
        return None
    element = f"joint '{joint.name}' <mimic>"
    if not target:
        return Finding(element, "has no joint attribute; expected the name of the joint it follows")
    if target not in joints:
        return Finding(element, f"joint='{target}' names a joint that does not exist")
    if target == joint.name:
        return Finding(element, f"joint='{target}' names the joint itself")
    if joints[target].type == "fixed":
        return Finding(element, f"joint='{target}' names a fixed joint, which does not move")
    return None


def _check_inertial(name: str, link: Link) -> Finding | None:
    if not link.inertial:
        return None
    element = f"link '{link.name}'"
    mass, inertia = link.mass, link.inertia
    if mass is None:
        raise URDFError(name, f"{element} <inertial>", "has no <mass>")
    if mass < 0.0:
        raise URDFError(name, element, f"mass = {mass} kg; expected mass > 0 (mass 0 for a massless frame)")
    too_large = magnitude_problem(mass, inertia)
    if too_large is not None:
        raise URDFError(name, element, too_large)
    problem = inertia_problem(mass, inertia)
    if problem is None:
        return None
    if problem.startswith("mass"):
        return Finding(element, problem, (link.name,))
    return Finding(element, f"inertia {inertia_text(inertia)} {problem}", (link.name,))
