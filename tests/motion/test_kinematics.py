"""Camera pose and twist through Pinocchio: reference frames and invariants."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.conventions import R_CO_OPTICAL
from gimbalpin.motion.kinematics import FRAME_ROLES_OF

from conftest import assert_close

FRAMES = ("camera", "optical", "stabilizer", "body")


def test_local_and_local_world_aligned_are_related_by_R_wf(rig, scenarios):
    for sc in scenarios[:200]:
        m = gp.camera_motion(rig, sc.state)
        for name in FRAMES:
            f = m.frame(name)
            assert_close(f.twist_world_aligned[:3], f.R_wf @ f.twist_local[:3], 1e-13,
                         f"{name} linear")
            assert_close(f.twist_world_aligned[3:], f.R_wf @ f.twist_local[3:], 1e-13,
                         f"{name} angular")


def test_world_linear_part_is_not_the_origin_velocity(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    c = m.camera
    assert_close(c.twist_spatial[3:], c.twist_world_aligned[3:], 1e-15, "angular")
    expected = c.twist_world_aligned[:3] + np.cross(c.p_f_w, c.twist_spatial[3:])
    assert_close(c.twist_spatial[:3], expected, 1e-13, "WORLD linear = v + p x omega")
    assert np.max(np.abs(c.twist_spatial[:3] - c.v_f_w)) > 1.0  # really different here
    assert c.twist("spatial") is c.twist_spatial
    assert c.twist(pin.WORLD) is c.twist_spatial
    assert c.twist("local") is c.twist_local
    assert c.twist(pin.LOCAL_WORLD_ALIGNED) is c.twist_world_aligned



REFS = {"local": pin.LOCAL, "world_aligned": pin.LOCAL_WORLD_ALIGNED, "spatial": pin.WORLD}


def test_jacobian_route_equals_frame_velocity(rig, scenarios):
    """Independent Pinocchio route: computeFrameJacobian(q, frame, ref) @ v."""
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)
        for name in FRAMES:
            fid = rig.frame_ids[FRAME_ROLES_OF[name]]
            for ref, enum in REFS.items():
                J = pin.computeFrameJacobian(rig.model, rig.model.createData(), m.q, fid, enum)
                assert_close(J @ m.v, m.frame(name).twist(ref), 1e-12, f"{name} {ref}")


def test_frame_jacobian_times_v_equals_the_frame_velocity(rig, generic_state):
    """Pinocchio's computeFrameJacobian(q, frame, ref) @ v against getFrameVelocity."""
    m = gp.camera_motion(rig, generic_state)
    data = rig.model.createData()
    fid = rig.frame_ids["optical_frame"]
    for ref, want in ((pin.WORLD, m.optical.twist_spatial), (pin.LOCAL, m.optical.twist_local),
                      (pin.LOCAL_WORLD_ALIGNED, m.optical.twist_world_aligned)):
        J = pin.computeFrameJacobian(rig.model, data, m.q, fid, ref)
        assert_close(J @ m.v, want, 1e-12, f"J v in {ref}")


def test_pose_only_route_equals_motion_pose(rig, scenarios):
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)
        for name in FRAMES:
            M = gp.frame_pose(rig, sc.state, name)
            assert_close(M.rotation, m.frame(name).R_wf, 1e-15, name)
            assert_close(M.translation, m.frame(name).p_f_w, 1e-15, name)


def test_zero_rates_give_zero_twists(rig):
    st = gp.State.from_rpy([4, -3, 20], [0.3, -0.5, 2.0], gimbal_yaw=0.7, gimbal_pitch=0.9)
    m = gp.camera_motion(rig, st)
    for name in FRAMES:
        for ref in ("local", "world_aligned", "spatial"):
            np.testing.assert_array_equal(m.frame(name).twist(ref), np.zeros(6))


def test_pure_translation_moves_every_frame_alike(rig):
    v = np.array([3.0, -2.0, 1.0])
    st = gp.State.from_rpy([0, 0, 0], [0.2, 0.1, 0.5], linear_velocity=v,
                           gimbal_yaw=0.4, gimbal_pitch=0.3)
    m = gp.camera_motion(rig, st)
    for name in FRAMES:
        assert_close(m.frame(name).v_f_w, v, 1e-15, name)
        assert_close(m.frame(name).omega_f_w, np.zeros(3), 1e-15, name)


def test_optical_frame_axes(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    assert_close(m.optical.R_wf, m.camera.R_wf @ R_CO_OPTICAL, 1e-15, "R_WO = R_WC R_CO")
    assert_close(m.optical.p_f_w, m.camera.p_f_w, 1e-15, "same origin")
    assert_close(m.optical.omega_f_w, m.camera.omega_f_w, 1e-15, "same angular velocity")


def test_camera_origin_velocity_is_the_body_point_velocity(rig, generic_state):
    """C is fixed in B (it sits at S's origin): v_C = v_B + omega_B x (p_C - p_B), in W."""
    m = gp.camera_motion(rig, generic_state)
    st = generic_state
    expected = st.v_b_w + np.cross(st.R_wb @ st.omega_b_b, m.camera.p_f_w - st.p_b_w)
    assert_close(m.camera.v_f_w, expected, 1e-14, "v_C")


def test_bad_reference_and_frame_names(rig, generic_state):
    with pytest.raises(gp.InvalidInputError, match="reference"):
        gp.camera_motion(rig, generic_state).camera.twist("global")
    with pytest.raises(gp.InvalidInputError, match="frame"):
        gp.frame_pose(rig, generic_state, "lens")
    with pytest.raises(gp.InvalidInputError, match="frame"):
        gp.camera_motion(rig, generic_state).frame("lens")
