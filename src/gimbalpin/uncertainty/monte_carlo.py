"""Monte Carlo: the inputs sampled, the batch path run, the sample covariance beside first order.

Each input block's error is drawn from N(0, Sigma_b) (independent blocks, :mod:`.inputs`): the
attitude as exp([delta]x) R_WB (world) or R_WB exp([delta]x) (body), every other block added.
The N perturbed states run through the batch path (:func:`gimbalpin.motion.batch.batch_motion`);
their pixels (of the perturbed target, through the perturbed camera) and ground points (of the
perturbed pixel, through the perturbed lens's inverse, on the perturbed plane) by the same
formulas on arrays.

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
from ..errors import InvalidInputError
from ..motion import lens_distortion as ld
from ..motion.batch import batch_motion
from ..rotations import matrices_from_rotation_vectors
from ..state import StateBatch
from .chain import block_size
from .ellipse import chi2_2
from .image import CameraParameters, pixel_and_rate
from .inputs import InputErrors
from .propagate import Propagated, relative_frobenius

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["MAX_SAMPLES", "Agreement", "Samples", "compare", "draws", "monte_carlo_locate",
           "monte_carlo_pixel", "perturbed_states"]

#: The most samples one run takes.
MAX_SAMPLES = 10_000_000
#: Bytes per sample the runs hold at once (states, frames, pixels: measured below 2 kB).
_BYTES_PER_SAMPLE = 2048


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
        L = V * np.sqrt(np.maximum(w, 0.0))
        out[name] = rng.standard_normal((n, size)) @ L.T
    return out


def perturbed_states(state: State, d: dict[str, np.ndarray], n: int, frame: str, head: bool
                     ) -> StateBatch:
    """N states: ``state`` with the drawn errors ``d`` (:func:`draws`) of its blocks applied.

    The attitude by exp([delta]x) on the ``frame`` side (``"world"``: left, ``"body"``:
    right), every other field added; ``head``: the gimbal blocks have a roll.
    """
    def add(value: Any, name: str, i: int | None = None) -> Any:
        if name not in d:
            return value
        return value + (d[name] if i is None else d[name][:, i])

    R = state.R_wb
    if "attitude" in d:
        E = matrices_from_rotation_vectors(d["attitude"])
        R = E @ R if frame == "world" else R @ E
    gi = {"yaw": 0, "pitch": 1, "roll": 2}
    g = {f: add(getattr(state, f"gimbal_{f}"), "gimbal", gi[f]) for f in gi
         if head or f != "roll"}
    gr = {f: add(getattr(state, f"gimbal_{f}_rate"), "gimbal_rate", gi[f]) for f in g}
    kw = {f"gimbal_{f}": np.broadcast_to(v, (n,)) for f, v in g.items()}
    kw.update({f"gimbal_{f}_rate": np.broadcast_to(v, (n,)) for f, v in gr.items()})
    return StateBatch(np.broadcast_to(add(state.p_b_w, "position"), (n, 3)),
                      np.broadcast_to(R, (n, 3, 3)), np.broadcast_to(add(state.v_b_w,
                      "velocity"), (n, 3)), np.broadcast_to(add(state.omega_b_b, "body_rate"),
                      (n, 3)), lock_yaw=state.lock_yaw, **kw)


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
        """The samples that have a value (m columns)."""
        return self.values[np.all(np.isfinite(self.values), axis=1)]

    @property
    def mean(self) -> np.ndarray:
        """(m,) the kept samples' mean."""
        return self.kept.mean(axis=0)

    @property
    def covariance(self) -> np.ndarray:
        """(m, m) the kept samples' covariance (n - 1 in the denominator)."""
        return np.atleast_2d(np.cov(self.kept, rowvar=False))


def _optical(rig: Rig, batch: StateBatch) -> Any:
    return batch_motion(rig, batch, frames=("optical",), limits="ignore").optical


