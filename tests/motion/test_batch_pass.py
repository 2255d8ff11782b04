"""The batch path's one compiled pass: its configuration core, limits and errors as numpy's.

The pass compiles the configuration core's own functions (:mod:`gimbalpin.motion._numba_batch`);
these tests hold it to the numpy code (the reference and fallback) and to the single-state
path, in every mode and limit policy, and to the same errors with the same index and kind.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.motion.batch import batch_motion
from gimbalpin.motion.kernels import MIN_KERNEL_SIZE, using
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch

from conftest import TOL_EXACT, assert_close

numba = pytest.importorskip("numba")
N = MIN_KERNEL_SIZE // 3 + 300  # more than one chunk of 256 states, above the smallest batch


def _both(rig, batch, **kw):
    with using("numpy"):
        ref = batch_motion(rig, batch, frames=("camera",), **kw)
    with using("numba"):
        got = batch_motion(rig, batch, frames=("camera",), **kw)
    return ref, got


def _same(ref, got, label):
    assert_close(got.camera.twist_local, ref.camera.twist_local, TOL_EXACT, f"{label} twist")
    assert_close(got.camera.R_wf, ref.camera.R_wf, TOL_EXACT, f"{label} R")
    for role in ref.configuration.angles:
        assert_close(got.configuration.angles[role], ref.configuration.angles[role], TOL_EXACT,
                     f"{label} {role}")
        assert_close(got.configuration.rates[role], ref.configuration.rates[role], TOL_EXACT,
                     f"{label} {role} rate")
    for role, mask in ref.configuration.clamped.items():
        assert np.array_equal(got.configuration.clamped[role], mask), f"{label} {role} clamped"


def _wide(rig, seed):
    """States whose gimbal angles run past the limits (for the policies)."""
    sc = sample_scenarios(rig, N, seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for s in sc:
        st = s.state
        out.append(gp.State(st.p_b_w, st.R_wb, st.v_b_w, st.omega_b_b,
                            float(rng.uniform(-4.0, 4.0)), float(rng.uniform(-2.5, 2.5)),
                            st.gimbal_yaw_rate, st.gimbal_pitch_rate, st.lock_yaw))
    return out


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
@pytest.mark.parametrize("limits", ["clamp", "ignore"])
def test_policies_equal_numpy_and_the_single_state_path(free_rig, mode, limits):
    rig = free_rig.with_settings(stabilizer_mode=mode, lock_yaw=-0.7)
    states = _wide(rig, 5)
    batch = StateBatch.from_states(states)
    ref, got = _both(rig, batch, limits=limits)
    _same(ref, got, f"{mode}/{limits}")
    if limits == "clamp":
        assert got.configuration.any_clamped.any()
    solver = rig.engine.solver
    for i in range(0, N, 61):  # the single-state core (floats), and Pinocchio where unclipped
        j = solver.solve_state(states[i], limits)
        for k, role in enumerate(got.configuration.angles):
            assert_close(got.configuration.angles[role][i], j.angles[k], TOL_EXACT, f"{i} {role}")
            assert_close(got.configuration.rates[role][i], j.rates[k], TOL_EXACT, f"{i} {role}")
        if limits == "ignore":  # (the rig's own policy: camera_motion's)
            m = gp.camera_motion(rig, states[i])
            assert_close(got.camera.twist_local[i], m.camera.twist_local, TOL_EXACT, f"{i}")


def test_raise_policy_names_the_first_state_beyond_a_limit(rig):
    for mode in ("follow", "lock", "none"):
        r = rig.with_settings(stabilizer_mode=mode)
        sc = sample_scenarios(r, N, seed=3)
        states = [s.state for s in sc]
        for i, pitch in ((700, 3.0), (650, -3.0)):  # 650 comes first: its error is the one
            st = states[i]
            states[i] = gp.State(st.p_b_w, st.R_wb, st.v_b_w, st.omega_b_b, st.gimbal_yaw,
                                 pitch, st.gimbal_yaw_rate, st.gimbal_pitch_rate, st.lock_yaw)
        batch = StateBatch.from_states(states)
        errors = []
        for name in ("numpy", "numba"):
            with using(name), pytest.raises(gp.JointLimitError) as info:
                batch_motion(r, batch)
            errors.append(info.value)
        assert errors[0].index == errors[1].index == 650
        assert str(errors[0]) == str(errors[1])


@pytest.mark.parametrize("mode", ["follow", "lock"])
def test_singularity_errors_carry_the_index_and_kind_of_numpy(rig, mode):
    r = rig.with_settings(stabilizer_mode=mode)
    sc = sample_scenarios(r, N, seed=4)
    states = [s.state for s in sc]
    for i in (300, 900):  # in the second and fourth chunks
        states[i] = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2])
    batch = StateBatch.from_states(states)
    errors = []
    for name in ("numpy", "numba"):
        with using(name), pytest.raises(gp.SingularityError) as info:
            batch_motion(r, batch)
        errors.append(info.value)
    assert errors[0].index == errors[1].index == 300
    assert errors[0].kind == errors[1].kind == "stabilizer"
    assert str(errors[0]) == str(errors[1])


@pytest.mark.filterwarnings("ignore::numba.core.errors.NumbaIRAssumptionWarning")
def test_the_compiled_core_is_the_core(rig):
    """The pass's levelling rows are level_note's / level_general's on each state's floats."""
    from gimbalpin.configuration.levelling import level_general, level_note
    from gimbalpin.motion import _numba_batch as nb
    from gimbalpin.motion._numba_chain import CH
    from gimbalpin.numerics import SCALAR

    sc = sample_scenarios(rig, CH, seed=6)
    K = rig.engine.solver.levelling.constants
    for note in (True, False):
        Z = np.zeros(nb._ZROWS * CH)
        for k, s in enumerate(sc):
            R, w = s.state.R_wb, s.state.R_wb @ s.state.omega_b_b
            for i in range(3):
                for j in range(3):
                    Z[(3 * i + j) * CH + k] = R[i, j]
                Z[(12 + i) * CH + k] = w[i]
        nb._level(Z, CH, note, K)
        for k, s in enumerate(sc):
            R = s.state.R_wb.tolist()
            w = (s.state.R_wb @ s.state.omega_b_b).tolist()
            want = level_note(R, w, SCALAR) if note else level_general(K, R, w, SCALAR)
            got = [Z[(nb._LEV + f) * CH + k] for f in range(len(want))]
            assert_close(got, list(want), 1e-14, f"state {k}, note {note}")


def test_atan2_of_the_pass():
    from numba import njit

    from gimbalpin.motion._numba_math import atan2

    @njit
    def run(y, x, out):
        for k in range(y.shape[0]):
            out[k] = atan2(y[k], x[k])

    rng = np.random.default_rng(0)
    y = rng.normal(size=20000) * 10.0 ** rng.integers(-8, 8, 20000)
    x = rng.normal(size=20000) * 10.0 ** rng.integers(-8, 8, 20000)
    y = np.concatenate([y, [0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 0.0, -0.0, 1e-300, -1e300]])
    x = np.concatenate([x, [-1.0, -1.0, 0.0, 0.0, 0.0, 0.0, -0.0, -0.0, -1e300, 1e-300]])
    out = np.empty_like(x)
    run(y, x, out)
    ref = np.arctan2(y, x)
    assert np.all(np.abs(out - ref) <= 2 * np.spacing(np.abs(ref)))
    assert np.array_equal(np.signbit(out), np.signbit(ref))
    out2 = np.empty(1)
    run(np.array([np.nan]), np.array([1.0]), out2)
    assert np.isnan(out2[0])
