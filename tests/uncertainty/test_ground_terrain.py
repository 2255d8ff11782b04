"""The located point's Jacobian on a terrain (the implicit function theorem with the terrain's
exact slope) against central differences of locate(..., terrain=...) itself, on a grid of
heights in W and on an elevation model with relief, the ground height as an offset of the
terrain's heights (the terrain rebuilt with its heights shifted); hits well inside cells, so
that no step crosses a cell edge. A plane terrain is the plane's answer."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest
from uncertainty_refs import Cols, central, perturbed_camera, perturbed_state

import gimbalpin as gp
from gimbalpin.earth.dem import DemTerrain
from gimbalpin.earth.geodetic import GeodeticOrigin
from gimbalpin.earth.grid import GridTerrain
from gimbalpin.earth.heights import DemGrid
from gimbalpin.earth.terrain import PlaneTerrain
from gimbalpin.sensor.locate import locate
from gimbalpin.uncertainty import InputErrors, locate_uncertainty
from lens_cameras import random_model
from rigs import general_rigs

from conftest import assert_close

#: The Jacobians against central differences, scaled by max(1, |J|).
TOL = 1e-6
BLOCKS = ("attitude", "position", "gimbal", "intrinsics", "distortion", "ground_height",
          "pixel")
RIG = dict(general_rigs())["mounted"]

X = np.linspace(-1500.0, 1500.0, 151)  # 20 m cells
XX, YY = np.meshgrid(X, X)
RELIEF = 20.0 + 30.0 * np.sin(XX / 150.0) * np.cos(YY / 230.0) + 0.05 * XX

LAT = 47.0 + np.arange(121) / 1200.0  # 3 arc-second nodes, 0.1 deg square
LON = 8.0 + np.arange(121) / 1200.0
LA, LO = np.meshgrid(LAT, LON, indexing="ij")
ORIGIN = GeodeticOrigin(47.05, 8.05, 400.0, "AMSL")
HEIGHTS = (350.0 + 150.0 * np.exp(-(((LA - 47.0) - (LO - 8.0)) / 0.01) ** 2)
           + 20.0 * np.sin(LA * 3000.0) * np.cos(LO * 2000.0))


def grid(dz=0.0):
    return GridTerrain(X, X, RELIEF + dz)


def model(dz=0.0):
    return DemTerrain(DemGrid(LAT, LON, HEIGHTS + dz, "AMSL", "synthetic"), ORIGIN)


def cell_fraction(kind, p):
    """(2,) the point's position in its cell (the tests' own map: W's grid, or pymap3d)."""
    if kind == "grid":
        return np.array([(p[1] - X[0]) / 20.0, (p[0] - X[0]) / 20.0]) % 1.0
    lat, lon, _ = pymap3d.enu2geodetic(*p, *ORIGIN.as_tuple())
    return np.array([(lat - LAT[0]) * 1200.0, (lon - LON[0]) * 1200.0]) % 1.0


def cases(kind, n, seed):
    """n (state, camera, pixel, uncertainty) whose hits are well inside cells."""
    rng = np.random.default_rng(seed)
    models = ("pinhole", "rational", "equidistant")
    errors_of = {}
    out = []
    for _ in range(200):
        far = kind == "model"  # 2.5-4.5 km from the origin: its vertical leans by ~5e-4
        xy = (rng.uniform(-4500, 4500, 2) if far else rng.uniform(-800, 800, 2))
        if far and np.hypot(*xy) < 2500:
            continue
        st = gp.State.from_rpy([xy[0], xy[1], 250.0 if kind == "grid" else 450.0],
                               [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1),
                                rng.uniform(-np.pi, np.pi)],
                               gimbal_yaw=rng.uniform(-0.5, 0.5),
                               gimbal_pitch=rng.uniform(0.6, 1.4))
        camera = random_model(rng, models[len(out) % 3])
        uv = (rng.uniform(0, camera.width - 1), rng.uniform(0, camera.height - 1))
        name = models[len(out) % 3]
        if name not in errors_of:
            errors_of[name] = InputErrors.from_std(**{b: 1.0 for b in BLOCKS if b !=
                                                      "distortion" or camera.coefficients})
        terrain = TERRAIN[kind]
        try:
            g = locate_uncertainty(RIG, st, uv, 0.0, errors_of[name], camera, terrain=terrain)
        except gp.GimbalpinError:
            continue  # the ray misses the terrain, or grazes it
        frac = cell_fraction(kind, g.located.point_w)
        if np.all((frac > 0.02) & (frac < 0.98)):
            out.append((st, camera, uv, g))
        if len(out) == n:
            return out
    raise AssertionError(f"only {len(out)} cases")


