"""``gimbalpin aim STATE.json [--pixel U V]``: the gimbal angles and rates holding the point.

The point is held at the principal point, or with ``--pixel`` at pixel (U, V) through the
rig's lens.

The target is the state file's ``point`` (its ``velocity`` if given), or with ``--target-geo LAT
LON ALT`` a point on the Earth placed in W about W's origin (``--origin``, else the state file's
``origin``: :mod:`gimbalpin.cli.geo`) and moving at ``--target-velocity`` (W, default static),
the file's point then ignored: the same aim as at that point given in W. Where an origin is
known the target's geodetic position is printed too. The file's gimbal angles
and rates are ignored (its ``gimbal.lock_yaw``, a lock mode's held heading, is used; its
``gimbal.yaw`` is the yaw held where the yaw is free: the point straight along the yaw axis).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ..errors import InvalidInputError
from .common import FMT, FRAMES_HELP, add_rig_options, load_rig, number, vec
from .geo import add_origin_options, add_target_geo, geodetic_dict, geodetic_line
from .uncertainty import add_uncertainty_options, errors_of, monte_carlo_lines, propagated_lines

__all__ = ["evaluate", "register", "run"]

#: aim()'s names of its target -> the state file's.
_POINT_FIELDS = {"target.position": "point.position", "target.velocity": "point.velocity"}
#: ... and the options' where the target is --target-geo.
_GEO_FIELDS = {"target.position": "--target-geo", "target.velocity": "--target-velocity"}


def register(sub: Any) -> None:
    """Add the ``aim`` command."""
    p = sub.add_parser(
        "aim", help="aim the gimbal at the state file's point: angles, feed-forward rates, the "
        "MAVLink command",
        description="Solve the gimbal angles that put the state file's point on the optical "
        "axis (exactly, for any rig and stabilizer mode) and the gimbal rates that keep it "
        "there while the vehicle and the point move (its image velocity zero), and the "
        "MAVLink GIMBAL_MANAGER_SET_ATTITUDE carrying both. The file's gimbal angles are "
        "ignored, except its gimbal.yaw where the point lies straight along the yaw axis (the "
        "nadir): the yaw is then free and held (the file's, else the vehicle's heading), "
        "'yaw_free' true. Joint rates beyond the rig's limits (the URDF's joint velocity) are "
        "a warning, 'rates_within_limits' false and a null MAVLink angular_velocity. "
        "The 'gimbal' block printed has the state file's meaning for this rig and "
        "mode (lock mode: yaw from the held heading), so it can be pasted back. With "
        "--pixel U V the point is held at that pixel instead of the principal point, through "
        "the rig's camera model (its lens): imaged there and kept there; a pixel off the "
        "image, beyond the lens's valid radius or where no joint angles image the point is an "
        "error.",
        epilog=FRAMES_HELP + "\n\nMAVLink: q = [w, x, y, z] of the camera's FRD frame (x the "
        "optical axis, y right, z down) in the vehicle's level heading frame (default) or in "
        "north-east-down (--earth-frame); angular_velocity = the rates of its roll, pitch, yaw "
        "[rad/s] (pitch up, yaw right positive); null where they are singular (camera "
        "straight down or up).", formatter_class=FMT,
    )
    p.add_argument("state", metavar="STATE.json", help="a state file with a point (the target), "
                   "or without one with --target-geo")
    add_rig_options(p)
    g = add_origin_options(p, "the state file's origin")
    add_target_geo(g, " (instead of the state file's point)")
    g.add_argument("--target-velocity", type=number("m/s"), nargs=3, metavar=("VX", "VY", "VZ"),
                   help="with --target-geo: its velocity in W [m/s] (east, north, up; "
                        "default: static)")
    p.add_argument("--pixel", type=number("px"), nargs=2, metavar=("U", "V"),
                   help="hold the point at this pixel [px] (u right, v down; (0, 0) the centre "
                        "of the top-left pixel) instead of the principal point")
    p.add_argument("--earth-frame", action="store_true",
                   help="the MAVLink yaw relative to north (YAW_LOCK | YAW_IN_EARTH_FRAME) "
                        "instead of the vehicle's heading")
    add_uncertainty_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def evaluate(rig: Any, scenario: Any, earth: bool = False, current_yaw: bool = True,
             pixel: Any = None, origin: Any = None) -> dict[str, Any]:
    """The aim of a scenario as the documented JSON object.

    ``current_yaw``: the scenario's gimbal yaw is the gimbal's (held where the yaw is free,
    straight along the yaw axis); False: the vehicle's heading is held there. ``pixel``: (u, v)
    [px] to hold the point at (None: the principal point). ``origin``: W's origin (a
    :class:`~gimbalpin.earth.geodetic.GeodeticOrigin`): the target's geodetic position is
    ``target.geodetic`` (null without one).
    """
    from ..flight.mavlink_command import gimbal_command
    from ..sensor.aim import aim

    a = aim(rig, scenario.state, scenario.p_i_w, scenario.v_i_w, current_yaw=current_yaw,
            pixel=pixel)
    cmd = gimbal_command(a.motion, "earth" if earth else "vehicle", at_singularity="nan",
                         rig=rig, warn=False)  # the aim's own warning announces the rates
    alt = None if a.alternative is None else dict(zip(a.joint_roles, a.alternative,
                                                      strict=True))
    return {
        "gimbal": a.gimbal_dict(),
        "mavlink": cmd.as_dict(),
        "joints": {**a.joints, **{f"{r}_rate": x for r, x in a.joint_rates.items()}},
        "alternative_joints": alt,
        "mode": rig.settings.stabilizer_mode,
        "target": {"position": a.target_w.tolist(), "velocity": a.target_velocity_w.tolist(),
                   "range": a.range, "geodetic": geodetic_dict(a.target_w, origin)},
        "pixel": None if a.pixel is None else list(a.pixel),
        "check": {"axis_error": a.axis_error, "cross_axis_velocity": a.cross_axis_velocity,
                  "conditioning": None if math.isnan(a.conditioning) else a.conditioning,
                  "iterations": a.iterations,
                  "pixel_error": None if a.pixel is None else a.pixel_error},
        "yaw_free": a.yaw_free,
        "rates_within_limits": a.rates_within_limits,
        "rate_limits": {r: _finite(x) for r, x in zip(a.joint_roles, a.rate_limits,
                                                      strict=True)},
        "units": "rad, rad/s; gimbal: the state file's gimbal block for this rig and mode; "
                 "joints: the gimbal joints' angles and rates (a 3-axis head's three; its "
                 "gimbal block the camera's attitude, roll 0: the image level); target in W "
                 "[m, m/s], range = "
                 "its depth along the optical axis [m] (with a pixel: its distance along the "
                 "pixel's ray); pixel: the pixel [px] the target is held at (null: the "
                 "principal point); check: the reference path's off-axis (off-ray) "
                 "distance and cross-axis velocity of the target, each over max(1, |.|), and "
                 "pixel_error, its pixel through the lens minus the pixel [px]; "
                 "target.geodetic: its latitude, longitude [deg] and height [m] in the datum "
                 "said, where W's origin is known; "
                 "yaw_free: the target on the yaw axis (the nadir), the yaw held (the state "
                 "file's gimbal.yaw, else the vehicle's heading) and the pitch alone aiming; "
                 "rate_limits: the joints' [rad/s] (null: none), rates_within_limits False: "
                 "the joint rates exceed them (the MAVLink angular_velocity is then null)",
    }


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def run(args: argparse.Namespace) -> int:
    """Run ``aim``."""
    from ..scenario import load_scenario

    geo = args.target_geo is not None
    if args.target_velocity is not None and not geo:
        raise InvalidInputError("--target-velocity", "given with --target-geo (else the state "
                                "file's point.velocity)", repr(args.target_velocity))
    # aim computes the gimbal's angles and rates: the file's are ignored (its lock heading is
    # not); with --target-geo the file's point is ignored too
    sc = load_scenario(args.state, require_point=not geo, ignore=(
        "gimbal.pitch", "gimbal.yaw_rate", "gimbal.pitch_rate", "gimbal.roll",
        "gimbal.roll_rate", *(("point",) if geo else ())))
    sc, origin, inputs = _targeted(sc, args)
    rig = load_rig(args)
    fields = _GEO_FIELDS if geo else _POINT_FIELDS
    try:
        res = evaluate(rig, sc, args.earth_frame, _gives_yaw(args.state), args.pixel, origin)
    except InvalidInputError as e:  # the library's target is the state file's point
        if e.base_field not in fields:
            raise
        raise InvalidInputError(fields[e.base_field], e.expected, e.got,
                                index=e.index) from None
    errors = errors_of(args, sc.uncertainty)
    lines: list[str] = []
    if errors is not None and args.pixel is not None:  # the aim at a pixel: not propagated
        why = "the aim held at a pixel (--pixel) is not propagated; only the aim on the axis"
        res["uncertainty"] = {"angles": None, "rates": None, "reason": why}
        lines = [f"  the aim has no uncertainty here: {why}"]
    elif errors is not None:
        res["uncertainty"], lines = uncertainty(rig, sc, errors, _gives_yaw(args.state),
                                                args.monte_carlo, args.seed)
    from ..checks.results import ensure_finite

    ensure_finite(res, inputs, "the aim")  # the output guard (null is by design)
    print(json.dumps(res, indent=2, allow_nan=False) if args.json
          else "\n".join([_format(res), *lines]))
    return 0


def uncertainty(rig: Any, sc: Any, errors: Any, current_yaw: bool, monte_carlo: int | None,
                seed: int) -> tuple[dict[str, Any], list[str]]:
    """The aim's ``uncertainty`` object and text lines (:mod:`gimbalpin.uncertainty.aim`).

    The covariances [rad^2, (rad/s)^2], standard deviations and error budget of the state
    file's gimbal fields and their rates; with ``monte_carlo`` samples, the sample
    covariances and their agreement with first order.
    """
    from ..errors import SingularityError
    from ..uncertainty import compare
    from ..uncertainty.aim import aim_uncertainty, monte_carlo_aim

    try:
        u = aim_uncertainty(rig, sc.state, sc.p_i_w, sc.v_i_w, errors, current_yaw=current_yaw,
                            warn=False)
    except SingularityError as e:  # the yaw free (the nadir): its error unbounded
        return ({"angles": None, "rates": None, "reason": str(e)},
                [f"  the aim has no uncertainty here: {e}"])
    out = u.to_dict()
    out["units"] = ("angles: the state file's gimbal fields [rad] (covariance [rad^2]); "
                    "rates [rad/s]; budget: each input block's share of each variance")
    deg = math.degrees(1.0)
    lines = propagated_lines("angles", u.angles, deg, "deg")
    lines += propagated_lines("rates", u.rates, deg, "deg/s")
    if monte_carlo is not None:
        a_s, r_s = monte_carlo_aim(rig, sc.state, sc.p_i_w, sc.v_i_w, errors, monte_carlo,
                                   seed, u)
        out["monte_carlo"] = {"angles": compare(u.angles, a_s).to_dict(),
                              "rates": compare(u.rates, r_s).to_dict()}
        lines += monte_carlo_lines(compare(u.angles, a_s), deg, "deg (angles)")
        lines += monte_carlo_lines(compare(u.rates, r_s), deg, "deg/s (rates)")
    return out, lines


def _targeted(sc: Any, args: argparse.Namespace) -> tuple[Any, Any, dict[str, Any]]:
    """The scenario aimed, W's origin (or None) and the inputs naming an overflowed result.

    The scenario's point is ``--target-geo`` placed in W where given.
    """
    from ..scenario import Scenario
    from .geo import resolve_origin, target_from_geo

    origin = resolve_origin(args, sc.origin, "the state file's")
    inputs = sc.input_fields()
    if args.target_geo is None:
        return sc, origin, inputs
    import numpy as np

    p = target_from_geo(args.target_geo, origin)
    v = np.zeros(3) if args.target_velocity is None else np.asarray(args.target_velocity, float)
    del inputs["point.position"], inputs["point.velocity"]
    inputs.update({"--target-geo": args.target_geo, "--target-velocity": v})
    return Scenario(sc.state, p, v, sc.origin), origin, inputs


def _gives_yaw(path: str) -> bool:
    """The state file gives ``gimbal.yaw`` (the gimbal's current yaw: held where it is free)."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return isinstance(data, dict) and isinstance(data.get("gimbal"), dict) and (
            data["gimbal"].get("yaw") is not None)
    except (OSError, ValueError):
        return False


