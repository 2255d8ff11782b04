"""What every command shares: the parser class, argument types, the rig options, loading a rig.

The frames-and-units epilog repeats the README's "Frames and conventions" in brief.
"""

from __future__ import annotations

import argparse
from typing import Any, NoReturn

import numpy as np

__all__ = [
    "FMT",
    "FRAMES_HELP",
    "Parser",
    "add_rig_options",
    "floats",
    "integer",
    "load_rig",
    "positive_int",
    "vec",
]

FMT = argparse.RawDescriptionHelpFormatter

FRAMES_HELP = """\
frames and units (details: README, "Frames and conventions"):
  W  world, z up (gravity -z)                    B  body base_link: x forward, y left, z up
  S  stabilizer: level, with the body's yaw      C  camera_link: x = optical axis, y left, z up
  O  camera_optical_frame: z forward, x right, y down (ROS optical)
  body position W_p_B [m] and linear velocity W_v_B [m/s] in W; body angular velocity
  B_omega_B [rad/s] in B (IMU); attitude rpy [rad] with R_WB = Rz(yaw) Ry(pitch) Rx(roll), or
  quaternion [x, y, z, w]; gimbal yaw/pitch [rad] and rates [rad/s] relative to S.
  twists are [linear (m/s); angular (rad/s)]."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line."""

    def error(self, message: str) -> NoReturn:
        """Print the usage error as one line and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def integer(text: str) -> int:
    """Argument type: an integer."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def floats(n: int) -> Any:
    """Argument type: ``n`` comma-separated finite numbers, as a tuple."""
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers, got "
                                             f"{text!r}") from None
        if len(vals) != n or not all(np.isfinite(vals)):
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated finite numbers, "
                                             f"got {text!r}")
        return vals
    return parse


def add_rig_options(p: argparse.ArgumentParser) -> None:
    """``--config RIG.toml | --urdf PATH`` (default: the bundled rig)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--config", metavar="RIG.toml", default=None,
                   help="rig config naming a URDF and its roles (see 'gimbalpin config "
                        "--template'; default: the bundled rig)")
    g.add_argument("--urdf", metavar="PATH", default=None,
                   help="rig URDF with the default rig's joint and frame names")


def load_rig(args: argparse.Namespace) -> Any:
    """The rig the options name."""
    from ..model.rig import Rig

    if getattr(args, "config", None):
        return Rig.from_config(args.config)
    if getattr(args, "urdf", None):
        return Rig.from_urdf(args.urdf)
    return Rig.default()


def vec(v: Any, unit: str) -> str:
    """A vector for a terminal: fixed width, sign shown, with its unit."""
    return "[" + ", ".join(f"{x:+10.5f}" for x in v) + f"] {unit}"
