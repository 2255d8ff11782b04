"""The ground point a pixel sees, with its first-order covariance and ground ellipse.

The located point (:func:`gimbalpin.sensor.locate.locate`: the pixel's ray through the lens
met with the plane z = H, or with a terrain) depends on the pixel, the camera, the camera's
pose and H (the terrain's heights). Its derivatives, exactly:

* the ray: the pixel's ray d0 in O is the lens's inverse (Newton's method), an implicit
  function; on the chart d(s, t) = d0 + s e1 + t e2 (e1, e2 orthonormal, across d0) the
  residual F(s, t; inputs) = pixel_of(d(s, t)) - (u, v) vanishes at s = t = 0, so
  d(s, t) = -(dF/d(s, t))^-1 dF/d inputs (the implicit function theorem; both from jets of
  the lens's own formulas: :mod:`.image`);
* the camera's pose: :mod:`.chain`;
* the plane: s = (H - z_O) / d_W,z, p = p_O + s d_W, in jets;
* a terrain (a grid of heights, an elevation model: ``terrain=``): the point p(s) = p_O + s d_W
  is where g(s; inputs) = z(s) - h(x(s), y(s)) vanishes, h the terrain's surface; by the
  implicit function theorem ds = -(dg/d inputs) / (dg/ds), with h's exact slopes at the
  nominal hit p0 (:meth:`~gimbalpin.earth.terrain.Terrain.slope_at`, the cell the hit lies
  in; first order needs only h's linearization h0 + grad . (p_xy - p0_xy)), so
  dg/ds = d_W,z - grad . d_W,xy and g's jet is z - grad . (x, y) along the nominal range.
  The derivatives are those of the hit's own cell: an error that moves the hit across a cell
  edge meets another patch, where the slope jumps (first order holds within the cell).

**The ground's height with a terrain.** The ``ground_height`` block is then an offset of the
terrain's heights (a datum or offset error, e.g. an elevation model's vertical bias or its
geoid undulation taken wrong): every height rises by the same delta [m], each ground point
moving by delta along :meth:`~gimbalpin.earth.terrain.Terrain.height_direction` (W's z for a
grid of heights in W; the ellipsoid's normal for an elevation model, leaning from W's z by
about d / R), so the surface's height over a fixed (x, y) rises by delta (w_z - grad . w_xy)
and dg/d delta = -(w_z - grad . w_xy), w that direction.

The covariance is that of (east, north, up) in W; the ground ellipse is its horizontal block
(:mod:`.ellipse`); with a geodetic origin, latitude and longitude's covariance follows from
:func:`gimbalpin.earth.geodetic.geodetic_jacobian`. The error grows as 1 / sin of the ray's
grazing angle; near grazing first order breaks down (:mod:`.monte_carlo` says where).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..earth.terrain import PlaneTerrain, Terrain
from ..errors import InvalidInputError
from ..sensor.locate import LocateResult, locate
from .chain import Layout, camera_jets, layout_for
from .ellipse import GroundEllipse, ellipse_of
from .ground_velocity import VELOCITY_BLOCKS, ground_velocity_jet
from .image import camera_parameters, pixel_of
from .inputs import InputErrors, as_errors
from .jet import Jet, seed, value
from .propagate import Propagated, propagate

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["LOCATE_BLOCKS", "TRUSTED_GRAZING_SHARE", "GroundUncertainty", "locate_uncertainty",
           "terrain_range"]

#: First order is trusted where the grazing angle's 1-sigma error is below this share of it.
TRUSTED_GRAZING_SHARE = 0.08
#: The blocks a located point depends on.
LOCATE_BLOCKS = ("attitude", "position", "gimbal", "intrinsics", "distortion",
                 "ground_height", "pixel")


@dataclass(frozen=True, eq=False)
class GroundUncertainty:
    """A located point with its covariance.

    Attributes:
        located: the nominal :class:`~gimbalpin.sensor.locate.LocateResult`.
        point: :class:`~.propagate.Propagated` of (east, north, up) in W [m].
        ellipse: the horizontal error ellipse.
        geodetic: (3, 3) covariance of (latitude [deg], longitude [deg], height [m]), or None
            without an origin.
        grazing_std: the 1-sigma error of the ray's grazing angle [rad] (to first order:
            that of its sine over its cosine; 0 straight down the ground's normal).
        sin_grazing_std: the 1-sigma error of its sine.
        velocity: :class:`~.propagate.Propagated` of the target's velocity (east, north, up)
            in W [m/s] from the pixel's rate (:mod:`.ground_velocity`), or None without one.
    """

    located: LocateResult
    point: Propagated
    ellipse: GroundEllipse
    geodetic: np.ndarray | None = None
    grazing_std: float = 0.0
    velocity: Propagated | None = None

    sin_grazing_std: float = 0.0

    @property
    def first_order_trusted(self) -> bool:
        """The grazing angle's 1-sigma error below :data:`TRUSTED_GRAZING_SHARE` of the angle.

        The ground point's range goes as 1 / sin(grazing angle): first order is its tangent,
        good while the angle's error is a small part of the angle (under 8 %: the range then
        changes by under about 8 % across 1 sigma, and its distribution stays near Gaussian;
        the Monte Carlo agrees there, tested). Beyond, the ellipse is doubtful: the CLI says so
        and a Monte Carlo tells. The angle's error is its sine's over its cosine (the sine is
        smooth where the angle is not: straight down the normal, its error of second order).
        """
        return self.grazing_std < TRUSTED_GRAZING_SHARE * self.located.grazing_angle

    def to_dict(self) -> dict[str, Any]:
        """The point's covariance and budget, the ellipse, the geodetic covariance."""
        out = {"point": self.point.to_dict(), "ellipse": self.ellipse.to_dict(),
               "units": "point: east, north, up in W [m] (covariance [m^2]); budget: each "
                        "input block's share of each variance; ellipse: the horizontal "
                        "1-sigma and 95 % semi-axes [m], the major axis's azimuth clockwise "
                        "from north [deg]; geodetic: latitude, longitude [deg], height [m]"}
        out["grazing_angle_std"] = self.grazing_std
        if self.velocity is not None:
            out["velocity"] = self.velocity.to_dict()
        out["first_order_trusted"] = self.first_order_trusted
        if self.geodetic is not None:
            g = self.geodetic
            out["geodetic"] = {"covariance": g.tolist(), "std_lat_deg": float(np.sqrt(g[0, 0])),
                               "std_lon_deg": float(np.sqrt(g[1, 1])),
                               "std_height_m": float(np.sqrt(g[2, 2]))}
        return out