def monte_carlo_pixel(rig: Rig, state: State, target_w: Any, target_velocity_w: Any,
                      errors: InputErrors, n: int, seed: int | None = 0,
                      camera: Intrinsics | None = None) -> tuple[Samples, Samples]:
    """Samples of the pixel (u, v) [px] and its rate [px/s] (module docstring)."""
    n = _checked_n(n)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from .image import PIXEL_BLOCKS

    d = draws(errors, rig, camera, PIXEL_BLOCKS, n, rng)
    o = _optical(rig, perturbed_states(state, d, n, errors.attitude_frame, rig.head == "3-axis"))
    t = np.asarray(target_w, dtype=float) + d.get("target", 0.0)
    tv = (np.zeros(3) if target_velocity_w is None else np.asarray(target_velocity_w, float)) \
        + d.get("target_velocity", 0.0)
    R, p = o.R_wf, o.p_f_w
    rel = np.broadcast_to(t - p, (n, 3))
    P = np.einsum("nji,nj->ni", R, rel)
    Pd = np.einsum("nji,nj->ni", R, tv - o.v_f_w - np.cross(o.omega_f_w, rel))
    uv, uvd = pixel_and_rate(_camera(camera, d), P.T, Pd.T)
    uv, uvd = np.asarray(uv).T.copy(), np.asarray(uvd).T.copy()
    bad = P[:, 2] <= 0 if not camera.fisheye else np.zeros(n, dtype=bool)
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
                       camera: Intrinsics | None = None, terrain: Any = None,
                       max_range: float = math.inf, pixel_rate: Any = None) -> Any:
    """Samples of the located point (east, north, up) in W [m] (module docstring).

    With ``pixel_rate`` (du, dv) [px/s] (the plane only), also the target's velocity on the
    plane [m/s] of each sample (its sampled pixel rate, camera and motion: the two equations of
    :mod:`.ground_velocity` solved per sample), returned as (points, velocities).

    On the plane z = ``ground_height`` (plus its sampled error), or on ``terrain`` (a
    :class:`~gimbalpin.earth.terrain.Terrain` other than a plane; ``ground_height`` then 0):
    every sampled ray met by :meth:`~gimbalpin.earth.terrain.Terrain.intersect_many`, the
    sampled height error shifting the terrain along its height direction at the nominal point
    (as first order takes it); a ray that misses it within ``max_range`` is lost.
    """
    n = _checked_n(n)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from ..earth.terrain import PlaneTerrain
    from .ground import LOCATE_BLOCKS

    if isinstance(terrain, PlaneTerrain):
        terrain, ground_height = None, terrain.z
    from .ground_velocity import VELOCITY_BLOCKS

    names = LOCATE_BLOCKS + (VELOCITY_BLOCKS if pixel_rate is not None else ())
    d = draws(errors, rig, camera, names, n, rng)
    o = _optical(rig, perturbed_states(state, d, n, errors.attitude_frame, rig.head == "3-axis"))
    uv = np.broadcast_to(np.asarray(pixel, dtype=float) + d.get("pixel", 0.0), (n, 2))
    ray = _rays(_camera(camera, d), camera, uv)
    d_w = np.einsum("nij,jn->ni", o.R_wf, ray)
    dh = d["ground_height"][:, 0] if "ground_height" in d else np.zeros(n)
    if terrain is not None:
        from ..sensor.locate import locate

        nominal = locate(rig, state, pixel, None, 0.0, camera, terrain=terrain,
                         max_range=max_range).point_w
        up = terrain.height_direction(nominal)[0]
        ok = np.all(np.isfinite(d_w), axis=1)
        p = np.full((n, 3), np.nan)
        if np.any(ok):
            shifted = o.p_f_w[ok] - dh[ok, None] * up  # the ground up by dh = the ray down
            hits = terrain.intersect_many(shifted, d_w[ok], max_range)
            p[ok] = hits.points + dh[ok, None] * up
        return Samples(p)
    H = ground_height + dh
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (H - o.p_f_w[:, 2]) / d_w[:, 2]
    p = o.p_f_w + s[:, None] * d_w
    p[:, 2] = H
    p[~(s > 0)] = np.nan
    if pixel_rate is None:
        return Samples(p)
    rate = np.asarray(pixel_rate, dtype=float) + d.get("pixel_rate", 0.0)
    return Samples(p), Samples(_velocities(o, _camera(camera, d), p, rate, n))


def _velocities(o: Any, cam: CameraParameters, p: np.ndarray, rate: np.ndarray, n: int
                ) -> np.ndarray:
    """(n, 3) velocities on the plane whose image moves at ``rate`` (n, 2), per sample."""
    R = o.R_wf
    rel = p - o.p_f_w
    P = np.einsum("nji,nj->ni", R, rel)
    base = o.v_f_w + np.cross(o.omega_f_w, rel)

    def image_rate(v: np.ndarray) -> np.ndarray:
        Pd = np.einsum("nji,nj->ni", R, v - base)
        return np.asarray(pixel_and_rate(cam, P.T, Pd.T)[1]).T

    b = image_rate(np.zeros((n, 3)))  # affine in v: its offset, then its two columns
    A = np.stack([image_rate(np.tile(e, (n, 1))) - b for e in np.eye(3)[:2]], axis=2)
    v = np.full((n, 3), np.nan)
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
    v[ok, :2] = np.linalg.solve(A[ok], (np.broadcast_to(rate, (n, 2)) - b)[ok][..., None])[..., 0]
    v[ok, 2] = 0.0
    return v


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

