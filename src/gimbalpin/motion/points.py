"""World points seen from a moving frame: position and velocity in the camera or optical frame.

For a frame F with pose (R_wf, p_f_w) and LOCAL twist (v_f_f, omega_f_f), and a world point i at
p_i_w moving with velocity v_i_w (both in W), the point in F is (note eq. (14))::

    p_i_f = R_wf^T (p_i_w - p_f_w)

and its time derivative, the velocity of the point relative to F expressed in F, is (eq. (18),
extended by the point's own motion)::

    pdot_i_f = R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f

Eq. (18) of the note is the static case (v_i_w = 0) written with world-axes quantities:
``R_wf^T [omega_f_w]x (p_f_w - p_i_w) - R_wf^T v_f_w``; the two agree because
``R^T [w]x R = [R^T w]x``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from .kinematics import CameraMotion, FrameMotion

__all__ = ["as_points", "point_position", "point_velocity"]


def as_points(value: Any, field: str) -> tuple[np.ndarray, bool]:
    """Validate points: (3,) or (N, 3) finite floats.

    Returns:
        (points as a (N, 3) array, True if the input was a single (3,) point).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(field, "a point [x, y, z] or an (N, 3) array of points") from None
    single = arr.ndim == 1
    if single:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(
            field, "a point [x, y, z] or an (N, 3) array of points", f"shape {np.shape(value)}"
        )
    # One BLAS pass and no temporary: a NaN or infinity anywhere makes the sum of squares
    # non-finite; only then (or on overflow, |x| > 1e154) is each element looked at.
    flat = arr.reshape(-1) if arr.flags.c_contiguous else None
    if (flat is None or not np.isfinite(flat @ flat)) and not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, "finite numbers (no NaN or infinity)")
    return arr, single


def _frame(motion: CameraMotion | FrameMotion, frame: str) -> FrameMotion:
    """The FrameMotion itself, or the named frame of anything with a ``frame(name)`` method."""
    return motion if isinstance(motion, FrameMotion) else motion.frame(frame)


def point_position(
    motion: CameraMotion | FrameMotion, p_i_w: Any, frame: str = "camera"
) -> np.ndarray:
    """Position of world points in a frame of the rig (note eq. (14)).

    Args:
        motion: a :class:`~gimbalpin.kinematics.CameraMotion` (then ``frame`` picks
            ``"camera"`` = C or ``"optical"`` = O) or a single
            :class:`~gimbalpin.kinematics.FrameMotion`.
        p_i_w: point(s) in W [m], shape (3,) or (N, 3).
        frame: which frame of a CameraMotion.

    Returns:
        p_i_f: the point(s) expressed in the frame [m], same shape as ``p_i_w``.
    """
    f = _frame(motion, frame)
    pts, single = as_points(p_i_w, "point.position")
    p_i_f = (pts - f.p_f_w) @ f.R_wf  # row-wise R_wf^T (p - p_f)
    return p_i_f[0] if single else p_i_f


def point_velocity(
    motion: CameraMotion | FrameMotion,
    p_i_w: Any,
    v_i_w: Any = None,
    frame: str = "camera",
) -> np.ndarray:
    """Velocity of world points relative to a moving frame of the rig, expressed in that frame.

    ``pdot_i_f = R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f`` (note eq. (18); the first term is
    gimbalpin's extension for a moving point, zero for the note's static point).

    Args:
        motion: a CameraMotion (with ``frame`` = ``"camera"`` or ``"optical"``) or a FrameMotion.
        p_i_w: point(s) in W [m], shape (3,) or (N, 3).
        v_i_w: velocity of the point(s) relative to W, expressed in W [m/s], shape (3,) (one
            velocity for all points) or matching ``p_i_w``; None for static points.
        frame: which frame of a CameraMotion.

    Returns:
        pdot_i_f [m/s], same shape as ``p_i_w``.
    """
    f = _frame(motion, frame)
    pts, single = as_points(p_i_w, "point.position")
    # pdot = -v - omega x (R^T d), d = p - p_f: with S = [omega]x, omega x x = S x, so
    # pdot^T = -(S R^T) d^T - v. The origin is subtracted first (accurate far from W's origin:
    # one temporary), then one BLAS product into the (3, N) result and an in-place subtraction
    # along its contiguous rows; the result is returned as its (N, 3) transpose (a view).
    M = -(pin.skew(f.twist_local[3:]) @ f.R_wf.T)
    d = pts - f.p_f_w
    out = M @ d.T
    del d
    out -= f.twist_local[:3, None]
    pdot = out.T
    if v_i_w is not None:
        vel, _ = as_points(v_i_w, "point.velocity")
        if vel.shape[0] not in (1, pts.shape[0]):
            raise InvalidInputError(
                "point.velocity", f"one velocity (3,) or one per point ({pts.shape[0]}, 3)",
                f"{vel.shape[0]} velocities",
            )
        pdot += vel @ f.R_wf
    return pdot[0].copy() if single else pdot

