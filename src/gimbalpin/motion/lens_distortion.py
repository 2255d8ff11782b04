"""The distortion maps of the lens models and their exact Jacobians (the arithmetic of lens.py).

Two families, as OpenCV defines them (the references are in :mod:`gimbalpin.motion.lens`):

* the pinhole family (``pinhole``, ``plumb_bob``, ``rational``), a map of the normalized image
  coordinates (x, y) = (X/Z, Y/Z) of a point in O to distorted normalized coordinates
  (x'', y''), with the 8 coefficients k = (k1, k2, p1, p2, k3, k4, k5, k6) in OpenCV's order;
* the equidistant fisheye, a map of the direction of P = (X, Y, Z) in O (its angle
  theta = atan2(rho, Z) from the optical axis, rho = sqrt(X^2 + Y^2)) to distorted
  normalized coordinates (x', y') = theta_d (X, Y) / rho, with k = (k1, k2, k3, k4).

Everything here works on float arrays of N points; nothing validates (lens.py does). The valid
radii (:func:`pinhole_max_radius`, :func:`fisheye_max_angle`) belong to the lens's data, on the
model floor (:mod:`gimbalpin.model.lens_model`), and are re-exported here.
"""

from __future__ import annotations

import numpy as np

from ..model.lens_model import fisheye_max_angle, pinhole_max_radius

__all__ = [
    "FISHEYE_SMALL_ANGLE",
    "NEWTON_MAX_ITERATIONS",
    "NEWTON_STEP_TOLERANCE",
    "fisheye_jacobian",
    "fisheye_map",
    "fisheye_max_angle",
    "fisheye_theta",
    "fisheye_theta_d",
    "pinhole_distort",
    "pinhole_jacobian",
    "pinhole_max_radius",
    "pinhole_point_jacobian",
    "pinhole_undistort",
]

#: Newton stops when its step is below this, times (1 + the unknown's size) (normalized
#: coordinates, or radians for the fisheye's angle): the error left is then far below 1e-12.
NEWTON_STEP_TOLERANCE = 1e-13
#: The bound on Newton's iterations (each point); the step-halving inside one is bounded too.
NEWTON_MAX_ITERATIONS = 100
_HALVINGS = 40
#: Below this angle [rad] the fisheye's Jacobian uses the limit of its (0/0) curvature term.
FISHEYE_SMALL_ANGLE = 1e-6


# ------------------------------------------------------------------------- the pinhole family

def _radial(r2: np.ndarray, k: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """R = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) and dR/d(r^2)."""
    k1, k2, _, _, k3, k4, k5, k6 = k
    num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
    dnum = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
    dden = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2)
    return num / den, (dnum * den - num * dden) / (den * den)


