"""``gimbalpin track LOG|STATES.csv --target X Y Z``: hold a target in view along a flight.

Gimbal commands at a command rate and an ideal gimbal following them two ways (angles only;
angles plus feed-forward rates), the target's pixel error of each (:mod:`gimbalpin.flight.track`).
The target is in W (``--target``) or on the Earth (``--target-geo LAT LON ALT``), placed in W
about W's origin: ``--origin``, else the flight's own (:mod:`gimbalpin.cli.geo`); where an
origin is known the per-sample CSV and the JSON carry the target's and the camera's geodetic
positions too.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .common import (
    FMT,
    FRAMES_HELP,
    add_rig_inputs,
    add_rig_options,
    load_rig,
    number,
    outputs_for,
    positive,
    read_log,
    whole,
)
from .flight import add_source_options, source_options
from .geo import add_origin_options, add_target_geo
from .track_live import add_live_options, run_live_track
from .uncertainty import add_log_errors_option, add_uncertainty_options, errors_for

__all__ = ["add_mavlink_ids", "mavlink_ids", "register", "run"]


def add_mavlink_ids(p: argparse.ArgumentParser) -> None:
    """Who sends the gimbal commands and to whom: ``--mavlink-out``'s log and a live stream's."""
    g = p.add_argument_group(
        "MAVLink ids (the commands of --mavlink-out and of a live stream)",
        "the sender is the gimbal-pointing computer: its HEARTBEAT says MAV_TYPE_ONBOARD_"
        "CONTROLLER, MAV_AUTOPILOT_INVALID; the target is the gimbal manager (the autopilot)")
    g.add_argument("--sysid", type=whole(1, 255, "a MAVLink system id"), default=None,
                   metavar="N", help="the sender's system id (default: 1 in --mavlink-out, "
                                     "the vehicle's; 255 on a live link, a ground station)")
    g.add_argument("--compid", type=whole(1, 255, "a MAVLink component id"), default=None,
                   metavar="N", help="the sender's component id (default: 191, "
                                     "MAV_COMP_ID_ONBOARD_COMPUTER, in --mavlink-out; 190 on a "
                                     "live link)")
    g.add_argument("--target-sysid", type=whole(0, 255, "a MAVLink system id"), default=None,
                   metavar="N", help="the gimbal manager's system id (default: 1 in "
                                     "--mavlink-out; on a live link the vehicle read; 0: every "
                                     "system)")
    g.add_argument("--target-compid", type=whole(0, 255, "a MAVLink component id"),
                   default=None, metavar="N",
                   help="the gimbal manager's component id (default 1, MAV_COMP_ID_AUTOPILOT1, "
                        "in --mavlink-out; on a live link the one that sends the attitude; 0: "
                        "every component)")


#: --mavlink-out's ids where the options leave them out: an onboard computer to the autopilot.
_FILE_IDS = {"sysid": 1, "compid": 191, "target_sysid": 1, "target_compid": 1}


def mavlink_ids(args: argparse.Namespace) -> dict[str, int]:
    """:func:`gimbalpin.flight.mavlink_command.write_tlog`'s ids from the options."""
    ids = {k: getattr(args, k) if getattr(args, k) is not None else v
           for k, v in _FILE_IDS.items()}
    return {"source_system": ids["sysid"], "source_component": ids["compid"],
            "target_system": ids["target_sysid"], "target_component": ids["target_compid"]}


