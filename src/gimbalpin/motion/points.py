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
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ..inputs import as_points
from .batch import BatchFrame, BatchMotion
from .kinematics import CameraMotion, FrameMotion

__all__ = ["as_points", "point_position", "point_velocity"]

Motion = CameraMotion | FrameMotion | BatchMotion | BatchFrame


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


def point_position(motion: Motion, p_i_w: Any, frame: str = "camera") -> np.ndarray:
    """Position of world points in a frame of the rig (note eq. (14)).

    Args:
        motion: one state's :class:`~gimbalpin.motion.kinematics.CameraMotion` or N states'
            :class:`~gimbalpin.motion.batch.BatchMotion` (then ``frame`` picks ``"camera"`` = C
            or ``"optical"`` = O), or one frame's motion (FrameMotion, BatchFrame).
        p_i_w: point(s) in W [m]: (3,) or (M, 3) for one state; for N states one point (3,)
            for every state or one per state (N, 3).
        frame: which frame of a CameraMotion or BatchMotion.

    Returns:
        p_i_f: the point(s) expressed in the frame [m]: the shape of ``p_i_w`` for one state,
        (N, 3) for N states.
    """
    f = _frame(motion, frame)
    pts, single = as_points(p_i_w, "point.position")
    if isinstance(f, BatchFrame):
        return _batch_position(f, _per_state(pts, single, len(f), "point.position"))
    p_i_f = (pts - f.p_f_w) @ f.R_wf  # row-wise R_wf^T (p - p_f)
    return p_i_f[0] if single else p_i_f


def point_velocity(motion: Motion, p_i_w: Any, v_i_w: Any = None,
                   frame: str = "camera") -> np.ndarray:
    """Velocity of world points relative to a moving frame of the rig, expressed in that frame.

    ``pdot_i_f = R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f`` (note eq. (18); the first term is
    gimbalpin's extension for a moving point, zero for the note's static point).

    Args:
        motion: as for :func:`point_position` (one state or N states).
        p_i_w: point(s) in W [m], as for :func:`point_position`.
        v_i_w: velocity of the point(s) relative to W, expressed in W [m/s], shape (3,) (one
            velocity for all) or matching ``p_i_w``; None for static points.
        frame: which frame of a CameraMotion or BatchMotion.

    Returns:
        pdot_i_f [m/s]: the shape of ``p_i_w`` for one state, (N, 3) for N states.
    """
    f = _frame(motion, frame)
    pts, single = as_points(p_i_w, "point.position")
    if isinstance(f, BatchFrame):
        n = len(f)
        vel = None
        if v_i_w is not None:
            v_arr, v_single = as_points(v_i_w, "point.velocity")
            vel = _per_state(v_arr, v_single, n, "point.velocity")
        return _batch_velocity(f, _per_state(pts, single, n, "point.position"), vel)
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

