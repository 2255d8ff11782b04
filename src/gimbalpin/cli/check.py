"""``gimbalpin check``: every path and route compared, pairwise and against finite differences."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .common import FMT, FRAMES_HELP, add_rig_options, integer, load_rig, positive_int

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``check`` command."""
    p = sub.add_parser(
        "check", help="compare Pinocchio, the hand derivation, the adjoint route and finite "
                      "differences",
        description="Draw random states (distribution: gimbalpin.routes.check.sample_scenarios) "
        "and report, per quantity, the worst difference between the routes (pinocchio, the "
        "note's closed form where it applies, the slides' adjoint composition) and against "
        "5-point central finite differences along the exact motion. Exit code 1 if any "
        "difference exceeds its tolerance (routes 1e-12, finite differences 1e-7, scaled by "
        "max(1, |x|)).",
        epilog=FRAMES_HELP, formatter_class=FMT,
    )
    p.add_argument("--samples", type=positive_int, default=1000, metavar="N",
                   help="number of random states (default 1000)")
    p.add_argument("--seed", type=integer, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_rig_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``check``; exit code 1 when a difference exceeds its tolerance."""
    from ..routes.check import run_check, sample_scenarios

    rig = load_rig(args)
    report = run_check(rig, sample_scenarios(rig, args.samples, args.seed), seed=args.seed)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(f"gimbalpin check: {report.samples} random states (seed {report.seed}), routes "
              f"{', '.join(report.routes)} and finite differences")
        print(report.format_table())
        print("all differences within tolerance" if report.passed
              else "SOME DIFFERENCES EXCEED THEIR TOLERANCE")
    return 0 if report.passed else 1