def register(sub: Any) -> None:
    """Add the ``track`` command."""
    p = sub.add_parser(
        "track", help="aim at a target along a real flight: commands, and the pixel error of "
        "angles-only vs feed-forward tracking",
        description="Along a flight log (PX4 .ulg, ArduPilot .bin/.log, MAVLink .tlog, ROS 2 bag, "
        "by content; "
        "resampled, NED/FRD converted) or a states CSV "
        "(its gimbal columns ignored), aim the gimbal at a world target (optionally moving) "
        "at a command rate, and simulate an ideal gimbal following the commands in the rig's "
        "mode: (a) angles only, held between commands; (b) angles plus the feed-forward rates, "
        "integrated between commands. Reports the target's distance from the principal point "
        "[px] for both; samples out of reach (clamped to the limits), singular, behind the "
        "camera or outside the image are counted apart, never averaged in. With a MAVLink "
        "link for the flight (udpin:HOST:PORT, tcp:HOST:PORT, /dev/ttyX): live, the commands "
        "sent to the vehicle until Ctrl-C (the options 'live MAVLink' below).",
        epilog=FRAMES_HELP + "\n\nJSON (--json): {\"samples\": n, \"commands\": k, "
        "\"pixel_error\": {\"angles_only\": {\"median\", \"p95\", \"max\"}, \"feedforward\": "
        "{...}}, \"excluded\": {...}, \"pixel_error_ideal\": {...}, \"saturation\": "
        "{strategy: {axis: {\"rate_limited_s\", \"acceleration_limited_s\"}}}, "
        "\"geodetic\": {\"origin\", \"target_start\", \"target_end\", \"camera_start\", "
        "\"camera_end\"} (each {\"lat\", \"lon\", \"height\", \"datum\"}; null: W's origin "
        "unknown), \"uncertainty\": {...} (with input errors: --uncertainty, "
        "--uncertainty-from-log; else null), ...} in px and s. The CSV's geodetic columns "
        "(target_latitude, "
        "target_longitude, target_altitude_amsl|_ellipsoid, camera_...) where an origin is "
        "known. With a [gimbal.dynamics] section in the rig config (the bundled rig has one), "
        "pixel_error is the limited gimbal's (its rate, acceleration limits, response and "
        "latency), pixel_error_ideal the ideal gimbal's; the commands are the same.",
        formatter_class=FMT,
    )
    p.add_argument("flight", metavar="LOG|STATES.csv|LINK", help="a PX4 ULog, an ArduPilot "
                   "DataFlash log, a MAVLink .tlog, a ROS 2 bag or a states CSV: the content "
                   "decides; or a "
                   "live MAVLink link (udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
                   "/dev/ttyX): the vehicle's state read from it and the gimbal commanded "
                   "until Ctrl-C")
    aimed = p.add_mutually_exclusive_group(required=True)
    aimed.add_argument("--target", type=number("m"), nargs=3, metavar=("X", "Y", "Z"),
                       help="the target W_p_t [m] at the flight's start (W: z up; a log's x "
                            "east, y north of its origin)")
    add_target_geo(aimed, " (the flight's own origin, or --origin; a live link's: the "
                          "vehicle's origin) at the flight's start")
    p.add_argument("--target-velocity", type=number("m/s"), nargs=3, metavar=("VX", "VY", "VZ"),
                   help="its constant velocity in W [m/s] (default: static)")
    p.add_argument("--command-rate", type=positive("Hz"), default=10.0, metavar="HZ",
                   help="gimbal commands per second (default 10)")
    p.add_argument("--rate", type=positive("Hz", high=float("inf")), default=50.0, metavar="HZ",
                   help="a log's resampling rate [Hz] (default 50; a CSV keeps its samples)")
    p.add_argument("--allow-invalid", action="store_true",
                   help="track along samples a log's validity flags mark invalid (as replay "
                        "--allow-invalid) instead of refusing the log")
    add_rig_options(p)
    p.add_argument("--out", metavar="OUT.csv", help="the per-sample CSV (required for a "
                   "flight file)")
    p.add_argument("--mavlink-out", metavar="CMDS.tlog",
                   help="the commands as GIMBAL_MANAGER_SET_ATTITUDE messages in a telemetry "
                        "log, with a HEARTBEAT every second, stamped with Unix time (the log's "
                        "own from its GPS time where it has one, else the file's modification "
                        "time taken as the flight's end; MAVLink 2; needs gimbalpin[mavlink])")
    p.add_argument("--earth-frame", action="store_true",
                   help="MAVLink yaw relative to north instead of the vehicle's heading")
    p.add_argument("--plot", metavar="OUT.png", help="the pixel-error figure (needs matplotlib)")
    p.add_argument("--html", metavar="OUT.html",
                   help="the flight, the camera frustum and the target as a meshcat animation")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_origin_options(p, "the flight's own (its EKF origin, home or first\nfix; a live "
                          "link's: the vehicle's origin once read)")
    add_mavlink_ids(p)
    add_source_options(p)
    add_live_options(p)
    add_uncertainty_options(p, monte_carlo=False)
    add_log_errors_option(p, "each command's target pixel covariance (at the commanded state) "
                             "and aim angles' std (command_pixel_..._std, command_gimbal_..._std "
                             "in the CSV)")
    p.set_defaults(func=run)


