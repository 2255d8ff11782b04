"""First order against Monte Carlo: on random states with small input errors the covariances
of the pixel and of the located point agree with 10^5 samples within 5 % (relative Frobenius
norm) and the 95 % ellipse holds 95 +- 1 % of the samples; near grazing rays the comparison
says first order has broken down. The error budget sums to J Sigma J^T (built here from the
whole block-diagonal Sigma, independently of the budget's own sum)."""

from __future__ import annotations

import numpy as np
import pytest
from uncertainty_refs import target_in_view

import gimbalpin as gp
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.uncertainty import (
    InputErrors,
    compare,
    locate_uncertainty,
    monte_carlo_locate,
    monte_carlo_pixel,
    pixel_uncertainty,
)
from gimbalpin.uncertainty.aim import aim_uncertainty, monte_carlo_aim
from lens_cameras import random_model
from rigs import general_rigs, mode_rig

N = 100_000
#: Small input errors, as an EKF, encoders, a calibration and GPS give them.
SMALL = dict(attitude=np.radians([0.1, 0.1, 0.5]), position=[0.5, 0.5, 1.0], velocity=0.1,
             body_rate=np.radians(0.2), gimbal=np.radians(0.05), gimbal_rate=np.radians(0.1),
             intrinsics=[1.0, 1.0, 0.5, 0.5], target=[0.3, 0.3, 0.1], target_velocity=0.05,
             ground_height=0.2, pixel=0.5)


def _errors(model, frame="world"):
    std = {k: v for k, v in SMALL.items()}
    if model != "pinhole":
        std["distortion"] = 1e-4
    return InputErrors.from_std(frame, **std)


def _rigs():
    return {"default": gp.Rig.default(), "mounted": general_rigs()["mounted"],
            "lock": mode_rig("lock", enforce=False)}


@pytest.mark.slow
@pytest.mark.parametrize("model", ["pinhole", "plumb_bob", "equidistant"])
def test_pixel_agrees_with_monte_carlo(model):
    rng = np.random.default_rng(len(model))
    for name, rig in _rigs().items():
        for sc in sample_scenarios(rig, 2, seed=21):
            camera = random_model(rng, model)
            st = sc.state
            t = target_in_view(rig, st, rng, off=0.2, distance=(20.0, 80.0))
            tv = rng.uniform(-3, 3, 3)
            errors = _errors(model, rng.choice(["world", "body"]))
            pu = pixel_uncertainty(rig, st, t, tv, errors, camera)
            uv, rate = monte_carlo_pixel(rig, st, t, tv, errors, N, 7, camera)
            a = compare(pu.pixel, uv)
            assert a.relative_difference < 0.05, (name, model, a.message)
            assert abs(a.coverage - 0.95) <= 0.01, (name, model, a.message)
            assert a.agrees, a.message
            # the pixel rate's covariance agrees too; its ellipse, often thin (the image
            # moves along one direction), is not Gaussian across it: the products of two
            # errors (of the point's depth and of the rates) are of the thin axis's size
            a = compare(pu.pixel_rate, rate)
            assert a.relative_difference < 0.05, (name, model, "rate", a.message)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["pinhole", "rational", "equidistant"])
def test_located_point_agrees_with_monte_carlo(model):
    rng = np.random.default_rng(10 + len(model))
    done = 0
    for sc in sample_scenarios(_rigs()["mounted"], 60, seed=4):
        rig = _rigs()["mounted"] if done % 2 else gp.Rig.default()
        st = sc.state.replace(gimbal_pitch=rng.uniform(0.7, 1.4))
        camera = random_model(rng, model)
        uv = (rng.uniform(0.2, 0.8) * camera.width, rng.uniform(0.2, 0.8) * camera.height)
        errors = _errors(model)
        try:
            g = locate_uncertainty(rig, st, uv, 0.0, errors, camera)
        except gp.GimbalpinError:
            continue
        if g.located.grazing_angle < np.radians(30):
            continue  # a low ray: first order's domain is tested below
        a = compare(g.point, monte_carlo_locate(rig, st, uv, 0.0, errors, N, 3, camera), dims=2)
        assert a.relative_difference < 0.05, a.message
        assert abs(a.coverage - 0.95) <= 0.01, a.message
        assert a.agrees, a.message
        done += 1
        if done == 4:
            break
    assert done == 4


