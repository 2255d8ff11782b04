"""Paden and Kahan's subproblems 1 and 2, once, for the stabilizer and for the aim.

Written on vector components with numerics (:mod:`gimbalpin.numerics`), so that the same
arithmetic runs on floats (one state) and on (N,) arrays (N states): the levelling solve
(:mod:`.levelling`) and the aim's closed-form seed (:mod:`gimbalpin.sensor.aim_solve`) both
call it. Vectors are 3-tuples of components; axes are unit vectors.

* **Subproblem 1** (:func:`angle_about`): the angle about an axis w that turns u onto v (their
  parts orthogonal to w): atan2(w . (u x v), u . v - (w . u)(w . v)).
* **Subproblem 2** (:func:`two_cones`): the vectors c with w1 . c = d1, w2 . c = d2 and
  |c| = 1: c = alpha w1 + beta w2 + gamma (w1 x w2), gamma = +-sqrt(gamma2), none when
  gamma2 < 0 (the cones do not meet).
"""

from __future__ import annotations

from typing import Any

from ..numerics import Numerics
from ..vectors import Vec, dot

__all__ = ["angle_about", "two_cones"]


def angle_about(w: Vec, u: Vec, v: Vec, xp: Numerics) -> tuple[Any, Any, Any]:
    """Subproblem 1: (angle [rad], its cos, its sin) about the unit axis w turning u onto v.

    Where u or v is along w the angle is undefined: 0 (cos 1, sin 0) is returned.
    """
    w0, w1, w2 = w
    u0, u1, u2 = u
    v0, v1, v2 = v
    y = w0 * (u1 * v2 - u2 * v1) + w1 * (u2 * v0 - u0 * v2) + w2 * (u0 * v1 - u1 * v0)
    x = dot(u, v) - dot(w, u) * dot(w, v)
    r = xp.sqrt(x * x + y * y)
    zero = r == 0.0
    r = xp.where(zero, 1.0, r)
    return xp.atan2(y, x), xp.where(zero, 1.0, x / r), y / r


def two_cones(w1: Vec, w2: Vec, d1: Any, d2: Any) -> tuple[Vec, Vec, Any]:
    """Subproblem 2: (c0, n, gamma2) with the solutions c = c0 +- sqrt(gamma2) n (module doc).

    Args:
        w1: the first unit axis (a constant or per-state components).
        w2: the second, not parallel to w1.
        d1: w1 . c.
        d2: w2 . c.

    Returns:
        c0 = alpha w1 + beta w2, n = w1 x w2, and gamma2 (negative: no solution).
    """
    c12 = dot(w1, w2)
    den = 1.0 - c12 * c12
    alpha = (d1 - c12 * d2) / den
    beta = (d2 - c12 * d1) / den
    c0 = (alpha * w1[0] + beta * w2[0], alpha * w1[1] + beta * w2[1],
          alpha * w1[2] + beta * w2[2])
    n = (w1[1] * w2[2] - w1[2] * w2[1], w1[2] * w2[0] - w1[0] * w2[2],
         w1[0] * w2[1] - w1[1] * w2[0])
    gamma2 = (1.0 - dot(c0, c0)) / dot(n, n)
    return c0, n, gamma2