def _read(args: argparse.Namespace) -> Any:
    """The flight, its format by content (a CSV's gimbal columns are ignored: computed)."""
    return read_log(args.flight, rate=args.rate, allow_invalid=args.allow_invalid,
                    require_gimbal=False, **source_options(args))


def _plan(args: argparse.Namespace) -> Any:
    """Every output checked, and every optional package imported, before anything is computed."""
    from ..optional import require

    out = outputs_for(args)  # the flight and the rig's files are inputs: never overwritten
    out.check(args.out, "the per-sample CSV (--out)")
    if args.plot:
        from ..plotting import plot_format

        plot_format(args.plot)  # matplotlib installed, the format known
        out.check(args.plot, "the plot (--plot)")
    if args.mavlink_out:
        require("pymavlink", "--mavlink-out")
        out.check(args.mavlink_out, "the telemetry log (--mavlink-out)")
    if args.html:
        out.check(args.html, "the animation (--html)")
    return out


def _targets_inputs(series: Any, args: argparse.Namespace) -> tuple[dict, dict]:
    """The inputs the per-sample CSV's rows come from (its gimbal columns are ignored)."""
    from ..flight.series import state_columns

    inputs = {c: v for c, v in state_columns(series).items() if not c.startswith("gimbal_")}
    velocity = [0.0, 0.0, 0.0] if args.target_velocity is None else args.target_velocity
    return inputs, {_option(args): args.target, "--target-velocity": velocity}


def _option(args: argparse.Namespace) -> str:
    """The option that gave the target."""
    return "--target" if getattr(args, "target_geo", None) is None else "--target-geo"


def _place(series: Any, args: argparse.Namespace) -> Any:
    """W's origin (or None), and ``args.target`` in W: ``--target-geo`` placed about it."""
    from .geo import resolve_origin, series_origin, target_from_geo

    origin = resolve_origin(args, series_origin(series), "the flight's own")
    if args.target_geo is not None:
        args.target = target_from_geo(args.target_geo, origin).tolist()
    return origin


def _geodetic(result: Any, origin: Any) -> dict[str, Any] | None:
    """The summary's ``geodetic`` (None without an origin).

    W's origin, and the target's and the camera's at the start and the end
    (:func:`gimbalpin.cli.geo.geodetic_dict`).
    """
    if origin is None:
        return None
    from ..flight.track_csv import camera_positions
    from .geo import geodetic_dict

    cam = camera_positions(result)
    return {"origin": {"lat": origin.lat, "lon": origin.lon, "height": origin.height,
                       "datum": origin.datum},
            "target_start": geodetic_dict(result.target_w[0], origin),
            "target_end": geodetic_dict(result.target_w[-1], origin),
            "camera_start": geodetic_dict(cam[0], origin),
            "camera_end": geodetic_dict(cam[-1], origin)}


def _guard_targets(series: Any, args: argparse.Namespace) -> None:
    """The moving target W_p_t(0) + W_v_t t finite at every sample, before any is aimed at.

    A time of 1e300 s at 1e9 m/s is named (the row and its column ``t``), not reported as
    ``point.position[k]``.
    """
    from ..checks.results import ensure_finite_rows

    inputs, constants = _targets_inputs(series, args)
    with np.errstate(over="ignore", invalid="ignore"):
        targets = (np.asarray(args.target) + np.asarray(series.t, dtype=float)[:, None]
                   * np.asarray(constants["--target-velocity"]))
    ensure_finite_rows({f"target_{c}": targets[:, i] for i, c in enumerate("xyz")}, inputs,
                       series.row_label, constants=constants)


