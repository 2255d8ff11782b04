"""Reading URDF files safely: untrusted XML, mesh references, package:// paths.

A URDF is a file from elsewhere. gimbalpin refuses any document type declaration
(``<!DOCTYPE``) or entity declaration (``<!ENTITY``) before an XML parser that would act on
them sees the text: URDF never needs them, and they are how XML external entities read local
files and how entity-expansion bombs exhaust memory. The rule is decided on the parsed document
(expat, stopped at the declaration's start, before any entity is declared), not on the text: a
comment or CDATA section that mentions ``<!DOCTYPE`` is text, and passes. The check is made on
the decoded text, with the encoding decided the way an XML parser decides it
(:func:`decode_untrusted_xml`), and only UTF-8 is accepted: a UTF-16 or UTF-32 file, or one
declaring another encoding, would hide a declaration from a byte-level check but not from the
parser. Where lxml parses a URDF (``urdf attach``), it parses the checked bytes, strictly, with
entities, DTD loading and network access off (:func:`parse_untrusted_xml`). Mesh files are only
needed for drawing; a missing one is a warning, never an error of the kinematics.
"""

from __future__ import annotations

import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ..budgets import MAX_URDF_BYTES  # stated in gimbalpin.budgets; importable here
from ..errors import InputFileError, MissingMeshWarning, RigError
from ..files import read_input_bytes, shown_path

__all__ = [
    "MAX_URDF_BYTES",
    "check_untrusted_xml",
    "decode_untrusted_xml",
    "mesh_references",
    "parse_untrusted_xml",
    "read_urdf_text",
    "resolve_meshes_for_drawing",
    "resolve_mesh",
    "warn_missing_meshes",
]


#: Byte order marks (longest first): UTF-8 is accepted and dropped, the others refused.
_BOMS = ((b"\x00\x00\xfe\xff", "UTF-32 (big-endian)"),
         (b"\xff\xfe\x00\x00", "UTF-32 (little-endian)"),
         (b"\x00\x00\xff\xfe", "UCS-4 (unusual byte order)"),
         (b"\xfe\xff\x00\x00", "UCS-4 (unusual byte order)"),
         (b"\xef\xbb\xbf", "UTF-8"), (b"\xfe\xff", "UTF-16 (big-endian)"),
         (b"\xff\xfe", "UTF-16 (little-endian)"))
#: An XML declaration at the start, up to its '>' (more lenient than a parser: leading blanks,
#: any case, no '?>' needed), so that every declaration a parser would honour is seen.
_XML_DECL = re.compile(rb"[ \t\r\n]*<\?xml[ \t\r\n]([^>]*)", re.IGNORECASE)
_DECL_ENCODING = re.compile(rb"encoding[ \t\r\n]*=[ \t\r\n]*[\"']?([^\"' \t\r\n?>]*)",
                            re.IGNORECASE)
#: ``<!`` that opens neither a comment nor a CDATA section: a DTD or one of its declarations.
_MARKUP_DECL = re.compile(r"<!(?!--|\[CDATA\[)")
_DECL_WORD = re.compile(r"\s*([A-Za-z]*)")


def _encoding_from_bytes(raw: bytes) -> tuple[str | None, int]:
    """(encoding other than UTF-8 that an XML parser would read, or None; byte order mark length).

    XML 1.0, appendix F: a byte order mark first, else the byte patterns of ``<?`` (and of any
    ASCII character) in UTF-16 or UTF-32, else EBCDIC's ``<?xm``; what is left is read as
    UTF-8, whose XML declaration is checked by the caller.
    """
    for bom, name in _BOMS:
        if raw.startswith(bom):
            return (None if name == "UTF-8" else name), len(bom)
    head = raw[:4]
    if len(head) == 4:
        a, b, c, d = head
        if a == b == c == 0 and d:
            return "UTF-32 (big-endian)", 0
        if a and b == c == d == 0:
            return "UTF-32 (little-endian)", 0
        if (a, b, d) == (0, 0, 0) or (a, c, d) == (0, 0, 0):
            return "UCS-4 (unusual byte order)", 0
        if a == c == 0 and b and d:
            return "UTF-16 (big-endian)", 0
        if b == d == 0 and a and c:
            return "UTF-16 (little-endian)", 0
        if head == b"\x4c\x6f\xa7\x94":
            return "EBCDIC", 0
    return None, 0


