"""The ground under the flight, in W: a terrain, and where a ray first meets it.

A :class:`Terrain` is a surface in W (the local ENU frame at the flight's origin: x east,
y north, z up [m], :mod:`gimbalpin.earth.geodetic`). Every terrain answers the same questions:

* :meth:`Terrain.height_at` (x, y) -> z: the ground's height in W under horizontal points
  (NaN outside the terrain's area);
* :meth:`Terrain.intersect` (origin, direction, max_range) -> the first point where a ray
  meets the ground, or a :class:`~gimbalpin.errors.TerrainError` saying why it does not;
* :meth:`Terrain.intersect_many`: the same for N rays at once, vectorized, missing rays
  marked (a :class:`RayHits`) rather than raised, so that a footprint clips them;
* :meth:`Terrain.slope_at` (points on the ground) -> the slopes (dz/dx, dz/dy) of the ground
  there, exact (the derivative of the terrain's own surface, in closed form: never a finite
  difference), and :meth:`Terrain.height_and_slope` (x, y) -> both under horizontal points;
* :meth:`Terrain.height_direction`: where a ground point moves as the terrain's heights all
  rise (a datum or offset error of the heights: W's z, or an elevation model's vertical).

**Slopes at cell edges.** A gridded terrain's surface is continuous, but its gradient jumps
across the edges between cells (each cell is its own bilinear patch). The slope at a point is
always that of ONE cell's surface, the cell the point lies in: the one whose grid position is
the floor of the point's (fractional row, fractional column), clipped to the grid's last row and
column of cells. A point on an edge or a corner shared by cells so takes the cell to its north
and east (larger row and column), except on the grid's northern and eastern boundary; it is
that cell's one-sided gradient, the same whichever ray or query found the point (a function of
the point alone).

A ray is refused, with its reason (:data:`MISS_REASONS`, the error's ``reason`` field), when
it starts below the ground (``below_ground``), starts outside the model's area or leaves it
before meeting the ground (``outside_area``), passes above the terrain and never comes down to
it (``above_terrain``: it points at or above the horizon, or rises above the terrain's highest
point), meets nothing within the maximum range (``beyond_range``), or reaches a void of an
elevation model (``void``: no height there; never taken as sea level). A ray that starts on
the ground meets it at its start (range 0).

Two kinds: :class:`PlaneTerrain` here, the horizontal plane z = H of W (closed form), and the
gridded ones, :class:`gimbalpin.earth.grid.GridTerrain` (heights on a regular grid in W) and
:class:`gimbalpin.earth.dem.DemTerrain` (a digital elevation model over latitude and longitude,
SRTM or GeoTIFF), intersected exactly cell by cell (:mod:`gimbalpin.earth.ray`).

**The plane and the Earth's curvature.** W is the tangent plane at the origin: a level
surface (constant height above sea level or the ellipsoid) falls below it by about
d^2 / (2 R) at a horizontal distance d (R ~ 6371 km: 0.8 mm at 100 m, 7.8 cm at 1 km, 7.8 m
at 10 km). A :class:`PlaneTerrain` is the flat plane and ignores this; an elevation model,
converted node by node to W, includes it (far ground lies lower in W, as it should).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks.values import as_points, as_scalar
from ..errors import InvalidInputError, TerrainError
from .geodetic import DATUMS, GeodeticOrigin

__all__ = ["MISS_REASONS", "REASONS", "PlaneTerrain", "RayHits", "Terrain", "checked_rays"]

#: The outcome of a ray, by code: 0 is a hit, the others the reasons it misses (module
#: docstring; :class:`~gimbalpin.errors.TerrainError`'s ``reason``).
REASONS = ("hit", "below_ground", "outside_area", "above_terrain", "beyond_range", "void")
#: The reasons a ray misses the ground (:data:`REASONS` without ``"hit"``).
MISS_REASONS = REASONS[1:]
HIT, BELOW_GROUND, OUTSIDE_AREA, ABOVE_TERRAIN, BEYOND_RANGE, VOID = range(len(REASONS))


def _metres(x: float) -> str:
    return f"{x / 1000:.3f} km" if abs(x) >= 1000 else f"{x:.3f} m"


@dataclass(frozen=True, eq=False)
class RayHits:
    """Where N rays first meet a terrain (:meth:`Terrain.intersect_many`).

    Attributes:
        points: (N, 3) the first ground point of each ray in W [m]; NaN for a ray that misses.
        ranges: (N,) its distance from the ray's origin along the ray [m]; NaN for a miss.
        codes: (N,) int8, the outcome's index in :data:`REASONS` (0: a hit).
        at: (N,) what the message of a miss quotes: the ground's height z in W under the
            origin [m] (``below_ground``), the distance along the ray [m] where it leaves the
            area (0: it starts outside), where it rises above the terrain's top, the maximum
            range, or where it reaches the void; NaN for a hit.
        origins: (N, 3) the rays' origins in W [m]; directions: (N, 3) their unit directions.
        max_range: the maximum range [m] (inf: none).
        terrain: the terrain's description for messages (``"the plane z = 0 m"``).
    """

    points: np.ndarray
    ranges: np.ndarray
    codes: np.ndarray
    at: np.ndarray
    origins: np.ndarray
    directions: np.ndarray
    max_range: float
    terrain: str

    @property
    def hit(self) -> np.ndarray:
        """(N,) bool: True where the ray meets the ground."""
        return self.codes == HIT

    def reason(self, i: int) -> str:
        """The outcome of ray ``i``: ``"hit"`` or a name of :data:`MISS_REASONS`."""
        return REASONS[int(self.codes[i])]

    def error(self, i: int, *, indexed: bool = True) -> TerrainError | None:
        """The :class:`~gimbalpin.errors.TerrainError` of ray ``i``, None for a hit.

        Its index is ``i`` (``indexed``) or None (one ray's error).
        """
        code = int(self.codes[i])
        if code == HIT:
            return None
        at, t = float(self.at[i]), self.terrain
        if code == BELOW_GROUND:
            detail = (f"starts below the ground of {t}: at z = {self.origins[i, 2]:.3f} m in W "
                      f"over ground at z = {at:.3f} m")
        elif code == OUTSIDE_AREA:
            detail = (f"starts outside the area of {t}" if at == 0.0 else
                      f"leaves the area of {t} {_metres(at)} from its start, before meeting "
                      "the ground")
        elif code == ABOVE_TERRAIN:
            detail = (f"passes above {t} and never comes down to it (it points at or above "
                      "the horizon, or rises above the terrain's highest point"
                      + (f" {_metres(at)} from its start)" if at > 0.0 else ")"))
        elif code == BEYOND_RANGE:
            detail = (f"meets no ground of {t} within the maximum range of {_metres(at)}; "
                      "give a larger maximum range if it should")
        else:
            detail = (f"reaches a void of {t} (a node without a height, never taken as sea "
                      f"level) {_metres(at)} from its start, before meeting the ground; give a "
                      "void-filled model (e.g. SRTM v3, SRTMGL1) or fill the voids")
        return TerrainError(REASONS[code], detail, index=i if indexed else None)

    def raise_first(self) -> None:
        """Raise the error of the first ray that misses (if any)."""
        missed = np.flatnonzero(self.codes != HIT)
        if missed.size:
            raise self.error(int(missed[0]))  # type: ignore[misc]


def checked_rays(origins_w: Any, directions_w: Any, max_range: Any
                 ) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """Rays as (N, 3) origins, (N, 3) unit directions (W) and a maximum range.

    One origin (3,) goes with N directions (a camera's rays); one direction with N origins.

    Returns:
        (origins, unit directions, max_range [m], True if one ray was given).

    Raises:
        InvalidInputError: naming ``ray.origin``, ``ray.direction`` (not finite, zero, shapes
            that do not match) or ``max_range`` (not > 0; inf is allowed).
    """
    o, one_o = as_points(origins_w, "ray.origin")
    d, one_d = as_points(directions_w, "ray.direction")
    if len(o) != len(d):
        if one_o:
            o = np.broadcast_to(o, d.shape)
        elif one_d:
            d = np.broadcast_to(d, o.shape)
        else:
            raise InvalidInputError("ray.direction", f"{len(o)} directions, one per origin (or "
                                    "one for every origin)", f"{len(d)}")
    norm = np.sqrt(np.einsum("ij,ij->i", d, d))
    bad = np.flatnonzero(~(norm > 0.0) | ~np.isfinite(norm))
    if bad.size:
        raise InvalidInputError("ray.direction", "a non-zero direction", "(0, 0, 0)",
                                index=None if one_d else int(bad[0]))
    try:
        r = float(max_range)
    except (TypeError, ValueError):
        raise InvalidInputError("max_range", "a positive distance [m] (inf: none)",
                                repr(max_range)) from None
    if not r > 0.0:
        raise InvalidInputError("max_range", "a positive distance [m] (inf: none)", repr(r))
    return (np.ascontiguousarray(o, dtype=float), np.ascontiguousarray(d / norm[:, None]), r,
            one_o and one_d)


class Terrain(ABC):
    """The ground, a surface in W (module docstring).

    Subclasses implement :meth:`height_at`, :meth:`slope_at`, :meth:`describe` and
    :meth:`_first_hits`.
    """

    @abstractmethod
    def height_at(self, x: Any, y: Any) -> np.ndarray:
        """The ground's height z [m] in W under horizontal points (x, y) [m] of W.

        Args:
            x: east [m] in W, a number or an array.
            y: north [m] in W, of x's shape (or one that broadcasts with it).

        Returns:
            z [m] in W, of their shape (a 0-d array for numbers); NaN outside the terrain's
            area (and over a void).
        """

    @abstractmethod
    def slope_at(self, points_w: Any) -> np.ndarray:
        """(N, 2) the ground's slopes (dz/dx, dz/dy) [m/m] at points (N, 3) (or (3,)) of W on it.

        Exact: the gradient of the terrain's surface z(x, y) in W at each point, in closed form
        (module docstring: the cell at an edge). NaN outside the terrain's area or in a cell
        with a void corner.

        Args:
            points_w: (N, 3) points of W [m] on the ground (e.g. :meth:`intersect`'s); a
                gridded terrain in W uses their (x, y), an elevation model their latitude and
                longitude.
        """

    def height_direction(self, points_w: Any) -> np.ndarray:
        """(N, 3) d(point) / d(height) in W [m/m] of ground points (N, 3) (or (3,)) of W.

        Where a ground point moves as the terrain's heights all rise by 1 m (a datum or an
        offset error of its heights): W's z here (a plane, a grid of heights z in W); an
        elevation model's heights rise along the ellipsoid's normal.
        """
        p = np.atleast_2d(np.asarray(points_w, dtype=float))
        return np.tile([0.0, 0.0, 1.0], (len(p), 1))

    def height_and_slope(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """(z, slopes): the ground's height z [m] in W under (x, y) [m] and its slopes there.

        Args:
            x: east [m] in W, a number or an array.
            y: north [m] in W, of x's shape (or one that broadcasts with it).

        Returns:
            z of their shape S (:meth:`height_at`) and the slopes (dz/dx, dz/dy) [m/m],
            S + (2,) (:meth:`slope_at` of the ground point (x, y, z)); NaN outside the area.
        """
        z = self.height_at(x, y)
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        p = np.column_stack([xb.ravel(), yb.ravel(), z.ravel()])
        out = np.full((len(p), 2), np.nan)
        ok = np.isfinite(p).all(axis=1)
        if ok.any():
            out[ok] = self.slope_at(p[ok])
        return z, out.reshape(z.shape + (2,))

    @abstractmethod
    def describe(self) -> str:
        """The terrain for messages (``"the plane z = 0 m"``)."""

    @abstractmethod
    def _first_hits(self, o: np.ndarray, d: np.ndarray, max_range: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ranges (N,), codes (N,) int8, at (N,)) of rays (N, 3) o, unit d in W (RayHits)."""

    def intersect_many(self, origins_w: Any, directions_w: Any, max_range: float = math.inf
                       ) -> RayHits:
        """Where each of N rays first meets the ground, vectorized; misses are marked.

        Args:
            origins_w: (N, 3) the rays' origins in W [m], or one (3,) for every ray.
            directions_w: (N, 3) their directions in W (any length but zero), or one (3,).
            max_range: the farthest ground point accepted along a ray [m] (inf: none).

        Returns:
            A :class:`RayHits` (points in W; the reasons of the misses).

        Raises:
            InvalidInputError: malformed rays (:func:`checked_rays`).
        """
        o, d, r, _ = checked_rays(origins_w, directions_w, max_range)
        return self._hits(o, d, r)

    def _hits(self, o: np.ndarray, d: np.ndarray, r: float) -> RayHits:
        t, codes, at = self._first_hits(o, d, r)
        hit = codes == HIT
        t = np.where(hit, t, np.nan)
        return RayHits(points=o + t[:, None] * d, ranges=t, codes=codes.astype(np.int8),
                       at=np.where(hit, np.nan, at), origins=o, directions=d, max_range=r,
                       terrain=self.describe())

    def intersect(self, origin_w: Any, direction_w: Any, max_range: float = math.inf
                  ) -> np.ndarray:
        """The first point (3,) in W [m] where one ray meets the ground.

        Args:
            origin_w: (3,) the ray's origin in W [m].
            direction_w: (3,) its direction in W (any length but zero).
            max_range: the farthest ground point accepted along the ray [m] (inf: none).

        Raises:
            TerrainError: the ray does not meet the ground (its ``reason``: module docstring).
            InvalidInputError: a malformed ray.
        """
        o, d, r, _ = checked_rays(origin_w, direction_w, max_range)
        if len(o) != 1:
            raise InvalidInputError("ray", "one ray: a (3,) origin and a (3,) direction "
                                    "(intersect_many takes many)", f"{len(o)} rays")
        hits = self._hits(o, d, r)
        err = hits.error(0, indexed=False)
        if err is not None:
            raise err
        return hits.points[0]


class PlaneTerrain(Terrain):
    """The horizontal plane z = ``z`` of W [m] (a flat ground; module docstring on curvature).

    Args:
        z: the plane's height in W [m] (above the origin).
    """

    def __init__(self, z: float = 0.0) -> None:
        self.z = as_scalar(z, "ground.z")

    @classmethod
    def at_height(cls, height: float, origin: Any, datum: str | None = None) -> PlaneTerrain:
        """The plane at a height above sea level or the ellipsoid: z = height - origin's height.

        Args:
            height: the ground's height [m] in ``datum``.
            origin: W's origin (a :class:`~gimbalpin.earth.geodetic.GeodeticOrigin`, or
                (lat, lon, height) in ``datum``).
            datum: ``"AMSL"`` or ``"ellipsoid"``; None: the origin's. It must be the origin's
                (gimbalpin has no geoid model to convert one to the other).

        Raises:
            InvalidInputError: naming ``ground.height`` or ``ground.datum``.
        """
        o = GeodeticOrigin.of(origin, datum or "AMSL")
        datum = o.datum if datum is None else datum
        if datum not in DATUMS:
            raise InvalidInputError("ground.datum", "AMSL or ellipsoid", repr(datum))
        if datum != o.datum:
            raise InvalidInputError("ground.datum", f"the origin's datum ({o.datum}): gimbalpin "
                                    "has no geoid model to convert heights between AMSL and "
                                    "the ellipsoid", datum)
        return cls(as_scalar(height, "ground.height") - o.height)

    def describe(self) -> str:
        """``"the plane z = H m"``."""
        return f"the plane z = {self.z:g} m"

    def height_at(self, x: Any, y: Any) -> np.ndarray:
        """The plane's z [m] in W everywhere (:meth:`Terrain.height_at`)."""
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        return np.full(shape, self.z)

    def slope_at(self, points_w: Any) -> np.ndarray:
        """(N, 2) zeros: the plane is level (:meth:`Terrain.slope_at`)."""
        return np.zeros((len(np.atleast_2d(np.asarray(points_w, dtype=float))), 2))

    def _first_hits(self, o: np.ndarray, d: np.ndarray, max_range: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        above = o[:, 2] - self.z  # >= 0 over the plane
        dz = d[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(above == 0.0, 0.0, above / -dz)
        codes = np.full(len(o), HIT, dtype=np.int8)
        at = np.full(len(o), np.nan)
        codes[~(t <= max_range)] = BEYOND_RANGE
        at[codes == BEYOND_RANGE] = max_range
        up = (above > 0.0) & ~(dz < 0.0)
        codes[up], at[up] = ABOVE_TERRAIN, 0.0
        below = above < 0.0
        codes[below], at[below] = BELOW_GROUND, self.z
        return t, codes, at
