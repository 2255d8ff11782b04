"""A lens model: points in the optical frame O <-> distorted pixels, exactly as OpenCV defines it.

Points are in the ROS optical frame O of the camera (z forward along the optical axis, x right,
y down; README "Frames and conventions"), [m]; pixels are (u, v) [px] from the top-left corner,
u to the right, v down. The models (``LensModel.name``), with the coefficients in OpenCV's
order (``LensModel.coefficients``):

* the pinhole family, OpenCV's ``projectPoints`` (calib3d module docs, "Detailed Description":
  https://docs.opencv.org/4.x/d9/d0c/group__calib3d.html; the same formulas in
  https://docs.opencv.org/2.4.12/modules/calib3d/doc/camera_calibration_and_3d_reconstruction.html)::

      x' = X / Z,  y' = Y / Z,  r^2 = x'^2 + y'^2
      x'' = x' (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
            + 2 p1 x' y' + p2 (r^2 + 2 x'^2)
      y'' = y' (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
            + p1 (r^2 + 2 y'^2) + 2 p2 x' y'

  ``pinhole``: no coefficients (x'' = x'); ``plumb_bob`` (ROS's name; radial-tangential):
  (k1, k2, p1, p2[, k3]), k3 = 0 when 4 are given, k4..k6 = 0; ``rational``
  (CALIB_RATIONAL_MODEL): (k1, k2, p1, p2, k3, k4, k5, k6). (OpenCV's thin-prism s1..s4 and
  tilt tau_x, tau_y terms are not modelled.)
* ``equidistant``, OpenCV's ``fisheye::projectPoints`` (calib3d fisheye module docs:
  https://docs.opencv.org/4.x/db/d58/group__calib3d__fisheye.html), coefficients
  (k1, k2, k3, k4)::

      a = X / Z,  b = Y / Z,  r^2 = a^2 + b^2,  theta = atan(r)
      theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
      x' = (theta_d / r) a,  y' = (theta_d / r) b

  gimbalpin takes theta = atan2(sqrt(X^2 + Y^2), Z), equal for Z > 0 and defined past 90 deg
  (x' = theta_d X / rho): a fisheye sees behind its image plane; OpenCV's a = X / Z does not
  (it mirrors such points), so OpenCV agrees only for Z > 0.

Then every model maps to pixels by the camera matrix K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]:
u = fx x_d + skew y_d + cx, v = fy y_d + cy, with (x_d, y_d) = (x'', y'') or (x', y').
``skew`` is K[0, 1] [px] for every model. OpenCV's fisheye writes it u = fx (x' + alpha y') + cx:
its ``alpha`` is skew / fx (``LensModel.alpha``; ``cv2.fisheye.projectPoints(..., alpha=)``,
which ignores K[0, 1]); OpenCV's ``projectPoints`` and ``undistortPoints`` ignore K[0, 1] (they
read fx, fy, cx, cy only), so they agree with a pinhole-family model of zero skew.

Validity: the radial map of each model rises from the image centre up to its valid radius
``rmax`` (computed once per model), past which it folds back (two directions, one pixel): a
point beyond it is flagged and has no pixel, and a pixel beyond it does not undistort.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from ..checks.costs import MAX_IMAGE_SIDE
from ..errors import InvalidInputError
from ..model.camera import Intrinsics
from . import lens_distortion as ld

__all__ = [
    "MODELS",
    "LensModel",
    "Projection",
    "jacobian",
    "pixel_velocity",
    "project",
    "undistort",
]

#: The model names and the numbers of coefficients each takes.
MODELS: dict[str, tuple[int, ...]] = {
    "pinhole": (0,), "plumb_bob": (4, 5), "rational": (8,), "equidistant": (4,),
}
_PINHOLE_FAMILY = ("pinhole", "plumb_bob", "rational")


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) < 60 else text[:60] + "..."


def _real(x: Any, field: str, expected: str) -> float:
    try:
        ok = (not isinstance(x, bool | np.bool_) and isinstance(x, numbers.Real)
              and math.isfinite(float(x)))
    except OverflowError:
        ok = False
    if not ok:
        raise InvalidInputError(field, expected, _short(x))
    return float(x)


@dataclass(frozen=True, kw_only=True)
class LensModel:
    """A camera's lens model (module docstring for the formulas), validated on construction.

    Attributes:
        name: one of :data:`MODELS` (``pinhole``, ``plumb_bob``, ``rational``,
            ``equidistant``).
        fx, fy: focal lengths [px] (> 0); cx, cy: principal point [px].
        skew: K[0, 1] [px] (0 by default): u = fx x_d + skew y_d + cx for every model.
        coefficients: the distortion coefficients in OpenCV's order (tuple of floats):
            () for pinhole; (k1, k2, p1, p2, k3) for plumb_bob (4 given: k3 = 0);
            (k1, k2, p1, p2, k3, k4, k5, k6) for rational; (k1, k2, k3, k4) for equidistant.
        width, height: the image [px] (positive ints, at most MAX_IMAGE_SIDE).

    Raises:
        InvalidInputError: naming the field (``camera.model``, ``camera.coefficients``,
            ``camera.fx``, ...) and what it must be.
    """

    name: str
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    coefficients: tuple[float, ...] = ()
    skew: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or self.name not in MODELS:
            raise InvalidInputError("camera.model", "one of " + ", ".join(MODELS) + " (Kalibr's "
                                    "radtan is plumb_bob; OpenCV's fisheye, Kalibr's "
                                    "equidistant)", _short(self.name))
        for field in ("fx", "fy", "cx", "cy", "skew"):
            object.__setattr__(self, field, _real(getattr(self, field), f"camera.{field}",
                                                  "a finite number [px]"))
        for field in ("fx", "fy"):
            if not getattr(self, field) > 0:
                raise InvalidInputError(f"camera.{field}", "a positive focal length [px]",
                                        repr(getattr(self, field)))
        for field in ("width", "height"):
            x = getattr(self, field)
            if (isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Integral) or x <= 0
                    or x > MAX_IMAGE_SIDE):
                raise InvalidInputError(f"camera.{field}", "a positive whole number of pixels, "
                                        f"at most {MAX_IMAGE_SIDE}", _short(x))
            object.__setattr__(self, field, int(x))
        counts = MODELS[self.name]
        c = () if self.coefficients is None else self.coefficients
        try:
            c = None if isinstance(c, str | bytes) else tuple(c)
        except TypeError:
            c = None
        if c is None:
            raise InvalidInputError("camera.coefficients", f"a list of {_counts(counts)} "
                                    f"numbers for the {self.name} model",
                                    _short(self.coefficients))
        if len(c) not in counts:
            raise InvalidInputError("camera.coefficients", f"{_counts(counts)} numbers for the "
                                    f"{self.name} model ({_ORDER[self.name]})",
                                    f"{len(c)}: {_short(c)}")
        c = tuple(_real(v, f"camera.coefficients[{i}]", "a finite number")
                  for i, v in enumerate(c))
        if self.name == "plumb_bob" and len(c) == 4:
            c = c + (0.0,)
        object.__setattr__(self, "coefficients", c)

    @classmethod
    def from_intrinsics(cls, intrinsics: Intrinsics) -> LensModel:
        """The ``pinhole`` model of gimbalpin's :class:`~gimbalpin.model.camera.Intrinsics`."""
        k = intrinsics
        return cls(name="pinhole", fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width,
                   height=k.height)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] [px]."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy],
                         [0.0, 0.0, 1.0]])

    @property
    def alpha(self) -> float:
        """OpenCV fisheye's skew coefficient, skew / fx (u = fx (x' + alpha y') + cx)."""
        return self.skew / self.fx

    @property
    def fisheye(self) -> bool:
        """True for the ``equidistant`` model (its validity is an angle: :attr:`rmax`)."""
        return self.name == "equidistant"

    @cached_property
    def _k8(self) -> tuple[float, ...]:
        """(k1, k2, p1, p2, k3, k4, k5, k6) of the pinhole family (zeros where unused)."""
        return (tuple(self.coefficients) + (0.0,) * 8)[:8]

    @cached_property
    def _radii(self) -> tuple[float, float]:
        if self.fisheye:
            t = ld.fisheye_max_angle(self.coefficients)
            return t, float(ld.fisheye_theta_d(np.array([t]), self.coefficients)[0])
        if self.name == "pinhole":
            return math.inf, math.inf
        return ld.pinhole_max_radius(self._k8)

    @property
    def rmax(self) -> float:
        """The valid radius, where the model's radial map stops rising (computed once).

        Pinhole family: the undistorted normalized radius sqrt(x'^2 + y'^2) (tan of the angle
        off the axis) where d(r R(r^2))/dr first reaches 0 or the rational denominator its
        pole; inf for ``pinhole`` and where neither happens. ``equidistant``: the angle
        theta_max [rad] from the optical axis, pi or the first angle where
        d(theta_d)/d(theta) = 1 + 3 k1 theta^2 + 5 k2 theta^4 + 7 k3 theta^6 + 9 k4 theta^8
        reaches 0.
        """
        return self._radii[0]

    @property
    def rdmax(self) -> float:
        """The distorted normalized radius the radial map reaches at :attr:`rmax`.

        Inf at a pole; theta_d(theta_max) for the fisheye: the edge of the pixels that
        undistort (exactly so without tangential terms).
        """
        return self._radii[1]

    @property
    def max_angle(self) -> float:
        """The largest angle off the optical axis the model images [rad] (atan(rmax), or rmax)."""
        return self.rmax if self.fisheye else math.atan(self.rmax)


