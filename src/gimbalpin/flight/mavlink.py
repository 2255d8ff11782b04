"""The gimbal's angles as gimbals report them: MAVLink ``GIMBAL_DEVICE_ATTITUDE_STATUS``.

MAVLink reports the camera's attitude as a quaternion [w, x, y, z] of the camera's FRD frame
(x forward along the optical axis, y right, z down) in a north-east-down frame: roll and pitch
are always relative to the horizon (earth frame); the yaw is relative to the vehicle's heading
when the flag ``GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME`` (32) is set, or relative to north
with ``GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME`` (64); where neither is set, the message's
definition keeps its older rule: relative to north if ``GIMBAL_DEVICE_FLAGS_YAW_LOCK`` (16) is
set, else to the vehicle's heading.
As ZYX Euler angles: q = Rz(yaw) Ry(pitch) Rx(roll), pitch positive nose-up, yaw positive
clockwise seen from above.

gimbalpin's gimbal angles are relative to S (level, with the body's heading; README "Frames and
conventions"): alpha about z up (positive counter-clockwise, to the left) and beta about y left
(positive tilts the optical axis down). So, with a 2-axis gimbal (the camera never rolls):

    yaw_reported = -alpha (+ the vehicle's heading, for the earth frame),  pitch = -beta, roll = 0

The inverse reads yaw and pitch back from a quaternion. It is singular where the camera looks
straight down or up (pitch = +-90 deg): yaw and roll are then one rotation, and
:func:`gimbal_from_reported` raises :class:`~gimbalpin.errors.SingularityError` when
|cos(pitch)| < :data:`REPORT_SINGULARITY_TOL` = 1e-6. A reported roll beyond
:data:`ROLL_TOL` (1e-6 rad) cannot be a 2-axis gimbal's and is refused as well.

A 3-axis head's state fields are these reported angles themselves (yaw from the vehicle's
heading, pitch and roll from the horizon; :func:`head_from_reported`). A log's reports become a
series' gimbal fields by :func:`reported_states` (the readers' ``--gimbal-from-log``): the
roll kept where a report rolls beyond :data:`ROLL_TOL` (a 3-axis head's; a 2-axis rig then
refuses it, naming ``gimbal.roll``), else 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..checks.values import as_vector
from ..errors import InvalidInputError, SingularityError
from ..rotations import (
    matrix_from_quaternion,
    matrix_from_rpy,
    quaternion_xyzw,
    rpy_from_matrix,
    wxyz,
)
from ..state import StateBatch

__all__ = [
    "FLAG_YAW_IN_EARTH_FRAME",
    "FLAG_YAW_IN_VEHICLE_FRAME",
    "FLAG_YAW_LOCK",
    "REPORT_SINGULARITY_TOL",
    "ROLL_TOL",
    "gimbal_from_reported",
    "head_from_reported",
    "heading_ned_of",
    "reported_from_gimbal",
    "reported_from_head",
    "reported_states",
]

FLAG_YAW_LOCK = 16
FLAG_YAW_IN_VEHICLE_FRAME = 32
FLAG_YAW_IN_EARTH_FRAME = 64
REPORT_SINGULARITY_TOL = 1e-6
ROLL_TOL = 1e-6


def heading_ned_of(R_wb: Any) -> float:
    """The body's NED heading [rad] (clockwise from north) of a z-up attitude R_wb (B to W)."""
    R = np.asarray(R_wb, dtype=float)
    return math.atan2(R[0, 0], R[1, 0])  # nose (east, north) -> angle from north to east


def _earth(flags: int) -> bool:
    if flags & FLAG_YAW_IN_EARTH_FRAME and flags & FLAG_YAW_IN_VEHICLE_FRAME:
        raise InvalidInputError("flags", "at most one of YAW_IN_VEHICLE_FRAME (32) and "
                                "YAW_IN_EARTH_FRAME (64)", str(flags))
    if flags & (FLAG_YAW_IN_EARTH_FRAME | FLAG_YAW_IN_VEHICLE_FRAME):
        return bool(flags & FLAG_YAW_IN_EARTH_FRAME)
    return bool(flags & FLAG_YAW_LOCK)  # neither: the older rule (module docstring)


def _heading(flags: int, vehicle_heading_ned: float | None) -> float:
    """The yaw's reference [rad, NED]: the vehicle's heading in the earth frame, else 0."""
    if not _earth(flags):
        return 0.0
    if vehicle_heading_ned is None:
        raise InvalidInputError("vehicle_heading_ned", "the vehicle's heading [rad] for yaw in "
                                "the earth frame")
    return float(vehicle_heading_ned)


def reported_from_head(gimbal_yaw: float, gimbal_roll: float, gimbal_pitch: float,
                       flags: int = FLAG_YAW_IN_VEHICLE_FRAME,
                       vehicle_heading_ned: float | None = None) -> np.ndarray:
    """The quaternion [w, x, y, z] a camera held at these gimbal fields reports.

    The fields as a 3-axis head's state gives them (README "Frames and conventions": yaw
    relative to the vehicle's heading, counter-clockwise about z up; roll about the optical
    axis; pitch in the earth frame, positive down), all [rad]; a 2-axis gimbal's are (alpha,
    0, beta). MAVLink's ZYX angles of the camera's FRD frame in NED are then (roll, -pitch,
    -yaw + the vehicle's heading in the earth frame): FLU and FRD share their x axis, so the
    roll keeps its sign, and the pitch and yaw, about y and z, change theirs.

    Args:
        gimbal_yaw: the yaw relative to the vehicle's heading [rad].
        gimbal_roll: the roll about the optical axis [rad].
        gimbal_pitch: the pitch in the earth frame [rad] (positive down).
        flags: MAVLink gimbal device flags (the yaw-frame flags and YAW_LOCK matter).
        vehicle_heading_ned: the vehicle's heading [rad, clockwise from north]; needed for
            the earth frame (:func:`heading_ned_of` gives it from R_wb).
    """
    yaw = -float(gimbal_yaw) + _heading(flags, vehicle_heading_ned)
    return wxyz(quaternion_xyzw(matrix_from_rpy(float(gimbal_roll), -float(gimbal_pitch), yaw)))


