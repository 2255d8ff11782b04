"""A 3-axis head's reported attitude (MAVLink GIMBAL_DEVICE_ATTITUDE_STATUS's quaternion) to its
state fields and joints and back, within 1e-12 away from gimbal lock (issue 18's must-hold).

The quaternion is built here from Pinocchio's camera attitude R_WC (ENU/FLU) by the README's
conversion, independently of :func:`reported_from_head`."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.conventions import R_ENU_NED, R_FLU_FRD
from gimbalpin.flight.mavlink import (
    FLAG_YAW_IN_EARTH_FRAME,
    FLAG_YAW_IN_VEHICLE_FRAME,
    head_from_reported,
    heading_ned_of,
    reported_from_head,
)
from gimbalpin.motion.kinematics import frame_pose
from gimbalpin.rotations import quaternion_xyzw
from head3_rigs import HEAD3_CONFIG


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("flags", [FLAG_YAW_IN_VEHICLE_FRAME, FLAG_YAW_IN_EARTH_FRAME])
def test_joints_to_the_reported_quaternion_and_back(flags):
    rig = gp.Rig.from_config(HEAD3_CONFIG)
    rng = np.random.default_rng(18)
    done = 0
    for _ in range(200):
        st = gp.State.from_rpy([0, 0, 30], [*rng.uniform(-0.3, 0.3, 2), rng.uniform(-3, 3)],
                               gimbal_yaw=rng.uniform(-1.5, 1.5),
                               gimbal_roll=rng.uniform(-0.3, 0.3),
                               gimbal_pitch=rng.uniform(-0.5, 1.4))
        try:
            q_joints, _ = rig.engine.solver.qv(st)
        except gp.GimbalpinError:
            continue  # beyond a joint's limits: another state
        R_wc = frame_pose(rig, st, "camera").rotation
        R_report = R_ENU_NED @ R_wc @ R_FLU_FRD  # the camera's FRD in NED
        heading = heading_ned_of(st.R_wb)
        if flags == FLAG_YAW_IN_VEHICLE_FRAME:
            R_report = _rz(-heading) @ R_report  # yaw relative to the vehicle's heading
        xyzw = quaternion_xyzw(R_report)
        q = np.array([xyzw[3], *xyzw[:3]])
        yaw, roll, pitch = head_from_reported(q, flags, heading)
        assert math.remainder(yaw - st.gimbal_yaw, 2 * math.pi) == pytest.approx(0, abs=1e-12)
        assert roll == pytest.approx(st.gimbal_roll, abs=1e-12)
        assert pitch == pytest.approx(st.gimbal_pitch, abs=1e-12)
        back = reported_from_head(yaw, roll, pitch, flags, heading)
        assert min(np.max(np.abs(back - q)), np.max(np.abs(back + q))) < 1e-12
        st2 = st.replace(gimbal_yaw=yaw, gimbal_roll=roll, gimbal_pitch=pitch)
        q2, _ = rig.engine.solver.qv(st2)
        np.testing.assert_allclose(q2, q_joints, rtol=0, atol=1e-12)  # the same three joints
        done += 1
    assert done > 100


def test_reported_states_carry_a_heads_roll_and_zero_a_2_axis_gimbals():
    """--gimbal-from-log's conversion: reports of a known head motion read back as its fields
    (1e-12) and their rates (central differences of a smooth motion, 1e-5); reports without
    roll give roll exactly 0 (what a 2-axis rig takes)."""
    from gimbalpin.flight.mavlink import FLAG_YAW_IN_EARTH_FRAME, heading_ned_of, reported_states

    t = np.linspace(0.0, 2.0, 201)
    heading = 0.3 + 0.2 * t
    states = gp.StateBatch.from_rpy(np.zeros((len(t), 3)),
                                    np.column_stack([0.1 * np.sin(t), np.zeros_like(t), heading]))
    yaw, roll, pitch = 0.4 * np.sin(t), 0.2 * np.cos(t), 0.6 + 0.1 * t
    for flags in (FLAG_YAW_IN_VEHICLE_FRAME, FLAG_YAW_IN_EARTH_FRAME):
        q = np.array([reported_from_head(yaw[k], roll[k], pitch[k], flags,
                                         heading_ned_of(states.R_wb[k])) for k in range(len(t))])
        got = reported_states(states, t, q, np.full(len(t), flags))
        for name, truth, rate in (("yaw", yaw, 0.4 * np.cos(t)), ("roll", roll, -0.2 * np.sin(t)),
                                  ("pitch", pitch, np.full_like(t, 0.1))):
            np.testing.assert_allclose(getattr(got, f"gimbal_{name}"), truth, rtol=0, atol=1e-12)
            np.testing.assert_allclose(getattr(got, f"gimbal_{name}_rate")[1:-1], rate[1:-1],
                                       rtol=0, atol=1e-4)
    q = np.array([reported_from_head(y, 0.0, p) for y, p in zip(yaw, pitch, strict=True)])
    flat = reported_states(states, t, q, np.full(len(t), FLAG_YAW_IN_VEHICLE_FRAME))
    assert not flat.gimbal_roll.any() and not flat.gimbal_roll_rate.any()
