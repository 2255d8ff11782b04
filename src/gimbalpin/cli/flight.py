"""What ``replay`` and ``series`` share: evaluate a flight series and write its results."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

__all__ = ["finish_series"]


def finish_series(rig: Any, series: Any, args: argparse.Namespace) -> int:
    """Evaluate ``series`` for ``args.point``, write ``args.out`` (and ``args.plot``)."""
    from ..flight.plots import plot_track
    from ..flight.replay import evaluate_series, write_results_csv

    intr = rig.intrinsics
    results = evaluate_series(rig, series, args.point, intr, progress=sys.stderr.isatty())
    path = write_results_csv(args.out, series, results)
    shown = int(np.sum(~results["image_outside_image"].astype(bool)))
    print(f"wrote {path}: {len(series.t)} samples over {series.t[-1]:.1f} s; the point is in "
          f"the image in {shown} of them")
    if args.plot:
        print(f"wrote {plot_track(series, results, intr, args.plot)}")
    return 0