def reported_from_gimbal(alpha: float, beta: float, flags: int = FLAG_YAW_IN_VEHICLE_FRAME,
                         vehicle_heading_ned: float | None = None) -> np.ndarray:
    """The quaternion [w, x, y, z] a 2-axis gimbal at (alpha, beta) reports (module docstring).

    Args:
        alpha: gimbal yaw relative to S [rad] (counter-clockwise, z up).
        beta: gimbal pitch [rad] (positive down).
        flags: MAVLink gimbal device flags (only the yaw-frame flags and YAW_LOCK matter).
        vehicle_heading_ned: the vehicle's heading [rad, clockwise from north]; needed for
            the earth frame (:func:`heading_ned_of` gives it from R_wb).
    """
    return reported_from_head(alpha, 0.0, beta, flags, vehicle_heading_ned)


def head_from_reported(q_wxyz: Any, flags: int = FLAG_YAW_IN_VEHICLE_FRAME,
                       vehicle_heading_ned: float | None = None) -> tuple[float, float, float]:
    """A 3-axis head's (gimbal_yaw, gimbal_roll, gimbal_pitch) [rad] from a reported quaternion.

    The inverse of :func:`reported_from_head`; the yaw within (-pi, pi].

    Raises:
        SingularityError: the camera looks straight down or up (yaw and roll one rotation).
        InvalidInputError: not a unit quaternion, or the earth frame without the heading.
    """
    w, x, y, z = as_vector(q_wxyz, "q", 4)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not abs(norm - 1.0) <= 1e-6:
        raise InvalidInputError("q", "a unit quaternion [w, x, y, z]", f"norm {norm:.6g}")
    R = matrix_from_quaternion([x, y, z, w])
    cp = math.hypot(R[0, 0], R[1, 0])
    if cp < REPORT_SINGULARITY_TOL:
        raise SingularityError("the gimbal's reported yaw", cp, REPORT_SINGULARITY_TOL,
                               "the camera looks straight down or up, where yaw and roll are "
                               "one rotation")
    roll, pitch, yaw = rpy_from_matrix(R)
    yaw -= _heading(flags, vehicle_heading_ned)
    return -math.remainder(yaw, 2 * math.pi), float(roll), -float(pitch)


def gimbal_from_reported(q_wxyz: Any, flags: int = FLAG_YAW_IN_VEHICLE_FRAME,
                         vehicle_heading_ned: float | None = None) -> tuple[float, float]:
    """A 2-axis gimbal's (alpha, beta) [rad] relative to S from a reported quaternion.

    :func:`head_from_reported`, refusing a roll a 2-axis gimbal cannot have.

    Raises:
        SingularityError: the camera looks straight down or up (yaw undefined).
        InvalidInputError: not a unit quaternion, a roll beyond :data:`ROLL_TOL`, or the
            earth frame without the vehicle's heading.
    """
    alpha, roll, beta = head_from_reported(q_wxyz, flags, vehicle_heading_ned)
    if abs(roll) > ROLL_TOL:
        raise InvalidInputError("q", f"a camera without roll (a 2-axis gimbal; |roll| <= "
                                f"{ROLL_TOL:g} rad)", f"roll {roll:.6g} rad")
    return alpha, beta


def reported_states(states: StateBatch, t: np.ndarray, q_wxyz: np.ndarray, flags: np.ndarray
                    ) -> StateBatch:
    """The states with their gimbal fields from reported quaternions at their N samples.

    Args:
        states: the N states (their body's attitude gives the vehicle's heading).
        t: (N,) the samples' times [s].
        q_wxyz: (N, 4) the reports at them (w first).
        flags: (N,) their ``device_flags``.

    Returns:
        The states with gimbal yaw and pitch (and roll where any report rolls beyond
        :data:`ROLL_TOL`) [rad] and their rates [rad/s] (central differences; the yaw
        unwrapped first, then wrapped to [-pi, pi)).

    Raises:
        SingularityError: a report with the camera straight down or up.
    """
    n = len(t)
    yaw, roll, pitch = (np.empty(n) for _ in range(3))
    for k in range(n):
        yaw[k], roll[k], pitch[k] = head_from_reported(q_wxyz[k], int(flags[k]),
                                                       heading_ned_of(states.R_wb[k]))
    if not np.any(np.abs(roll) > ROLL_TOL):
        roll[:] = 0.0  # a 2-axis gimbal's reports
    yaw = np.unwrap(yaw)
    rates = [np.gradient(x, t) if n > 1 else np.zeros(1) for x in (yaw, pitch, roll)]
    yaw = np.remainder(yaw + np.pi, 2 * np.pi) - np.pi
    return StateBatch(states.p_b_w, states.R_wb, states.v_b_w, states.omega_b_b, yaw, pitch,
                      rates[0], rates[1], states.lock_yaw, roll, rates[2])
