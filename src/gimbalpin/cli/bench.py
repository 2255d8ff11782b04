"""``gimbalpin bench``: the benchmark suite, ratios against baselines measured in the same run.

The options and the run are the suite's own (:func:`gimbalpin.bench.runner.add_arguments`,
:func:`gimbalpin.bench.runner.run`), shared with ``python -m gimbalpin.bench``.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import FMT

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``bench`` command."""
    from ..bench.runner import DESCRIPTION, add_arguments

    p = sub.add_parser(
        "bench", help="the benchmark suite (ratios against baselines measured in the same run)",
        description=DESCRIPTION, formatter_class=FMT,
    )
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``bench``."""
    from ..bench.runner import run as run_bench

    return run_bench(args)
