"""An MJCF file made into what Pinocchio's parser reads faithfully, or refused.

Pinocchio's MJCF parser (up to 4.1 at least) ignores ``<include>``, ``<equality>``, ``<tendon>``,
``<frame>`` (and the bodies in it) and clamps a negative ``diaginertia`` to 0, each without a
word. Before it reads a file, pvfc:

- expands each ``<include file>`` into the document (MuJoCo resolves the path against the main
  file's folder; the included file must resolve inside that folder, symbolic links and ``..``
  followed, is read as any description is, nests at most `MAX_INCLUDE_DEPTH` deep and
  may not include itself);
- refuses what changes the model's structure that Pinocchio would drop (``<frame>``,
  ``<replicate>``, ``<composite>``, ``<flexcomp>``, ``<flex>``, ``<deformable>``, ``<attach>``,
  ``<asset><model>``, ``<plugin>``, ``<extension>``), whatever the validation;
- refuses the couplings pvfc cannot honour (``<equality>``, ``<tendon>``) with
  ``validation="strict"``, and loads them with a [`URDFWarning`][pvfc.URDFWarning] (the
  coupling ignored) with ``validation="warn"``;
- checks each ``<inertial>`` as a URDF link is checked (``diaginertia`` and ``fullinertia``
  positive semidefinite and within the triangle inequality), and a slide or hinge joint whose
  ``range`` has zero width;
- confines every asset file (``<mesh>``, ``<hfield>``, ``<texture>``, ``<skin>`` and the
  ``<compiler meshdir/texturedir/assetdir>`` they are found under) to the main file's folder.

Each refusal is a [`URDFError`][pvfc.URDFError] naming the file and the element.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from lxml import etree

from ..errors import URDFError
from .description_text import DescriptionText, parse_xml, read_description
from .inertia_checks import Finding, inertia_problem, inertia_text, magnitude_problem, report
from .urdf_validation import finite_numbers

__all__ = ["MAX_INCLUDE_DEPTH", "check_mjcf", "expand_includes"]

#: How deeply ``<include>`` may nest.
MAX_INCLUDE_DEPTH = 16
#: Elements whose bodies, joints or structure Pinocchio's parser drops: refused whatever the validation.
STRUCTURAL = (
    "frame",
    "replicate",
    "composite",
    "flexcomp",
    "flex",
    "deformable",
    "attach",
    "plugin",
    "extension",
)
#: Sections whose contents couple joints in a way pvfc's independent joints cannot follow.
COUPLINGS = {
    "equality": "an equality constraint (it ties joints or bodies together)",
    "tendon": "a tendon (it couples the joints it spans)",
}
#: Asset element → its file attributes and the ``<compiler>`` folder they are found under.
_ASSET_FILES = {
    "mesh": (("file",), "meshdir"),
    "skin": (("file",), "meshdir"),
    "hfield": (("file",), "assetdir"),
    "texture": (
        ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"),
        "texturedir",
    ),
}


def _label(element: etree._Element) -> str:
    name = element.get("name")
    return f"<{element.tag}" + (f" name='{name}'>" if name else ">")


def expand_includes(
    root: etree._Element, text: DescriptionText, depth: int = 0, stack: Sequence[str] = ()
) -> None:
    """Replace each ``<include file>`` under ``root`` by the children of the included ``<mujoco>`` (in place)."""
    for include in list(root.iter("include")):
        spec = include.get("file")
        element = f"<include file={spec!r}>"
        if not spec:
            raise URDFError(text.name, "<include>", "has no file attribute")
        if text.directory is None:
            raise URDFError(
                text.name,
                element,
                "an MJCF given as text has no folder to include from; load it from its file",
            )
        if depth >= MAX_INCLUDE_DEPTH:
            raise URDFError(text.name, element, f"includes nest deeper than {MAX_INCLUDE_DEPTH}")
        folder = os.path.realpath(text.directory)
        real = os.path.realpath(os.path.join(text.directory, spec))
        if not _inside(real, folder):
            raise URDFError(
                text.name,
                element,
                f"resolves to {real}, outside the MJCF's folder {folder}: an include must stay inside it",
            )
        if real in stack:
            raise URDFError(text.name, element, f"includes {real}, which is already being included (a cycle)")
        included = read_description(real, "MJCF")
        part = parse_xml(included.text, included.name)
        if part.tag != "mujoco":
            raise URDFError(
                included.name, f"root element <{part.tag}>", "expected <mujoco> in an included file"
            )
        # nested includes resolve against the main file's folder, as MuJoCo resolves them
        expand_includes(
            part, DescriptionText(included.text, included.name, text.directory), depth + 1, (*stack, real)
        )
        parent = include.getparent()
        if parent is None:
            raise URDFError(text.name, element, "cannot be the root element")
        index = parent.index(include)
        parent.remove(include)
        for offset, child in enumerate(list(part)):
            parent.insert(index + offset, child)


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check_mjcf(root: etree._Element, text: DescriptionText, validation: str) -> list[str]:
    """Refuse or warn about what Pinocchio would read wrongly; return the bodies whose inertia was reported."""
    name = text.name
    for element in root.iter(*STRUCTURAL):
        raise URDFError(
            name,
            _label(element),
            f"<{element.tag}> is not supported: Pinocchio's MJCF parser would drop what it holds "
            "(bodies, joints or forces) without a word; write the bodies out in <worldbody>",
        )
    for asset in root.iter("asset"):
        for model in asset.iterchildren("model"):
            raise URDFError(
                name, _label(model), "<asset><model> (a model attached from another file) is not supported"
            )
    findings = []
    for section, what in COUPLINGS.items():
        for block in root.iter(section):
            for element in block:
                if isinstance(element.tag, str):
                    findings.append(
                        Finding(
                            f"<{section}>{_label(element)}",
                            f"is {what}; pvfc models independent joints and would ignore it",
                        )
                    )
    _check_ranges(name, root)
    _check_geom_masses(name, root)
    report(name, findings, validation)
    inertia_findings = _inertia_findings(name, root)
    report(name, inertia_findings, validation)
    _confine_assets(root, text)
    return [link for finding in inertia_findings for link in finding.links]


def _check_ranges(name: str, root: etree._Element) -> None:
    """URDFError for a range with lower > upper, a slide joint's of zero width, or a hinge's other than MuJoCo's unset ``0 0``."""
    for joint in root.iter("joint"):
        values = (joint.get("range") or "").split()
        if len(values) != 2 or joint.get("limited") == "false":
            continue
        lower, upper = float(values[0]), float(values[1])  # finite: checked before
        kind = joint.get("type", "hinge")
        if lower > upper:  # MuJoCo refuses it; Pinocchio would load an upper limit below the lower
            raise URDFError(
                name,
                _label(joint),
                f"range = {joint.get('range')!r} has lower > upper; expected lower ≤ upper",
            )
        if lower == upper and (kind == "slide" or (kind == "hinge" and lower != 0.0)):
            raise URDFError(
                name,
                _label(joint),
                f"range = {joint.get('range')!r} has zero width: the joint cannot move; make it a fixed "
                "part of its body, or give it lower < upper",
            )


