"""The batch path's compiled pass equals its numpy walk and the reference path, in every mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.motion.batch import batch_motion
from gimbalpin.motion.kernels import MIN_KERNEL_SIZE, using
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch
from rigs import general_rigs

from conftest import TOL_EXACT, assert_close

numba = pytest.importorskip("numba")
N = MIN_KERNEL_SIZE // 3 + 17  # just above the compiled pass's smallest batch
RIGS = general_rigs()
ATTRS = ("R_wf", "p_f_w", "omega_f_w", "v_f_w", "twist_local")


def _mixed_lock(sc):
    """Every third state takes the config's heading, the others their own (limits off: the
    sampler chose the gimbal yaw for the state's own heading)."""
    return [gp.State(s.state.p_b_w, s.state.R_wb, s.state.v_b_w, s.state.omega_b_b,
                     s.state.gimbal_yaw, s.state.gimbal_pitch, s.state.gimbal_yaw_rate,
                     s.state.gimbal_pitch_rate, None if i % 3 == 0 else s.state.lock_yaw)
            for i, s in enumerate(sc)]


def _check(rig, label):
    sc = sample_scenarios(rig, N, seed=31)
    states = _mixed_lock(sc) if rig.settings.stabilizer_mode == "lock" else [s.state for s in sc]
    batch = StateBatch.from_states(states)
    P = np.array([s.p_i_w for s in sc])
    V = np.array([s.v_i_w for s in sc])
    with using("numpy"):
        ref = batch_motion(rig, batch, P, V)
    with using("numba"):
        got = batch_motion(rig, batch, P, V)
    for frame in ("stabilizer", "camera", "optical"):
        for attr in ATTRS:
            assert_close(getattr(got.frame(frame), attr), getattr(ref.frame(frame), attr),
                         TOL_EXACT, f"{label} {frame} {attr}: compiled vs numpy")
    for attr in ("p_i_c", "pdot_i_c"):
        assert_close(getattr(got, attr), getattr(ref, attr), TOL_EXACT, f"{label} {attr}")
    for role in got.configuration.angles:  # the compiled core's atan2: within 2 ulp
        assert_close(got.configuration.angles[role], ref.configuration.angles[role], TOL_EXACT,
                     role)
        assert_close(got.configuration.rates[role], ref.configuration.rates[role], TOL_EXACT,
                     f"{role} rate")
    for i in range(0, N, 97):  # independent truth: Pinocchio on each state
        m = gp.camera_motion(rig, states[i])
        for frame in ("stabilizer", "camera", "optical"):
            a, b = m.frame(frame), got.frame(frame)
            for attr in ATTRS:
                assert_close(getattr(b, attr)[i], getattr(a, attr), TOL_EXACT,
                             f"{label} state {i} {frame} {attr}")
        assert_close(got.pdot_i_c[i], gp.point_velocity(m, P[i], V[i]), TOL_EXACT,
                     f"{label} state {i} point velocity")
        assert_close(got.p_i_c[i], gp.point_position(m, P[i]), TOL_EXACT, f"{label} {i}")


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
def test_compiled_equals_numpy_and_reference_default_rig(mode):
    _check(RIGS["default"].with_settings(stabilizer_mode=mode, lock_yaw=0.4,
                                         enforce_limits=False), f"default/{mode}")


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
@pytest.mark.parametrize("name", sorted(set(RIGS) - {"default"}))
def test_compiled_equals_numpy_and_reference_every_rig(name, mode):
    rig = RIGS[name]
    try:
        rig = rig.with_settings(stabilizer_mode=mode, lock_yaw=0.4, enforce_limits=False)
    except gp.RigError:  # lock mode needs the yaw joint on S about its z axis
        pytest.skip(f"{name} has no lock mode")
    _check(rig, f"{name}/{mode}")


def test_chain_arrays_are_read_from_the_model():
    """The kernel's constants are the URDF's (a rotated placement, a held joint), not ours."""
    for name in ("rotated-stabilizer", "held-joint"):
        rig = RIGS[name]
        chain = rig.engine.chain
        A = chain.arrays
        steps = chain._steps
        assert len(A.parent) == len(steps)
        for s, (j, _, Rm, tm, role, _axis) in enumerate(steps):
            assert_close(A.R[s], Rm, 0, f"{name} step {s} R")
            assert_close(A.t[s], tm, 0, f"{name} step {s} t")
            if role is not None:
                M = rig.model.jointPlacements[j]
                assert_close(A.R[s], M.rotation, 0, f"{name} {role} placement")
                assert_close(A.axis[s], rig.joints[role].axis, 0, f"{name} {role} axis")
        if name == "rotated-stabilizer":
            assert not np.allclose(A.R, np.eye(3))
        else:  # the held joint hangs on the body and carries no frame: not in the chain
            assert sorted(A.role.tolist()) == [0, 1, 2, 3]