def pinhole_distort(x: np.ndarray, y: np.ndarray,
                    k: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(x'', y'') of OpenCV's model for normalized (x, y) (each (N,)); k: the 8 coefficients."""
    _, _, p1, p2, *_ = k
    r2 = x * x + y * y
    R, _ = _radial(r2, k)
    a1 = 2.0 * x * y
    return (x * R + p1 * a1 + p2 * (r2 + 2.0 * x * x),
            y * R + p1 * (r2 + 2.0 * y * y) + p2 * a1)


def pinhole_jacobian(x: np.ndarray, y: np.ndarray, k: tuple[float, ...]) -> np.ndarray:
    """d(x'', y'')/d(x, y), (N, 2, 2), by differentiating :func:`pinhole_distort` exactly."""
    _, _, p1, p2, *_ = k
    R, dR = _radial(x * x + y * y, k)
    off = 2.0 * x * y * dR + 2.0 * p1 * x + 2.0 * p2 * y
    J = np.empty(x.shape + (2, 2))
    J[..., 0, 0] = R + 2.0 * x * x * dR + 2.0 * p1 * y + 6.0 * p2 * x
    J[..., 0, 1] = off
    J[..., 1, 0] = off
    J[..., 1, 1] = R + 2.0 * y * y * dR + 6.0 * p1 * y + 2.0 * p2 * x
    return J


def pinhole_point_jacobian(P: np.ndarray, k: tuple[float, ...] | None) -> np.ndarray:
    """d(x'', y'')/d(X, Y, Z) (N, 2, 3) [1/m] of points P (N, 3) in O (Z != 0).

    The chain d(x'', y'')/d(x', y') (:func:`pinhole_jacobian`; the identity for k None, the
    undistorted pinhole) times d(x', y')/dP = [[1/Z, 0, -x'/Z], [0, 1/Z, -y'/Z]].
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = 1.0 / P[:, 2]
        x, y = P[:, 0] * iz, P[:, 1] * iz
    Jn = np.zeros((P.shape[0], 2, 3))
    Jn[:, 0, 0] = iz
    Jn[:, 1, 1] = iz
    Jn[:, 0, 2] = -x * iz
    Jn[:, 1, 2] = -y * iz
    return Jn if k is None else pinhole_jacobian(x, y, k) @ Jn


def pinhole_undistort(xd: np.ndarray, yd: np.ndarray, k: tuple[float, ...],
                      rmax: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalized (x, y) with distort(x, y) = (xd, yd), inside |(x, y)| < rmax: (x, y, ok).

    Newton on the exact Jacobian from (xd, yd) (pulled inside rmax), each step halved until
    the trial stays inside rmax and does not increase the residual; ``ok`` (N,) is False where
    it did not converge (step <= :data:`NEWTON_STEP_TOLERANCE` (1 + |(x, y)|)) within
    :data:`NEWTON_MAX_ITERATIONS`, or ended folded (Jacobian determinant <= 0).
    """
    rd = np.hypot(xd, yd)
    pull = np.where(rd >= 0.9 * rmax, 0.9 * rmax / np.maximum(rd, 1e-300), 1.0)
    x, y = xd * pull, yd * pull
    done = np.zeros(xd.shape, dtype=bool)
    for _ in range(NEWTON_MAX_ITERATIONS):
        ex, ey = pinhole_distort(x, y, k)
        ex, ey = ex - xd, ey - yd
        J = pinhole_jacobian(x, y, k)
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = -(J[:, 1, 1] * ex - J[:, 0, 1] * ey) / det
            dy = -(J[:, 0, 0] * ey - J[:, 1, 0] * ex) / det
        dx[done], dy[done] = 0.0, 0.0
        res = np.hypot(ex, ey)
        lam = np.ones_like(x)
        pending = ~done & np.isfinite(dx) & np.isfinite(dy)
        for _ in range(_HALVINGS):
            if not pending.any():
                break
            xt, yt = x + lam * dx, y + lam * dy
            tx, ty = pinhole_distort(xt, yt, k)
            ok = (xt * xt + yt * yt < rmax * rmax) & (np.hypot(tx - xd, ty - yd) <= res)
            pending &= ~ok
            lam[pending] *= 0.5
        step = np.hypot(dx, dy)
        x, y = x + lam * dx, y + lam * dy
        done |= step <= NEWTON_STEP_TOLERANCE * (1.0 + np.hypot(x, y))
        if done.all():
            break
    J = pinhole_jacobian(x, y, k)
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    ok = done & (det > 0) & (x * x + y * y < rmax * rmax) & np.isfinite(x) & np.isfinite(y)
    return x, y, ok


# ------------------------------------------------------------------------- the fisheye

def fisheye_ratio(t2: np.ndarray, k: tuple[float, ...]) -> np.ndarray:
    """theta_d / theta = 1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8, of t^2 = theta^2."""
    k1, k2, k3, k4 = k
    return 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))


