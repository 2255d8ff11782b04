"""What the viewer draws, as numbers (no meshcat, no browser)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.routes import derivation
from gimbalpin.viz.geometry import (
    DEFAULT_INTRINSICS,
    arrow_shape,
    frustum_corners,
    frustum_segments,
    project_to_viewer,
    rotation_y_to,
    viewer_camera_position,
)
from gimbalpin.viz.scene import (
    ViewOptions,
    builtin_manoeuvre,
    default_view,
    scene_frame,
    view_scenario,
)

from conftest import assert_close


def test_rotation_y_to_is_a_rotation_with_y_along_the_vector():
    rng = np.random.default_rng(0)
    for d in [*rng.normal(size=(20, 3)), [0, 0, 1.0], [0, 0, -2.0], [1e-3, 0, 5]]:
        R = rotation_y_to(d)
        assert_close(R.T @ R, np.eye(3), 1e-14, "orthonormal")
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert_close(R[:, 1], np.asarray(d) / np.linalg.norm(d), 1e-14, "y axis")
    assert_close(rotation_y_to([0, 0, 0]), np.eye(3), 0, "zero vector")


def test_arrow_shape():
    a = arrow_shape([1, 2, 3], [0, 4, 3], scale=0.5)
    assert a.length == pytest.approx(2.5)
    assert_close(a.tip, [1, 2 + 2.0, 3 + 1.5], 1e-14, "tip = start + scale v")
    assert a.head_length == pytest.approx(min(0.25 * 2.5, 0.12))
    assert a.shaft_length + a.head_length == pytest.approx(a.length)
    z = arrow_shape([0, 0, 0], [0, 0, 0], 1.0)
    assert z.length == 0 and z.head_length == 0


def test_frustum_corners_reproject_to_the_image_corners():
    k = {"fx": 800.0, "fy": 780.0, "cx": 650.0, "cy": 350.0, "width": 1280, "height": 720}
    c = frustum_corners(k, 2.0)
    u = k["fx"] * c[:, 0] / c[:, 2] + k["cx"]
    v = k["fy"] * c[:, 1] / c[:, 2] + k["cy"]
    assert_close(np.column_stack([u, v]), [[0, 0], [1280, 0], [1280, 720], [0, 720]], 1e-12,
                 "pinhole")
    assert_close(c[:, 2], [2.0] * 4, 0, "depth")
    assert frustum_segments(k, 1.0).shape == (8, 2, 3)
    d = frustum_corners(None, 1.0)  # default: 84 deg horizontal field of view
    fov = math.degrees(math.atan2(-d[0, 0], 1.0) + math.atan2(d[1, 0], 1.0))
    assert fov == pytest.approx(84.0)
    assert DEFAULT_INTRINSICS["width"] == 1920
    with pytest.raises(gp.InvalidInputError, match="depth"):
        frustum_corners(k, 0.0)
    with pytest.raises(gp.InvalidInputError, match="camera"):
        frustum_corners({"fx": 1.0}, 1.0)


def test_project_to_viewer():
    target, eye = np.array([1.0, 2.0, 0.5]), np.array([-2.0, -1.0, 3.0])
    uv = project_to_viewer(target, target, eye, 800, 600)
    assert_close(uv, [400, 300], 1e-9, "target at the centre")
    assert_close(project_to_viewer(target + 0.3 * (target - eye), target, eye, 800, 600),
                 [400, 300], 1e-9, "on the line of sight")
    up = project_to_viewer(target + [0, 0, 0.5], target, eye, 800, 600)
    assert up[1] < 300 and up[0] == pytest.approx(400, abs=1e-9)  # world z is up on screen
    right = np.cross(target - eye, [0, 0, 1])
    assert project_to_viewer(target + 0.2 * right, target, eye, 800, 600)[0] > 400
    assert np.all(np.isnan(project_to_viewer(eye - (target - eye), target, eye, 800, 600)))
    # meshcat's default camera: (3, 0, 1) about the origin, i.e. local position (3, 1, 0)
    assert viewer_camera_position([0, 0, 0], [3, 0, 1]) == [3.0, 1.0, 0.0]
    with pytest.raises(gp.InvalidInputError, match="eye"):
        viewer_camera_position(target, target)


def test_scene_frame_draws_the_pinocchio_quantities(rig):
    sc = view_scenario()
    opt = ViewOptions()
    f = scene_frame(rig, sc.state, sc.p_i_w, [0.5, 0.0, 0.0], opt)
    m = gp.camera_motion(rig, sc.state)
    c = m.camera
    assert_close(f.arrows["camera_velocity"].tip - c.p_f_w, opt.velocity_scale * c.v_f_w, 1e-14,
                 "v_C arrow")
    assert_close(f.arrows["camera_angular_velocity"].tip - c.p_f_w,
                 opt.angular_scale * c.omega_f_w, 1e-14, "omega_C arrow")
    rel = c.R_wf @ gp.point_velocity(m, sc.p_i_w, [0.5, 0.0, 0.0])
    assert_close(f.arrows["point_velocity"].tip - sc.p_i_w, opt.point_velocity_scale * rel, 1e-14,
                 "point velocity arrow, W axes")
    assert_close(f.transforms["camera"][:3, :3], c.R_wf, 0, "camera triad")
    assert_close(f.transforms["optical"][:3, 3], m.optical.p_f_w, 0, "frustum origin")
    assert f.point_depth == pytest.approx(gp.point_position(m, sc.p_i_w, "optical")[2])
    hidden = scene_frame(rig, sc.state, sc.p_i_w, None, ViewOptions(show_point=False))
    assert hidden.point is None and "point_velocity" not in hidden.arrows


def test_builtin_manoeuvre_rates_are_the_motions_derivatives(rig):
    fps = 200.0
    states = builtin_manoeuvre(2.0, fps)
    assert len(states) == 401
    h = 1.0 / fps
    for k in range(5, 395, 37):
        prev, cur, nxt = states[k - 1][1], states[k][1], states[k + 1][1]
        assert_close((nxt.p_b_w - prev.p_b_w) / (2 * h), cur.v_b_w, 1e-4, "position rate")
        Rdot = (nxt.R_wb - prev.R_wb) / (2 * h)
        assert_close(derivation.vee(cur.R_wb.T @ Rdot), cur.omega_b_b, 1e-3, "body rate")
        yaw_rate = (nxt.gimbal_yaw - prev.gimbal_yaw) / (2 * h)
        assert yaw_rate == pytest.approx(cur.gimbal_yaw_rate, abs=1e-3)
        pitch_rate = (nxt.gimbal_pitch - prev.gimbal_pitch) / (2 * h)
        assert pitch_rate == pytest.approx(cur.gimbal_pitch_rate, abs=1e-3)
        gp.camera_motion(rig, cur)  # within the default rig's gimbal limits


def test_default_view_sees_body_and_point():
    sc = view_scenario()
    target, eye = default_view(sc.state, sc.p_i_w)
    uv = project_to_viewer(np.array([sc.state.p_b_w, sc.p_i_w]), target, eye, 800, 600)
    assert np.all((uv > 0) & (uv < [800, 600]))
    assert eye[2] > target[2]