def test_blocks_chunks_and_shared_point(rig):
    """Over blocks of 8192 and chunks of 256, with one point for every state."""
    sc = sample_scenarios(rig, 9000, seed=8)
    batch = StateBatch.from_states([s.state for s in sc])
    point, vel = np.array([5.0, -3.0, 1.0]), np.array([0.5, 0.2, -0.1])
    with using("numpy"):
        ref = batch_motion(rig, batch, point, vel, frames=("camera",))
    with using("numba"):
        got = batch_motion(rig, batch, point, vel, frames=("camera",))
    assert got.optical is None and got.stabilizer is None
    assert_close(got.camera.twist_local, ref.camera.twist_local, TOL_EXACT, "twist")
    assert_close(got.pdot_i_c, ref.pdot_i_c, TOL_EXACT, "points")
    for i in (0, 255, 256, 8191, 8192, 8999):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(got.pdot_i_c[i], gp.point_velocity(m, point, vel), TOL_EXACT, f"{i}")


def test_errors_name_the_state_in_the_compiled_pass(rig):
    sc = sample_scenarios(rig, N, seed=2)
    states = [s.state for s in sc]
    states[690] = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2])
    with using("numba"), pytest.raises(gp.SingularityError, match="state 690"):
        batch_motion(rig, StateBatch.from_states(states))


def test_sincos_of_the_kernel():
    from gimbalpin.motion import _numba_chain as chain

    x = np.concatenate([np.linspace(-7, 7, 200), [0.0, -0.0, 1e-300, np.pi / 4, 3 * np.pi / 4,
                                                  1e4 + 0.3, -9.9e4, 2e5, 1e12, np.nan, np.inf]])
    x = np.concatenate([x, np.zeros(chain.CH - len(x))])
    c, s = np.empty(chain.CH), np.empty(chain.CH)
    chain._sincos(x, chain.CH, c, s)
    ok = np.isfinite(x)
    assert_close(c[ok], np.cos(x[ok]), 2e-16, "cos")
    assert_close(s[ok], np.sin(x[ok]), 2e-16, "sin")
    assert np.isnan(c[~ok]).all() and np.isnan(s[~ok]).all()


# lock mode with "raise": the sampled states turn some yaws beyond the limits, so the batch
# raises (tested with the errors above); the other eight pairs return.
@pytest.mark.parametrize("mode, limits", [(m, p) for m in ("follow", "lock", "none")
                                          for p in ("raise", "clamp", "ignore")
                                          if (m, p) != ("lock", "raise")])
def test_gimbal_joints_taken_from_inputs_equal_numpy(mode, limits):
    """The joints the pass leaves to the inputs (run_batch) equal the numpy walk's, exactly."""
    rig = RIGS["default"].with_settings(stabilizer_mode=mode, lock_yaw=0.4, enforce_limits=False)
    sc = sample_scenarios(rig, N, seed=11)
    states = _mixed_lock(sc) if mode == "lock" else [s.state for s in sc]
    batch = StateBatch.from_states(states)
    with using("numpy"):
        ref = batch_motion(rig, batch, frames=("camera",), limits=limits).configuration
    with using("numba"):
        got = batch_motion(rig, batch, frames=("camera",), limits=limits).configuration
    for role in ("gimbal_yaw", "gimbal_pitch"):
        np.testing.assert_array_equal(got.clamped[role], ref.clamped[role], f"{mode} {role}")
        if mode == "lock" and role == "gimbal_yaw":  # computed by the core: its atan2, 2 ulp
            assert_close(got.angles[role], ref.angles[role], TOL_EXACT, role)
            assert_close(got.rates[role], ref.rates[role], TOL_EXACT, role)
            continue
        np.testing.assert_array_equal(got.angles[role], ref.angles[role], f"{mode} {role}")
        np.testing.assert_array_equal(got.rates[role], ref.rates[role], f"{mode} {role} rate")
