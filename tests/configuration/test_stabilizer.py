"""The perfect stabilizer: S level, its rates from the levelling constraint, its singularity."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.configuration import STABILIZER_SINGULARITY_TOL
from gimbalpin.routes import derivation

from conftest import assert_close


def test_stabilizer_frame_is_level_with_the_body_yaw(rig, scenarios):
    for sc in scenarios[:300]:
        m = gp.camera_motion(rig, sc.state)
        R_ws = m.stabilizer.R_wf
        assert_close(R_ws[:, 2], [0, 0, 1], 1e-14, "S z axis vertical")
        x_h = sc.state.R_wb[:, 0] * [1, 1, 0]
        assert_close(R_ws[:, 0], x_h / np.linalg.norm(x_h), 1e-14,
                     "S x = horizontal projection of B x")
        # and its angular velocity is vertical (world x and y components zero)
        assert_close(m.stabilizer.omega_f_w[:2], [0, 0], 1e-13, "omega_S horizontal part")


def test_stabilizer_angles_are_minus_roll_minus_pitch(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    roll, pitch, _ = generic_state.rpy
    assert m.q[rig.joints["stabilizer_roll"].idx_q] == pytest.approx(-roll, abs=1e-15)
    assert m.q[rig.joints["stabilizer_pitch"].idx_q] == pytest.approx(-pitch, abs=1e-15)


def test_stabilizer_rates_equal_minus_euler_rates(rig, scenarios):
    """Independent truth: Pinocchio's RPY Jacobian maps rpy rates to the body rate."""
    for sc in scenarios[:300]:
        st = sc.state
        rpy = st.rpy
        E = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)  # omega_b_b = E @ rpy_dot
        rpy_dot = np.linalg.solve(E, st.omega_b_b)
        m = gp.camera_motion(rig, st)
        rates = m.v[rig.stabilizer_v]
        assert_close(rates, -rpy_dot[:2], 1e-12, "stabilizer rates vs -[roll_dot, pitch_dot]")


def test_gimbal_only_motion_leaves_the_stabilizer_still(rig):
    st = gp.State.from_rpy([0, 0, 10], [0.3, -0.2, 1.0], gimbal_yaw=0.3, gimbal_pitch=0.2,
                           gimbal_yaw_rate=1.0, gimbal_pitch_rate=-0.5)
    m = gp.camera_motion(rig, st)
    assert_close(m.v[rig.stabilizer_v], [0, 0], 1e-15, "stabilizer rates")
    assert_close(m.stabilizer.twist_local, np.zeros(6), 1e-15, "S twist")


def test_pure_yaw_rate_of_a_level_body(rig):
    st = gp.State.from_rpy([0, 0, 10], [0, 0, 0.4], angular_velocity=[0, 0, 0.7])
    m = gp.camera_motion(rig, st)
    assert_close(m.v[rig.stabilizer_v], [0, 0], 1e-15, "stabilizer rates")
    assert_close(m.stabilizer.omega_f_w, [0, 0, 0.7], 1e-15, "omega_S")


@pytest.mark.parametrize("pitch_deg", [89.9, -89.9, 89.99])
def test_near_singular_states_work_with_large_finite_rates(rig, pitch_deg):
    st = gp.State.from_rpy([0, 0, 5], [0.2, math.radians(pitch_deg), -0.4],
                           angular_velocity=[0.3, 0.2, 0.5], gimbal_pitch=0.3)
    m = gp.camera_motion(rig, st)
    rates = m.v[rig.stabilizer_v]
    assert np.all(np.isfinite(rates))
    h = derivation.derive(st, rig.note_geometry())
    yaw_rate = h.omega_s_w[2]
    assert abs(yaw_rate) > 100.0  # grows like 1/cos(pitch)
    # Pinocchio's constraint and the note's eq. (8) still agree, relative to the rate's size
    assert_close(m.stabilizer.omega_f_w, h.omega_s_w, 1e-10, "omega_S near the singularity")
    assert_close(m.camera.omega_f_w, h.omega_c_w, 1e-10, "omega_C near the singularity")


@pytest.mark.parametrize("pitch_deg", [90.0, -90.0, 90.0 - 1e-5])
def test_singular_states_raise(rig, pitch_deg):
    st = gp.State.from_rpy([0, 0, 5], [0.2, math.radians(pitch_deg), -0.4])
    with pytest.raises(gp.SingularityError, match="pitch at \\+-90 deg") as info:
        gp.camera_motion(rig, st)
    assert info.value.threshold == STABILIZER_SINGULARITY_TOL == 1e-6
    assert info.value.measure < 1e-6


def test_threshold_is_cos_pitch(rig):
    """The measure is |cos(pitch)|: just above the threshold works, just below raises."""
    above = math.degrees(math.acos(2e-6))
    below = math.degrees(math.acos(0.5e-6))
    gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [0.1, math.radians(above), 0.3]))
    with pytest.raises(gp.SingularityError) as info:
        gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [0.1, math.radians(below), 0.3]))
    assert info.value.measure == pytest.approx(0.5e-6, rel=1e-6)
