"""Writing a command's outputs: all of them, or none.

Every file gimbalpin writes for a user (a results CSV and its plot, a URDF and its config, an
HTML view, a benchmark report) goes through :class:`OutputFiles`:

* :func:`check_output_path` first, before any work: the folder exists and can be written, the
  target is not a folder or a device, and (without overwriting) does not exist yet; so a bad
  ``--plot`` path fails before the computation, never after the CSV was written;
* each output is written to a temporary file beside its target (same folder, so a rename
  moves it; the same suffix, so a writer that goes by the suffix, e.g. matplotlib, still can);
* :meth:`OutputFiles.commit` moves every temporary file into place only when all of them were
  written. A target that existed is kept (a hard link) until all moves succeeded, so that if
  one move fails the others are undone: with ``--force`` over an existing pair, both files are
  replaced or neither is. On any error the temporary files are removed, and so is a folder the
  transaction created.

Used as a context manager, the transaction commits on success and discards on an exception::

    with OutputFiles() as out:
        out.write_text("rig.urdf", urdf)
        out.write_text("rig.toml", config)
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import stat
from pathlib import Path
from typing import Any

from .errors import InputFileError
from .files import shown_path

__all__ = ["OutputFiles", "atomic_write", "check_output_path"]


_ANY = "an output file"


def _key(path: Path) -> str:
    return os.path.normcase(os.path.abspath(path))


def _not_writable(exc: OSError) -> str:
    return f"cannot be written ({exc.strerror or exc})"


def check_output_path(path: str | os.PathLike[str], what: str = _ANY,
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
        InputFileError: a NUL byte or an empty path, the target is a folder or not a regular
            file, it exists (``overwrite`` False), or its folder is missing, not a folder or
            not writable.
    """
    shown = shown_path(path)
    try:
        name = os.fspath(path)
    except TypeError:
        raise InputFileError(shown, f"is not a file path; give a path for {what}") from None
    if "\0" in name:
        raise InputFileError(shown, f"the path contains a NUL byte; give a path for {what}")
    if not name:
        raise InputFileError("''", f"the path is empty; give a path for {what}")
    p = Path(name)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        if not isinstance(exc, NotADirectoryError):
            raise InputFileError(shown, _not_writable(exc)) from None
        st = None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise InputFileError(shown, f"is a folder; give a file name for {what}")
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError(shown, f"is not a regular file (a device or a pipe?); give "
                                        f"another path for {what}")
        if not overwrite:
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


class OutputFiles:
    """The outputs of one command, moved into place together (module docstring).

    Args:
        overwrite: targets that exist may be replaced (else :func:`check_output_path` refuses).
        make_dirs: missing folders of the targets are created (and removed again on discard).
    """

    def __init__(self, overwrite: bool = True, make_dirs: bool = False) -> None:
        self.overwrite = overwrite
        self.make_dirs = make_dirs
        self._staged: list[tuple[Path, Path]] = []  # (temporary file, target)
        self._targets: dict[str, str] = {}  # resolved target -> what
        self._made: list[Path] = []
        self.written: list[Path] = []

    # ------------------------------------------------------------------ planning
    def check(self, path: str | os.PathLike[str], what: str = _ANY) -> Path:
        """Check a target before any work (:func:`check_output_path`).

        A target named twice in one transaction, for two different outputs, is refused.
        """
        p = check_output_path(path, what, self.overwrite, self.make_dirs)
        key = _key(p)
        before = self._targets.get(key, _ANY)
        if _ANY not in (before, what) and before != what:
            raise InputFileError(shown_path(p), f"is named for both {before} and {what}; give "
                                                "two different files")
        self._targets[key] = what if before == _ANY else before
        return p

    def _mkdirs(self, folder: Path) -> None:
        missing = []
        d = folder
        while not d.exists() and d != d.parent:
            missing.append(d)
            d = d.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except OSError as exc:
                raise InputFileError(shown_path(d), f"the folder cannot be created "
                                                    f"({exc.strerror or exc})") from None
            self._made.append(d)

    def temp_path(self, path: str | os.PathLike[str], what: str = _ANY) -> Path:
        """A new temporary file beside ``path`` (same suffix), moved onto it at commit.

        For a writer that opens the file itself (``fig.savefig(out.temp_path(p))``).
        """
        target = self.check(path, what)
        if any(_key(t) == _key(target) for _, t in self._staged):
            raise InputFileError(shown_path(target), "is written twice by one command; give "
                                                     "two different files")
        if self.make_dirs:
            self._mkdirs(target.parent)
        tmp = target.with_name(f".{target.name}~tmp-{os.getpid()}-{secrets.token_hex(4)}"
                               f"{target.suffix}")  # the same suffix: a writer may go by it
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except OSError as exc:
            raise InputFileError(shown_path(target), _not_writable(exc)) from None
        self._staged.append((tmp, target))
        return tmp

    def write_bytes(self, path: str | os.PathLike[str], data: bytes,
                    what: str = _ANY) -> Path:
        """Stage ``data`` for ``path`` (written now to a temporary file, moved at commit)."""
        tmp = self.temp_path(path, what)
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise InputFileError(shown_path(path), _not_writable(exc)) from None
        return tmp

    def write_text(self, path: str | os.PathLike[str], text: str,
                   what: str = _ANY) -> Path:
        """Stage UTF-8 ``text`` for ``path`` (:meth:`write_bytes`)."""
        return self.write_bytes(path, text.encode("utf-8"), what)

    # ------------------------------------------------------------------ the end
    def commit(self) -> list[Path]:
        """Move every staged file into place, or none (module docstring).

        Returns:
            The targets written, in the order they were staged.

        Raises:
            InputFileError: a move failed (every target is then as it was before).
        """
        moved: list[tuple[Path, Path | None]] = []
        backups: list[Path] = []
        try:
            for tmp, target in self._staged:
                backup = None
                if not self.overwrite and os.path.lexists(target):
                    raise InputFileError(shown_path(target),
                                         "exists already (pass --force to overwrite)")
                if os.path.lexists(target):
                    backup = target.with_name(f".{target.name}~bak-{os.getpid()}-"
                                              f"{secrets.token_hex(4)}")
                    try:
                        os.link(target, backup)
                    except OSError:  # a file system without hard links
                        shutil.copy2(target, backup)
                    backups.append(backup)
                try:
                    os.replace(tmp, target)
                except OSError as exc:
                    raise InputFileError(shown_path(target), _not_writable(exc)) from None
                moved.append((target, backup))
        except BaseException:
            for target, backup in reversed(moved):  # undo: as it was before
                with contextlib.suppress(OSError):
                    if backup is not None:
                        os.replace(backup, target)
                    else:
                        target.unlink()
            self.discard()
            raise
        finally:
            for b in backups:
                with contextlib.suppress(OSError):
                    b.unlink()
        self.written = [t for _, t in self._staged]
        self._staged = []
        return self.written

    def discard(self) -> None:
        """Remove every staged temporary file (and the folders this transaction made)."""
        for tmp, _ in self._staged:
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._staged = []
        for d in reversed(self._made):
            with contextlib.suppress(OSError):
                d.rmdir()  # only if empty
        self._made = []

    def __enter__(self) -> OutputFiles:
        return self

    def __exit__(self, exc_type: Any, *rest: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def atomic_write(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename: no half file.

    A one-file :class:`OutputFiles`.

    Raises:
        InputFileError: the path or its folder cannot be written.
    """
    with OutputFiles() as out:
        out.write_text(path, text)