def _theta_d(t: np.ndarray, k: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """theta_d / theta (:func:`fisheye_ratio`) and d(theta_d)/d(theta)."""
    k1, k2, k3, k4 = k
    t2 = t * t
    ratio = fisheye_ratio(t2, k)
    slope = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
    return ratio, slope


def fisheye_theta_d(t: np.ndarray, k: tuple[float, ...]) -> np.ndarray:
    """theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8) of angles (N,)."""
    return t * _theta_d(t, k)[0]


def fisheye_map(P: np.ndarray, k: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Distorted normalized (x', y') (N, 2) of points P (N, 3) in O, and their angle theta (N,).

    x' = theta_d X / rho, y' = theta_d Y / rho (OpenCV's (theta_d / r) a with a = X / Z,
    r = rho / Z, for Z > 0; theta = atan2(rho, Z) carries it past 90 deg). On the axis
    (rho = 0, Z > 0) the limit X / Z; on the negative axis (theta = pi) NaN.
    """
    X, Y, Z = P[:, 0], P[:, 1], P[:, 2]
    rho = np.hypot(X, Y)
    L = np.hypot(rho, Z)
    t = np.arctan2(rho, Z)
    ratio, _ = _theta_d(t, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_over_sin = np.where(t > 1e-8, t * L / rho, 1.0)
        m = ratio * t_over_sin / L  # = theta_d / rho
    m[(rho == 0) & (Z <= 0)] = np.nan
    return np.column_stack([m * X, m * Y]), t


def fisheye_jacobian(P: np.ndarray, k: tuple[float, ...]) -> np.ndarray:
    """d(x', y')/d(X, Y, Z), (N, 2, 3) [1/m], of :func:`fisheye_map`, exactly.

    With m = theta_d / rho, L = |P|, s = sin(theta), c = cos(theta), g = theta_d:
    dm/dX = X h / (L^3 s^3), dm/dY = Y h / (L^3 s^3), dm/dZ = -g' / L^2, where
    h = g' s c - g (its limit h / s^3 -> 2 k1 - 2/3 on the axis); x' = m X, y' = m Y.
    """
    X, Y, Z = P[:, 0], P[:, 1], P[:, 2]
    rho = np.hypot(X, Y)
    L = np.hypot(rho, Z)
    t = np.arctan2(rho, Z)
    ratio, gp = _theta_d(t, k)
    small = t < FISHEYE_SMALL_ANGLE
    with np.errstate(divide="ignore", invalid="ignore"):
        s, c = rho / L, Z / L
        t_over_sin = np.where(t > 1e-8, t / s, 1.0)
        m = ratio * t_over_sin / L
        h_s3 = np.where(small, 2.0 * k[0] - 2.0 / 3.0, (gp * s * c - t * ratio) / s**3)
        cc = h_s3 / L**3
        mz = -gp / (L * L)
    J = np.empty((P.shape[0], 2, 3))
    J[:, 0, 0] = m + X * X * cc
    J[:, 0, 1] = X * Y * cc
    J[:, 0, 2] = X * mz
    J[:, 1, 0] = X * Y * cc
    J[:, 1, 1] = m + Y * Y * cc
    J[:, 1, 2] = Y * mz
    return J


def fisheye_theta(rd: np.ndarray, k: tuple[float, ...],
                  tmax: float) -> tuple[np.ndarray, np.ndarray]:
    """The angle in [0, tmax] with theta_d(theta) = rd (N,), and ok (N,): converged.

    Newton on the exact slope, kept inside the bracket [lo, hi] that it narrows (a step
    leaving it bisects instead): theta_d is increasing on [0, tmax], so this always
    converges for rd < theta_d(tmax); stops at a step <= :data:`NEWTON_STEP_TOLERANCE`
    (1 + theta) within :data:`NEWTON_MAX_ITERATIONS`.
    """
    lo = np.zeros_like(rd)
    hi = np.full_like(rd, tmax)
    t = np.clip(rd, 0.0, tmax)
    done = rd == 0
    for _ in range(NEWTON_MAX_ITERATIONS):
        ratio, slope = _theta_d(t, k)
        f = t * ratio - rd
        lo = np.where(f < 0, t, lo)
        hi = np.where(f > 0, t, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = t - f / slope
        bad = ~((new >= lo) & (new <= hi)) | ~(slope > 0)
        new = np.where(bad, 0.5 * (lo + hi), new)
        new = np.where(done, t, new)
        step = np.abs(new - t)
        t = new
        done |= step <= NEWTON_STEP_TOLERANCE * (1.0 + t)
        if done.all():
            break
    return t, done & (t < tmax)
