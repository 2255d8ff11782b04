"""The targets of a command's outputs, checked before any work (:mod:`gimbalpin.io.writing`).

Only a regular file is ever replaced: a folder, a device (``/dev/null``), a FIFO, a socket or a
symbolic link named as an output is refused, and so is a target whose folder is missing or
cannot be written.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import InputFileError
from .reading import path_name, shown_path

__all__ = ["ANY_OUTPUT", "check_output_path", "identity", "key", "not_writable",
           "refuse_special"]

#: What an output is called where its command does not say.
ANY_OUTPUT = "an output file"


def key(path: Path) -> str:
    """The target as one string, however it was named (absolute, case as the system has it)."""
    return os.path.normcase(os.path.abspath(path))


def not_writable(exc: OSError) -> str:
    """The reason for a message: ``cannot be written (No space left on device)``."""
    return f"cannot be written ({exc.strerror or exc})"


def identity(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """(device, inode) of the file ``path`` names (links followed), or None if there is none."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return (st.st_dev, st.st_ino)


def refuse_special(p: Path, shown: str, what: str) -> os.stat_result | None:
    """The target's own status (not following a link), refusing anything but a regular file."""
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        return None  # a file where a folder should be: the folder check says so
    except OSError as exc:
        raise InputFileError(shown, not_writable(exc)) from None
    if stat.S_ISLNK(st.st_mode):
        raise InputFileError(shown, f"is a symbolic link (to {shown_path(os.readlink(p))}); "
                                    f"gimbalpin replaces only regular files: give the file's "
                                    f"own path, or another path, for {what}")
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(shown, f"is a folder; give a file name for {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(shown, f"is not a regular file (a device or a pipe?); give "
                                    f"another path for {what}")
    return st


def check_output_path(path: str | os.PathLike[str], what: str = ANY_OUTPUT,
                      overwrite: bool = True, make_dirs: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written (module docstring).

    Args:
        path: the target as the user named it.
        what: what it is, for messages (``"the plot (--plot)"``).
        overwrite: an existing file may be replaced; otherwise its existence is an error.
        make_dirs: its folder may be missing (it is then created by the transaction).

    Returns:
        The target as a ``Path``.

    Raises:
        InputFileError: a NUL byte or an empty path, the target is a folder, a symbolic link
            or not a regular file, it exists (``overwrite`` False), or its folder is missing,
            not a folder or not writable.
    """
    shown, name = path_name(path, f"a path for {what}")
    p = Path(name)
    if refuse_special(p, shown, what) is not None and not overwrite:
        raise InputFileError(shown, "exists already (pass --force to overwrite)")
    folder = p.parent
    existing = folder
    while not existing.exists() and make_dirs and existing != existing.parent:
        existing = existing.parent
    if not existing.exists():
        raise InputFileError(shown, f"its folder {shown_path(folder)} does not exist; create "
                                    f"it first, or give another path for {what}")
    if not existing.is_dir():
        raise InputFileError(shown, f"{shown_path(existing)} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputFileError(shown, f"cannot be written (no permission to write in the "
                                    f"folder {shown_path(existing)})")
    return p