def decode_untrusted_xml(raw: bytes, source: str) -> str:
    """The text of an untrusted URDF, decoded as an XML parser would, and checked.

    The encoding is decided as XML parsers decide it (a byte order mark, the UTF-16/32 byte
    patterns of the first characters, the XML declaration); anything but UTF-8 is refused, so
    that the text checked here is the text any parser reads. A UTF-8 byte order mark is
    dropped. Then a NUL character is refused, and so is any markup declaration
    (``<!DOCTYPE``, ``<!ENTITY``, in any case or spacing), decided on the parsed document:
    comments and CDATA sections are text, whatever they mention (:func:`_refuse_declarations`).

    Args:
        raw: the file's bytes.
        source: the file, for messages.

    Returns:
        The checked text (no byte order mark).

    Raises:
        InputFileError: not UTF-8 (UTF-16, UTF-32, EBCDIC, another declared encoding, bytes that
            do not decode), or a NUL character.
        RigError: a DTD, entity or other markup declaration.
    """
    encoding, bom = _encoding_from_bytes(raw)
    if encoding is not None:
        raise InputFileError(source, f"is {encoding} text; gimbalpin reads URDF in UTF-8 only "
                                     "(an encoding it does not check could hide a DTD): save it "
                                     "as UTF-8")
    body = raw[bom:]
    decl = _XML_DECL.match(body)
    if decl:
        enc = _DECL_ENCODING.search(decl.group(1))
        name = enc.group(1) if enc else b"UTF-8"
        if name.lower() not in (b"utf-8", b"utf8"):
            shown = name.decode("ascii", "replace")
            raise InputFileError(source, f"declares encoding {shown!r}; gimbalpin reads URDF in "
                                         "UTF-8 only: save it as UTF-8 (encoding=\"UTF-8\", or "
                                         "no encoding declared)")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(source, f"is not UTF-8 text (byte {exc.start + bom}); save it as "
                                     "UTF-8") from None
    nul = text.find("\0")
    if nul >= 0:
        raise InputFileError(source, f"has a NUL character (line {text.count(chr(10), 0, nul) + 1}"
                                     "); a URDF is XML text in UTF-8: save it as UTF-8")
    _refuse_declarations(text, source)
    return text


def _refuse_declarations(text: str, source: str) -> None:
    """Refuse a DOCTYPE (or any markup declaration), decided on the parsed document.

    expat walks the text and stops at the start of a document type declaration, before its
    internal subset (where entities are declared) is read: a comment or a CDATA section that
    merely mentions ``<!DOCTYPE`` is text, and passes. Where the text is not well-formed, the
    strict parser that follows refuses it anyway; a ``<!`` declaration at or after the point
    where expat stopped (``<!doctype``, ``<! DOCTYPE``, ``<!ENTITY`` outside a DTD) is refused
    here as a declaration, so that the message says what it is.

    Raises:
        RigError: ``refused: the file declares <!DOCTYPE ...> at line N``.
    """
    from xml.parsers import expat

    parser = expat.ParserCreate(encoding="UTF-8")  # the text was checked to be UTF-8

    def declared(word: str) -> Any:
        def handler(*args: Any) -> None:  # expat stops and passes the error on
            raise _refusal(source, word, parser.CurrentLineNumber)
        return handler

    parser.StartDoctypeDeclHandler = declared("DOCTYPE")
    parser.EntityDeclHandler = declared("ENTITY")
    parser.ElementDeclHandler = declared("ELEMENT")
    parser.AttlistDeclHandler = declared("ATTLIST")
    parser.NotationDeclHandler = declared("NOTATION")
    raw = text.encode("utf-8")
    try:
        parser.Parse(raw, True)
    except expat.ExpatError:
        start = len(raw[:max(parser.ErrorByteIndex, 0)].decode("utf-8", "ignore"))
        m = _MARKUP_DECL.search(text, max(0, text.rfind("<", 0, start + 1)))
        if m:
            w = _DECL_WORD.match(text, m.end())
            word = w.group(1).upper() if w else ""
            raise _refusal(source, word, text.count("\n", 0, m.start()) + 1) from None


