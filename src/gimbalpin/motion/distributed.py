"""The batch path under Dask: more states than one machine holds (optional: ``pip install dask``).

The batch path is a pure function of arrays, so :func:`dask_camera_motion` maps it over the
blocks of Dask arrays chunked along the states: each block is validated and run by
:func:`gimbalpin.motion.batch.batch_motion` on whichever worker holds it. Workers rebuild the rig
from its URDF text and settings (cached once per worker process), so nothing but plain data
travels. The result is the same, number for number, as the in-memory batch path
(``tests/test_distributed.py``).
"""

from __future__ import annotations

import functools
import hashlib
import pickle
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError, RigError

if TYPE_CHECKING:
    from .engine import Rig

__all__ = ["dask_camera_motion"]

_FIELDS = ("p_b_w", "R_wb", "v_b_w", "omega_b_b", "gimbal_yaw", "gimbal_pitch",
           "gimbal_yaw_rate", "gimbal_pitch_rate")


@functools.lru_cache(maxsize=8)
def _rig(key: str, blob: bytes) -> Any:
    """The worker's copy of a rig (rebuilt from its URDF text and settings, once per process)."""
    from .engine import Rig

    text, settings, source = pickle.loads(blob)
    return Rig.from_urdf_string(text, settings=settings, source=source)


def _block(key: str, blob: bytes, p_b_w: np.ndarray, R_wb: np.ndarray, v_b_w: np.ndarray,
           omega_b_b: np.ndarray, gimbal_yaw: np.ndarray, gimbal_pitch: np.ndarray,
           gimbal_yaw_rate: np.ndarray, gimbal_pitch_rate: np.ndarray,
           p_i_w: np.ndarray) -> np.ndarray:
    """One block: (n, 9) = [camera twist in C (6) | point velocity in C (3)]."""
    from ..state import StateBatch
    from .batch import batch_motion

    batch = StateBatch(p_b_w, R_wb, v_b_w, omega_b_b, gimbal_yaw, gimbal_pitch,
                       gimbal_yaw_rate, gimbal_pitch_rate)
    res = batch_motion(_rig(key, blob), batch, p_i_w, frames=("camera",))
    return np.concatenate([res.camera.twist_local, res.pdot_i_c], axis=1)


def dask_camera_motion(rig: Rig, p_b_w: Any, R_wb: Any, v_b_w: Any, omega_b_b: Any,
                       gimbal_yaw: Any, gimbal_pitch: Any, gimbal_yaw_rate: Any,
                       gimbal_pitch_rate: Any,
                       p_i_w: Any) -> tuple[Any, Any]:
    """Camera twists and point velocities for Dask arrays of states (lazy).

    Args:
        rig: the rig (loaded from a URDF; workers rebuild it from its text and settings).
        p_b_w: (N, 3) body positions in W [m] (a Dask or numpy array, chunked along N).
        R_wb: (N, 3, 3) body attitudes, B to W.
        v_b_w: (N, 3) body velocities in W [m/s].
        omega_b_b: (N, 3) body angular velocities in B [rad/s].
        gimbal_yaw: (N,) gimbal yaw [rad].
        gimbal_pitch: (N,) gimbal pitch [rad].
        gimbal_yaw_rate: (N,) gimbal yaw rate [rad/s].
        gimbal_pitch_rate: (N,) gimbal pitch rate [rad/s].
        p_i_w: (N, 3) one world point per state [m].

    Returns:
        (twist of C in C, (N, 6) [m/s; rad/s] (``pin.LOCAL``), point velocity in C, (N, 3)
        [m/s]) as lazy Dask arrays; ``.compute()`` runs them on the current scheduler.
    """
    from ..optional import require

    da = require("dask.array", "the Dask path (dask_camera_motion)")
    if rig.urdf_text is None:  # pragma: no cover - every loader keeps the text
        raise RigError("the rig must come from a URDF for the workers to rebuild it")
    blob = pickle.dumps((rig.urdf_text, rig.settings, rig.source))
    key = hashlib.sha256(blob).hexdigest()
    arrays = [da.asarray(a) for a in (p_b_w, R_wb, v_b_w, omega_b_b, gimbal_yaw, gimbal_pitch,
                                      gimbal_yaw_rate, gimbal_pitch_rate, p_i_w)]
    n = arrays[0].shape[0]
    chunks = arrays[0].chunks[0]
    for name, a in zip((*_FIELDS, "p_i_w"), arrays, strict=True):
        if a.shape[0] != n:
            raise InvalidInputError(name, f"leading dimension {n}", f"shape {a.shape}")
    arrays = [a.rechunk({0: chunks, **{k: -1 for k in range(1, a.ndim)}}) for a in arrays]
    p, R, v, w, a, b, ad, bd, P = arrays
    out = da.blockwise(
        _block, "nk", key, None, blob, None, p, "nx", R, "nxy", v, "nx", w, "nx", a, "n",
        b, "n", ad, "n", bd, "n", P, "nx",
        dtype=float, new_axes={"k": 9}, concatenate=True, meta=np.empty((0, 9)),
    )
    return out[:, :6], out[:, 6:]
