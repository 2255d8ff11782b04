"""A straight flyover of a target: what an ideal and a limited gimbal make of the same commands.

The bundled rig flies north, level, at 8 m/s and 30 m, straight over a ground target at the
origin halfway through 20 s (50 Hz). ``track`` aims at the target at 10 Hz (planning through
the nadir, where the exact aims would turn the yaw at 15.7 rad/s) and simulates two gimbals
following the commands, each two ways: angles only (held between commands) and angles plus
the feed-forward rates; the *ideal* gimbal turns as commanded, the *limited* one under the
rig config's ``[gimbal.dynamics]`` (120 deg/s, 360 deg/s^2, tau 0.1 s, 50 ms latency). Prints
the pixel errors and the time each axis was saturated, and writes OUT_DIR/flyover.png (needs
``pip install "gimbalpin[plot]"``; OUT_DIR default: a new temporary folder). Then the same
for the bundled 3-axis head (``uav_head3.toml``), over the target and 3 m beside it: the head
plans through the nadir by holding its yaw joint while the roll and pitch joints aim.

Run:  python examples/flyover.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import gimbalpin as gp
from gimbalpin.flight.series import FlightSeries
from gimbalpin.flight.track import STRATEGIES, track_flight
from gimbalpin.flight.track_plot import plot_tracking

HEIGHT, SPEED, DURATION, RATE = 30.0, 8.0, 20.0, 50.0


def flyover() -> FlightSeries:
    """North at SPEED [m/s], HEIGHT [m] up, over (0, 0, 0) at DURATION / 2 (W: x east, y north)."""
    t = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    n = len(t)
    p_b_w = np.column_stack([np.zeros(n), SPEED * (t - DURATION / 2), np.full(n, HEIGHT)])
    R_wb = gp.State.from_rpy([0, 0, 0], [0.0, 0.0, np.pi / 2]).R_wb  # nose north
    return FlightSeries(t, gp.StateBatch(p_b_w, R_wb, [0.0, SPEED, 0.0]))


def report(title: str, result) -> None:
    """Print a track's pixel errors (ideal, limited) and the time each axis was saturated."""
    s = result.summary()
    print(f"{title}: {s['samples']} samples, {s['commands']} commands; nadir plan "
          f"{s['nadir']['plans'] or 'none'}, fastest command yaw "
          f"{s['nadir']['max_joint_rate']['gimbal_yaw']:.3g} rad/s")
    for name in STRATEGIES:
        ideal, lim = s["pixel_error_ideal"][name], s["pixel_error"][name]
        sat = s["saturation"][name]
        print(f"  {name:12s} ideal p95 {ideal['p95']:7.3f} px, limited p95 {lim['p95']:7.3f} "
              f"px (median {lim['median']:.3f}); saturated: " + ", ".join(
                  f"{role} {v['rate_limited_s']:.2f} s rate, {v['acceleration_limited_s']:.2f}"
                  " s acceleration" for role, v in sat.items()))


def main(out_dir: Path) -> None:
    rig = gp.Rig.default()
    result = track_flight(rig, flyover(), [0.0, 0.0, 0.0])
    report(f"flyover at {HEIGHT:g} m and {SPEED:g} m/s, the bundled 2-axis rig", result)
    head = gp.Rig.from_config(Path(gp.__file__).parent / "urdf" / "uav_head3.toml")
    for east in (0.0, 3.0):  # the bundled 3-axis head, over the target and 3 m beside it
        report(f"the bundled 3-axis head, {east:g} m beside the target",
               track_flight(head, flyover(), [east, 0.0, 0.0]))
    out_dir.mkdir(parents=True, exist_ok=True)
    png = plot_tracking(result, out_dir / "flyover.png",
                        title=f"flyover at {HEIGHT:g} m, {SPEED:g} m/s: ideal (dotted) vs "
                              "limited gimbal")
    print(f"wrote {png}")


if __name__ == "__main__":
    if len(sys.argv) > 2:
        print("usage: python examples/flyover.py [OUT_DIR]", file=sys.stderr)
        sys.exit(2)
    main(Path(sys.argv[1]) if len(sys.argv) == 2 else Path(tempfile.mkdtemp()))
