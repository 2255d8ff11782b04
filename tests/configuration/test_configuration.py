"""The configuration core: one solve for every path, checked against independent truth.

Independent truth here: Pinocchio's own Jacobian of S (the levelling constraint), Pinocchio's
forward kinematics of the packed q (S level, the lock heading held), and the general two-cone
solve against the note-order specialisation and the scalar form against the vectorised one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gimbalpin as gp
from gimbalpin.configuration import ConfigurationSolver
from gimbalpin.configuration.levelling import Levelling, LevelSolution
from gimbalpin.numerics import ARRAY, SCALAR
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch
from rigs import general_rigs, mode_rig

from conftest import assert_close

RIGS = general_rigs()
ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
CASES = [(name, mode) for name in sorted(RIGS) for mode in ("follow", "lock", "none")]


def in_mode(name, mode):
    return RIGS[name].with_settings(stabilizer_mode=mode, lock_yaw=-0.3)


@pytest.mark.parametrize(("name", "mode"), CASES)
def test_scalar_form_equals_the_vectorised_form(name, mode):
    rig = in_mode(name, mode)
    solver = rig.engine.solver
    sc = sample_scenarios(rig, 300, seed=31)
    batch = StateBatch.from_states([s.state for s in sc])
    conf = solver.solve(batch)
    Q, V = conf.q(), conf.v()
    for i, s in enumerate(sc):
        angles, rates = solver.solve_state(s.state)[:2]
        for k, role in enumerate(ROLES):
            assert_close(angles[k], conf.angles[role][i], 1e-13, f"{name} {mode} {i} {role}")
            assert_close(rates[k], conf.rates[role][i], 1e-13, f"{name} {mode} {i} {role} rate")
        q, v = solver.qv(s.state)
        if q[6] * Q[i, 6] < 0:  # q and -q are one attitude
            Q[i, 3:7] *= -1
        assert_close(Q[i], q, 1e-13, f"{name} {mode} {i} q packing")
        assert_close(V[i], v, 1e-13, f"{name} {mode} {i} v packing")


@pytest.mark.parametrize(("name", "mode"), [c for c in CASES if c[1] != "none"])
def test_rates_satisfy_pinocchio_levelling_constraint_and_s_is_level(name, mode):
    """S's angular velocity from Pinocchio's Jacobian has no world-x, world-y part."""
    rig = in_mode(name, mode)
    data = rig.model.createData()
    fid = rig.frame_ids["stabilizer_frame"]
    for s in sample_scenarios(rig, 200, seed=7):
        q, v = rig.engine.solver.qv(s.state)
        J = pin.computeFrameJacobian(rig.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        assert_close((J @ v)[3:5], np.zeros(2), 1e-12, f"{name} {mode} omega_S horizontal")
        R_ws = data.oMf[fid].rotation  # computeFrameJacobian ran the placements
        assert_close(R_ws[:, 2], [0, 0, 1], 1e-13, f"{name} {mode} S level")


def test_note_order_specialisation_equals_the_general_two_cone_solve(rig, scenarios):
    fast = Levelling(rig.stabilizer)
    assert rig.stabilizer.note_order
    general = Levelling(dataclasses.replace(rig.stabilizer, note_order=False))
    R = np.array([s.state.R_wb for s in scenarios])
    W = np.array([s.state.R_wb @ s.state.omega_b_b for s in scenarios])
    Rt = R.transpose(1, 2, 0)
    rows = tuple(tuple(Rt[i, j] for j in range(3)) for i in range(3))
    a = fast.solve(rows, tuple(W.T), ARRAY)._asdict()
    b = general.solve(rows, tuple(W.T), ARRAY)._asdict()
    for f in LevelSolution._fields:
        assert_close(a[f], b[f], 1e-12, f)
    # and eq. (3): -roll, -pitch
    rpy = np.array([s.state.rpy for s in scenarios])
    assert_close(a["q_outer"], -rpy[:, 0], 1e-13, "-roll")
    assert_close(a["q_inner"], -rpy[:, 1], 1e-13, "-pitch")


@settings(max_examples=200, deadline=None)
@given(roll=st.floats(-3.1, 3.1), pitch=st.floats(-1.5, 1.5), yaw=st.floats(-3.1, 3.1),
       w=st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_property_scalar_equals_vector_on_the_pitch_roll_rig(roll, pitch, yaw, w):
    rig = RIGS["pitch-roll"]
    solver = rig.engine.solver
    R = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    margin = solver.flip_margin(R[None])[0]
    if margin < 1e-3:
        return  # too near the mechanism's flip for the solve to be well conditioned
    s = gp.State(np.zeros(3), R, np.zeros(3), w)
    angles, rates = solver.solve_state(s)[:2]
    conf = solver.solve(StateBatch.from_states([s]))
    for k, role in enumerate(ROLES):
        assert abs(angles[k] - conf.angles[role][0]) <= 1e-12 * max(1.0, abs(angles[k]))
        assert abs(rates[k] - conf.rates[role][0]) <= 1e-12 * max(1.0, abs(rates[k]))


def test_lock_holds_the_heading_and_its_rate():
    """Pinocchio's FK of the packed q: the yaw link heads lock_yaw + gimbal_yaw in the world,
    and turns at gimbal_yaw_rate about the vertical whatever the body does."""
    rig = mode_rig("lock", lock_yaw=0.7)
    data = rig.model.createData()
    jid = rig.joints["gimbal_yaw"].joint_id
    for s in sample_scenarios(rig, 100, seed=3):
        q, v = rig.engine.solver.qv(s.state)
        pin.forwardKinematics(rig.model, data, q, v)
        R = data.oMi[jid].rotation
        heading = math.atan2(R[1, 0], R[0, 0])
        want = s.state.lock_yaw + s.state.gimbal_yaw
        assert math.remainder(heading - want, 2 * math.pi) == pytest.approx(0, abs=1e-12)
        omega_w = R @ data.v[jid].angular
        assert omega_w[2] == pytest.approx(s.state.gimbal_yaw_rate, abs=1e-12)


def test_yaw_for_joint_inverts_the_lock_map():
    rig = mode_rig("lock", lock_yaw=1.1, enforce=False)
    solver = rig.engine.solver
    sc = sample_scenarios(rig, 50, seed=8)
    batch = StateBatch.from_states([s.state for s in sc])
    joint = np.linspace(-2.5, 2.5, len(sc))
    again = StateBatch(batch.p_b_w, batch.R_wb, batch.v_b_w, batch.omega_b_b,
                       solver.yaw_for_joint(batch, joint), batch.gimbal_pitch, 0.0, 0.0,
                       batch.lock_yaw)
    assert_close(solver.solve(again).angles["gimbal_yaw"], joint, 1e-12, "joint back")


def test_limit_errors_say_what_the_mode_means():
    follow = mode_rig("follow")
    with pytest.raises(gp.JointLimitError, match=r"^gimbal.yaw: ") as info:
        gp.camera_motion(follow, gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_yaw=3.0))
    assert "lock" not in str(info.value)
    lock = mode_rig("lock", lock_yaw=3.0)
    with pytest.raises(gp.JointLimitError, match="in lock mode the yaw joint"):
        gp.camera_motion(lock, gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_yaw=0.2))
    batch = StateBatch.from_states([gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_yaw=0.2)] * 3)
    with pytest.raises(gp.JointLimitError, match=r"gimbal.yaw\[0\].*in lock mode"):
        gp.batch_motion(lock, batch)


def test_singularity_is_named_with_its_measure(rig):
    st_ = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.3])
    with pytest.raises(gp.SingularityError, match="pitch at \\+-90 deg") as info:
        gp.configure(rig, st_)
    assert info.value.measure < 1e-6
    # no stabilizer, no singularity
    gp.configure(mode_rig("none"), st_)


def test_lock_mode_needs_the_yaw_joint_on_s_about_its_z():
    from rigs import edited_default

    text = edited_default(
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0.3 0 0"/>')
    rig = gp.Rig.from_urdf_string(text, settings=gp.RigSettings(stabilizer_mode="lock"))
    with pytest.raises(gp.RigError, match="lock mode needs the gimbal yaw joint"):
        ConfigurationSolver(rig)


def test_the_solver_is_held_by_the_rig_s_engine_and_dies_with_the_rig():
    import gc
    import weakref

    rig = mode_rig("follow")
    ref = weakref.ref(rig.engine.solver)
    assert rig.engine.solver is ref() and rig.engine is rig.engine
    copy = rig.copy()
    assert copy.model is rig.model and copy.engine is not rig.engine
    assert copy.engine.data is not rig.engine.data
    del rig
    gc.collect()
    assert ref() is None


def test_scalar_and_array_backends_agree_on_wrapping():
    for x in (-7.0, -math.pi, -1.0, 0.0, 2.0, math.pi, 9.5):
        a = x - 2 * math.pi * SCALAR.rint(x / (2 * math.pi))
        b = float(x - 2 * math.pi * ARRAY.rint(np.array(x) / (2 * math.pi)))
        assert a == b


def test_scalar_quaternion_equals_the_vectorised_one_and_pinocchio():
    from gimbalpin.rotations import quaternion_xyzw, quaternions_xyzw

    rng = np.random.default_rng(3)
    R = np.array([pin.exp3(rng.normal(size=3) * s) for s in np.linspace(0, 3.2, 400)])
    R[:4] = [np.eye(3), np.diag([1, -1, -1.0]), np.diag([-1, 1, -1.0]), np.diag([-1, -1, 1.0])]
    many = quaternions_xyzw(R)
    for i, M in enumerate(R):
        one = np.array(quaternion_xyzw(M.tolist()))
        assert_close(one, many[i], 1e-15, f"rotation {i}")
        ref = pin.Quaternion(M).coeffs()
        assert_close(one * np.sign(one @ ref), ref, 1e-15, f"rotation {i} vs Pinocchio")


@pytest.mark.parametrize("name", sorted(RIGS))
def test_pack_puts_each_value_at_its_joint_index(name):
    """Q, v by the index tables: role joints at theirs, held joints at q0, other rates zero."""
    rig = RIGS[name]
    solver = rig.engine.solver
    state = sample_scenarios(rig, 1, seed=3)[0].state
    j = solver.solve_state(state)
    R = state.R_wb.tolist()
    q, v = solver.pack(state.p_b_w.tolist(), R, state.v_b_w.tolist(),
                       state.omega_b_b.tolist(), j.angles, j.rates)
    want_q = list(solver.q0_list)
    want_q[0:3] = state.p_b_w.tolist()
    want_q[3:7] = gp.rotations.quaternion_xyzw(R)
    want_v = [0.0] * solver.nv
    want_v[0:3] = (state.R_wb.T @ state.v_b_w).tolist()
    want_v[3:6] = state.omega_b_b.tolist()
    for k, (iq, iv) in enumerate(zip(solver.iq, solver.iv, strict=True)):
        want_q[iq], want_v[iv] = j.angles[k], j.rates[k]
    assert q == want_q
    assert_close(v, want_v, 1e-15, name)
    assert solver.pack(state.p_b_w.tolist(), R, None, None, j.angles, None) == (q, None)
