"""The note's hand derivation, step by step, in numpy only (no Pinocchio).

"Determining the Velocity of a World Point in a Moving Camera Frame" (T.-M. Nguyen, 2023),
equations (1)-(18). Each function is one step and cites its equation. Where the note as
converted is misprinted, the function implements the corrected form and says so; the errata
are listed in ``docs/errata.md`` with the tests that prove them.

This module deliberately re-implements the small SO(3) helpers it needs (skew, vee, elementary
rotations, the roll-pitch-yaw read-out) in numpy: it is an independent route, compared against
Pinocchio, so it must not call it. It shares nothing with the configuration core either: the
stabilizer comes from the note's own eq. (3) and (7)-(8), not from the levelling solve; only the
rig's constant offsets (B_t_S, the camera mount: :mod:`gimbalpin.model.note`) are read from the
model. So on the note's rig it checks the core's angles and rates as well as the kinematics.

Inputs are plain arrays; frames and names follow the README, "Frames and conventions".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "HandDerivation",
    "camera_angular_velocity",
    "camera_position",
    "camera_rotation",
    "camera_velocity",
    "derive",
    "euler_rates_zyx",
    "gimbal_rotation",
    "gimbal_rotation_rate",
    "mounted_camera",
    "point_in_camera",
    "point_velocity_in_camera",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_from_rotation",
    "skew",
    "stabilizer_angular_velocity",
    "stabilizer_rotation",
    "vee",
]


def skew(w: np.ndarray) -> np.ndarray:
    """The skew-symmetric matrix [w]x of a (3,) vector, so that [w]x u = w x u (section 1.1)."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(M: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric (3, 3) matrix, ([w]x)^vee = w (section 1.1).

    Reads the antisymmetric part, so a round-off symmetric part is ignored; measure it with
    :func:`camera_angular_velocity`'s residual (Remark 1).
    """
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def rot_x(a: float) -> np.ndarray:
    """Rotation about x by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation about y by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation about z by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_from_rotation(R_wb: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of R_wb = Rz(yaw) Ry(pitch) Rx(roll) (the inverse of eq. (1)).

    Pitch is in [-pi/2, pi/2]. R_wb[2, 0] = -sin(pitch), R_wb[2, 1] = cos(pitch) sin(roll),
    R_wb[2, 2] = cos(pitch) cos(roll), R_wb[1, 0] = sin(yaw) cos(pitch),
    R_wb[0, 0] = cos(yaw) cos(pitch).
    """
    pitch = math.atan2(-R_wb[2, 0], math.hypot(R_wb[2, 1], R_wb[2, 2]))
    roll = math.atan2(R_wb[2, 1], R_wb[2, 2])
    yaw = math.atan2(R_wb[1, 0], R_wb[0, 0])
    return roll, pitch, yaw


def stabilizer_rotation(yaw: float) -> np.ndarray:
    """Eq. (3)-(4): R_WS = R_WB Rx(-roll) Ry(-pitch) = Rz(yaw), shape (3, 3)."""
    return rot_z(yaw)


def euler_rates_zyx(roll: float, pitch: float, omega_b_b: np.ndarray) -> np.ndarray:
    """Eq. (7), corrected: ZYX Euler-angle rates from the body angular velocity.

    Returns [yaw_dot, pitch_dot, roll_dot] [rad/s] (the note's order)::

        [psi_dot, theta_dot, phi_dot]^T = N(phi, theta) omega_b_b,
        N = [[0, s_phi/c_theta, c_phi/c_theta],
             [0, c_phi,         -s_phi       ],
             [1, s_phi t_theta, c_phi t_theta]]

    Erratum (7): the note writes ``M^-1 N omega`` with M = [[-s_th, 0, 1], [s_ph c_th, c_ph, 0],
    [c_ph c_th, -s_ph, 0]]; but N *is* M^-1 (M maps Euler rates to omega_b_b), so the product
    applies the inverse twice; and N[1, 2] reads ``-s_psi`` where it must be ``-s_phi``.
    """
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    tp = sp / cp
    N = np.array([[0.0, sr / cp, cr / cp], [0.0, cr, -sr], [1.0, sr * tp, cr * tp]])
    return N @ omega_b_b


def stabilizer_angular_velocity(roll: float, pitch: float, omega_b_b: np.ndarray) -> np.ndarray:
    """Eq. (6) and (8): omega_s_w = [0, 0, yaw_dot], yaw_dot = (s_phi w_y + c_phi w_z) / c_theta.

    Args:
        roll: body roll [rad].
        pitch: body pitch [rad].
        omega_b_b: (3,) body angular velocity in B [rad/s].

    Returns:
        (3,) angular velocity of S relative to W, expressed in W [rad/s].
    """
    yaw_dot = euler_rates_zyx(roll, pitch, omega_b_b)[0]  # row 1 of (8) = row 1 of (7)
    return np.array([0.0, 0.0, yaw_dot])


def gimbal_rotation(alpha: float, beta: float) -> np.ndarray:
    """Eq. (9)-(10): R_SC = Rz(alpha) Ry(beta), written out entry by entry as in (10)."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return np.array([[ca * cb, -sa, ca * sb], [sa * cb, ca, sa * sb], [-sb, 0.0, cb]])


def camera_rotation(R_ws: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Eq. (10): R_WC = R_WS R_SC."""
    return R_ws @ gimbal_rotation(alpha, beta)


def gimbal_rotation_rate(
    alpha: float, beta: float, alpha_dot: float, beta_dot: float
) -> np.ndarray:
    """Eq. (12), second term's matrix: d/dt [Rz(alpha) Ry(beta)], entry by entry, shape (3, 3)."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    ad, bd = alpha_dot, beta_dot
    return np.array(
        [
            [-ad * sa * cb - bd * ca * sb, -ad * ca, -ad * sa * sb + bd * ca * cb],
            [ad * ca * cb - bd * sa * sb, -ad * sa, ad * ca * sb + bd * sa * cb],
            [-bd * cb, 0.0, -bd * sb],
        ]
    )


def camera_angular_velocity(
    omega_s_w: np.ndarray, R_ws: np.ndarray, R_wc: np.ndarray, Rdot_sc: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Eq. (11)-(12) and Remark 1: the camera's angular velocity from the bracket matrix.

    (11)-(12): [omega_c_w]x R_WC = [omega_s_w]x R_WC + R_WS Rdot_SC, hence
    omega_c_w = ( [omega_s_w]x + R_WS Rdot_SC R_WC^-1 )^vee.

    Remark 1: the bracket must be skew-symmetric; its residual max|A + A^T| checks the
    derivation (round-off for a correct one).

    Returns:
        (omega_c_w (3,) [rad/s] in W, the bracket matrix A (3, 3), the residual max|A + A^T|).
    """
    A = skew(omega_s_w) + R_ws @ Rdot_sc @ R_wc.T  # R^-1 = R^T for a rotation
    residual = float(np.max(np.abs(A + A.T)))
    return vee(A), A, residual


def camera_position(p_b_w: np.ndarray, R_wb: np.ndarray, t_bs: np.ndarray) -> np.ndarray:
    """Inside eq. (13): p_c_w = p_b_w + R_WB B_t_C, with B_t_C = B_t_S (section 2)."""
    return p_b_w + R_wb @ t_bs


def camera_velocity(
    v_b_w: np.ndarray, R_wb: np.ndarray, omega_b_b: np.ndarray, t_bs: np.ndarray
) -> np.ndarray:
    """Eq. (13), corrected: v_c_w = v_b_w + R_WB [omega_b_b]x B_t_C [m/s], in W.

    Erratum (13): the angular velocity inside the bracket must be the body-frame one,
    ``omega_b_b`` (d/dt R_WB = R_WB [omega_b_b]x, eq. (2)); the note writes the world-frame
    ``omega_b_w``, which would need the other order, [omega_b_w]x R_WB.
    """
    return v_b_w + R_wb @ np.cross(omega_b_b, t_bs)


def mounted_camera(
    R_wg: np.ndarray, p_g_w: np.ndarray, omega_g_w: np.ndarray, v_g_w: np.ndarray,
    R_gc: np.ndarray, t_gc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Extension of the note: a camera C fixed to the gimbal pitch link G by a mount offset.

    The note's camera frame is the gimbal pitch link G itself. A camera mounted on G with a fixed
    rotation R_GC and offset G_t_C moves rigidly with G, so::

        R_WC = R_WG R_GC,   p_c_w = p_g_w + R_WG G_t_C,
        omega_c_w = omega_g_w,   v_c_w = v_g_w + omega_g_w x (R_WG G_t_C)

    (the last from d/dt (R_WG G_t_C) = [omega_g_w]x R_WG G_t_C, eq. (2)); eq. (14)-(18) then hold
    with C's quantities.

    Returns:
        (R_wc (3, 3), p_c_w (3,) [m], omega_c_w (3,) [rad/s], v_c_w (3,) [m/s]), all in W.
    """
    arm = R_wg @ t_gc
    return R_wg @ R_gc, p_g_w + arm, omega_g_w.copy(), v_g_w + np.cross(omega_g_w, arm)


def point_in_camera(R_wc: np.ndarray, p_c_w: np.ndarray, p_i_w: np.ndarray) -> np.ndarray:
    """Eq. (14): p_i_c = R_WC^-1 (p_i_w - p_c_w) [m]; p_i_w (3,) or (N, 3)."""
    return (np.asarray(p_i_w) - p_c_w) @ R_wc  # row-wise R_WC^T (.)


def point_velocity_in_camera(
    R_wc: np.ndarray,
    omega_c_w: np.ndarray,
    p_c_w: np.ndarray,
    v_c_w: np.ndarray,
    p_i_w: np.ndarray,
    v_i_w: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (15)-(18): velocity of the point relative to C, expressed in C [m/s].

    (18): pdot_i_c = R_WC^-1 [omega_c_w]x (p_c_w - p_i_w) - R_WC^-1 v_c_w,
    using (17) d/dt R_WC^-1 = -R_WC^-1 [omega_c_w]x.

    The note assumes a static point. gimbalpin adds the term ``R_WC^-1 v_i_w`` for a point
    moving with world velocity v_i_w (the d/dt p_i_w term of (14) that (15) drops).

    Args:
        R_wc: (3, 3) camera attitude, C to W.
        omega_c_w: (3,) camera angular velocity in W [rad/s].
        p_c_w: (3,) camera position in W [m].
        v_c_w: (3,) velocity of C's origin in W [m/s].
        p_i_w: (3,) or (N, 3) points in W [m].
        v_i_w: point velocity in W [m/s], (3,) or matching ``p_i_w``; None for a static point.

    Returns:
        pdot_i_c [m/s], shape of ``p_i_w``.
    """
    p = np.asarray(p_i_w, dtype=float)
    rel = p_c_w - p  # (3,) or (N, 3)
    out = np.cross(omega_c_w, rel) @ R_wc - v_c_w @ R_wc
    if v_i_w is not None:
        out = out + np.asarray(v_i_w, dtype=float) @ R_wc
    return out


@dataclass(frozen=True, eq=False)
class HandDerivation:
    """Every intermediate quantity of the note's derivation at one state.

    Attributes:
        roll, pitch, yaw: body Euler angles [rad] (eq. (1)).
        R_ws: (3, 3) stabilizer attitude (eq. (4)).
        omega_s_w: (3,) stabilizer angular velocity in W [rad/s] (eq. (8)).
        R_sc: (3, 3) gimbal rotation (eq. (10)).
        R_wc: (3, 3) camera attitude (eq. (10)).
        bracket: (3, 3) the bracket matrix of eq. (12); ``remark1_residual`` its max|A + A^T|.
        omega_c_w: (3,) camera angular velocity in W [rad/s] (eq. (12)).
        p_c_w: (3,) camera position in W [m]; v_c_w: (3,) its velocity in W [m/s] (eq. (13)).
        p_i_c: point(s) in C [m] (eq. (14)); pdot_i_c: their velocity in C [m/s] (eq. (18)).
    """

    roll: float
    pitch: float
    yaw: float
    R_ws: np.ndarray
    omega_s_w: np.ndarray
    R_sc: np.ndarray
    R_wc: np.ndarray
    bracket: np.ndarray
    remark1_residual: float
    omega_c_w: np.ndarray
    p_c_w: np.ndarray
    v_c_w: np.ndarray
    p_i_c: np.ndarray | None
    pdot_i_c: np.ndarray | None

    @property
    def omega_c_c(self) -> np.ndarray:
        """Camera angular velocity expressed in C [rad/s]: R_WC^T omega_c_w."""
        return self.R_wc.T @ self.omega_c_w

    @property
    def v_c_c(self) -> np.ndarray:
        """Velocity of C's origin expressed in C [m/s]: R_WC^T v_c_w."""
        return self.R_wc.T @ self.v_c_w


def derive(
    state: Any, geometry: Any, p_i_w: Any = None, v_i_w: Any = None
) -> HandDerivation:
    """Run the note's derivation on a state.

    Args:
        state: anything with the :class:`gimbalpin.State` attributes (p_b_w, R_wb, v_b_w,
            omega_b_b, gimbal_yaw = alpha, gimbal_pitch = beta, gimbal_yaw_rate,
            gimbal_pitch_rate).
        geometry: the stabilizer offset B_t_S (3,) expressed in B [m], or an object with
            attributes ``t_bs``, ``R_gc``, ``t_gc`` (:class:`gimbalpin.model.note.NoteGeometry`: the
            offset plus a camera mount on the gimbal pitch link, see :func:`mounted_camera`).
        p_i_w: optional point(s) in W [m], (3,) or (N, 3).
        v_i_w: optional point velocity in W [m/s]; None for the note's static point.

    Returns:
        A :class:`HandDerivation` (its camera quantities are those of the mounted camera).
    """
    if hasattr(geometry, "t_bs"):
        t_bs = np.asarray(geometry.t_bs, dtype=float)
        R_gc = np.asarray(geometry.R_gc, dtype=float)
        t_gc = np.asarray(geometry.t_gc, dtype=float)
    else:
        t_bs, R_gc, t_gc = np.asarray(geometry, dtype=float), np.eye(3), np.zeros(3)
    roll, pitch, yaw = rpy_from_rotation(state.R_wb)                      # eq. (1)
    R_ws = stabilizer_rotation(yaw)                                       # eq. (3)-(4)
    omega_s_w = stabilizer_angular_velocity(roll, pitch, state.omega_b_b)  # eq. (6)-(8)
    alpha, beta = state.gimbal_yaw, state.gimbal_pitch  # the note's symbols
    R_sc = gimbal_rotation(alpha, beta)                                   # eq. (9)-(10)
    R_wc = R_ws @ R_sc                                                    # eq. (10)
    Rdot_sc = gimbal_rotation_rate(alpha, beta, state.gimbal_yaw_rate, state.gimbal_pitch_rate)
    omega_c_w, bracket, residual = camera_angular_velocity(omega_s_w, R_ws, R_wc, Rdot_sc)
    p_c_w = camera_position(state.p_b_w, state.R_wb, t_bs)                # eq. (13)
    v_c_w = camera_velocity(state.v_b_w, state.R_wb, state.omega_b_b, t_bs)
    if np.any(t_gc != 0.0) or np.any(R_gc != np.eye(3)):  # gimbalpin's camera mount extension
        R_wc, p_c_w, omega_c_w, v_c_w = mounted_camera(R_wc, p_c_w, omega_c_w, v_c_w, R_gc, t_gc)
    p_i_c = pdot_i_c = None
    if p_i_w is not None:
        p_i_c = point_in_camera(R_wc, p_c_w, p_i_w)                       # eq. (14)
        pdot_i_c = point_velocity_in_camera(R_wc, omega_c_w, p_c_w, v_c_w, p_i_w, v_i_w)
    return HandDerivation(
        roll=roll, pitch=pitch, yaw=yaw, R_ws=R_ws, omega_s_w=omega_s_w, R_sc=R_sc, R_wc=R_wc,
        bracket=bracket, remark1_residual=residual, omega_c_w=omega_c_w, p_c_w=p_c_w,
        v_c_w=v_c_w, p_i_c=p_i_c, pdot_i_c=pdot_i_c,
    )