def _check_geom_masses(name: str, root: etree._Element) -> None:
    """URDFError for a geom whose mass or density is not a finite number ≥ 0, or a mesh that would give its body's inertia.

    A body without ``<inertial>`` takes its inertia from its geoms. Pinocchio's parser does not
    compute a mesh's as MuJoCo does (a 10 cm cube of 0.1 kg loaded as 1 kg), so such a body must
    say its own.
    """
    for geom in root.iter("geom"):
        for attribute in ("mass", "density"):
            values = finite_numbers(name, _label(geom), geom, attribute, 1)
            if values is not None:
                (value,) = values
                if value < 0.0:
                    raise URDFError(
                        name, _label(geom), f"{attribute} = {geom.get(attribute)!r}; expected a number ≥ 0"
                    )
        body = geom.getparent()
        if (
            geom.get("type") == "mesh"
            and body is not None
            and body.tag == "body"
            and body.find("inertial") is None
            and geom.get("mass") != "0"
        ):
            raise URDFError(
                name,
                _label(geom),
                f"is a mesh giving body '{body.get('name', '')}' its inertia (the body has no <inertial>), which "
                "Pinocchio's parser does not compute as MuJoCo does; expected an <inertial> in the body",
            )


def _inertia_findings(name: str, root: etree._Element) -> list[Finding]:
    findings = []
    for inertial in root.iter("inertial"):
        body = inertial.getparent()
        body_name = body.get("name", "") if body is not None else ""
        element = f"body '{body_name}' <inertial>" if body_name else "<inertial>"
        mass_values = finite_numbers(name, element, inertial, "mass", 1)
        mass = mass_values[0] if mass_values else 0.0
        diagonal = finite_numbers(name, element, inertial, "diaginertia", 3)
        full = finite_numbers(name, element, inertial, "fullinertia", 6)
        if full is not None:
            ixx, iyy, izz, ixy, ixz, iyz = full  # MJCF's order
            matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            attribute = f"fullinertia {full}"
        elif diagonal is not None:
            matrix = np.diag(diagonal)
            attribute = f"diaginertia {diagonal}"
        else:
            continue
        too_large = magnitude_problem(mass, matrix)
        if too_large is not None:
            raise URDFError(name, element, too_large)
        problem = inertia_problem(mass, matrix)
        if problem is not None:
            text = problem if problem.startswith("mass") else f"{attribute} {inertia_text(matrix)} {problem}"
            if np.any(np.diag(matrix) < 0.0):
                text += " (Pinocchio's parser would set the negative moments to 0 without a word)"
            findings.append(Finding(element, text, (body_name,) if body_name else ()))
    return findings


