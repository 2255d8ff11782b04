"""``gimbalpin footprint STATE.json|FLIGHT --geojson OUT.geojson``: the ground the camera sees.

One footprint polygon (:mod:`gimbalpin.sensor.footprint`) for a state file, or per sample of a
flight (``--every S`` seconds, default 1) or per photo (``--at-triggers``: the log's camera
triggers; ``--times FILE``: a list of trigger times as ``geotag``'s), on the ground plane or an
elevation model (:mod:`gimbalpin.cli.geo`), with the flight path and the target, written as
GeoJSON and KML (:mod:`gimbalpin.flight.footprint_files`) through one output transaction (both
files or neither). A flight's samples are its states at those times (as ``geotag`` takes them:
:func:`gimbalpin.flight.geotag.states_at`); a sample without a footprint (its state the rig
refuses, its image seeing no ground within the range, its border leaving the model) is left out
with one warning; none left is an error.

With input errors (a state file's ``uncertainty`` block, ``--uncertainty FILE`` over it, and
for a flight log ``--uncertainty-from-log``: :mod:`gimbalpin.flight.uncertain_inputs`), each
footprint's four corner pixels are located with their covariance on the same ground and
written as their 95 % ellipses (:mod:`gimbalpin.flight.uncertain_footprint`), at most
:data:`~gimbalpin.flight.uncertain_footprint.MAX_ELLIPSES` in a run.
"""

from __future__ import annotations

import argparse
import warnings
from typing import Any

import numpy as np

from .common import FMT, FRAMES_HELP, add_rig_options, floats, load_rig, number, positive, whole
from .flight import add_source_options, source_options
from .geo import add_ground_options, add_origin_options, add_target_geo
from .uncertainty import add_log_errors_option, add_uncertainty_options, errors_for

__all__ = ["register", "run"]

#: Most footprints a command writes (a sample every 0.01 s of a 1-hour flight is 360 000).
MAX_FOOTPRINTS = 100_000


def register(sub: Any) -> None:
    """Add the ``footprint`` command."""
    from ..sensor.footprint import DEFAULT_MAX_RANGE, DEFAULT_PER_SIDE, MAX_PER_SIDE

    p = sub.add_parser(
        "footprint", help="the ground the camera sees: footprint polygons of a state or of a "
        "flight's samples or photos, as GeoJSON (and KML), with the flight path and target",
        description="The image's border (PER_SIDE pixels a side, on its outer edge, through "
        "the rig's lens) met with the ground (the plane z = H, or an elevation model: --dem), "
        "for a state file or for a flight's samples (--every S) or photos (--at-triggers, "
        "--times FILE): one polygon each (counter-clockwise, rays that meet no ground within "
        "--max-range clipped onto the arc at that range), with its time, the ground sample "
        "distance [m/px] at the image's centre and corners, and the flight path and target; "
        "as GeoJSON (RFC 7946: [lon, lat], WGS-84; QGIS, geojson.io) and KML (Google Earth). "
        "Positions on the Earth need W's origin: the flight's, the state file's or --origin.",
        epilog=FRAMES_HELP, formatter_class=FMT,
    )
    p.add_argument("flight", metavar="STATE.json|FLIGHT",
                   help="a state file (its point, if any, is the target), or a flight: a PX4 "
                        "ULog, an ArduPilot DataFlash log, a MAVLink .tlog, a ROS 2 bag or a "
                        "states CSV (the content decides)")
    p.add_argument("--geojson", metavar="OUT.geojson", required=True, help="the GeoJSON file")
    p.add_argument("--kml", metavar="OUT.kml", default=None, help="also a KML file")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--every", type=positive("s"), default=None, metavar="S",
                      help="a flight: a footprint every S seconds from its start (default 1)")
    when.add_argument("--at-triggers", action="store_true",
                      help="a flight: a footprint per photo, at its log's camera triggers (PX4 "
                           "camera_capture, ArduPilot CAM, else TRIG)")
    when.add_argument("--times", metavar="FILE", default=None,
                      help="a flight: a footprint at each time of FILE (one time [s] per line "
                           "on the log's clock, optionally followed by the image's name)")
    add_ground_options(p)
    p.add_argument("--max-range", type=positive("m"), default=DEFAULT_MAX_RANGE, metavar="M",
                   help="the farthest ground a border ray reaches [m]; rays that meet none "
                        f"within it are clipped onto the arc at M (default {DEFAULT_MAX_RANGE:g})")
    p.add_argument("--per-side", type=whole(1, MAX_PER_SIDE, "a number of border pixels"),
                   default=DEFAULT_PER_SIDE, metavar="N",
                   help=f"border pixels a side of the image (default {DEFAULT_PER_SIDE})")
    target = p.add_mutually_exclusive_group()
    target.add_argument("--target", type=number("m"), nargs=3, default=None,
                        metavar=("X", "Y", "Z"), help="a target in W [m], drawn as a point "
                        "(default: a state file's own point)")
    add_target_geo(target)
    add_rig_options(p)
    add_origin_options(p, "the flight's own (its EKF origin, home or first fix) or the state "
                          "file's origin")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--gimbal", type=floats(2), metavar="YAW,PITCH", default=None,
                   help="a log: fixed gimbal yaw, pitch [rad] relative to S (a log needs this "
                        "or --gimbal-from-log; a states CSV has its own)")
    g.add_argument("--gimbal-from-log", action="store_true",
                   help="a log: the gimbal from the attitude the log reports for it")
    p.add_argument("--rate", type=positive("Hz", high=float("inf")), default=50.0,
                   help="the rate a flight is read at [Hz] (default 50)")
    p.add_argument("--allow-invalid", action="store_true",
                   help="use samples a log's validity flags mark invalid")
    add_source_options(p)
    add_uncertainty_options(p, monte_carlo=False)
    add_log_errors_option(p, "each footprint's 95 %% corner ellipses (kind \"ellipse\" in the "
                             "files)")
    p.set_defaults(func=run)


