"""The URDF document read as Pinocchio's parser reads it, or refused where the two would differ.

ctc checks a URDF with lxml and Pinocchio reads it with urdfdom (on tinyxml2). Both are
XML parsers, but they disagree on a few constructs, and each disagreement lets a file
pass the check while Pinocchio builds another robot. :func:`read_document` closes them:

- a ``<!DOCTYPE>`` is refused: tinyxml2 reads no DTD, so an internal entity
  (``<mass value="&m;"/>``) reaches urdfdom as the text ``&m;`` (the inertial is
  dropped), and markup inside the DTD can even hide a second ``<robot>`` that only
  Pinocchio sees;
- a text encoding other than UTF-8 is refused (tinyxml2 reads UTF-8 only);
- a xacro file (elements in the xacro namespace, ``${...}`` substitutions) is refused
  with the command that expands it;
- two root elements are refused by name ("a second root element");
- XML attribute-value normalization: lxml turns a literal tab, newline or carriage
  return inside an attribute value into a blank, tinyxml2 keeps it. The attributes
  concerned get their raw value back (entities decoded, CR LF as LF, as tinyxml2
  does), so that the number checks of :mod:`ctc.urdf.parse` see what urdfdom sees.
"""

from __future__ import annotations

import re

from lxml import etree

from ctc.exceptions import RobotFileError

#: Encodings tinyxml2 reads as declared (it reads every file as UTF-8).
_UTF8 = ("utf-8", "utf8", "us-ascii", "ascii")

# One token of the raw text: a comment, CDATA, a processing instruction or declaration, an end tag, a start tag.
_TOKEN = re.compile(
    r"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>|<![^>]*>|</[^>]*>"
    r"|<(?P<tag>[^\s/>!?]+)(?P<attrs>(?:\s+[^\s=/>]+\s*=\s*(?:\"[^\"]*\"|'[^']*'))*)\s*/?>",
    re.DOTALL,
)
# An attribute value that may hold a tab, newline or carriage return (text content can match too: a false alarm).
_CANDIDATE = re.compile(rb"=\s*(\"[^\"<]*|'[^'<]*)[\t\n\r]")
_ATTR = re.compile(r"([^\s=/>]+)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")
_ENTITY = re.compile(r"&(#x[0-9A-Fa-f]+|#[0-9]+|lt|gt|amp|quot|apos);")
_NAMED = {"lt": "<", "gt": ">", "amp": "&", "quot": '"', "apos": "'"}
_XACRO = "xacro"


def read_document(data: bytes, source: str) -> tuple[etree._Element, list[tuple[etree._Element, str]]]:
    """The ``<robot>`` element of a URDF document, as urdfdom would read its attributes.

    Args:
        data: the file's bytes.
        source: how messages name the document (a file path).

    Returns:
        the root element, and the (element, attribute) pairs whose raw value (with a
        tab, newline or carriage return) was given back.

    Raises:
        RobotFileError: not XML, a DOCTYPE, a non-UTF-8 encoding, a xacro file, or two
            root elements (see the module docstring).
    """
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, remove_comments=True, remove_pis=True
    )
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as err:
        raise _syntax_error(err, data, source) from err
    except ValueError as err:  # e.g. bytes in no known encoding
        raise RobotFileError(f"not XML: {err}", path=source) from err
    info = root.getroottree().docinfo
    if info.doctype or info.internalDTD is not None:
        raise RobotFileError(
            "has a <!DOCTYPE>: Pinocchio's URDF parser (urdfdom) reads no DTD, so its entities and markup "
            "would give it another document than the one checked; remove the DOCTYPE (and write entities out)",
            path=source,
        )
    encoding = (info.encoding or "UTF-8").lower()
    if encoding not in _UTF8:
        raise RobotFileError(
            f"is encoded in {info.encoding}: Pinocchio's URDF parser (urdfdom) reads UTF-8 only; save it as UTF-8",
            path=source,
        )
    if b"xacro" in data or b"${" in data or b"$(" in data:
        _refuse_xacro(root, source)
    return root, _restore_raw_attributes(root, data)


def _syntax_error(err: etree.XMLSyntaxError, data: bytes, source: str) -> RobotFileError:
    line, col = err.position
    msg = re.sub(r", line \d+, column \d+$", "", err.msg)  # libxml2 ends it with the place: say it once
    if "Extra content at the end of the document" in msg and re.search(rb"</robot\s*>\s*<", data):
        return RobotFileError(
            f"a second root element after </robot> (line {line}): one <robot> per file "
            "(Pinocchio's URDF parser would read the first one only)",
            path=source,
        )
    return RobotFileError(f"not XML: {msg} (line {line}, column {col})", path=source)


def _refuse_xacro(root: etree._Element, source: str) -> None:
    """Refuse a document with xacro elements (``xacro:include``, ``xacro:macro``, ...) or ``${...}`` substitutions.

    A bare ``xmlns:xacro`` declaration is no reason: xacro leaves it in the URDF it writes.
    """
    found: list[str] = []
    substitution = False
    for el in root.iter(etree.Element):
        qname = etree.QName(el)
        if qname.namespace and _XACRO in qname.namespace and qname.localname not in found:
            found.append(qname.localname)
        substitution = substitution or any("${" in v or "$(" in v for v in el.attrib.values())
    if not found and not substitution:
        return
    what = f"xacro:{'/'.join(found[:4])}" if found else "${...} substitutions"
    name = source.replace("\\", "/").rsplit("/", 1)[-1] or "FILE"
    raise RobotFileError(
        f"this is a xacro file ({what} found): expand it first with `xacro {name} > robot.urdf`", path=source
    )


def _restore_raw_attributes(root: etree._Element, data: bytes) -> list[tuple[etree._Element, str]]:
    """Give back literal tabs, newlines and carriage returns that XML normalization turned into blanks.

    The k-th start tag of the raw text is the k-th element of ``root.iter()`` (document
    order; comments and processing instructions are removed by the parser and skipped
    here). Only attribute values that hold such a character are touched; a quick search
    of the bytes skips the scan when none can.
    """
    restored: list[tuple[etree._Element, str]] = []
    if not _CANDIDATE.search(data):
        return restored
    text = data.decode("utf-8", errors="replace")
    elements = root.iter(etree.Element)
    for token in _TOKEN.finditer(text):
        if token.group("tag") is None:
            continue
        el = next(elements, None)
        if el is None:
            break
        attrs = token.group("attrs")
        if not re.search(r"[\t\n\r]", attrs):
            continue
        for name, double, single in _ATTR.findall(attrs):
            raw = double if double or not single else single
            if ":" not in name and re.search(r"[\t\n\r]", raw) and el.get(name) is not None:
                el.set(name, _ENTITY.sub(_decode_entity, raw.replace("\r\n", "\n").replace("\r", "\n")))
                restored.append((el, name))
    return restored


def _decode_entity(match: re.Match[str]) -> str:
    ref = match.group(1)
    if ref.startswith("#x"):
        return chr(int(ref[2:], 16))
    if ref.startswith("#"):
        return chr(int(ref[1:]))
    return _NAMED[ref]
