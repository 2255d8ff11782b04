"""Monte Carlo: the inputs sampled, the batch path run, the sample covariance beside first order.

Each input block's error is drawn from N(0, Sigma_b) (independent blocks, :mod:`.inputs`): the
attitude as exp([delta]x) R_WB (world) or R_WB exp([delta]x) (body), every other block added.
The N perturbed states run through the batch path (:func:`gimbalpin.motion.batch.batch_motion`:
the target's position and velocity in O from its own pass, :func:`.chain.target_in_optical`);
their pixels (of the perturbed target, through the perturbed camera) and ground points (of the
perturbed pixel, through the perturbed lens's inverse, on the perturbed plane) by the same
formulas on arrays (one camera for all samples: the lens's compiled passes,
:func:`.image.sample_pixels`; one pixel through one camera: one ray).

The samples: :mod:`.sampling`; first order against them: :mod:`.agreement` (speed: ``gimbalpin
bench``, case (m)).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..motion import lens_distortion as ld
from ..motion.batch import batch_motion
from .chain import rays_in_world, target_in_optical
from .image import CameraParameters, pixel_and_rate, sample_pixels
from .inputs import InputErrors, as_errors
from .sampling import CHUNK, Samples, camera_samples, checked_n, draws, perturbed_states, plus_rows

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["monte_carlo_locate", "monte_carlo_pixel"]


def monte_carlo_pixel(rig: Rig, state: State, target_w: Any, target_velocity_w: Any,
                      errors: InputErrors, n: int, seed: int | None = 0,
                      camera: Intrinsics | None = None) -> tuple[Samples, Samples]:
    """Samples of the pixel (u, v) [px] and its rate [px/s] (module docstring)."""
    n = checked_n(n)
    errors = as_errors(errors)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from .image import PIXEL_BLOCKS

    d = draws(errors, rig, camera, PIXEL_BLOCKS, n, rng)
    batch = perturbed_states(state, d, n, errors.attitude_frame, rig.head == "3-axis")
    t = np.asarray(target_w, dtype=float)
    tv = np.zeros(3) if target_velocity_w is None else np.asarray(target_velocity_w, float)
    t = plus_rows(d["target"], t) if "target" in d else t
    tv = plus_rows(d["target_velocity"], tv) if "target_velocity" in d else tv
    P, Pd = target_in_optical(rig, batch, t, tv)
    uv, uvd = sample_pixels(camera, camera_samples(camera, d), P, Pd, CHUNK)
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
    n = checked_n(n)
    errors = as_errors(errors)
    camera = rig.intrinsics if camera is None else camera
    rng = np.random.default_rng(seed)
    from ..earth.terrain import PlaneTerrain
    from .ground import LOCATE_BLOCKS
    from .ground_velocity import VELOCITY_BLOCKS

    if isinstance(terrain, PlaneTerrain):
        terrain, ground_height = None, terrain.z
    names = LOCATE_BLOCKS + (VELOCITY_BLOCKS if pixel_rate is not None else ())
    d = draws(errors, rig, camera, names, n, rng)
    batch = perturbed_states(state, d, n, errors.attitude_frame, rig.head == "3-axis")
    cam = camera_samples(camera, d)
    uv = np.asarray(pixel, dtype=float) + d.get("pixel", 0.0)
    if "pixel" in d or "intrinsics" in d or "distortion" in d:
        ray = _rays(cam, camera, np.broadcast_to(uv, (n, 2)))
    else:  # one pixel through one camera: one ray
        ray = _rays(cam, camera, uv[None, :])[:, 0]
    p_o, d_w = rays_in_world(rig, batch, ray)
    dh = d["ground_height"][:, 0] if "ground_height" in d else np.zeros(n)
    if terrain is not None:
        return Samples(_on_terrain(rig, state, pixel, camera, terrain, max_range, p_o.T,
                                   d_w.T, dh))
    H = ground_height + dh
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (H - p_o[2]) / d_w[2]
    p = (p_o + s * d_w).T.copy()
    p[:, 2] = H
    p[~(s > 0)] = np.nan
    if pixel_rate is None:
        return Samples(p)
    o = batch_motion(rig, batch, frames=("optical",), limits="ignore").optical
    rate = np.asarray(pixel_rate, dtype=float) + d.get("pixel_rate", 0.0)
    return Samples(p), Samples(_velocities(o, cam, p, rate, n))


def _on_terrain(rig: Rig, state: State, pixel: Any, camera: Intrinsics, terrain: Any,
                max_range: float, p_o: np.ndarray, d_w: np.ndarray, dh: np.ndarray
                ) -> np.ndarray:
    """(n, 3) the sampled rays (origins p_o, directions d_w (n, 3)) met on the terrain.

    The height error dh (n,) shifts the terrain along its height direction at the nominal
    point (the ground up by dh is the ray down by dh); NaN where a ray misses it.
    """
    from ..sensor.locate import locate

    nominal = locate(rig, state, pixel, None, 0.0, camera, terrain=terrain,
                     max_range=max_range).point_w
    up = terrain.height_direction(nominal)[0]
    n = len(d_w)
    d_w = np.broadcast_to(d_w, (n, 3))
    ok = np.all(np.isfinite(d_w), axis=1)
    p = np.full((n, 3), np.nan)
    if np.any(ok):
        shifted = np.broadcast_to(p_o, (n, 3))[ok] - dh[ok, None] * up
        hits = terrain.intersect_many(shifted, d_w[ok], max_range)
        p[ok] = hits.points + dh[ok, None] * up
    return p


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