_FLIGHT_ONLY = (("every", "--every"), ("at_triggers", "--at-triggers"), ("times", "--times"),
                ("gimbal", "--gimbal"), ("gimbal_from_log", "--gimbal-from-log"),
                ("uncertainty_from_log", "--uncertainty-from-log"))


def run(args: argparse.Namespace) -> int:
    """Run ``footprint``."""
    from .common import outputs_for
    from .view import _is_state_file

    rig = load_rig(args)
    from ..flight.sources import detect_format

    state_file = _is_state_file(args.flight)  # the input sniffed (a special file refused)
    kind = None if state_file else args.format or detect_format(args.flight)
    out = outputs_for(args, rig)
    out.add_input(args.dem, "the elevation model (--dem)")
    out.add_input(args.times, "the trigger times (--times)")
    out.check(args.geojson, "the GeoJSON file (--geojson)")  # before anything is read
    if args.kml is not None:
        out.check(args.kml, "the KML file (--kml)")
    if state_file:
        job = _state_job(rig, args)
    else:
        job = _flight_job(rig, args, kind)
    text = _texts(rig, args, job)
    with out:
        out.write_text(args.geojson, text[0], "the GeoJSON file (--geojson)")
        if args.kml is not None:
            out.write_text(args.kml, text[1], "the KML file (--kml)")
    _say(args, job)
    return 0


def _state_job(rig: Any, args: argparse.Namespace) -> dict[str, Any]:
    """What a state file gives: one state, its origin, its point as the target."""
    from ..errors import InvalidInputError
    from ..scenario import load_scenario
    from ..state import StateBatch
    from .geo import resolve_origin

    for dest, option in _FLIGHT_ONLY:
        if getattr(args, dest):
            raise InvalidInputError(option, "a flight (a state file has one state, its own "
                                    "gimbal)", "a state file")
    sc = load_scenario(args.flight, require_gimbal=True, require_point=False)
    origin = resolve_origin(args, sc.origin, "the state file's")
    return {"states": StateBatch.from_states([sc.state]), "origin": origin, "t": None,
            "log_time": None, "images": None, "path": None, "own_target": sc.p_i_w,
            "what": "the state", "errors": errors_for(args, sc.uncertainty)}


