"""Locate's ground slope is the terrain's exact one at the hit: on a curved grid the slope of
the hit's own bilinear cell (the tests' formula), the velocity of a target moving along that
cell's surface recovered from its pixel rate; on an elevation model the velocity tangent to the
surface (its slopes against central differences of its heights) and moving the pixel at its
rate; the plane's slopes zero."""

from __future__ import annotations

import numpy as np
import pymap3d

import gimbalpin as gp
from gimbalpin.earth.dem import DemTerrain
from gimbalpin.earth.geodetic import GeodeticOrigin
from gimbalpin.earth.grid import GridTerrain
from gimbalpin.earth.heights import DemGrid
from gimbalpin.earth.terrain import PlaneTerrain
from gimbalpin.motion.optics import image_motion
from gimbalpin.sensor.locate import locate, terrain_slopes

X = np.linspace(-3000.0, 3000.0, 301)  # 20 m cells
XX, YY = np.meshgrid(X, X)
RELIEF = 20.0 + 30.0 * np.sin(XX / 150.0) * np.cos(YY / 230.0) + 0.05 * XX


def cell_gradient(z, x, y):
    """The tests' own: the gradient of the bilinear patch of the cell (x, y) is inside."""
    fj, fi = (x - X[0]) / 20.0, (y - X[0]) / 20.0
    j, i = int(np.floor(fj)), int(np.floor(fi))
    u, v = fj - j, fi - i
    return np.array([((1 - v) * (z[i, j + 1] - z[i, j]) + v * (z[i + 1, j + 1] - z[i + 1, j])),
                     ((1 - u) * (z[i + 1, j] - z[i, j]) + u * (z[i + 1, j + 1] - z[i, j + 1]))
                     ]) / 20.0, (u, v)


def states(n, seed, height, spread=800.0):
    rng = np.random.default_rng(seed)
    return [gp.State.from_rpy(
        position=[rng.uniform(-spread, spread), rng.uniform(-spread, spread), height],
        rpy=[rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-np.pi, np.pi)],
        gimbal_yaw=rng.uniform(-0.5, 0.5), gimbal_pitch=rng.uniform(0.45, 1.57))
        for _ in range(n)]


def test_on_a_curved_grid_the_velocity_follows_the_hit_cells_surface(rig):
    terrain = GridTerrain(X, X, RELIEF)
    k = rig.intrinsics
    rng = np.random.default_rng(7)
    done = 0
    for state in states(24, 8, 300.0):
        m = gp.camera_motion(rig, state)
        uv = rng.uniform([0, 0], [k.width - 1, k.height - 1])
        hit = locate(rig, state, uv, terrain=terrain)
        grad, _ = cell_gradient(RELIEF, *hit.point_w[:2])
        assert np.max(np.abs(hit.slopes - grad)) <= 1e-12
        n = np.array([-grad[0], -grad[1], 1.0]) / np.linalg.norm([grad[0], grad[1], 1.0])
        assert np.max(np.abs(hit.normal_w - n)) <= 1e-12
        vxy = rng.uniform(-4, 4, 2)
        v = np.array([vxy[0], vxy[1], grad @ vxy])  # along the cell's surface
        rate = image_motion(m, hit.point_w, v).uv_dot[0]
        r = locate(rig, state, uv, rate, terrain=terrain)
        assert np.max(np.abs(r.velocity_w - v)) <= 1e-9 * (1 + np.abs(v).max())
        done += 1
    assert done == 24
    assert np.array_equal(terrain_slopes(terrain, hit.point_w), [hit.slopes])


def test_on_an_elevation_model_the_velocity_is_tangent_and_moves_the_pixel_at_its_rate(rig):
    lat, lon = 47.0 + np.arange(121) / 1200.0, 8.0 + np.arange(121) / 1200.0
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    heights = (350.0 + 150.0 * np.exp(-(((la - 47.0) - (lo - 8.0)) / 0.01) ** 2)
               + 20.0 * np.sin(la * 3000.0) * np.cos(lo * 2000.0))
    terrain = DemTerrain(DemGrid(lat, lon, heights, "AMSL", "synthetic"),
                         GeodeticOrigin(47.05, 8.05, 400.0, "AMSL"))
    k = rig.intrinsics
    rng = np.random.default_rng(9)
    done = checked = 0
    for state in states(16, 10, 350.0):
        m = gp.camera_motion(rig, state)
        uv = rng.uniform([0, 0], [k.width - 1, k.height - 1])
        rate = rng.uniform(-30, 30, 2)
        r = locate(rig, state, uv, rate, terrain=terrain)
        v = r.velocity_w
        assert abs(v[2] - r.slopes @ v[:2]) <= 1e-12 * (1 + np.abs(v).max())
        assert np.max(np.abs(image_motion(m, r.point_w, v).uv_dot[0] - rate)) <= 1e-9
        done += 1
        g = pymap3d.enu2geodetic(*r.point_w, 47.05, 8.05, 400.0)
        frac = np.array([(g[0] - 47.0) * 1200.0, (g[1] - 8.0) * 1200.0]) % 1.0
        if not np.all((frac > 0.05) & (frac < 0.95)):
            continue  # the differences below would cross into the next cell (> 3 m away)
        x, y = r.point_w[:2]
        h = 1.0  # each height exact to ~1e-9 m (pymap3d's rounding): slopes to ~1e-9
        fd = np.array([terrain.height_at(x + h, y) - terrain.height_at(x - h, y),
                       terrain.height_at(x, y + h) - terrain.height_at(x, y - h)]) / (2 * h)
        assert np.max(np.abs(r.slopes - fd)) <= 1e-8
        checked += 1
    assert done == 16 and checked >= 10


def test_the_plane_has_no_slope(rig):
    state = gp.State.from_rpy([3, -2, 40], [0.05, -0.03, 0.7], gimbal_yaw=0.2, gimbal_pitch=0.9)
    for kw in ({"ground_height": 2.5}, {"terrain": PlaneTerrain(2.5)}):
        r = locate(rig, state, (700.25, 800.5), **kw)
        assert np.array_equal(r.slopes, [0.0, 0.0])
