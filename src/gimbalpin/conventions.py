"""Conventions of gimbalpin, as constants.

The prose of the conventions (frames W, B, S, C, O; the naming rule ``<quantity>_<of>_<in>``;
quaternion orders; twist order [v; omega]; units) is written once, in the README section
"Frames and conventions". This module holds the few numbers that follow from it, so that no other
file writes them again.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEFAULT_RIG_NAMES",
    "QUATERNION_NORM_TOLERANCE",
    "ROTATION_TOLERANCE",
    "R_CO_OPTICAL",
    "R_ENU_NED",
    "R_FLU_FRD",
]

#: Rotation from the ROS optical frame O (z forward, x right, y down) to the camera frame C
#: (x forward = optical axis, y left, z up): ``p_C = R_CO_OPTICAL @ p_O``. It equals the URDF
#: origin rpy (-pi/2, 0, -pi/2) of the default rig's ``camera_optical_frame``.
R_CO_OPTICAL = np.array(
    [
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
    ]
)
R_CO_OPTICAL.setflags(write=False)

#: PX4's frames to gimbalpin's: world NED (x north, y east, z down) to W (x east, y north, z
#: up): ``p_w = R_ENU_NED @ p_ned``; body FRD (x forward, y right, z down) to B (x forward,
#: y left, z up): ``v_b = R_FLU_FRD @ v_frd``. Both are their own inverses.
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_ENU_NED.setflags(write=False)
R_FLU_FRD = np.diag([1.0, -1.0, -1.0])
R_FLU_FRD.setflags(write=False)

#: A quaternion whose norm differs from 1 by at most this is normalised; beyond it, refused.
QUATERNION_NORM_TOLERANCE = 1e-6

#: A matrix M with max|M^T M - I| at most this (and det M > 0) is accepted as a rotation and
#: projected onto SO(3); beyond it, refused.
ROTATION_TOLERANCE = 1e-6

#: Role -> name in the default rig ``urdf/uav_gimbal.urdf``. These names are public interface.
DEFAULT_RIG_NAMES = {
    "base_link": "base_link",
    "stabilizer_roll": "stabilizer_roll",
    "stabilizer_pitch": "stabilizer_pitch",
    "stabilizer_frame": "stabilizer_link",
    "gimbal_yaw": "gimbal_yaw",
    "gimbal_pitch": "gimbal_pitch",
    "camera_frame": "camera_link",
    "optical_frame": "camera_optical_frame",
}