def _guard_rows(result: Any, series: Any, args: argparse.Namespace, unc: Any = None) -> None:
    """The per-sample CSV's output guard, as every other writer's (:mod:`gimbalpin.checks.results`).

    Every number cell of ``write_track_csv`` must be finite, except the pixel (u, v and its
    error) of a sample whose target is behind the camera, an empty cell by design: a sample's
    time of 1e300 s with a target moving at 1e9 m/s is named (``STATES.csv line 7, column
    't'``), never written as an empty cell.
    """
    from ..checks.results import ensure_finite_rows
    from ..flight.track import simulation_columns

    of = result.command_of_sample
    cols: dict[str, Any] = {f"target_{c}": result.target_w[:, i] for i, c in enumerate("xyz")}
    for key in ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate"):
        cols[f"command_{key}"] = getattr(result.commands, key)[of]
    sims, undefined = simulation_columns(result)  # the ideal and the limited gimbal's
    cols.update(sims)
    if unc is not None:  # the commands' uncertainties: NaN off the command rows, or not computed
        more, none = unc.columns(len(series.t))
        cols.update(more)
        undefined = {**undefined, **none}
    inputs, constants = _targets_inputs(series, args)
    ensure_finite_rows(cols, inputs, series.row_label, undefined=undefined, constants=constants)


def _write_tlog(out: Any, args: argparse.Namespace, result: Any, series: Any) -> str:
    """Write ``--mavlink-out`` (commands and heartbeats at Unix times); what was written."""
    from datetime import UTC, datetime

    from ..flight.mavlink_command import heartbeat_times, write_tlog
    from ..flight.wall_clock import wall_clock

    cmds = result.mavlink_commands("earth" if args.earth_frame else "vehicle")
    clock = wall_clock(args.flight, series, args.format, args.system)
    unix = clock.unix(result.commands.t + series.t0)
    ids = mavlink_ids(args)
    out.write_with(args.mavlink_out, lambda tmp: write_tlog(tmp, cmds, unix, **ids),
                   "the telemetry log (--mavlink-out)")
    start = datetime.fromtimestamp(float(unix[0]), UTC).isoformat(timespec="seconds")
    return (f"{args.mavlink_out}: {len(cmds)} GIMBAL_MANAGER_SET_ATTITUDE commands and "
            f"{len(heartbeat_times(unix))} HEARTBEATs from {ids['source_system']}/"
            f"{ids['source_component']} to {ids['target_system']}/{ids['target_component']}, "
            f"from {start} ({clock.how})")


