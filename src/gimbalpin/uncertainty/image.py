"""The pixel of a world point and its velocity, with their first-order covariances.

The pixel through the lens is the lens model's own arithmetic (:mod:`gimbalpin.motion.
lens_distortion`: OpenCV's pinhole family and fisheye) run on jets of the camera's intrinsics
and coefficients and of the point in O (:mod:`.chain`); the pixel's velocity is the time
derivative of the same projection along the point's velocity in O, a jet nested in the input
jets (:data:`~.jet.TIME`), so its derivatives with respect to the inputs, the lens's second
derivatives among them, are exact too. With plain arrays in place of jets the same functions
give the pixels of many perturbed cameras at once (:mod:`.monte_carlo`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError
from ..motion import lens
from ..motion import lens_distortion as ld
from ..motion.kernels import kernels
from .chain import Layout, camera_jets, layout_for, point_in_optical
from .inputs import InputErrors, as_errors
from .jet import TIME, Jet
from .propagate import Propagated, propagate

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["PIXEL_BLOCKS", "CameraParameters", "PixelUncertainty", "camera_parameters",
           "pixel_and_rate", "pixel_of", "pixel_uncertainty", "sample_pixels"]

#: The blocks a world point's pixel depends on.
PIXEL_BLOCKS = ("attitude", "position", "velocity", "body_rate", "gimbal", "gimbal_rate",
                "intrinsics", "distortion", "target", "target_velocity")


@dataclass(frozen=True, eq=False)
class CameraParameters:
    """A camera's numbers as jets, floats or (N,) arrays.

    fx, fy, cx, cy, skew [px], the coefficients (OpenCV's order), and the model's name.
    """

    model: str
    fx: Any
    fy: Any
    cx: Any
    cy: Any
    skew: Any
    coefficients: tuple[Any, ...]

    @property
    def k8(self) -> tuple[Any, ...]:
        """(k1, k2, p1, p2, k3, k4, k5, k6) of the pinhole family (zeros where unused)."""
        return (tuple(self.coefficients) + (0.0,) * 8)[:8]


def camera_parameters(camera: Intrinsics, layout: Layout | None = None) -> CameraParameters:
    """The camera's numbers, as jets of ``layout``'s intrinsics and distortion blocks."""
    base = (camera.fx, camera.fy, camera.cx, camera.cy, camera.skew)
    coeffs = tuple(float(c) for c in camera.coefficients)
    if layout is None:
        return CameraParameters(camera.model, *base, coeffs)
    n = layout.blocks.get("intrinsics", (0, 4))[1]
    k = layout.seed("intrinsics", base[:n]) if "intrinsics" in layout.blocks else None
    vals = [k[i] if k is not None and i < n else base[i] for i in range(5)]
    c = layout.seed("distortion", coeffs) if "distortion" in layout.blocks else coeffs
    return CameraParameters(camera.model, *vals, tuple(c[i] for i in range(len(coeffs))))


def pixel_of(cam: CameraParameters, P: Any) -> Any:
    """(u, v) [px] of points P in O ((3,) or (3, N): jets, floats or arrays), through the lens.

    The formulas of :mod:`gimbalpin.motion.lens`; no validity check here (the caller's
    nominal path refuses points behind the camera or beyond the lens's valid radius).
    """
    if cam.model == "equidistant":  # x' = (theta_d / rho) X = ratio(theta^2) (theta / rho) X
        X, Y, Z = P[0], P[1], P[2]
        rho2 = X * X + Y * Y
        t_rho = _angle_over_radius(rho2, Z)
        m = ld.fisheye_ratio(t_rho * t_rho * rho2, cam.coefficients) * t_rho
        xd, yd = m * X, m * Y
    else:
        x, y = P[0] / P[2], P[1] / P[2]
        xd, yd = (x, y) if cam.model == "pinhole" else ld.pinhole_distort(x, y, cam.k8)
    return np.stack([cam.fx * xd + cam.skew * yd + cam.cx, cam.fy * yd + cam.cy])


def _angle_over_radius(rho2: Any, Z: Any) -> Any:
    """Theta / rho, theta = atan2(rho, Z) (rho^2 = X^2 + Y^2), smooth on the optical axis.

    Within 1e-4 Z of the axis its series (1 / Z) (1 - r + 3 r^2 / 5), r = rho^2 / (3 Z^2)
    (exact to rounding there; the closed form's derivatives through sqrt(rho^2) are not
    defined on the axis itself, where the fisheye's pixel is smooth).
    """
    near = np.asarray(_base(rho2) < 1e-8 * _base(Z) * _base(Z)) & np.asarray(_base(Z) > 0)
    r = rho2 / (3.0 * Z * Z)
    series = (1.0 - r + 1.8 * r * r) / Z
    if np.all(near):
        return series
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.sqrt(rho2)
        closed = np.arctan2(rho, Z) / rho
    return closed if not np.any(near) else np.where(near, series, closed)


def _base(x: Any) -> Any:
    while isinstance(x, Jet):
        x = x.val
    return x


def pixel_and_rate(cam: CameraParameters, P: Jet, Pd: Jet) -> tuple[Jet, Jet]:
    """(uv, uv_dot): the pixel and its velocity [px/s] as input jets (module docstring)."""
    timed = Jet(P, Pd[..., None], TIME)
    uv = pixel_of(cam, timed)
    return uv.val, uv.der[..., 0]


@dataclass(frozen=True, eq=False)
class PixelUncertainty:
    """The pixel of a world point and its rate, each with covariance and budget.

    Attributes:
        pixel: :class:`~.propagate.Propagated` of (u, v) [px].
        pixel_rate: of (du/dt, dv/dt) [px/s].
        depth: the point's Z in O [m].
    """

    pixel: Propagated
    pixel_rate: Propagated
    depth: float

    def to_dict(self) -> dict[str, Any]:
        """The pixel's and the pixel rate's covariances and budgets, for JSON."""
        return {"pixel": self.pixel.to_dict(), "pixel_rate": self.pixel_rate.to_dict()}


def pixel_uncertainty(rig: Rig, state: State, target_w: Any, target_velocity_w: Any = None,
                      errors: InputErrors | None = None, camera: Intrinsics | None = None
                      ) -> PixelUncertainty:
    """The pixel of a world point and its velocity with their first-order covariances.

    Args:
        rig: the rig.
        state: its state (its gimbal fields as the state file means them).
        target_w: (3,) the point in W [m].
        target_velocity_w: (3,) its velocity in W [m/s], or None (static).
        errors: the inputs' covariances (:class:`~.inputs.InputErrors`); None: none.
        camera: the camera (default the rig's).

    Returns:
        A :class:`PixelUncertainty`: (u, v) [px] and (du, dv) [px/s] with covariances [px^2,
        (px/s)^2] and the error budget over the blocks of :data:`PIXEL_BLOCKS`.

    Raises:
        InvalidInputError: the point is behind the camera or beyond the lens's valid radius
            (no pixel, so no pixel's uncertainty).
    """
    errors = as_errors(errors)
    camera = rig.intrinsics if camera is None else camera
    layout = layout_for(rig, camera, PIXEL_BLOCKS, errors)
    t = layout.seed("target", _vec(target_w, "target"))
    tv = layout.seed("target_velocity", np.zeros(3) if target_velocity_w is None
                     else _vec(target_velocity_w, "target velocity"))
    cam = camera_jets(rig, state, layout)
    P, Pd = point_in_optical(cam, t, tv)
    _imaged(camera, P.val)
    uv, uvd = pixel_and_rate(camera_parameters(camera, layout), P, Pd)
    px = propagate(("u", "v"), ("px", "px"), uv.val, uv.der, layout, errors)
    rate = propagate(("u_rate", "v_rate"), ("px/s", "px/s"), uvd.val, uvd.der, layout, errors)
    return PixelUncertainty(px, rate, float(P.val[2]))


def _vec(value: Any, field: str) -> np.ndarray:
    from ..checks.values import as_vector

    return as_vector(value, field)


def _imaged(camera: Intrinsics, P: np.ndarray) -> None:
    from ..motion.lens import project

    proj = project(camera, P)
    if bool(proj.behind):
        raise InvalidInputError("target", "a point in front of the camera (it has no pixel)",
                                f"depth {P[2]:.6g} m in O")
    if bool(proj.beyond):
        raise InvalidInputError("target", "a point within the lens's valid radius (its pixel "
                                "is not the lens's beyond it)", "a point beyond it")


def sample_pixels(camera: Intrinsics, cam: CameraParameters, P: np.ndarray, Pd: np.ndarray,
                  chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """(uv, uv_dot) (n, 2) [px, px/s] of points P (n, 3) in O moving at Pd (n, 3) [m/s].

    The lens's formulas (:func:`pixel_and_rate`) through the cameras ``cam`` (one, or one per
    sample), ``chunk`` samples at a time; where the camera is one for all samples and the
    lens's compiled passes run, those passes (:func:`gimbalpin.motion.lens.project`,
    :func:`~gimbalpin.motion.lens.pixel_velocity`: the same pixels, the rates within
    rounding), the formulas only where they give none (behind, beyond the valid radius: the
    formula's pixel there, as the formulas give it everywhere).
    """
    n = P.shape[0]
    one = not any(isinstance(c, np.ndarray) for c in (cam.fx, cam.fy, cam.cx, cam.cy,
                                                       cam.skew, *cam.coefficients))
    if one and kernels(3 * n) is not None:
        proj = lens.project(camera, P)
        uv, uvd = proj.uv, lens.pixel_velocity(camera, P, Pd)
        redo = np.flatnonzero(proj.behind | proj.beyond)
        if redo.size:
            a, b = pixel_and_rate(cam, P[redo].T, Pd[redo].T)
            uv[redo], uvd[redo] = np.asarray(a).T, np.asarray(b).T
        return uv, uvd
    uv, uvd = np.empty((n, 2)), np.empty((n, 2))
    for start in range(0, n, chunk):
        sl = slice(start, start + chunk)
        a, b = pixel_and_rate(_sliced(cam, sl), P[sl].T, Pd[sl].T)
        uv[sl], uvd[sl] = np.asarray(a).T, np.asarray(b).T
    return uv, uvd


def _sliced(cam: CameraParameters, sl: slice) -> CameraParameters:
    """The samples ``sl`` of per-sample camera numbers (those for all kept)."""
    def part(x: Any) -> Any:
        return x[sl] if isinstance(x, np.ndarray) else x

    return CameraParameters(cam.model, part(cam.fx), part(cam.fy), part(cam.cx), part(cam.cy),
                            part(cam.skew), tuple(part(c) for c in cam.coefficients))
