"""The flow field of every pixel, its two parts, the ground plane and motion blur.

Truth: the single-point path (point_velocity of the 3-D point behind each pixel, then the
optics' image velocity), finite differences of the projection along the exact motion, the
interaction matrix of the optics, and the ray-plane intersection by world coordinates.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import gimbalpin as gp
from gimbalpin.motion import kernels
from gimbalpin.motion.optics import Intrinsics, image_from_optical, interaction_matrix, project
from gimbalpin.routes.finite_differences import advance
from gimbalpin.sensor.blur import blur_length, motion_blur
from gimbalpin.sensor.flow import flow_field, flow_parts
from gimbalpin.sensor.ground import ground_depth

from conftest import assert_close

K = Intrinsics(fx=55.0, fy=52.0, cx=31.5, cy=23.2, width=64, height=48)  # 3072 pixels >= kernel
EPS32 = float(np.finfo(np.float32).eps)


@pytest.fixture(params=["numba", "numpy"])
def accel(request):
    """Run a test with each accelerator (numba where installed), restoring the choice."""
    if request.param == "numba" and kernels._load() is None:
        pytest.skip("numba is not installed")
    with kernels.using(request.param):
        yield request.param


def pixels(k):
    i, j = np.meshgrid(np.arange(k.height), np.arange(k.width), indexing="ij")
    return i, j


def world_points(motion, depth, k):
    """The static world point behind each pixel (H*W, 3), from its depth."""
    i, j = pixels(k)
    Z = depth.astype(np.float64).reshape(-1)
    P = np.column_stack([((j.reshape(-1) - k.cx) / k.fx) * Z, ((i.reshape(-1) - k.cy) / k.fy) * Z,
                         Z])
    o = motion.optical
    return o.p_f_w + P @ o.R_wf.T


def reference_flow(motion, depth, k):
    """(H, W, 2): point_velocity + image_from_optical of the 3-D point behind each pixel."""
    p_w = world_points(motion, np.where(np.isfinite(depth) & (depth > 0), depth, 1.0), k)
    im = image_from_optical(gp.point_position(motion, p_w, "optical"),
                            gp.point_velocity(motion, p_w, frame="optical"), k)
    return im.uv_dot.reshape(k.height, k.width, 2)


def assert_pixels(got, ref, tol, what, valid=None, size=None):
    """Per pixel: |got - ref|_inf <= tol * max(1, |size|_inf) (size: default ref)."""
    valid = np.isfinite(ref).all(axis=-1) if valid is None else valid
    g, r = got[valid].astype(np.float64), ref[valid]
    err = np.max(np.abs(g - r), axis=-1)
    size = r if size is None else np.asarray(size, dtype=np.float64)[valid]
    scale = np.maximum(1.0, np.max(np.abs(size), axis=-1))
    worst = float(np.max(err / scale)) if err.size else 0.0
    assert worst <= tol, f"{what}: worst scaled error {worst:.3e} > {tol:g}"


def random_depth(rng, k, dtype=np.float64, invalid=True):
    d = rng.uniform(0.5, 300.0, (k.height, k.width))
    if invalid:
        flat = d.reshape(-1)
        idx = rng.choice(flat.size, 60, replace=False)
        flat[idx] = rng.choice([0.0, -0.0, -3.0, np.nan, np.inf, -np.inf], 60)
    return d.astype(dtype)


def test_every_pixel_equals_the_single_point_path(rig, scenarios, accel):
    rng = np.random.default_rng(1)
    for sc in scenarios[:12]:
        m = gp.camera_motion(rig, sc.state)
        depth = random_depth(rng, K)
        ref = reference_flow(m, depth, K)
        valid = np.isfinite(depth) & (depth > 0)
        f64 = flow_field(m, depth, K)
        assert f64.dtype == np.float64 and f64.shape == (48, 64, 2)
        assert_pixels(f64, ref, 1e-9, "float64", valid)
        f32 = flow_field(m, depth.astype(np.float32), K)
        assert f32.dtype == np.float32
        ref32 = reference_flow(m, depth.astype(np.float32), K)  # the float32 depths themselves
        assert_pixels(f32, ref32, EPS32, "float32", valid)
        assert not np.isfinite(f64[~valid]).any() and not np.isfinite(f32[~valid]).any()


def test_the_full_frame_in_both_dtypes_and_accelerators_agree(rig, scenarios):
    m = gp.camera_motion(rig, scenarios[3].state)
    k = gp.Intrinsics.from_mapping(None)  # 1920x1080
    depth = random_depth(np.random.default_rng(2), k, np.float32)
    out = {}
    for name in ("numpy",) + (("numba",) if kernels._load() is not None else ()):
        with kernels.using(name):
            out[name] = flow_field(m, depth, k)
    if "numba" in out:  # the same operations in the same order: equal to the bit
        assert np.array_equal(out["numba"], out["numpy"], equal_nan=True)
    ref = reference_flow(m, depth, k)
    valid = np.isfinite(depth) & (depth > 0)
    assert_pixels(out["numpy"], ref, EPS32, "1920x1080 float32", valid)


def test_against_finite_differences_of_the_projection(rig, scenarios, accel):
    """Static world points behind the pixels, projected at t = +-h, +-2h along the motion."""
    rng = np.random.default_rng(3)
    checked = 0
    for sc in scenarios[20:30]:
        m = gp.camera_motion(rig, sc.state)
        depth = rng.uniform(2.0, 80.0, (K.height, K.width))
        p_w = world_points(m, depth, K)

        def uv(t, sc=sc, p_w=p_w):
            mt = gp.camera_motion(rig, advance(sc.state, t))
            return project(K, gp.point_position(mt, p_w, "optical"))[0]

        h = 1e-4
        fd = (uv(-2 * h) - 8 * uv(-h) + 8 * uv(h) - uv(2 * h)) / (12 * h)
        assert_pixels(flow_field(m, depth, K), fd.reshape(K.height, K.width, 2), 1e-7,
                      "finite differences")
        checked += 1
    assert checked == 10


def test_invalid_depths_never_give_a_finite_flow(rig, generic_state, accel):
    m = gp.camera_motion(rig, generic_state)
    bad = [0.0, -0.0, -1.0, -1e-30, np.nan, -np.nan, np.inf, -np.inf]
    for dtype in (np.float64, np.float32):
        depth = np.full((K.height, K.width), 7.0, dtype=dtype)
        depth.reshape(-1)[: 8 * 300] = np.tile(np.array(bad, dtype=dtype), 300)
        is_bad = ~(np.isfinite(depth) & (depth > 0))
        flow = flow_field(m, depth, K)
        parts = flow_parts(m, depth, K)
        assert np.isnan(flow[is_bad]).all() and np.isfinite(flow[~is_bad]).all()
        assert np.isnan(parts.translational[is_bad]).all()
        assert np.isnan(parts.total[is_bad]).all()
        assert np.isfinite(parts.rotational).all()
    tiny = np.full((K.height, K.width), 5e-324)  # 1 / Z overflows: NaN, as documented
    assert np.isnan(flow_field(m, tiny, K)).all()


def test_the_parts_sum_to_the_whole_and_are_the_interaction_matrix_columns(rig, scenarios,
                                                                           accel):
    rng = np.random.default_rng(4)
    i, j = pixels(K)
    x, y = (j.reshape(-1) - K.cx) / K.fx, (i.reshape(-1) - K.cy) / K.fy
    for sc in scenarios[40:50]:
        m = gp.camera_motion(rig, sc.state)
        for dtype, tol in ((np.float64, 1e-12), (np.float32, 2 * EPS32)):
            depth = random_depth(rng, K, dtype)
            flow = flow_field(m, depth, K)
            parts = flow_parts(m, depth, K)
            valid = np.isfinite(depth) & (depth > 0)
            size = np.abs(parts.rotational) + np.abs(parts.translational)  # the terms' size
            assert_pixels(parts.total, flow.astype(np.float64), tol, "sum", valid, size)
            Z = np.where(valid, depth, 1.0).astype(np.float64).reshape(-1)
            L = interaction_matrix(x, y, Z)  # (N, 2, 6)
            f = np.array([K.fx, K.fy])
            V = m.optical.twist_local
            rot = (L[:, :, 3:] @ V[3:]) * f
            tr = (L[:, :, :3] @ V[:3]) * f
            assert_pixels(parts.rotational, rot.reshape(K.height, K.width, 2), tol, "rotation")
            assert_pixels(parts.translational, tr.reshape(K.height, K.width, 2), tol,
                          "translation", valid)
        assert parts.speed == pytest.approx(np.linalg.norm(m.optical.v_f_w), rel=1e-12)


def test_inputs_are_checked(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    good = np.ones((K.height, K.width))
    for bad, _what in ((np.ones((K.width, K.height)), "shape"), (np.ones((48, 64, 1)), "shape"),
                      (np.ones((48, 64), np.uint16), "dtype"), (np.ones((48, 64), bool), "dtype"),
                      (np.ones((48, 64), np.float16), "dtype")):
        with pytest.raises(gp.InvalidInputError, match="depth"):
            flow_field(m, bad, K)
        with pytest.raises(gp.InvalidInputError, match="depth"):
            flow_parts(m, bad, K)
    batch = gp.batch_motion(rig, gp.StateBatch.from_states([generic_state]))
    with pytest.raises(gp.InvalidInputError, match="motion"):
        flow_field(batch, good, K)
    with pytest.raises(gp.InvalidInputError, match="out"):
        flow_field(m, good, K, out=np.empty((48, 64, 2), np.float32))
    out = np.empty((48, 64, 2))
    assert flow_field(m, good, K, out=out) is out
    # the mapping velocity --json reports works as the intrinsics object; default: the rig's
    assert np.array_equal(flow_field(m, good, K.as_dict()), out)
    big = np.ones((1080, 1920), np.float32)
    assert np.array_equal(flow_field(m, big), flow_field(m, big, rig.intrinsics))
    # big-endian depths are read as numbers, not as bytes
    assert np.array_equal(flow_field(m, good.astype(">f8"), K), out)


def test_ground_depth_is_the_ray_plane_intersection(rig, scenarios):
    i, j = pixels(K)
    seen_sky = seen_ground = 0
    for sc in scenarios[:40]:
        m = gp.camera_motion(rig, sc.state)
        H = float(m.optical.p_f_w[2]) - 25.0 if sc.state.p_b_w[2] < 25.0 else 3.0
        depth = ground_depth(m, H, K)
        o = m.optical
        rays = np.stack([(j - K.cx) / K.fx, (i - K.cy) / K.fy, np.ones_like(i, float)], -1)
        d_w = rays @ o.R_wf.T  # each pixel's ray in W (per pixel matrix product)
        reach = d_w[..., 2] * (H - o.p_f_w[2]) > 0  # the ray heads towards the plane
        assert np.array_equal(np.isfinite(depth), reach), "NaN exactly where no intersection"
        p_w = o.p_f_w + depth[reach][:, None] * d_w[reach]
        assert_close(p_w[:, 2], np.full(p_w.shape[0], H), 1e-9, "on the plane")
        uv, _ = project(K, gp.point_position(m, p_w, "optical"))
        assert_close(uv, np.stack([j[reach], i[reach]], -1).astype(float), 1e-9, "its pixel")
        seen_sky += int((~reach).any())
        seen_ground += int(reach.any())
        f32 = ground_depth(m, H, K, dtype=np.float32)
        assert f32.dtype == np.float32
        np.testing.assert_allclose(f32[reach], depth[reach], rtol=EPS32)
    assert seen_sky > 5 and seen_ground > 20  # the horizon was in view, and the ground


def test_ground_flow_is_the_flow_of_world_points_on_the_plane(rig, scenarios, accel):
    """World points on the plane, found by solving for each pixel's ray in W."""
    i, j = pixels(K)
    for sc in scenarios[50:62]:
        m = gp.camera_motion(rig, sc.state)
        o = m.optical
        H = float(o.p_f_w[2]) - 12.0
        flow = flow_field(m, ground_depth(m, H, K), K)
        d_w = np.stack([(j - K.cx) / K.fx, (i - K.cy) / K.fy, np.ones_like(i, float)],
                       -1) @ o.R_wf.T
        s = (H - o.p_f_w[2]) / d_w[..., 2]
        hit = s > 0
        p_w = o.p_f_w + s[hit][:, None] * d_w[hit]
        ref = gp.motion.optics.image_motion(m, p_w, None, K).uv_dot
        assert_pixels(flow[hit], ref, 1e-9, "ground flow")
        assert np.isnan(flow[~hit]).all()


