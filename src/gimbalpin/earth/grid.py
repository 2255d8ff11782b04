"""Gridded terrains: a grid of nodes in W and its bilinear cells; heights on a regular W grid.

:class:`GriddedTerrain` is what every gridded terrain shares: the surface through its nodes
(bilinear patches, :mod:`gimbalpin.earth.ray`), rays met exactly cell by cell, the ground's
height under a point (where a vertical ray from above first meets it), and the reasons a ray
misses (:mod:`gimbalpin.earth.terrain`). A subclass says where its nodes are in W and how a W
point maps to its grid. :class:`GridTerrain` is the simplest: heights z on a grid regular in
W's x (east) and y (north) (a synthetic relief, or a model already in a local metric frame);
:class:`gimbalpin.earth.dem.DemTerrain` is a model over latitude and longitude.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from .ray import BAND_ENDS, first_hits_in_band
from .terrain import (
    ABOVE_TERRAIN,
    BELOW_GROUND,
    BEYOND_RANGE,
    HIT,
    OUTSIDE_AREA,
    VOID,
    Terrain,
)

__all__ = ["BLOCK", "GriddedTerrain", "GridTerrain", "block_bounds", "regular_axis"]

#: Cells a side of the blocks whose z bounds drop a ray's sub-segments before their cells.
BLOCK = 16
#: Tolerance [cells] of a point on the grid's edge (inside) and of rounding in index space.
EDGE = 1e-9
_RANGE, _BOTTOM, _TOP, _CIRCLE = (BAND_ENDS.index(w) for w in ("range", "bottom", "top",
                                                                "circle"))


class GriddedTerrain(Terrain):
    """A surface through ny x nx nodes in W (module docstring).

    Subclasses set ``shape`` (ny, nx), ``cell_size`` (the smallest cell side [m]),
    ``sparse_step`` (the horizontal spacing [m] at which a track is mapped to the grid exactly;
    inf: the map is affine), ``z_top`` and ``z_bottom`` (bounds of the surface's z in W [m]),
    ``bounding_circle`` ((cx, cy, radius) [m] in W holding every node's horizontal position),
    ``block_top`` and ``block_bottom`` (bounds on the z in W [m] of the cells in each block of
    :data:`BLOCK` x :data:`BLOCK` cells, +inf and -inf for a block with a void: see
    :func:`block_bounds`), and implement :meth:`index_of`, :meth:`cell_bounds` and :meth:`corners`.
    """

    shape: tuple[int, int]
    cell_size: float
    sparse_step: float
    z_top: float
    z_bottom: float
    bounding_circle: tuple[float, float, float]
    block: int = BLOCK
    block_top: np.ndarray
    block_bottom: np.ndarray

    @abstractmethod
    def index_of(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(fi, fj, eps) (M,) of W points p (M, 3): where they are on the grid.

        The fractional row and column of the horizontal position, and a bound [cells] on the
        error of that position (the nodes' own may lie that far from it).
        """

    @abstractmethod
    def cell_bounds(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(top, bottom) (K,): bounds on the z in W [m] of cells (ci, cj); NaN: a void corner."""

    @abstractmethod
    def corners(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, ...]:
        """(P[i, j], P[i, j+1], P[i+1, j], P[i+1, j+1]) each (K, 3) in W [m] of cells (i, j)."""

    def cell_of(self, fi: np.ndarray, fj: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ci, cj, u, v, inside) of fractional grid positions (M,): the cell a point lies in.

        The floor of (fi, fj), clipped to the last row and column of cells (the rule at cell
        edges, :mod:`gimbalpin.earth.terrain`), the position's patch coordinates in it (u
        along the columns, v along the rows, :mod:`gimbalpin.earth.ray`), and True where the
        position is on the grid (within :data:`EDGE`).
        """
        ny, nx = self.shape
        inside = (fi >= -EDGE) & (fi <= ny - 1 + EDGE) & (fj >= -EDGE) & (fj <= nx - 1 + EDGE)
        ci = np.clip(np.floor(np.where(inside, fi, 0.0)), 0, ny - 2).astype(np.int64)
        cj = np.clip(np.floor(np.where(inside, fj, 0.0)), 0, nx - 2).astype(np.int64)
        return ci, cj, fj - cj, fi - ci, inside

    def _inside(self, p: np.ndarray) -> np.ndarray:
        fi, fj, _ = self.index_of(p)
        ny, nx = self.shape
        return (fi >= -EDGE) & (fi <= ny - 1 + EDGE) & (fj >= -EDGE) & (fj <= nx - 1 + EDGE)

    def _vertical(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vertical rays down through horizontal points (M, 2), from above the terrain's top.

        Returns (origins (M, 3), directions (M, 3), t_end (M,)); the topmost ground under a
        point is z_top + 1 - the range of its first hit (NaN: none; a void if it reaches one).
        """
        m = len(xy)
        return (np.column_stack([xy, np.full(m, self.z_top + 1.0)]),
                np.tile([0.0, 0.0, -1.0], (m, 1)), np.full(m, self.z_top - self.z_bottom + 2.0))

    def _refine(self, o: np.ndarray, d: np.ndarray, t: np.ndarray, where: np.ndarray
                ) -> np.ndarray:
        """Ranges (M,) of hits on the patches moved onto the terrain's own surface.

        Where it differs from the patches (an elevation model's: heights bilinear in latitude
        and longitude); here the patches are the surface. ``where`` (M, 4): each hit's cell
        (row, column) and patch coordinates (u, v) (:class:`~gimbalpin.earth.ray.Search`).
        """
        return t

    def height_at(self, x: Any, y: Any) -> np.ndarray:
        """The topmost ground z [m] in W under (x, y) (:meth:`Terrain.height_at`)."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xy = np.column_stack([xb.ravel(), yb.ravel()])
        out = np.full(len(xy), np.nan)
        p = np.column_stack([xy, np.zeros(len(xy))])
        ok = np.isfinite(xy).all(axis=1)
        ok[ok] = self._inside(p[ok])
        if ok.any():
            vo, vd, vt = self._vertical(xy[ok])
            s = first_hits_in_band(self, vo, vd, vt)
            h = s.t_hit
            hit = ~np.isnan(h)
            h[hit] = self._refine(vo[hit], vd[hit], h[hit], s.where[hit])
            out[ok] = np.where(np.isnan(s.t_void), self.z_top + 1.0 - h, np.nan)
        return out.reshape(xb.shape)

    def _first_hits(self, o: np.ndarray, d: np.ndarray, max_range: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(o)
        t = np.full(n, np.nan)
        codes = np.full(n, HIT, dtype=np.int8)
        at = np.full(n, np.nan)
        inside = self._inside(o)
        codes[~inside], at[~inside] = OUTSIDE_AREA, 0.0
        idx = np.flatnonzero(inside)
        # the ground under the origins (one for a camera's rays), searched with the rays
        one = len(idx) > 1 and bool((o[idx] == o[idx[0]]).all())
        under = idx[:1] if one else idx
        vo, vd, vt = self._vertical(o[under, :2])
        all_o, all_d = np.concatenate([vo, o[idx]]), np.concatenate([vd, d[idx]])
        s = first_hits_in_band(self, all_o, all_d, np.concatenate(
            [vt, np.full(len(idx), max_range)]))
        h, v, x, t0, t1, why = s.t_hit, s.t_void, s.t_exit, s.t0, s.t1, s.why
        nv = len(under)
        hit = ~np.isnan(h)
        patch_ground = self.z_top + 1.0 - h[:nv]
        if hit.any():
            h[hit] = self._refine(all_o[hit], all_d[hit], h[hit], s.where[hit])
        void, ground = ~np.isnan(v[:nv]), self.z_top + 1.0 - h[:nv]
        if one:
            void, ground, patch_ground = (np.repeat(a, len(idx)) for a in (void, ground,
                                                                            patch_ground))
        h, v, x, t0, t1, why = (a[nv:] for a in (h, v, x, t0, t1, why))
        codes[idx[void]], at[idx[void]] = VOID, 0.0
        tol = 1e-9 * (1.0 + np.abs(ground))
        below = ~void & (o[idx, 2] < ground - tol)
        codes[idx[below]], at[idx[below]] = BELOW_GROUND, ground[below]
        # on the ground: within the patches' difference from the surface (elevation models)
        on = ~void & ~below & (o[idx, 2] <= np.fmax(ground, patch_ground) + tol)
        h[on], v[on], x[on] = 0.0, np.nan, np.nan
        keep = ~void & ~below
        idx, h, v, x, t0, t1, why = (a[keep] for a in (idx, h, v, x, t0, t1, why))
        c = np.full(len(idx), HIT, dtype=np.int8)
        a = np.full(len(idx), np.nan)
        searched = t0 <= t1
        end = np.where(why == _RANGE, BEYOND_RANGE, np.where(why == _TOP, ABOVE_TERRAIN,
                                                             OUTSIDE_AREA))
        c[:], a[:] = end, np.where(why == _RANGE, max_range, t1)
        never = ~searched & np.isinf(t0)  # above the top, never coming down
        c[never], a[never] = ABOVE_TERRAIN, 0.0
        late = ~searched & ~never  # comes down to the top beyond the range or the area
        c[late] = np.where(why[late] == _RANGE, BEYOND_RANGE, OUTSIDE_AREA)
        a[late] = t1[late]
        c[~np.isnan(x)], a[~np.isnan(x)] = OUTSIDE_AREA, x[~np.isnan(x)]
        hit = ~np.isnan(h)
        c[hit], a[hit] = HIT, np.nan
        void = ~np.isnan(v) & (np.isnan(x) | (v <= x) | hit)
        c[void], a[void] = VOID, v[void]
        codes[idx], at[idx] = c, a
        t[idx] = np.where(c == HIT, np.clip(h, 0.0, max_range), np.nan)
        return t, codes, at


def block_bounds(top: np.ndarray, bottom: np.ndarray, block: int = BLOCK
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(block_top, block_bottom): the cells' bounds (ny-1, nx-1) gathered by blocks of cells.

    The largest of the cells' tops and the smallest of their bottoms in each block of ``block``
    x ``block`` cells; +inf and -inf where a cell of the block has a void (NaN), so that its
    cells are always looked at.
    """
    nbi, nbj = -(-top.shape[0] // block), -(-top.shape[1] // block)
    out = []
    for a, worst, pad in ((top, np.inf, -np.inf), (bottom, -np.inf, np.inf)):
        full = np.full((nbi * block, nbj * block), pad, dtype=a.dtype)
        full[:a.shape[0], :a.shape[1]] = np.where(np.isnan(a), worst, a)
        blocks = full.reshape(nbi, block, nbj, block)
        out.append((blocks.max(axis=(1, 3)) if pad < 0 else blocks.min(axis=(1, 3))).astype(float))
    return out[0], out[1]


def regular_axis(values: Any, field: str, unit: str) -> tuple[np.ndarray, float, float]:
    """(axis, first value, step) of a strictly monotonic, evenly spaced axis of >= 2 values.

    Raises:
        InvalidInputError: naming ``field``: not finite, fewer than 2 values, not monotonic or
            not evenly spaced (within 1e-9 of its step).
    """
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or len(a) < 2 or not np.isfinite(a).all():
        raise InvalidInputError(field, f"at least 2 finite values [{unit}]",
                                f"shape {a.shape}")
    step = (a[-1] - a[0]) / (len(a) - 1)
    dev = np.max(np.abs(a - (a[0] + step * np.arange(len(a)))))
    if not step != 0.0 or dev > 1e-9 * abs(step) * max(1.0, math.log2(len(a))):
        raise InvalidInputError(field, f"evenly spaced, strictly monotonic values [{unit}]",
                                f"steps from {np.min(np.diff(a)):g} to {np.max(np.diff(a)):g}")
    return a, float(a[0]), float(step)


class GridTerrain(GriddedTerrain):
    """Heights on a grid regular in W: z[i, j] at (x[j], y[i]) [m], bilinear between nodes.

    Args:
        x: (nx,) the columns' east coordinates in W [m], increasing, evenly spaced.
        y: (ny,) the rows' north coordinates in W [m], increasing, evenly spaced.
        z: (ny, nx) the ground's height z in W [m] at each node; NaN marks a void.

    Raises:
        InvalidInputError: naming ``grid.x``, ``grid.y`` or ``grid.z`` (shapes, spacing, no
            height at all, infinities).
    """

    def __init__(self, x: Any, y: Any, z: Any) -> None:
        self.x, self.x0, self.dx = regular_axis(x, "grid.x", "m")
        self.y, self.y0, self.dy = regular_axis(y, "grid.y", "m")
        if self.dx < 0 or self.dy < 0:
            raise InvalidInputError("grid.x" if self.dx < 0 else "grid.y", "increasing values "
                                    "(x east, y north)", "decreasing")
        zz = np.array(z, dtype=float)
        if zz.shape != (len(self.y), len(self.x)):
            raise InvalidInputError("grid.z", f"an array of shape (ny, nx) = ({len(self.y)}, "
                                    f"{len(self.x)}) [m]", f"shape {zz.shape}")
        if np.isinf(zz).any() or np.isnan(zz).all():
            raise InvalidInputError("grid.z", "finite heights [m] (NaN marks a void)",
                                    "infinities" if np.isinf(zz).any() else "no height at all")
        self.z = zz
        self.shape = zz.shape
        self.cell_size = min(self.dx, self.dy)
        self.sparse_step = math.inf
        self.z_top, self.z_bottom = float(np.nanmax(zz)), float(np.nanmin(zz))
        cx, cy = (self.x[0] + self.x[-1]) / 2, (self.y[0] + self.y[-1]) / 2
        rho = math.hypot(self.x[-1] - self.x[0], self.y[-1] - self.y[0]) / 2
        self.bounding_circle = (cx, cy, rho * (1 + 1e-9) + 1e-6)
        corners = [zz[:-1, :-1], zz[:-1, 1:], zz[1:, :-1], zz[1:, 1:]]
        self._top, self._bottom = np.maximum.reduce(corners), np.minimum.reduce(corners)
        self.block_top, self.block_bottom = block_bounds(self._top, self._bottom)

    def describe(self) -> str:
        """The grid and its extent, for messages."""
        return (f"the grid of heights in W ({self.shape[1]} x {self.shape[0]} nodes over x "
                f"{self.x[0]:g}..{self.x[-1]:g} m, y {self.y[0]:g}..{self.y[-1]:g} m)")

    def index_of(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact (affine; eps covers rounding): :meth:`GriddedTerrain.index_of`."""
        fi = (p[:, 1] - self.y0) / self.dy
        fj = (p[:, 0] - self.x0) / self.dx
        return fi, fj, np.full(len(p), 1e-7)

    def slope_at(self, points_w: Any) -> np.ndarray:
        """(N, 2) (dz/dx, dz/dy) of the bilinear patch of each point's cell (x, y) (exact).

        In the cell (i, j) the point lies in (:meth:`GriddedTerrain.cell_of`: at an edge, the
        cell to its north and east), at patch coordinates u = (x - x[j]) / dx,
        v = (y - y[i]) / dy: dz/dx = ((1-v) (z[i, j+1] - z[i, j]) + v (z[i+1, j+1] - z[i+1, j]))
        / dx, dz/dy = ((1-u) (z[i+1, j] - z[i, j]) + u (z[i+1, j+1] - z[i, j+1])) / dy, the
        derivatives of the surface :meth:`height_at` meets (:meth:`Terrain.slope_at`; NaN
        off the grid or in a cell with a void corner).
        """
        p = np.atleast_2d(np.asarray(points_w, dtype=float))
        fi, fj, _ = self.index_of(p)
        i, j, u, v, inside = self.cell_of(fi, fj)
        z = self.z
        z00, z01, z10, z11 = z[i, j], z[i, j + 1], z[i + 1, j], z[i + 1, j + 1]
        sx = ((1 - v) * (z01 - z00) + v * (z11 - z10)) / self.dx
        sy = ((1 - u) * (z10 - z00) + u * (z11 - z01)) / self.dy
        return np.where(inside[:, None], np.column_stack([sx, sy]), np.nan)

    def cell_bounds(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells' highest and lowest corner z [m] (NaN: a void corner)."""
        return self._top[ci, cj], self._bottom[ci, cj]

    def corners(self, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, ...]:
        """The cells' corners (x[j], y[i], z[i, j]) in W [m]."""
        out = []
        for di, dj in ((0, 0), (0, 1), (1, 0), (1, 1)):
            i, j = ci + di, cj + dj
            out.append(np.column_stack([self.x[j], self.y[i], self.z[i, j]]))
        return tuple(out)
