"""From the optical frame to the image: pinhole projection, image velocity, interaction matrix.

Everything here is in the ROS optical frame O of the camera (z forward along the optical axis,
x right, y down; README "Frames and conventions"). For a point P = (X, Y, Z) in O moving with
Pdot (its velocity relative to the camera, in O; :func:`gimbalpin.point_velocity` with
``frame="optical"``):

* normalized image coordinates x = X / Z, y = Y / Z, and their rates
  xdot = (Xdot - x Zdot) / Z, ydot = (Ydot - y Zdot) / Z;
* pixels u = fx x + cx, v = fy y + cy [px], and udot = fx xdot, vdot = fy ydot [px/s];
* the depth Z [m] and its rate Zdot [m/s];
* the interaction matrix (image Jacobian) of the point, 2x6, for the camera twist
  V = [v; omega] of O expressed in O (``pin.LOCAL`` of the optical frame, linear part first):
  for a static point, Pdot = -v - omega x P, hence [xdot, ydot] = L V with::

      L = [[-1/Z,    0, x/Z,    x y, -(1 + x^2),  y],
           [   0, -1/Z, y/Z, 1 + y^2,      -x y, -x]]

  A point moving with world velocity v_i adds (1/Z) [[1, 0, -x], [0, 1, -y]] R_WO^T v_i.

Flags: ``behind`` when Z <= 0 (the pinhole image is then meaningless: its coordinates are NaN);
``outside`` when the pixel is off the width x height image (or behind).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..model.camera import DEFAULT_INTRINSICS, Intrinsics

__all__ = [
    "DEFAULT_INTRINSICS",
    "ImageMotion",
    "Intrinsics",
    "image_from_optical",
    "image_motion",
    "interaction_matrix",
    "project",
]


def checked_points(value: Any, field: str) -> tuple[np.ndarray, bool]:
    """((N, 3) float points, whether one (3,) point was given); refused unless finite."""
    arr = np.asarray(value, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, "finite (3,) or (N, 3) values", f"shape {np.shape(value)}")
    return arr, single


def project(intrinsics: Intrinsics, p_o: Any) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (u, v) [px] and normalized coordinates (x, y) of points in O, each (N, 2) or (2,).

    Points with Z <= 0 (behind the camera) give NaN.
    """
    P, single = checked_points(p_o, "point in O")
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = P[:, :2] / P[:, 2:3]
    xy[P[:, 2] <= 0] = np.nan
    uv = np.column_stack([intrinsics.fx * xy[:, 0] + intrinsics.cx,
                          intrinsics.fy * xy[:, 1] + intrinsics.cy])
    return (uv[0], xy[0]) if single else (uv, xy)


def interaction_matrix(x: Any, y: Any, Z: Any) -> np.ndarray:
    """The 2x6 interaction matrix of image points (module docstring), shape (N, 2, 6) or (2, 6).

    Args:
        x: normalized image coordinate X / Z, a scalar or (N,).
        y: normalized image coordinate Y / Z, like ``x``.
        Z: depth [m] (> 0), like ``x``.

    Returns:
        L with [xdot, ydot] = L [v; omega], the camera twist of O in O, [m/s; rad/s].
    """
    x, y, Z = (np.asarray(a, dtype=float) for a in (x, y, Z))
    scalar = x.ndim == 0
    x, y, Z = np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(Z)
    inv = 1.0 / Z
    zero = np.zeros_like(x)
    L = np.stack([
        np.stack([-inv, zero, x * inv, x * y, -(1.0 + x * x), y], axis=-1),
        np.stack([zero, -inv, y * inv, 1.0 + y * y, -x * y, -x], axis=-1),
    ], axis=-2)
    return L[0] if scalar else L


@dataclass(frozen=True, eq=False)
class ImageMotion:
    """Where points are in the image and how fast they move there (arrays over N points).

    Attributes:
        uv: (N, 2) pixel coordinates [px]; uv_dot: (N, 2) pixel velocity [px/s].
        xy: (N, 2) normalized image coordinates; xy_dot: (N, 2) their rates [1/s].
        depth: (N,) Z in O [m]; depth_rate: (N,) Zdot [m/s].
        interaction: (N, 2, 6) interaction matrices (for [v; omega] of O in O).
        behind: (N,) bool, Z <= 0; outside: (N,) bool, off the image or behind.
    """

    uv: np.ndarray
    uv_dot: np.ndarray
    xy: np.ndarray
    xy_dot: np.ndarray
    depth: np.ndarray
    depth_rate: np.ndarray
    interaction: np.ndarray
    behind: np.ndarray
    outside: np.ndarray


def image_motion(motion: Any, p_i_w: Any, v_i_w: Any = None,
                 intrinsics: Intrinsics | None = None) -> ImageMotion:
    """Image position and velocity of world points for a camera motion.

    Args:
        motion: a :class:`~gimbalpin.kinematics.CameraMotion` (or anything with
            ``frame("optical")``).
        p_i_w: (3,) or (N, 3) points in W [m].
        v_i_w: their velocity in W [m/s] ((3,) or (N, 3)), None for static points.
        intrinsics: the camera (default: the motion's, i.e. the rig's ``[camera]``, else
            :data:`DEFAULT_INTRINSICS`).

    Returns:
        An :class:`ImageMotion` with a leading axis N (N = 1 for one point).
    """
    from .points import point_position, point_velocity

    P = np.atleast_2d(point_position(motion, p_i_w, "optical"))
    Pd = np.atleast_2d(point_velocity(motion, p_i_w, v_i_w, "optical"))
    if intrinsics is None:
        intrinsics = getattr(motion, "intrinsics", None)
    return image_from_optical(P, Pd, intrinsics)


def image_from_optical(P: np.ndarray, Pd: np.ndarray,
                       intrinsics: Intrinsics | None = None) -> ImageMotion:
    """Image motion of points given in O: positions P (N, 3) [m] and velocities Pd (N, 3) [m/s].

    The velocities are relative to the camera, expressed in O (module docstring).
    """
    k = DEFAULT_INTRINSICS if intrinsics is None else intrinsics
    P, Pd = np.atleast_2d(P), np.atleast_2d(Pd)
    Z, Zd = P[:, 2], Pd[:, 2]
    behind = Z <= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = P[:, :2] / Z[:, None]
        xy_dot = (Pd[:, :2] - xy * Zd[:, None]) / Z[:, None]
        L = interaction_matrix(xy[:, 0], xy[:, 1], Z)
    for arr in (xy, xy_dot):
        arr[behind] = np.nan
    L[behind] = np.nan
    f = np.array([k.fx, k.fy])
    uv = xy * f + np.array([k.cx, k.cy])
    uv_dot = xy_dot * f
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
    return ImageMotion(uv=uv, uv_dot=uv_dot, xy=xy, xy_dot=xy_dot, depth=Z, depth_rate=Zd,
                       interaction=L, behind=behind, outside=behind | ~inside)
