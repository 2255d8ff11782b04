"""``gimbalpin config``: the bundled rig's config as a template, or a config checked."""

from __future__ import annotations

import argparse
from typing import Any

from .common import FMT

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``config`` command."""
    p = sub.add_parser(
        "config", help="the bundled rig's config as a template (--template), or check a config "
                       "(--check)",
        description="Print a rig config (TOML): the bundled default rig's, as a template to "
        "edit (its [rig] urdf is the bundled URDF's absolute path, so it loads from anywhere). "
        "With --out DIR: write DIR/uav_gimbal.urdf and DIR/uav_gimbal.toml (naming the URDF "
        "beside it) to start from. With --check, load a config and describe the rig.",
        formatter_class=FMT,
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--template", action="store_true", help="print (or --out: write) the template")
    g.add_argument("--check", metavar="RIG.toml", help="load a config and describe its rig")
    p.add_argument("--out", metavar="DIR",
                   help="with --template: write the bundled URDF and its config into DIR")
    p.add_argument("--force", action="store_true", help="with --out: overwrite existing files")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``config``."""
    from ..errors import InvalidInputError

    if args.out and not args.template:
        raise InvalidInputError("--out", "--template with it (--out DIR writes the template)",
                                "--check")
    if args.template:
        from ..model.config import config_template
        from ..model.settings import default_urdf_path

        urdf = default_urdf_path()
        if not args.out:
            print(config_template(urdf.resolve()), end="")
            return 0
        return _write_template(args, urdf, config_template())
    from ..motion.engine import Rig

    print(Rig.from_config(args.check).describe())
    return 0


def _write_template(args: argparse.Namespace, urdf: Any, config: str) -> int:
    """Write the bundled URDF and its config (naming the URDF beside it) into ``args.out``."""
    from pathlib import Path

    from ..model.settings import default_config_path
    from ..output_files import OutputFiles

    out = Path(args.out)
    urdf_out, cfg_out = out / urdf.name, out / "uav_gimbal.toml"
    bundled = [(urdf, "the bundled URDF"), (default_config_path(), "the bundled config")]
    with OutputFiles(overwrite=args.force, make_dirs=True, inputs=bundled) as files:
        files.write_text(urdf_out, urdf.read_text(encoding="utf-8"), "the template's URDF")
        files.write_text(cfg_out, config, "the template config")
    print(f"wrote {urdf_out} and {cfg_out}; edit them, then: gimbalpin config --check {cfg_out}")
    return 0
