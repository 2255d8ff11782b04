"""``gimbalpin demo``: the main job on the bundled rig and a built-in scenario."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import FMT, FRAMES_HELP, add_rig_options, load_rig, vec
from .velocity import evaluate, format_result

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``demo`` command."""
    p = sub.add_parser(
        "demo", help="the main job on the bundled rig and a built-in scenario",
        description="Load the rig, solve the stabilizer for a built-in flight state, and print "
        "the camera pose and twist, the point's camera-frame velocity, and the difference "
        "between Pinocchio and the note's hand derivation.",
        epilog=FRAMES_HELP, formatter_class=FMT,
    )
    add_rig_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``demo``."""
    from ..scenario import demo_scenario

    rig = load_rig(args)
    sc = demo_scenario()
    st = sc.state
    rpy = np.degrees(st.rpy)
    print(rig.describe())
    print()
    print("scenario (built in): body at " + vec(st.p_b_w, "m") + ",")
    print(f"  roll {rpy[0]:+.1f} deg, pitch {rpy[1]:+.1f} deg, yaw {rpy[2]:+.1f} deg; "
          "v " + vec(st.v_b_w, "m/s") + "; omega_B " + vec(st.omega_b_b, "rad/s"))
    print(f"  gimbal yaw {np.degrees(st.gimbal_yaw):+.1f} deg at {st.gimbal_yaw_rate:+.2f} "
          f"rad/s, pitch {np.degrees(st.gimbal_pitch):+.1f} deg at {st.gimbal_pitch_rate:+.2f} "
          "rad/s")
    print()
    print(format_result(evaluate(rig, sc)))
    return 0
