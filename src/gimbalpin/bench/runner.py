"""The benchmark suite: every figure a ratio against a baseline measured in the same run.

Run ``gimbalpin bench [--quick] [--json OUT.json] [--plot OUT.png]`` (or
``python benchmarks/run.py``). The cases are in :mod:`.cases` and :mod:`.peers`; this module
runs them and reports. Each case times the candidate and its baseline alternately,
``repeats`` times, and reports medians; the machine is described in the output. Cases:

(a) one state, the hot path (state in, stabilizer solved, camera twist, one point's velocity
    out: :class:`gimbalpin.Pipeline`) vs the raw Pinocchio calls it needs
    (``forwardKinematics(q, v)`` + ``updateFramePlacement`` + ``getFrameVelocity``, q and v
    given), on the bundled rig in every stabilizer mode and on the variants of
    :mod:`.rigs` (the general solve);
(b) one state, N points (:func:`gimbalpin.point_velocity`) vs copying the same bytes;
(c) N states (a trajectory): the batch path vs a Python loop of the hot path and vs raw
    Pinocchio per state, in every mode, and each mode against follow;
(d) peers, where installed (Drake, MuJoCo): their twist of the same chain; skipped otherwise;
(e) peak memory (tracemalloc) of (b) and (c), against the size of their inputs;
(f), (g) image motion (:mod:`.flow_cases`): the flow field of a 1920x1080 float32 depth image
    vs copying (H, W, 3) float32, and 10^6 points of one state vs copying them, per layout;
(h) the camera as a sensor (:mod:`.track_cases`): one aim vs one camera_motion, and ``track``
    per sample vs the batch path per sample.
(i) reading flights (:mod:`.read_cases`): each format's reader (``read_flight``) per MB of a
    shared real log against the library it reads with iterating over the same messages (pyulog,
    pymavlink's DFReader and mavutil, rosbags); a format not read yet, or whose sample is
    absent, is a skipped row saying so. ``--quick`` times one repeat of each.
(j) the lens (:func:`gimbalpin.motion.lens.project`): the pixels of 10^6 points in O through
    a plumb_bob, a rational and a fisheye lens vs an allocating copy of the (10^6, 3) points
    (and plumb_bob's numpy code beside its compiled pass).
(k) the footprint (:func:`gimbalpin.sensor.footprint.footprint`): one image's 100 border points
    met on an elevation model of a 1 arc-second tile's 3601 x 3601 nodes vs one ``locate`` of
    a pixel on the plane (issue 20's target: within 50x).
(l) first-order uncertainty (:mod:`.uncertainty_cases`): ``pixel_uncertainty`` and
    ``locate_uncertainty`` of one state vs the pixel and its rate alone and ``locate``
    (issue 21's target: within 5x);
(m) Monte Carlo: ``monte_carlo_pixel`` and ``monte_carlo_locate`` of 10^5 samples vs as many
    batch evaluations of the same states (issue 21's target: within 2x).

Every case also checks that the candidate agrees with the reference path; a disagreement or an
exception is an error (non-zero exit), timing never is. Where an issue set a target ratio (a
row's ``target``: the candidate within that many times its baseline), the report says whether
it was met (``ratio <= target``, a row's ``met``) and lists every target at its end, with its
threshold and the measured ratio. ``--quick`` takes fewer repeats and skips the sizes no
target is stated for, but runs each target at the N it is stated for (:data:`BATCH_STATES`
states in (c), 10^4 and 10^6 points in (b), 10^6 in (g) and (j), a 1920x1080 image in (f),
a 3601 x 3601 model in (k), 10^5 samples in (m)), so that its verdicts are those of a full
run, only noisier.

``gimbalpin bench`` and ``python -m gimbalpin.bench`` (and ``benchmarks/run.py``) share one
definition of the options (:func:`add_arguments`) and one :func:`run`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["BATCH_STATES", "DESCRIPTION", "add_arguments", "add_verdicts", "format_report",
           "format_targets", "main", "plot", "run", "run_suite"]

#: N of case (c), quick or not: the batch path's targets are stated for 10^5 states.
BATCH_STATES = 100_000

#: What the suite does (the help of both entry points).
DESCRIPTION = (
    "Time the single-state pipeline, many points per state and the batch path over states, "
    "each against a baseline measured in the same run (raw Pinocchio calls, a memory copy, a "
    "Python loop), with medians over repeats; print a table that says, for each target, met "
    "or missed (the ratio within the target's threshold or not), and write JSON and a log-log "
    "plot if asked. Fails only if a path disagrees with its reference, never on timing.")


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The suite's options, once, for ``gimbalpin bench`` and ``python -m gimbalpin.bench``."""
    p.add_argument("--quick", action="store_true",
                   help="fewer repeats and sizes (for CI), each target still at its own N")
    p.add_argument("--json", metavar="OUT.json", help="write the report as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="write a log-log plot (needs matplotlib)")
    p.add_argument("--compare", metavar="RECORDED.json",
                   help="print each ratio beside the one recorded in this earlier report")
    return p


def run_suite(quick: bool = False, rig: Rig | None = None) -> dict[str, Any]:
    """Run the suite; returns the report (see the module docstring).

    Args:
        quick: a few seconds in all (smaller N, fewer repeats), for CI.
        rig: the rig (default: the bundled one).

    Raises:
        BenchError: a benchmarked path disagreed with its reference.
    """
    from ..motion.engine import Rig
    from ..routes.sampling import sample_scenarios
    from .cases import case_batch, case_footprint, case_lens, case_points, case_single
    from .flow_cases import case_flow
    from .peers import case_peers
    from .read_cases import case_read
    from .timing import machine
    from .track_cases import case_track
    from .uncertainty_cases import case_uncertainty

    rig = Rig.default() if rig is None else rig
    repeats = 3 if quick else 7
    scen = sample_scenarios(rig, 500, seed=0)
    results = case_single(repeats, 500 if quick else 4000)
    sizes = [1_000, 100_000] if quick else [1_000, 10_000, 100_000, 1_000_000, 10_000_000]
    results += case_points(rig, scen, sizes, repeats)  # 10^4 (its target) in either
    results += case_batch(BATCH_STATES, repeats)
    batch_us = next(r["candidate_us_per_state"] for r in results
                    if r.get("key") == "c-raw-follow")
    results += case_peers(rig, repeats, batch_us)
    results += case_track(repeats, quick)  # (h) the camera as a sensor: aim, track
    results += case_flow(rig, repeats)  # (f), (g): issue 13's flow field and points
    results += case_read(1 if quick else 5)  # (i) reading flights: per MB vs the library
    results += case_lens(repeats)  # (j) the lens: 10^6 points (issue 19's target), quick or not
    results += case_footprint(repeats)  # (k) a footprint on a 3601^2 model (issue 20's target)
    results += case_uncertainty(repeats, quick)  # (l), (m): issue 21's uncertainty, 10^5 samples
    return {"machine": machine(), "quick": quick, "repeats": repeats,
            "results": add_verdicts(results)}


def add_verdicts(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mark each row that has a target: ``met`` = ratio <= target (in place; returns them)."""
    for r in results:
        if "target" in r and "ratio" in r:
            r["met"] = bool(r["ratio"] <= r["target"])
    return results


def format_targets(report: dict[str, Any]) -> str:
    """Every target of the report: met or missed, its threshold and the measured ratio."""
    rows = [r for r in report["results"] if "target" in r and "ratio" in r]
    missed = [r for r in rows if not r.get("met", r["ratio"] <= r["target"])]
    lines = [f"targets: {len(rows) - len(missed)} met, {len(missed)} missed"
             + (" (quick run: fewer repeats, noisier)" if report.get("quick") else "")]
    for r in rows:
        met = r not in missed
        lines.append(f"  {'met   ' if met else 'MISSED'} ({r['case']}) {r['what']}: "
                     f"{r['ratio']:.3g}x, target <= {r['target']:g}x")
    return "\n".join(lines)


def format_report(report: dict[str, Any], recorded: dict[str, Any] | None = None) -> str:
    """A table; with ``recorded`` (an earlier report), each ratio beside its recorded value."""
    old = {}
    if recorded:
        old = {r.get("key", r["what"]): r.get("ratio") for r in recorded.get("results", [])}
    lines = [f"machine: {report['machine'].get('cpu', report['machine']['processor'])}, "
             f"{report['machine']['cpus']} cpus, Python {report['machine']['python']}, numpy "
             f"{report['machine']['numpy']}, pinocchio {report['machine']['pinocchio']}; "
             f"medians of {report['repeats']} repeats",
             f"{'case':<4} {'what':<66} {'candidate':>12} {'baseline':>12} {'ratio':>7} "
             f"{'target':>7} {'':<6}" + (f" {'recorded':>9}" if recorded else "")]
    for r in report["results"]:
        if r["case"] == "b" and "peak_bytes" in r:
            lines.append(f"{'e':<4} {'peak memory of ' + r['what'].split(' vs')[0][11:]:<66} "
                         f"{r['peak_bytes'] / 1e6:>9.1f} MB {'':>12} "
                         f"{r['peak_over_input']:>6.2f}x input")
        if r.get("skipped"):
            lines.append(f"{r['case']:<4} {r['what']}")
            continue
        if "peak_bytes" in r and "ratio" not in r:
            lines.append(f"{r['case']:<4} {r['what']:<66} {r['peak_bytes'] / 1e6:>9.1f} MB "
                         f"{'':>12} {r['peak_over_input']:>6.2f}x input")
            continue
        if "candidate_ms_per_mb" in r:
            cand = f"{r['candidate_ms_per_mb']:.1f} ms/MB"
            base = f"{r['baseline_ms_per_mb']:.1f} ms/MB"
        elif "candidate_us" in r:
            cand, base = f"{r['candidate_us']:.2f} us", f"{r['baseline_us']:.2f} us"
        elif "candidate_ns_per_point" in r:
            cand = f"{r['candidate_ns_per_point']:.2f} ns/pt"
            base = f"{r['baseline_ns_per_point']:.2f} ns/pt"
        else:
            cand = f"{r['candidate_us_per_state']:.3f} us/st"
            base = f"{r['baseline_us_per_state']:.3f} us/st"
        target = f"<={r['target']:g}" if "target" in r else ""
        verdict = ("" if "target" not in r else
                   "met" if r.get("met", r["ratio"] <= r["target"]) else "MISSED")
        line = (f"{r['case']:<4} {r['what']:<66} {cand:>12} {base:>12} {r['ratio']:>7.2f} "
                f"{target:>7} {verdict:<6}")
        if recorded:
            prev = old.get(r.get("key", r["what"]))
            line += f" {prev:>9.2f}" if prev is not None else f" {'-':>9}"
        lines.append(line)
    return "\n".join([*lines, format_targets(report)])


def plot(report: dict[str, Any], path: str) -> str:
    """A log-log plot of time per call against N for (b) and (c) (needs matplotlib)."""
    from ..plotting import plot_format, pyplot, save

    fmt = plot_format(path)
    plt = pyplot("the benchmark plot")

    pts = [r for r in report["results"] if r["case"] == "b" and r["key"] == f"b-{r['n']}"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    n = [r["n"] for r in pts]
    ax.loglog(n, [r["candidate_ns_per_point"] * r["n"] * 1e-3 for r in pts], "o-",
              label="point_velocity, N points [us per call]")
    ax.loglog(n, [r["baseline_ns_per_point"] * r["n"] * 1e-3 for r in pts], "s--",
              label="copying the same bytes [us]")
    for r in report["results"]:
        if r.get("key") == "c-loop-follow":
            ax.loglog([r["n"]], [r["candidate_us_per_state"] * r["n"]], "^",
                      label=f"batch path, {r['n']} states [us]")
            ax.loglog([r["n"]], [r["baseline_us_per_state"] * r["n"]], "v",
                      label="loop of the single-state pipeline [us]")
    ax.set_xlabel("N (points or states)")
    ax.set_ylabel("time per call [us]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path, dpi=110, fmt=fmt)
    return path


def run(a: argparse.Namespace) -> int:
    """Run the suite with the options of :func:`add_arguments`; returns the exit code (0)."""
    recorded = None
    if a.compare:  # read first: a missing or bad file fails before the runs
        from ..errors import InputFileError
        from ..io.reading import MAX_JSON_BYTES, read_input_text

        text = read_input_text(a.compare, "a bench report (JSON)", MAX_JSON_BYTES)
        try:
            recorded = json.loads(text)
        except (ValueError, RecursionError) as exc:
            raise InputFileError(a.compare, f"not a bench report (invalid JSON: {exc})") from None
        if not isinstance(recorded, dict):
            raise InputFileError(a.compare, "not a bench report (a JSON object is expected)")
    from ..io.writing import OutputFiles

    out = OutputFiles(inputs=[(a.compare, "the recorded report (--compare)")] if a.compare
                      else [])  # checked before the runs; written together after them
    if a.json:
        out.check(a.json, "the report (--json)")
    if a.plot:
        from ..plotting import plot_format

        plot_format(a.plot)
        out.check(a.plot, "the plot (--plot)")
    report = run_suite(quick=a.quick)
    print(format_report(report, recorded))
    with out:
        if a.json:
            out.write_text(a.json, json.dumps(report, indent=2), "the report (--json)")
        if a.plot:
            out.write_with(a.plot, lambda tmp: plot(report, str(tmp)), "the plot (--plot)")
    for path in (a.json, a.plot):
        if path:
            print(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None, prog: str = "python -m gimbalpin.bench") -> int:
    """``python -m gimbalpin.bench`` and ``benchmarks/run.py``: the options of ``gimbalpin bench``.

    Returns the exit code: 0, or 2 with one line on stderr for bad input (as the CLI).
    """
    from ..errors import GimbalpinError

    parser = add_arguments(argparse.ArgumentParser(prog=prog, description=DESCRIPTION))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        return run(args)
    except GimbalpinError as exc:
        print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
