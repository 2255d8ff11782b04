"""What every command shares: the parser class, argument types, the rig options, loading a rig.

The frames-and-units epilog repeats the README's "Frames and conventions" in brief.
:func:`command_context` is what every command runs in: numpy's floating-point warnings off
(an overflow is caught by :mod:`gimbalpin.checks.results` and reported as one error line
instead) and gimbalpin's warnings as one line each, never with a source line.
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

from ..checks.costs import MAX_OPTION_VALUE

__all__ = [
    "FMT",
    "FRAMES_HELP",
    "Parser",
    "add_rig_inputs",
    "add_rig_options",
    "command_context",
    "count",
    "floats",
    "integer",
    "load_rig",
    "number",
    "outputs_for",
    "port",
    "read_log",
    "positive",
    "positive_float",
    "positive_int",
    "seed",
    "vec",
    "whole",
]

FMT = argparse.RawDescriptionHelpFormatter

FRAMES_HELP = """\
frames and units (details: README, "Frames and conventions"):
  W  world, z up (gravity -z)                    B  body base_link: x forward, y left, z up
  S  stabilizer: level, with the body's yaw      C  camera_link: x = optical axis, y left, z up
  O  camera_optical_frame: z forward, x right, y down (ROS optical)
  body position W_p_B [m] and linear velocity W_v_B [m/s] in W; body angular velocity
  B_omega_B [rad/s] in B (IMU); attitude rpy [rad] with R_WB = Rz(yaw) Ry(pitch) Rx(roll), or
  quaternion [x, y, z, w]; gimbal yaw/pitch [rad] and rates [rad/s] relative to S (a 3-axis
  head's: the camera's yaw from the heading, its pitch and roll from the horizon).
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

    The warnings are said when the command ends well (after its output); a command that fails
    says only its one error line. A closed stdout (``gimbalpin ... | head``) ends the command
    quietly (exit code 141); one that cannot be written (``> /dev/full``, a full disk) is one
    error line (exit code 2).
    """
    said: list[tuple[str, Any]] = []

    def show(message: Any, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        if issubclass(category, DeprecationWarning | PendingDeprecationWarning):
            previous(message, category, filename, lineno, file, line)  # for developers
            return
        text = " ".join(str(message).split())
        said.append((f"gimbalpin {command}: warning: {text}", file))

    previous = warnings.showwarning
    stdout = sys.stdout
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.showwarning = show
        sys.stdout = _Stdout(stdout)  # type: ignore[assignment]
        try:
            yield
            sys.stdout.flush()  # what is still buffered: a full disk is said here, not at exit
            for text, file in said:
                print(text, file=sys.stderr if file is None else file)
        except BrokenPipeError:  # the reader went away (| head): stop quietly, as cat does
            _stdout_to_devnull(stdout)
            raise SystemExit(141) from None  # 128 + SIGPIPE, as a shell reports it
        except OSError as exc:
            if getattr(exc, "path", None) == _STDOUT:  # it could not be written: say so once
                _stdout_to_devnull(stdout)
            raise
        finally:
            sys.stdout = stdout


_STDOUT = "standard output"


class _Stdout:
    """The command's stdout: a write that fails (``> /dev/full``) is one error line, exit 2."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def _failed(self, exc: OSError) -> Exception:
        from ..errors import InputFileError

        return InputFileError(_STDOUT, f"cannot be written ({exc.strerror or exc}); nothing "
                                       "more was printed")

    def write(self, text: str) -> int:
        try:
            return int(self._stream.write(text))
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failed(exc) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _stdout_to_devnull(stream: Any) -> None:
    """Point file descriptor 1 at /dev/null: what is still buffered goes nowhere, quietly."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), stream.fileno())


def _int(text: str, kind: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    n = _int(text, "a positive integer")
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def count(maximum: int, what: str) -> Any:
    """Argument type: an integer from 1 to ``maximum`` (a stated bound: gimbalpin.checks.costs)."""
    def parse_count(text: str) -> int:
        n = _int(text, f"a whole number of {what}")
        if not 1 <= n <= maximum:
            raise argparse.ArgumentTypeError(f"expected a positive integer of at most {maximum} "
                                             f"{what} (each costs memory and time), got "
                                             f"{text!r}")
        return n
    return parse_count


def whole(low: int, high: int, what: str) -> Any:
    """Argument type: an integer from ``low`` to ``high``, ``what`` naming it in the refusal."""
    def parse_whole(text: str) -> int:
        n = _int(text, f"{what} {low} to {high}")
        if not low <= n <= high:
            raise argparse.ArgumentTypeError(f"expected {what} {low} to {high}, got {text!r}")
        return n
    return parse_whole


def seed(text: str) -> int:
    """Argument type: a random seed, an integer >= 0 (numpy's generators refuse others)."""
    n = _int(text, "an integer seed >= 0")
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {text!r}")
    return n


def port(text: str) -> int:
    """Argument type: a TCP port, 1 to 65535."""
    n = _int(text, "a TCP port (1 to 65535)")
    if not 1 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"expected a TCP port, 1 to 65535, got {text!r}")
    return n


