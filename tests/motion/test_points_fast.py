"""Points at memory speed: both layouts, both accelerators, accurate far from W's origin.

The numpy code is the fallback and the compiled kernel (numba) the accelerator; they are tested
equal, and each against an extended-precision reference 5 km from the world origin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.motion import kernels

from conftest import assert_close

N = 5000  # above kernels.MIN_KERNEL_SIZE: the kernel runs where numba is installed


@pytest.fixture(params=["numba", "numpy"])
def accel(request):
    if request.param == "numba" and kernels._load() is None:
        pytest.skip("numba is not installed")
    with kernels.using(request.param):
        yield request.param


def reference(f, p_i_w, v_i_w=None):
    """pdot = R^T v_i - v - omega x (R^T (p - p_f)) in extended precision (np.longdouble)."""
    L = np.longdouble
    R, p_f = f.R_wf.astype(L), f.p_f_w.astype(L)
    d = np.asarray(p_i_w, dtype=L) - p_f
    local = d @ R
    w, v = f.twist_local[3:].astype(L), f.twist_local[:3].astype(L)
    cross = np.stack([w[1] * local[:, 2] - w[2] * local[:, 1],
                      w[2] * local[:, 0] - w[0] * local[:, 2],
                      w[0] * local[:, 1] - w[1] * local[:, 0]], axis=1)
    out = -cross - v
    if v_i_w is not None:
        out += np.asarray(v_i_w, dtype=L) @ R
    return out.astype(float), local.astype(float)


@pytest.mark.parametrize("offset", [0.0, 5000.0])
def test_both_layouts_against_extended_precision(rig, scenarios, accel, offset):
    """5 km from W's origin (camera and points): still 1e-12, because the origin is subtracted
    before rotating."""
    rng = np.random.default_rng(11)
    for sc in scenarios[:20]:
        st = sc.state
        shifted = gp.State(p_b_w=st.p_b_w + offset * np.array([0.6, -0.8, 0.0]), R_wb=st.R_wb,
                           v_b_w=st.v_b_w, omega_b_b=st.omega_b_b, gimbal_yaw=st.gimbal_yaw,
                           gimbal_pitch=st.gimbal_pitch, gimbal_yaw_rate=st.gimbal_yaw_rate,
                           gimbal_pitch_rate=st.gimbal_pitch_rate, lock_yaw=st.lock_yaw)
        m = gp.camera_motion(rig, shifted)
        for frame in ("camera", "optical"):
            f = m.frame(frame)
            pts = f.p_f_w + rng.uniform(-40, 40, (N, 3))
            vel = rng.uniform(-3, 3, (N, 3))
            ref_v, ref_p = reference(f, pts, vel)
            ref_static, _ = reference(f, pts)
            cols, vcols = np.ascontiguousarray(pts.T), np.ascontiguousarray(vel.T)
            assert_close(gp.point_velocity(m, pts, None, frame), ref_static, 1e-12, "rows")
            assert_close(gp.point_velocity(m, cols, None, frame, layout="columns"),
                         ref_static.T, 1e-12, "columns")
            assert_close(gp.point_velocity(m, pts, vel, frame), ref_v, 1e-12, "moving rows")
            assert_close(gp.point_velocity(m, cols, vcols, frame, layout="columns"), ref_v.T,
                         1e-12, "moving columns")
            assert_close(gp.point_position(m, pts, frame), ref_p, 1e-12, "position rows")
            assert_close(gp.point_position(m, cols, frame, layout="columns"), ref_p.T, 1e-12,
                         "position columns")


@pytest.mark.parametrize("layout", ["rows", "columns"])
def test_5_km_out_close_to_the_camera_at_1e_12(rig, accel, layout):
    """The tests can fail: 5 km from W's origin, points within 0.5 m of a slowly moving,
    turning camera. The fused form M p - (M p_f + v) loses eps |M| |p| (2e-12 here) and fails;
    subtracting the origin first keeps every point at 1e-12 of its own velocity."""
    st = gp.State.from_rpy([3000.0, -4000.0, 40.0], [0.3, -0.2, 1.1],
                           linear_velocity=[0.05, -0.02, 0.01], angular_velocity=[1.2, -0.8, 1.5],
                           gimbal_yaw=0.4, gimbal_pitch=0.5, gimbal_yaw_rate=0.9,
                           gimbal_pitch_rate=-0.7)
    m = gp.camera_motion(rig, st)
    f = m.camera
    pts = f.p_f_w + np.random.default_rng(2).uniform(-0.5, 0.5, (N, 3))
    ref, _ = reference(f, pts)

    def per_point(a):
        return float(np.max(np.max(np.abs(a - ref), axis=1)
                            / np.maximum(1.0, np.max(np.abs(ref), axis=1))))

    M = -(pin.skew(f.twist_local[3:]) @ f.R_wf.T)
    fused = pts @ M.T - (M @ f.p_f_w + f.twist_local[:3])
    assert per_point(fused) > 1e-12
    got = (gp.point_velocity(m, pts) if layout == "rows" else
           gp.point_velocity(m, np.ascontiguousarray(pts.T), layout="columns").T)
    assert per_point(got) <= 1e-12


def test_the_accelerators_agree(rig, scenarios):
    if kernels._load() is None:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(5)
    m = gp.camera_motion(rig, scenarios[7].state)
    pts = rng.uniform(-100, 100, (20_000, 3))
    cols = np.ascontiguousarray(pts.T)
    out = {}
    for name in ("numba", "numpy"):
        with kernels.using(name):
            out[name] = (gp.point_velocity(m, pts), gp.point_velocity(m, cols, layout="columns"),
                         gp.point_position(m, pts, "optical"))
    for a, b in zip(out["numba"], out["numpy"], strict=True):
        assert_close(a, b, 1e-14, "numba vs numpy")


def test_layouts_shapes_and_views(rig, generic_state, accel):
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(8)
    A = rng.uniform(-10, 10, (3, 3))  # three points as rows, or three as columns
    assert_close(gp.point_velocity(m, A, layout="columns"),
                 gp.point_velocity(m, A.T.copy()).T, 1e-15, "(3, 3) as columns")
    assert not np.allclose(gp.point_velocity(m, A), gp.point_velocity(m, A, layout="columns"))
    one = np.array([3.0, -1.0, 2.0])
    assert_close(gp.point_velocity(m, one, layout="columns"), gp.point_velocity(m, one), 0,
                 "one point")
    assert gp.point_velocity(m, one, layout="columns").shape == (3,)
    big = rng.uniform(-50, 50, (2 * N, 3))
    ref = gp.point_velocity(m, big.copy())
    assert_close(gp.point_velocity(m, np.asfortranarray(big)), ref, 1e-15, "F-order rows")
    assert_close(gp.point_velocity(m, big[::2]), ref[::2], 1e-15, "strided rows")
    cols = big.T  # a (3, N) view of row data: not contiguous rows
    assert_close(gp.point_velocity(m, cols, layout="columns"), ref.T, 1e-15, "column view")
    assert_close(gp.point_velocity(m, big.T.tolist(), layout="columns"), ref.T, 1e-15, "list")
    out = gp.point_velocity(m, np.ascontiguousarray(big.T), layout="columns")
    assert out.shape == (3, 2 * N) and out.flags.c_contiguous


def test_bad_points_and_layouts_are_refused(rig, generic_state, accel):
    m = gp.camera_motion(rig, generic_state)
    pts = np.random.default_rng(1).uniform(-5, 5, (N, 3))
    for layout, arr in (("rows", pts), ("columns", np.ascontiguousarray(pts.T))):
        for bad in (np.nan, np.inf, -np.inf):
            a = arr.copy()
            a.reshape(-1)[1234] = bad
            with pytest.raises(gp.InvalidInputError, match="point.position"):
                gp.point_velocity(m, a, layout=layout)
            with pytest.raises(gp.InvalidInputError, match="point.position"):
                gp.point_position(m, a, layout=layout)
    with pytest.raises(gp.InvalidInputError, match="layout"):
        gp.point_velocity(m, pts, layout="soa")
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        gp.point_velocity(m, np.zeros((4, 10)), layout="columns")
    with pytest.raises(gp.InvalidInputError, match="point.position"):
        gp.point_velocity(m, [[1.0, 2.0], [3.0]], layout="columns")
    with pytest.raises(gp.InvalidInputError, match="point.velocity"):
        gp.point_velocity(m, pts.T.copy(), np.zeros((3, 7)), layout="columns")


def test_many_states_take_columns_too(rig, scenarios):
    states = [s.state for s in scenarios[:300]]
    batch = gp.batch_motion(rig, gp.StateBatch.from_states(states))
    P = np.array([s.p_i_w for s in scenarios[:300]])
    V = np.array([s.v_i_w for s in scenarios[:300]])
    rows = gp.point_velocity(batch, P, V)
    cols = gp.point_velocity(batch, P.T.copy(), V.T.copy(), layout="columns")
    assert cols.shape == (3, 300)
    assert_close(cols, rows.T, 0, "batch columns")
    assert_close(gp.point_position(batch, P.T.copy(), layout="columns"),
                 gp.point_position(batch, P).T, 0, "batch positions")
    for k in (0, 99, 299):
        m = gp.camera_motion(rig, states[k])
        assert_close(rows[k], gp.point_velocity(m, P[k], V[k]), 1e-12, "batch vs one state")
