"""The batch path equals the single-state Pinocchio path on every rig the configs accept."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.model.build import GimbalParams, attach_gimbal, build_rig
from gimbalpin.model.rig import RigSettings
from gimbalpin.motion.batch import BatchKinematics, batch_motion
from gimbalpin.state import StateBatch
from rigs import iris_urdf, rotated_stabilizer_rig

from conftest import assert_close

TOL = 1e-12


def built(**kw):
    text, settings = build_rig(GimbalParams(**kw))
    return gp.Rig.from_urdf_string(text, settings=settings)


def rigs():
    out = {"default": gp.Rig.default(), "pitch-roll": built(stabilizer_order="pitch-roll"),
           "mounted": built(camera_offset=(0.03, -0.01, 0.02), camera_rpy=(0.1, 0.3, -0.2)),
           "rotated-stabilizer": rotated_stabilizer_rig()}
    text = gp.default_urdf_path().read_text().replace("</robot>", """
  <joint name="gear" type="revolute"><parent link="base_link"/><child link="gear_link"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="gear_link"/></robot>""")
    out["held-joint"] = gp.Rig.from_urdf_string(text, settings=RigSettings(held={"gear": 0.7}))
    iris = iris_urdf()
    if iris is not None:
        t, s = attach_gimbal(iris, "iris__base_link")
        out["iris"] = gp.Rig.from_urdf_string(t, settings=s)
    return out


RIGS = rigs()


@pytest.mark.parametrize("name", sorted(RIGS))
def test_batch_equals_the_single_state_path(name):
    rig = RIGS[name]
    sc = gp.sample_scenarios(rig, 400, seed=21)
    batch = StateBatch.from_states([s.state for s in sc])
    P = np.array([s.p_i_w for s in sc])
    V = np.array([s.v_i_w for s in sc])
    res = BatchKinematics(rig).run(batch, P, V)
    for i, s in enumerate(sc):
        m = gp.camera_motion(rig, s.state)
        assert_close(res.stabilizer_angles[i], m.q[[rig.joints["stabilizer_roll"].idx_q,
                                                    rig.joints["stabilizer_pitch"].idx_q]],
                     TOL, f"{name} {i} stabilizer angles")
        assert_close(res.stabilizer_rates[i], m.v[rig.stabilizer_v], TOL,
                     f"{name} {i} stabilizer rates")
        for frame in ("stabilizer", "camera", "optical"):
            a, b = m.frame(frame), getattr(res, frame)
            assert_close(b.R_wf[i], a.R_wf, TOL, f"{name} {i} {frame} R")
            assert_close(b.p_f_w[i], a.p_f_w, TOL, f"{name} {i} {frame} p")
            for ref in ("twist_local", "twist_local_world_aligned", "twist_world"):
                assert_close(getattr(b, ref)[i], getattr(a, ref), TOL, f"{name} {i} {frame} {ref}")
        assert_close(res.p_i_c[i], gp.point_position(m, s.p_i_w), TOL, f"{name} {i} p_i_c")
        assert_close(res.pdot_i_c[i], gp.point_velocity(m, s.p_i_w, s.v_i_w), TOL,
                     f"{name} {i} pdot_i_c")
    optical = res.optical.point_velocity(P, V)
    for i in (0, 17, 399):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(optical[i], gp.point_velocity(m, sc[i].p_i_w, sc[i].v_i_w, "optical"), TOL,
                     f"{name} {i} optical point")


def test_blocks_shared_points_and_frame_selection(rig):
    sc = gp.sample_scenarios(rig, 3 * BatchKinematics.BLOCK // 2 + 7, seed=4)
    batch = StateBatch.from_states([s.state for s in sc])
    point = np.array([5.0, -3.0, 0.0])
    res = batch_motion(rig, batch, point)  # one point for all states, over two blocks
    assert res.pdot_i_c.shape == (len(sc), 3)
    for i in (0, BatchKinematics.BLOCK - 1, BatchKinematics.BLOCK, len(sc) - 1):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(res.pdot_i_c[i], gp.point_velocity(m, point), TOL, f"state {i}")
    only = BatchKinematics(rig).run(batch, frames=("camera",))
    assert only.stabilizer is None and only.optical is None and only.p_i_c is None
    assert_close(only.camera.twist_local, res.camera.twist_local, 0, "same camera")


def test_batch_errors_name_the_state(rig):
    sc = gp.sample_scenarios(rig, 10, seed=2)
    states = [s.state for s in sc]
    states[6] = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2])
    with pytest.raises(gp.SingularityError, match="state 6"):
        batch_motion(rig, StateBatch.from_states(states))
    states[6] = gp.State.from_rpy([0, 0, 0], [0.1, 0.2, 0.2], gimbal_pitch=3.0)
    with pytest.raises(gp.InvalidInputError, match=r"gimbal.pitch\[6\]"):
        batch_motion(rig, StateBatch.from_states(states))
    batch = StateBatch.from_states([s.state for s in sc])
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        batch_motion(rig, batch, np.zeros((3, 3)))
    with pytest.raises(gp.InvalidInputError, match="point.velocity"):
        batch_motion(rig, batch, np.zeros(3), [np.nan, 0, 0])
