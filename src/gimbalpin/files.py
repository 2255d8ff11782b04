"""Reading the files a user names: regular files only, and never more than a limit.

Every input file of gimbalpin (URDF, rig config, state file, states CSV, ULog log) is opened here.
A path is checked with ``os.stat`` before it is opened, so a named pipe (FIFO), a device such as
``/dev/zero`` or ``/dev/urandom``, a socket or a folder is refused without a read (a FIFO would
block forever, a device reads without end). The file is then opened non-blocking and checked
again on the open descriptor (``fstat``), so a file swapped in between is caught, and at most
``limit + 1`` bytes are read: a file that grows, or a ``/proc`` file whose size says 0, cannot
exceed the limit either. Every failure is an :class:`~gimbalpin.errors.InputFileError` that
names the file and says what it should be.

Limits [bytes] (real files are far smaller): :data:`MAX_CONFIG_BYTES` for rig configs,
:data:`MAX_JSON_BYTES` for state files and reports, :data:`MAX_CSV_BYTES` for states CSVs,
:data:`MAX_ULOG_BYTES` for PX4 logs (which pyulog streams; only their size is checked), and
``MAX_URDF_BYTES`` for URDFs, all stated in :mod:`gimbalpin.budgets` (and importable here).

A JSON file is parsed by :func:`parse_json`: a key given twice in one object is an error naming
it (never last-wins), an integer or a float beyond float range stays too large to pass the
validator of numbers (:mod:`gimbalpin.inputs`), deep nesting is an error.

Every output of a command goes through :class:`OutputFiles` (:mod:`gimbalpin.output_files`):
written to temporary files beside their targets and moved into place only when all of them
were written.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from typing import Any, BinaryIO

from .budgets import MAX_CONFIG_BYTES, MAX_CSV_BYTES, MAX_JSON_BYTES, MAX_ULOG_BYTES
from .errors import InputFileError, InvalidInputError

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_CSV_BYTES",
    "MAX_JSON_BYTES",
    "MAX_ULOG_BYTES",
    "decode_text",
    "open_input_file",
    "parse_json",
    "path_name",
    "read_input_bytes",
    "read_input_text",
    "shown_path",
]

_CHUNK = 1 << 20
_OPEN_FLAGS = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
               | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))


def shown_path(path: str | os.PathLike[str]) -> str:
    """The path as text for a message, a NUL byte in it shown as a backslash and a zero."""
    try:
        name = os.fspath(path)
    except TypeError:
        return repr(path)
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    return name.replace("\0", "\\0")


def path_name(path: str | os.PathLike[str], give: str) -> tuple[str, str]:
    """(the path as shown in messages, its name as a str) of a path the user gave.

    Args:
        path: the path (str, bytes or os.PathLike).
        give: what to give instead, for the messages (``"the path of the state file"``).

    Raises:
        InputFileError: not a path, a NUL byte in it, or empty.
    """
    shown = shown_path(path)
    try:
        name = os.fspath(path)
    except TypeError:
        raise InputFileError(shown, f"is not a file path; give {give}") from None
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    if "\0" in name:
        raise InputFileError(shown, f"the path contains a NUL byte; give {give}")
    if not name:
        raise InputFileError("''", f"the path is empty; give {give}")
    return shown, name


def _not_regular(mode: int) -> str | None:
    """Why a file of this mode is refused, or None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a folder"
    if stat.S_ISFIFO(mode):
        return "is a named pipe (FIFO)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "is a device"
    if stat.S_ISSOCK(mode):
        return "is a socket"
    return "is not a regular file"


def _check(st: os.stat_result, shown: str, what: str, limit: int) -> None:
    why = _not_regular(st.st_mode)
    if why is not None:
        raise InputFileError(shown, f"{why}, not {what}; give the path of a regular file")
    if st.st_size > limit:
        raise InputFileError(shown, f"is {st.st_size} bytes, larger than the limit for {what} "
                                    f"({limit} bytes)")


def _os_error(exc: OSError, shown: str, what: str) -> InputFileError:
    if isinstance(exc, FileNotFoundError | NotADirectoryError):
        return InputFileError(shown, f"no such file (give the path of {what})")
    if isinstance(exc, PermissionError):
        return InputFileError(shown, "cannot be read (permission denied)")
    return InputFileError(shown, f"cannot be read ({exc.strerror or exc})")


def open_input_file(path: str | os.PathLike[str], what: str, limit: int) -> BinaryIO:
    """Open a user's input file for reading (binary), after the checks of the module docstring.

    Args:
        path: the file as the user named it.
        what: what the file should be, for messages, e.g. ``"a rig config (TOML)"``.
        limit: largest size accepted [bytes].

    Returns:
        The open file (buffered); the caller closes it (``with``).

    Raises:
        InputFileError: a NUL byte in the path, no such file, not a regular file, larger than
            ``limit``, or unreadable.
    """
    shown, name = path_name(path, f"the path of {what}")
    try:
        st = os.stat(name)
    except OSError as exc:
        raise _os_error(exc, shown, what) from None
    _check(st, shown, what, limit)  # before open: a FIFO or a device is never opened
    try:
        fd = os.open(name, _OPEN_FLAGS)
    except OSError as exc:
        raise _os_error(exc, shown, what) from None
    try:
        _check(os.fstat(fd), shown, what, limit)  # the file opened is the file checked
        return os.fdopen(fd, "rb")
    except BaseException:
        with contextlib.suppress(OSError):
            os.close(fd)
        raise