def test_ground_depth_on_and_under_the_plane(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    z = float(m.optical.p_f_w[2])
    assert np.isnan(ground_depth(m, z, K)).all()  # the camera on the plane sees nothing
    up = ground_depth(m, z + 10.0, K)  # a ceiling: seen by the rays that rise
    rays_up = (np.stack([(pixels(K)[1] - K.cx) / K.fx, (pixels(K)[0] - K.cy) / K.fy,
                         np.ones((K.height, K.width))], -1) @ m.optical.R_wf.T)[..., 2] > 0
    assert np.array_equal(np.isfinite(up), rays_up)
    with pytest.raises(gp.InvalidInputError, match="ground_height"):
        ground_depth(m, np.nan, K)


def test_blur_length_and_summary(rig, scenarios):
    m = gp.camera_motion(rig, scenarios[5].state)
    depth = random_depth(np.random.default_rng(5), K)
    flow = flow_field(m, depth, K)
    e = 1.0 / 250
    length = blur_length(flow, e)
    np.testing.assert_allclose(length, np.linalg.norm(flow, axis=-1) * e, rtol=1e-15)
    b = motion_blur(flow, e)
    valid = np.isfinite(flow).all(axis=-1)
    assert b.valid == int(valid.sum())
    assert b.max == pytest.approx(float(np.nanmax(length)), rel=1e-15)
    assert b.median == pytest.approx(float(np.nanmedian(length)), rel=1e-15)
    u, v = b.worst_pixel
    assert length[v, u] == b.max
    at_one = blur_length(flow, b.exposure_for_one_pixel)
    assert float(np.nanmax(at_one)) == pytest.approx(1.0, rel=1e-12)
    assert b.speed_for_one_pixel is None  # without the parts, no speed
    s = b.summary()
    assert set(s) >= {"max", "median", "exposure_for_one_pixel", "speed_for_one_pixel"}
    assert motion_blur(np.full((4, 4, 2), np.nan), e).max is None
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(gp.InvalidInputError, match="exposure"):
            blur_length(flow, bad)
    with pytest.raises(gp.InvalidInputError, match="flow"):
        motion_blur(np.ones((4, 4)), e)


def test_the_speed_at_which_the_worst_pixel_blurs_by_one_pixel(rig):
    """Pure translation (no rate anywhere): the flow scales with the speed, so a state flown at
    the speed found blurs its worst pixel by exactly one pixel."""
    st0 = gp.State.from_rpy([0, 0, 40], [0.0, 0.0, 0.3], linear_velocity=[7.0, -2.0, 0.5],
                            gimbal_pitch=0.5)
    m = gp.camera_motion(rig, st0)
    assert np.allclose(m.optical.omega_f_f, 0.0, atol=1e-15)
    e = 1.0 / 500
    depth = ground_depth(m, 0.0, K)
    b = motion_blur(flow_parts(m, depth, K), e)
    speed = b.speed_for_one_pixel
    assert speed is not None and speed > 0
    v = st0.v_b_w * speed / np.linalg.norm(st0.v_b_w)
    m2 = gp.camera_motion(rig, gp.State(p_b_w=st0.p_b_w, R_wb=st0.R_wb, v_b_w=v,
                                        omega_b_b=st0.omega_b_b, gimbal_yaw=0.0,
                                        gimbal_pitch=0.5))
    assert motion_blur(flow_field(m2, depth, K), e).max == pytest.approx(1.0, rel=1e-9)


def test_the_speed_for_one_pixel_with_rotation(rig, scenarios):
    e = 1.0 / 2000
    found = 0
    for sc in scenarios[:60]:
        m = gp.camera_motion(rig, sc.state)
        parts = flow_parts(m, ground_depth(m, float(m.optical.p_f_w[2]) - 20.0, K), K)
        b = motion_blur(parts, e)
        r, t = parts.rotational, parts.translational
        ok = np.isfinite(t).all(axis=-1)

        def worst(k, r=r, t=t, ok=ok):
            return float(np.max(np.linalg.norm((r + k * t)[ok], axis=-1))) * e

        if b.speed_for_one_pixel is None:
            if ok.any() and worst(0.0) > 1.0:  # then no speed at all gets under one pixel
                assert all(worst(k) > 1.0 for k in np.linspace(0, 50, 201))
            continue
        k = b.speed_for_one_pixel / parts.speed
        assert worst(k) == pytest.approx(1.0, rel=1e-9)
        assert worst(k * (1 + 1e-6)) > 1.0
        found += 1
    assert found > 10


def test_import_gimbalpin_does_not_import_numba_or_pillow():
    code = "import sys, gimbalpin; print(sorted({'numba', 'PIL', 'llvmlite'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_accelerator_is_chosen_by_name():
    with pytest.raises(gp.InvalidInputError, match="accelerator"):
        kernels.set_accelerator("cuda")
    with kernels.using("numpy"):
        assert kernels.accelerator() == "numpy" and kernels.kernels(10**6) is None
    code = ("import gimbalpin.motion.kernels as k; print(k.accelerator())")
    env = {**os.environ, "GIMBALPIN_ACCELERATOR": "numpy"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)
    assert out.stdout.strip() == "numpy"


_RIGS: dict = {}


def _mode_rigs():
    if not _RIGS:
        from rigs import general_rigs

        for name, r in general_rigs().items():
            for mode in ("follow", "lock", "none"):
                _RIGS[(name, mode)] = r.with_settings(stabilizer_mode=mode, enforce_limits=False)
    return _RIGS


angle = st.floats(-3.0, 3.0)
rate = st.floats(-2.0, 2.0)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.integers(0, 10**6), rpy=st.tuples(angle, st.floats(-1.3, 1.3), angle),
       vel=st.tuples(*[st.floats(-15, 15)] * 3), omega=st.tuples(rate, rate, rate),
       gimbal=st.tuples(st.floats(-1.5, 1.5), st.floats(-0.5, 1.5), rate, rate),
       f=st.floats(20.0, 200.0), aspect=st.floats(0.8, 1.25), seed=st.integers(0, 2**31))
