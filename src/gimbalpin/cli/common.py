"""What every command shares: the parser class, argument types, the rig options, loading a rig.

The frames-and-units epilog repeats the README's "Frames and conventions" in brief.
:func:`command_context` is what every command runs in: numpy's floating-point warnings off
(an overflow is caught by :mod:`gimbalpin.outputs` and reported as one error line instead) and
gimbalpin's warnings as one line each, never with a source line.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Iterator
from typing import Any, NoReturn

import numpy as np

__all__ = [
    "FMT",
    "FRAMES_HELP",
    "Parser",
    "add_rig_options",
    "command_context",
    "floats",
    "integer",
    "load_rig",
    "positive_float",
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


def _numbers_text(text: str) -> bool:
    """True for ``-0.1,0,-0.05`` and ``-2``: comma-separated numbers, the first negative."""
    if not text.startswith("-") or len(text) < 2:
        return False
    try:
        for part in text.split(","):
            float(part)
    except ValueError:
        return False
    return True


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, and that takes negative vectors.

    ``--stabilizer-offset -0.1,0,-0.05`` and ``--point -5e3 0 0``: argparse takes any token
    starting with ``-`` that is not a plain negative number for an option; a token made of
    comma-separated numbers is a value here, for every option of every command.
    """

    def error(self, message: str) -> NoReturn:
        """Print the usage error as one line and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")

    def _parse_optional(self, arg_string: str) -> Any:
        if _numbers_text(arg_string):
            return None  # a value (positional), not an option
        return super()._parse_optional(arg_string)


@contextlib.contextmanager
def command_context(command: str) -> Iterator[None]:
    """Run a command: floating-point warnings off, other warnings one line each on stderr.

    A closed stdout (``gimbalpin ... | head``) ends the command quietly (exit code 141).
    """

    def show(message: Any, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        if issubclass(category, DeprecationWarning | PendingDeprecationWarning):
            previous(message, category, filename, lineno, file, line)  # for developers
            return
        text = " ".join(str(message).split())
        print(f"gimbalpin {command}: warning: {text}", file=sys.stderr if file is None else file)

    previous = warnings.showwarning
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.showwarning = show
        try:
            yield
        except BrokenPipeError:  # the reader went away (| head): stop quietly, as cat does
            with contextlib.suppress(OSError, ValueError):
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise SystemExit(141) from None  # 128 + SIGPIPE, as a shell reports it


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def positive_float(text: str) -> float:
    """Argument type: a finite number > 0."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (np.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"expected a finite positive number, got {text!r}")
    return x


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
    from ..motion.engine import Rig

    if getattr(args, "config", None):
        return Rig.from_config(args.config)
    if getattr(args, "urdf", None):
        return Rig.from_urdf(args.urdf)
    return Rig.default()


def vec(v: Any, unit: str) -> str:
    """A vector for a terminal: fixed width, sign shown, with its unit."""
    return "[" + ", ".join(f"{x:+10.5f}" for x in v) + f"] {unit}"
