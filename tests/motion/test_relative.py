"""Eq. (14) and (18), one kernel over any frame motion, against independent truth.

Truth: finite differences of the point's position in the moving frame (Pinocchio's poses at
t +- h), and the reference path (camera_motion + point_velocity). Every caller's form (the
batch path's numpy and compiled passes, the one-state affine map, the hot path's scalar
inline) is compared with the kernel.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.motion.batch import batch_motion
from gimbalpin.motion.kernels import using
from gimbalpin.motion.relative import (
    FrameAt,
    FrameLike,
    relative_position,
    relative_velocity,
    soa_points,
    velocity_map,
)
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch

from conftest import TOL_EXACT, TOL_FD, assert_close


def _pose_at(rig, q, v, t):
    """R_wc, p_c_w after moving for time t along (v) from q (Pinocchio's integrate)."""
    model, data = rig.model, rig.model.createData()
    pin.framesForwardKinematics(model, data, pin.integrate(model, q, v * t))
    M = data.oMf[rig.frame_ids["camera_frame"]]
    return M.rotation.copy(), M.translation.copy()


def test_kernel_equals_finite_differences(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    p, u = np.array([12.0, -4.0, 3.0]), np.array([0.7, -0.2, 0.4])
    h = 1e-4

    def p_c(t):
        R, o = _pose_at(rig, m.q, m.v, t)
        return R.T @ (p + u * t - o)

    fd = (-p_c(2 * h) + 8 * p_c(h) - 8 * p_c(-h) + p_c(-2 * h)) / (12 * h)
    assert_close(relative_velocity(m.camera, p, u), fd, TOL_FD, "eq. (18) vs FD")
    assert_close(relative_position(m.camera, p), p_c(0.0), TOL_EXACT, "eq. (14)")


def test_frame_motions_satisfy_the_protocol(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    sc = sample_scenarios(rig, 5, seed=1)
    res = batch_motion(rig, StateBatch.from_states([s.state for s in sc]))
    for f in (m.camera, m.optical, res.camera, FrameAt(np.eye(3), np.zeros(3), np.zeros(3),
                                                        np.zeros(3))):
        assert isinstance(f, FrameLike)
    local = FrameAt.from_local(m.camera.R_wf, m.camera.p_f_w, m.camera.twist_local)
    assert_close(local.omega_f_w, m.camera.omega_f_w, TOL_EXACT, "from_local omega")
    assert_close(local.v_f_w, m.camera.v_f_w, TOL_EXACT, "from_local v")


@pytest.mark.parametrize("accel", ["numpy", "numba"])
def test_one_state_many_points_and_the_affine_map(rig, generic_state, accel):
    if accel == "numba":
        pytest.importorskip("numba")
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(3)
    P, U = rng.uniform(-80, 80, (1000, 3)), rng.uniform(-3, 3, (1000, 3))
    want = relative_velocity(m.camera, P, U)
    assert want.shape == (1000, 3)
    with using(accel):
        assert_close(gp.point_velocity(m, P, U), want, TOL_EXACT, "point_velocity")
        assert_close(gp.point_velocity(m, P[0]), relative_velocity(m.camera, P[0]), TOL_EXACT,
                     "one static point")
        assert_close(gp.point_position(m, P), relative_position(m.camera, P), TOL_EXACT, "p")
    M, b = velocity_map(m.camera)
    affine = (P - m.camera.p_f_w) @ M.T - b + U @ m.camera.R_wf
    assert_close(affine, want, TOL_EXACT, "velocity_map")
    assert_close(b, m.camera.twist_local[:3], TOL_EXACT, "b = v_f_f")


@pytest.mark.parametrize("accel", ["numpy", "numba"])
def test_n_states_through_the_kernel(rig, accel):
    if accel == "numba":
        pytest.importorskip("numba")
    sc = sample_scenarios(rig, 800, seed=9)
    batch = StateBatch.from_states([s.state for s in sc])
    P = np.array([s.p_i_w for s in sc])
    U = np.array([s.v_i_w for s in sc])
    with using(accel):
        res = batch_motion(rig, batch, P, U)
        f = res.camera
        pv, bad = soa_points(f.RT, f.p, f.omega, f.v, P, U, True)
        pp, _ = soa_points(f.RT, f.p, f.omega, f.v, P[3], None, False)
    assert bad == 0
    want = relative_velocity(f, P, U)  # the protocol's views of the same frame
    assert_close(pv, want, TOL_EXACT, "soa velocity")
    assert_close(res.pdot_i_c, want, TOL_EXACT, "batch path's points")
    assert_close(pp, relative_position(f, P[3]), TOL_EXACT, "soa position")
    for i in (0, 399, 799):
        m = gp.camera_motion(rig, sc[i].state)
        assert_close(want[i], relative_velocity(m.camera, P[i], U[i]), TOL_EXACT, f"state {i}")


def test_the_hot_path_inline_equals_the_kernel(rig, scenarios):
    """The one documented specialisation (pipeline.py's scalar eq. (18) in C's LOCAL form)."""
    pipe = gp.Pipeline(rig)
    for s in scenarios[:50]:
        for vel in (None, s.v_i_w):
            _, pdot = pipe.state(s.state, s.p_i_w, vel)
            m = gp.camera_motion(rig, s.state)
            assert_close(pdot, relative_velocity(m.camera, s.p_i_w, vel), TOL_EXACT, "hot path")