def test_hypothesis_random_states_rigs_modes(which, rpy, vel, omega, gimbal, f, aspect, seed):
    rigs = _mode_rigs()
    key = sorted(rigs)[which % len(rigs)]
    r = rigs[key]
    st0 = gp.State.from_rpy([1.0, -2.0, 35.0], rpy, linear_velocity=vel, angular_velocity=omega,
                            gimbal_yaw=gimbal[0], gimbal_pitch=gimbal[1],
                            gimbal_yaw_rate=gimbal[2], gimbal_pitch_rate=gimbal[3])
    try:
        m = gp.camera_motion(r, st0)
    except gp.SingularityError:  # attitudes the rig's stabilizer cannot level: refused by design
        assume(False)
    k = Intrinsics(fx=f, fy=f * aspect, cx=15.3, cy=11.7, width=32, height=24)
    rng = np.random.default_rng(seed)
    depth = random_depth(rng, k)
    valid = np.isfinite(depth) & (depth > 0)
    flow = flow_field(m, depth, k)
    assert_pixels(flow, reference_flow(m, depth, k), 1e-9, f"{key}", valid)
    assert not np.isfinite(flow[~valid]).any()
    parts = flow_parts(m, depth, k)
    assert_pixels(parts.total, flow, 1e-12, "sum", valid)
    ground = ground_depth(m, 0.0, k)
    g = flow_field(m, ground, k)
    assert_pixels(g, reference_flow(m, ground, k), 1e-9, f"{key} ground",
                  np.isfinite(ground))


