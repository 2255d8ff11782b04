"""Build a rig of your own, write its URDF and config, and compute a point's velocity from it.

The rig: pitch joint outermost in the stabilizer, and the camera mounted 3 cm forward of the
gimbal pitch axis, tilted 10 deg down on its mount.

Run:  python examples/custom_rig.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import gimbalpin as gp
from gimbalpin.model.build import GimbalParams, build_rig, write_rig
from gimbalpin.routes.check import run_check, sample_scenarios


def main(out_dir: str) -> None:
    params = GimbalParams(
        stabilizer_offset=(0.10, 0.0, -0.11),        # S in B [m]
        stabilizer_order="pitch-roll",                # pitch joint nearer the body
        camera_offset=(0.03, 0.0, 0.0),               # C on the gimbal pitch link [m]
        camera_rpy=(0.0, np.radians(10.0), 0.0),      # [rad]
        yaw_limits=(-np.pi, np.pi), pitch_limits=(-0.5, 1.8),
    )
    urdf_text, settings = build_rig(params, name="my_quad")
    urdf_path, config_path = write_rig(urdf_text, settings, out_dir, "my_quad", overwrite=True)
    print(f"wrote {urdf_path} and {config_path}")

    rig = gp.Rig.from_config(config_path)             # what a user of the files does
    print(rig.describe())
    state = gp.State.from_rpy([0, 0, 40], np.radians([4.0, -3.0, 90.0]),
                              linear_velocity=[0.0, 10.0, 0.0], angular_velocity=[0.1, 0.0, 0.2],
                              gimbal_yaw=0.0, gimbal_pitch=np.radians(60.0), gimbal_pitch_rate=0.2)
    motion = gp.camera_motion(rig, state)
    point = [5.0, 30.0, 0.0]
    print("C_pdot_i =", np.round(gp.point_velocity(motion, point), 4), "m/s")
    report = run_check(rig, sample_scenarios(rig, 200, seed=0))
    print(f"check on 200 random states: {'passed' if report.passed else 'FAILED'}; "
          f"routes {report.routes}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else str(Path(tempfile.mkdtemp()) / "rig"))
