"""The compiled batch pass on 3-axis heads (motion/_numba_head) equals the numpy walk and the
reference path (Pinocchio on the core's q, v), in follow and lock mode, with gimbal_joints
true and false states mixed; and every limit policy and every refusal ends as the numpy
code's (the same error, the same state's index)."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.motion.batch_kernel import run_head
from gimbalpin.motion.kernels import MIN_KERNEL_SIZE, using
from gimbalpin.state import StateBatch
from head3_rigs import HEAD_RIGS, bundled, random_state, states_for

from conftest import TOL_EXACT, assert_close

numba = pytest.importorskip("numba")
N = MIN_KERNEL_SIZE // 3 + 17  # just above the compiled pass's smallest batch
ATTRS = ("R_wf", "p_f_w", "omega_f_w", "v_f_w", "twist_local")


def _spied(rig, monkeypatch):
    """Count the compiled pass's runs on this rig (so that a test cannot pass on numpy alone)."""
    chain = rig.engine.chain
    assert chain._pass is run_head
    calls = []

    def spy(*args):
        out = run_head(*args)
        calls.append(out[0])
        return out

    monkeypatch.setattr(chain, "_pass", spy)
    return calls


def _mixed(rig, states, rng):
    """Every 4th state gives the joints' own angles (gimbal_joints, within the limits); in lock
    mode every 3rd takes the config's heading (0 on these rigs), the others their own, with
    the gimbal yaw from it that keeps the camera's heading (an attitude the head reaches)."""
    lock = rig.settings.stabilizer_mode == "lock"
    lim = rig.engine.solver.limits
    out = []
    for i, s in enumerate(states):
        if lock and i % 3:
            held = float(rng.uniform(-np.pi, np.pi))
            s = s.replace(lock_yaw=held, gimbal_yaw=s.gimbal_yaw - held)
        if i % 4 == 1:
            y, r, p = (float(rng.uniform(max(lo, -1.0), min(hi, 1.0)))
                       for lo, hi in (lim["gimbal_yaw"], lim["gimbal_roll"], lim["gimbal_pitch"]))
            s = s.replace(gimbal_joints=True, gimbal_yaw=y, gimbal_roll=r, gimbal_pitch=p)
        out.append(s)
    # a state giving its joints whose fields, as an attitude, would be refused (follow mode:
    # the body's x axis vertical): taken as given by both
    out[5] = gp.State.from_rpy([1.0, 2.0, 3.0], [0.0, np.pi / 2, 0.0], [1.0, 0, 0], [0, 0.5, 0],
                               gimbal_yaw=0.2, gimbal_pitch=0.1, gimbal_roll=-0.1,
                               gimbal_yaw_rate=0.3, gimbal_joints=True)
    return out


def _equal(got, ref, label):
    for frame in ("stabilizer", "camera", "optical"):
        for attr in ATTRS:
            assert_close(getattr(got.frame(frame), attr), getattr(ref.frame(frame), attr),
                         TOL_EXACT, f"{label} {frame} {attr}: compiled vs numpy")
    for attr in ("p_i_c", "pdot_i_c"):
        assert_close(getattr(got, attr), getattr(ref, attr), TOL_EXACT, f"{label} {attr}")
    conf, cref = got.configuration, ref.configuration
    assert set(conf.angles) == set(cref.angles) == {"gimbal_yaw", "gimbal_roll", "gimbal_pitch"}
    for role in cref.angles:
        assert_close(conf.angles[role], cref.angles[role], TOL_EXACT, f"{label} {role}")
        assert_close(conf.rates[role], cref.rates[role], TOL_EXACT, f"{label} {role} rate")
        assert np.array_equal(conf.clamped[role], cref.clamped[role]), f"{label} {role} clamped"


def _run_both(rig, batch, monkeypatch, *args, **kw):
    with using("numpy"):
        ref = gp.batch_motion(rig, batch, *args, **kw)
    calls = _spied(rig, monkeypatch)
    with using("numba"):
        got = gp.batch_motion(rig, batch, *args, **kw)
    assert calls == [-1], calls  # the compiled pass ran and finished
    return got, ref


@pytest.mark.parametrize("mode", ["follow", "lock"])
@pytest.mark.parametrize("name", sorted(HEAD_RIGS))
def test_compiled_equals_numpy_and_reference(name, mode, monkeypatch):
    rig = HEAD_RIGS[name](mode)
    rng = np.random.default_rng(41)
    states = _mixed(rig, states_for(name, rig, mode, rng, N), rng)
    P = rng.normal(size=(N, 3)) * 30
    V = np.where(np.arange(N)[:, None] % 2, rng.normal(size=(N, 3)), 0.0)
    got, ref = _run_both(rig, StateBatch.from_states(states), monkeypatch, P, V)
    _equal(got, ref, f"{name}/{mode}")
    for i in range(0, N, 53):  # independent truth: Pinocchio on each state
        m = gp.camera_motion(rig, states[i])
        for frame in ("stabilizer", "camera", "optical"):
            for attr in ATTRS:
                assert_close(getattr(got.frame(frame), attr)[i], getattr(m.frame(frame), attr),
                             TOL_EXACT, f"{name}/{mode} state {i} {frame} {attr}")
        assert_close(got.p_i_c[i], gp.point_position(m, P[i]), TOL_EXACT, f"state {i} point")
        assert_close(got.pdot_i_c[i], gp.point_velocity(m, P[i], V[i]), TOL_EXACT,
                     f"state {i} point velocity")
    given = np.array([s.gimbal_joints for s in states])
    assert given.any() and not given.all()
    assert np.array_equal(got.configuration.angles["gimbal_roll"][given],
                          np.array([s.gimbal_roll for s in states])[given])


