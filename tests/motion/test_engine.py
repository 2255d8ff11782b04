"""The rig's engine: one owner of derived state, the limit policy, error indices, mixed locks."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.backend import SCALAR
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.sensor.aim import aim
from gimbalpin.state import StateBatch
from rigs import mode_rig

from conftest import assert_close

SRC = Path(gp.__file__).parent


def test_no_module_level_cache_keyed_by_a_rig():
    """No module keeps a dictionary (weak or not) at module level: derived state is the rig's."""
    offenders = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
            if value is None:
                continue
            text = ast.unparse(value)
            if "WeakKeyDictionary" in text or "WeakValueDictionary" in text or "lru_cache" in text:
                offenders.append(f"{path.relative_to(SRC)}: {ast.unparse(node)[:80]}")
    assert not offenders, offenders


def test_no_library_function_writes_the_callers_data(rig, generic_state):
    """camera_motion, frame_pose and the aim run on the engine's own Data, never a user's."""
    assert not hasattr(gp.model.RigModel, "data")
    engine = rig.engine
    assert engine is rig.engine and engine.data is rig.engine.data
    assert engine.gimbal.data is engine.data
    m = gp.camera_motion(rig, generic_state)
    other = rig.copy()
    m2 = gp.camera_motion(other, generic_state)
    assert other.engine is not rig.engine and other.engine.solver is not rig.engine.solver
    assert_close(m.camera.twist_local, m2.camera.twist_local, 0, "copies agree")


def test_lock_inverse_for_floats_and_arrays_and_the_rate_gain():
    rig = mode_rig("lock", lock_yaw=0.4, enforce=False)
    solver = rig.engine.solver
    sc = sample_scenarios(rig, 40, seed=5)
    batch = StateBatch.from_states([s.state for s in sc])
    joint = np.linspace(-3.0, 3.0, len(sc))
    alpha = solver.yaw_for_joint(batch, joint)
    for i, s in enumerate(sc):
        lev = solver.level(s.state.R_wb.tolist(), (0.0, 0.0, 0.0), SCALAR)
        a = solver.state_yaw(lev, float(joint[i]), s.state.lock_yaw, SCALAR)
        assert a == pytest.approx(alpha[i], abs=1e-13)
        j = solver.gimbal(lev, a, 0.0, 0.0, 0.0, s.state.lock_yaw, SCALAR)
        assert math.remainder(j.angles[2] - joint[i], 2 * math.pi) == pytest.approx(0, abs=1e-12)
    # joint rate = offset + gain * state rate, the gain read from the core, not probed
    lev = solver.level(sc[0].state.R_wb.tolist(), sc[0].state.omega_b_b.tolist(), SCALAR)
    r0 = solver.gimbal(lev, 0.1, 0.2, 0.0, 0.0, None, SCALAR).rates
    r1 = solver.gimbal(lev, 0.1, 0.2, 1.0, 1.0, None, SCALAR).rates
    assert (r1[2] - r0[2], r1[3] - r0[3]) == pytest.approx(solver.rate_gain, abs=1e-15)


def test_limit_policies_raise_clamp_ignore(rig):
    slot = rig.joints["gimbal_pitch"]
    states = StateBatch.from_rpy(np.zeros((3, 3)), np.zeros((3, 3)),
                                 gimbal_pitch=[0.0, slot.upper + 0.3, slot.lower - 0.2])
    with pytest.raises(gp.JointLimitError) as err:
        gp.configure(rig, states)
    assert err.value.index == 1 and err.value.field == "gimbal.pitch[1]"
    clamped = gp.configure(rig, states, limits="clamp")
    assert clamped.clamped["gimbal_pitch"].tolist() == [False, True, True]
    assert clamped.angles["gimbal_pitch"].tolist() == [0.0, slot.upper, slot.lower]
    ignored = gp.configure(rig, states, limits="ignore")
    assert ignored.angles["gimbal_pitch"][1] == pytest.approx(slot.upper + 0.3)
    # the batch path clamps the same way: equal to the reference path at the clipped angles
    motion = gp.batch_motion(rig, states, limits="clamp")
    want = gp.camera_motion(rig, states[1].replace(gimbal_pitch=slot.upper))
    assert_close(motion.camera.R_wf[1], want.camera.R_wf, 1e-14, "clamped pose")
    with pytest.raises(gp.InvalidInputError, match="limits"):
        gp.configure(rig, states, limits="clip")


