"""Rotations, once: quaternion <-> matrix and roll-pitch-yaw (ZYX) <-> matrix, for one or N.

Pure maps on already validated numbers (validation: :mod:`gimbalpin.checks.values`). Conventions
(README, "Frames and conventions"): quaternions are [x, y, z, w] (Pinocchio's ``coeffs()``
order; MAVLink and PX4 logs are w-first and are reordered where they are read), unit norm; a
rotation R_ab takes B coordinates to A; roll-pitch-yaw is R = Rz(yaw) Ry(pitch) Rx(roll)
(the note's eq. (1), Pinocchio's ``pin.rpy.rpyToMatrix``), pitch in [-pi/2, pi/2].

The routes in :mod:`gimbalpin.routes` keep their own derivations on purpose (independent
checks); everything else goes through here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["matrices_from_quaternions", "matrices_from_rpy", "matrix_from_quaternion",
           "matrix_from_rpy", "quaternion_xyzw", "quaternions_xyzw", "rpy_from_matrices",
           "matrices_from_rotation_vectors", "rpy_from_matrix", "slerp_xyzw", "wxyz", "xyzw"]


def quaternion_xyzw(R: Any) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of one rotation given as rows of floats, w >= 0.

    Shepperd's method: the scalar form of :func:`quaternions_xyzw` (the same branches and
    formulas), about twice as fast as ``pin.Quaternion(R)`` from Python (it is on the hot
    path: every state's free-flyer configuration). Of q and -q (one rotation) the one with
    w >= 0 is returned, so that equal rotations give equal numbers.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    t = r00 + r11 + r22
    if t >= r00 and t >= r11 and t >= r22:
        s = 2.0 * math.sqrt(1.0 + t)
        return (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s  # w > 0 here
    if r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = 0.25 * s, (r10 + r01) / s, (r20 + r02) / s, (r21 - r12) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r22 - r00)
        q = (r01 + r10) / s, 0.25 * s, (r21 + r12) / s, (r02 - r20) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def quaternions_xyzw(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions [x, y, z, w] of (N, 3, 3) rotations (Shepperd's method), w >= 0."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R, axis1=1, axis2=2)
    d = np.stack([t, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = np.argmax(d, axis=1)
    q = np.empty((len(R), 4))
    for case in range(4):
        m = k == case
        if not m.any():
            continue
        r = R[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + t[m])
            q[m] = np.column_stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                    (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s])
        else:
            i = case - 1
            j, k2 = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k2, k2])
            out = np.empty((int(m.sum()), 4))
            out[:, i] = 0.25 * s
            out[:, j] = (r[:, j, i] + r[:, i, j]) / s
            out[:, k2] = (r[:, k2, i] + r[:, i, k2]) / s
            out[:, 3] = (r[:, k2, j] - r[:, j, k2]) / s
            q[m] = out
    return np.where(q[:, 3:] < 0, -q, q)


def matrices_from_quaternions(q_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of (N, 4) quaternions [x, y, z, w] (normalised here first)."""
    q = np.asarray(q_xyzw, dtype=float)
    x, y, z, w = (q / np.linalg.norm(q, axis=1)[:, None]).T
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_from_quaternion(q_xyzw: Any) -> np.ndarray:
    """(3, 3) rotation of one quaternion [x, y, z, w] (normalised here first)."""
    return matrices_from_quaternions(np.asarray(q_xyzw, dtype=float).reshape(1, 4))[0]


def matrices_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """(N, 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) of (N, 3) [roll, pitch, yaw] [rad] (eq. (1))."""
    a = np.asarray(rpy, dtype=float)
    cr, sr = np.cos(a[:, 0]), np.sin(a[:, 0])
    cp, sp = np.cos(a[:, 1]), np.sin(a[:, 1])
    cy, sy = np.cos(a[:, 2]), np.sin(a[:, 2])
    R = np.empty((len(a), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def matrix_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) of one attitude [rad] (:func:`matrices_from_rpy`)."""
    return matrices_from_rpy(np.array([[roll, pitch, yaw]], dtype=float))[0]


def rpy_from_matrices(R: np.ndarray) -> np.ndarray:
    """(N, 3) [roll, pitch, yaw] [rad] of (N, 3, 3) rotations, pitch in [-pi/2, pi/2].

    At pitch = +-pi/2 only yaw - roll (or yaw + roll) is defined; roll is then 0.
    """
    R = np.asarray(R, dtype=float)
    pitch = np.arctan2(-R[:, 2, 0], np.hypot(R[:, 2, 1], R[:, 2, 2]))
    cp = np.hypot(R[:, 0, 0], R[:, 1, 0])
    lock = cp < 1e-12
    roll = np.where(lock, 0.0, np.arctan2(R[:, 2, 1], R[:, 2, 2]))
    yaw = np.where(lock, np.arctan2(-R[:, 0, 1], R[:, 1, 1]), np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    return np.column_stack([roll, pitch, yaw])


def rpy_from_matrix(R: Any) -> np.ndarray:
    """(3,) [roll, pitch, yaw] [rad] of one (3, 3) rotation (:func:`rpy_from_matrices`)."""
    return rpy_from_matrices(np.asarray(R, dtype=float).reshape(1, 3, 3))[0]


def wxyz(q_xyzw: Any) -> np.ndarray:
    """Quaternions [x, y, z, w] (..., 4) reordered w first (MAVLink, PX4): (..., 4)."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def xyzw(q_wxyz: Any) -> np.ndarray:
    """Quaternions [w, x, y, z] (..., 4) (MAVLink, PX4) reordered w last: (..., 4)."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def slerp_xyzw(q_a: np.ndarray, q_b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical interpolation from q_a to q_b (each (N, 4) [x, y, z, w]) at fractions u (N,).

    Each pair is normalised and taken the short way (q and -q are one rotation); u is clipped
    to [0, 1]. Where the two are within 1e-9 rad of each other the chord is used (then
    normalised), which is the arc to rounding. Returns (N, 4) unit quaternions.
    """
    a = np.asarray(q_a, dtype=float)
    b = np.asarray(q_b, dtype=float)
    a = a / np.linalg.norm(a, axis=1)[:, None]
    b = b / np.linalg.norm(b, axis=1)[:, None]
    d = np.einsum("ij,ij->i", a, b)
    b = np.where((d < 0)[:, None], -b, b)
    d = np.abs(d)
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    theta = np.arccos(np.minimum(d, 1.0))
    sin_t = np.sin(theta)
    near = sin_t < 1e-9
    safe = np.where(near, 1.0, sin_t)
    wa = np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    wb = np.where(near, u, np.sin(u * theta) / safe)
    q = wa[:, None] * a + wb[:, None] * b
    return q / np.linalg.norm(q, axis=1)[:, None]


def matrices_from_rotation_vectors(phi: np.ndarray) -> np.ndarray:
    """(N, 3, 3) exp([phi]x) of rotation vectors phi (N, 3) [rad] (Rodrigues' formula).

    sin(t)/t and (1 - cos t)/t^2 by their series below t = 1e-4 (exact to rounding there).
    """
    phi = np.asarray(phi, dtype=float)
    t2 = np.einsum("ni,ni->n", phi, phi)
    t = np.sqrt(t2)
    small = t < 1e-4
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / t)
        b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / t2)
    K = np.zeros((len(phi), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -phi[:, 2], phi[:, 1], -phi[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = phi[:, 2], -phi[:, 1], phi[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
