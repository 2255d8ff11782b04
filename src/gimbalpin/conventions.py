"""Conventions of gimbalpin, as constants.

The prose of the conventions (frames W, B, S, C, O; the naming rule ``<quantity>_<of>_<in>``;
quaternion orders; twist order [v; omega]; units) is written once, in the README section
"Frames and conventions". This module holds the numbers and names that follow from it, so that
no other file writes them again: the frames' constant matrices, tolerances, the rig's roles and
the vocabulary (one name per quantity across Python attributes, state files, JSON output, CSV
columns and the command line).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEFAULT_RIG_NAMES",
    "FRAME_ROLES",
    "HEAD3_ROLES",
    "JOINT_ROLES",
    "HEAD_RESULT_FIELDS",
    "RESULT_FIELDS",
    "STABILIZER_MODES",
    "STATE_FIELDS",
    "TWIST_REFERENCES",
    "ANGLE_IN_DEGREES_ABOVE",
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

#: An attitude or gimbal angle beyond this magnitude [rad] (2 pi) is surely in degrees: warned
#: (:class:`~gimbalpin.errors.GimbalpinWarning`), not refused (it is a valid angle).
ANGLE_IN_DEGREES_ABOVE = 2 * 3.141592653589793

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

#: The rig's roles (README, "Rig configs"): the four revolute joints and the four frames.
JOINT_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
FRAME_ROLES = ("base_link", "stabilizer_frame", "camera_frame", "optical_frame")
#: A 3-axis head's joint roles (README, "Rig configs"), named in the order yaw, roll, pitch;
#: the URDF may chain them in any order (yaw-roll-pitch is the common one). A rig with
#: ``gimbal_roll`` has no stabilizer: the same three motors stabilize and point.
HEAD3_ROLES = ("gimbal_yaw", "gimbal_roll", "gimbal_pitch")

#: Stabilizer modes: follow (the note: S level, keeping the body's yaw), lock (S level, the
#: camera's heading held in the world), none (no stabilizer: S rigid on the body, FPV).
STABILIZER_MODES = ("follow", "lock", "none")

# ---------------------------------------------------------------------------- vocabulary
#: A state's fields: Python attribute (also the keyword of ``State`` / ``StateBatch`` and the
#: flat name) -> its name in a state file (JSON, ``section.key``), used in error messages too.
#: The states CSV's columns are the attribute names of the gimbal fields and lock_yaw, and the
#: components ``x, y, z`` (p_b_w), ``qx, qy, qz, qw`` (R_wb), ``vx, vy, vz`` (v_b_w),
#: ``wx, wy, wz`` (omega_b_b).
STATE_FIELDS = {
    "p_b_w": "body.position",             # W_p_B [m]
    "R_wb": "body.rotation",              # B to W (also body.rpy / body.quaternion)
    "v_b_w": "body.linear_velocity",      # W_v_B [m/s], in W
    "omega_b_b": "body.angular_velocity", # B_omega_B [rad/s], in B
    "gimbal_yaw": "gimbal.yaw",           # the note's alpha [rad], about S's z
    "gimbal_pitch": "gimbal.pitch",       # the note's beta [rad], positive down
    "gimbal_yaw_rate": "gimbal.yaw_rate",     # [rad/s]
    "gimbal_pitch_rate": "gimbal.pitch_rate", # [rad/s]
    "lock_yaw": "gimbal.lock_yaw",        # lock mode's held world heading [rad]
    "gimbal_roll": "gimbal.roll",         # 3-axis head: the camera's roll [rad] (0: level)
    "gimbal_roll_rate": "gimbal.roll_rate",   # [rad/s]
    "gimbal_joints": "gimbal.joints",     # 3-axis head: true: yaw, roll, pitch are its joints
}

#: The three reference frames of a twist: name -> (Pinocchio's enum name, meaning). The bare
#: word "world" is refused: Pinocchio's WORLD is ``spatial`` here, not the frame origin's
#: velocity in world axes (``world_aligned``).
TWIST_REFERENCES = {
    "local": ("LOCAL", "velocity of the frame's origin and angular velocity, in the frame's axes"),
    "world_aligned": ("LOCAL_WORLD_ALIGNED", "velocity of the frame's origin and angular "
                      "velocity, in world axes"),
    "spatial": ("WORLD", "the spatial twist in world axes: its linear part is the velocity of "
                "the body point passing through W's origin, v + p x omega"),
}

#: What ``velocity --json`` and the results CSV report per state: JSON path -> CSV columns
#: (the path's parts joined by ``_``, a component suffix per element).
RESULT_FIELDS = {
    "camera.twist_local.linear": ("camera_twist_local_linear_x", "camera_twist_local_linear_y",
                                  "camera_twist_local_linear_z"),
    "camera.twist_local.angular": ("camera_twist_local_angular_x",
                                   "camera_twist_local_angular_y",
                                   "camera_twist_local_angular_z"),
    "point.position_camera": ("point_position_camera_x", "point_position_camera_y",
                              "point_position_camera_z"),
    "point.velocity_camera": ("point_velocity_camera_x", "point_velocity_camera_y",
                              "point_velocity_camera_z"),
    "image.pixel": ("image_pixel_u", "image_pixel_v"),
    "image.pixel_velocity": ("image_pixel_velocity_u", "image_pixel_velocity_v"),
    "image.depth": ("image_depth",),
    "image.depth_rate": ("image_depth_rate",),
    "image.behind_camera": ("image_behind_camera",),
    "image.outside_image": ("image_outside_image",),
    "stabilizer.roll": ("stabilizer_roll",),
    "stabilizer.pitch": ("stabilizer_pitch",),
}
#: A 3-axis head's results: :data:`RESULT_FIELDS` with its three joints' angles [rad] (the
#: ``head`` block of ``velocity --json``) in place of the stabilizer's.
HEAD_RESULT_FIELDS = {**{k: v for k, v in RESULT_FIELDS.items()
                         if not k.startswith("stabilizer.")},
                      "head.yaw": ("head_yaw",), "head.roll": ("head_roll",),
                      "head.pitch": ("head_pitch",)}
