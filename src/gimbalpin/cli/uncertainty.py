"""The commands' uncertainty options: the inputs' errors, first order, and a Monte Carlo beside.

The inputs' errors are the state file's ``uncertainty`` block, with ``--uncertainty FILE``'s
blocks (a JSON object of the same form) over it, block by block
(:mod:`gimbalpin.uncertainty.inputs`). With errors, ``locate``, ``aim`` and ``velocity`` add an
``uncertainty`` object to their JSON (the covariances, standard deviations, the error budget,
the ground ellipse) and lines to their text; ``--monte-carlo N`` samples the inputs N times
through the batch path and reports the sample covariance beside first order, and whether first
order holds there.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import InvalidInputError

__all__ = ["add_log_errors_option", "add_uncertainty_options", "errors_for", "errors_of",
           "monte_carlo_lines", "propagated_lines"]


def add_uncertainty_options(p: argparse.ArgumentParser, monte_carlo: bool = True) -> None:
    """``--uncertainty FILE`` and, where the command samples, ``--monte-carlo N``, ``--seed``."""
    from ..uncertainty.sampling import MAX_SAMPLES
    from .common import seed, whole

    g = p.add_argument_group("uncertainty (README: How sure)")
    g.add_argument("--uncertainty", metavar="FILE.json",
                   help="the inputs' errors: a JSON object of blocks (attitude, position, "
                        "gimbal, intrinsics, pixel, ...: {\"std\": ..., \"units\": ...} or "
                        "{\"covariance\": ...}), over the state file's 'uncertainty' block")
    if monte_carlo:
        g.add_argument("--monte-carlo", type=whole(2, MAX_SAMPLES, "a number of samples"),
                       metavar="N", default=None,
                       help="also sample the inputs N times through the batch path and give "
                            "the sample covariance beside first order")
        g.add_argument("--seed", type=seed, default=0, metavar="S",
                       help="the Monte Carlo's random seed (default 0)")


def errors_of(args: argparse.Namespace, block: Any) -> Any:
    """The :class:`~gimbalpin.uncertainty.InputErrors` of a command, or None (none given).

    ``block``: the state file's ``uncertainty`` block (None: none).

    Raises:
        InvalidInputError: a malformed block (named ``uncertainty.<block>...``), or
            ``--monte-carlo`` without any errors.
    """
    from ..uncertainty.inputs import errors_from_mapping

    merged: dict[str, Any] = dict(block or {})
    if getattr(args, "uncertainty", None) is not None:
        from ..io.reading import MAX_JSON_BYTES, parse_json, read_input_text

        text = read_input_text(args.uncertainty, "an uncertainty JSON file", MAX_JSON_BYTES)
        data = parse_json(text, args.uncertainty, "an uncertainty file")
        if not isinstance(data, dict):
            raise InvalidInputError("--uncertainty", "a JSON object of blocks (attitude, "
                                    "position, ...)", type(data).__name__)
        blocks = data.get("uncertainty", data) if set(data) == {"uncertainty"} else data
        if not blocks:
            raise InvalidInputError("--uncertainty", "at least one block (attitude, position, "
                                    "gimbal, pixel, ...)", "an empty object")
        merged.update(blocks)
    if not merged:
        if getattr(args, "monte_carlo", None) is not None:
            raise InvalidInputError("--monte-carlo", "input errors to sample (the state "
                                    "file's 'uncertainty' block or --uncertainty FILE)",
                                    "none given")
        return None
    return errors_from_mapping(merged)


def propagated_lines(title: str, p: Any, scale: float = 1.0, unit: str | None = None) -> list[str]:
    """Text lines of a :class:`~gimbalpin.uncertainty.Propagated`.

    Its standard deviation per component (times ``scale``, in ``unit``), and the inputs that
    dominate each (their shares of the variance).
    """
    unit = unit or p.units[0]
    std = ", ".join(f"{n} {s * scale:.3g}" for n, s in zip(p.names, p.std, strict=True))
    lines = [f"  {title} 1-sigma: {std} {unit}"]
    share = p.share()
    parts = []
    for i, n in enumerate(p.names):
        top = sorted(share, key=lambda b: -share[b][i])[:2]
        top = [b for b in top if share[b][i] > 0]
        if top:
            parts.append(f"{n}: " + ", ".join(f"{b} {100 * share[b][i]:.0f} %" for b in top))
    if parts:
        lines.append("    from " + "; ".join(parts))
    return lines


def monte_carlo_lines(agreement: Any, scale: float = 1.0, unit: str = "") -> list[str]:
    """Text lines of a :class:`~gimbalpin.uncertainty.Agreement` (its std times ``scale``)."""
    std = ", ".join(f"{scale * math.sqrt(max(v, 0.0)):.3g}" for v in
                    [agreement.covariance[i, i] for i in range(len(agreement.covariance))])
    unit = f" {unit}" if unit else ""
    return [f"  Monte Carlo ({agreement.samples} samples): 1-sigma {std}{unit}",
            f"    {agreement.message}"]


def add_log_errors_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--uncertainty-from-log``: the log's own errors per sample (``what`` they give)."""
    g = p.add_argument_group("uncertainty from the flight log (README: How sure)")
    g.add_argument("--uncertainty-from-log", action="store_true",
                   help="a flight log: the errors it states of its own estimates at each "
                        "sample (position, velocity, attitude, body rate where logged: PX4 "
                        "eph/epv and EKF2 variances, ArduPilot XKV1/GPA, MAVLink accuracies, "
                        "ROS covariances) as input errors for " + what + "; --uncertainty "
                        "FILE's blocks fill those the log lacks, the log's win where both "
                        "give one")


def errors_for(args: argparse.Namespace, block: Any = None, series: Any = None,
               log_time: Any = None) -> Any:
    """The command's :class:`~gimbalpin.flight.uncertain_inputs.FlightErrors`, or None.

    ``block``: a state file's ``uncertainty`` block; ``series``: the flight read (the log's
    own errors on its samples, at ``log_time`` on the log's clock where given).
    """
    from ..flight.uncertain_inputs import flight_errors
    from .flight import source_options

    given = errors_of(args, block)
    source = (f"--uncertainty {args.uncertainty}" + (" over the state file's block" if block
                                                     else "")) if args.uncertainty else \
        "the state file's uncertainty block"
    path = args.flight if args.uncertainty_from_log else None
    return flight_errors(given, source, path, series, log_time, **source_options(args))
