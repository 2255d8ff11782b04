"""``gimbalpin locate STATE.json --pixel U V``: the ground point a pixel sees, and its velocity.

The state file needs no ``point`` (one that is there is ignored): :func:`load_state` reads the
body and gimbal sections only. Where W's origin is known (``--origin``, else the state file's
``origin``: :mod:`gimbalpin.cli.geo`), the point's latitude, longitude and height (in the
origin's datum) and its velocity in ENU (W) and NED are given too; ``--ground-amsl H`` puts the
ground plane at H AMSL: z = H - the origin's height in W (an AMSL origin; the plane is W's,
tangent at the origin, not the level surface, which falls below it by about d^2 / (2 R): 8 cm
at 1 km, 7.8 m at 10 km from the origin). ``--dem PATH`` makes the ground a digital elevation
model (SRTM tiles or a GeoTIFF about W's origin, :mod:`gimbalpin.cli.geo`): the ray is met on
its surface, the velocity is tangent to it (:mod:`gimbalpin.sensor.locate`), and a ray that
misses it (above the horizon, off the model, beyond ``--max-range``, into a void) is refused
with its reason.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any

from .common import FMT, FRAMES_HELP, add_rig_options, load_rig, number, positive, vec
from .geo import DEM_REACH, add_ground_options, add_origin_options, geodetic_dict, geodetic_line
from .uncertainty import add_uncertainty_options, errors_of, monte_carlo_lines, propagated_lines

__all__ = ["evaluate", "load_state", "register", "run"]


def register(sub: Any) -> None:
    """Add the ``locate`` command."""
    p = sub.add_parser(
        "locate", help="the ground point a pixel sees (and its velocity from the pixel's rate)",
        description="Intersect the ray of pixel (U, V) (through the rig's camera model: the "
        "pixel undistorted by its lens, from the optical frame's origin) with the plane z = H "
        "(W, z up), or with the ground of an elevation model (--dem), and print the world point "
        "and its distance from the camera; with "
        "--pixel-rate, also the world velocity in that plane of a target whose image moves so "
        "(through the lens's exact Jacobian). Rays within 1 deg of the plane, rays that miss "
        "it in front of the camera, pixels off the image (-0.5 <= U < width - 0.5: integers "
        "are pixel centres) and pixels beyond the lens's valid radius are errors.",
        epilog=FRAMES_HELP, formatter_class=FMT,
    )
    p.add_argument("state", metavar="STATE.json", help="a state file (its point is ignored)")
    p.add_argument("--pixel", type=number("px"), nargs=2, metavar=("U", "V"), required=True,
                   help="the pixel [px] (u right, v down; (0, 0) the centre of the top-left pixel)")
    p.add_argument("--pixel-rate", type=number("px/s"), nargs=2, metavar=("DU", "DV"),
                   help="the target's image velocity [px/s]")
    add_ground_options(p)
    p.add_argument("--max-range", type=positive("m"), default=None, metavar="M",
                   help="the farthest ground point accepted along the ray [m] (default: none; "
                        f"an elevation model is read within {DEM_REACH / 1000:g} km of the "
                        "camera)")
    add_rig_options(p)
    add_origin_options(p, "the state file's origin")
    add_uncertainty_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def load_state(path: str | os.PathLike[str]) -> Any:
    """The :class:`~gimbalpin.State` of a state file whose ``point`` is optional and ignored.

    Raises:
        InputFileError: missing or unreadable file, invalid JSON.
        InvalidInputError: a malformed body or gimbal section (the message names the field).
    """
    from ..scenario import load_scenario

    # the gimbal's actual state is used; a point, if the file has one, is not
    return load_scenario(path, require_gimbal=True, require_point=False, ignore=("point",)).state


def evaluate(rig: Any, state: Any, pixel: Any, pixel_rate: Any = None,
             ground_height: float = 0.0, origin: Any = None, terrain: Any = None,
             max_range: float | None = None) -> dict[str, Any]:
    """The located point as the documented JSON object.

    ``terrain``: the ground (a :class:`~gimbalpin.earth.terrain.Terrain`) instead of the plane
    z = ``ground_height``; ``max_range`` [m] (None: none). ``ground_height`` is then the
    point's z in W, ``terrain`` the ground's description and ``ground_normal`` its unit normal
    in W at the point.

    ``origin``: W's origin (a :class:`~gimbalpin.earth.geodetic.GeodeticOrigin`) or None; with
    it, ``geodetic`` (the point's latitude, longitude [deg], height [m] in ``datum``),
    ``camera_geodetic`` (the optical frame's origin's), ``velocity_enu`` (= the velocity in W)
    and ``velocity_ned`` (R_ENU_NED applied: north, east, down) [m/s]; each null without it
    (the velocities also without a pixel rate).
    """
    from ..conventions import R_ENU_NED
    from ..sensor.locate import locate

    if terrain is None and max_range is not None:
        from ..earth.terrain import PlaneTerrain

        terrain, ground_height = PlaneTerrain(ground_height), 0.0
    r = locate(rig, state, pixel, pixel_rate, ground_height if terrain is None else 0.0,
               terrain=terrain, max_range=math.inf if max_range is None else max_range)
    moving = origin is not None and r.velocity_w is not None
    return {
        "point": {"position": r.point_w.tolist(),
                  "velocity": None if r.velocity_w is None else r.velocity_w.tolist()},
        "range": r.range,
        "pixel": r.pixel.tolist(),
        "pixel_rate": None if r.pixel_rate is None else r.pixel_rate.tolist(),
        "ground_height": r.ground_height,
        "terrain": r.terrain,
        "ground_normal": r.normal_w.tolist(),
        "camera_position": r.motion.optical.p_f_w.tolist(),
        "ray_world": r.ray_w.tolist(),
        "grazing_angle": r.grazing_angle,
        "geodetic": geodetic_dict(r.point_w, origin),
        "camera_geodetic": geodetic_dict(r.motion.optical.p_f_w, origin),
        "velocity_enu": r.velocity_w.tolist() if moving else None,
        "velocity_ned": (R_ENU_NED @ r.velocity_w).tolist() if moving else None,
        "units": "point in W [m, m/s] on the ground, the plane z = ground_height or the "
                 "terrain said (ground_height: the point's z; velocity tangent to the ground, "
                 "null without --pixel-rate); ground_normal: the ground's unit normal in W at "
                 "the point; range from the optical frame's origin [m]; ray_world: the "
                 "pixel's unit ray in W; grazing_angle between ray and the ground's local "
                 "plane [rad]; geodetic, "
                 "camera_geodetic: the point's and the camera's WGS-84 latitude, longitude "
                 "[deg] and height [m] in the datum said (null: W's origin unknown); "
                 "velocity_enu (east, north, up) and velocity_ned (north, east, down) [m/s]; "
                 "ground_amsl: --ground-amsl [m] (null: not given)",
    }


def run(args: argparse.Namespace) -> int:
    """Run ``locate``."""
    from ..scenario import load_scenario
    from .geo import ground_of, resolve_origin

    sc = load_scenario(args.state, require_gimbal=True, require_point=False, ignore=("point",))
    state = sc.state
    origin = resolve_origin(args, sc.origin, "the state file's")
    rig = load_rig(args)
    reach = math.inf if args.max_range is None else args.max_range
    terrain, height, option = ground_of(args, origin, _camera(rig, state), reach)
    res = evaluate(rig, state, args.pixel, args.pixel_rate, height, origin, terrain,
                   args.max_range)
    res["ground_amsl"] = args.ground_amsl
    errors = errors_of(args, sc.uncertainty)
    if errors is not None:
        res["uncertainty"] = uncertainty(rig, state, args.pixel, height, terrain, errors,
                                         origin, args.monte_carlo, args.seed, reach,
                                         args.pixel_rate)
    from ..checks.results import ensure_finite

    ensure_finite(res, {"--pixel": args.pixel, "--pixel-rate": args.pixel_rate,
                        option: args.ground_amsl if args.ground_amsl is not None else height,
                        **{f"{section}.{k}": v for section, d in state.to_dict().items()
                           if isinstance(d, dict) for k, v in d.items() if k != "quaternion"}},
                  "the result")
    text_lines = res.get("uncertainty", {}).pop("_lines", [])
    if args.json:
        print(json.dumps(res, indent=2, allow_nan=False))
        return 0
    res["_lines"] = text_lines
    p = res["point"]
    plane = res["terrain"].startswith("the plane")
    lines = [f"pixel ({res['pixel'][0]:g}, {res['pixel'][1]:g}) sees {res['terrain']} at W_p "
             f"{vec(p['position'], 'm')}, {res['range']:.3f} m from the camera (its ray meets "
             f"{'the plane' if plane else 'the ground'} at "
             f"{math.degrees(res['grazing_angle']):.2f} deg)"]
    if p["velocity"] is not None:
        lines.append(f"  moving at W_v {vec(p['velocity'], 'm/s')} for an image velocity "
                     f"({res['pixel_rate'][0]:g}, {res['pixel_rate'][1]:g}) px/s")
    if res["geodetic"] is not None:
        lines.append(geodetic_line("on the Earth", res["geodetic"]))
    if res["velocity_ned"] is not None:
        lines.append(f"  moving at {vec(res['velocity_ned'], 'm/s')} north, east, down")
    if "uncertainty" in res:
        lines += res.pop("_lines")
    print("\n".join(lines))
    return 0


def uncertainty(rig: Any, state: Any, pixel: Any, height: float, terrain: Any, errors: Any,
                origin: Any, monte_carlo: int | None, seed: int,
                max_range: float = math.inf, pixel_rate: Any = None) -> dict[str, Any]:
    """The located point's ``uncertainty`` object (:mod:`gimbalpin.uncertainty.ground`).

    Its first-order covariance in W (east, north, up) [m^2], standard deviations, error
    budget, the ground ellipse (1 sigma and 95 %), the latitude/longitude covariance and the
    95 % ellipse as a [longitude, latitude] ring where W's origin is known; with a
    ``pixel_rate``, the velocity's covariance [(m/s)^2] and budget (the plane only); with
    ``monte_carlo`` samples, the sample covariance and the agreement. The text's lines are
    kept under ``"_lines"`` of the caller's result (removed before printing JSON).
    """
    from ..earth.geodetic import geodetic_from_enu
    from ..uncertainty import compare, locate_uncertainty, monte_carlo_locate

    g = locate_uncertainty(rig, state, pixel, height if terrain is None else 0.0, errors,
                           terrain=terrain, origin=origin, pixel_rate=pixel_rate)
    out = g.to_dict()
    e = g.ellipse
    lines = propagated_lines("ground point", g.point)
    if g.velocity is not None:
        lines += propagated_lines("velocity", g.velocity)
    lines.append(f"  ground ellipse: semi-axes {e.semi_major:.3g} x {e.semi_minor:.3g} m at "
                 f"1 sigma, {e.scale() * e.semi_major:.3g} x {e.scale() * e.semi_minor:.3g} m "
                 f"at 95 %, the major axis {e.azimuth_deg:.1f} deg from north")
    if not g.first_order_trusted:
        lines.append(f"  first order is doubtful here: the ray's grazing angle "
                     f"({math.degrees(g.located.grazing_angle):.3g} deg) is uncertain by "
                     f"{math.degrees(g.grazing_std):.2g} deg at 1 sigma, more than 8 % of "
                     "it" + ("" if monte_carlo else "; run --monte-carlo N to see the spread"))
    if origin is not None:
        ring = e.polygon(0.95, 36)
        pts = [[x, y, float(g.point.value[2])] for x, y in ring]
        out["ellipse"]["polygon_95_lon_lat"] = [[float(lo), float(la)] for la, lo, _ in
                                                geodetic_from_enu(pts, origin)]
    if monte_carlo is not None:
        samples = monte_carlo_locate(rig, state, pixel, height if terrain is None else 0.0,
                                     errors, monte_carlo, seed, terrain=terrain,
                                     max_range=max_range, pixel_rate=pixel_rate)
        if pixel_rate is not None:
            samples, moving = samples
        agreement = compare(g.point, samples, dims=2)
        out["monte_carlo"] = agreement.to_dict()
        lines += monte_carlo_lines(agreement, 1.0, "m")
        if pixel_rate is not None:
            agreement = compare(g.velocity, moving, dims=2)
            out["monte_carlo_velocity"] = agreement.to_dict()
            lines += monte_carlo_lines(agreement, 1.0, "m/s (velocity)")
    out["_lines"] = lines
    return out


def _camera(rig: Any, state: Any) -> Any:
    """(3,) the optical frame's origin in W [m] (where an elevation model must be read)."""
    from ..motion.kinematics import camera_motion

    return camera_motion(rig, state).optical.p_f_w