TERRAIN = {"grid": grid(), "model": model()}
MAKE = {"grid": grid, "model": model}


def reference(kind, st, camera, uv, cols):
    """x -> locate's point on the terrain, the inputs perturbed by x (heights by x's part)."""
    shifted = {}

    def f(x):
        dz = float(x[cols("ground_height")][0])
        if dz not in shifted:
            shifted[dz] = TERRAIN[kind] if dz == 0.0 else MAKE[kind](dz)
        return locate(RIG, perturbed_state(st, x, cols), np.add(uv, x[cols("pixel")]), None,
                      0.0, perturbed_camera(camera, x, cols), terrain=shifted[dz]).point_w

    return f


def test_the_located_point_on_a_grid_with_relief():
    steepest = 0.0
    for i, (st, camera, uv, g) in enumerate(cases("grid", 6, 1)):
        cols = Cols(g.point.layout)
        f = reference("grid", st, camera, uv, cols)
        assert_close(g.point.value, f(np.zeros(g.point.layout.k)), 1e-12, f"point {i}")
        assert_close(g.point.jacobian, central(f, g.point.layout.k), TOL, f"Jacobian {i}")
        steepest = max(steepest, float(np.hypot(*g.located.slopes)))
    assert steepest > 0.1  # the slopes matter


def test_the_located_point_on_an_elevation_model_with_relief():
    """Central differences over 1e-4 (their noise: the located point's ~1e-9 m rounding
    through pymap3d's ECEF coordinates, over the step); the heights' offset over 1 cm (noise
    ~1e-7, the ripples' curvature ~2e-8 over that step), to 1e-6 of its own column: the
    vertical's lean from W's z changes that column by more than 10 times that (in one case
    at least)."""
    leans = []
    for i, (st, camera, uv, g) in enumerate(cases("model", 4, 2)):
        k = g.point.layout.k
        cols = Cols(g.point.layout)
        f = reference("model", st, camera, uv, cols)
        assert_close(g.point.value, f(np.zeros(k)), 1e-12, f"point {i}")
        J = g.point.jacobian
        assert_close(J, central(f, k, step=1e-4), TOL, f"Jacobian {i}")
        h = cols("ground_height")
        col = central(f, k, step=0.01)[:, h]
        assert_close(J[:, h], col, TOL, f"ground_height {i}")
        w = TERRAIN["model"].height_direction(g.located.point_w)[0]
        lean = abs(w[2] - g.located.slopes @ w[:2] - 1.0)  # of d(surface z) / d(heights)
        leans.append(lean * np.abs(J[:, h]).max() / max(1.0, np.abs(col).max()))
    assert max(leans) > 10 * TOL, leans


def test_a_plane_terrain_is_the_plane_and_a_level_grid_agrees():
    st = gp.State.from_rpy([3, -2, 40], [0.05, -0.03, 0.7], gimbal_yaw=0.2, gimbal_pitch=0.9)
    errors = InputErrors.from_std(**{b: 1.0 for b in BLOCKS if b != "distortion"})
    uv = (700.25, 800.5)
    plain = locate_uncertainty(RIG, st, uv, 2.5, errors)
    plane = locate_uncertainty(RIG, st, uv, 0.0, errors, terrain=PlaneTerrain(2.5))
    for a, b in ((plane.point.value, plain.point.value),
                 (plane.point.jacobian, plain.point.jacobian),
                 (plane.point.covariance, plain.point.covariance)):
        assert np.array_equal(a, b)
    # the implicit function on a level grid against the plane's closed form
    level = locate_uncertainty(RIG, st, uv, 0.0, errors,
                               terrain=GridTerrain(X, X, np.full(XX.shape, 2.5)))
    assert_close(level.point.value, plain.point.value, 1e-12, "point")
    assert_close(level.point.jacobian, plain.point.jacobian, 1e-12, "Jacobian")
    with pytest.raises(gp.InvalidInputError, match="ground_height"):
        locate_uncertainty(RIG, st, uv, 2.5, errors, terrain=PlaneTerrain(2.5))
