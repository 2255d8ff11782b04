"""The image motion of flat ground seen by the gimbal camera: the flow, its two parts, the blur.

    python examples/flow_field.py [OUT.png]

draws the README's figure (docs/img/flow.png) when given a path; the same as
``gimbalpin flow STATE.json --ground-height 0 --exposure 0.0005 --plot OUT.png``.
"""

import sys

import numpy as np

import gimbalpin as gp
from gimbalpin.sensor.blur import motion_blur
from gimbalpin.sensor.flow import flow_field, flow_parts
from gimbalpin.sensor.ground import ground_depth

rig = gp.Rig.default()
state = gp.State.from_rpy(position=[0, 0, 30], rpy=np.radians([10, 5, 40]),
                          linear_velocity=[6.13, 5.14, 0.5], angular_velocity=[0.05, -0.02, 0.15],
                          gimbal_yaw=np.radians(20), gimbal_pitch=np.radians(12),
                          gimbal_yaw_rate=0.3, gimbal_pitch_rate=-0.1)
motion = gp.camera_motion(rig, state)
depth = ground_depth(motion, height=0.0)   # (1080, 1920) z-depth [m]; NaN above the horizon
flow = flow_field(motion, depth)           # (1080, 1920, 2) [udot, vdot] px/s
parts = flow_parts(motion, depth)          # rotational (gyro) + translational (1/Z) parts
blur = motion_blur(parts, exposure=1 / 2000)

valid = np.isfinite(flow).all(axis=-1)
speed = np.linalg.norm(flow[valid], axis=-1)
print(f"{valid.sum()} of {valid.size} pixels see the ground (the rest is sky)")
print(f"flow of the ground pixels: max {speed.max():.0f} px/s, median {np.median(speed):.0f} px/s")
for name in ("rotational", "translational"):
    s = np.linalg.norm(getattr(parts, name)[valid], axis=-1)
    print(f"  {name} part: max {s.max():.0f} px/s, median {np.median(s):.0f} px/s")
one = ("at no camera speed (the rotation alone blurs more)" if blur.speed_for_one_pixel is None
       else f"at a camera speed of {blur.speed_for_one_pixel:.2f} m/s")
print(f"blur at 1/2000 s: max {blur.max:.2f} px at pixel {blur.worst_pixel}, median "
      f"{blur.median:.2f} px; one pixel at {blur.exposure_for_one_pixel * 1e3:.2f} ms, or {one}")
if len(sys.argv) > 1:
    from gimbalpin.sensor.flow_plot import plot_flow

    title = ("ground plane z = 0 seen from 30 m: drone at 8 m/s turning at 0.15 rad/s, gimbal "
             "12 deg down, panning at 0.3 rad/s")
    print(f"wrote {plot_flow(parts, sys.argv[1], total=flow, title=title)}")
