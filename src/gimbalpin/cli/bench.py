"""``gimbalpin bench``: the benchmark suite, ratios against baselines measured in the same run."""

from __future__ import annotations

import argparse
from typing import Any

from .common import FMT

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``bench`` command."""
    p = sub.add_parser(
        "bench", help="the benchmark suite (ratios against baselines measured in the same run)",
        description="Time the single-state pipeline, many points per state and the batch path "
        "over states, each against a baseline measured in the same run (raw Pinocchio calls, "
        "a memory copy, a Python loop), with medians over repeats; print a table, and write "
        "JSON and a log-log plot if asked. Fails only if a path disagrees with its reference.",
        formatter_class=FMT,
    )
    p.add_argument("--quick", action="store_true", help="a few seconds (smaller N), for CI")
    p.add_argument("--json", metavar="OUT.json", help="write the report as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="write a log-log plot (needs matplotlib)")
    p.add_argument("--compare", metavar="RECORDED.json",
                   help="print each ratio beside the one recorded in this earlier report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``bench``."""
    from ..bench.runner import main as bench_main

    argv = ["--quick"] if args.quick else []
    for flag in ("json", "plot", "compare"):
        value = getattr(args, flag)
        if value:
            argv += [f"--{flag}", value]
    return bench_main(argv)