def _beyond_limits(rig, rng):
    """N states within the bundled head's limits (lock mode: each holding its body's heading),
    two commanding a pitch beyond them and one giving a pitch joint beyond them."""
    states = [random_state(rng, tilt=0.2, pitch=(0.0, 1.0), roll=0.1) for _ in range(N)]
    if rig.settings.stabilizer_mode == "lock":
        states = [s.replace(lock_yaw=float(np.arctan2(s.R_wb[1, 0], s.R_wb[0, 0])))
                  for s in states]
    for i in (100, 400):
        states[i] = states[i].replace(gimbal_pitch=np.radians(130))
    states[7] = states[7].replace(gimbal_joints=True, gimbal_pitch=np.radians(-150))
    return StateBatch.from_states(states)


@pytest.mark.parametrize("mode", ["follow", "lock"])
@pytest.mark.parametrize("policy", ["clamp", "ignore"])
def test_limit_policies_equal_numpy(policy, mode, monkeypatch):
    rig = bundled(mode)
    batch = _beyond_limits(rig, np.random.default_rng(42))
    got, ref = _run_both(rig, batch, monkeypatch, np.array([5.0, 1.0, -20.0]), limits=policy)
    _equal(got, ref, policy)
    clamped = got.configuration.clamped["gimbal_pitch"]
    if policy == "clamp":  # the three states beyond the pitch joint's limits, and only they
        assert np.flatnonzero(clamped).tolist() == [7, 100, 400]
        lo, hi = rig.engine.solver.limits["gimbal_pitch"]
        assert got.configuration.angles["gimbal_pitch"][[7, 100]].tolist() == [lo, hi]
    else:
        assert not clamped.any()


def _same_error(rig, batch, error, monkeypatch, **kw):
    with using("numpy"), pytest.raises(error) as ref:
        gp.batch_motion(rig, batch, **kw)
    calls = _spied(rig, monkeypatch)
    with using("numba"), pytest.raises(error) as got:
        gp.batch_motion(rig, batch, **kw)
    assert str(got.value) == str(ref.value)
    assert got.value.index == ref.value.index
    return calls, got.value


@pytest.mark.parametrize("mode", ["follow", "lock"])
def test_raise_policy_raises_the_numpy_error(mode, monkeypatch):
    rig = bundled(mode)
    calls, err = _same_error(rig, _beyond_limits(rig, np.random.default_rng(43)),
                             gp.JointLimitError, monkeypatch, limits="raise")
    assert calls == [7], calls  # the pass's verdict: the first state beyond a limit
    assert err.index == 7


def test_gimbal_lock_raises_the_numpy_error(monkeypatch):
    rig = bundled(enforce_limits=False)
    rng = np.random.default_rng(44)
    states = [random_state(rng) for _ in range(N)]
    states[3] = states[3].replace(gimbal_joints=True, gimbal_roll=np.pi / 2)  # given: taken
    states[600] = gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_roll=np.pi / 2, gimbal_yaw=0.3)
    calls, err = _same_error(rig, StateBatch.from_states(states), gp.SingularityError,
                             monkeypatch)
    assert calls == [600] and err.index == 600 and "gimbal lock" in str(err)


def test_undefined_heading_raises_the_numpy_error(monkeypatch):
    rig = bundled()
    rng = np.random.default_rng(45)
    states = [random_state(rng, tilt=0.2, pitch=(0.0, 1.0), roll=0.1) for _ in range(N)]
    states[650] = gp.State.from_rpy([0, 0, 0], [0.0, np.pi / 2, 0.0], gimbal_pitch=0.3)
    calls, err = _same_error(rig, StateBatch.from_states(states), gp.SingularityError,
                             monkeypatch)
    assert calls == [650] and err.index == 650 and "heading" in str(err)


def test_a_point_not_finite_is_the_numpy_error(monkeypatch):
    rig = bundled()
    rng = np.random.default_rng(46)
    batch = StateBatch.from_states(
        [random_state(rng, tilt=0.2, pitch=(0.0, 1.0), roll=0.1) for _ in range(N)])
    P = rng.normal(size=(N, 3)) * 10
    P[500, 1] = np.nan
    with using("numpy"), pytest.raises(gp.InvalidInputError) as ref:
        gp.batch_motion(rig, batch, P)
    calls = _spied(rig, monkeypatch)
    with using("numba"), pytest.raises(gp.InvalidInputError) as got:
        gp.batch_motion(rig, batch, P)
    assert str(got.value) == str(ref.value)
    assert calls == [-1 - 3]  # the pass flagged the position in C (and so its velocity)