def test_no_temporary_of_the_image_size_beside_the_result(rig, generic_state, accel):
    """Peak memory of flow_field (tracemalloc sees numpy's allocations): the result and blocks."""
    import tracemalloc

    m = gp.camera_motion(rig, generic_state)
    k = gp.Intrinsics.from_mapping(None)
    depth = np.full((k.height, k.width), 12.0, np.float32)
    flow_field(m, depth, k)  # compiled or loaded before measuring
    tracemalloc.start()
    out = flow_field(m, depth, k)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak <= out.nbytes + (2 << 20), f"peak {peak / 1e6:.1f} MB, out {out.nbytes / 1e6:.1f}"


def _parts(r, t, speed=1.0):
    from gimbalpin.sensor.flow import FlowParts

    return FlowParts(np.array(r, float).reshape(1, -1, 2), np.array(t, float).reshape(1, -1, 2),
                     speed)


def test_the_speed_for_one_pixel_says_why_it_is_none():
    """Hand-made parts at a 1 s exposure (one pixel of blur = 1 px/s), each case worked out."""
    # |(0.6, 0) + k (0.4, 0)| <= 1 up to k = 1: the parts' own speed, 2 m/s
    b = motion_blur(_parts([[0.6, 0.0]], [[0.4, 0.0]], speed=2.0), 1.0)
    assert b.speed_for_one_pixel == pytest.approx(2.0) and b.speed_reason == ""
    assert b.summary()["speed_for_one_pixel_reason"] is None
    cases = {  # rotation (0, 2) alone is 2 px: no k helps (disc < 0 across the translation)
        "the rotation alone": ([[0.0, 2.0]], [[1.0, 0.0]]),
        "not translating": ([[0.5, 0.0]], [[0.0, 0.0]]),  # speed changes nothing
        # one pixel needs k <= 1, the other 2 <= k <= 4
        "no camera speed along this velocity": ([[0.0, 0.0], [-3.0, 0.0]],
                                                [[1.0, 0.0], [1.0, 0.0]]),
    }
    for words, (r, t) in cases.items():
        b = motion_blur(_parts(r, t), 1.0)
        assert b.speed_for_one_pixel is None and words in b.speed_reason, words
        assert b.summary()["speed_for_one_pixel_reason"] == b.speed_reason
    flow_only = motion_blur(np.ones((2, 2, 2)), 1.0)
    assert "parts" in flow_only.speed_reason
    none_valid = motion_blur(np.full((2, 2, 2), np.nan), 1.0)
    assert none_valid.speed_reason == "no pixel has a valid depth"
