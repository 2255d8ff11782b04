"""Monte Carlo: the inputs sampled, the batch path run, the sample covariance beside first order.

Each input block's error is drawn from N(0, Sigma_b) (independent blocks, :mod:`.inputs`): the
attitude as exp([delta]x) R_WB (world) or R_WB exp([delta]x) (body), every other block added.
The N perturbed states run through the batch path (:func:`gimbalpin.motion.batch.batch_motion`:
the target's position and velocity in O from its own pass, :func:`.chain.target_in_optical`);
their pixels (of the perturbed target, through the perturbed camera) and ground points (of the
perturbed pixel, through the perturbed lens's inverse, on the perturbed plane) by the same
formulas on arrays (one camera for all samples: the lens's compiled passes,
:func:`.image.sample_pixels`; one pixel through one camera: one ray).

Speed (``gimbalpin bench``, case (m)): the numpy arithmetic over the samples runs in chunks of
:data:`CHUNK` (in cache) and without BLAS calls (whose threads stall on a busy machine); what
is left above the batch path itself is mostly numpy's normal draws (about 11 ns a number).

:func:`compare` puts the sample covariance beside the first-order one: their relative Frobenius
difference and the fraction of samples inside the first-order 95 % ellipse (95 % for a
Gaussian). Where they disagree beyond the sampling noise, or samples lost their pixel or their
ground point, first order has broken down there (a grazing ray, a point near the image's edge
of validity, a large attitude error), and the comparison says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import check_memory
from ..checks.values import warn_if_degrees
from ..conventions import STATE_FIELDS
from ..errors import InvalidInputError
from ..motion import lens_distortion as ld
from ..state import StateBatch
from .chain import block_size, rays_in_world, target_in_optical
from .ellipse import chi2_2
from .image import CameraParameters, sample_pixels
from .inputs import InputErrors
from .propagate import Propagated, relative_frobenius

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["MAX_SAMPLES", "Agreement", "compare", "monte_carlo_locate", "monte_carlo_pixel"]

#: The most samples one run takes.
MAX_SAMPLES = 10_000_000
#: Bytes per sample the runs hold at once (states, frames, pixels: measured below 2 kB).
_BYTES_PER_SAMPLE = 2048
#: Samples a step of the numpy arithmetic over the samples takes (the batch path's block).
CHUNK = 8192


def draws(errors: InputErrors, rig: Rig, camera: Intrinsics, names: tuple[str, ...], n: int,
          rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Block -> (n, size) errors drawn from N(0, Sigma_b), for the given blocks in ``names``."""
    out = {}
    for name in names:
        if name not in errors:
            continue
        size = block_size(name, rig, camera, errors)
        if not size:
            continue
        w, V = np.linalg.eigh(errors.sized(name, size))
        out[name] = _drawn(rng, n, V * np.sqrt(np.maximum(w, 0.0)))
    return out


def _drawn(rng: np.random.Generator, n: int, L: np.ndarray) -> np.ndarray:
    """(n, m) standard normals (the rows of ``rng.standard_normal((n, m))``) times L^T.

    Drawn and multiplied :data:`CHUNK` rows at a time (each chunk's normals still in cache;
    consecutive rows of one C-order array are the same numbers as one call draws), by
    columns: no BLAS call (whose threads stall for milliseconds on a busy machine), the zeros
    of L skipped (a diagonal L: the columns scaled, exactly as the product gives them).
    """
    m = L.shape[0]
    z = np.empty((n, m))
    diagonal = not np.any(L - np.diag(np.diag(L)))
    scale = np.tile(np.diag(L), CHUNK)  # (flat: numpy's loop over a trailing 3 is slow)
    out = z if diagonal else np.empty((n, m))
    for start in range(0, n, CHUNK):
        zc = z[start:start + CHUNK]
        rng.standard_normal(out=zc)
        if diagonal:
            flat = zc.reshape(-1)
            flat *= scale[:flat.size]
            continue
        oc = out[start:start + CHUNK]
        for i in range(m):
            terms = [zc[:, j] * L[i, j] for j in range(m) if L[i, j] != 0.0]
            oc[:, i] = sum(terms[1:], terms[0]) if terms else 0.0
    return out