@pytest.mark.slow
def test_grazing_ray_is_flagged():
    """At 3 deg above the horizon with a degree of attitude error the located point's
    distribution is far from Gaussian (its range spreads as 1/sin): flagged, not agreed."""
    rig = gp.Rig.default()
    k = rig.intrinsics
    st = gp.State.from_rpy([0, 0, 30], [0, 0, 0.3], gimbal_pitch=np.radians(3.0))
    errors = InputErrors.from_std(attitude=np.radians([1.0, 1.0, 1.0]), gimbal=np.radians(1.0))
    g = locate_uncertainty(rig, st, (k.cx, k.cy), 0.0, errors)
    a = compare(g.point, monte_carlo_locate(rig, st, (k.cx, k.cy), 0.0, errors, N, 1), dims=2)
    assert not a.agrees
    assert "broken down" in a.message
    assert not g.first_order_trusted  # and first order says so itself
    steep = gp.State.from_rpy([0, 0, 30], [0, 0, 0.3], gimbal_pitch=np.radians(60.0))
    g = locate_uncertainty(rig, steep, (k.cx, k.cy), 0.0, errors.only(("gimbal",)))
    a = compare(g.point, monte_carlo_locate(rig, steep, (k.cx, k.cy), 0.0,
                                            errors.only(("gimbal",)), N, 1), dims=2)
    assert a.agrees, a.message
    assert g.first_order_trusted


@pytest.mark.slow
def test_first_orders_own_flag_matches_the_monte_carlo():
    """first_order_trusted (the grazing angle's error under 8 % of it) where the Monte
    Carlo agrees; not where it does not, over grazing angles and error sizes."""
    rig = gp.Rig.default()
    k = rig.intrinsics
    for pitch in (3.0, 10.0, 60.0):
        st = gp.State.from_rpy([0, 0, 30], [0, 0, 0.3], gimbal_pitch=np.radians(pitch))
        for e in (0.1, 1.0):
            errors = InputErrors.from_std(attitude=np.radians([e] * 3), gimbal=np.radians(e),
                                          position=0.3)
            g = locate_uncertainty(rig, st, (k.cx, k.cy), 0.0, errors)
            a = compare(g.point, monte_carlo_locate(rig, st, (k.cx, k.cy), 0.0, errors, N, 2),
                        dims=2)
            if g.first_order_trusted:
                assert a.agrees, (pitch, e, a.message)
            if not a.agrees:
                assert not g.first_order_trusted, (pitch, e, a.message)


def test_budget_sums_to_the_whole_covariance():
    rng = np.random.default_rng(3)
    rig = gp.Rig.default()
    camera = random_model(rng, "plumb_bob")
    st = sample_scenarios(rig, 1, seed=2)[0].state
    t = target_in_view(rig, st, rng)
    # full covariances in some blocks, correlated within the block
    A = rng.normal(size=(3, 3))
    errors = InputErrors({"attitude": 1e-4 * A @ A.T, "position": np.diag([0.2, 0.3, 0.5]),
                          "intrinsics": np.diag([1.0, 1.0, 0.5, 0.5]),
                          "target": np.full((1, 1), 0.04)})
    pu = pixel_uncertainty(rig, st, t, None, errors, camera)
    for p in (pu.pixel, pu.pixel_rate):
        sigma = np.zeros((p.layout.k, p.layout.k))
        for name, (s, n) in p.layout.blocks.items():
            if name in errors:
                sigma[s:s + n, s:s + n] = errors.sized(name, n)
        whole = p.jacobian @ sigma @ p.jacobian.T
        np.testing.assert_allclose(p.covariance, whole, rtol=1e-12, atol=1e-12 * np.abs(
            whole).max())
        np.testing.assert_allclose(sum(p.budget.values()), whole, rtol=1e-12,
                                   atol=1e-12 * np.abs(whole).max())
        assert set(p.budget) == {"attitude", "position", "intrinsics", "target"}
        shares = p.share()
        np.testing.assert_allclose(sum(shares.values()), 1.0, atol=1e-12)


@pytest.mark.slow
def test_aim_agrees_with_monte_carlo():
    rig = gp.Rig.default()
    st = gp.State.from_rpy([1, 2, 30], [0.1, -0.2, 0.7], [5, 0, 0], [0.05, 0.02, 0.1])
    errors = InputErrors.from_std(**{k: SMALL[k] for k in ("attitude", "position", "velocity",
                                                           "body_rate", "target",
                                                           "target_velocity")})
    u = aim_uncertainty(rig, st, [15, 25, 0], [0.5, 0.2, 0], errors)
    angles, rates = monte_carlo_aim(rig, st, [15, 25, 0], [0.5, 0.2, 0], errors, 20_000, 5, u)
    for first, s in ((u.angles, angles), (u.rates, rates)):
        a = compare(first, s)
        assert a.relative_difference < 0.05 + 3 * np.sqrt(2 / 20_000), a.message
        assert a.lost == 0


