"""The terrains' exact slopes (dz/dx, dz/dy): against central differences of their own heights
inside cells (a grid in W, an elevation model over latitude and longitude placed in W through
pymap3d), the plane's and a planar grid's closed forms, the rule at cell edges and corners,
and where an elevation model's heights rise (its vertical, against pymap3d)."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from gimbalpin.earth.dem import DemTerrain
from gimbalpin.earth.geodetic import GeodeticOrigin, enu_from_geodetic
from gimbalpin.earth.grid import GridTerrain
from gimbalpin.earth.heights import DemGrid
from gimbalpin.earth.terrain import PlaneTerrain

X = np.linspace(-600.0, 600.0, 121)  # 10 m cells
Y = np.linspace(-450.0, 450.0, 91)
XX, YY = np.meshgrid(X, Y)
RELIEF = 30.0 + 25.0 * np.sin(XX / 70.0) * np.cos(YY / 45.0) + 0.1 * XX

LAT = 47.0 + np.arange(121) / 1200.0  # 3 arc-second nodes, 0.1 deg square
LON = 8.0 + np.arange(121) / 1200.0
LA, LO = np.meshgrid(LAT, LON, indexing="ij")
ORIGIN = GeodeticOrigin(47.05, 8.05, 400.0, "AMSL")


def dem_relief(kind):
    if kind == "slope":  # linear in latitude and longitude
        return 400.0 + 3000.0 * (LA - 47.05) - 1500.0 * (LO - 8.05)
    # a ridge 150 m high along the diagonal, with ripples
    return (350.0 + 150.0 * np.exp(-(((LA - 47.0) - (LO - 8.0)) / 0.01) ** 2)
            + 20.0 * np.sin(LA * 3000.0) * np.cos(LO * 2000.0))


def inside_cells(rng, n, ny, nx, margin=0.1):
    """(fi, fj) (n,): fractional grid positions at least ``margin`` of a cell from its edges."""
    return (rng.integers(0, ny - 1, n) + rng.uniform(margin, 1 - margin, n),
            rng.integers(0, nx - 1, n) + rng.uniform(margin, 1 - margin, n))


def central_slopes(terrain, x, y, h):
    """The heights' central differences over +-h [m] in x and in y: the tests' reference."""
    zx = (terrain.height_at(x + h, y) - terrain.height_at(x - h, y)) / (2 * h)
    zy = (terrain.height_at(x, y + h) - terrain.height_at(x, y - h)) / (2 * h)
    return np.stack([zx, zy], axis=-1)


def test_a_grids_slopes_are_its_heights_central_differences_inside_cells():
    g = GridTerrain(X, Y, RELIEF)
    fi, fj = inside_cells(np.random.default_rng(1), 300, len(Y), len(X))
    x, y = X[0] + 10.0 * fj, Y[0] + 10.0 * fi
    z, s = g.height_and_slope(x, y)
    assert np.array_equal(z, g.height_at(x, y)) and s.shape == (300, 2)
    # h = 1 mm stays in the cell; the bilinear patch's third derivative along x or y is 0
    assert np.max(np.abs(s - central_slopes(g, x, y, 1e-3))) <= 1e-9
    assert np.max(np.abs(s)) > 0.5  # relief enough to tell
    assert np.array_equal(g.slope_at(np.column_stack([x, y, z])), s)


def test_a_planar_grid_has_the_planes_slopes_everywhere_and_the_plane_none():
    g = GridTerrain(X, Y, 0.2 * XX - 0.07 * YY + 30.0)
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-600, 600, 200), X[[0, 7, -1]]])  # nodes and edges too
    y = np.concatenate([rng.uniform(-450, 450, 200), Y[[0, 11, -1]]])
    _, s = g.height_and_slope(x, y)
    assert np.max(np.abs(s - [0.2, -0.07])) <= 1e-12
    plane = PlaneTerrain(4.0)
    z, s = plane.height_and_slope(np.zeros((3, 4)), 1.0)
    assert z.shape == (3, 4) and np.array_equal(s, np.zeros((3, 4, 2)))
    assert np.array_equal(plane.slope_at([1.0, 2.0, 4.0]), [[0.0, 0.0]])
    assert np.array_equal(plane.height_direction([[1.0, 2.0, 4.0]] * 2), [[0, 0, 1]] * 2)
    assert np.array_equal(g.height_direction([1.0, 2.0, 4.0]), [[0.0, 0.0, 1.0]])


def test_on_an_edge_or_a_corner_the_slope_is_the_cell_to_the_north_and_east():
    """A tent along node column x = 0 (z = 40 - 0.5 |x|) and node row y = 0 (- 0.25 |y|):
    on the crest the cell east (north) of it is taken, on the grid's east and north boundary
    the last cell; a vertical ray meeting the crest gets the same slope."""
    g = GridTerrain(X, Y, 40.0 - 0.5 * np.abs(XX) - 0.25 * np.abs(YY))
    pts = np.array([[0.0, 5.0], [0.0, -5.0], [5.0, 0.0], [0.0, 0.0], [-5.0, 0.0],
                    [600.0, 5.0], [-5.0, 450.0], [600.0, 450.0], [-600.0, -450.0]])
    want = np.array([[-0.5, -0.25], [-0.5, 0.25], [-0.5, -0.25], [-0.5, -0.25],
                     [0.5, -0.25], [-0.5, -0.25], [0.5, -0.25], [-0.5, -0.25], [0.5, 0.25]])
    _, s = g.height_and_slope(pts[:, 0], pts[:, 1])
    assert np.array_equal(s, want)
    hits = g.intersect_many(np.column_stack([pts, np.full(len(pts), 100.0)]), [0, 0, -1.0])
    assert hits.hit.all() and np.array_equal(hits.points[:, :2], pts)
    assert np.array_equal(g.slope_at(hits.points), want)


def test_slopes_are_nan_off_the_grid_and_beside_a_void():
    z = RELIEF.copy()
    z[40, 80] = np.nan  # node (x = 200, y = -50): the four cells around it have a void corner
    g = GridTerrain(X, Y, z)
    _, s = g.height_and_slope([601.0, 0.0, 195.0, 205.0, 185.0], [0.0, -451.0, -55.0, -45.0,
                                                                  -55.0])
    assert np.isnan(s[:4]).all() and np.isfinite(s[4]).all()
    assert np.isnan(g.slope_at([[700.0, 0.0, 0.0]])).all()


@pytest.mark.parametrize("kind", ["slope", "ridge"])
def test_an_elevation_models_slopes_are_its_heights_central_differences(kind):
    """Heights bilinear in latitude and longitude, placed in W: the slopes chained through
    the map equal central differences of height_at (each height exact to ~1e-9 m: pymap3d's
    rounding of ECEF coordinates of 6.4e6 m; over +-1 m, the slopes to ~1e-9)."""
    dem = DemGrid(LAT, LON, dem_relief(kind), "AMSL", "synthetic")
    t = DemTerrain(dem, ORIGIN)
    fi, fj = inside_cells(np.random.default_rng(3), 60, len(LAT), len(LON), margin=0.2)
    lat, lon = LAT[0] + fi / 1200.0, LON[0] + fj / 1200.0
    p = enu_from_geodetic(lat, lon, dem.elevation_at(lat, lon), ORIGIN)
    z, s = t.height_and_slope(p[:, 0], p[:, 1])
    assert np.max(np.abs(z - p[:, 2])) <= 1e-8
    assert np.max(np.abs(s - central_slopes(t, p[:, 0], p[:, 1], 1.0))) <= 1e-8
    assert np.max(np.abs(s - t.slope_at(p))) <= 1e-10  # p and height_at: 1e-9 m apart
    assert np.max(np.abs(s)) > 0.02


def test_an_elevation_models_heights_rise_along_its_vertical():
    """d p_W / d height: pymap3d's ENU is affine in the height along the point's vertical,
    so a difference over +-1 m is exact to rounding; it leans from W's z by about d / R."""
    t = DemTerrain(DemGrid(LAT, LON, dem_relief("ridge"), "AMSL", "synthetic"), ORIGIN)
    rng = np.random.default_rng(4)
    lat, lon = rng.uniform(47.0, 47.1, 20), rng.uniform(8.0, 8.1, 20)
    h = t.dem.elevation_at(lat, lon)
    p = enu_from_geodetic(lat, lon, h, ORIGIN)
    up, down = (np.column_stack(pymap3d.geodetic2enu(lat, lon, h + dh, *ORIGIN.as_tuple()))
                for dh in (1.0, -1.0))
    w = t.height_direction(p)
    assert np.max(np.abs(w - (up - down) / 2)) <= 1e-8
    lean = np.hypot(w[:, 0], w[:, 1])
    assert np.allclose(lean, np.hypot(p[:, 0], p[:, 1]) / 6.371e6, rtol=5e-3)  # M, N vs R
