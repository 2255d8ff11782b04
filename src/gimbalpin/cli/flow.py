"""``gimbalpin flow STATE.json``: the image velocity of every pixel, its parts and its blur.

The scene is a depth image (``--depth``: a float ``.npy`` in metres or a 16-bit PNG in
millimetres) or the ground plane z = H (``--ground-height``). Outputs are written only when
everything succeeded, each through a temporary file and a rename (never a half file).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputFileError, InvalidInputError, MissingDependencyError
from .common import FMT, FRAMES_HELP, add_rig_options, load_rig, vec

__all__ = ["register", "run", "summarize"]

EPILOG = """\
the flow (README, "Image motion over the whole frame"): pixel (u, v) = (j, i) of the depth
  image sees P = Z (x, y, 1) in the optical frame O (z forward, x right, y down), x = (u-cx)/fx,
  y = (v-cy)/fy; with the twist [v; omega] of O in O,
    udot = fx (x vz - vx)/Z + fx (x y wx - (1 + x^2) wy + y wz)      [px/s]
    vdot = fy (y vz - vy)/Z + fy ((1 + y^2) wx - x y wy - x wz)
  the first terms are the translational part, the others the rotational part (depth-free).
  NaN (JSON null) where the depth is 0, negative or not finite.
--out FLOW.npz holds: flow, rotational, translational (H, W, 2) [px/s], depth (H, W) [m],
  blur (H, W) [px] with --exposure, intrinsics [fx, fy, cx, cy], twist_optical (6,)."""


def register(sub: Any) -> None:
    """Add the ``flow`` command."""
    p = sub.add_parser(
        "flow", help="the flow field of every pixel (a depth image or a ground plane), blur",
        description="Compute the image velocity [px/s] of the static scene behind every pixel "
        "of the rig's camera for one state (the state file's point, if any, is not used): "
        "the flow field, its rotational and translational parts, their speeds, and the motion "
        "blur of an exposure.",
        epilog=EPILOG + "\n\n" + FRAMES_HELP, formatter_class=FMT,
    )
    p.add_argument("state", metavar="STATE.json", help="the state file (see 'velocity --help')")
    scene = p.add_mutually_exclusive_group(required=True)
    scene.add_argument("--ground-height", type=float, metavar="H",
                       help="the scene is the ground plane z = H in W [m]")
    scene.add_argument("--depth", metavar="DEPTH",
                       help="the scene's z-depth image: a float .npy [m] or a 16-bit PNG [mm] "
                            "of the camera's size")
    p.add_argument("--exposure", type=float, metavar="S",
                   help="exposure time [s]: report the motion blur [px]")
    p.add_argument("--out", metavar="FLOW.npz", help="write the arrays (see below)")
    p.add_argument("--plot", metavar="FLOW.png",
                   help="draw the flow and its two parts (needs matplotlib)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_rig_options(p)
    p.set_defaults(func=run)


def _check_output(path: str, what: str) -> None:
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise InputFileError(path, f"cannot write {what}: the folder {folder} does not exist")


def _stats(speed: np.ndarray) -> dict[str, float | None]:
    ok = speed[np.isfinite(speed)]
    if not ok.size:
        return {"max": None, "median": None, "mean": None}
    return {"max": float(ok.max()), "median": float(np.median(ok)), "mean": float(ok.mean())}


def _speed(f: np.ndarray, valid: np.ndarray) -> np.ndarray:
    s = np.hypot(f[..., 0].astype(float), f[..., 1].astype(float))
    s[~valid] = np.nan
    return s


def summarize(motion: Any, k: Any, depth: np.ndarray, flow: np.ndarray, parts: Any,
              blur: Any, source: str) -> dict[str, Any]:
    """The JSON summary of ``flow``.

    Speeds [px/s] over the pixels with a valid depth; null where undefined, never NaN.
    """
    valid = np.isfinite(flow).all(axis=-1)
    total = _speed(flow, valid)
    worst = None
    if valid.any():
        i, j = np.unravel_index(int(np.nanargmax(total)), total.shape)
        worst = [int(j), int(i)]
    stats = _stats(total)
    top = stats["max"]
    twist = motion.optical.twist_local
    return {
        "scene": source,
        "image": {"width": k.width, "height": k.height, "pixels": int(valid.size),
                  "valid_pixels": int(valid.sum())},
        "intrinsics": k.as_dict(),
        "optical_twist_local": {"linear": twist[:3].tolist(), "angular": twist[3:].tolist()},
        "speed": {"flow": stats, "rotational": _stats(_speed(parts.rotational, valid)),
                  "translational": _stats(_speed(parts.translational, valid)),
                  "worst_pixel": worst},
        "exposure_for_one_pixel": (1.0 / top) if top else None,
        "blur": None if blur is None else blur.summary(),
        "units": "speeds px/s over the pixels with a valid depth; blur px; exposure s; "
                 "speed_for_one_pixel m/s (the camera's speed, direction and rates kept); "
                 "pixels (u, v); twist [v; omega] of O in O [m/s; rad/s]",
    }


def _text(s: dict[str, Any]) -> str:
    def num(x: Any, unit: str) -> str:
        return "undefined" if x is None else f"{x:.4g} {unit}"

    sp = s["speed"]
    lines = [f"scene: {s['scene']}; {s['image']['valid_pixels']} of {s['image']['pixels']} "
             f"pixels ({s['image']['width']}x{s['image']['height']}) have a valid depth",
             f"twist of O in O: v {vec(s['optical_twist_local']['linear'], 'm/s')}",
             f"                 w {vec(s['optical_twist_local']['angular'], 'rad/s')}"]
    for name in ("flow", "rotational", "translational"):
        st = sp[name]
        lines.append(f"{name + ' speed:':<21} max {num(st['max'], 'px/s')}, median "
                     f"{num(st['median'], 'px/s')}")
    lines.append(f"worst pixel (u, v): {sp['worst_pixel']}; one pixel of blur at an exposure "
                 f"of {num(s['exposure_for_one_pixel'], 's')}")
    b = s["blur"]
    if b is not None:
        speed = b["speed_for_one_pixel"]
        at = (f"the worst pixel blurs by one pixel at a camera speed of {speed:.4g} m/s"
              if speed is not None else
              f"no camera speed for one pixel of blur: {b['speed_for_one_pixel_reason']}")
        lines.append(f"blur at {b['exposure']:g} s: max {num(b['max'], 'px')}, median "
                     f"{num(b['median'], 'px')}; {at}")
    return "\n".join(lines)


def _write_npz(path: str, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())


def run(args: argparse.Namespace) -> int:
    """Run ``flow``."""
    from ..inputs import as_scalar
    from ..motion.kinematics import camera_motion
    from ..scenario import load_scenario
    from ..sensor.blur import motion_blur
    from ..sensor.depth_files import load_depth
    from ..sensor.flow import flow_field, flow_parts
    from ..sensor.ground import ground_depth

    # everything that can fail before computing, fails first
    if args.plot:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise MissingDependencyError("--plot", "matplotlib", "plot") from None
        _check_output(args.plot, "the plot")
    if args.out:
        _check_output(args.out, "the arrays")
    if args.exposure is not None:
        exposure = as_scalar(args.exposure, "--exposure")
        if not exposure > 0:
            raise InvalidInputError("--exposure", "a positive exposure time [s]",
                                    repr(args.exposure))
    state = load_scenario(args.state, require_gimbal=True, require_point=False).state
    rig = load_rig(args)
    k = rig.intrinsics
    if args.depth is not None:
        depth = load_depth(args.depth, k)
        source = f"depth image {args.depth}"
    else:
        height = as_scalar(args.ground_height, "--ground-height")
        source = f"ground plane z = {height:g} m"
    motion = camera_motion(rig, state)
    if args.depth is None:
        depth = ground_depth(motion, height, k)
    flow = flow_field(motion, depth, k)
    parts = flow_parts(motion, depth, k)
    blur = motion_blur(parts, args.exposure) if args.exposure is not None else None
    summary = summarize(motion, k, depth, flow, parts, blur, source)
    text = json.dumps(summary, indent=2, allow_nan=False) if args.json else _text(summary)

    written: list[tuple[str, str]] = []  # (temporary, final)
    try:
        if args.out:
            arrays = {"flow": flow, "rotational": parts.rotational,
                      "translational": parts.translational, "depth": depth,
                      "intrinsics": np.array([k.fx, k.fy, k.cx, k.cy]),
                      "twist_optical": motion.optical.twist_local}
            if blur is not None:
                arrays["blur"] = blur.length
            tmp = _temporary(args.out)
            written.append((tmp, args.out))
            _write_npz(tmp, arrays)
        if args.plot:
            from ..sensor.flow_plot import plot_flow

            tmp = _temporary(args.plot)
            written.append((tmp, args.plot))
            plot_flow(parts, tmp, total=flow, title=f"gimbalpin flow: {source}")
        for tmp, final in written:
            os.replace(tmp, final)
    except OSError as exc:
        raise InputFileError(written[-1][1] if written else "", f"cannot be written "
                             f"({exc.strerror or exc})") from None
    finally:
        for tmp, _ in written:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    print(text)
    for _, final in written:
        if not args.json:
            print(f"wrote {final}")
    return 0


def _temporary(path: str) -> str:
    p = Path(path)
    return str(p.with_name(f".{p.name}.tmp-{os.getpid()}"))
