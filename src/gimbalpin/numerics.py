"""Numeric backends: the same arithmetic on floats (one state) and on arrays (N states).

The configuration core (:mod:`gimbalpin.configuration`) is written once as straight-line
arithmetic on vector components; each component is a float for one state (run with
:data:`SCALAR`: Python's :mod:`math`, no numpy call per operation, fast for the single-state
paths) or an (N,) array for N states (run with :data:`ARRAY`: numpy, fast for many). A
:class:`Numerics` supplies the few functions that differ. The batch path's compiled pass runs
the same functions once more, on one state's floats inside a numba loop, with a namespace of
compiled functions of these names (:mod:`gimbalpin.motion._numba_batch`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ARRAY", "SCALAR", "Numerics"]


@dataclass(frozen=True)
class Numerics:
    """The functions that differ between floats and arrays.

    Attributes:
        sqrt, atan2, abs, cos, sin: the elementwise functions.
        where: ``where(cond, a, b)``: a where cond is true, else b.
        rint: round half to even.
        isnan: true where NaN.
        clip: ``clip(x, lo, hi)``: x limited to [lo, hi].
        first_true: index of the first true element of a condition (0 for a true scalar),
            or None.
    """

    sqrt: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    abs: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    where: Callable[[Any, Any, Any], Any]
    rint: Callable[[Any], Any]
    isnan: Callable[[Any], Any]
    clip: Callable[[Any, Any, Any], Any]
    first_true: Callable[[Any], int | None]


def _first_scalar(cond: Any) -> int | None:
    return 0 if cond else None


def _first_array(cond: Any) -> int | None:
    idx = np.flatnonzero(cond)
    return int(idx[0]) if idx.size else None


def _where_scalar(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _clip_scalar(x: Any, lo: Any, hi: Any) -> Any:
    return min(max(x, lo), hi)


SCALAR = Numerics(sqrt=math.sqrt, atan2=math.atan2, abs=abs, cos=math.cos, sin=math.sin,
                 where=_where_scalar, rint=round, isnan=math.isnan, clip=_clip_scalar,
                 first_true=_first_scalar)
ARRAY = Numerics(sqrt=np.sqrt, atan2=np.arctan2, abs=np.abs, cos=np.cos, sin=np.sin,
                where=np.where, rint=np.rint, isnan=np.isnan, clip=np.clip,
                first_true=_first_array)
