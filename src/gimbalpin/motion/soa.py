"""Vectors and rotations of N states stored "structure of arrays", for the batch path.

A vector field is a (3, N) array, each row contiguous over the states; a rotation is its three
columns, each a (3, N) array. Products with the rig's constant matrices skip zero entries and
do not multiply by +-1 (every multiplication is a pass over N numbers).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .. import vectors

__all__ = ["Cols", "apply_const", "cross", "dot", "rotate", "solve2", "vec_const"]

Cols = tuple[np.ndarray, np.ndarray, np.ndarray]


def apply_const(cols: Cols, M: np.ndarray) -> Cols:
    """Columns of R @ M for a constant (3, 3) M (skipping zero and unit entries)."""
    if np.array_equal(M, np.eye(3)):
        return cols
    out = []
    for k in range(3):
        acc = None
        for i in range(3):
            m = M[i, k]
            if m == 0.0:
                continue
            term = cols[i] if m == 1.0 else (-cols[i] if m == -1.0 else cols[i] * m)
            acc = term.copy() if acc is None else acc + term
        out.append(acc if acc is not None else np.zeros_like(cols[0]))
    return out[0], out[1], out[2]


def vec_const(cols: Cols, t: np.ndarray) -> np.ndarray:
    """R @ t for a constant (3,) t, shape (3, N)."""
    acc = None
    for i in range(3):
        if t[i] != 0.0:
            term = cols[i] * t[i]
            acc = term if acc is None else acc + term
    return acc if acc is not None else np.zeros_like(cols[0])


def rotate(cols: Cols, axis: np.ndarray, c: Any, s: Any) -> Cols:
    """Columns of R @ Rot(axis, q) given c = cos q, s = sin q, each (N,) (or a scalar)."""
    k = int(np.flatnonzero(np.abs(axis) > 0.5)[0]) if np.count_nonzero(axis) == 1 else -1
    if k >= 0:  # a coordinate axis, +1 or -1
        sign = float(np.sign(axis[k]))
        i, j = (k + 1) % 3, (k + 2) % 3
        ss = s * sign
        ci = cols[i] * c + cols[j] * ss
        cj = cols[j] * c - cols[i] * ss
        out = [cols[0], cols[1], cols[2]]
        out[i], out[j] = ci, cj
        return out[0], out[1], out[2]
    K = pin.skew(axis)
    a, b = apply_const(cols, K), apply_const(cols, K @ K)
    one_c = 1.0 - c
    return (cols[0] + s * a[0] + one_c * b[0], cols[1] + s * a[1] + one_c * b[1],
            cols[2] + s * a[2] + one_c * b[2])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product a x b of (3, N) arrays, a (3,) with a (3, N), or two (3,).

    :func:`gimbalpin.vectors.cross` (the one hand-written cross product) as an array.
    """
    return np.array(vectors.cross(a, b))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (3, N) arrays (or a (3,) constant), shape (N,)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def solve2(A: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """X with A x = b for a (2, 2) A (Cramer's rule; the caller has checked det A != 0)."""
    (a00, a01), (a10, a11) = A.tolist()
    b0, b1 = b.tolist()
    det = a00 * a11 - a01 * a10
    return (b0 * a11 - a01 * b1) / det, (a00 * b1 - b0 * a10) / det