_ORDER = {"pinhole": "none", "plumb_bob": "k1, k2, p1, p2[, k3]",
          "rational": "k1, k2, p1, p2, k3, k4, k5, k6", "equidistant": "k1, k2, k3, k4"}


def _counts(counts: tuple[int, ...]) -> str:
    return " or ".join(str(n) for n in counts)


class Projection(NamedTuple):
    """Pixels of points in O and where the model does not image them (arrays over N points).

    Attributes:
        uv: (N, 2) pixels [px] (NaN where ``behind`` or ``beyond``).
        behind: (N,) bool: no image direction: Z <= 0 for the pinhole family; for the
            fisheye only the negative optical axis (theta = pi).
        beyond: (N,) bool: in front but past the valid radius (:attr:`LensModel.rmax`): the
            distortion has folded back there, its formula's pixel is not the lens's.
    """

    uv: np.ndarray
    behind: np.ndarray
    beyond: np.ndarray


def _points(value: Any, field: str) -> tuple[np.ndarray, bool]:
    arr = np.asarray(value, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, "finite (3,) or (N, 3) values", f"shape {np.shape(value)}")
    return arr, single


def _to_pixels(model: LensModel, d: np.ndarray) -> np.ndarray:
    u = model.fx * d[:, 0] + model.cx if model.skew == 0 else (
        model.fx * d[:, 0] + model.skew * d[:, 1] + model.cx)
    return np.column_stack([u, model.fy * d[:, 1] + model.cy])


