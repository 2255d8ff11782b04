"""``gimbalpin velocity STATE.json``: the camera's twist and a point's velocity for a state file.

Also home of :func:`evaluate` and :func:`format_result`, which ``demo`` shares.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ..errors import RigError
from .common import FMT, FRAMES_HELP, add_rig_options, load_rig, vec

__all__ = ["evaluate", "format_result", "register", "run"]

STATE_FILE_HELP = (
    '{"body": {"position": [..], "rpy": [r, p, y] | "quaternion": [x, y, z, w], '
    '"linear_velocity": [..], "angular_velocity": [..]},\n   "gimbal": {"yaw": a, "pitch": b, '
    '"yaw_rate": ad, "pitch_rate": bd},\n   "point": {"position": [..], "velocity": [..]}}\n'
    '  gimbal yaw and pitch are required; velocities and rates default to 0'
)


def register(sub: Any) -> None:
    """Add the ``velocity`` command."""
    p = sub.add_parser(
        "velocity", help="camera twist and a point's camera-frame velocity for a state file",
        description="Read a state file (JSON: body pose and velocity, gimbal angles and rates, "
        "a world point) and print the camera pose, its twist, and the point's position and "
        "velocity in the camera and optical frames, with the hand derivation beside Pinocchio.",
        epilog=FRAMES_HELP + "\n\nstate file:\n  " + STATE_FILE_HELP, formatter_class=FMT,
    )
    p.add_argument("state", metavar="STATE.json", help="the state file")
    add_rig_options(p)
    from .uncertainty import add_uncertainty_options

    add_uncertainty_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``velocity``."""
    from ..scenario import load_scenario

    sc = load_scenario(args.state, require_gimbal=True)  # the gimbal's actual state
    rig = load_rig(args)
    res = evaluate(rig, sc)
    from .uncertainty import errors_of

    errors = errors_of(args, sc.uncertainty)
    lines: list[str] = []
    if errors is not None:
        res["uncertainty"], lines = uncertainty(rig, sc, errors, args.monte_carlo, args.seed)
    print(json.dumps(res, indent=2) if args.json else "\n".join([format_result(res), *lines]))
    return 0


def uncertainty(rig: Any, sc: Any, errors: Any, monte_carlo: int | None, seed: int
                ) -> tuple[dict[str, Any], list[str]]:
    """The point's pixel and pixel rate with covariances (:mod:`gimbalpin.uncertainty.image`).

    Through the rig's camera; with ``monte_carlo`` samples, the sample covariances and their
    agreement with first order.
    """
    from ..errors import InvalidInputError
    from ..uncertainty import compare, monte_carlo_pixel, pixel_uncertainty
    from .uncertainty import monte_carlo_lines, propagated_lines

    try:
        u = pixel_uncertainty(rig, sc.state, sc.p_i_w, sc.v_i_w, errors)
    except InvalidInputError as e:  # no pixel (behind the camera, beyond the lens): none
        return ({"pixel": None, "pixel_rate": None, "reason": str(e)},
                [f"the point's pixel has no uncertainty: {e}"])
    out = u.to_dict()
    out["units"] = ("pixel (u, v) [px] through the rig's lens (covariance [px^2]), pixel_rate "
                    "[px/s]; budget: each input block's share of each variance")
    lines = [f"the point's pixel ({u.pixel.value[0]:.3f}, {u.pixel.value[1]:.3f}) px, moving "
             f"({u.pixel_rate.value[0]:.3f}, {u.pixel_rate.value[1]:.3f}) px/s:"]
    lines += propagated_lines("pixel", u.pixel) + propagated_lines("pixel rate", u.pixel_rate)
    if monte_carlo is not None:
        uv, rate = monte_carlo_pixel(rig, sc.state, sc.p_i_w, sc.v_i_w, errors, monte_carlo,
                                     seed)
        a, b = compare(u.pixel, uv), compare(u.pixel_rate, rate)
        out["monte_carlo"] = {"pixel": a.to_dict(), "pixel_rate": b.to_dict()}
        lines += monte_carlo_lines(a, 1.0, "px") + monte_carlo_lines(b, 1.0, "px/s")
    return out, lines


def _twist(t: np.ndarray) -> dict[str, list[float]]:
    return {"linear": t[:3].tolist(), "angular": t[3:].tolist()}


