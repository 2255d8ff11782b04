"""Stabilizer modes as gimbals fly them: follow (the note), lock (heading held), none (FPV)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.model.settings import RigSettings
from gimbalpin.routes.check import run_check, sample_scenarios
from gimbalpin.scenario import Scenario
from gimbalpin.state import StateBatch
from rigs import edited_default

from conftest import assert_close


def mode_rig(mode, lock_yaw=0.7, enforce=True):
    return gp.Rig.from_urdf_string(
        gp.default_urdf_path().read_text(),
        settings=RigSettings(stabilizer_mode=mode, lock_yaw=lock_yaw, enforce_limits=enforce))


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
def test_every_mode_agrees_with_finite_differences(mode):
    rig = mode_rig(mode, enforce=False)
    report = run_check(rig, sample_scenarios(rig, 300, seed=13))
    assert report.passed, report.format_table()
    assert "adjoint" in report.routes and "pinocchio" in report.routes
    assert ("closed_form" in report.routes) == (mode == "follow")


@pytest.mark.parametrize("mode", ["lock", "none"])
def test_batch_and_pipeline_in_every_mode(mode):
    rig = mode_rig(mode, enforce=False)
    sc = sample_scenarios(rig, 200, seed=3)
    batch = StateBatch.from_states([s.state for s in sc])
    P = np.array([s.p_i_w for s in sc])
    res = gp.batch_motion(rig, batch, P)
    pipe = gp.Pipeline(rig)
    for i, s in enumerate(sc):
        m = gp.camera_motion(rig, s.state)
        assert_close(res.camera.twist_local[i], m.camera.twist_local, 1e-12, "batch twist")
        assert_close(res.pdot_i_c[i], gp.point_velocity(m, s.p_i_w), 1e-12, "batch point")
        twist, pdot = pipe.state(s.state, s.p_i_w)
        assert_close(twist, m.camera.twist_local, 1e-12, "pipeline twist")


def test_lock_holds_the_heading_while_the_body_turns():
    rig = mode_rig("lock", lock_yaw=0.7)
    for yaw in (-1.5, 0.0, 1.3):  # within the yaw joint's reach (+-165 deg) of 1.0
        st = gp.State.from_rpy([0, 0, 5], [0.2, -0.1, yaw], angular_velocity=[0.1, 0.2, 0.9],
                               gimbal_yaw=0.3, gimbal_pitch=0.4, gimbal_yaw_rate=0.2)
        m = gp.camera_motion(rig, st)
        heading = math.atan2(m.camera.R_wf[1, 0], m.camera.R_wf[0, 0])
        assert heading == pytest.approx(1.0, abs=1e-12)  # lock_yaw + alpha
        assert_close(m.stabilizer.R_wf[:, 2], [0, 0, 1], 1e-13, "S level")
        # the camera yaws only with the gimbal's own rate, whatever the body does
        m_still = gp.camera_motion(rig, gp.State.from_rpy([0, 0, 5], [0.2, -0.1, yaw],
                                                          gimbal_yaw=0.3, gimbal_pitch=0.4))
        assert abs(m_still.camera.omega_f_w[2]) < 1e-14


def test_none_is_rigid_on_the_body():
    rig = mode_rig("none")
    st = gp.State.from_rpy([1, 2, 3], [0.3, -0.2, 0.5], angular_velocity=[0.4, -0.2, 0.3])
    m = gp.camera_motion(rig, st)
    assert_close(m.stabilizer.R_wf, st.R_wb, 1e-15, "S = B's axes")
    assert_close(m.stabilizer.omega_f_w, st.R_wb @ st.omega_b_b, 1e-15, "S turns with B")
    # no singularity without a stabilizer
    gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2]))


def test_lock_limits_apply_to_the_joint_angle():
    rig = mode_rig("lock", lock_yaw=3.0)
    st = gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_yaw=0.2)  # joint would be 3.2 rad
    with pytest.raises(gp.InvalidInputError, match="gimbal.yaw.*gimbal_yaw"):
        gp.camera_motion(rig, st)


def test_lock_needs_a_vertical_yaw_axis_on_S():
    text = edited_default(
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0.3 0 0"/>')
    rig = gp.Rig.from_urdf_string(text, settings=RigSettings(stabilizer_mode="lock"))
    with pytest.raises(gp.RigError, match="lock mode"):
        gp.camera_motion(rig, gp.State.from_rpy([0, 0, 0], [0, 0, 0]))


def test_modes_in_configs(tmp_path):
    import shutil

    shutil.copy(gp.default_urdf_path(), tmp_path / "r.urdf")
    base = gp.config_template().replace('urdf = "uav_gimbal.urdf"', 'urdf = "r.urdf"')
    cfg = tmp_path / "lock.toml"
    cfg.write_text(base.replace('mode = "follow"', 'mode = "lock"').replace(
        "lock_yaw = 0.0", "lock_yaw = 1.2"))
    rig = gp.Rig.from_config(cfg)
    assert rig.settings.stabilizer_mode == "lock" and rig.settings.lock_yaw == 1.2
    cfg.write_text(base.replace('mode = "follow"', 'mode = "orbit"'))
    with pytest.raises(gp.InvalidInputError, match="stabilizer.mode"):
        gp.Rig.from_config(cfg)
    cfg.write_text(base.replace('mode = "follow"', 'mode = "lock"').replace(
        "lock_yaw = 0.0", 'lock_yaw = "north"'))
    with pytest.raises(gp.InvalidInputError, match="stabilizer.lock_yaw"):
        gp.Rig.from_config(cfg)


def test_lock_yaw_given_by_the_state_overrides_the_config(tmp_path):
    rig = mode_rig("lock", lock_yaw=0.7)
    st = gp.State.from_dict({"body": {"position": [0, 0, 5], "rpy": [0.1, 0.0, 0.5]},
                             "gimbal": {"yaw": 0.2, "pitch": 0.3, "lock_yaw": -0.4}})
    assert st.lock_yaw == -0.4 and st.to_dict()["gimbal"]["lock_yaw"] == -0.4
    m = gp.camera_motion(rig, st)
    assert math.atan2(m.camera.R_wf[1, 0], m.camera.R_wf[0, 0]) == pytest.approx(-0.2, abs=1e-12)
    report = run_check(rig, [Scenario(st, np.array([5.0, 1.0, 0.0]), np.zeros(3))])
    assert report.passed, report.format_table()
    twist, _ = gp.Pipeline(rig).state(st, [5.0, 1.0, 0.0])
    assert_close(twist, m.camera.twist_local, 1e-12, "pipeline honours it")
    with pytest.raises(gp.InvalidInputError, match="gimbal.lock_yaw"):
        gp.State(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), lock_yaw=float("nan"))
