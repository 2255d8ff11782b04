"""``gimbalpin config``: the bundled rig's config as a template, or a config checked."""

from __future__ import annotations

import argparse
from typing import Any

from .common import FMT

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``config`` command."""
    p = sub.add_parser(
        "config", help="print the bundled rig's config as a template",
        description="Print a rig config (TOML): the bundled default rig's, as a template to "
        "copy next to your URDF and edit. With --check, load a config and describe the rig.",
        formatter_class=FMT,
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--template", action="store_true", help="print the template")
    g.add_argument("--check", metavar="RIG.toml", help="load a config and describe its rig")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``config``."""
    if args.template:
        from ..model.config import config_template

        print(config_template(), end="")
        return 0
    from ..model.rig import Rig

    print(Rig.from_config(args.check).describe())
    return 0
