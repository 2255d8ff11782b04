"""Opening a ROS 2 bag and reading its messages, bounded: the storage half of the rosbag reader.

A bag is a folder with ``metadata.yaml`` (read with rosbags' directory reader), or a lone
storage file recognised by its first bytes, not its name: an MCAP (:data:`MCAP_MAGIC`) or a
sqlite3 ``.db3`` (:data:`SQLITE_MAGIC`), read with rosbags' storage plugin for it.

Bounds: the storage files at most :data:`MAX_BAG_BYTES` in all; at most
:data:`MAX_BAG_MESSAGES` messages read; ``metadata.yaml`` at most 16 MiB, checked before rosbags
reads it (YAML, a ``rosbag2_bagfile_information`` mapping, its files present); a bag whose files
are compressed whole (``compression_mode: file``) is refused, as rosbags would decompress it to a
temporary copy of any size. Whatever rosbags, sqlite (apsw) or the decoder raise on a damaged
bag (garbage metadata, a truncated file, a message that does not fit its definition) becomes
one :class:`~gimbalpin.errors.InputFileError` naming the bag and what is wrong.
"""

from __future__ import annotations

import os
from pathlib import Path, PurePath
from typing import Any

from ..checks.costs import MAX_ULOG_BYTES
from ..errors import GimbalpinError, InputFileError
from ..io.reading import open_input_file, read_input_text, shown_path
from ..optional import require

__all__ = ["MAX_BAG_BYTES", "MAX_BAG_MESSAGES", "MCAP_MAGIC", "SQLITE_MAGIC", "open_bag",
           "read_messages"]

#: The largest bag read [bytes] (its storage files in all): the ULog guard's limit.
MAX_BAG_BYTES = MAX_ULOG_BYTES
#: At most this many messages of the topics a replay reads.
MAX_BAG_MESSAGES = 2_000_000
#: The first bytes of an MCAP file and of a sqlite3 database.
MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:400]


def _check_folder(folder: str, shown: str) -> None:
    """Check a bag folder's metadata.yaml (module docstring) before rosbags reads it."""
    import yaml  # PyYAML, a dependency (the calibration files read it too)

    meta = os.path.join(folder, "metadata.yaml")
    text = read_input_text(meta, "a rosbag2 metadata.yaml", 16 << 20)
    try:
        info = yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, RecursionError) as exc:  # garbage of every kind
        raise InputFileError(shown_path(meta), f"not YAML ({_one_line(exc)})") from None
    info = info.get("rosbag2_bagfile_information") if isinstance(info, dict) else None
    files = info.get("relative_file_paths") if isinstance(info, dict) else None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise InputFileError(shown_path(meta), "not a rosbag2 metadata.yaml: no "
                                               "rosbag2_bagfile_information with a list of "
                                               "relative_file_paths")
    if str(info.get("compression_mode", "")).lower() == "file":
        raise InputFileError(shown, "its storage files are compressed whole (compression_mode: "
                                    "file); decompress the bag first (rosbags-convert, "
                                    "ros2 bag convert)")
    total = 0
    for f in files:
        p = os.path.join(folder, PurePath(f).name)
        if not os.path.isfile(p):
            raise InputFileError(shown, f"metadata.yaml names the storage file {f!r}, which is "
                                        "missing")
        total += os.path.getsize(p)
    if total > MAX_BAG_BYTES:
        raise InputFileError(shown, f"{total} bytes of storage files, over the limit of "
                                    f"{MAX_BAG_BYTES} (gimbalpin.flight.rosbag.MAX_BAG_BYTES)")


def open_bag(path: str | os.PathLike[str], shown: str) -> Any:
    """The bag, opened: rosbags' reader of a folder, or its storage plugin for a lone file.

    The caller closes it (``reader.close()``); ``reader.connections`` lists its topics.

    Raises:
        MissingDependencyError: rosbags is missing (``pip install "gimbalpin[ros]"``).
        InputFileError: not a bag, too large, or unreadable (module docstring).
    """
    require("rosbags", "reading a ROS 2 bag (rosbag2)")
    from rosbags.rosbag2 import Reader

    name = os.fspath(path)
    if os.path.isdir(name):
        _check_folder(name, shown)
        reader: Any = Reader(Path(name))
    else:
        with open_input_file(path, "a ROS 2 bag (.mcap or .db3)", MAX_BAG_BYTES) as fh:
            head = fh.read(16)
        if head.startswith(MCAP_MAGIC):
            reader = Reader.STORAGE_PLUGINS[".mcap"](Path(name))
        elif head.startswith(SQLITE_MAGIC):
            reader = Reader.STORAGE_PLUGINS[".db3"](Path(name))
        else:
            raise InputFileError(shown, f"not a ROS 2 bag: it starts with {head!r}, where an "
                                        f"MCAP starts with {MCAP_MAGIC!r} and a sqlite3 .db3 "
                                        f"with {SQLITE_MAGIC!r} (or give the bag's folder)")
    try:
        reader.open()
    except Exception as exc:  # rosbags, apsw, zstd: many kinds on a damaged bag
        raise InputFileError(shown, f"not a readable ROS 2 bag ({_one_line(exc)})") from None
    return reader


def read_messages(reader: Any, topics: list[str], store: Any, shown: str, first_only: bool = False
          ) -> dict[str, list[tuple[int, Any]]]:
    """The decoded messages of ``topics``: topic -> [(receive time [ns], message)].

    In receive order; at most :data:`MAX_BAG_MESSAGES` in all; ``first_only``: each topic's
    first message only. ``store``: the rosbags Typestore that decodes them.

    Raises:
        InputFileError: too many messages, one that does not decode, a damaged storage file.
    """
    conns = [c for c in reader.connections if c.topic in topics]
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    count = 0
    try:
        for conn in conns if first_only else [None]:
            for c, stamp, raw in reader.messages([conn] if first_only else conns):
                count += 1
                if count > MAX_BAG_MESSAGES:
                    raise InputFileError(shown, f"more than {MAX_BAG_MESSAGES} messages on the "
                                                f"topics read ({', '.join(topics)})")
                try:
                    out[c.topic].append((int(stamp), store.deserialize_cdr(raw, c.msgtype)))
                except Exception as exc:  # a message that does not fit its definition
                    raise InputFileError(shown, f"{c.topic} message {len(out[c.topic])} (received "
                                                f"at {int(stamp) * 1e-9:.6f} s) does not decode "
                                                f"as {c.msgtype} ({_one_line(exc)})") from None
                if first_only:
                    break
    except GimbalpinError:
        raise
    except Exception as exc:  # a truncated or corrupt storage file
        raise InputFileError(shown, f"not a readable ROS 2 bag: reading its messages failed "
                                    f"({_one_line(exc)})") from None
    for t in out:
        out[t].sort(key=lambda x: x[0])
    return out