def _flight_job(rig: Any, args: argparse.Namespace, kind: str) -> dict[str, Any]:
    """What a flight gives: its states at the times asked for, its origin and its path."""
    from ..errors import InvalidInputError
    from ..flight.geotag import DEFAULT_NAME_PATTERN, image_names, states_at
    from .common import read_log
    from .geo import resolve_origin, series_origin

    if kind != "csv" and args.gimbal is None and not args.gimbal_from_log:
        raise InvalidInputError("--gimbal", "the gimbal's angles for a log: --gimbal YAW,PITCH "
                                "[rad] or --gimbal-from-log", "neither")
    triggers, names = None, None
    if args.times is not None:
        from ..flight.geotag_files import read_trigger_times

        triggers, names = read_trigger_times(args.times)
    elif args.at_triggers:
        from .geotag import _log_triggers

        triggers = _log_triggers(args.flight, kind)
    series = read_log(args.flight, rate=args.rate, gimbal=args.gimbal or (0.0, 0.0),
                      gimbal_from_log=args.gimbal_from_log, allow_invalid=args.allow_invalid,
                      **source_options(args, rig))
    origin = resolve_origin(args, series_origin(series), "the flight's")
    span = series.log_time[[0, -1]]
    if triggers is None:
        step = 1.0 if args.every is None else args.every
        n = int(np.floor((span[1] - span[0]) / step + 1e-9)) + 1
        if n > MAX_FOOTPRINTS:
            raise InvalidInputError("--every", f"at most {MAX_FOOTPRINTS} footprints over the "
                                    f"flight's {span[1] - span[0]:.3f} s", f"{step:g} s: {n}")
        log_time, images = span[0] + step * np.arange(n), None
    else:
        t = np.asarray(triggers.t, dtype=float)
        if names is None:
            names = image_names(DEFAULT_NAME_PATTERN, triggers.index, triggers.camera)
        keep = (np.asarray(triggers.result) != 0) & (t >= span[0]) & (t <= span[1])
        if (~keep).any():
            warnings.warn(f"{int((~keep).sum())} trigger(s) left out (outside the flight's "
                          f"{span[0]:.3f} to {span[1]:.3f} s, or failed captures), the first "
                          f"at {float(t[~keep][0]):.3f} s", _warning(), stacklevel=2)
        if not keep.any():
            raise InvalidInputError("--at-triggers" if args.at_triggers else "--times",
                                    "triggers within the flight", "none")
        log_time, images = t[keep], [names[i] for i in np.flatnonzero(keep)]
    if len(series.t) < 2:
        raise InvalidInputError("FLIGHT", "a flight of two samples or more", "one")
    return {"states": states_at(series, log_time), "origin": origin,
            "t": log_time - series.t0, "log_time": log_time, "images": images,
            "path": series.states.p_b_w, "own_target": None, "what": "sample(s)",
            "errors": errors_for(args, None, series, log_time)}


def _warning() -> type[Warning]:
    from ..errors import GimbalpinWarning

    return GimbalpinWarning


def _texts(rig: Any, args: argparse.Namespace, job: dict[str, Any]) -> tuple[str, str]:
    """(GeoJSON, KML) of the job's footprints (the samples without one warned)."""
    from ..errors import InvalidInputError
    from ..flight.footprint_files import footprint_collection, geojson_text, kml_text
    from ..sensor.footprint import Footprint, check_cost, footprints
    from .geo import ground_of, needed, target_from_geo

    origin = needed(job["origin"], "--geojson")
    states = job["states"]
    when = ("--times" if args.times else "--at-triggers" if args.at_triggers else "--every")
    check_cost(len(states), args.per_side, "--per-side" if job["t"] is None else
               f"{when} with --per-side", "give a smaller --per-side" + (
                   "" if job["t"] is None else " or a larger --every" if when == "--every"
                   else ", or fewer photos (--times FILE)"))
    if job["errors"] is not None:  # refused before any ray is traced
        from ..flight.uncertain_footprint import LOCATE_BLOCKS, check_ellipse_cost

        job["errors"].check(rig, rig.intrinsics, LOCATE_BLOCKS, "--uncertainty" if
                            job["errors"].file is not None else "--uncertainty-from-log")
        check_ellipse_cost(len(states), when if job["t"] is not None else "--uncertainty",
                           "give a larger --every" if when == "--every" else "fewer photos")
    terrain, height, _ = ground_of(args, origin, states.p_b_w, args.max_range)
    got = footprints(rig, states, terrain, ground_height=height if terrain is None else 0.0,
                     per_side=args.per_side, max_range=args.max_range, origin=origin,
                     skip_errors=True)
    ok = [i for i, f in enumerate(got) if isinstance(f, Footprint)]
    failed = [i for i, f in enumerate(got) if not isinstance(f, Footprint)]

    def label(i: int) -> str:
        if job["images"] is not None:
            return f"{job['images'][i]} (t = {job['log_time'][i]:.3f} s)"
        return "the state" if job["t"] is None else f"t = {job['log_time'][i]:.3f} s"

    if not ok:
        first = got[failed[0]]
        raise InvalidInputError("the footprint", "an image that sees the ground", f"none of "
                                f"{len(got)}: {label(failed[0])}: {first}") if len(got) > 1 \
            else first  # type: ignore[misc]
    if failed:
        warnings.warn(f"{len(failed)} of {len(got)} {job['what']} without a footprint, left out; "
                      f"the first, {label(failed[0])}: {got[failed[0]]}", _warning(),
                      stacklevel=2)
    target = job["own_target"]
    if args.target is not None:
        target = np.asarray(args.target, dtype=float)
    elif args.target_geo is not None:
        target = target_from_geo(args.target_geo, origin)

    def pick(seq: Any) -> Any:
        return None if seq is None else [seq[i] for i in ok]

    coll = footprint_collection([got[i] for i in ok], origin, t=pick(job["t"]),
                                log_time=pick(job["log_time"]), images=pick(job["images"]),
                                path_w=job["path"], target_w=target)
    job["written"], job["collection"] = [got[i] for i in ok], coll
    if job["errors"] is not None:
        _ellipses(rig, args, job, ok, terrain, height, pick)
    return geojson_text(coll), kml_text(coll)