def _distorted(model: LensModel, P: np.ndarray):
    """(x_d, y_d) (N, 2), behind (N,), beyond (N,) of points P (N, 3) in O."""
    if model.fisheye:
        d, t = ld.fisheye_map(P, model.coefficients)
        behind = (P[:, 0] == 0) & (P[:, 1] == 0) & (P[:, 2] <= 0)
        return d, behind, ~behind & (t >= model.rmax)
    behind = P[:, 2] <= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = P[:, 0] / P[:, 2], P[:, 1] / P[:, 2]
    beyond = ~behind & (x * x + y * y >= model.rmax**2)
    if model.name == "pinhole":
        return np.column_stack([x, y]), behind, beyond
    return np.column_stack(ld.pinhole_distort(x, y, model._k8)), behind, beyond


def project(model: LensModel, p_o: Any) -> Projection:
    """Pixels of points in O through the lens model (module docstring for the formulas).

    Args:
        model: the lens.
        p_o: (N, 3) (or (3,)) points in the optical frame O [m] (z forward, x right, y down).

    Returns:
        A :class:`Projection`: ``uv`` (N, 2) [px] (or (2,) for one point), ``behind`` and
        ``beyond`` (N,) bool (or scalar bools); uv is NaN where either is set.
    """
    P, single = _points(p_o, "point in O")
    d, behind, beyond = _distorted(model, P)
    uv = _to_pixels(model, d)
    uv[behind | beyond] = np.nan
    if single:
        return Projection(uv[0], bool(behind[0]), bool(beyond[0]))
    return Projection(uv, behind, beyond)


