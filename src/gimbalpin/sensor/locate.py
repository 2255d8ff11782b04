"""Locate: the world point a pixel sees on a ground plane, and its velocity from the pixel's rate.

For a pixel (u, v) [px] the ray leaves the optical frame's origin O along d_O, in O: through
the rig's lens, the pixel undistorted (:func:`.rays.pixel_ray`: the lens's
:func:`~gimbalpin.motion.lens.undistort`, Newton's method on the exact distortion Jacobian, to
within 1e-12 of the exact inverse in normalized coordinates, so the located point re-projects
onto the pixel within 1e-9 px), written
d_O = (x, y, 1) for the pinhole family (x, y the undistorted normalized coordinates; an ideal
pinhole's d_O = ((u - cx) / fx, (v - cy) / fy, 1), in closed form), and the unit ray for the
fisheye (``equidistant``), whose rays may point past 90 deg from the optical axis (z < 0). In
W the ray is d_W = R_WO d_O. It meets the plane z = H (W, z up) at s = (H - z_O) / d_W,z, in
front of the camera (along +d_W) when s > 0: the point W_p = W_p_O + s d_W, at ``range`` =
s |d_O| [m] from O.

With a pixel rate (du, dv) [px/s], the target's velocity in the plane, W_v = (vx, vy, 0), is the
one whose image moves so: the image velocity of a world point is affine in its world velocity
(the existing projection through the lens, :func:`gimbalpin.motion.optics.image_motion`,
whose pixel velocity is the lens's exact Jacobian times the point's velocity in O, evaluated
for the point at rest and moving with e_x and with e_y gives the offset and the 2x2 matrix),
so two linear equations give vx, vy. Their determinant vanishes as the ray grazes the plane
(a motion along the ray's ground track barely moves the image); rays within
:data:`MIN_GRAZING_ANGLE` = 1 deg of the plane are refused
(:class:`~gimbalpin.errors.SingularityError`; the position's own error grows as 1 / sin of
that angle too).

Errors (:class:`~gimbalpin.errors.InvalidInputError`, one line naming the pixel): a pixel off
the width x height image (pixel centres at integers: -0.5 <= u < width - 0.5, likewise v), one
the lens does not invert (beyond its valid radius, where the distortion folds back:
:attr:`~gimbalpin.model.camera.Intrinsics.rmax`), or one whose ray does not meet the plane in
front of the camera.

**On a terrain** (``terrain=``, a :class:`~gimbalpin.earth.terrain.Terrain` of W: an elevation
model, a grid of heights; a :class:`~gimbalpin.earth.terrain.PlaneTerrain` is the plane above,
in closed form), the point is the first where the ray meets the ground,
:meth:`~gimbalpin.earth.terrain.Terrain.intersect` (exact on the terrain's surface; a ray that
misses it, within ``max_range``, is refused with its reason: a
:class:`~gimbalpin.errors.TerrainError`). The ground's local plane at the point is the
terrain's tangent plane there: its slopes (dz/dx, dz/dy) exact,
:meth:`~gimbalpin.earth.terrain.Terrain.slope_at` of the point the intersection found (the
derivatives of the terrain's own surface in closed form: a grid's bilinear patch, an elevation
model's chained through latitude and longitude to W; on an edge between cells, where the
gradient jumps, the cell the point lies in by the rule of :mod:`gimbalpin.earth.terrain`: so
the slope is always one cell's, the one holding the hit), its normal
n = (-dz/dx, -dz/dy, 1) / |.|. The target's velocity is
tangent to it, W_v = vx (1, 0, dz/dx) + vy (0, 1, dz/dy) (its horizontal part (vx, vy), its
vertical part following the slope), solved for as on the plane with e_x, e_y replaced by those
two tangents (on level ground: the plane's equations exactly); the grazing angle, and its
:data:`MIN_GRAZING_ANGLE` refusal, are the ray's against that local plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.values import as_scalar, as_vector
from ..earth.terrain import PlaneTerrain, Terrain
from ..errors import InvalidInputError, SingularityError, TerrainError
from ..model.camera import Intrinsics
from ..motion.kinematics import CameraMotion, camera_motion
from ..motion.optics import image_motion
from .rays import checked_pixel, pixel_ray

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["MIN_GRAZING_ANGLE", "LocateResult", "locate", "terrain_slopes"]

#: Smallest accepted angle between the pixel's ray and the ground plane [rad] (1 deg).
MIN_GRAZING_ANGLE = math.radians(1.0)


@dataclass(frozen=True, eq=False)
class LocateResult:
    """What a pixel sees on the ground plane (module docstring).

    Attributes:
        point_w: (3,) the world point W_p [m] (z = ground_height).
        velocity_w: (3,) its velocity in W [m/s] (z component 0), None without a pixel rate.
        range: its distance from O [m].
        ray_w: (3,) the ray's unit direction in W; ray_o: (3,) d_O in O: (x, y, 1), the
            undistorted normalized coordinates (pinhole family), or the unit ray (fisheye).
        grazing_angle: the angle between the ray and the plane [rad].
        pixel: (2,) (u, v) [px]; pixel_rate: (2,) (du, dv) [px/s] or None.
        ground_height: H [m] (on a terrain: the point's z in W); intrinsics: the camera
            used; motion: the reference path's
            :class:`~gimbalpin.motion.kinematics.CameraMotion` of the state.
        normal_w: (3,) the ground's unit normal in W at the point ((0, 0, 1) on the plane).
        slopes: (2,) the ground's slopes (dz/dx, dz/dy) [m/m] in W at the point, exact
            (module docstring; (0, 0) on the plane).
        terrain: the ground, for messages (``"the plane z = 0 m"``, an elevation model's
            description).
    """

    point_w: np.ndarray
    velocity_w: np.ndarray | None
    range: float
    ray_w: np.ndarray
    ray_o: np.ndarray
    grazing_angle: float
    pixel: np.ndarray
    pixel_rate: np.ndarray | None
    ground_height: float
    intrinsics: Intrinsics
    motion: CameraMotion
    normal_w: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    terrain: str = ""
    slopes: np.ndarray = field(default_factory=lambda: np.zeros(2))


def locate(rig: Rig, state: State, pixel: Any, pixel_rate: Any = None,
           ground_height: float = 0.0, intrinsics: Intrinsics | None = None, *,
           terrain: Terrain | None = None, max_range: float = math.inf) -> LocateResult:
    """The point on the ground (the plane z = ``ground_height``, or ``terrain``) ``pixel`` sees.

    Args:
        rig: the rig.
        state: the rig's state (body pose and velocity, gimbal angles and rates; the camera's
            motion comes from the reference path, :func:`gimbalpin.camera_motion`).
        pixel: (u, v) [px], on the image (-0.5 <= u < width - 0.5, -0.5 <= v < height - 0.5:
            integers are pixel centres) and within the lens's valid radius.
        pixel_rate: (du, dv) [px/s] of the target's image, or None (no velocity).
        ground_height: H [m], the plane z = H in W (z up); 0 with a ``terrain``.
        intrinsics: the camera (default: the rig's, ``rig.intrinsics``).
        terrain: the ground in W (module docstring), or None: the plane z = ``ground_height``.
        max_range: the farthest ground point accepted along the ray [m] (inf: none).

    Returns:
        A :class:`LocateResult` (point and velocity in W).

    Raises:
        InvalidInputError: a pixel off the image, one the lens does not invert (beyond its
            valid radius), or a ray that does not meet the plane in front of the camera; a
            ``ground_height`` given with a ``terrain``.
        TerrainError: the ray does not meet the ``terrain`` (its ``reason``), or meets the
            plane beyond ``max_range``.
        SingularityError: the ray within :data:`MIN_GRAZING_ANGLE` of the (local) plane.
    """
    k = rig.intrinsics if intrinsics is None else intrinsics
    uv = checked_pixel(k, pixel)
    H = as_scalar(ground_height, "ground_height")
    if terrain is not None:
        if not isinstance(terrain, Terrain):
            raise InvalidInputError("terrain", "a gimbalpin.earth.terrain.Terrain (PlaneTerrain, "
                                    "GridTerrain, DemTerrain)", type(terrain).__name__)
        if H != 0.0:
            raise InvalidInputError("ground_height", "0 with a terrain (the terrain is the "
                                    "ground)", repr(H))
        if isinstance(terrain, PlaneTerrain):
            H = terrain.z
    rate = None if pixel_rate is None else as_vector(pixel_rate, "pixel_rate", 2)
    d_o = pixel_ray(k, uv)
    m = camera_motion(rig, state)
    if terrain is not None and not isinstance(terrain, PlaneTerrain):
        return _on_terrain(terrain, state, m, k, uv, d_o, rate, max_range)
    d_w = m.optical.R_wf @ d_o
    p_o = m.optical.p_f_w
    s = (H - p_o[2]) / d_w[2] if d_w[2] != 0.0 else math.nan
    if not s > 0.0:
        where = "above" if p_o[2] > H else "below" if p_o[2] < H else "on"
        raise InvalidInputError(
            "pixel", f"a pixel whose ray meets the ground plane z = {H:g} m in front of the "
            "camera", f"({uv[0]:g}, {uv[1]:g}), whose ray points "
            f"{'level' if d_w[2] == 0.0 else 'up' if d_w[2] > 0 else 'down'} from a camera "
            f"{where} the plane (z_O = {p_o[2]:.6g} m)")
    norm = float(np.linalg.norm(d_w))
    grazing = math.asin(min(1.0, abs(float(d_w[2])) / norm))
    if grazing < MIN_GRAZING_ANGLE:
        raise SingularityError(
            "the ground point of this pixel", grazing, MIN_GRAZING_ANGLE,
            f"its ray grazes the plane z = {H:g} m (at {math.degrees(grazing):.3g} deg, below "
            f"{math.degrees(MIN_GRAZING_ANGLE):g} deg): its point and velocity are "
            "ill-conditioned; use a pixel lower in the image")
    point = p_o + s * d_w
    point[2] = H
    rng = float(s * np.linalg.norm(d_o))
    if terrain is not None and not rng <= max_range:
        raise TerrainError("beyond_range", f"meets no ground of {terrain.describe()} within the "
                           f"maximum range of {max_range:.3f} m; give a larger maximum range if "
                           "it should")
    velocity = None
    if rate is not None:
        ups = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        vxy = _velocity(m, k, point, ups, state, rate)
        velocity = np.array([vxy[0], vxy[1], 0.0])
    return LocateResult(point_w=point, velocity_w=velocity, range=rng,
                        ray_w=d_w / norm, ray_o=d_o, grazing_angle=grazing, pixel=uv,
                        pixel_rate=rate, ground_height=H, intrinsics=k, motion=m,
                        terrain=f"the plane z = {H:g} m")


def _velocity(m: CameraMotion, k: Intrinsics, point: np.ndarray, ups: np.ndarray,
              state: State, rate: np.ndarray) -> np.ndarray:
    """(a, b): the point moving at W_v = a ups[1] + b ups[2] has its image move at ``rate``.

    ``ups`` (3, 3): 0 and the two tangents of the ground at ``point`` (module docstring).
    """
    im = image_motion(m, np.tile(point, (3, 1)), ups, k)
    with np.errstate(all="ignore"):
        A = (im.uv_dot[1:] - im.uv_dot[0]).T  # d(uv_dot) / d(vx, vy), (2, 2)
        try:
            vxy = np.linalg.solve(A, rate - im.uv_dot[0])
        except np.linalg.LinAlgError:
            vxy = np.full(2, np.nan)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(vxy))):
        raise _lost_to_rounding(state, rate)
    return vxy


def terrain_slopes(terrain: Terrain, points_w: np.ndarray) -> np.ndarray:
    """(N, 2) the ground's slopes (dz/dx, dz/dy) at points (N, 3) in W on ``terrain``.

    Exact: :meth:`~gimbalpin.earth.terrain.Terrain.slope_at` (the terrain's surface
    differentiated in closed form; at a cell edge, the cell the point lies in); 0 on a
    :class:`~gimbalpin.earth.terrain.PlaneTerrain`; NaN off the terrain or in a cell with a void
    corner.
    """
    return terrain.slope_at(np.atleast_2d(np.asarray(points_w, dtype=float)))


def _on_terrain(terrain: Terrain, state: State, m: CameraMotion, k: Intrinsics, uv: np.ndarray,
                d_o: np.ndarray, rate: np.ndarray | None, max_range: float) -> LocateResult:
    """:func:`locate` on a terrain other than the plane (module docstring)."""
    d_w = m.optical.R_wf @ d_o
    p_o = m.optical.p_f_w
    point = terrain.intersect(p_o, d_w, max_range)
    slopes = terrain_slopes(terrain, point)[0]
    if not np.all(np.isfinite(slopes)):
        raise TerrainError("outside_area", f"meets {terrain.describe()} where its slope is "
                           "unknown (off its area, or beside a void)")
    n = np.array([-slopes[0], -slopes[1], 1.0])
    n /= np.linalg.norm(n)
    norm = float(np.linalg.norm(d_w))
    grazing = math.asin(min(1.0, abs(float(d_w @ n)) / norm))
    if grazing < MIN_GRAZING_ANGLE:
        raise SingularityError(
            "the ground point of this pixel", grazing, MIN_GRAZING_ANGLE,
            f"its ray grazes {terrain.describe()} (at {math.degrees(grazing):.3g} deg to the "
            f"ground's local plane, below {math.degrees(MIN_GRAZING_ANGLE):g} deg): its point "
            "and velocity are ill-conditioned")
    velocity = None
    if rate is not None:
        ups = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, slopes[0]], [0.0, 1.0, slopes[1]]])
        vxy = _velocity(m, k, point, ups, state, rate)
        velocity = vxy[0] * ups[1] + vxy[1] * ups[2]
    return LocateResult(point_w=point, velocity_w=velocity,
                        range=float(np.linalg.norm(point - p_o)), ray_w=d_w / norm, ray_o=d_o,
                        grazing_angle=grazing, pixel=uv, pixel_rate=rate,
                        ground_height=float(point[2]), intrinsics=k, motion=m, normal_w=n,
                        terrain=terrain.describe(), slopes=slopes)


def _lost_to_rounding(state: State, rate: np.ndarray) -> InvalidInputError:
    """The velocity cannot be solved for: the state's motion swamps the pixel's in rounding."""
    from ..checks.results import largest_input

    fields = {"body.position": state.p_b_w, "body.linear_velocity": state.v_b_w,
              "body.angular_velocity": state.omega_b_b, "gimbal.yaw_rate": state.gimbal_yaw_rate,
              "gimbal.pitch_rate": state.gimbal_pitch_rate, "pixel_rate": rate}
    field, value = largest_input(fields) or ("pixel_rate", rate)
    return InvalidInputError(field, "values small enough that the point's velocity in the plane "
                             "can be solved for (at this magnitude the pixel's own rate is lost "
                             "to rounding in the image velocity, or overflows)",
                             repr(np.asarray(value).tolist()))
