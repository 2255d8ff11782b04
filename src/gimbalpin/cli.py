"""The ``gimbalpin`` command line: ``demo``, ``velocity``, ``check``.

``main(argv)`` returns the exit code (0 success, 1 a check failed, 2 bad input, 3 internal
error). Errors are printed as one line on stderr, never a traceback (set ``GIMBALPIN_DEBUG=1``
to see one).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from . import __version__
from .errors import GimbalpinError, RigError

FRAMES_HELP = """\
frames and units (details: README, "Frames and conventions"):
  W  world, z up (gravity -z)                    B  body base_link: x forward, y left, z up
  S  stabilizer: level, with the body's yaw      C  camera_link: x = optical axis, y left, z up
  O  camera_optical_frame: z forward, x right, y down (ROS optical)
  body position W_p_B [m] and linear velocity W_v_B [m/s] in W; body angular velocity
  B_omega_B [rad/s] in B (IMU); attitude rpy [rad] with R_WB = Rz(yaw) Ry(pitch) Rx(roll), or
  quaternion [x, y, z, w]; gimbal yaw/pitch [rad] and rates [rad/s] relative to S.
  twists are [linear (m/s); angular (rad/s)]."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``gimbalpin``."""
    fmt = argparse.RawDescriptionHelpFormatter
    parser = _Parser(
        prog="gimbalpin",
        description="Kinematics of a camera on a stabilized 2-axis gimbal carried by a UAV: "
        "the camera twist (Pinocchio) and the velocity of a world point in the camera frame, "
        "checked against the note's hand derivation and finite differences.",
        epilog=FRAMES_HELP,
        formatter_class=fmt,
    )
    parser.add_argument("--version", action="version", version=f"gimbalpin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    def add_urdf(p: argparse.ArgumentParser) -> None:
        g = p.add_mutually_exclusive_group()
        g.add_argument("--config", metavar="RIG.toml", default=None,
                       help="rig config naming a URDF and its roles (see 'gimbalpin config "
                            "--template'; default: the bundled rig)")
        g.add_argument("--urdf", metavar="PATH", default=None,
                       help="rig URDF with the default rig's joint and frame names")

    p = sub.add_parser(
        "demo", help="the main job on the bundled rig and a built-in scenario",
        description="Load the rig, solve the stabilizer for a built-in flight state, and print "
        "the camera pose and twist, the point's camera-frame velocity, and the difference "
        "between Pinocchio and the note's hand derivation.",
        epilog=FRAMES_HELP, formatter_class=fmt,
    )
    add_urdf(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "velocity", help="camera twist and a point's camera-frame velocity for a state file",
        description="Read a state file (JSON: body pose and velocity, gimbal angles and rates, "
        "a world point) and print the camera pose, its twist, and the point's position and "
        "velocity in the camera and optical frames, with the hand derivation beside Pinocchio.",
        epilog=FRAMES_HELP + "\n\nstate file:\n  " + _STATE_FILE_HELP, formatter_class=fmt,
    )
    p.add_argument("state", metavar="STATE.json", help="the state file")
    add_urdf(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_velocity)

    p = sub.add_parser(
        "check", help="compare Pinocchio, the hand derivation, the adjoint route and finite "
                      "differences",
        description="Draw random states (distribution: gimbalpin.check.sample_scenarios) and "
        "report, per quantity, the worst difference between the routes (pinocchio, the note's "
        "closed form where it applies, the slides' adjoint composition) and against 5-point "
        "central finite differences along the exact motion. Exit code 1 if any difference "
        "exceeds its tolerance (routes 1e-12, finite differences 1e-7, scaled by max(1, |x|)).",
        epilog=FRAMES_HELP, formatter_class=fmt,
    )
    p.add_argument("--samples", type=_positive_int, default=1000, metavar="N",
                   help="number of random states (default 1000)")
    p.add_argument("--seed", type=_int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_urdf(p)
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser(
        "view", help="see the rig, camera, point and velocities in a browser (meshcat)",
        description="Draw the rig, the frames W, B, S, C, the point, the camera frustum and "
        "arrows for the camera's velocity and angular velocity and the point's velocity "
        "relative to the camera (colours: README, 'Viewer'). Without STATE.json: a built-in "
        "manoeuvre, animated. Without --html: starts a meshcat server on 127.0.0.1, prints "
        "its URL and serves until Ctrl-C. With --html: writes one self-contained HTML file "
        "that opens offline. Needs gimbalpin[viz].",
        epilog=FRAMES_HELP, formatter_class=fmt,
    )
    p.add_argument("state", metavar="STATE.json", nargs="?", help="a state file (optional)")
    add_urdf(p)
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained HTML file")
    p.add_argument("--host", default="127.0.0.1",
                   help="address the server listens on (default 127.0.0.1, loopback only)")
    p.add_argument("--port", type=_positive_int, default=None,
                   help="web port (default: the first free one from 7000)")
    p.add_argument("--static", action="store_true", help="no animation, even without a state")
    p.add_argument("--eye", type=_floats(3), metavar="X,Y,Z",
                   help="viewer camera position in W [m] (default: behind the body)")
    p.add_argument("--target", type=_floats(3), metavar="X,Y,Z",
                   help="point the viewer camera looks at, in W [m]")
    p.set_defaults(func=_cmd_view)

    p = sub.add_parser(
        "replay", help="replay a PX4 flight log: the point's camera-frame velocity and pixel track",
        description="Read a PX4 ULog (vehicle_attitude, vehicle_angular_velocity, "
        "vehicle_local_position; needs pyulog), resample it onto one time base (linear "
        "interpolation of positions, velocities and rates, slerp of attitudes), convert NED/FRD "
        "to gimbalpin's z-up frames, and write per sample the camera twist, the point's "
        "position and velocity in C and its pixel track (CSV; columns: gimbalpin.replay).",
        epilog=FRAMES_HELP, formatter_class=fmt,
    )
    p.add_argument("log", metavar="LOG.ulg", help="a PX4 ULog file")
    p.add_argument("--point", type=float, nargs=3, metavar=("X", "Y", "Z"), required=True,
                   help="the world point W_p_i [m] (z up, x east, y north of the log's origin)")
    add_urdf(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--gimbal", type=_floats(2), metavar="YAW,PITCH", default=(0.0, 0.6),
                   help="fixed gimbal yaw, pitch [rad] relative to S (default 0,0.6)")
    g.add_argument("--gimbal-from-log", action="store_true",
                   help="take the gimbal from the log's gimbal_device_attitude_status")
    p.add_argument("--rate", type=float, default=50.0, help="resampling rate [Hz] (default 50)")
    p.add_argument("--out", metavar="OUT.csv", required=True, help="the results CSV")
    p.add_argument("--plot", metavar="OUT.png", help="also draw the results (needs matplotlib)")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser(
        "series", help="a time series of states (CSV) in, camera twist and pixel track out",
        description="Read states over time from a CSV (columns: t, x, y, z, qx, qy, qz, qw, vx, "
        "vy, vz, wx, wy, wz, gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate; "
        "W z-up, B_omega_B in the body) and write the replay columns per sample.",
        epilog=FRAMES_HELP, formatter_class=fmt,
    )
    p.add_argument("states", metavar="STATES.csv")
    p.add_argument("--point", type=float, nargs=3, metavar=("X", "Y", "Z"), required=True,
                   help="the world point W_p_i [m]")
    add_urdf(p)
    p.add_argument("--out", metavar="OUT.csv", required=True)
    p.add_argument("--plot", metavar="OUT.png", help="also draw the results (needs matplotlib)")
    p.set_defaults(func=_cmd_series)

    p = sub.add_parser(
        "bench", help="the benchmark suite (ratios against baselines measured in the same run)",
        description="Time the single-state pipeline, many points per state and the batch path "
        "over states, each against a baseline measured in the same run (raw Pinocchio calls, "
        "a memory copy, a Python loop), with medians over repeats; print a table, and write "
        "JSON and a log-log plot if asked. Fails only if a path disagrees with its reference.",
        formatter_class=fmt,
    )
    p.add_argument("--quick", action="store_true", help="a few seconds (smaller N), for CI")
    p.add_argument("--json", metavar="OUT.json", help="write the report as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="write a log-log plot (needs matplotlib)")
    p.add_argument("--compare", metavar="RECORDED.json",
                   help="print each ratio beside the one recorded in this earlier report")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser(
        "config", help="print the bundled rig's config as a template",
        description="Print a rig config (TOML): the bundled default rig's, as a template to "
        "copy next to your URDF and edit. With --check, load a config and describe the rig.",
        formatter_class=fmt,
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--template", action="store_true", help="print the template")
    g.add_argument("--check", metavar="RIG.toml", help="load a config and describe its rig")
    p.set_defaults(func=_cmd_config)

    p = sub.add_parser("urdf", help="build a rig URDF, or attach a gimbal to a UAV URDF",
                       description="Write a rig URDF and its config (needs gimbalpin[urdf]).",
                       formatter_class=fmt)
    usub = p.add_subparsers(dest="urdf_command", metavar="ACTION", parser_class=_Parser)
    usub.required = True
    b = usub.add_parser("build", help="a whole rig from parameters",
                        description="Write OUT/NAME.urdf (quadrotor body, stabilizer, gimbal, "
                        "camera, primitive visuals) and OUT/NAME.toml.", formatter_class=fmt,
                        epilog=FRAMES_HELP)
    _add_gimbal_args(b, body=True)
    b.set_defaults(func=_cmd_urdf_build)
    a = usub.add_parser("attach", help="add a stabilizer and gimbal to an existing UAV URDF",
                        description="Read UAV.urdf, add the stabilizer and gimbal at link LINK, "
                        "keep everything else as it was, and write OUT/NAME.urdf and "
                        "OUT/NAME.toml.", formatter_class=fmt, epilog=FRAMES_HELP)
    a.add_argument("uav", metavar="UAV.urdf", help="the UAV's URDF")
    a.add_argument("--at", metavar="LINK", required=True, help="the link to mount the gimbal on")
    _add_gimbal_args(a, body=False)
    a.set_defaults(func=_cmd_urdf_attach)
    return parser


def _floats(n: int) -> Any:
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers, got "
                                             f"{text!r}") from None
        if len(vals) != n or not all(np.isfinite(vals)):
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated finite numbers, "
                                             f"got {text!r}")
        return vals
    return parse


def _add_gimbal_args(p: argparse.ArgumentParser, body: bool) -> None:
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument("--name", default="rig", help="file names NAME.urdf and NAME.toml (default rig)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--stabilizer-offset", type=_floats(3), metavar="X,Y,Z",
                   help="S's origin in the mount link [m] (default 0.12,-0.03,-0.09)")
    p.add_argument("--order", choices=("roll-pitch", "pitch-roll"), default="roll-pitch",
                   help="stabilizer joint order from the body (default roll-pitch, the note's)")
    p.add_argument("--camera-offset", type=_floats(3), metavar="X,Y,Z",
                   help="camera origin on the gimbal pitch link [m] (default 0,0,0)")
    p.add_argument("--camera-rpy", type=_floats(3), metavar="R,P,Y",
                   help="camera rotation on the gimbal pitch link [rad] (default 0,0,0)")
    p.add_argument("--yaw-limits", type=_floats(2), metavar="LO,HI",
                   help="gimbal yaw limits [rad] (default -2.88,2.88 = +-165 deg); write "
                        "--yaw-limits=-2,2 when the first is negative")
    p.add_argument("--pitch-limits", type=_floats(2), metavar="LO,HI",
                   help="gimbal pitch limits [rad], positive down (default -0.524,2.094)")
    p.add_argument("--masses", type=_floats(3), metavar="STAB,YAW,CAM",
                   help="masses of each stabilizer link, the yaw link, the camera [kg]")
    p.add_argument("--camera-size", type=_floats(3), metavar="X,Y,Z",
                   help="camera box [m] (default 0.06,0.07,0.04)")
    p.add_argument("--prefix", default="", help="prefix of every added joint and link name")
    if body:
        p.add_argument("--body-mass", type=float, help="body mass [kg] (default 1.5)")
        p.add_argument("--body-size", type=_floats(3), metavar="X,Y,Z",
                       help="hull box [m] (default 0.2,0.12,0.07)")
        p.add_argument("--arm-span", type=float, help="centre-to-rotor distance [m] (0.23)")
        p.add_argument("--rotor-radius", type=float, help="rotor radius [m] (0.115)")


def _gimbal_params(args: argparse.Namespace) -> Any:
    from .urdf_tools import GimbalParams

    kw: dict[str, Any] = {"stabilizer_order": args.order, "prefix": args.prefix}
    for arg, key in (("stabilizer_offset", "stabilizer_offset"),
                     ("camera_offset", "camera_offset"), ("camera_rpy", "camera_rpy"),
                     ("yaw_limits", "yaw_limits"), ("pitch_limits", "pitch_limits"),
                     ("camera_size", "camera_size"), ("body_mass", "body_mass"),
                     ("body_size", "body_size"), ("arm_span", "arm_span"),
                     ("rotor_radius", "rotor_radius")):
        value = getattr(args, arg, None)
        if value is not None:
            kw[key] = value
    if args.masses is not None:
        kw["stabilizer_mass"], kw["gimbal_mass"], kw["camera_mass"] = args.masses
    return GimbalParams(**kw)


_STATE_FILE_HELP = (
    '{"body": {"position": [..], "rpy": [r, p, y] | "quaternion": [x, y, z, w], '
    '"linear_velocity": [..], "angular_velocity": [..]},\n   "gimbal": {"yaw": a, "pitch": b, '
    '"yaw_rate": ad, "pitch_rate": bd},\n   "point": {"position": [..], "velocity": [..]}}'
)


# ---------------------------------------------------------------------- commands
def _load_rig(args: argparse.Namespace) -> Any:
    from .rig import Rig

    if getattr(args, "config", None):
        return Rig.from_config(args.config)
    if getattr(args, "urdf", None):
        return Rig.from_urdf(args.urdf)
    return Rig.default()


def _evaluate(rig: Any, scenario: Any) -> dict[str, Any]:
    """Everything ``velocity`` and ``demo`` report, as the documented JSON object."""
    from . import derivation
    from .kinematics import camera_motion
    from .points import point_position, point_velocity

    st = scenario.state
    m = camera_motion(rig, st)
    cam = m.camera
    out: dict[str, Any] = {
        "camera": {
            "frame": cam.name,
            "position": cam.p_f_w.tolist(),
            "rotation": cam.R_wf.tolist(),
            "twist_local": {"linear": cam.twist_local[:3].tolist(),
                            "angular": cam.twist_local[3:].tolist()},
            "twist_world": {"linear": cam.twist_local_world_aligned[:3].tolist(),
                            "angular": cam.twist_local_world_aligned[3:].tolist()},
            "twist_spatial": {"linear": cam.twist_world[:3].tolist(),
                              "angular": cam.twist_world[3:].tolist()},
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
        "stabilizer": {
            "roll": float(m.q[rig.joints["stabilizer_roll"].idx_q]),
            "pitch": float(m.q[rig.joints["stabilizer_pitch"].idx_q]),
            "roll_rate": float(m.v[rig.joints["stabilizer_roll"].idx_v]),
            "pitch_rate": float(m.v[rig.joints["stabilizer_pitch"].idx_v]),
            "angular_velocity_world": m.stabilizer.omega_f_w.tolist(),
        },
        "units": "m, m/s, rad/s; twist_local in C; twist_world = velocity of C's origin and "
                 "angular velocity in W axes (Pinocchio LOCAL_WORLD_ALIGNED); twist_spatial = "
                 "Pinocchio WORLD (linear part: velocity of the point at W's origin)",
    }
    from .optics import Intrinsics, image_motion

    intr = Intrinsics.from_mapping(rig.settings.camera)
    im = image_motion(m, scenario.p_i_w, scenario.v_i_w, intr)
    behind = bool(im.behind[0])

    def seen(a: np.ndarray) -> Any:  # JSON has no NaN: null where the point is behind
        return None if behind else a.tolist()

    out["image"] = {
        "intrinsics": intr.as_dict(),
        "intrinsics_source": "config" if rig.settings.camera else "default (84 deg, 1920x1080)",
        "pixel": seen(im.uv[0]), "pixel_velocity": seen(im.uv_dot[0]),
        "normalized": seen(im.xy[0]), "normalized_velocity": seen(im.xy_dot[0]),
        "depth": float(im.depth[0]), "depth_rate": float(im.depth_rate[0]),
        "behind_camera": behind, "outside_image": bool(im.outside[0]),
        "interaction_matrix": seen(im.interaction[0]),
        "units": "px, px/s; normalized = (X/Z, Y/Z) in O; interaction matrix for [v; omega] "
                 "of O in O",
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


def _vec(v: Sequence[float], unit: str) -> str:
    return "[" + ", ".join(f"{x:+10.5f}" for x in v) + f"] {unit}"


def _format_result(res: dict[str, Any]) -> str:
    c, p = res["camera"], res["point"]
    lines = [
        f"camera frame C ({c['frame']}):",
        f"  position in W, W_p_C        {_vec(c['position'], 'm')}",
        "  rotation R_WC (C to W)      " + _vec(c["rotation"][0], ""),
        "                              " + _vec(c["rotation"][1], ""),
        "                              " + _vec(c["rotation"][2], ""),
        f"  twist in C (LOCAL)      v   {_vec(c['twist_local']['linear'], 'm/s')}",
        f"                          w   {_vec(c['twist_local']['angular'], 'rad/s')}",
        f"  twist in W axes (LWA)   v   {_vec(c['twist_world']['linear'], 'm/s')}",
        f"                          w   {_vec(c['twist_world']['angular'], 'rad/s')}",
        "stabilizer: roll joint {:+.5f} rad at {:+.5f} rad/s, pitch joint {:+.5f} rad at "
        "{:+.5f} rad/s".format(res["stabilizer"]["roll"], res["stabilizer"]["roll_rate"],
                               res["stabilizer"]["pitch"], res["stabilizer"]["pitch_rate"]),
        f"point i at W_p_i {_vec(p['position_world'], 'm')}, "
        f"moving {_vec(p['velocity_world'], 'm/s')}:",
        f"  in C:  C_p_i    {_vec(p['position_camera'], 'm')}",
        f"         C_pdot_i {_vec(p['velocity_camera'], 'm/s')}",
        f"  in O:  O_p_i    {_vec(p['position_optical'], 'm')}",
        f"         O_pdot_i {_vec(p['velocity_optical'], 'm/s')}",
    ]
    h = res["hand_derivation"]
    if h.get("applies"):
        lines += [
            f"hand derivation (note eq. 18): C_pdot_i {_vec(h['velocity_camera'], 'm/s')}",
            f"max |Pinocchio - hand derivation| over R_WC, W_p_C, omega_C, v_C, C_p_i, "
            f"C_pdot_i: {res['max_abs_difference']:.3e}  (Remark 1 residual "
            f"{h['remark1_residual']:.1e})",
        ]
    else:
        lines.append(f"hand derivation: does not apply ({h['reason']})")
    return "\n".join(lines)


def _cmd_demo(args: argparse.Namespace) -> int:
    from .scenario import demo_scenario

    rig = _load_rig(args)
    sc = demo_scenario()
    st = sc.state
    rpy = np.degrees(st.rpy)
    print(rig.describe())
    print()
    print("scenario (built in): body at " + _vec(st.p_b_w, "m") + ",")
    print(f"  roll {rpy[0]:+.1f} deg, pitch {rpy[1]:+.1f} deg, yaw {rpy[2]:+.1f} deg; "
          "v " + _vec(st.v_b_w, "m/s") + "; omega_B " + _vec(st.omega_b_b, "rad/s"))
    print(f"  gimbal yaw {np.degrees(st.alpha):+.1f} deg at {st.alpha_dot:+.2f} rad/s, "
          f"pitch {np.degrees(st.beta):+.1f} deg at {st.beta_dot:+.2f} rad/s")
    print()
    print(_format_result(_evaluate(rig, sc)))
    return 0


def _cmd_velocity(args: argparse.Namespace) -> int:
    from .scenario import load_scenario

    sc = load_scenario(args.state)
    rig = _load_rig(args)
    res = _evaluate(rig, sc)
    print(json.dumps(res, indent=2) if args.json else _format_result(res))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .check import run_check, sample_scenarios

    rig = _load_rig(args)
    report = run_check(rig, sample_scenarios(rig, args.samples, args.seed), seed=args.seed)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(f"gimbalpin check: {report.samples} random states (seed {report.seed}), routes "
              f"{', '.join(report.routes)} and finite differences")
        print(report.format_table())
        print("all differences within tolerance" if report.passed
              else "SOME DIFFERENCES EXCEED THEIR TOLERANCE")
    return 0 if report.passed else 1


def _build_view(rig: Any, args: argparse.Namespace, zmq_url: str | None) -> Any:
    """Draw the scene of ``view`` into a visualizer (recording, or on a server)."""
    import contextlib
    import io

    from .viz.meshcat_layer import RigView, new_visualizer
    from .viz.scene import builtin_manoeuvre, default_view, scene_frame, view_scenario

    if args.state:
        from .scenario import load_scenario

        sc, animate = load_scenario(args.state), False
    else:
        sc, animate = view_scenario(), not args.static
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; we print ours
        vis = new_visualizer(zmq_url)
    first = scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w)
    depth = first.point_depth if np.isfinite(first.point_depth) else 1.5
    view = RigView(vis, rig, frustum_depth=float(np.clip(depth, 0.5, 5.0)))
    if animate:
        fps = 25.0
        frames = [(t, scene_frame(rig, s, sc.p_i_w, sc.v_i_w))
                  for t, s in builtin_manoeuvre(6.0, fps)]
        view.animate(frames, fps)
    else:
        view.show(first)
    target, eye = default_view(sc.state, sc.p_i_w)
    view.set_view(args.target if args.target is not None else target,
                  args.eye if args.eye is not None else eye)
    return view


def _cmd_view(args: argparse.Namespace) -> int:
    import time

    rig = _load_rig(args)
    if args.state:  # validate before anything starts
        from .scenario import load_scenario

        load_scenario(args.state)
    if args.html:
        view = _build_view(rig, args, None)
        path = view.write_html(args.html)
        print(f"wrote {path} (self-contained; open it in a browser, no network needed)")
        return 0
    from .viz.server import ViewerServer

    with ViewerServer(host=args.host, port=args.port) as server:
        _build_view(rig, args, server.zmq_url)
        print(f"meshcat viewer at {server.web_url} (listening on {args.host} only); "
              "Ctrl-C to stop", flush=True)
        try:
            while server.process is not None and server.process.poll() is None:
                time.sleep(0.2)
        except KeyboardInterrupt:
            print("stopped", flush=True)
            return 0
    print("gimbalpin view: the viewer server ended", file=sys.stderr)
    return 3


def _finish_track(rig: Any, series: Any, args: argparse.Namespace) -> int:
    from .optics import Intrinsics
    from .replay import track, write_results_csv

    intr = Intrinsics.from_mapping(rig.settings.camera)
    results = track(rig, series, args.point, intr, progress=sys.stderr.isatty())
    path = write_results_csv(args.out, series, results)
    shown = int(np.sum(~results["outside"].astype(bool)))
    print(f"wrote {path}: {len(series.t)} samples over {series.t[-1]:.1f} s; the point is in "
          f"the image in {shown} of them")
    if args.plot:
        from .plots import plot_track

        print(f"wrote {plot_track(series, results, intr, args.plot)}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from .replay import read_px4_log

    rig = _load_rig(args)
    if args.gimbal_from_log:
        from .replay import gimbal_from_log

        series = gimbal_from_log(args.log, read_px4_log(args.log, rate=args.rate))
    else:
        series = read_px4_log(args.log, rate=args.rate, gimbal=args.gimbal)
    return _finish_track(rig, series, args)


def _cmd_series(args: argparse.Namespace) -> int:
    from .replay import read_states_csv

    rig = _load_rig(args)
    return _finish_track(rig, read_states_csv(args.states), args)


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    argv = ["--quick"] if args.quick else []
    for flag in ("json", "plot", "compare"):
        value = getattr(args, flag)
        if value:
            argv += [f"--{flag}", value]
    return bench_main(argv)


def _cmd_config(args: argparse.Namespace) -> int:
    if args.template:
        from .config import config_template

        print(config_template(), end="")
        return 0
    from .rig import Rig

    print(Rig.from_config(args.check).describe())
    return 0


def _check_written(urdf_path: Any, cfg_path: Any) -> str:
    """Load what was written, as a user would, and describe it (a broken build fails here)."""
    from .rig import Rig

    rig = Rig.from_config(cfg_path)
    return f"wrote {urdf_path} and {cfg_path}\n{rig.describe()}"


def _cmd_urdf_build(args: argparse.Namespace) -> int:
    from .urdf_tools import build_rig, write_rig

    text, settings = build_rig(_gimbal_params(args), name=args.name)
    paths = write_rig(text, settings, args.out, args.name, overwrite=args.force,
                      header="rig config written by 'gimbalpin urdf build'")
    print(_check_written(*paths))
    return 0


def _cmd_urdf_attach(args: argparse.Namespace) -> int:
    from .urdf_tools import attach_gimbal, write_rig

    text, settings = attach_gimbal(args.uav, args.at, _gimbal_params(args))
    paths = write_rig(text, settings, args.out, args.name, overwrite=args.force,
                      header=f"rig config written by 'gimbalpin urdf attach' from {args.uav}")
    print(_check_written(*paths))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        return int(args.func(args))
    except GimbalpinError as exc:
        print(f"gimbalpin {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gimbalpin {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line, unless asked for the traceback
        if os.environ.get("GIMBALPIN_DEBUG"):
            traceback.print_exc()
        print(f"gimbalpin {args.command}: internal error: {type(exc).__name__}: "
              f"{_one_line(exc)} (please report it; GIMBALPIN_DEBUG=1 shows a traceback)",
              file=sys.stderr)
        return 3


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