def evaluate(rig: Any, scenario: Any) -> dict[str, Any]:
    """Everything ``velocity`` and ``demo`` report, as the documented JSON object.

    Raises:
        InvalidInputError: the result overflowed (:func:`gimbalpin.checks.results.ensure_finite`:
            the message names the input that caused it); nothing may be printed then.
    """
    from ..checks.results import ensure_finite

    out = _evaluate(rig, scenario)
    ensure_finite(out, scenario.input_fields(), "the result")  # JSON null pixels are by design
    return out


def _evaluate(rig: Any, scenario: Any) -> dict[str, Any]:
    from ..motion.kinematics import camera_motion
    from ..motion.points import point_position, point_velocity
    from ..routes import derivation

    st = scenario.state
    m = camera_motion(rig, st)
    cam = m.camera
    out: dict[str, Any] = {
        "camera": {
            "frame": cam.name,
            "position": cam.p_f_w.tolist(),
            "rotation": cam.R_wf.tolist(),
            "twist_local": _twist(cam.twist_local),
            "twist_world_aligned": _twist(cam.twist_world_aligned),
            "twist_spatial": _twist(cam.twist_spatial),
        },
        "point": {
            "position_world": scenario.p_i_w.tolist(),
            "velocity_world": scenario.v_i_w.tolist(),
            "position_camera": point_position(m, scenario.p_i_w).tolist(),
            "velocity_camera": point_velocity(m, scenario.p_i_w, scenario.v_i_w).tolist(),
            "position_optical": point_position(m, scenario.p_i_w, "optical").tolist(),
            "velocity_optical": point_velocity(
                m, scenario.p_i_w, scenario.v_i_w, "optical").tolist(),
        },
        **_joints(rig, m),
        "units": "m, m/s, rad/s; twist_local in C (Pinocchio LOCAL); twist_world_aligned = "
                 "velocity of C's origin and angular velocity in W axes (LOCAL_WORLD_ALIGNED); "
                 "twist_spatial = Pinocchio WORLD (linear part: velocity of the point at W's "
                 "origin)",
    }
    from ..motion.optics import image_motion

    intr = rig.intrinsics
    im = image_motion(m, scenario.p_i_w, scenario.v_i_w, intr)
    behind, beyond = bool(im.behind[0]), bool(im.beyond[0])

    def seen(a: np.ndarray) -> Any:  # JSON has no NaN: null where the lens gives none
        return None if np.any(np.isnan(a)) else a.tolist()  # (an overflow's inf is refused)

    out["image"] = {
        "intrinsics": intr.as_dict(),
        "intrinsics_source": "config" if rig.settings.camera else "default (84 deg, 1920x1080)",
        "pixel": seen(im.uv[0]), "pixel_velocity": seen(im.uv_dot[0]),
        "normalized": seen(im.xy[0]), "normalized_velocity": seen(im.xy_dot[0]),
        "depth": float(im.depth[0]), "depth_rate": float(im.depth_rate[0]),
        "behind_camera": behind, "beyond_valid_radius": beyond,
        "outside_image": bool(im.outside[0]),
        "interaction_matrix": seen(im.interaction[0]),
        "interaction_matrix_px": seen(im.interaction_px[0]),
        "units": "px, px/s; pixels through the rig's lens (intrinsics.model), null where it does "
                 "not image the point (behind the camera, or beyond its valid radius); normalized "
                 "= (X/Z, Y/Z) in O (null where Z <= 0); interaction matrices for [v; omega] of O "
                 "in O: of (x, y) [1/m, 1/rad], of (u, v) [px/m, px/rad]",
    }
    try:
        geometry = rig.note_geometry()
    except RigError as exc:
        out["hand_derivation"] = {"velocity_camera": None, "applies": False, "reason": str(exc)}
        out["max_abs_difference"] = None
        return out
    h = derivation.derive(st, geometry, scenario.p_i_w, scenario.v_i_w)
    assert h.pdot_i_c is not None and h.p_i_c is not None
    out["hand_derivation"] = {
        "applies": True,
        "velocity_camera": h.pdot_i_c.tolist(),
        "position_camera": h.p_i_c.tolist(),
        "camera_rotation": h.R_wc.tolist(),
        "camera_position": h.p_c_w.tolist(),
        "camera_angular_velocity_world": h.omega_c_w.tolist(),
        "camera_velocity_world": h.v_c_w.tolist(),
        "stabilizer_angular_velocity_world": h.omega_s_w.tolist(),
        "remark1_residual": h.remark1_residual,
    }
    pairs = [
        (h.R_wc, cam.R_wf), (h.p_c_w, cam.p_f_w), (h.omega_c_w, cam.omega_f_w),
        (h.v_c_w, cam.v_f_w), (h.p_i_c, out["point"]["position_camera"]),
        (h.pdot_i_c, out["point"]["velocity_camera"]),
    ]
    out["max_abs_difference"] = max(
        float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) for a, b in pairs
    )
    return out


