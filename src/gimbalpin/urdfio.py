"""Reading URDF files safely: untrusted XML, mesh references, package:// paths.

A URDF is a file from elsewhere. gimbalpin refuses any document type declaration (``<!DOCTYPE``)
or entity declaration (``<!ENTITY``) before an XML parser sees the text: URDF never needs them, and
they are how XML external entities read local files and how entity-expansion bombs exhaust
memory. Mesh files are only needed for drawing; a missing one is a warning, never an error of the
kinematics.
"""

from __future__ import annotations

import contextlib
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

from .errors import InputFileError, RigError
from .files import read_input_bytes, shown_path

__all__ = [
    "MAX_URDF_BYTES",
    "atomic_write",
    "GimbalpinWarning",
    "MissingMeshWarning",
    "check_untrusted_xml",
    "mesh_references",
    "read_urdf_text",
    "resolve_meshes_for_drawing",
    "resolve_mesh",
    "warn_missing_meshes",
]

#: Largest URDF accepted [bytes]; real robot descriptions are far smaller.
MAX_URDF_BYTES = 50 * 1024 * 1024

_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


class GimbalpinWarning(UserWarning):
    """Base class of gimbalpin's warnings."""


class MissingMeshWarning(GimbalpinWarning):
    """A visual mesh named by the URDF cannot be found (drawing uses a placeholder)."""


def atomic_write(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename: never a half file.

    Raises:
        InputFileError: the folder cannot be written.
    """
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise InputFileError(str(p), f"cannot be written ({exc.strerror or exc})") from None


def check_untrusted_xml(data: str | bytes, source: str) -> None:
    """Refuse DTDs and entity declarations (XXE, entity-expansion bombs) before parsing.

    Raises:
        RigError: the text declares a DOCTYPE or an ENTITY.
    """
    raw = data.encode("utf-8", "replace") if isinstance(data, str) else data
    m = _DTD.search(raw)
    if m:
        raise RigError(
            f"{source}: refused: the file declares <!{m.group(1).decode().upper()} ...> (XML "
            "entities can read local files or expand without bound, and URDF never needs them); "
            "remove the declaration"
        )


def read_urdf_text(path: str | os.PathLike[str]) -> str:
    """Read a URDF file as text, with the untrusted-file checks of this module.

    Raises:
        InputFileError: missing, not a regular file, unreadable, too large, not UTF-8.
        RigError: it declares a DTD or an entity.
    """
    raw = read_input_bytes(path, "a URDF file", MAX_URDF_BYTES)
    check_untrusted_xml(raw, shown_path(path))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputFileError(shown_path(path), "is not UTF-8 text") from None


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
    finds its meshes); ``file://`` and plain paths are taken relative to ``urdf_dir``.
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
    path = path if path.is_absolute() else base / path
    return path if path.is_file() else None


def resolve_meshes_for_drawing(
    xml: str, urdf_dir: str | os.PathLike[str] | None, source: str,
    package_dirs: Iterable[str] = (), placeholder: float = 0.05,
) -> tuple[str, list[tuple[str, str]]]:
    """The URDF text with every visual mesh path made absolute, or replaced by a placeholder box.

    A viewer (Pinocchio's geometry loader) then needs no package paths, and a missing mesh
    becomes a ``placeholder``-sized box with a :class:`MissingMeshWarning`, never an error.

    Returns:
        (new URDF text, the (link, filename) pairs that were missing).
    """
    root = ET.fromstring(xml)
    missing = []
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            mesh = geometry.find("mesh") if geometry is not None else None
            if geometry is None or mesh is None or not mesh.get("filename"):
                continue
            path = resolve_mesh(mesh.get("filename", ""), urdf_dir, package_dirs)
            if path is None:
                missing.append((link.get("name", "?"), mesh.get("filename", "")))
                geometry.remove(mesh)
                ET.SubElement(geometry, "box", size=f"{placeholder} {placeholder} {placeholder}")
            else:
                mesh.set("filename", str(path.resolve()))
    if missing:
        shown = ", ".join(f for _, f in missing[:3])
        warnings.warn(f"{source}: {len(missing)} visual mesh file(s) not found ({shown}"
                      f"{', ...' if len(missing) > 3 else ''}); drawn as placeholder boxes",
                      MissingMeshWarning, stacklevel=3)
    return ET.tostring(root, encoding="unicode"), missing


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
