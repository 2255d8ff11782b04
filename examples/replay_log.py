"""Replay a real PX4 flight: where a ground mark moves in the gimbal camera's image.

Reads a ULog (the two in ../shared/data/px4 by default), resamples it at 50 Hz, and writes the
camera twist, the mark's camera-frame velocity and its pixel track per sample, as CSV and as a
plot (needs `pip install "gimbalpin[replay,plot]"`).

Run:  python examples/replay_log.py [LOG.ulg] [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import gimbalpin as gp
from gimbalpin.flight.plots import plot_track
from gimbalpin.flight.replay import evaluate_series, read_px4_log, write_results_csv
from gimbalpin.motion.optics import DEFAULT_INTRINSICS

LOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "px4" / "sample_log_small.ulg"


def main(log: Path, out_dir: Path) -> None:
    rig = gp.Rig.default()
    series = read_px4_log(log, rate=50.0, gimbal=(0.0, 0.6))   # gimbal 34 deg down, ahead
    mark = series.states.p_b_w[0] + [5.0, 5.0, -series.states.p_b_w[0][2]]  # on the ground
    results = evaluate_series(rig, series, mark)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = write_results_csv(out_dir / "replay.csv", series, results)
    png = plot_track(series, results, DEFAULT_INTRINSICS, out_dir / "replay.png")
    seen = ~results["image_outside_image"].astype(bool)
    print(f"{log.name}: {len(series.t)} samples over {series.t[-1]:.1f} s, the mark in view in "
          f"{int(seen.sum())}; wrote {csv} and {png}")
    if seen.any():
        speed = np.hypot(results["image_pixel_velocity_u"][seen],
                         results["image_pixel_velocity_v"][seen])
        print(f"pixel speed while in view: median {np.median(speed):.1f} px/s, "
              f"max {speed.max():.1f} px/s")


if __name__ == "__main__":
    log = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].endswith(".ulg") else LOG
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(tempfile.mkdtemp())
    main(log, out)
