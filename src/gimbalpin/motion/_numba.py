"""The compiled kernels of the accelerator (numba; imported only by :mod:`.kernels`).

Each kernel is one pass over its arrays, with the arithmetic of the numpy code it replaces
written in the same order; it writes into arrays the caller allocated (and checked for shape
and type). The points' kernels also check, in the same pass, that every coordinate they read is
finite (``abs(x) < inf``, false for NaN and both infinities: an AND over the pass, which the
compiler vectorizes with the rest) and return the verdict; the caller then names the first bad
point (:func:`gimbalpin.inputs.raise_non_finite_points`). No ``fastmath`` reordering: the
points' kernels only let the compiler contract a product and a sum into one fused multiply-add
(``fastmath={"contract"}``: one rounding instead of two, as OpenBLAS does in numpy's product),
and the flow's kernel not even that, so that it equals the numpy code to the last bit.

Rows, (N, 3), are passed as their flat (3N,) view: indexed ``x[3k + i]`` the compiler sees the
stride of 3 and vectorizes the loop (interleaved loads and stores), which it does not for a 2-D
``pts[k, i]`` (whose strides it only knows at run time): 0.9 against 1.5 ns a point in cache.

Compiled code is cached on disk (``cache=True``: numba's ``NUMBA_CACHE_DIR``, else
``__pycache__`` beside this file, else the user's cache directory). Where no cache directory is
usable, or a cached file cannot be read or written, the kernels are compiled in memory instead
(:class:`_Kernel`): slower first calls, never an error.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

__all__ = ["batch_points", "columns", "flow_total", "rows"]

_POINTS = {"nogil": True, "fastmath": {"contract"}}


class _Kernel:
    """A compiled kernel that falls back from the on-disk cache to compiling in memory.

    numba raises where no cache directory is usable (a RuntimeError when the kernel is
    defined) and where a cached file cannot be read or saved (on the first call); either way
    the kernel is then compiled without the cache, once per process.
    """

    def __init__(self, fn: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func, self._options = fn, options
        try:
            self._compiled = njit(cache=True, **options)(fn)
            self.cached = True
        except RuntimeError:  # "cannot cache function ...: no locator available"
            self._compiled = njit(**options)(fn)
            self.cached = False

    def __call__(self, *args: Any) -> Any:
        try:
            return self._compiled(*args)
        except Exception:
            if not self.cached:
                raise
            self._compiled, self.cached = njit(**self._options)(self.py_func), False
            return self._compiled(*args)


def _kernel(**options: Any) -> Callable[[Callable[..., Any]], _Kernel]:
    def wrap(fn: Callable[..., Any]) -> _Kernel:
        return _Kernel(fn, options)

    return wrap


@njit(inline="always", cache=False)
def _nine(M):  # noqa: D103 - M's entries, row by row, as scalars the loop keeps in registers
    return M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2], M[2, 0], M[2, 1], M[2, 2]


@_kernel(**_POINTS)
def rows(x, u, p, M, R, v, out):  # noqa: D417 - the arrays are the caller's
    """out[3k + i] = (M (x[3k:3k+3] - p) - v [+ R^T u[3k:3k+3]])[i], rows given flat (3N,).

    u: the points' velocities, flat like x, or None for static points (R is then unused):
    numba compiles the two cases apart and drops the velocity's branch from the static one.
    Returns 0, or 1 | 2: a position | a velocity that is not finite.
    """
    inf = np.inf
    p0, p1, p2 = p[0], p[1], p[2]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = _nine(M)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _nine(R)
    v0, v1, v2 = v[0], v[1], v[2]
    finite_p = finite_u = True
    for k in range(x.shape[0] // 3):
        i = 3 * k
        a, b, c = x[i], x[i + 1], x[i + 2]
        finite_p &= (abs(a) < inf) & (abs(b) < inf) & (abs(c) < inf)
        d0, d1, d2 = a - p0, b - p1, c - p2
        o0 = (m00 * d0 + m01 * d1 + m02 * d2) - v0
        o1 = (m10 * d0 + m11 * d1 + m12 * d2) - v1
        o2 = (m20 * d0 + m21 * d1 + m22 * d2) - v2
        if u is not None:  # pruned where u is None: two specialisations of one source
            e, f, g = u[i], u[i + 1], u[i + 2]
            finite_u &= (abs(e) < inf) & (abs(f) < inf) & (abs(g) < inf)
            o0, o1, o2 = (o0 + (r00 * e + r10 * f + r20 * g), o1 + (r01 * e + r11 * f + r21 * g),
                          o2 + (r02 * e + r12 * f + r22 * g))
        out[i], out[i + 1], out[i + 2] = o0, o1, o2
    return (0 if finite_p else 1) | (0 if finite_u else 2)


@_kernel(**_POINTS)
def columns(pts, vel, p, M, R, v, out):  # noqa: D417
    """out[:, k] = M (pts[:, k] - p) - v [+ R^T vel[:, k]] for (3, N) structures of arrays.

    vel: (3, N) velocities, or None for static points (as :func:`rows`). Returns the verdict
    of :func:`rows`.
    """
    inf = np.inf
    p0, p1, p2 = p[0], p[1], p[2]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = _nine(M)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _nine(R)
    v0, v1, v2 = v[0], v[1], v[2]
    x, y, z = pts[0], pts[1], pts[2]
    ox, oy, oz = out[0], out[1], out[2]
    finite_p = finite_u = True
    for k in range(x.shape[0]):
        a, b, c = x[k], y[k], z[k]
        finite_p &= (abs(a) < inf) & (abs(b) < inf) & (abs(c) < inf)
        d0, d1, d2 = a - p0, b - p1, c - p2
        o0 = (m00 * d0 + m01 * d1 + m02 * d2) - v0
        o1 = (m10 * d0 + m11 * d1 + m12 * d2) - v1
        o2 = (m20 * d0 + m21 * d1 + m22 * d2) - v2
        if vel is not None:
            e, f, g = vel[0, k], vel[1, k], vel[2, k]
            finite_u &= (abs(e) < inf) & (abs(f) < inf) & (abs(g) < inf)
            o0, o1, o2 = (o0 + (r00 * e + r10 * f + r20 * g), o1 + (r01 * e + r11 * f + r21 * g),
                          o2 + (r02 * e + r12 * f + r22 * g))
        ox[k], oy[k], oz[k] = o0, o1, o2
    return (0 if finite_p else 1) | (0 if finite_u else 2)


@_kernel(nogil=True)
def batch_points(RT, p, w, v, x, u, velocity, out):  # noqa: D417
    """Each state's point in its own frame F (:func:`gimbalpin.point_position`, N states).

    State k's point is x[3j:3j+3], j = k (one point per state) or 0 (one for all, x (3,));
    d = x_j - p[:, k]; ``out[3k + i]`` = (R_k^T d)_i, or for ``velocity``
    (R_k^T (d x omega_k - v_k [+ u_j]))_i, u the points' velocities (flat like x; empty for
    static points). RT (3, 3, N) with RT[i, l, k] = R_k[l, i]; p, w = omega_f_w, v = v_f_w
    (3, N): :class:`~gimbalpin.motion.batch.BatchFrame`'s arrays. The numpy code's operations
    in its order, not even contracted: the same bits. Returns 0, or 1 | 2 as rows.
    """
    inf = np.inf
    n = p.shape[1]
    sx = 3 if x.shape[0] > 3 else 0
    su = 3 if u.shape[0] > 3 else 0
    moving = u.shape[0] > 0
    finite_p = finite_u = True
    for k in range(n):
        i = sx * k
        a, b, c = x[i], x[i + 1], x[i + 2]
        finite_p &= (abs(a) < inf) & (abs(b) < inf) & (abs(c) < inf)
        r0, r1, r2 = a - p[0, k], b - p[1, k], c - p[2, k]
        if velocity:
            w0, w1, w2 = w[0, k], w[1, k], w[2, k]
            r0, r1, r2 = r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0
            r0, r1, r2 = r0 - v[0, k], r1 - v[1, k], r2 - v[2, k]
            if moving:
                j = su * k
                e, f, g = u[j], u[j + 1], u[j + 2]
                finite_u &= (abs(e) < inf) & (abs(f) < inf) & (abs(g) < inf)
                r0, r1, r2 = r0 + e, r1 + f, r2 + g
        o = 3 * k
        out[o] = RT[0, 0, k] * r0 + RT[0, 1, k] * r1 + RT[0, 2, k] * r2
        out[o + 1] = RT[1, 0, k] * r0 + RT[1, 1, k] * r1 + RT[1, 2, k] * r2
        out[o + 2] = RT[2, 0, k] * r0 + RT[2, 1, k] * r1 + RT[2, 2, k] * r2
    return (0 if finite_p else 1) | (0 if finite_u else 2)


@_kernel(nogil=True, error_model="numpy")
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

