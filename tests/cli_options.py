"""Every option of every command, walked from the CLI's own parser (shared by the CLI tests)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from gimbalpin.cli.main import build_parser


def every_option() -> Iterator[tuple[str, Any]]:
    """(command as typed, e.g. ``"urdf build"``, argparse action) of each command's options."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        groups = [(name, p)]
        for a in p._actions:
            if a.dest == "urdf_command":
                groups = [(f"{name} {k}", q) for k, q in a.choices.items()]
        for cmd, q in groups:
            for a in q._actions:
                yield cmd, a
