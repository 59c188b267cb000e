"""A robot description's text: read in whatever encoding it is stored, and parsed without trusting it.

URDF, MJCF and xacro files come from anywhere. Reading one must not crash on its encoding (a
UTF-16 export, a Latin-1 file without a declaration) and parsing one must not read local files
or the network (XXE), expand entity bombs (billion laughs) or recurse without bound. Each
failure here is a :class:`~pvfc.errors.URDFError` naming the file, the place and the reason.
"""

from __future__ import annotations

import codecs
import os
import re
from dataclasses import dataclass

from lxml import etree

from ..errors import URDFError

__all__ = ["DescriptionText", "parse_xml", "read_description"]

#: What error messages call a description given as text rather than as a file.
STRING_NAME = "<{kind} string>"

# Byte-order marks, longest first: UTF-32-LE's begins with UTF-16-LE's.
_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)
# XML 1.0 Appendix F: how '<' or '<?' starts in each encoding when there is no BOM.
_BOMLESS = (
    (b"\x00\x00\x00<", "utf-32-be"),
    (b"<\x00\x00\x00", "utf-32-le"),
    (b"\x00<", "utf-16-be"),
    (b"<\x00", "utf-16-le"),
)
_DECLARED_ENCODING = re.compile(rb"""^\s*<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")
_DECLARATION = re.compile(r"^\s*<\?xml[^>]*\?>")
# A DTD is how XXE and entity bombs get in; no robot description needs one.
_DOCTYPE = re.compile(r"<!(DOCTYPE|ENTITY)\b")


@dataclass(frozen=True)
class DescriptionText:
    """A description's text and where it came from.

    Attributes:
        text: the document, decoded, its XML declaration removed (lxml and Pinocchio then read
            it as the Unicode text it is, whatever encoding the file declared).
        name: what messages call it: the file path, or ``"<URDF string>"``.
        directory: the file's folder (None for text).
    """

    text: str
    name: str
    directory: str | None


def read_description(path_or_xml: str | os.PathLike[str] | bytes, kind: str = "URDF") -> DescriptionText:
    """Read a description from a file path, or take it as the XML text (or bytes) it is.

    A file's encoding is taken from its byte-order mark, then from the pattern of its first
    bytes (XML 1.0 Appendix F: UTF-16 and UTF-32 without a mark), then from its
    ``<?xml encoding="…"?>`` declaration; UTF-8 otherwise. Raises :class:`URDFError` when the
    file does not exist, cannot be read, or is not valid text in that encoding.
    """
    if isinstance(path_or_xml, bytes):
        return DescriptionText(
            _decode(path_or_xml, STRING_NAME.format(kind=kind)), STRING_NAME.format(kind=kind), None
        )
    text = os.fspath(path_or_xml)
    if text.lstrip("\ufeff \t\r\n").startswith("<"):
        return DescriptionText(
            _without_declaration(text.lstrip("\ufeff")), STRING_NAME.format(kind=kind), None
        )
    name = os.path.normpath(text)
    if not os.path.exists(text):
        raise URDFError(
            name, "file", f"does not exist (expected a path to a {kind} file or the {kind} XML text)"
        )
    if os.path.isdir(text):
        raise URDFError(name, "file", f"is a directory; expected a {kind} file")
    try:
        with open(text, "rb") as stream:
            data = stream.read()
    except OSError as err:
        raise URDFError(name, "file", f"cannot be read: {err.strerror or err}") from None
    return DescriptionText(_decode(data, name), name, os.path.dirname(os.path.abspath(text)))


def _decode(data: bytes, name: str) -> str:
    encoding, start = _encoding_of(data, name)
    try:
        text = data[start:].decode(encoding)
    except UnicodeDecodeError as err:
        offset = start + err.start
        line = data[:offset].count(b"\n") + 1
        raise URDFError(
            name,
            f"line {line}",
            f"is not valid {encoding} text: byte 0x{data[offset]:02x} at offset {offset} ({err.reason}); "
            'save the file as UTF-8, or declare its encoding (<?xml version="1.0" encoding="..."?>)',
        ) from None
    return _without_declaration(text)


def _encoding_of(data: bytes, name: str) -> tuple[str, int]:
    """The codec to decode ``data`` with and the offset its text starts at (after a BOM)."""
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            return encoding, len(bom)
    for prefix, encoding in _BOMLESS:
        if data.startswith(prefix):
            return encoding, 0
    declared = _DECLARED_ENCODING.match(data[:512])
    if declared is None:
        return "utf-8", 0
    encoding = declared.group(1).decode("ascii")
    try:
        codecs.lookup(encoding)
    except LookupError:
        raise URDFError(
            name, "line 1", f"declares encoding {encoding!r}, which Python does not know"
        ) from None
    return encoding, 0


def _without_declaration(text: str) -> str:
    # Only the declaration goes, not the line break after it, so line numbers stay right.
    return _DECLARATION.sub("", text, count=1)


def parse_xml(text: str, name: str) -> etree._Element:
    """Parse a description without trusting it; its comments are dropped.

    Refused with :class:`URDFError`: a ``<!DOCTYPE>`` or ``<!ENTITY>`` (the way in for XXE and
    entity bombs; no robot description needs one), malformed XML (with its line), and nesting
    deeper than libxml2's limit of 256 levels. The parser never resolves entities, loads a DTD
    or opens a network connection.
    """
    doctype = _DOCTYPE.search(text)
    if doctype is not None:
        line = text.count("\n", 0, doctype.start()) + 1
        raise URDFError(
            name,
            f"line {line} <!{doctype.group(1)}>",
            "document type declarations and entities are not allowed in a robot description "
            "(they can read local files or expand without bound); remove the DTD",
        )
    parser = etree.XMLParser(
        remove_blank_text=True,
        remove_comments=True,
        resolve_entities=False,
        load_dtd=False,
        no_network=True,
        huge_tree=False,  # keeps libxml2's depth and size limits
    )
    try:
        return etree.fromstring(text.encode("utf-8"), parser=parser)
    except UnicodeEncodeError as err:  # a lone surrogate in a Python string
        raise URDFError(name, "text", f"is not valid Unicode: {err.reason} at index {err.start}") from None
    except etree.XMLSyntaxError as err:
        raise URDFError(name, f"line {err.lineno}", f"malformed XML: {err.msg}") from None