def jacobian(model: LensModel, p_o: Any) -> np.ndarray:
    """d(u, v)/d(X, Y, Z) of points in O, (N, 2, 3) (or (2, 3)) [px/m], analytic.

    The chain rule K_2x2 d(x_d, y_d)/d(P): pinhole family through (x', y') = (X, Y) / Z,
    d(x', y')/dP = [[1/Z, 0, -x'/Z], [0, 1/Z, -y'/Z]], then the distortion's own Jacobian;
    the fisheye through theta (lens_distortion.fisheye_jacobian); K_2x2 = [[fx, skew], [0, fy]].
    NaN where the point is ``behind`` or ``beyond`` (:func:`project`).

    Args:
        model: the lens.
        p_o: (N, 3) (or (3,)) points in O [m].
    """
    P, single = _points(p_o, "point in O")
    _, behind, beyond = _distorted(model, P)
    if model.fisheye:
        Jd = ld.fisheye_jacobian(P, model.coefficients)
    else:
        Jd = ld.pinhole_point_jacobian(P, None if model.name == "pinhole" else model._k8)
    J = np.empty_like(Jd)
    J[:, 0] = model.fx * Jd[:, 0] + model.skew * Jd[:, 1]
    J[:, 1] = model.fy * Jd[:, 1]
    J[behind | beyond] = np.nan
    return J[0] if single else J


def pixel_velocity(model: LensModel, p_o: Any, v_o: Any) -> np.ndarray:
    """The pixel velocity (udot, vdot) [px/s] of points moving in O, (N, 2) (or (2,)).

    Args:
        model: the lens.
        p_o: (N, 3) (or (3,)) points in O [m].
        v_o: (N, 3) (or (3,)) their velocities relative to the camera, expressed in O [m/s]
            (:func:`gimbalpin.point_velocity` with ``frame="optical"``).

    Returns:
        :func:`jacobian` times v_o, exact (NaN where behind or beyond).
    """
    P, single = _points(p_o, "point in O")
    V, _ = _points(v_o, "velocity in O")
    if V.shape != P.shape:
        raise InvalidInputError("velocity in O", f"one velocity per point, shape {P.shape}",
                                f"shape {np.shape(v_o)}")
    out = np.einsum("nij,nj->ni", jacobian(model, P), V)
    return out[0] if single else out


def undistort(model: LensModel, uv: Any) -> np.ndarray:
    """Unit rays in O (N, 3) (or (3,)) of pixels (N, 2) (or (2,)) [px]: the inverse of project.

    The pixel's (x_d, y_d) = K^-1 (u, v, 1) are inverted by Newton's method on the exact
    distortion Jacobian, to a step <= 1e-13 (1 + size) in normalized coordinates (pinhole
    family: (x', y'); fisheye: theta [rad]), so within 1e-12 of the exact inverse; the ray is
    (x', y', 1) / |(x', y', 1)|, or (sin theta (x', y') / r_d, cos theta) for the fisheye (a
    ray past 90 deg has z < 0).

    Raises:
        InvalidInputError: ``pixel[i]`` (the first such pixel) where the model does not invert:
            beyond its valid radius (:attr:`LensModel.rmax`, where the radial map folds back),
            or where Newton's method did not converge; and for non-finite input.
    """
    arr = np.asarray(uv, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise InvalidInputError("pixel", "finite (2,) or (N, 2) values [px]",
                                f"shape {np.shape(uv)}")
    yd = (arr[:, 1] - model.cy) / model.fy
    xd = (arr[:, 0] - model.cx - model.skew * yd) / model.fx
    if model.fisheye:
        rd = np.hypot(xd, yd)
        t, ok = ld.fisheye_theta(rd, model.coefficients, model.rmax)
        ok &= rd < model.rdmax
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(rd > 0, np.sin(t) / rd, 0.0)
        rays = np.column_stack([scale * xd, scale * yd, np.cos(t)])
    else:
        if model.name == "pinhole":
            x, y, ok = xd, yd, np.ones(xd.shape, dtype=bool)
        else:
            x, y, ok = ld.pinhole_undistort(xd, yd, model._k8, model.rmax)
        rays = np.column_stack([x, y, np.ones_like(x)])
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        far = np.hypot(xd[i], yd[i]) >= model.rdmax
        why = ("beyond the valid radius" if far else "where Newton's method did not converge "
               "(at the edge of the valid radius, where the lens folds back)")
        raise InvalidInputError("pixel", f"a pixel the {model.name} model inverts, inside its "
                                f"valid radius (rmax = {model.rmax:.6g}"
                                f"{' rad' if model.fisheye else ''}, a distorted normalized "
                                f"radius {model.rdmax:.6g})",
                                f"({arr[i, 0]:.6g}, {arr[i, 1]:.6g}) px, {why}", index=i)
    return rays[0] if single else rays
