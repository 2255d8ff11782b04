"""Camera optics: projection, image velocity and the interaction matrix, against finite
differences of the projection along the exact motion and along a pure camera twist."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.motion.optics import (
    DEFAULT_INTRINSICS,
    Intrinsics,
    image_motion,
    interaction_matrix,
    project,
)
from gimbalpin.routes.check import advance

from conftest import assert_close

K = Intrinsics(fx=800.0, fy=790.0, cx=640.0, cy=360.0, width=1280, height=720)


def fd(f, h=1e-4):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


def test_projection_and_flags():
    uv, xy = project(K, [[0.5, -0.2, 2.0], [0.0, 0.0, -1.0]])
    assert_close(xy[0], [0.25, -0.1], 1e-15, "normalized")
    assert_close(uv[0], [640 + 200, 360 - 79], 1e-12, "pixels")
    assert np.all(np.isnan(uv[1]))
    rig = gp.Rig.default()
    m = gp.camera_motion(rig, gp.State.from_rpy([0, 0, 10], [0, 0, 0], gimbal_pitch=0.6))
    ahead = m.optical.p_f_w + 20 * m.optical.R_wf[:, 2]
    behind = m.optical.p_f_w - 20 * m.optical.R_wf[:, 2]
    aside = m.optical.p_f_w + 20 * m.optical.R_wf[:, 2] + 40 * m.optical.R_wf[:, 0]
    im = image_motion(m, np.array([ahead, behind, aside]), None, K)
    assert list(im.behind) == [False, True, False]
    assert list(im.outside) == [False, True, True]
    assert_close(im.uv[0], [K.cx, K.cy], 1e-9, "on the optical axis: the principal point")
    assert im.depth[0] == pytest.approx(20.0)


def test_image_velocity_against_finite_differences_along_the_exact_motion(rig, scenarios):
    checked = 0
    for sc in scenarios[:300]:
        m = gp.camera_motion(rig, sc.state)
        im = image_motion(m, sc.p_i_w, sc.v_i_w, K)
        # the projection divides by Z: finite differences need the point well in front
        # (Z > 1 m) and within a few image widths of the axis (|x|, |y| < 3)
        if im.depth[0] < 1.0 or np.max(np.abs(im.xy[0])) > 3.0:
            continue

        def uvz(t, sc=sc):
            mt = gp.camera_motion(rig, advance(sc.state, t))
            it = image_motion(mt, sc.p_i_w + t * sc.v_i_w, None, K)
            return np.concatenate([it.uv[0], it.xy[0], [it.depth[0]]])

        d = fd(uvz)
        assert_close(im.uv_dot[0], d[:2], 1e-7, "pixel velocity [px/s]")
        assert_close(im.xy_dot[0], d[2:4], 1e-7, "normalized velocity")
        assert im.depth_rate[0] == pytest.approx(d[4], abs=1e-7 * max(1, abs(d[4])))
        checked += 1
    assert checked > 100


def test_interaction_matrix_maps_the_optical_twist_for_static_points(rig, scenarios):
    for sc in scenarios[:200]:
        m = gp.camera_motion(rig, sc.state)
        im = image_motion(m, sc.p_i_w, None, K)
        if im.behind[0]:
            continue
        assert_close(im.interaction[0] @ m.optical.twist_local, im.xy_dot[0], 1e-12,
                     "L [v; omega] = xdot")
        moving = image_motion(m, sc.p_i_w, sc.v_i_w, K)
        x, y = im.xy[0]
        extra = np.array([[1, 0, -x], [0, 1, -y]]) / im.depth[0] @ m.optical.R_wf.T @ sc.v_i_w
        assert_close(moving.xy_dot[0], im.xy_dot[0] + extra, 1e-12, "moving-point term")


def test_interaction_matrix_against_a_pure_camera_twist():
    """Independent of gimbalpin's kinematics: move O by exp6(t V) and project a fixed point."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        M0 = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        V = rng.normal(size=6)
        P_o = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(2, 10)])
        p_w = M0.act(P_o)

        def xy(t, M0=M0, V=V, p_w=p_w):
            Mt = M0 * pin.exp6(pin.Motion(t * V))  # LOCAL twist: body-frame motion of O
            P = Mt.actInv(p_w)
            return P[:2] / P[2]

        L = interaction_matrix(P_o[0] / P_o[2], P_o[1] / P_o[2], P_o[2])
        assert_close(L @ V, fd(xy), 1e-8, "L against finite differences")


def test_intrinsics_validation_and_defaults():
    assert DEFAULT_INTRINSICS.width == 1920
    assert Intrinsics.from_mapping(None) is DEFAULT_INTRINSICS
    assert Intrinsics.from_mapping(K.as_dict()) == K
    with pytest.raises(gp.InvalidInputError, match="camera.fx"):
        Intrinsics(fx=-1.0, fy=1.0, cx=0.0, cy=0.0, width=10, height=10)
    with pytest.raises(gp.InvalidInputError, match="camera.width"):
        Intrinsics(fx=1.0, fy=1.0, cx=0.0, cy=0.0, width=10.5, height=10)
    with pytest.raises(gp.InvalidInputError, match="camera.cy"):
        Intrinsics.from_mapping({"fx": 1.0, "fy": 1.0, "cx": 0.0})


def test_the_library_uses_the_rig_s_camera_by_default(tmp_path):
    """Issue 11: one intrinsics object on the rig, used by the library and the CLI alike."""
    import shutil

    shutil.copy(gp.default_urdf_path(), tmp_path / "r.urdf")
    cfg = tmp_path / "r.toml"
    cfg.write_text(gp.config_template().replace('urdf = "uav_gimbal.urdf"', 'urdf = "r.urdf"')
                   + "\n[camera]\nfx = 500.0\nfy = 400.0\ncx = 320.0\ncy = 240.0\n"
                     "width = 640\nheight = 480\n")
    rig = gp.Rig.from_config(cfg)
    assert rig.intrinsics == gp.Intrinsics(500.0, 400.0, 320.0, 240.0, 640, 480)
    st = gp.State.from_rpy([0, 0, 10], [0, 0, 0], gimbal_pitch=0.5)
    m = gp.camera_motion(rig, st)
    point = m.optical.p_f_w + m.optical.R_wf @ [1.0, 0.5, 4.0]
    im = image_motion(m, point)
    assert im.uv[0] == pytest.approx([320.0 + 500.0 / 4.0, 240.0 + 400.0 * 0.5 / 4.0], abs=1e-9)
    batch = gp.batch_motion(rig, gp.StateBatch.from_states([st]))
    assert batch.intrinsics is rig.intrinsics
    assert gp.Rig.default().intrinsics is DEFAULT_INTRINSICS
