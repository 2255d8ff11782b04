"""The Monte Carlo's samples: the inputs' errors drawn, the perturbed states and cameras.

Each input block's error is drawn from N(0, Sigma_b) (independent blocks, :mod:`.inputs`), the
covariance's eigen-decomposition giving its square root: the attitude as exp([delta]x) R_WB
(world) or R_WB exp([delta]x) (body), every other block added. The numpy arithmetic over the
samples runs in chunks of :data:`CHUNK` (in cache) and without BLAS calls (whose threads stall
on a busy machine); what is left above the batch path itself is mostly numpy's normal draws
(about 11 ns a number).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_MONTE_CARLO_SAMPLES, check_memory
from ..checks.values import warn_if_degrees
from ..conventions import STATE_FIELDS
from ..errors import InvalidInputError
from ..motion.kernels import kernels
from ..state import StateBatch
from .chain import block_size
from .image import CameraParameters
from .inputs import InputErrors

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["CHUNK", "MAX_SAMPLES", "Samples", "camera_samples", "checked_n", "draws", "plus_rows",
           "perturbed_states"]

#: The most samples one run takes.
MAX_SAMPLES = MAX_MONTE_CARLO_SAMPLES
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


def perturbed_states(state: State, d: dict[str, np.ndarray], n: int, frame: str, head: bool
                     ) -> StateBatch:
    """N states: ``state`` with the drawn errors ``d`` (:func:`draws`) of its blocks applied.

    The attitude by exp([delta]x) on the ``frame`` side (``"world"``: left, ``"body"``:
    right), every other field added; ``head``: the gimbal blocks have a roll (and a state that
    gives a head's encoder angles keeps saying so).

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
            return _frozen(plus_rows(d[name], value))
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
        gimbal_joints=np.broadcast_to(bool(state.gimbal_joints), (n,)), **kw)


def plus_rows(a: np.ndarray, v: np.ndarray) -> np.ndarray:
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
    :data:`CHUNK` samples (their temporaries stay in cache: 3x faster at 10^5); where the
    accelerator runs, one compiled pass (:mod:`._numba_sampling`, the same arithmetic).
    """
    out = np.empty((len(phi), 3, 3))
    if kernels(phi.size) is not None:
        from . import _numba_sampling  # numba runs (checked above): never imported otherwise

        _numba_sampling.perturbed_attitudes(np.ascontiguousarray(R, dtype=float),
                                            np.ascontiguousarray(phi, dtype=float),
                                            frame == "world", out)
        return out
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


def camera_samples(camera: Intrinsics, d: dict[str, np.ndarray]) -> CameraParameters:
    """The camera's numbers per sample: its own plus the drawn intrinsics and distortion."""
    base = [camera.fx, camera.fy, camera.cx, camera.cy, camera.skew]
    if "intrinsics" in d:
        for i in range(d["intrinsics"].shape[1]):
            base[i] = base[i] + d["intrinsics"][:, i]
    co = [float(c) for c in camera.coefficients]
    if "distortion" in d:
        co = [c + d["distortion"][:, i] for i, c in enumerate(co)]
    return CameraParameters(camera.model, *base, tuple(co))


def checked_n(n: Any) -> int:
    """The number of samples, checked (2 .. :data:`MAX_SAMPLES`, and the memory they need)."""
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