def _ellipses(rig: Any, args: argparse.Namespace, job: dict[str, Any], ok: list[int],
              terrain: Any, height: float, pick: Any) -> None:
    """The written footprints' corner ellipses, added to the collection (module docstring)."""
    from ..flight.uncertain_footprint import corner_ellipses, ellipse_features, ellipse_summary

    errors = job["errors"]
    got, left = corner_ellipses(rig, job["states"], ok, errors.at, job["written"], terrain,
                                height if terrain is None else 0.0, job["origin"])
    if left["no_errors"]:
        warnings.warn(f"{left['no_errors']} of {len(ok)} footprints without input errors at "
                      "their time (outside the log's samples, or a value the log gives "
                      "as NaN or infinite there): no ellipses", _warning(),
                      stacklevel=2)
    if left["no_ground"]:
        warnings.warn(f"{left['no_ground']} corner(s) without an ellipse; the first, "
                      f"{left['first']}", _warning(), stacklevel=2)
    coll = job["collection"]
    coll["features"] += ellipse_features(got, job["origin"], t=pick(job["t"]),
                                         log_time=pick(job["log_time"]),
                                         images=pick(job["images"]))
    job["ellipses"] = ellipse_summary(got)
    coll["gimbalpin"]["uncertainty"] = {
        "sources": errors.sources(), "level": 0.95, **job["ellipses"],
        "corners": "the corner pixels' centres (0, 0), (width - 1, 0), (width - 1, height - 1), "
                   "(0, height - 1), located on the footprints' ground"}


def _say(args: argparse.Namespace, job: dict[str, Any]) -> None:
    fps = job["written"]
    gsd = np.array([f.gsd[0] for f in fps])
    shown = f"median {float(np.nanmedian(gsd)):.4f} m/px" if np.isfinite(gsd).any() else "none"
    files = args.geojson + (f" and {args.kml}" if args.kml else "")
    print(f"wrote {files}: {len(fps)} footprint(s) on {fps[0].terrain}, max range "
          f"{args.max_range:g} m; ground sample distance at the image's centre {shown}; "
          f"{sum(not f.simple for f in fps)} crossing themselves; heights "
          f"{job['collection']['gimbalpin']['height_datum']}")
    if "ellipses" in job:
        e = job["ellipses"]
        a = e["semi_major_m_95"]
        print(f"  {e['ellipses']} corner ellipse(s) (95 %)" + ("" if a is None else
              f": semi-major median {a['median']:.3g} m, max {a['max']:.3g} m; dominant "
              + ", ".join(f"{b} ({n})" for b, n in e["dominant"].items())))
        if e.get("first_order_doubtful"):
            print(f"  first order is doubtful for {e['first_order_doubtful']} of them (their rays "
                  "graze the ground for their errors; property first_order_trusted false): "
                  "check one with gimbalpin locate ... --monte-carlo N")
