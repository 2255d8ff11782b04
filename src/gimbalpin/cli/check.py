"""``gimbalpin check``: every path and route compared, in every stabilizer mode."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..budgets import MAX_CHECK_SAMPLES
from ..conventions import STABILIZER_MODES
from .common import FMT, FRAMES_HELP, add_rig_options, count, load_rig, seed

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``check`` command."""
    p = sub.add_parser(
        "check", help="compare every path (Pinocchio, batch, hot path) and route (closed form, "
                      "adjoint, finite differences), in every stabilizer mode",
        description="Draw random states (distribution: gimbalpin.routes.sampling."
        "sample_scenarios; in lock mode each state holds its own heading) and report, per "
        "quantity, the worst difference between the paths (pinocchio: the reference path; "
        "batch: the vectorised path; hotpath: the single-state Pipeline) and the independent "
        "routes (the note's closed form where it applies, the slides' adjoint composition), and "
        "of each against 5-point central finite differences along the exact motion. By default "
        "the rig's own stabilizer mode is checked first, then the others (a mode the rig cannot "
        "fly is reported as skipped). Exit code 1 if any difference exceeds its tolerance "
        "(routes 1e-12, finite differences 1e-7, scaled by max(1, |x|)).",
        epilog=FRAMES_HELP, formatter_class=FMT,
    )
    p.add_argument("--samples", type=count(MAX_CHECK_SAMPLES, "samples"), default=1000,
                   metavar="N", help=f"number of random states per mode (default 1000, at most "
                                     f"{MAX_CHECK_SAMPLES})")
    p.add_argument("--seed", type=seed, default=0, metavar="S",
                   help="random seed, an integer >= 0 (default 0)")
    p.add_argument("--mode", choices=STABILIZER_MODES, default=None,
                   help="check this stabilizer mode only (default: every mode)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_rig_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``check``; exit code 1 when a difference exceeds its tolerance."""
    from ..errors import RigError
    from ..routes.check import run_check, sample_scenarios

    rig = load_rig(args)
    own = rig.settings.stabilizer_mode
    modes = [args.mode] if args.mode else [own] + [m for m in STABILIZER_MODES if m != own]
    reports, skipped = [], {}
    for mode in modes:
        try:
            r = rig if mode == own else rig.with_settings(stabilizer_mode=mode)
            scenarios = sample_scenarios(r, args.samples, args.seed)
        except RigError as exc:  # e.g. lock mode on a rig whose yaw joint is not on S
            skipped[mode] = str(exc)
            continue
        reports.append(run_check(r, scenarios, seed=args.seed))
    if not reports:
        raise RigError("no stabilizer mode can be checked on this rig: "
                       + "; ".join(f"{m}: {why}" for m, why in skipped.items()))
    passed = all(rep.passed for rep in reports) and bool(reports)
    if args.json:
        first, *others = [rep.to_dict() for rep in reports]
        # the first mode's report at the top level (as before modes were checked), the others
        # beside it; "passed" is true only when every checked mode passed
        print(json.dumps({**first, "passed": passed, "other_modes": others,
                          "skipped_modes": skipped}, indent=2))
    else:
        for rep in reports:
            print(f"gimbalpin check, {rep.mode} mode: {rep.samples} random states (seed "
                  f"{rep.seed}), paths and routes {', '.join(rep.routes)} and finite differences")
            print(rep.format_table())
            print()
        for mode, why in skipped.items():
            print(f"{mode} mode skipped: {why}")
        print("all differences within tolerance, in every mode checked" if passed
              else "SOME DIFFERENCES EXCEED THEIR TOLERANCE")
    return 0 if passed else 1