def _across(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors across d, orthonormal."""
    u = d / np.linalg.norm(d)
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def ray_jet(camera: Intrinsics, layout: Any, uv: np.ndarray, d0: np.ndarray) -> Jet:
    """The pixel's ray in O as a jet of the pixel and the camera (module docstring)."""
    e1, e2 = _across(d0)
    F = pixel_of(camera_parameters(camera, layout), Jet(d0, np.zeros((3, layout.k)))) \
        - layout.seed("pixel", uv)
    st = seed(np.zeros(2), 0, 2)
    A = pixel_of(camera_parameters(camera), d0 + st[0] * e1 + st[1] * e2).der  # (2, 2)
    dst = -np.linalg.solve(A, F.der)
    return Jet(d0, np.outer(e1, dst[0]) + np.outer(e2, dst[1]))


def terrain_range(terrain: Terrain, located: LocateResult, p_o: Jet, d_w: Jet, layout: Layout
                  ) -> Jet:
    """s, p = p_O + s d_W the terrain's point (s [m] per unit of d_W), a jet of the inputs.

    The implicit function theorem on g(s) = z(s) - h(x(s), y(s)) at the nominal hit
    (module docstring): s = s0, ds = -(dg/d inputs) / (dg/ds).

    Args:
        terrain: the ground.
        located: the nominal located point (its point and exact slopes, in W).
        p_o: (3,) jet, the ray's origin in W [m].
        d_w: (3,) jet, the ray's direction in W (the pixel's d_O turned into W).
        layout: the inputs' columns.
    """
    p0 = located.point_w
    grad = np.asarray(located.slopes, dtype=float)
    up = terrain.height_direction(p0)[0]
    o0, d0 = value(p_o), value(d_w)
    s0 = float((p0 - o0) @ d0 / (d0 @ d0))
    q = p_o + s0 * d_w  # the point at the nominal range, moving with the inputs
    rise = layout.seed("ground_height", [0.0])[0] * float(up[2] - grad @ up[:2])
    g = q[2] - grad[0] * q[0] - grad[1] * q[1] - rise
    dg_ds = float(d0[2] - grad @ d0[:2])
    return Jet(s0, -g.der / dg_ds)


def locate_uncertainty(rig: Rig, state: State, pixel: Any, ground_height: float = 0.0,
                       errors: InputErrors | None = None, camera: Intrinsics | None = None,
                       *, terrain: Terrain | None = None, origin: Any = None,
                       pixel_rate: Any = None) -> GroundUncertainty:
    """The ground point a pixel sees with its first-order covariance (module docstring).

    Args:
        rig: the rig.
        state: its state.
        pixel: (u, v) [px].
        ground_height: H [m], the plane z = H in W (0 with a ``terrain``).
        errors: the inputs' covariances (blocks of :data:`LOCATE_BLOCKS`; others ignored;
            with a terrain, ``ground_height`` is an offset of its heights: module docstring).
        camera: the camera (default the rig's).
        terrain: the ground (a :class:`~gimbalpin.earth.terrain.PlaneTerrain`: the plane
            z = its height; a grid of heights or an elevation model: module docstring), or
            None: the plane z = H.
        origin: W's geodetic origin, for the latitude and longitude covariance; or None.
        pixel_rate: (du, dv) [px/s] of the target's image: its velocity on the plane and that
            velocity's covariance too (blocks of :data:`~.ground_velocity.VELOCITY_BLOCKS`
            as well); None: none.

    Raises:
        InvalidInputError, SingularityError, TerrainError: as
            :func:`~gimbalpin.sensor.locate.locate` (a ``ground_height`` with a terrain, a ray
            that misses the terrain).
    """
    errors = as_errors(errors)
    camera = rig.intrinsics if camera is None else camera
    located = locate(rig, state, pixel, pixel_rate, ground_height, camera, terrain=terrain)
    moving = located.velocity_w is not None
    if moving and not (terrain is None or isinstance(terrain, PlaneTerrain)):
        raise InvalidInputError("pixel_rate", "no pixel rate for the uncertainty on a terrain "
                                "(the velocity's is propagated on a plane only)", "given")
    H = located.ground_height
    layout = layout_for(rig, camera, LOCATE_BLOCKS + (VELOCITY_BLOCKS if moving else ()),
                        errors)
    ray = ray_jet(camera, layout, located.pixel, located.ray_o)
    cam = camera_jets(rig, state, layout)
    d_w = cam.R_wo @ ray
    plane = terrain is None or isinstance(terrain, PlaneTerrain)
    if plane:
        h = layout.seed("ground_height", [H])
        s = (h[0] - cam.p_o_w[2]) / d_w[2]
    else:
        s = terrain_range(terrain, located, cam.p_o_w, d_w, layout)
    p = cam.p_o_w + s * d_w
    der, p_val = p.der.copy(), p.val.copy()
    if plane:  # on the plane z = H exactly (locate's own rule), not to rounding
        der[2], p_val[2] = h.der[0], H
    point = propagate(("east", "north", "up"), ("m", "m", "m"), p_val, der, layout, errors)
    ell = ellipse_of(point.value[:2], point.covariance[:2, :2])
    geo = None
    if origin is not None:
        from ..earth.geodetic import geodetic_jacobian

        G = geodetic_jacobian(point.value, origin)
        geo = G @ point.covariance @ G.T
    sin_g = np.abs(np.sum(d_w * located.normal_w)) / np.sqrt(np.sum(d_w * d_w))
    sin_std = float(propagate(("sin_grazing",), ("1",), [float(sin_g.val)], [sin_g.der],
                              layout, errors).std[0])
    cos_g = math.cos(located.grazing_angle)
    grazing_std = sin_std / cos_g if cos_g > 1e-9 else 0.0
    velocity = None
    if moving:
        v = ground_velocity_jet(camera, layout, cam, Jet(p_val, der), located.velocity_w,
                                located.pixel_rate)
        velocity = propagate(("east", "north", "up"), ("m/s",) * 3, v.val, v.der, layout,
                             errors)
    return GroundUncertainty(located, point, ell, geo, grazing_std, velocity, sin_std)
