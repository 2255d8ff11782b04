"""World points seen from a moving frame: position and velocity in the camera or optical frame.

One way in for one state and for N states: both functions take a motion of either path.

The formulas are written once, in :mod:`gimbalpin.motion.relative` (any frame motion); this
module is their way in for the rig's motions, with validation and layouts. For a frame F with
pose (R_wf, p_f_w) and LOCAL twist (v_f_f, omega_f_f), and a world point i at p_i_w moving with
velocity v_i_w (both in W), the point in F is (note eq. (14))::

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
one state, and for the points of N states, each is one pass over the points: a compiled kernel
where numba runs (the default install; :mod:`gimbalpin.motion.kernels`), which also checks
that every coordinate is finite in the same pass, else numpy's passes after a check without
BLAS (:func:`gimbalpin.inputs.check_finite_points`). Either way a NaN or infinity is an
:class:`~gimbalpin.errors.InvalidInputError` naming the first bad point,
``point.position[i]`` (``point.velocity[i]``). The frame's origin is always subtracted from
the points *before* rotating (the fused ``M p - M p_f`` would lose eps |p| / |p - p_f| of
relative precision far from W's origin: 1e-12 at 5 km). Columns are the faster layout
(docs/benchmarks.md): every pass reads and writes contiguous rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..inputs import as_points, check_finite_points, raise_non_finite_points
from .batch import BatchFrame, BatchMotion
from .kernels import kernels
from .kinematics import CameraMotion, FrameMotion
from .relative import soa_points, velocity_map

__all__ = ["LAYOUTS", "as_points", "point_position", "point_velocity"]

Motion = CameraMotion | FrameMotion | BatchMotion | BatchFrame

#: The layouts of many points: ``"rows"`` (N, 3) and ``"columns"`` (3, N).
LAYOUTS = ("rows", "columns")
_TILE = 1024  # points per row of the flat subtraction in _minus_origin
_ZERO = np.zeros(3)  # never written (writeable: numba compiles read-only arrays apart)


def _points(value: Any, field: str, layout: str) -> tuple[np.ndarray, bool]:
    """The points as an (N, 3) array (a transposed view for columns), and the one-point flag.

    Every number goes through the one validator (:func:`gimbalpin.inputs.as_points`), but for
    finiteness, which the caller checks in its own pass over the points (:func:`_affine`). A
    C-contiguous float (3, N) array is taken as the (N, 3) view of its memory.
    """
    if layout == "rows":
        return as_points(value, field, check_finite=False)
    if layout != "columns":
        raise InvalidInputError("layout", f"one of {list(LAYOUTS)}", repr(layout))
    expected = "a (3, N) structure of arrays: rows x, y, z (layout='columns')"
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError):
        raise InvalidInputError(field, expected, "rows of unequal lengths") from None
    if arr.ndim != 2:  # one point (3,): the same in both layouts (or the validator's error)
        return as_points(value, field, check_finite=False)
    if arr.shape[0] != 3:
        raise InvalidInputError(field, expected, f"shape {arr.shape}")
    if arr.dtype == np.float64 and arr.flags.c_contiguous:
        return arr.T, False
    return as_points(arr.T, field, check_finite=False)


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


def _compiled(K: Any, pts: np.ndarray, p: np.ndarray, M: np.ndarray, v: np.ndarray,
              vel: np.ndarray | None, R: np.ndarray | None, single: bool) -> np.ndarray:
    """The kernels' pass (:mod:`.kernels`): (N, 3) rows M (pts - p) - v [+ R^T vel], checked.

    Columns (pts.T C-contiguous) run the columns kernel and come back as the transposed view
    of a (3, N) array; anything else runs the rows kernel on C-contiguous rows (a copy for a
    strided view: still faster than numpy's passes).
    """
    columns = not pts.flags.c_contiguous and pts.T.flags.c_contiguous
    src = pts.T if columns else np.ascontiguousarray(pts)
    p, M, v = np.ascontiguousarray(p), np.ascontiguousarray(M), np.ascontiguousarray(v)
    R = M if R is None else np.ascontiguousarray(R)  # one signature: C-contiguous float64
    out = np.empty(src.shape)
    if columns:
        u = None if vel is None else np.ascontiguousarray(vel.T)
        bad = K.columns(src, u, p, M, R, v, out)
    else:
        u = None if vel is None else np.ascontiguousarray(vel).reshape(-1)
        bad = K.rows(src.reshape(-1), u, p, M, R, v, out.reshape(-1))
    if bad & 1:
        raise_non_finite_points(pts, "point.position", single)
    if bad & 2 and vel is not None:
        raise_non_finite_points(vel, "point.velocity")
    return out.T if columns else out


def _affine(pts: np.ndarray, p: Any, M: np.ndarray, v: Any, single: bool,
            vel: np.ndarray | None = None, R: Any = None) -> np.ndarray:
    """(N, 3) rows M (pts - p) - v [+ R^T vel_k] for (N, 3) points, finiteness checked.

    One compiled pass where the accelerator runs (:func:`_compiled`: the finiteness check in
    the same pass), its result in the input's layout; else numpy: the check (one reduction,
    no BLAS: :func:`gimbalpin.inputs.check_finite_points`), the subtraction, one BLAS product
    into a (3, N) array, the in-place subtraction of v along its contiguous rows (and the
    moving points' R^T vel, a second product).

    Args:
        pts: (N, 3) points [m] in W (a transposed view where columns came in).
        p: (3,) the frame's origin in W [m].
        M: (3, 3) the map of the frame's offsets to the result.
        v: (3,) subtracted from every result.
        single: the points were one (3,) point (``point.position`` in an error, not
            ``point.position[0]``).
        vel: None, or (N, 3) velocities of the points (``point.velocity[i]`` in an error).
        R: (3, 3) R_wf, with ``vel``.
    """
    M, p, v = _floats(M), _floats(p), _floats(v)
    R = None if vel is None else _floats(R)
    K = kernels(pts.size)
    if K is not None:
        return _compiled(K, pts, p, M, v, vel, R, single)
    check_finite_points(pts, "point.position", single)
    if vel is not None:
        check_finite_points(vel, "point.velocity")
    out = np.dot(M, _minus_origin(pts, p))  # np.dot: the same BLAS call as @, 0.2 us less
    out -= v[:, None]
    if vel is not None:
        out += np.dot(R.T, vel.T)
    return out.T


def _floats(a: Any) -> np.ndarray:
    """A float64 array as it is, anything else converted (a FrameMotion built by hand)."""
    return a if isinstance(a, np.ndarray) and a.dtype == np.float64 else np.asarray(a, float)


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


def _batch(f: BatchFrame, pts: np.ndarray, single: bool, vel: np.ndarray | None,
           v_single: bool, velocity: bool) -> np.ndarray:
    """(N, 3) each state's point in its frame F (``velocity``: its velocity), checked finite.

    Eq. (14) or (18) by the one kernel (:func:`gimbalpin.motion.relative.soa_points`: the
    compiled pass, which checks finiteness in the same pass, else numpy after the check).
    """
    n = len(f)
    _per_state(pts, single, n, "point.position")
    if vel is not None:
        _per_state(vel, v_single, n, "point.velocity")
    if kernels(3 * n) is None:
        check_finite_points(pts, "point.position", single)
        if vel is not None:
            check_finite_points(vel, "point.velocity", v_single)
    x = pts[0] if single else pts
    u = None if vel is None else (vel[0] if v_single else vel)
    out, bad = soa_points(f.RT, f.p, f.omega, f.v, x, u, velocity)
    if bad & 1:
        raise_non_finite_points(pts, "point.position", single)
    if bad & 2 and vel is not None:
        raise_non_finite_points(vel, "point.velocity", v_single)
    return out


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
        p_i_f = _batch(f, pts, single, None, False, velocity=False)
        return p_i_f.T if layout == "columns" else p_i_f
    p_i_f = _affine(pts, f.p_f_w, f.R_wf.T, _ZERO, single)  # R_wf^T (p - p_f)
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
    vel, v_single = (None, False) if v_i_w is None else _points(v_i_w, "point.velocity", layout)
    if isinstance(f, BatchFrame):
        pdot = _batch(f, pts, single, vel, v_single, velocity=True)
        return pdot.T if layout == "columns" else pdot
    # eq. (18) as the affine map of d = p - p_f (module relative: velocity_map), one pass
    # over the points (_affine: the origin subtracted first, accurate far from W's origin).
    # One velocity u for every point is folded into v (v - R^T u).
    M, v = velocity_map(f)
    if vel is not None and vel.shape[0] not in (1, pts.shape[0]):
        raise InvalidInputError(
            "point.velocity", f"one velocity (3,) or one per point ({pts.shape[0]}, 3)",
            f"{vel.shape[0]} velocities",
        )
    if vel is not None and vel.shape[0] == 1:
        check_finite_points(vel, "point.velocity", v_single)
        v, vel = v - vel[0] @ f.R_wf, None
    pdot = _affine(pts, f.p_f_w, M, v, single, vel, f.R_wf)
    if single:
        return pdot[0].copy()
    return pdot.T if layout == "columns" else pdot