def _refusal(source: str, word: str, line: int) -> RigError:
    return RigError(
        f"{source}: refused: the file declares <!{word} ...> at line {line} (XML entities can "
        "read local files or expand without bound, and URDF never needs them); remove the "
        "declaration")


def check_untrusted_xml(data: str | bytes, source: str) -> str:
    """Refuse DTDs and entity declarations (XXE, entity-expansion bombs) before parsing.

    Text is checked as its UTF-8 encoding; see :func:`decode_untrusted_xml`.

    Returns:
        The checked text.

    Raises:
        InputFileError: not UTF-8 (or declares another encoding), or a NUL character.
        RigError: the text declares a DOCTYPE or an ENTITY.
    """
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    return decode_untrusted_xml(raw, source)


def read_urdf_text(path: str | os.PathLike[str]) -> str:
    """Read a URDF file as text, with the untrusted-file checks of this module.

    Raises:
        InputFileError: missing, not a regular file, unreadable, too large, not UTF-8.
        RigError: it declares a DTD or an entity.
    """
    raw = read_input_bytes(path, "a URDF file", MAX_URDF_BYTES)
    return decode_untrusted_xml(raw, shown_path(path))


def parse_untrusted_xml(text: str, source: str) -> Any:
    """Parse checked URDF text (:func:`decode_untrusted_xml`) with lxml, strictly.

    The parser resolves no entity, loads no DTD, uses no network, keeps the huge-tree limits,
    reads the bytes as UTF-8 whatever they declare, and never recovers: a file that is not
    well-formed is an error, never a guess.

    Returns:
        The root element (``lxml.etree._Element``).

    Raises:
        RigError: not well-formed XML (the message has lxml's line).
        MissingDependencyError: lxml is missing.
    """
    from ..optional import require

    etree = require("lxml.etree", "reading an untrusted URDF (lxml)")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             recover=False, huge_tree=False, remove_blank_text=True,
                             encoding="utf-8")
    try:
        root = etree.fromstring(text.encode("utf-8"), parser)
    except etree.XMLSyntaxError as exc:
        raise RigError(f"{source}: not well-formed XML ({exc.msg or exc}); fix the file (a "
                       "broken URDF is not repaired or guessed)") from None
    if root is None:  # pragma: no cover - lxml raises on an empty document
        raise RigError(f"{source}: not a URDF (no root element)")
    return root


def mesh_references(xml: str) -> list[tuple[str, str]]:
    """(link name, mesh filename) of every visual mesh in a URDF text."""
    root = ET.fromstring(xml)
    out = []
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            for mesh in visual.iter("mesh"):
                filename = mesh.get("filename")
                if filename:
                    out.append((link.get("name", "?"), filename))
    return out


def resolve_mesh(
    filename: str, urdf_dir: str | os.PathLike[str] | None, package_dirs: Iterable[str] = ()
) -> Path | None:
    """The file a mesh reference names, or None if it cannot be found.

    ``package://PKG/rest`` is looked up as ``D/PKG/rest`` and ``D/rest`` for D in ``package_dirs``,
    ``ROS_PACKAGE_PATH``, and the ancestors of ``urdf_dir`` (so that a URDF inside its package
    finds its meshes); ``file://`` and plain relative paths relative to ``urdf_dir``, then to
    each of ``package_dirs`` (a rig written elsewhere than its UAV's URDF: ``urdf attach``).
    """
    base = Path(urdf_dir) if urdf_dir is not None else Path.cwd()
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        dirs = [Path(d) for d in package_dirs]
        dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
        dirs += [base, *base.resolve().parents]
        for d in dirs:
            for candidate in (d / pkg / rest, d / rest) if d.name != pkg else (d / rest,):
                if candidate.is_file():
                    return candidate
        return None
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    if path.is_absolute():
        return path if path.is_file() else None
    for d in (base, *map(Path, package_dirs)):
        if (d / path).is_file():
            return d / path
    return None