def run(args: argparse.Namespace) -> int:
    """Run ``track``: every output written together, or none."""
    from ..checks.results import ensure_finite
    from ..errors import InvalidInputError
    from ..flight.live import is_connection
    from ..flight.track import track_flight, write_track_csv

    if is_connection(args.flight):
        if args.uncertainty or args.uncertainty_from_log:
            raise InvalidInputError("--uncertainty", "a flight file (not a live link)", "a link")
        return run_live_track(args)
    if args.out is None:
        raise InvalidInputError("--out", "the per-sample CSV (--out OUT.csv) for a flight file")
    out = _plan(args)
    rig = load_rig(args)
    add_rig_inputs(out, rig)
    series = _read(args)
    origin = _place(series, args)
    _guard_targets(series, args)
    errors = errors_for(args, None, series)  # (a malformed file refused before the track)
    result = track_flight(rig, series, args.target, args.target_velocity, args.command_rate)
    unc = None
    if errors is not None:
        from ..flight.uncertain_track import track_uncertainty

        unc = track_uncertainty(rig, result, errors)
    summary = result.summary()
    summary["uncertainty"] = None if unc is None else unc.summary()
    invalid = getattr(series, "invalid", None)
    summary["log_invalid_samples"] = 0 if invalid is None else int(np.sum(invalid))
    ensure_finite(summary, {_option(args): args.target,
                            "--target-velocity": args.target_velocity}, "the tracking summary")
    _guard_rows(result, series, args, unc)
    summary["geodetic"] = _geodetic(result, origin)
    written = [args.out]
    with out:
        out.write_with(args.out, lambda tmp: write_track_csv(tmp, result, origin, unc),
                       "the per-sample CSV (--out)")
        if args.mavlink_out:
            written.append(_write_tlog(out, args, result, series))
        if args.plot:
            from ..flight.track_plot import plot_tracking

            title = (f"{Path(args.flight).name}: target {list(args.target)} m, rig "
                     f"{rig.settings.stabilizer_mode} mode")
            out.write_with(args.plot, lambda tmp: plot_tracking(result, tmp, title, unc),
                           "the plot (--plot)")
            written.append(args.plot)
        if args.html:
            from ..viz.track_view import write_track_html

            out.write_with(args.html, lambda tmp: write_track_html(rig, result, tmp),
                           "the animation (--html)")
            written.append(f"{args.html} (self-contained)")
    say = (lambda m: print(m, file=sys.stderr)) if args.json else print
    for line in written:
        say(f"wrote {line}")
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{summary['samples']} samples over {series.t[-1]:.2f} s, {summary['commands']} "
          f"commands at {args.command_rate:g} Hz")
    if summary["geodetic"] is not None:
        from .geo import geodetic_line

        print(geodetic_line("the target at the start", summary["geodetic"]["target_start"]))
    if summary["log_invalid_samples"]:
        print(f"  {summary['log_invalid_samples']} samples use positions the log marks invalid "
              "(--allow-invalid)")
    _print_errors(summary)
    for line in unc.lines() if unc is not None else []:
        print(line)
    return 0


def _print_errors(summary: dict[str, Any]) -> None:
    """The pixel-error lines: the limited gimbal's (with its saturation) and the ideal one's.

    Then the plan through the nadir and the fastest command's joint rates.
    """
    _print_errors_of(summary)
    n = summary["nadir"]
    plans = ", ".join(f"{p} ({n['planned_commands'][p]} commands)" for p in n["plans"])
    print(f"  through the nadir: {plans or 'no plan'}; fastest joint rates "
          + ", ".join(f"{r.removeprefix('gimbal_')} {x:.3g}" for r, x in
                      n["max_joint_rate"].items())
          + f" rad/s; {n['commands_beyond_rate_limits']} commands beyond the rate limits")


def _print_errors_of(summary: dict[str, Any]) -> None:
    limited = summary["gimbal"] == "limited"
    names = (("angles_only", "angles only "), ("feedforward", "feed-forward"))
    gimbals = [("", "pixel_error", "excluded")]
    if limited:
        gimbals = [("  limited gimbal (the rig config's [gimbal.dynamics]):", "pixel_error",
                    "excluded"), ("  ideal gimbal:", "pixel_error_ideal", "excluded_ideal")]
    for head, err_key, ex_key in gimbals:
        if head:
            print(head)
        for name, label in names:
            s, ex = summary[err_key][name], summary[ex_key][name]
            shown = ("no sample in view" if s is None else
                     f"median {s['median']:.3f} px, p95 {s['p95']:.3f} px, max {s['max']:.3f} px")
            left = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in ex.items() if v)
            print(f"{'    ' if head else '  '}{label}: {shown}"
                  + (f" (excluded: {left})" if left else ""))
            if limited and err_key == "pixel_error":
                print("      saturated: " + "; ".join(
                    f"{r.removeprefix('gimbal_')} rate-limited {a['rate_limited_s']:.2f} s, "
                    f"acceleration-limited {a['acceleration_limited_s']:.2f} s"
                    for r, a in summary["saturation"][name].items()))