def read_input_bytes(path: str | os.PathLike[str], what: str, limit: int) -> bytes:
    """The bytes of a user's input file: a regular file of at most ``limit`` bytes.

    Raises:
        InputFileError: as :func:`open_input_file`, or the file grew past ``limit``.
    """
    shown = shown_path(path)
    chunks: list[bytes] = []
    total = 0
    with open_input_file(path, what, limit) as fh:
        try:
            while total <= limit:
                chunk = fh.read(min(_CHUNK, limit + 1 - total))
                if not chunk:
                    break
                chunks.append(chunk)
                total += len(chunk)
        except OSError as exc:
            raise _os_error(exc, shown, what) from None
    if total > limit:
        raise InputFileError(shown, f"is larger than the limit for {what} ({limit} bytes)")
    return b"".join(chunks)


def decode_text(raw: bytes, path: str | os.PathLike[str], what: str) -> str:
    """UTF-8 text of a file's bytes; a UTF-8 byte order mark is dropped.

    Raises:
        InputFileError: UTF-16 or UTF-32 (a byte order mark or NUL bytes), not UTF-8, or a NUL
            byte (no text format gimbalpin reads allows one).
    """
    shown = shown_path(path)
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    elif raw.startswith((b"\xff\xfe", b"\xfe\xff", b"\x00\x00\xfe\xff")):
        raise InputFileError(shown, f"is UTF-16 or UTF-32 text (byte order mark), not {what} "
                                    "in UTF-8; save it as UTF-8")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(shown, f"is not UTF-8 text (byte {exc.start}); save {what} as "
                                    "UTF-8") from None
    nul = text.find("\0")
    if nul >= 0:
        raise InputFileError(shown, f"has a NUL byte at character {nul} (UTF-16, or binary?); "
                                    f"save {what} as UTF-8 text")
    return text


def read_input_text(path: str | os.PathLike[str], what: str, limit: int) -> str:
    """The UTF-8 text of a user's input file (:func:`read_input_bytes`, :func:`decode_text`).

    Raises:
        InputFileError: as :func:`read_input_bytes` and :func:`decode_text`.
    """
    return decode_text(read_input_bytes(path, what, limit), path, what)


#: Beyond float range (|x| > 1.8e308): what a JSON number too large for a float becomes, so that
#: the validator of numbers refuses it by field ("within float range"), never as infinity.
_TOO_LARGE = 10 ** 309
#: Longest integer literal converted exactly (Python refuses more than 4300 digits).
_MAX_INT_DIGITS = 400


def _json_int(text: str) -> int:
    if len(text) - text.startswith("-") <= _MAX_INT_DIGITS:
        return int(text)
    return -_TOO_LARGE if text.startswith("-") else _TOO_LARGE


def _json_float(text: str) -> float | int:
    x = float(text)
    if x in (float("inf"), float("-inf")):  # 1e400: overflowed while parsing, not Infinity
        return -_TOO_LARGE if x < 0 else _TOO_LARGE
    return x


class _Object(dict):  # type: ignore[type-arg]
    """A JSON object that remembers the keys it was given more than once."""

    repeated: tuple[tuple[str, int], ...] = ()


def _object(pairs: list[tuple[str, Any]]) -> _Object:
    obj = _Object(pairs)
    if len(obj) != len(pairs):
        keys = [k for k, _ in pairs]
        obj.repeated = tuple((k, keys.count(k)) for k in dict.fromkeys(keys)
                             if keys.count(k) > 1)
    return obj


def _first_repeated(value: Any, where: str) -> tuple[str, int] | None:
    """(dotted field, times given) of the first key given twice, depth first, or None."""
    stack: list[tuple[Any, str]] = [(value, where)]
    while stack:
        node, path = stack.pop(0)
        if isinstance(node, _Object):
            if node.repeated:
                key, n = node.repeated[0]
                return (f"{path}.{key}" if path else key), n
            stack[0:0] = [(v, f"{path}.{k}" if path else k) for k, v in node.items()]
        elif isinstance(node, list):
            stack[0:0] = [(v, f"{path}[{i}]") for i, v in enumerate(node)]
    return None


def parse_json(text: str, path: str | os.PathLike[str], what: str) -> Any:
    """Parse a user's JSON file (module docstring).

    Args:
        text: the file's text (:func:`read_input_text`).
        path: the file, for messages.
        what: what the file should be, e.g. ``"a state file"``.

    Raises:
        InputFileError: not JSON (line and column), or nested too deeply.
        InvalidInputError: a key given twice in one object (the field named, dotted).
    """
    shown = shown_path(path)
    try:
        data = json.loads(text, object_pairs_hook=_object, parse_int=_json_int,
                          parse_float=_json_float)
    except RecursionError:
        raise InputFileError(shown, f"nested too deeply to be {what}") from None
    except json.JSONDecodeError as exc:
        raise InputFileError(shown, f"invalid JSON at line {exc.lineno}, column {exc.colno}: "
                                    f"{exc.msg}") from None
    try:
        repeated = _first_repeated(data, "")
    except RecursionError:  # pragma: no cover - json.loads refuses such depth first
        raise InputFileError(shown, f"nested too deeply to be {what}") from None
    if repeated is not None:
        field, n = repeated
        raise InvalidInputError(field, "each key once in an object (a repeated key would "
                                "silently replace the first)", f"the key given {n} times")
    return data
