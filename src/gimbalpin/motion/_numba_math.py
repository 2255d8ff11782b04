"""Elementary functions the compiler vectorises, for the batch path's compiled pass (numba).

libm's ``atan2`` is a call the compiler cannot vectorise (about 20 ns a state here, with
two or three per state in the configuration core); :func:`atan2` is fdlibm's ``atan``
(its reduction to [0, 7/16) and its polynomial) written without branches, so that a loop over
states that calls it runs vectorised. Within 2 ulp of numpy's ``arctan2`` for finite inputs
(tested), with its signs: ``atan2(+-0, x < 0) = +-pi``, ``atan2(+-0, +0) = +-0``; NaN gives NaN.
Angles [rad].
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["atan2"]

_PI = 3.14159265358979311600e+00
_PI_2 = 1.57079632679489655800e+00
_PI_2_LO = 6.12323399573676603587e-17
_ATAN_HALF, _ATAN_HALF_LO = 4.63647609000806093515e-01, 2.26987774529616870924e-17
_ATAN_ONE, _ATAN_ONE_LO = 7.85398163397448278999e-01, 3.06161699786838301793e-17


@njit(inline="always", error_model="numpy")
def atan2(y, x):  # noqa: D417
    """The angle [rad] of (x, y) in (-pi, pi] (module docstring)."""
    ax, ay = abs(x), abs(y)
    big = ay > ax
    hi = ay if big else ax
    lo = ax if big else ay
    t = lo / (1.0 if hi == 0.0 else hi)  # in [0, 1]
    mid = t >= 0.4375
    top = t >= 0.6875
    # fdlibm: t in [7/16, 11/16): atan(1/2) + atan((2t - 1) / (2 + t)); [11/16, 1]: atan(1) + ..
    num = (t - 1.0) if top else ((2.0 * t - 1.0) if mid else t)
    den = (t + 1.0) if top else ((2.0 + t) if mid else 1.0)
    r = num / den
    base = _ATAN_ONE if top else (_ATAN_HALF if mid else 0.0)
    base_lo = _ATAN_ONE_LO if top else (_ATAN_HALF_LO if mid else 0.0)
    z = r * r
    w = z * z
    s1 = z * (3.33333333333329318027e-01 + w * (1.42857142725034663711e-01 + w * (
        9.09088713343650656196e-02 + w * (6.66107313738753120669e-02 + w * (
            4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))))
    s2 = w * (-1.99999999998764832476e-01 + w * (-1.11111104054623557880e-01 + w * (
        -7.69187620504482999495e-02 + w * (-5.83357013379057348645e-02
                                           + w * -3.65315727442169155270e-02))))
    a = base - ((r * (s1 + s2) - base_lo) - r)
    a = (_PI_2 - (a - _PI_2_LO)) if big else a
    neg_x = x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0)
    a = (_PI - a) if neg_x else a
    a = math.copysign(a, y)
    return a if (x == x and y == y) else x + y