def _joints(rig: Any, m: Any) -> dict[str, Any]:
    """The stabilizer's joints (``stabilizer``), or a 3-axis head's (``head``): [rad], [rad/s]."""
    if rig.head == "3-axis":
        j = rig.joints
        return {"head": {**{r.removeprefix("gimbal_"): float(m.q[j[r].idx_q]) for r in j},
                         **{r.removeprefix("gimbal_") + "_rate": float(m.v[j[r].idx_v])
                            for r in j}, "order": rig.head3.label}}
    return {"stabilizer": {
        "roll": float(m.q[rig.joints["stabilizer_roll"].idx_q]),
        "pitch": float(m.q[rig.joints["stabilizer_pitch"].idx_q]),
        "roll_rate": float(m.v[rig.joints["stabilizer_roll"].idx_v]),
        "pitch_rate": float(m.v[rig.joints["stabilizer_pitch"].idx_v]),
        "angular_velocity_world": m.stabilizer.omega_f_w.tolist(),
    }}


def _joint_line(res: dict[str, Any]) -> str:
    if "head" in res:
        h = res["head"]
        return f"3-axis head ({h['order']}) joints: " + ", ".join(
            f"{k} {h[k]:+.5f} rad at {h[k + '_rate']:+.5f} rad/s" for k in ("yaw", "roll",
                                                                           "pitch"))
    return ("stabilizer: roll joint {:+.5f} rad at {:+.5f} rad/s, pitch joint {:+.5f} rad at "
            "{:+.5f} rad/s".format(res["stabilizer"]["roll"], res["stabilizer"]["roll_rate"],
                                   res["stabilizer"]["pitch"], res["stabilizer"]["pitch_rate"]))


def format_result(res: dict[str, Any]) -> str:
    """The result of :func:`evaluate` as lines for a terminal."""
    c, p = res["camera"], res["point"]
    lines = [
        f"camera frame C ({c['frame']}):",
        f"  position in W, W_p_C        {vec(c['position'], 'm')}",
        "  rotation R_WC (C to W)      " + vec(c["rotation"][0], ""),
        "                              " + vec(c["rotation"][1], ""),
        "                              " + vec(c["rotation"][2], ""),
        f"  twist in C (LOCAL)      v   {vec(c['twist_local']['linear'], 'm/s')}",
        f"                          w   {vec(c['twist_local']['angular'], 'rad/s')}",
        f"  twist in W axes (LWA)   v   {vec(c['twist_world_aligned']['linear'], 'm/s')}",
        f"                          w   {vec(c['twist_world_aligned']['angular'], 'rad/s')}",
        _joint_line(res),
        f"point i at W_p_i {vec(p['position_world'], 'm')}, "
        f"moving {vec(p['velocity_world'], 'm/s')}:",
        f"  in C:  C_p_i    {vec(p['position_camera'], 'm')}",
        f"         C_pdot_i {vec(p['velocity_camera'], 'm/s')}",
        f"  in O:  O_p_i    {vec(p['position_optical'], 'm')}",
        f"         O_pdot_i {vec(p['velocity_optical'], 'm/s')}",
    ]
    h = res["hand_derivation"]
    if h.get("applies"):
        lines += [
            f"hand derivation (note eq. 18): C_pdot_i {vec(h['velocity_camera'], 'm/s')}",
            f"max |Pinocchio - hand derivation| over R_WC, W_p_C, omega_C, v_C, C_p_i, "
            f"C_pdot_i: {res['max_abs_difference']:.3e}  (Remark 1 residual "
            f"{h['remark1_residual']:.1e})",
        ]
    else:
        lines.append(f"hand derivation: does not apply ({h['reason']})")
    return "\n".join(lines)

