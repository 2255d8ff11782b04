"""The compiled kernels of the accelerator (numba; imported only by :mod:`.kernels`).

Each kernel is one pass over its arrays, with the arithmetic of the numpy code it replaces
written in the same order; it writes into arrays the caller allocated (and checked: every
input is validated before a kernel sees it). No ``fastmath`` reordering: the points' kernels
only let the compiler contract a product and a sum into one fused multiply-add
(``fastmath={"contract"}``: one rounding instead of two, as OpenBLAS does in numpy's product),
and the flow's kernel not even that, so that it equals the numpy code to the last bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["affine_columns", "affine_rows", "flow_total"]


@njit(cache=True, nogil=True, fastmath={"contract"})
def affine_rows(pts, p, M, v, out):  # noqa: D417 - the arrays are the caller's
    """out[k] = M (pts[k] - p) - v for (N, 3) rows (the origin subtracted first)."""
    p0, p1, p2 = p[0], p[1], p[2]
    m00, m01, m02 = M[0, 0], M[0, 1], M[0, 2]
    m10, m11, m12 = M[1, 0], M[1, 1], M[1, 2]
    m20, m21, m22 = M[2, 0], M[2, 1], M[2, 2]
    v0, v1, v2 = v[0], v[1], v[2]
    for k in range(pts.shape[0]):
        d0 = pts[k, 0] - p0
        d1 = pts[k, 1] - p1
        d2 = pts[k, 2] - p2
        out[k, 0] = (m00 * d0 + m01 * d1 + m02 * d2) - v0
        out[k, 1] = (m10 * d0 + m11 * d1 + m12 * d2) - v1
        out[k, 2] = (m20 * d0 + m21 * d1 + m22 * d2) - v2


@njit(cache=True, nogil=True, fastmath={"contract"})
def affine_columns(pts, p, M, v, out):  # noqa: D417
    """out[:, k] = M (pts[:, k] - p) - v for a (3, N) structure of arrays."""
    p0, p1, p2 = p[0], p[1], p[2]
    m00, m01, m02 = M[0, 0], M[0, 1], M[0, 2]
    m10, m11, m12 = M[1, 0], M[1, 1], M[1, 2]
    m20, m21, m22 = M[2, 0], M[2, 1], M[2, 2]
    v0, v1, v2 = v[0], v[1], v[2]
    x, y, z = pts[0], pts[1], pts[2]
    ox, oy, oz = out[0], out[1], out[2]
    for k in range(x.shape[0]):
        d0 = x[k] - p0
        d1 = y[k] - p1
        d2 = z[k] - p2
        ox[k] = (m00 * d0 + m01 * d1 + m02 * d2) - v0
        oy[k] = (m10 * d0 + m11 * d1 + m12 * d2) - v1
        oz[k] = (m20 * d0 + m21 * d1 + m22 * d2) - v2


@njit(cache=True, nogil=True, error_model="numpy")
def flow_total(depth, col_x, col_a, col_b, col_c, row_y, row_c, row_d, row_e, out):  # noqa: D417
    """The flow of every pixel (:mod:`gimbalpin.sensor.flow`), one pass; out (H, W, 2).

    Per pixel, in float64 whatever the depth's dtype: w = 1 / Z (NaN unless 0 < w < inf),
    udot = col_a[j] w + (col_b[j] + y_i col_c[j]), vdot = row_c[i] w + (row_d[i] + x_j row_e[i]),
    the order of the numpy code's operations. Each row is computed into two row buffers (a loop
    the compiler vectorizes) and then interleaved into the output (a second vectorized loop):
    1.5x a copy of the bytes, where one loop storing (u, v) pairs ran scalar at 5x.
    """
    nan = np.nan
    inf = np.inf
    H, W = depth.shape
    ub = np.empty(W)
    vb = np.empty(W)
    flat = out.reshape(-1)
    for i in range(H):
        y = row_y[i]
        rc, rd, re = row_c[i], row_d[i], row_e[i]
        z = depth[i]
        for j in range(W):
            w = 1.0 / np.float64(z[j])
            w = w if (w > 0.0) & (w < inf) else nan
            ub[j] = col_a[j] * w + (col_b[j] + y * col_c[j])
            vb[j] = rc * w + (rd + col_x[j] * re)
        base = 2 * W * i
        for j in range(W):
            flat[base + 2 * j] = ub[j]
            flat[base + 2 * j + 1] = vb[j]