def _states(state: State, d: dict[str, np.ndarray], n: int, frame: str, head: bool
            ) -> StateBatch:
    """The n perturbed states (module docstring), as the batch path reads them.

    A field without errors is the state's own value broadcast to every sample (not copied);
    the position, velocity and body rate draws of ``d`` become the batch's fields (the
    state's values added in place). The batch is built from checked parts (the state's,
    finite draws of bounded covariances; the attitudes rotations by construction), so none is
    checked again, except the gimbal angles' degrees warning, as
    :class:`~gimbalpin.state.StateBatch` warns it.
    """
    def add(value: Any, name: str, i: int | None = None) -> Any:
        if name not in d:
            return np.broadcast_to(value, (n,) + np.shape(value))
        if i is None:  # (n, 3): in place, flat
            return _frozen(_plus_rows(d[name], value))
        return _frozen(value + d[name][:, i])

    R = state.R_wb
    R = _frozen(_perturbed_attitudes(R, d["attitude"], frame)) if "attitude" in d else \
        np.broadcast_to(R, (n, 3, 3))
    gi = {"yaw": 0, "pitch": 1, "roll": 2}
    kw = {}
    for f, i in gi.items():
        if head or f != "roll":
            kw[f"gimbal_{f}"] = add(getattr(state, f"gimbal_{f}"), "gimbal", i)
            kw[f"gimbal_{f}_rate"] = add(getattr(state, f"gimbal_{f}_rate"), "gimbal_rate", i)
        else:
            kw[f"gimbal_{f}"] = kw[f"gimbal_{f}_rate"] = np.broadcast_to(0.0, (n,))
        if "gimbal" in d and (head or f != "roll"):
            warn_if_degrees(kw[f"gimbal_{f}"], STATE_FIELDS[f"gimbal_{f}"])
    lock = None if state.lock_yaw is None else np.broadcast_to(float(state.lock_yaw), (n,))
    return StateBatch._trusted(  # (checked parts: the docstring)
        p_b_w=add(state.p_b_w, "position"), R_wb=R, v_b_w=add(state.v_b_w, "velocity"),
        omega_b_b=add(state.omega_b_b, "body_rate"), lock_yaw=lock,
        gimbal_joints=np.broadcast_to(False, (n,)), **kw)


