"""World points in the camera and optical frames: eq. (14) and (18), static and moving."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.conventions import R_CO_OPTICAL
from gimbalpin.routes import derivation

from conftest import assert_close


def test_static_point_and_zero_rates_give_zero_velocity(rig):
    st = gp.State.from_rpy([4, -3, 20], [0.3, -0.5, 2.0], gimbal_yaw=0.7, gimbal_pitch=0.9)
    m = gp.camera_motion(rig, st)
    np.testing.assert_array_equal(gp.point_velocity(m, [10.0, 5.0, 0.0]), np.zeros(3))


@pytest.mark.parametrize("frame", ["camera", "optical"])
def test_point_rigidly_attached_to_the_camera_does_not_move_in_it(rig, scenarios, frame):
    rng = np.random.default_rng(7)
    for sc in scenarios[:200]:
        m = gp.camera_motion(rig, sc.state)
        f = m.frame(frame)
        c = rng.uniform(-20, 20, (5, 3))  # fixed coordinates in the frame
        p_i_w = f.p_f_w + c @ f.R_wf.T
        v_i_w = f.v_f_w + np.cross(f.omega_f_w, p_i_w - f.p_f_w)  # rigid-body velocity
        assert_close(gp.point_position(m, p_i_w, frame), c, 1e-13, "position")
        assert_close(gp.point_velocity(m, p_i_w, v_i_w, frame), np.zeros((5, 3)), 1e-12,
                     "velocity of a point carried by the frame")


def test_many_points_equal_one_at_a_time(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-50, 50, (64, 3))
    vel = rng.uniform(-5, 5, (64, 3))
    many = gp.point_velocity(m, pts, vel)
    assert many.shape == (64, 3)
    for k in range(64):
        np.testing.assert_allclose(many[k], gp.point_velocity(m, pts[k], vel[k]), atol=1e-14)
    shared = gp.point_velocity(m, pts, vel[0])
    for k in (0, 17, 63):
        np.testing.assert_allclose(shared[k], gp.point_velocity(m, pts[k], vel[0]), atol=1e-14)
    assert gp.point_position(m, pts).shape == (64, 3)


def test_moving_point_adds_R_wc_transpose_v(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    p, v = np.array([10.0, -4.0, 2.0]), np.array([1.0, 2.0, -3.0])
    delta = gp.point_velocity(m, p, v) - gp.point_velocity(m, p)
    assert_close(delta, m.camera.R_wf.T @ v, 1e-14, "moving-point term")


def test_optical_is_the_camera_rotated(rig, scenarios):
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)
        pc = gp.point_position(m, sc.p_i_w)
        vc = gp.point_velocity(m, sc.p_i_w, sc.v_i_w)
        assert_close(gp.point_position(m, sc.p_i_w, "optical"), R_CO_OPTICAL.T @ pc, 1e-13, "p")
        assert_close(gp.point_velocity(m, sc.p_i_w, sc.v_i_w, "optical"), R_CO_OPTICAL.T @ vc,
                     1e-12, "v")


def test_eq18_world_form_equals_local_twist_form(rig, scenarios):
    """Eq. (18) written with world-axes omega and v equals the LOCAL-twist form of points.py."""
    for sc in scenarios[:200]:
        m = gp.camera_motion(rig, sc.state)
        c = m.camera
        eq18 = derivation.point_velocity_in_camera(c.R_wf, c.omega_f_w, c.p_f_w, c.v_f_w,
                                                   sc.p_i_w, sc.v_i_w)
        assert_close(gp.point_velocity(m, sc.p_i_w, sc.v_i_w), eq18, 1e-12, "eq. (18)")


def test_point_shape_errors(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        gp.point_velocity(m, [1.0, 2.0])
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        gp.point_velocity(m, np.zeros((4, 2)))
    with pytest.raises(gp.InvalidInputError, match="point.position.*finite"):
        gp.point_velocity(m, [1.0, np.nan, 2.0])
    with pytest.raises(gp.InvalidInputError, match="point.velocity"):
        gp.point_velocity(m, np.zeros((4, 3)), np.zeros((3, 3)))