def test_singularity_errors_carry_the_index_and_the_kind(rig):
    R = np.array([np.eye(3)] * 5)
    R[3] = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # pitch 90 deg: the body x vertical
    states = StateBatch(np.zeros((5, 3)), R)
    with pytest.raises(gp.SingularityError) as err:
        gp.batch_motion(rig, states)
    assert err.value.index == 3 and err.value.kind == "stabilizer"
    assert "(state 3)" in str(err.value)


def test_a_batch_mixing_per_state_lock_headings_with_the_configs():
    rig = mode_rig("lock", lock_yaw=-0.3, enforce=False)
    sc = sample_scenarios(rig, 12, seed=21)
    states = [s.state.replace(lock_yaw=None) if i % 3 else s.state.replace(lock_yaw=0.9 + 0.4 * i)
              for i, s in enumerate(sc)]
    batch = StateBatch.from_states(states)
    assert np.isnan(batch.lock_yaw[1]) and batch.lock_yaw[0] == 0.9
    assert batch[1].lock_yaw is None and batch[3].lock_yaw == pytest.approx(2.1)
    motion = gp.batch_motion(rig, batch)
    for i, s in enumerate(states):
        ref = gp.camera_motion(rig, s)
        assert_close(motion.camera.R_wf[i], ref.camera.R_wf, 1e-12, f"pose {i}")
        assert_close(motion.camera.twist_local[i], ref.camera.twist_local, 1e-12, f"twist {i}")


@pytest.mark.parametrize("bad", [{"body": {}}, None, "state", 3.0])
def test_the_library_names_the_argument_it_cannot_use(rig, bad):
    with pytest.raises(gp.InvalidInputError, match="^state"):
        gp.camera_motion(rig, bad)
    with pytest.raises(gp.InvalidInputError, match="^states"):
        gp.configure(rig, bad)
    with pytest.raises(gp.InvalidInputError, match="^rig"):
        gp.camera_motion(bad, gp.State.from_rpy([0, 0, 1], [0, 0, 0]))


def test_aim_previous_and_pipeline_arguments_are_named(rig, generic_state):
    with pytest.raises(gp.InvalidInputError, match="^previous"):
        aim(rig, generic_state, [20.0, 5.0, 0.0], previous="x")
    with pytest.raises(gp.InvalidInputError, match="^frame"):
        gp.frame_pose(rig, generic_state, frame=3)
    with pytest.raises(gp.InvalidInputError, match="^rig"):
        gp.frame_pose(gp.camera_motion(rig, generic_state), generic_state)
    pipe = gp.Pipeline(rig)
    s = generic_state
    with pytest.raises(gp.InvalidInputError, match="^p_b_w"):
        pipe(list(s.p_b_w), s.R_wb, s.v_b_w, s.omega_b_b, 0.0, 0.0, 0.0, 0.0, np.zeros(3))
    with pytest.raises(gp.InvalidInputError, match="^p_i_w"):
        pipe(s.p_b_w, s.R_wb, s.v_b_w, s.omega_b_b, 0.0, 0.0, 0.0, 0.0, [1.0, 2.0, 3.0])


def test_pipeline_state_refuses_an_overflow_naming_the_input(rig):
    s = gp.State.from_rpy([0, 0, 10], [0.1, 0.2, 0.3], angular_velocity=[1e308, 1e308, 0])
    with pytest.raises(gp.InvalidInputError, match="body.angular_velocity"):
        gp.Pipeline(rig).state(s, [1e308, -1e308, 0.0])


def test_one_aim_solves_the_stabilizer_once(rig, generic_state, monkeypatch):
    solver = rig.engine.solver
    calls = []
    real = type(solver.levelling).solve

    def counting(self, *args, **kwargs):
        calls.append(1)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(type(solver.levelling), "solve", counting)
    a = aim(rig, generic_state.replace(gimbal_yaw=0.0, gimbal_pitch=0.0), [30.0, 4.0, 0.0])
    assert a.axis_error <= 1e-9
    assert len(calls) == 1