@pytest.mark.slow
def test_located_point_on_relief_agrees_with_monte_carlo():
    """On a grid of heights with relief (smooth at the ellipse's scale) first order and 10^5
    samples met on the terrain agree; the height error shifts the whole terrain."""
    from gimbalpin.earth.grid import GridTerrain

    x = np.linspace(-1500.0, 1500.0, 301)  # 10 m cells
    xx, yy = np.meshgrid(x, x)
    relief = 20.0 + 30.0 * np.sin(xx / 150.0) * np.cos(yy / 230.0) + 0.05 * xx
    terrain = GridTerrain(x, x, relief)
    rig = gp.Rig.default()
    k = rig.intrinsics
    st = gp.State.from_rpy([30, -20, 120], [0.05, -0.03, 0.4], gimbal_pitch=1.2)
    errors = InputErrors.from_std(attitude=np.radians([0.05, 0.05, 0.2]), position=0.3,
                                  gimbal=np.radians(0.02), pixel=0.5, ground_height=0.2)
    g = locate_uncertainty(rig, st, (k.cx + 100, k.cy - 80), 0.0, errors, terrain=terrain)
    s = monte_carlo_locate(rig, st, (k.cx + 100, k.cy - 80), 0.0, errors, N, 4,
                           terrain=terrain)
    a = compare(g.point, s, dims=2)
    assert a.lost == 0
    assert a.relative_difference < 0.05, a.message
    assert abs(a.coverage - 0.95) <= 0.01, a.message


@pytest.mark.slow
def test_located_velocity_agrees_with_monte_carlo():
    rig = general_rigs()["mounted"]
    st = gp.State.from_rpy([1, 2, 30], [0.1, -0.2, 0.7], [4, 1, 0.2], [0.05, 0.02, 0.1],
                           gimbal_yaw=0.3, gimbal_pitch=1.0, gimbal_yaw_rate=0.1)
    errors = InputErrors.from_std(**{k: SMALL[k] for k in SMALL if k not in (
        "target", "target_velocity")}, pixel_rate=0.5)
    g = locate_uncertainty(rig, st, (700, 800), 0.0, errors, pixel_rate=(20, -10))
    p, v = monte_carlo_locate(rig, st, (700, 800), 0.0, errors, N, 6, pixel_rate=(20, -10))
    for first, s in ((g.point, p), (g.velocity, v)):
        a = compare(first, s, dims=2)
        assert a.relative_difference < 0.05 and abs(a.coverage - 0.95) <= 0.01, a.message


def test_rank_deficient_covariances_are_judged_in_their_span():
    """One error (the ground's height: an exactly linear map) moves the point along a line;
    a 3-axis head's commanded roll has no error: neither is a breakdown of first order."""
    rig = gp.Rig.default()
    k = rig.intrinsics
    st = gp.State.from_rpy([0, 0, 30], [0, 0, 0.3], gimbal_pitch=0.9)
    errors = InputErrors.from_std(ground_height=0.5)
    g = locate_uncertainty(rig, st, (k.cx + 200, k.cy), 0.0, errors)
    a = compare(g.point, monte_carlo_locate(rig, st, (k.cx + 200, k.cy), 0.0, errors, 20_000,
                                            3))
    assert a.agrees and abs(a.coverage - 0.95) < 0.01, a.message
    few = compare(g.point, monte_carlo_locate(rig, st, (k.cx + 200, k.cy), 0.0, errors, 20, 3))
    assert not few.agrees and "too few samples" in few.message
    from head3_rigs import bundled

    head = bundled()
    hs = gp.State.from_rpy([1, 2, 30], [0.05, -0.03, 0.7], [3, 0, 0])
    e = InputErrors.from_std(position=0.5, target=0.3)
    u = aim_uncertainty(head, hs, [15, 25, 0], None, e)
    assert u.angles.std[2] < 1e-15  # the roll, commanded level
    angles, _ = monte_carlo_aim(head, hs, [15, 25, 0], None, e, 2000, 1, u)
    a = compare(u.angles, angles)
    assert a.lost == 0 and abs(a.coverage - 0.95) < 0.02, a.message