def resolve_meshes_for_drawing(
    xml: str, urdf_dir: str | os.PathLike[str] | None, source: str,
    package_dirs: Iterable[str] = (), placeholder: float = 0.05,
    loadable: Callable[[Path, tuple[float, float, float]], str | None] | None = None,
    warn_not_found: bool = True,
) -> tuple[str, list[tuple[str, str]]]:
    """The URDF text with every visual mesh path made absolute, or replaced by a placeholder box.

    A viewer (Pinocchio's geometry loader) then needs no package paths, and a missing mesh
    becomes a ``placeholder``-sized box with a :class:`MissingMeshWarning`, never an error.
    With ``loadable`` (e.g. :class:`gimbalpin.viz.meshes.MeshProbe`: (path, scale) -> why it
    cannot be loaded, or None), a mesh file that exists but does not load is a box too.
    ``warn_not_found=False``: no warning for files not found (a rig loaded from a file has
    said so once already, :func:`warn_missing_meshes`); files that do not load still warn.

    Returns:
        (new URDF text, the (link, filename) pairs drawn as placeholders).
    """
    root = ET.fromstring(xml)
    missing = []
    not_found, unloadable = [], []
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            mesh = geometry.find("mesh") if geometry is not None else None
            if geometry is None or mesh is None or not mesh.get("filename"):
                continue
            path = resolve_mesh(mesh.get("filename", ""), urdf_dir, package_dirs)
            if path is not None:
                path = path.resolve()  # the name Pinocchio will load (and a loader caches)
            why = None if path is None or loadable is None else loadable(path, _scale(mesh))
            if path is None or why is not None:
                missing.append((link.get("name", "?"), mesh.get("filename", "")))
                if why is None:
                    not_found.append(mesh.get("filename", ""))
                else:
                    unloadable.append(f"{mesh.get('filename', '')} ({why})")
                geometry.remove(mesh)
                ET.SubElement(geometry, "box", size=f"{placeholder} {placeholder} {placeholder}")
            else:
                mesh.set("filename", str(path))
    for what, files in (("not found", not_found if warn_not_found else []),
                        ("that are not loadable meshes", unloadable)):
        if files:
            shown = ", ".join(files[:3])
            warnings.warn(f"{source}: {len(files)} visual mesh file(s) {what} ({shown}"
                          f"{', ...' if len(files) > 3 else ''}); drawn as placeholder boxes",
                          MissingMeshWarning, stacklevel=3)
    return ET.tostring(root, encoding="unicode"), missing


def _scale(mesh: ET.Element) -> tuple[float, float, float]:
    """A mesh element's scale (1, 1, 1 where absent or malformed)."""
    try:
        x, y, z = (float(v) for v in mesh.get("scale", "1 1 1").split())
    except ValueError:
        return (1.0, 1.0, 1.0)
    return (x, y, z)


def warn_missing_meshes(
    xml: str, urdf_dir: str | os.PathLike[str] | None, source: str,
    package_dirs: Iterable[str] = (),
) -> list[tuple[str, str]]:
    """Warn (MissingMeshWarning) once per URDF for mesh files that cannot be found.

    Returns:
        The (link, filename) pairs that are missing.
    """
    missing = [(link, f) for link, f in mesh_references(xml)
               if resolve_mesh(f, urdf_dir, package_dirs) is None]
    if missing:
        shown = ", ".join(f"{f} (link {link})" for link, f in missing[:3])
        more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        warnings.warn(
            f"{source}: {len(missing)} visual mesh file(s) not found: {shown}{more}; the "
            "kinematics do not need them, a viewer draws placeholders",
            MissingMeshWarning, stacklevel=3,
        )
    return missing