def _plus_rows(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a += v`` for rows a (n, m) and one v (m,), in flat chunks; returns a.

    (A broadcast over a trailing axis of 3 runs numpy's slow inner loop: 3-6x slower.)
    """
    tiled = np.tile(v, CHUNK)
    for start in range(0, len(a), CHUNK):
        flat = a[start:start + CHUNK].reshape(-1)
        flat += tiled[:flat.size]
    return a


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _perturbed_attitudes(R: np.ndarray, phi: np.ndarray, frame: str) -> np.ndarray:
    """(n, 3, 3) exp([phi]x) R_WB (world) or R_WB exp([phi]x) (body) of rotation vectors phi.

    Rodrigues' formula as :func:`gimbalpin.rotations.matrices_from_rotation_vectors` writes it
    (its series below 1e-4 rad), by components, then the product; a body-frame error is the
    world-frame error R_WB phi (R exp([phi]x) = exp([R phi]x) R). In chunks of
    :data:`CHUNK` samples (their temporaries stay in cache: 3x faster at 10^5).
    """
    out = np.empty((len(phi), 3, 3))
    for start in range(0, len(phi), CHUNK):
        sl = slice(start, start + CHUNK)
        x, y, z = phi[sl, 0], phi[sl, 1], phi[sl, 2]
        if frame != "world":
            x, y, z = (R[i, 0] * x + R[i, 1] * y + R[i, 2] * z for i in range(3))
        xx, yy, zz = x * x, y * y, z * z
        t2 = xx + yy + zz
        t = np.sqrt(t2)
        with np.errstate(divide="ignore", invalid="ignore"):
            a, b = np.sin(t) / t, (1.0 - np.cos(t)) / t2
        small = t < 1e-4
        if small.any():
            a, b = np.where(small, 1.0 - t2 / 6.0, a), np.where(small, 0.5 - t2 / 24.0, b)
        bx, by = b * x, b * y
        xy, xz, yz = bx * y, bx * z, by * z
        ax, ay, az = a * x, a * y, a * z
        E = ((1.0 - b * (yy + zz), xy - az, xz + ay),
             (xy + az, 1.0 - b * (xx + zz), yz - ax),
             (xz - ay, yz + ax, 1.0 - b * (xx + yy)))
        for i in range(3):  # E R by components (no BLAS call: _times)
            for j in range(3):
                out[sl, i, j] = E[i][0] * R[0, j] + E[i][1] * R[1, j] + E[i][2] * R[2, j]
    return out


def _camera(camera: Intrinsics, d: dict[str, np.ndarray]) -> CameraParameters:
    base = [camera.fx, camera.fy, camera.cx, camera.cy, camera.skew]
    if "intrinsics" in d:
        for i in range(d["intrinsics"].shape[1]):
            base[i] = base[i] + d["intrinsics"][:, i]
    co = [float(c) for c in camera.coefficients]
    if "distortion" in d:
        co = [c + d["distortion"][:, i] for i, c in enumerate(co)]
    return CameraParameters(camera.model, *base, tuple(co))


def _checked_n(n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 2 <= n <= MAX_SAMPLES:
        raise InvalidInputError("monte_carlo", f"a whole number of samples, 2 .. {MAX_SAMPLES}",
                                repr(n))
    check_memory(int(n) * _BYTES_PER_SAMPLE, "monte_carlo", f"a Monte Carlo of {n} samples",
                 "fewer samples")
    return int(n)


@dataclass(frozen=True, eq=False)
class Samples:
    """A Monte Carlo's outputs: ``values`` (n, m), with NaN rows where a sample had none."""

    values: np.ndarray

    @property
    def lost(self) -> int:
        """Samples without a value (behind the camera, beyond the lens, missing the ground)."""
        return int(np.sum(~np.all(np.isfinite(self.values), axis=1)))

    @property
    def kept(self) -> np.ndarray:
        return self.values[np.all(np.isfinite(self.values), axis=1)]

    @property
    def mean(self) -> np.ndarray:
        return self.kept.mean(axis=0)

    @property
    def covariance(self) -> np.ndarray:
        return np.atleast_2d(np.cov(self.kept, rowvar=False))


def monte_carlo_pixel(rig: Rig, state: State, target_w: Any, target_velocity_w: Any,
                      errors: InputErrors, n: int, seed: int | None = 0,
                      camera: Intrinsics | None = None) -> tuple[Samples, Samples]:
    """Samples of the pixel (u, v) [px] and its rate [px/s] (module docstring)."""
    n = _checked_n(n)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from .image import PIXEL_BLOCKS

    d = draws(errors, rig, camera, PIXEL_BLOCKS, n, rng)
    batch = _states(state, d, n, errors.attitude_frame, rig.head == "3-axis")
    t = np.asarray(target_w, dtype=float)
    tv = np.zeros(3) if target_velocity_w is None else np.asarray(target_velocity_w, float)
    t = _plus_rows(d["target"], t) if "target" in d else t
    tv = _plus_rows(d["target_velocity"], tv) if "target_velocity" in d else tv
    P, Pd = target_in_optical(rig, batch, t, tv)
    uv, uvd = sample_pixels(camera, _camera(camera, d), P, Pd, CHUNK)
    if not camera.fisheye:
        bad = P[:, 2] <= 0
        uv[bad], uvd[bad] = np.nan, np.nan
    return Samples(uv), Samples(uvd)


def _rays(cam: CameraParameters, camera: Intrinsics, uv: np.ndarray) -> np.ndarray:
    """(3, n) rays in O of pixels (n, 2) through per-sample cameras (NaN where none)."""
    yd = (uv[:, 1] - cam.cy) / cam.fy
    xd = (uv[:, 0] - cam.cx - cam.skew * yd) / cam.fx
    if camera.fisheye:
        rd = np.hypot(xd, yd)
        t, ok = ld.fisheye_theta(rd, cam.coefficients, camera.rmax)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(rd > 0, np.sin(t) / rd, 0.0)
        ray = np.stack([s * xd, s * yd, np.cos(t)])
    elif camera.model == "pinhole":
        ray, ok = np.stack([xd, yd, np.ones_like(xd)]), np.ones(len(xd), dtype=bool)
    else:
        x, y, ok = ld.pinhole_undistort(xd, yd, cam.k8, camera.rmax)
        ray = np.stack([x, y, np.ones_like(x)])
    ray[:, ~ok] = np.nan
    return ray


def monte_carlo_locate(rig: Rig, state: State, pixel: Any, ground_height: float,
                       errors: InputErrors, n: int, seed: int | None = 0,
                       camera: Intrinsics | None = None) -> Samples:
    """Samples of the located point (east, north, up) in W [m] (module docstring)."""
    n = _checked_n(n)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from .ground import LOCATE_BLOCKS

    d = draws(errors, rig, camera, LOCATE_BLOCKS, n, rng)
    batch = _states(state, d, n, errors.attitude_frame, rig.head == "3-axis")
    uv = np.asarray(pixel, dtype=float) + d.get("pixel", 0.0)
    if "pixel" in d or "intrinsics" in d or "distortion" in d:
        ray = _rays(_camera(camera, d), camera, np.broadcast_to(uv, (n, 2)))
    else:  # one pixel through one camera: one ray
        ray = _rays(_camera(camera, d), camera, uv[None, :])[:, 0]
    p_o, d_w = rays_in_world(rig, batch, ray)
    H = ground_height + (d["ground_height"][:, 0] if "ground_height" in d else 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (H - p_o[2]) / d_w[2]
    p = (p_o + s * d_w).T.copy()
    p[~(s > 0)] = np.nan
    return Samples(p)


@dataclass(frozen=True)
class Agreement:
    """First order against a Monte Carlo.

    Attributes:
        samples: the samples run; lost: those without a value.
        relative_difference: |Sigma_MC - Sigma_1|_F / |Sigma_1|_F.
        coverage: fraction of samples inside the first-order ellipse (ellipsoid) of
            probability ``level`` (of the first ``dims`` components).
        level: that probability (0.95).
        tolerance: the largest relative difference taken as agreement (5 % plus three times
            the sampling noise of a covariance, 3 sqrt(2 / n)).
        agrees: within the tolerance, coverage within 1 % (plus the sampling noise) of the
            level, and no sample lost.
        message: a sentence for the user.
    """

    samples: int
    lost: int
    relative_difference: float
    coverage: float
    level: float
    tolerance: float
    agrees: bool
    message: str
    covariance: np.ndarray
    mean: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """The comparison, for JSON."""
        return {"samples": self.samples, "lost": self.lost,
                "relative_difference": self.relative_difference, "coverage": self.coverage,
                "level": self.level, "tolerance": self.tolerance, "agrees": self.agrees,
                "message": self.message, "covariance": self.covariance.tolist(),
                "mean": self.mean.tolist()}


def compare(first: Propagated, samples: Samples, dims: int | None = None,
            level: float = 0.95) -> Agreement:
    """First order ``first`` against ``samples`` (module docstring).

    ``dims``: the components of the coverage test (2: a ground point's east and north; None:
    all). The coverage uses the chi-square quantile of ``dims`` degrees of freedom (2: the
    closed form; 1 and 3 by the regularized gamma function's closed forms).
    """
    n = len(samples.values)
    kept = samples.kept
    m = first.covariance.shape[0] if dims is None else dims
    cov = samples.covariance
    rel = relative_frobenius(cov, first.covariance)
    C = first.covariance[:m, :m]
    d = kept[:, :m] - first.value[:m]
    m2 = np.einsum("ni,ij,nj->n", d, np.linalg.pinv(C), d)
    coverage = float(np.mean(m2 <= _chi2(m, level))) if len(kept) else 0.0
    noise = 3.0 * math.sqrt(2.0 / max(len(kept), 1))
    tol = 0.05 + noise
    cov_ok = abs(coverage - level) <= 0.01 + 3.0 * math.sqrt(level * (1 - level) / max(len(kept),
                                                                                         1))
    lost = samples.lost
    agrees = rel <= tol and cov_ok and lost == 0
    if agrees:
        msg = (f"first order agrees with {n} samples: covariance within {100 * rel:.2g} %, "
               f"{100 * coverage:.1f} % inside the {100 * level:g} % ellipse")
    else:
        why = []
        if lost:
            why.append(f"{lost} of {n} samples lost their value (behind the camera, beyond "
                       "the lens or missing the ground)")
        if rel > tol:
            why.append(f"the covariances differ by {100 * rel:.3g} % (tolerance "
                       f"{100 * tol:.3g} %)")
        if not cov_ok:
            why.append(f"{100 * coverage:.1f} % of samples fall inside the "
                       f"{100 * level:g} % ellipse")
        msg = ("first order has broken down here (a grazing ray, the lens's edge, large "
               "errors): " + "; ".join(why) + "; use the Monte Carlo covariance")
    return Agreement(n, lost, rel, coverage, level, tol, agrees, msg, cov,
                     samples.mean if len(kept) else np.full(first.value.shape, np.nan))


def _chi2(m: int, p: float) -> float:
    """The chi-square quantile of m = 1, 2, 3 degrees of freedom (bisection on the CDF)."""
    if m == 2:
        return chi2_2(p)

    def cdf(x: float) -> float:
        if m == 1:
            return math.erf(math.sqrt(x / 2.0))
        return math.erf(math.sqrt(x / 2.0)) - math.sqrt(2.0 * x / math.pi) * math.exp(-x / 2.0)

    if m not in (1, 3):
        raise InvalidInputError("dims", "1, 2 or 3 components", repr(m))
    lo, hi = 0.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)

