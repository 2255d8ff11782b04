"""World points seen from a moving frame: position and velocity in the camera or optical frame.

One way in for one state and for N states: both functions take a motion of either path.

For a frame F with pose (R_wf, p_f_w) and LOCAL twist (v_f_f, omega_f_f), and a world point i at
p_i_w moving with velocity v_i_w (both in W), the point in F is (note eq. (14))::

    p_i_f = R_wf^T (p_i_w - p_f_w)

and its time derivative, the velocity of the point relative to F expressed in F, is (eq. (18),
extended by the point's own motion)::

    pdot_i_f = R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f

Eq. (18) of the note is the static case (v_i_w = 0) written with world-axes quantities:
``R_wf^T [omega_f_w]x (p_f_w - p_i_w) - R_wf^T v_f_w``; the two agree because
``R^T [w]x R = [R^T w]x``.

Points come as rows, (N, 3) (``layout="rows"``, the default), or as a structure of arrays,
(3, N) (``layout="columns"``: rows x, y, z, each contiguous over the points; a (3, 3) array is
read either way, so the layout is always named); the result has the layout of the input. For
one state both are one pass over the points: a compiled kernel where numba is installed
(:mod:`gimbalpin.motion.kernels`), else numpy's passes. The frame's origin is always subtracted
from the points *before* rotating (the fused ``M p - M p_f`` would lose eps |p| / |p - p_f| of
relative precision far from W's origin: 1e-12 at 5 km). Columns are the faster layout
(docs/benchmarks.md): every pass reads and writes contiguous rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ..inputs import as_points
from .batch import BatchFrame, BatchMotion
from .kernels import kernels
from .kinematics import CameraMotion, FrameMotion

__all__ = ["LAYOUTS", "as_points", "point_position", "point_velocity"]

Motion = CameraMotion | FrameMotion | BatchMotion | BatchFrame

#: The layouts of many points: ``"rows"`` (N, 3) and ``"columns"`` (3, N).
LAYOUTS = ("rows", "columns")
_TILE = 1024  # points per row of the flat subtraction in _minus_origin


def _points(value: Any, field: str, layout: str) -> tuple[np.ndarray, bool]:
    """The points as an (N, 3) array (a transposed view for columns), and the one-point flag.

    Every number goes through the one validator (:func:`gimbalpin.inputs.as_points`); a
    C-contiguous (3, N) array is checked as the (N, 3) view of its memory (the same numbers).
    """
    if layout == "rows":
        return as_points(value, field)
    if layout != "columns":
        raise InvalidInputError("layout", f"one of {list(LAYOUTS)}", repr(layout))
    expected = "a (3, N) structure of arrays: rows x, y, z (layout='columns')"
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError):
        raise InvalidInputError(field, expected, "rows of unequal lengths") from None
    if arr.ndim != 2:  # one point (3,): the same in both layouts (or the validator's error)
        return as_points(value, field)
    if arr.shape[0] != 3:
        raise InvalidInputError(field, expected, f"shape {arr.shape}")
    if arr.dtype == np.float64 and arr.flags.c_contiguous:
        as_points(arr.reshape(-1, 3), field)
        return arr.T, False
    return as_points(arr.T, field)


def _minus_origin(pts: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(3, N) d = (pts - p)^T for (N, 3) points, as the cheapest numpy passes allow.

    Columns (a (3, N) array seen as rows) subtract along contiguous rows; C-contiguous rows
    subtract as a flat array against the origin tiled _TILE times (numpy's broadcast over a
    trailing axis of 3 costs 4-5 copies of the array, the flat form about one).
    """
    cols = pts.T
    if cols.flags.c_contiguous or not pts.flags.c_contiguous or len(pts) < _TILE:
        return cols - p[:, None]
    d = np.empty_like(pts)
    m = len(pts) - len(pts) % _TILE
    np.subtract(pts[:m].reshape(-1, 3 * _TILE), np.tile(p, _TILE),
                out=d[:m].reshape(-1, 3 * _TILE))
    np.subtract(pts[m:], p, out=d[m:])
    return d.T


def _affine(pts: np.ndarray, p: np.ndarray, M: np.ndarray, v: np.ndarray | None) -> np.ndarray:
    """(N, 3) rows M (pts - p) - v for (N, 3) points (a transposed view where columns came in).

    One compiled pass where the accelerator runs (:mod:`.kernels`), its result in the input's
    layout; else numpy: the subtraction, one BLAS product into a (3, N) array, the in-place
    subtraction of v along its contiguous rows.
    """
    K = kernels(pts.size)
    vv = np.zeros(3) if v is None else np.ascontiguousarray(v, dtype=float)
    Mc, p = np.ascontiguousarray(M, dtype=float), np.ascontiguousarray(p, dtype=float)
    if K is not None and pts.flags.c_contiguous:
        out = np.empty_like(pts)
        K.affine_rows(pts, p, Mc, vv, out)
        return out
    if K is not None and pts.T.flags.c_contiguous:
        out = np.empty((3, len(pts)))
        K.affine_columns(pts.T, p, Mc, vv, out)
        return out.T
    out = Mc @ _minus_origin(pts, p)
    if v is not None:
        out -= vv[:, None]
    return out.T


def _frame(motion: Any, frame: str) -> FrameMotion | BatchFrame:
    """The frame motion itself, or the named frame of anything with a ``frame(name)`` method."""
    return motion if isinstance(motion, FrameMotion | BatchFrame) else motion.frame(frame)


