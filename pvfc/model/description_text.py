"""A robot description's text: read in whatever encoding it is stored, and parsed without trusting it.

URDF, MJCF and xacro files come from anywhere. Reading one must not crash on its encoding (a
UTF-16 export, a Latin-1 file without a declaration) and parsing one must not read local files
or the network (XXE), expand entity bombs (billion laughs) or recurse without bound. Each
failure here is a [`URDFError`][pvfc.URDFError] naming the file, the place and the reason.
"""

from __future__ import annotations

import codecs
import os
import re
import stat
from dataclasses import dataclass

from lxml import etree

from ..errors import DescriptionNotFoundError, URDFError

__all__ = [
    "MAX_BODIES",
    "MAX_DESCRIPTION_BYTES",
    "MAX_JOINTS",
    "DescriptionText",
    "check_size",
    "parse_xml",
    "read_bytes",
    "read_description",
]

#: Largest description file read [bytes]: 64 MiB. The largest robot description of
#: example-robot-data is under 1 MiB, and a URDF is parsed into memory several times over
#: (lxml, Pinocchio; yourdfpy for validate_urdf); a file beyond this is a mistake or an attack, refused before
#: any byte is read.
MAX_DESCRIPTION_BYTES = 64 * 1024 * 1024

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
#: Most joints (of any type) and links or bodies a description may declare. The largest robots of
#: example-robot-data have under 100 joints; M(q) of n joints is n × n and checked by an
#: eigendecomposition at load, so a description of 10⁵ joints would take minutes and gigabytes.
MAX_JOINTS = 1000
MAX_BODIES = 5000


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
    ``<?xml encoding="…"?>`` declaration; UTF-8 otherwise. Raises [`URDFError`][pvfc.URDFError] when the
    argument is neither a path nor text, the file does not exist, is not a regular file (a
    folder, ``/dev/zero``, a FIFO, a socket), is larger than `MAX_DESCRIPTION_BYTES`,
    cannot be read, is empty, or is not valid text in that encoding.
    """
    if isinstance(path_or_xml, (bytes, bytearray, memoryview)):
        name = STRING_NAME.format(kind=kind)
        data = bytes(path_or_xml)
        if len(data) > MAX_DESCRIPTION_BYTES:
            raise URDFError(name, "text", f"is {len(data)} bytes; at most {MAX_DESCRIPTION_BYTES} are read")
        return DescriptionText(_not_empty(_decode(data, name), name), name, None)
    if not isinstance(path_or_xml, (str, os.PathLike)):
        raise URDFError(
            f"<{kind} argument>",
            repr(path_or_xml)[:80],
            f"is a {type(path_or_xml).__name__}; expected a path to a {kind} file (str or os.PathLike) "
            f"or the {kind} XML text (str or bytes)",
        )
    text = os.fspath(path_or_xml)
    if isinstance(text, bytes):  # a PathLike whose path is bytes
        text = os.fsdecode(text)
    if text.lstrip("\ufeff \t\r\n").startswith("<"):
        name = STRING_NAME.format(kind=kind)
        if len(text) > MAX_DESCRIPTION_BYTES:
            raise URDFError(
                name, "text", f"is {len(text)} characters; at most {MAX_DESCRIPTION_BYTES} are read"
            )
        return DescriptionText(_without_declaration(text.lstrip("\ufeff")), name, None)
    if not text.strip():
        raise URDFError(
            repr(text), "file", f"is an empty path; expected a path to a {kind} file or the {kind} XML text"
        )
    name = os.path.normpath(text)
    data = read_bytes(text, name, kind)
    return DescriptionText(
        _not_empty(_decode(data, name), name), name, os.path.dirname(os.path.abspath(text))
    )


def read_bytes(path: str, name: str, kind: str = "URDF") -> bytes:
    """The bytes of a regular file of at most `MAX_DESCRIPTION_BYTES`, else URDFError naming ``name``.

    The file is opened without blocking (a FIFO does not hang the open) and checked through its
    open descriptor, so what is checked is what is read.
    """
    if "\x00" in path:
        raise URDFError(repr(path), "file", "the path holds a NUL character")
    try:
        _check_regular(os.stat(path), name, kind)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise DescriptionNotFoundError(
            name, "file", f"does not exist (expected a path to a {kind} file or the {kind} XML text)"
        ) from None
    except OSError as err:
        raise URDFError(name, "file", f"cannot be opened: {err.strerror or err}") from None
    with os.fdopen(fd, "rb") as stream:
        _check_regular(os.fstat(stream.fileno()), name, kind)  # the file opened is the file checked
        try:
            data = stream.read(MAX_DESCRIPTION_BYTES + 1)
        except OSError as err:
            raise URDFError(name, "file", f"cannot be read: {err.strerror or err}") from None
    if len(data) > MAX_DESCRIPTION_BYTES:  # it grew after the check
        raise URDFError(name, "file", f"is larger than {MAX_DESCRIPTION_BYTES} bytes")
    return data


def _check_regular(info: os.stat_result, name: str, kind: str) -> None:
    if stat.S_ISDIR(info.st_mode):
        raise URDFError(name, "file", f"is a directory; expected a {kind} file")
    if not stat.S_ISREG(info.st_mode):
        what = (
            "a FIFO"
            if stat.S_ISFIFO(info.st_mode)
            else "a socket"
            if stat.S_ISSOCK(info.st_mode)
            else "a device"
        )
        raise URDFError(name, "file", f"is not a regular file ({what}); expected a {kind} file")
    if info.st_size > MAX_DESCRIPTION_BYTES:
        raise URDFError(
            name,
            "file",
            f"is {info.st_size} bytes; a {kind} file of at most {MAX_DESCRIPTION_BYTES} bytes (64 MiB) is read",
        )


def _not_empty(text: str, name: str) -> str:
    if not text.strip():
        raise URDFError(name, "file", "is empty; expected an XML robot description")
    return text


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

    Refused with [`URDFError`][pvfc.URDFError]: a ``<!DOCTYPE>`` or ``<!ENTITY>`` (the way in for XXE and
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


def check_size(name: str, root: etree._Element, bodies: tuple[str, ...], joints: tuple[str, ...]) -> None:
    """URDFError when a description declares more than `MAX_BODIES` bodies or `MAX_JOINTS` joints."""
    for tags, cap, what in ((bodies, MAX_BODIES, "links or bodies"), (joints, MAX_JOINTS, "joints")):
        count = sum(1 for _ in root.iter(*tags))
        if count > cap:
            raise URDFError(name, "robot", f"declares {count} {what}; pvfc loads at most {cap}")
