"""What ``replay`` and ``series`` share: plan the outputs, evaluate a series, write it all."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

__all__ = ["finish_series", "plan_outputs"]


def plan_outputs(args: argparse.Namespace, rig: Any = None) -> Any:
    """The command's outputs, checked before the inputs are read and anything is computed.

    ``--out`` must be writable, and so must ``--plot`` (with matplotlib installed and the
    format known), so that a bad plot path never leaves a CSV behind; neither may be one of
    the command's inputs (the log, the states CSV, the rig's config or URDF).

    Returns:
        The :class:`~gimbalpin.io.writing.OutputFiles` to write them with.
    """
    from .common import outputs_for

    out = outputs_for(args, rig)
    out.check(args.out, "the results CSV (--out)")
    if args.plot:
        from ..plotting import plot_format

        plot_format(args.plot)  # matplotlib installed, the format known
        out.check(args.plot, "the plot (--plot)")
    return out


def finish_series(rig: Any, series: Any, args: argparse.Namespace, out: Any = None) -> int:
    """Evaluate ``series`` for ``args.point``, write ``args.out`` (and ``args.plot``) together."""
    from ..flight.plots import plot_track
    from ..flight.replay import evaluate_series
    from ..flight.series import results_csv_text

    out = plan_outputs(args) if out is None else out
    intr = rig.intrinsics
    results = evaluate_series(rig, series, args.point, intr, progress=sys.stderr.isatty())
    text = results_csv_text(series, results, {"--point": args.point})  # the output guard
    with out:
        out.write_text(args.out, text, "the results CSV (--out)")
        if args.plot:
            out.write_with(args.plot, lambda tmp: plot_track(series, results, intr, tmp),
                           "the plot (--plot)")
    shown = int(np.sum(~results["image_outside_image"].astype(bool)))
    print(f"wrote {args.out}: {len(series.t)} samples over {series.t[-1]:.1f} s; the point is "
          f"in the image in {shown} of them")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