def _float(text: str, expected: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not np.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return x


def number(unit: str = "", bound: float = MAX_OPTION_VALUE) -> Any:
    """Argument type: a finite number within +-``bound`` (gimbalpin.checks.costs), in ``unit``."""
    expected = f"a finite number within +-{bound:g}{' ' + unit if unit else ''}"

    def parse_number(text: str) -> float:
        x = _float(text, expected)
        if abs(x) > bound:
            raise argparse.ArgumentTypeError(f"expected {expected} (beyond it results "
                                             f"overflow or mean nothing), got {text!r}")
        return x
    return parse_number


def positive(unit: str = "", low: float = 1.0 / MAX_OPTION_VALUE,
             high: float = MAX_OPTION_VALUE) -> Any:
    """Argument type: a number from ``low`` to ``high`` (> 0), in ``unit``."""
    span = f"from {low:g} to {high:g}" if high < float("inf") else f"of at least {low:g}"
    expected = f"a positive number {span}{' ' + unit if unit else ''}"

    def parse_positive(text: str) -> float:
        x = _float(text, expected)
        if not low <= x <= high:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return x
    return parse_positive


def positive_float(text: str) -> float:
    """Argument type: a number > 0, within the bounds of :func:`positive` (a rate [Hz])."""
    return positive("Hz")(text)


def integer(text: str) -> int:
    """Argument type: an integer."""
    return _int(text, "an integer")


def floats(n: int, bound: float = MAX_OPTION_VALUE) -> Any:
    """Argument type: ``n`` comma-separated finite numbers within +-``bound``, as a tuple."""
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers, got "
                                             f"{text!r}") from None
        if len(vals) != n or not all(np.isfinite(vals)):
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated finite numbers, "
                                             f"got {text!r}")
        if any(abs(v) > bound for v in vals):
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers within "
                                             f"+-{bound:g}, got {text!r}")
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


#: The argparse destinations that name a command's input files, and what each is.
INPUT_ARGUMENTS = {"state": "the state file", "states": "the states CSV", "log": "the flight log",
                   "flight": "the flight", "depth": "the depth image", "config": "the rig config",
                   "urdf": "the rig URDF", "uav": "the UAV's URDF", "compare": "the recorded "
                   "report", "uncertainty": "the input errors (--uncertainty)"}


def outputs_for(args: argparse.Namespace, rig: Any = None, **kwargs: Any) -> Any:
    """The command's output transaction, knowing its inputs (none may be overwritten).

    The inputs are the files its arguments name (:data:`INPUT_ARGUMENTS`) and, with ``rig``,
    the URDF the rig was read from (a config names it); add more with ``add_input``.

    Returns:
        An :class:`~gimbalpin.io.writing.OutputFiles` (``kwargs``: its options).
    """
    from ..io.writing import OutputFiles

    out = OutputFiles(**kwargs)
    for dest, what in INPUT_ARGUMENTS.items():
        value = getattr(args, dest, None)
        if isinstance(value, str | os.PathLike):
            out.add_input(value, what)
    add_rig_inputs(out, rig)
    return out


def add_rig_inputs(out: Any, rig: Any) -> None:
    """Name the files a rig was read from as inputs of ``out``: its URDF and its meshes."""
    path = getattr(rig, "urdf_path", None)
    if path is None:
        return
    out.add_input(path, "the rig's URDF")
    text = getattr(rig, "urdf_text", None)
    if text:
        from ..model.urdf_io import mesh_references, resolve_mesh

        dirs = getattr(rig.settings, "package_dirs", ())
        for _link, name in mesh_references(text):
            mesh = resolve_mesh(name, path.parent, dirs)
            if mesh is not None:
                out.add_input(mesh, "a mesh of the rig")


def read_log(path: str, rate: float, **kwargs: Any) -> Any:
    """:func:`gimbalpin.flight.sources.read_flight` (format by content), ``rate`` as ``--rate``.

    ``kwargs``: read_flight's (``gimbal``, ``allow_invalid``, ``require_gimbal``).
    """
    from ..errors import InvalidInputError
    from ..flight.sources import read_flight

    try:
        return read_flight(path, rate=rate, **kwargs)
    except InvalidInputError as exc:
        if exc.field not in _OPTION_OF:
            raise
        raise InvalidInputError(_OPTION_OF[exc.field], exc.expected, exc.got) from None


#: read_flight's arguments -> the options that give them.
_OPTION_OF = {"rate": "--rate", "format": "--format", "system_id": "--system",
              "instance": "--instance", "topics": "--topic", "msg_dir": "--msg-dir",
              "joints": "--joint"}


def vec(v: Any, unit: str) -> str:
    """A vector for a terminal: fixed width, sign shown, with its unit."""
    return "[" + ", ".join(f"{x:+10.5f}" for x in v) + f"] {unit}"
