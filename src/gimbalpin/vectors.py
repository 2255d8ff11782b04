"""Vectors on components, once: the dot and cross products every floor shares.

A vector is three components ``(x, y, z)``: floats for one state, or (N,) arrays for N (the
same code runs on both, as the configuration core does: :mod:`gimbalpin.numerics`); a (3,) or
(3, N) numpy array indexes the same way. Written out by hand because numpy's ``cross`` and
``dot`` cost microseconds of set-up on these small shapes, more than the arithmetic.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Vec", "cross", "dot"]

#: Three components: floats, or (N,) arrays.
Vec = tuple[Any, Any, Any]


def dot(a: Any, b: Any) -> Any:
    """A . b: a float, or (N,) for components that are (N,) arrays."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Any, b: Any) -> Vec:
    """A x b as three components (a tuple; ``np.array`` of it for an array)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