def _format(res: dict[str, Any]) -> str:
    g, m, j, t = res["gimbal"], res["mavlink"], res["joints"], res["target"]
    deg = math.degrees
    w = m["angular_velocity"]
    px = res["pixel"]
    lines = [
        f"aim at W_p_t {vec(t['position'], 'm')}, moving {vec(t['velocity'], 'm/s')} "
        f"({res['mode']} mode), {t['range']:.3f} m along the optical axis:" if px is None else
        f"aim at W_p_t {vec(t['position'], 'm')}, moving {vec(t['velocity'], 'm/s')} "
        f"({res['mode']} mode), held at pixel ({px[0]:g}, {px[1]:g}), {t['range']:.3f} m "
        "along its ray:",
        f"  gimbal (state file): yaw {g['yaw']:+.6f} rad ({deg(g['yaw']):+.2f} deg), pitch "
        f"{g['pitch']:+.6f} rad ({deg(g['pitch']):+.2f} deg)",
        f"                       yaw_rate {g['yaw_rate']:+.6f} rad/s, pitch_rate "
        f"{g['pitch_rate']:+.6f} rad/s" + (f", roll {g['roll']:+.6f} rad, roll_rate "
                                            f"{g['roll_rate']:+.6f} rad/s" if "roll" in g
                                            else ""),
        "  joints: " + ", ".join(f"{r[7:]} {j[r]:+.6f} rad" for r in j
                                 if not r.endswith("_rate")),
        f"  MAVLink GIMBAL_MANAGER_SET_ATTITUDE ({m['frame']} frame, flags {m['flags']}): q "
        f"[w, x, y, z] = {vec(m['q'], '')}",
        "    angular_velocity [roll, pitch, yaw rates] = "
        + ("null (singular: the camera straight down or up)" if None in w
           else vec(w, "rad/s")),
        f"  check (reference path): off-{'axis' if px is None else 'ray'} "
        f"{res['check']['axis_error']:.1e}, cross-{'axis' if px is None else 'ray'} "
        f"velocity {res['check']['cross_axis_velocity']:.1e}"
        + ("" if px is None else f", pixel error {res['check']['pixel_error']:.1e} px"),
    ]
    if t["geodetic"] is not None:
        lines.insert(1, geodetic_line("target on the Earth", t["geodetic"]))
    if res["yaw_free"]:
        lines.append("  the yaw is free (the target on the yaw axis, e.g. the nadir): held, "
                     "the pitch alone aims")
    if not res["rates_within_limits"]:
        lines.append("  the joint rates exceed the rig's limits (the MAVLink angular_velocity "
                     "is null)")
    if res["alternative_joints"]:
        a = res["alternative_joints"]
        lines.append("  the other solution within the limits: joints "
                     + ", ".join(f"{r[7:]} {x:+.6f} rad" for r, x in a.items()))
    return "\n".join(lines)
