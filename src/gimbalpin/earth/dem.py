"""A digital elevation model as the ground in W, met exactly and refined onto its surface.

A :class:`DemTerrain` places an elevation model (a :class:`~gimbalpin.earth.heights.DemGrid`)
in W about an origin. The ground is the model's own surface: the point at each latitude and
longitude whose height is the heights' bilinear interpolation there
(:meth:`~gimbalpin.earth.heights.DemGrid.elevation_at`), placed in W through pymap3d. A ray
meets it in two steps: exactly, cell by cell, on the bilinear patches through the cells' nodes
in W (:mod:`gimbalpin.earth.ray`; each node (lat, lon, height) through
:func:`~gimbalpin.earth.geodetic.enu_from_geodetic`, the nodes a ray reaches computed once, by
blocks of :data:`CACHE_BLOCK` x :data:`CACHE_BLOCK` cells, and kept), which never skips a cell;
then refined onto the surface by Newton's method (:meth:`DemTerrain._refine`: within 1e-6 m of
bisection through pymap3d, tests/earth). The patches and the surface differ by less than a
millimetre for 1 and 3 arc-second cells (the map's curvature within a cell, about
cell^2 / (8 R), plus cell x the cell's relief / R); a ray that starts within that of the ground
meets it at its start. The model's heights and the origin's must be in one datum (gimbalpin has no
geoid model; :mod:`gimbalpin.earth.geodetic`, *Heights*).

**Curvature.** The surface carries the Earth's curvature: far ground lies lower in W (about
d^2 / (2 R) at a distance d: 7.8 cm at 1 km, 7.8 m at 10 km), so the model's ground is the
curved Earth's, not a flat map's (:class:`~gimbalpin.earth.terrain.PlaneTerrain` is flat).

**The cells a ray crosses.** A W point is mapped to the grid through latitude and longitude
(:func:`~gimbalpin.earth.geodetic.geodetic_from_enu` of the point at the model's mid height,
tabulated every :data:`TABLE_STEP` in W and interpolated, at points :data:`SPARSE_STEP` apart
along a track, linear between); a node of a model with relief lies off that point by up to
(relief) x d / R horizontally (the ellipsoid's normal there leans by d / R from W's z): a
margin :meth:`DemTerrain.index_of` states per point, so that the candidate cells hold every
cell the ray crosses.

**Slopes.** The surface is S(lat, lon) = W(lat, lon, h(lat, lon)), h bilinear in the cell the
point lies in (:mod:`gimbalpin.earth.terrain`: at an edge, the cell to its north and east). Its
tangents dS/dlat and dS/dlon chain h's derivatives through the map to W in closed form
(d p_W / d(lat, lon, height): W's axes turned into the point's north, east and up, over the
radii of curvature M + h and (N + h) cos(lat)); the slopes (dz/dx, dz/dy) of the surface as a
graph over W's (x, y) follow (:meth:`DemTerrain.slope_at`). The heights rise along the point's
up (:meth:`DemTerrain.height_direction`), which leans from W's z by about d / R.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..vectors import cross, dot
from .geodetic import (
    WGS84_A,
    WGS84_F,
    GeodeticOrigin,
    enu_from_geodetic,
    geodetic_from_enu,
)
from .grid import BLOCK, GriddedTerrain, block_bounds
from .heights import DemGrid

__all__ = ["CACHE_BLOCK", "CONVERGED", "NEWTON_STEPS", "SPARSE_STEP", "TABLE_STEP", "DemTerrain"]

#: Horizontal spacing [m] at which a ray's track is mapped to the grid exactly.
SPARSE_STEP = 1000.0
#: Spacing [m] of the table of the map from W to the grid (:meth:`DemTerrain.index_of`).
TABLE_STEP = 1000.0
#: Most Newton steps refining a hit onto the model's surface (:meth:`DemTerrain._refine`).
NEWTON_STEPS = 4
#: A Newton step shorter than this [m] ends the refinement (:meth:`DemTerrain._refine`).
CONVERGED = 1e-4
#: Cells per side of the blocks whose nodes' W positions are computed together and kept.
CACHE_BLOCK = 64
_E2 = WGS84_F * (2 - WGS84_F)
#: The smallest radius of curvature of the WGS-84 ellipsoid (the meridian's at the equator).
_R_MIN = WGS84_A * (1 - _E2)
#: The mean Earth radius [m] (for the curvature drop of the mapping's mid height only).
_R_MEAN = 6371008.8


class DemTerrain(GriddedTerrain):
    """An elevation model as the ground in W about an origin (module docstring).

    Args:
        dem: the model (a :class:`~gimbalpin.earth.heights.DemGrid`: from
            :func:`gimbalpin.earth.elevation.read_elevation`).
        origin: W's origin (a :class:`~gimbalpin.earth.geodetic.GeodeticOrigin`, or
            (lat, lon, height)), its height in the model's datum.

    Raises:
        InvalidInputError: the origin's datum is not the model's (``origin.datum``).
    """

    def __init__(self, dem: DemGrid, origin: Any) -> None:
        o = GeodeticOrigin.of(origin, dem.datum)
        if o.datum != dem.datum:
            raise InvalidInputError("origin.datum", f"the elevation model's datum ({dem.datum}, "
                                    f"{dem.source}): gimbalpin has no geoid model to convert "
                                    "heights between AMSL and the ellipsoid", o.datum)
        self.dem, self.origin = dem, o
        ny, nx = self.shape = dem.heights.shape
        self.dlat = (dem.lat[-1] - dem.lat[0]) / (ny - 1)
        self.dlon = (dem.lon[-1] - dem.lon[0]) / (nx - 1)
        self._lon_mid = (dem.lon[0] + dem.lon[-1]) / 2
        self.h_min = float(np.nanmin(dem.heights))
        self.h_max = float(np.nanmax(dem.heights))
        abs_lat = max(abs(dem.lat[0]), abs(dem.lat[-1]))
        self.cell_size = min(math.radians(self.dlat) * _R_MIN,
                             math.radians(self.dlon) * WGS84_A * math.cos(math.radians(abs_lat)))
        self.sparse_step = SPARSE_STEP
        self._chord = (4 * SPARSE_STEP ** 2 * (1 + math.tan(math.radians(abs_lat)))
                       / (2 * _R_MIN * self.cell_size))
        # z in W is at most height - origin's height (a surface of constant height is convex
        # and its tangent plane above the origin is z = height - origin's height); over the
        # area, such a surface is lowest in W at a corner of the grid
        self.z_top = self.h_max - o.height + 1e-6 * (1 + abs(self.h_max - o.height))
        la = dem.lat[[0, 0, -1, -1]]
        lo = dem.lon[[0, -1, 0, -1]]
        corners = enu_from_geodetic(la, lo, np.full(4, self.h_min), o)
        self.z_bottom = float(corners[:, 2].min()) - 1e-3
        edge = self._boundary()
        xy = np.concatenate([enu_from_geodetic(edge[0], edge[1], np.full(len(edge[0]), h), o)
                             for h in (self.h_min, self.h_max)])[:, :2]
        centre = xy.mean(axis=0)
        rho = float(np.max(np.hypot(*(xy - centre).T)))
        self.bounding_circle = (float(centre[0]), float(centre[1]), rho * (1 + 1e-6) + 1.0)
        self._make_table()
        self._make_blocks()
        # the nodes' W positions, by blocks of cells, computed as rays reach them (_slots)
        self._slot = np.full((-(-(ny - 1) // CACHE_BLOCK), -(-(nx - 1) // CACHE_BLOCK)), -1)
        self._store = np.empty((0, CACHE_BLOCK + 1, CACHE_BLOCK + 1, 3))
        self._used = 0

    def _boundary(self) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) of every node on the grid's edge."""
        lat, lon = self.dem.lat, self.dem.lon
        ny, nx = self.shape
        la = np.concatenate([lat, lat, np.full(nx, lat[0]), np.full(nx, lat[-1])])
        lo = np.concatenate([np.full(ny, lon[0]), np.full(ny, lon[-1]), lon, lon])
        return la, lo

    def describe(self) -> str:
        """The model, its area and datum, for messages."""
        d = self.dem
        return (f"the elevation model {d.source} (lat {d.lat[0]:.6g}..{d.lat[-1]:.6g}, lon "
                f"{d.lon[0]:.6g}..{d.lon[-1]:.6g} deg, heights {d.datum})")

    def _make_blocks(self) -> None:
        """Set the blocks' z bounds in W (:class:`~gimbalpin.earth.grid.GriddedTerrain`).

        Above, the highest height less the origin's; below, the lowest W z of the block's
        corners at its lowest height (a surface of constant height is lowest in W, over a
        rectangle of latitude and longitude, at a corner).
        """
        h = self.dem.heights
        c = (h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:])
        top, low = block_bounds(np.maximum(np.maximum(c[0], c[1]), np.maximum(c[2], c[3])),
                                np.minimum(np.minimum(c[0], c[1]), np.minimum(c[2], c[3])))
        self.block_top = top - self.origin.height + 1e-6 * (1.0 + np.abs(top))
        ny, nx = self.shape
        bi, bj = np.nonzero(np.isfinite(low))
        bottom = np.full(low.shape, -np.inf)
        if bi.size:
            rows = [bi * BLOCK, np.minimum(bi * BLOCK + BLOCK, ny - 1)]
            cols = [bj * BLOCK, np.minimum(bj * BLOCK + BLOCK, nx - 1)]
            i = np.concatenate([rows[0], rows[0], rows[1], rows[1]])
            j = np.concatenate([cols[0], cols[1], cols[0], cols[1]])
            z = enu_from_geodetic(self.dem.lat[i], self.dem.lon[j], np.tile(low[bi, bj], 4),
                                  self.origin)[:, 2].reshape(4, -1).min(axis=0)
            bottom[bi, bj] = z - 1e-3
        self.block_bottom = bottom

    def _mid_level(self, xy: np.ndarray) -> np.ndarray:
        """(M, 3) (fi, fj, height) of W horizontal points (M, 2) at the model's mid height.

        Through :func:`~gimbalpin.earth.geodetic.geodetic_from_enu` of the point at that height
        less the curvature drop (so its height is near the mid height).
        """
        r2 = xy[:, 0] ** 2 + xy[:, 1] ** 2
        h_mid = (self.h_min + self.h_max) / 2
        g = geodetic_from_enu(np.column_stack([xy, h_mid - self.origin.height
                                               - r2 / (2 * _R_MEAN)]), self.origin)
        lon = (g[:, 1] - self._lon_mid + 180.0) % 360.0 - 180.0 + self._lon_mid
        return np.column_stack([(g[:, 0] - self.dem.lat[0]) / self.dlat,
                                (lon - self.dem.lon[0]) / self.dlon, g[:, 2]])

    def _make_table(self) -> None:
        """Tabulate the index map at the mid height, and its interpolation's error [cells].

        The table spans the area's bounding square in W every :data:`TABLE_STEP`; the error
        [cells] of its bilinear interpolation is the larger
        of a bound (step^2 / (8 R) times the map's curvature, 2 + 2 tan(latitude)) and twice
        the error measured at the table cells' centres.
        """
        cx, cy, rho = self.bounding_circle
        n = int(math.ceil(2 * rho / TABLE_STEP)) + 1
        step = 2 * rho / (n - 1)
        ax = np.linspace(-rho, rho, n)
        xx, yy = np.meshgrid(cx + ax, cy + ax)
        self._table = self._mid_level(np.column_stack([xx.ravel(), yy.ravel()])
                                      ).reshape(n, n, 3)
        self._table_at = (cx - rho, cy - rho, step)
        mid = np.column_stack([(xx[:-1, :-1] + step / 2).ravel(),
                               (yy[:-1, :-1] + step / 2).ravel()])
        self._table_error = 0.0
        measured = np.max(np.abs(self._interpolate(mid)[:, :2] - self._mid_level(mid)[:, :2]))
        abs_lat = max(abs(self.dem.lat[0]), abs(self.dem.lat[-1]))
        bound = step ** 2 / (8 * _R_MIN) * (2 + 2 * math.tan(math.radians(abs_lat)))
        self._table_error = max(bound / self.cell_size, 2 * float(measured))

    def _interpolate(self, xy: np.ndarray) -> np.ndarray:
        """(M, 3) the table (:meth:`_make_table`) interpolated bilinearly at W points (M, 2).

        Outside the table, extrapolated from its edge cells.
        """
        x0, y0, step = self._table_at
        n = self._table.shape[0]
        u, v = (xy[:, 0] - x0) / step, (xy[:, 1] - y0) / step
        iu = np.clip(np.floor(u), 0, n - 2).astype(np.int64)
        iv = np.clip(np.floor(v), 0, n - 2).astype(np.int64)
        fu, fv = (u - iu)[:, None], (v - iv)[:, None]
        t = self._table
        return ((1 - fu) * (1 - fv) * t[iv, iu] + fu * (1 - fv) * t[iv, iu + 1]
                + (1 - fu) * fv * t[iv + 1, iu] + fu * fv * t[iv + 1, iu + 1])

    def index_of(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(fi, fj, eps) of W points (module docstring).

        The point's horizontal position at the model's mid height, mapped through latitude
        and longitude (tabulated); eps bounds
        [cells] how far a node's own horizontal position is from it (its height differs by up
        to the model's relief, and the normal leans by the distance over R), with the table's
        interpolation error and the chords between a track's mapped points.
        """
        m = self._interpolate(p[:, :2])
        dh = np.maximum(np.abs(m[:, 2] - self.h_min), np.abs(m[:, 2] - self.h_max))
        lean = 1.01 * np.hypot(p[:, 0], p[:, 1]) / _R_MIN
        return m[:, 0], m[:, 1], (0.02 + self._chord + self._table_error
                                  + dh * lean / self.cell_size)

    def _refine(self, o: np.ndarray, d: np.ndarray, t: np.ndarray, where: np.ndarray
                ) -> np.ndarray:
        """Ranges (M,) of hits on the patches moved onto the model's surface (module docstring).

        Newton's method on (latitude, longitude, range): the surface's point at (lat, lon)
        (its height the model's there, through :func:`enu_from_geodetic`) equal to the ray's,
        from the patch's hit (its cell and (u, v), ``where`` (M, 4)), the map's derivatives by
        differences over a millionth of a cell; at most :data:`NEWTON_STEPS` steps, until each
        moves the range by less than :data:`CONVERGED` (Newton's error after a step s is about
        C s^2, C the surface's curvature along the ray over twice its slope to it: below 5 for
        terrain bending by 0.1 per metre grazed at 0.6 deg, so below 1e-7 m; one step from the
        patch's hit, a millimetre or less off, is usually enough). A
        hit whose steps do not converge (they move it more than 1 m or off the model) keeps the
        patch's range.
        """
        m = len(t)
        if not m:
            return t
        ny, nx = self.shape
        ci, cj, u, v = where.T
        lat = self.dem.lat[0] + (ci + v) * self.dlat
        lon = self.dem.lon[0] + (cj + u) * self.dlon
        # differences inward from the grid's last row and column
        dlat = np.where(ci + v > ny - 1.5, -1e-6, 1e-6) * self.dlat
        dlon = np.where(cj + u > nx - 1.5, -1e-6, 1e-6) * self.dlon
        r = t.copy()
        for _ in range(NEWTON_STEPS):
            la = np.concatenate([lat, lat + dlat, lat])
            lo = np.concatenate([lon, lon, lon + dlon])
            p = enu_from_geodetic(la, lo, self.dem.elevation_at(la, lo), self.origin)
            f = ((o + r[:, None] * d) - p[:m]).T  # the ray's point less the surface's, (3, M)
            a = ((p[m:2 * m] - p[:m]) / dlat[:, None]).T  # d(surface)/d(lat), (3, M)
            b = ((p[2 * m:] - p[:m]) / dlon[:, None]).T
            nd = -d.T
            # a x1 + b x2 - d x3 = f, by Cramer's rule
            bxd = cross(b, nd)
            det = dot(a, bxd)
            x1 = dot(f, bxd) / det
            x2 = dot(a, cross(f, nd)) / det
            x3 = dot(cross(a, b), f) / det
            lat, lon, r = lat + x1, lon + x2, r + x3
            if not np.any(np.abs(x3) >= CONVERGED):
                break
        return np.where(np.isfinite(r) & (np.abs(r - t) <= 1.0), r, t)

    def _axes(self, p: np.ndarray) -> tuple[np.ndarray, ...]:
        """(lat, lon [deg], d p_W / d lat [m/deg], d p_W / d lon, d p_W / d h) of points (M, 3).

        The derivatives (M, 3) in W, exact (module docstring, *Slopes*): ECEF's along the
        point's north, east and up, (M + h) n, (N + h) cos(lat) e and u, turned into W.
        """
        lat, lon, h = geodetic_from_enu(p, self.origin).reshape(-1, 3).T
        lon = (lon - self._lon_mid + 180.0) % 360.0 - 180.0 + self._lon_mid
        f, lam = np.radians(lat), np.radians(lon)
        sf, cf, sl, cl = np.sin(f), np.cos(f), np.sin(lam), np.cos(lam)
        w, deg = np.sqrt(1.0 - _E2 * sf * sf), math.pi / 180.0
        north = np.column_stack([-sf * cl, -sf * sl, cf]) * (
            (WGS84_A * (1 - _E2) / w ** 3 + h) * deg)[:, None]
        east = np.column_stack([-sl, cl, 0 * sl]) * ((WGS84_A / w + h) * cf * deg)[:, None]
        up = np.column_stack([cf * cl, cf * sl, sf])
        s0, c0 = math.sin(math.radians(self.origin.lat)), math.cos(math.radians(self.origin.lat))
        t0, d0 = math.sin(math.radians(self.origin.lon)), math.cos(math.radians(self.origin.lon))
        r0 = np.array([[-t0, d0, 0.0], [-s0 * d0, -s0 * t0, c0], [c0 * d0, c0 * t0, s0]])
        return lat, lon, north @ r0.T, east @ r0.T, up @ r0.T

    def slope_at(self, points_w: Any) -> np.ndarray:
        """(N, 2) (dz/dx, dz/dy) of the model's surface at points (N, 3) of W on it (exact).

        The heights' bilinear derivatives in the cell of the point's latitude and longitude,
        chained through the map to W (module docstring, *Slopes*): with tangents
        a = dS/dlat, b = dS/dlon, dz/dx = (a_z b_y - b_z a_y) / det, dz/dy =
        (b_z a_x - a_z b_x) / det, det = a_x b_y - b_x a_y (:meth:`Terrain.slope_at`; NaN off
        the model or in a cell with a void corner).
        """
        p = np.atleast_2d(np.asarray(points_w, dtype=float))
        out = np.full((len(p), 2), np.nan)
        ok = np.isfinite(p).all(axis=1)
        if not ok.any():
            return out
        lat, lon, t_lat, t_lon, up = self._axes(p[ok])
        i, j, u, v, inside = self.cell_of((lat - self.dem.lat[0]) / self.dlat,
                                          (lon - self.dem.lon[0]) / self.dlon)
        H = self.dem.heights
        h00, h01 = H[i, j].astype(float), H[i, j + 1].astype(float)
        h10, h11 = H[i + 1, j].astype(float), H[i + 1, j + 1].astype(float)
        a = t_lat + (((1 - u) * (h10 - h00) + u * (h11 - h01)) / self.dlat)[:, None] * up
        b = t_lon + (((1 - v) * (h01 - h00) + v * (h11 - h10)) / self.dlon)[:, None] * up
        det = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
        g = np.column_stack([a[:, 2] * b[:, 1] - b[:, 2] * a[:, 1],
                             b[:, 2] * a[:, 0] - a[:, 2] * b[:, 0]]) / det[:, None]
        out[ok] = np.where(inside[:, None], g, np.nan)
        return out

    def height_direction(self, points_w: Any) -> np.ndarray:
        """(N, 3) the up (ellipsoid normal) in W at ground points: d p_W / d height."""
        p = np.atleast_2d(np.asarray(points_w, dtype=float))
        return self._axes(p)[4]

    def cell_bounds(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(top, -inf) (K,): bounds on the cells' z in W [m] (NaN: a void corner).

        The highest corner height less the origin's bounds it from above (no point at a height
        lies higher in W than that height less the origin's); no bound from below (the blocks'
        bound the search).
        """
        h = self.dem.heights
        top = np.maximum(np.maximum(h[ci, cj], h[ci, cj + 1]),
                         np.maximum(h[ci + 1, cj], h[ci + 1, cj + 1])).astype(float)
        z = top - self.origin.height
        return z + 1e-6 * (1.0 + np.abs(z)), np.where(np.isnan(z), np.nan, -np.inf)

    def _slots(self, ci: np.ndarray, cj: np.ndarray) -> np.ndarray:
        """The slots in the store of the blocks holding cells (ci, cj), computed if new.

        A block of :data:`CACHE_BLOCK` x :data:`CACHE_BLOCK` cells keeps the W positions of
        its (CACHE_BLOCK + 1)^2 nodes (edge blocks padded with NaN), so that a cell's four
        corners are in one block; the store grows by doubling, and only the blocks rays reach
        are computed (a few MB for a footprint, never the whole model).
        """
        bi, bj = ci // CACHE_BLOCK, cj // CACHE_BLOCK
        slot = self._slot[bi, bj]
        if (slot >= 0).all():
            return slot
        nbj = self._slot.shape[1]
        new = np.unique((bi * nbj + bj)[slot < 0])
        used = self._used
        if used + len(new) > len(self._store):
            grown = np.empty((max(2 * len(self._store), used + len(new)), *self._store.shape[1:]))
            grown[:used] = self._store[:used]
            self._store = grown
        side = CACHE_BLOCK + 1
        k = np.arange(side)
        ny, nx = self.shape
        i = np.minimum((new // nbj)[:, None] * CACHE_BLOCK + k, ny - 1)  # (blocks, side)
        j = np.minimum((new % nbj)[:, None] * CACHE_BLOCK + k, nx - 1)
        ii = np.broadcast_to(i[:, :, None], (len(new), side, side)).ravel()
        jj = np.broadcast_to(j[:, None, :], (len(new), side, side)).ravel()
        w = enu_from_geodetic(self.dem.lat[ii], self.dem.lon[jj],
                              self.dem.heights[ii, jj].astype(float), self.origin)
        self._store[used:used + len(new)] = w.reshape(len(new), side, side, 3)
        self._slot.ravel()[new] = np.arange(used, used + len(new))
        self._used = used + len(new)
        return self._slot[bi, bj]

    def corners(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, ...]:
        """The cells' corners in W [m] (:meth:`GriddedTerrain.corners`), computed once."""
        s = self._slots(ci, cj)
        li, lj, w = ci % CACHE_BLOCK, cj % CACHE_BLOCK, self._store
        return w[s, li, lj], w[s, li, lj + 1], w[s, li + 1, lj], w[s, li + 1, lj + 1]

    def nodes_w(self, rows: Any = slice(None), cols: Any = slice(None)) -> np.ndarray:
        """The nodes' positions in W [m], (rows, cols, 3), for slices of the grid.

        Computed here (the cache is the rays').
        """
        lat, lon = np.meshgrid(self.dem.lat[rows], self.dem.lon[cols], indexing="ij")
        h = self.dem.heights[rows, cols].astype(float)
        return enu_from_geodetic(lat.ravel(), lon.ravel(), h.ravel(),
                                 self.origin).reshape(*lat.shape, 3)
