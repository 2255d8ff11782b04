"""A footprint's corner ellipses: each corner pixel's centre located with its covariance by the
library's locate_uncertainty on the same ground (plane, grid), written as its 95 % ellipse whose
ring is GroundEllipse.polygon through geodetic_from_enu (to the file's 1e-9 deg), closed and
counter-clockwise; degenerate ellipses as lines and points; corners without ground left out."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.earth.geodetic import GeodeticOrigin, geodetic_from_enu
from gimbalpin.earth.grid import GridTerrain
from gimbalpin.flight.log_errors import LogErrors
from gimbalpin.flight.log_errors_blocks import resample
from gimbalpin.flight.replay import FlightSeries
from gimbalpin.flight.uncertain_footprint import (
    CORNERS,
    ELLIPSE_VERTICES,
    check_ellipse_cost,
    corner_ellipses,
    ellipse_features,
    ellipse_summary,
)
from gimbalpin.flight.uncertain_inputs import log_errors_at
from gimbalpin.sensor.footprint import footprints
from gimbalpin.uncertainty import InputErrors, locate_uncertainty

ORIGIN = GeodeticOrigin.of((47.397742, 8.545594, 488.0), "AMSL")
ERRORS = InputErrors.from_std(attitude=[0.004, 0.004, 0.03], position=[1.5, 1.5, 3.0],
                              gimbal=[0.002, 0.002], intrinsics=[2.0, 2.0, 1.0, 1.0],
                              ground_height=0.5)


def states():
    a = gp.State.from_dict({"body": {"position": [40.0, -25.0, 90.0], "rpy": [0.05, -0.02, 0.7]},
                            "gimbal": {"yaw": 0.3, "pitch": 0.9}}, require_gimbal=True)
    b = a.replace(p_b_w=np.array([-10.0, 30.0, 60.0]), gimbal_pitch=1.3)
    return gp.StateBatch.from_states([a, b])


def ring_area(xy):
    return 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])


@pytest.mark.parametrize("ground", ["plane", "grid"])
def test_each_corner_is_located_with_the_librarys_covariance_on_the_same_ground(ground):
    rig = gp.Rig.default()
    sb = states()
    x = np.linspace(-2000.0, 2000.0, 81)
    X, Y = np.meshgrid(x, x)
    terrain = GridTerrain(x, x, 8.0 * np.sin(X / 150.0) + 0.02 * Y) if ground == "grid" else None
    h = 0.0 if terrain is not None else -2.0
    fps = footprints(rig, sb, terrain, ground_height=h, origin=ORIGIN)
    got, left = corner_ellipses(rig, sb, [0, 1], lambda i: ERRORS, fps, terrain, h, ORIGIN)
    assert left == {"no_errors": 0, "no_ground": 0, "first": None} and len(got) == 8
    k = rig.intrinsics
    pixels = [(0, 0), (k.width - 1, 0), (k.width - 1, k.height - 1), (0, k.height - 1)]
    feats = ellipse_features(got, ORIGIN, t=[1.0, 2.0], log_time=[11.0, 12.0])
    for e, f in zip(got, feats, strict=True):
        i = CORNERS.index(e.corner)
        assert tuple(e.pixel) == pixels[i]
        ref = locate_uncertainty(rig, sb[e.footprint], pixels[i], h, ERRORS, terrain=terrain,
                                 origin=ORIGIN)
        np.testing.assert_allclose(e.located.point.covariance, ref.point.covariance,
                                   rtol=1e-12, atol=1e-15)
        # the footprint's own corner on the ground is beside the corner pixel's centre
        assert np.linalg.norm(ref.located.point_w[:2] - fps[e.footprint].corners_w[i, :2]) < 1.0
        ring = np.array(f["geometry"]["coordinates"][0])
        assert f["geometry"]["type"] == "Polygon" and len(ring) == ELLIPSE_VERTICES + 1
        en = ref.ellipse.polygon(0.95, ELLIPSE_VERTICES)
        geo = geodetic_from_enu(np.column_stack([en, np.full(len(en), ref.point.value[2])]),
                                ORIGIN)
        assert np.max(np.abs(ring - geo[:, [1, 0]])) <= 5e-10 + 1e-12  # 9 decimals
        assert ring[0].tolist() == ring[-1].tolist() and ring_area(ring[:-1]) > 0
        p = f["properties"]
        s = np.sqrt(-2 * np.log(0.05))
        assert p["semi_major_m"] == pytest.approx(ref.ellipse.semi_major, abs=1e-6)
        assert p["semi_minor_m_95"] == pytest.approx(s * ref.ellipse.semi_minor, abs=1e-6)
        assert p["azimuth_deg"] == pytest.approx(ref.ellipse.azimuth_deg, abs=1e-6)
        assert p["std_up_m"] == pytest.approx(ref.point.std[2], abs=1e-6)
        var = {b: c[0, 0] + c[1, 1] for b, c in ref.point.budget.items()}
        assert p["dominant"] == max(var, key=var.get)
        assert sum(p["share"].values()) == pytest.approx(1.0, abs=1e-5)
        assert p["t"] == [1.0, 2.0][e.footprint] and p["log_time"] == [11.0, 12.0][e.footprint]
        assert p["corner"] == e.corner and p["footprint"] == e.footprint
    s = ellipse_summary(got)
    a95 = [np.sqrt(-2 * np.log(0.05)) * e.located.ellipse.semi_major for e in got]
    assert s["ellipses"] == 8 and s["semi_major_m_95"]["max"] == pytest.approx(max(a95))


def test_a_line_and_a_point_where_the_ellipse_is_degenerate():
    rig = gp.Rig.default()
    sb = states()
    fps = footprints(rig, sb, origin=ORIGIN)
    line = InputErrors.from_std(ground_height=2.0)  # moves each point along its ray alone
    got, _ = corner_ellipses(rig, sb, [0], lambda i: line, fps[:1], origin=ORIGIN)
    f = ellipse_features(got, ORIGIN)
    assert {x["geometry"]["type"] for x in f} == {"LineString"}
    for e, x in zip(got, f, strict=True):
        ends = np.array(x["geometry"]["coordinates"])
        ell = e.located.ellipse
        a = ell.scale() * ell.semi_major
        en = geodetic_from_enu(np.array([[*ell.center, 0.0]]), ORIGIN)[0]
        assert np.allclose(ends.mean(axis=0), [en[1], en[0]], atol=1e-9)
        assert x["properties"]["semi_major_m_95"] == pytest.approx(a, abs=1e-6) and a > 1.0
    zero = InputErrors.from_std(position=[0.0, 0.0, 0.0])
    got, _ = corner_ellipses(rig, sb, [0], lambda i: zero, fps[:1], origin=ORIGIN)
    assert {x["geometry"]["type"] for x in ellipse_features(got, ORIGIN)} == {"Point"}
    assert ellipse_summary(got)["dominant"] == {}


def test_corners_without_ground_or_errors_are_left_out_and_counted():
    rig = gp.Rig.default()
    level = gp.State.from_dict({"body": {"position": [0.0, 0.0, 50.0], "rpy": [0.0, 0.0, 0.0]},
                                "gimbal": {"yaw": 0.0, "pitch": 0.35}}, require_gimbal=True)
    sb = gp.StateBatch.from_states([level, states()[0]])
    fps = footprints(rig, sb, origin=ORIGIN, max_range=400.0)
    got, left = corner_ellipses(rig, sb, [0, 1], lambda i: ERRORS if i == 0 else None, fps,
                                origin=ORIGIN)
    assert left["no_errors"] == 1  # the second footprint
    # looking 20 deg down with a 84 deg lens: the top corners see the sky, or far beyond 400 m
    assert {e.corner for e in got} == {"bottom_right", "bottom_left"}
    assert left["no_ground"] == 2 and left["first"].startswith("top_left of footprint 0")


def test_the_cost_bound():
    check_ellipse_cost(10_000, "--every", "a larger --every")
    with pytest.raises(gp.InvalidInputError, match="--every: expected at most 40,000 corner"):
        check_ellipse_cost(10_001, "--every", "a larger --every")


def test_the_logs_errors_between_samples_are_linear_as_the_states():
    t = np.array([0.0, 0.5, 1.0])
    pos = np.stack([np.eye(3) * v for v in (1.0, 3.0, np.nan)])
    log = LogErrors(t, 100.0, "x.ulg", position=pos, source={"position": "P"})
    series = FlightSeries(t, gp.StateBatch.from_states([states()[0]] * 3), t0=100.0)
    want = [100.25, 100.4, 100.75, 99.0]
    at = log_errors_at(log, want, series)
    np.testing.assert_allclose(at.t, [0.25, 0.4, 0.75, -1.0], atol=1e-12)
    assert at.position[0, 0, 0] == pytest.approx(2.0, rel=1e-12)
    assert at.position[1, 1, 1] == pytest.approx(2.6, rel=1e-12)
    # beside a sample the log gives none at, and before its first: none (NaN)
    assert np.isnan(at.position[2]).all() and np.isnan(at.position[3]).all()
    np.testing.assert_array_equal(at.position, resample(t + 100.0, pos, want))