def _confine_assets(root: etree._Element, text: DescriptionText) -> None:
    """Rewrite every asset path to its real path inside the MJCF's folder, else URDFError naming it."""
    folders = {"meshdir": "", "texturedir": "", "assetdir": ""}
    for compiler in root.iter("compiler"):
        for attribute in folders:
            if compiler.get(attribute) is not None:
                folders[attribute] = compiler.get(attribute, "")
        for attribute in ("meshdir", "texturedir"):
            if compiler.get(attribute) is None and compiler.get("assetdir") is not None:
                folders[attribute] = compiler.get("assetdir", "")
    base = None if text.directory is None else os.path.realpath(text.directory)
    for tag, (attributes, folder_attribute) in _ASSET_FILES.items():
        for element in root.iter(tag):
            for attribute in attributes:
                spec = element.get(attribute)
                if not spec:
                    continue
                where = f"{_label(element)} {attribute}={spec!r}"
                if os.path.isabs(spec):
                    path = spec
                else:
                    relative = os.path.join(folders[folder_attribute], spec)
                    if base is None:
                        if os.path.isabs(relative) or os.path.normpath(relative).startswith(".."):
                            raise URDFError(
                                text.name, where, "an MJCF given as text may not name files outside a folder"
                            )
                        continue
                    path = os.path.join(base, relative)
                real = os.path.realpath(path)
                if base is None or not _inside(real, base):
                    raise URDFError(
                        text.name,
                        where,
                        f"resolves to {real}, outside the MJCF's folder {base} (with <compiler {folder_attribute}>): "
                        "asset files must stay inside it",
                    )
                element.set(attribute, real)
    for compiler in root.iter("compiler"):
        for attribute in folders:
            compiler.attrib.pop(attribute, None)  # the paths above are absolute now