def _per_state(pts: np.ndarray, single: bool, n: int, field: str) -> np.ndarray:
    """(3, 1) for one point shared by every state, (3, N) for one per state."""
    if single:
        return pts[0].reshape(3, 1)
    if pts.shape[0] != n:
        raise InvalidInputError(field, f"one point (3,) for every state or one per state "
                                f"({n}, 3)", f"{pts.shape[0]} points")
    return pts.T


def _batch_position(f: BatchFrame, p: np.ndarray) -> np.ndarray:
    d = p - f.p
    return np.stack([f.RT[k][0] * d[0] + f.RT[k][1] * d[1] + f.RT[k][2] * d[2]
                     for k in range(3)], axis=1)


def _batch_velocity(f: BatchFrame, p: np.ndarray, vel: np.ndarray | None) -> np.ndarray:
    d = p - f.p
    w = f.omega
    rel = np.stack([d[1] * w[2] - d[2] * w[1], d[2] * w[0] - d[0] * w[2],
                    d[0] * w[1] - d[1] * w[0]])  # -omega x d
    rel -= f.v
    if vel is not None:
        rel += vel
    return np.stack([f.RT[k][0] * rel[0] + f.RT[k][1] * rel[1] + f.RT[k][2] * rel[2]
                     for k in range(3)], axis=1)


def point_position(motion: Motion, p_i_w: Any, frame: str = "camera", *,
                   layout: str = "rows") -> np.ndarray:
    """Position of world points in a frame of the rig (note eq. (14)).

    Args:
        motion: one state's :class:`~gimbalpin.motion.kinematics.CameraMotion` or N states'
            :class:`~gimbalpin.motion.batch.BatchMotion` (then ``frame`` picks ``"camera"`` = C
            or ``"optical"`` = O), or one frame's motion (FrameMotion, BatchFrame).
        p_i_w: point(s) in W [m]: (3,) or (M, 3) for one state; for N states one point (3,)
            for every state or one per state (N, 3).
        frame: which frame of a CameraMotion or BatchMotion.
        layout: ``"rows"``: points (M, 3) (or (N, 3)); ``"columns"``: a (3, M) (or (3, N))
            structure of arrays, and the result the same (module docstring).

    Returns:
        p_i_f: the point(s) expressed in the frame [m]: the shape of ``p_i_w`` for one state,
        (N, 3) for N states ((3, N) for columns).
    """
    f = _frame(motion, frame)
    pts, single = _points(p_i_w, "point.position", layout)
    if isinstance(f, BatchFrame):
        p_i_f = _batch_position(f, _per_state(pts, single, len(f), "point.position"))
        return p_i_f.T if layout == "columns" else p_i_f
    p_i_f = _affine(pts, f.p_f_w, f.R_wf.T, None)  # row-wise R_wf^T (p - p_f)
    if single:
        return p_i_f[0].copy()
    return p_i_f.T if layout == "columns" else p_i_f


def point_velocity(motion: Motion, p_i_w: Any, v_i_w: Any = None,
                   frame: str = "camera", *, layout: str = "rows") -> np.ndarray:
    """Velocity of world points relative to a moving frame of the rig, expressed in that frame.

    ``pdot_i_f = R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f`` (note eq. (18); the first term is
    gimbalpin's extension for a moving point, zero for the note's static point).

    Args:
        motion: as for :func:`point_position` (one state or N states).
        p_i_w: point(s) in W [m], as for :func:`point_position`.
        v_i_w: velocity of the point(s) relative to W, expressed in W [m/s], shape (3,) (one
            velocity for all) or matching ``p_i_w``; None for static points.
        frame: which frame of a CameraMotion or BatchMotion.
        layout: ``"rows"`` or ``"columns"``, as for :func:`point_position`; ``v_i_w`` is given
            in the same layout.

    Returns:
        pdot_i_f [m/s]: the shape of ``p_i_w`` for one state, (N, 3) for N states ((3, N) for
        columns).
    """
    f = _frame(motion, frame)
    pts, single = _points(p_i_w, "point.position", layout)
    if isinstance(f, BatchFrame):
        n = len(f)
        vel = None
        if v_i_w is not None:
            v_arr, v_single = _points(v_i_w, "point.velocity", layout)
            vel = _per_state(v_arr, v_single, n, "point.velocity")
        pdot = _batch_velocity(f, _per_state(pts, single, n, "point.position"), vel)
        return pdot.T if layout == "columns" else pdot
    # pdot = -v - omega x (R^T d), d = p - p_f: with S = [omega]x, omega x x = S x, so
    # pdot = -(S R^T) d - v, one pass over the points (_affine: the origin subtracted first,
    # accurate far from W's origin).
    M = -(pin.skew(f.twist_local[3:]) @ f.R_wf.T)
    pdot = _affine(pts, f.p_f_w, M, f.twist_local[:3])
    if v_i_w is not None:
        vel, _ = _points(v_i_w, "point.velocity", layout)
        if vel.shape[0] not in (1, pts.shape[0]):
            raise InvalidInputError(
                "point.velocity", f"one velocity (3,) or one per point ({pts.shape[0]}, 3)",
                f"{vel.shape[0]} velocities",
            )
        pdot += vel @ f.R_wf
    if single:
        return pdot[0].copy()
    return pdot.T if layout == "columns" else pdot

