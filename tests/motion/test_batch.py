"""The batch path equals the reference path on every rig the configs accept, in every mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.motion.batch import BLOCK, batch_motion
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch
from rigs import general_rigs, mode_rig

from conftest import assert_close

TOL = 1e-12
RIGS = general_rigs()
TWISTS = ("twist_local", "twist_world_aligned", "twist_spatial")


def _compare(rig, name, sc, res, V=True):
    for i, s in enumerate(sc):
        m = gp.camera_motion(rig, s.state)
        conf = gp.configure(rig, s.state)
        for role in ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch"):
            assert_close(res.configuration.angles[role][i], m.q[rig.joints[role].idx_q], TOL,
                         f"{name} {i} {role} angle")
            assert_close(res.configuration.rates[role][i], m.v[rig.joints[role].idx_v], TOL,
                         f"{name} {i} {role} rate")
            assert_close(res.configuration.angles[role][i], conf.angles[role][0], TOL,
                         f"{name} {i} {role} vs configure")
        for frame in ("stabilizer", "camera", "optical"):
            a, b = m.frame(frame), res.frame(frame)
            assert_close(b.R_wf[i], a.R_wf, TOL, f"{name} {i} {frame} R")
            assert_close(b.p_f_w[i], a.p_f_w, TOL, f"{name} {i} {frame} p")
            for ref in TWISTS:
                assert_close(getattr(b, ref)[i], getattr(a, ref), TOL, f"{name} {i} {frame} {ref}")
            for ref in ("local", "world_aligned", "spatial"):
                assert_close(b.twist(ref)[i], a.twist(ref), TOL, f"{name} {i} {frame} twist({ref})")
        v = s.v_i_w if V else None
        assert_close(res.p_i_c[i], gp.point_position(m, s.p_i_w), TOL, f"{name} {i} p_i_c")
        assert_close(res.pdot_i_c[i], gp.point_velocity(m, s.p_i_w, v), TOL, f"{name} {i} pdot")


@pytest.mark.parametrize("name", sorted(RIGS))
def test_batch_equals_the_reference_path_on_every_rig(name):
    rig = RIGS[name]
    sc = sample_scenarios(rig, 300, seed=21)
    batch = StateBatch.from_states([s.state for s in sc])
    P = np.array([s.p_i_w for s in sc])
    V = np.array([s.v_i_w for s in sc])
    res = batch_motion(rig, batch, P, V)
    _compare(rig, name, sc, res)
    # points reached the same way as for one state
    optical = gp.point_velocity(res, P, V, "optical")
    for i in (0, 17, 299):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(optical[i], gp.point_velocity(m, sc[i].p_i_w, sc[i].v_i_w, "optical"), TOL,
                     f"{name} {i} optical point")
        assert_close(gp.point_position(res, P)[i], gp.point_position(m, P[i]), TOL, "position")


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
@pytest.mark.parametrize("name", ["default", "pitch-roll", "rotated-stabilizer", "mounted"])
def test_batch_in_every_mode_with_a_per_state_lock_heading(mode, name):
    rig = RIGS[name].with_settings(stabilizer_mode=mode, lock_yaw=0.4)
    sc = sample_scenarios(rig, 150, seed=5)
    if mode == "lock":  # the sampler gives every state its own heading
        assert len({s.state.lock_yaw for s in sc}) == len(sc)
    batch = StateBatch.from_states([s.state for s in sc])
    assert (batch.lock_yaw is not None) == (mode == "lock")
    P = np.array([s.p_i_w for s in sc])
    res = batch_motion(rig, batch, P)
    _compare(rig, f"{name}/{mode}", sc, res, V=False)


def test_lock_heading_per_state_matters():
    """The bug this design fixes: a batch must carry each state's lock heading."""
    rig = mode_rig("lock", lock_yaw=0.0)
    states = [gp.State.from_rpy([0, 0, 5], [0.1, 0.2, 0.3], gimbal_yaw=0.1, gimbal_pitch=0.4,
                                lock_yaw=h) for h in (-1.0, 0.5, 1.2)]
    res = batch_motion(rig, StateBatch.from_states(states))
    for i, s in enumerate(states):
        heading = math.atan2(res.camera.R_wf[i][1, 0], res.camera.R_wf[i][0, 0])
        assert heading == pytest.approx(s.lock_yaw + 0.1, abs=1e-12)


def test_blocks_shared_points_and_frame_selection(rig):
    sc = sample_scenarios(rig, 3 * BLOCK // 2 + 7, seed=4)
    batch = StateBatch.from_states([s.state for s in sc])
    point = np.array([5.0, -3.0, 0.0])
    res = batch_motion(rig, batch, point)  # one point for all states, over two blocks
    assert res.pdot_i_c.shape == (len(sc), 3) and len(res) == len(sc)
    for i in (0, BLOCK - 1, BLOCK, len(sc) - 1):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(res.pdot_i_c[i], gp.point_velocity(m, point), TOL, f"state {i}")
        assert_close(gp.point_velocity(res, point)[i], gp.point_velocity(m, point), TOL,
                     f"point_velocity on the batch, state {i}")
    only = batch_motion(rig, batch, frames=("camera",))
    assert only.stabilizer is None and only.optical is None and only.p_i_c is None
    assert_close(only.camera.twist_local, res.camera.twist_local, 0, "same camera")
    with pytest.raises(gp.InvalidInputError, match="frame"):
        only.frame("optical")


def test_batch_errors_name_the_state(rig):
    sc = sample_scenarios(rig, 10, seed=2)
    states = [s.state for s in sc]
    states[6] = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2])
    with pytest.raises(gp.SingularityError, match="state 6"):
        batch_motion(rig, StateBatch.from_states(states))
    states[6] = gp.State.from_rpy([0, 0, 0], [0.1, 0.2, 0.2], gimbal_pitch=3.0)
    with pytest.raises(gp.JointLimitError, match=r"gimbal.pitch\[6\]"):
        batch_motion(rig, StateBatch.from_states(states))
    batch = StateBatch.from_states([s.state for s in sc])
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        batch_motion(rig, batch, np.zeros((3, 3)))
    with pytest.raises(gp.InvalidInputError, match="point.velocity"):
        batch_motion(rig, batch, np.zeros(3), [np.nan, 0, 0])
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        gp.point_velocity(batch_motion(rig, batch), np.zeros((4, 3)))
