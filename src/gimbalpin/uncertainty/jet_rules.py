"""numpy's functions on jets (:mod:`.jet`): the chain rule of each, and the core's numerics.

Imported by every module that computes on jets (it registers the rules with :class:`.jet.Jet`);
:data:`JET` is the configuration core's :class:`~gimbalpin.numerics.Numerics` on jets.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..numerics import Numerics, _first_array
from .jet import _FUNCTIONS, _UFUNCS, Jet, _e, _grow, _jet, _shape, _tag, base

__all__ = ["JET", "column_stack", "concatenate", "matmul", "stack", "where"]


def _top(*args: Any) -> int:
    return max(_tag(a) for a in args)


def _split(x: Any, tag: int) -> tuple[Any, Any]:
    """(value, der or None) of ``x`` at level ``tag`` (None: a constant there)."""
    if _tag(x) == tag:
        return x.val, x.der
    return x, None


def _unary(f: Any, df: Any) -> Any:
    def rule(x: Any) -> Any:
        if not isinstance(x, Jet):
            return f(x)
        v = x.val
        return _jet(f(v), _e(df(v)) * x.der, x.tag)
    return rule


def _arctan2(y: Any, x: Any) -> Any:
    tag = _top(y, x)
    (yv, yd), (xv, xd) = _split(y, tag), _split(x, tag)
    v = np.arctan2(yv, xv)
    r2 = xv * xv + yv * yv
    der = 0.0
    if yd is not None:
        der = _e(xv / r2) * yd
    if xd is not None:
        der = der - _e(yv / r2) * xd
    return _jet(v, _grow(der, v), tag)


def _hypot(a: Any, b: Any) -> Any:
    tag = _top(a, b)
    (av, ad), (bv, bd) = _split(a, tag), _split(b, tag)
    h = np.hypot(av, bv)
    der = 0.0
    if ad is not None:
        der = _e(av / h) * ad
    if bd is not None:
        der = der + _e(bv / h) * bd
    return _jet(h, _grow(der, h), tag)


def _binary(name: str) -> Any:
    """A binary ufunc on jets by the operator methods (never numpy's, which would dispatch back)."""
    def rule(a: Any, b: Any) -> Any:
        if _tag(a) >= _tag(b):
            return getattr(a, f"__{name}__")(b)
        return getattr(b, f"__r{name}__")(a)
    return rule


def _pick(choose: Any) -> Any:
    """Maximum / minimum: the chosen operand's value and derivative."""
    def rule(a: Any, b: Any) -> Any:
        return where(choose(base(a), base(b)), a, b)
    return rule


def _compare(op: Any) -> Any:
    return lambda a, b: op(base(a), base(b))


def _abs(x: Any) -> Any:
    b = base(x)
    if type(b) is np.float64:  # one number: the branch itself (np.where's value and der)
        return -x if b < 0 else x
    return where(b < 0, -x, x)


_UFUNCS.update({
    np.add: _binary("add"),
    np.subtract: _binary("sub"),
    np.multiply: _binary("mul"),
    np.true_divide: _binary("truediv"),
    np.negative: lambda x: -x,
    np.positive: lambda x: x,
    np.square: lambda x: x * x,
    np.sqrt: _unary(np.sqrt, lambda v: 0.5 / np.sqrt(v)),
    np.sin: _unary(np.sin, np.cos),
    np.cos: _unary(np.cos, lambda v: -np.sin(v)),
    np.tan: _unary(np.tan, lambda v: 1.0 / np.cos(v) ** 2),
    np.exp: _unary(np.exp, np.exp),
    np.log: _unary(np.log, lambda v: 1.0 / v),
    np.arctan: _unary(np.arctan, lambda v: 1.0 / (1.0 + v * v)),
    np.arcsin: _unary(np.arcsin, lambda v: 1.0 / np.sqrt(1.0 - v * v)),
    np.arccos: _unary(np.arccos, lambda v: -1.0 / np.sqrt(1.0 - v * v)),
    np.arctan2: _arctan2,
    np.hypot: _hypot,
    np.absolute: _abs,
    np.maximum: _pick(np.greater_equal),
    np.minimum: _pick(np.less_equal),
    np.isfinite: lambda x: np.isfinite(base(x)) & np.all(np.isfinite(base(x.der)), axis=-1)
    if isinstance(x, Jet) else np.isfinite(x),
    np.isnan: lambda x: np.isnan(base(x)),
    np.less: _compare(np.less),
    np.less_equal: _compare(np.less_equal),
    np.greater: _compare(np.greater),
    np.greater_equal: _compare(np.greater_equal),
    np.equal: _compare(np.equal),
    np.not_equal: _compare(np.not_equal),
    np.rint: lambda x: np.rint(base(x)),
})


def where(cond: Any, a: Any, b: Any) -> Any:
    """``np.where`` on jets: the value and derivatives of the branch chosen elementwise."""
    cond = base(cond)
    tag = _top(a, b)
    if tag == 0:
        return np.where(cond, a, b)
    if (type(cond) is bool or type(cond) is np.bool_) and _tag(a) == _tag(b) \
            and _shape(a) == _shape(b):  # one condition, two jets alike: the branch itself
        return a if cond else b
    (av, ad), (bv, bd) = _split(a, tag), _split(b, tag)
    v = where(cond, av, bv)
    k = (a if _tag(a) == tag else b).k
    zero = np.zeros((1,) * np.ndim(cond) + (k,))
    ad = zero if ad is None else ad
    bd = zero if bd is None else bd
    return _jet(v, where(np.asarray(cond)[..., None], ad, bd), tag)


def _axis(axis: int, ndim: int) -> int:
    return axis + ndim if axis < 0 else axis


def concatenate(arrays: Any, axis: int = 0) -> Any:
    """``np.concatenate`` of jets and constants of one tag (constants' derivatives zero)."""
    arrays = list(arrays)
    tag = _top(*arrays)
    j = next(a for a in arrays if _tag(a) == tag)
    ax = _axis(axis, j.ndim)
    vals = [a.val if _tag(a) == tag else a for a in arrays]
    ders = [a.der if _tag(a) == tag else np.zeros(np.shape(base(a)) + (j.k,)) for a in arrays]
    return _jet(np.concatenate(vals, axis=ax), np.concatenate(ders, axis=ax), tag)


def stack(arrays: Any, axis: int = 0) -> Any:
    """``np.stack`` of jets and constants of one shape."""
    arrays = list(arrays)
    ndim = np.ndim(base(arrays[0])) + 1
    ax = _axis(axis, ndim)
    return concatenate([a[(slice(None),) * ax + (None,)] if isinstance(a, Jet)
                        else np.expand_dims(a, ax) for a in arrays], axis=ax)


def column_stack(arrays: Any) -> Any:
    """``np.column_stack`` of (N,) or (N, m) jets and constants."""
    cols = [a if np.ndim(base(a)) == 2 else a[:, None] if isinstance(a, Jet)
            else np.asarray(a)[:, None] for a in arrays]
    return concatenate(cols, axis=1)


def matmul(a: Any, b: Any) -> Any:
    """``a @ b`` of a (m, n) matrix and an (n,) vector or (n, p) matrix, jets or constants.

    Written as broadcast products and sums, so that nested jets follow.
    """
    if np.ndim(base(b)) == 1:
        return _sum(_mul(a, b[None, :]), axis=1)
    return _sum(_mul(a[:, :, None], b[None, :, :]), axis=1)


def _mul(a: Any, b: Any) -> Any:
    return a.__mul__(b) if _tag(a) >= _tag(b) else b.__rmul__(a)


def _sum(a: Any, axis: Any = None) -> Any:
    if not isinstance(a, Jet):
        return np.sum(a, axis=axis)
    if axis is None:
        axis = tuple(range(a.ndim))
    axes = (axis,) if isinstance(axis, int) else axis
    axes = tuple(_axis(x, a.ndim) for x in axes)
    return _jet(np.sum(a.val, axis=axes), np.sum(a.der, axis=axes), a.tag)


_UFUNCS[np.matmul] = matmul  # (an array @ a jet: numpy's matmul is a ufunc)
_FUNCTIONS.update({
    np.where: where,
    np.concatenate: concatenate,
    np.stack: stack,
    np.column_stack: column_stack,
    np.matmul: matmul,
    np.sum: _sum,
})


def _first(cond: Any) -> int | None:
    return _first_array(np.asarray(base(cond)))


def _atan2(y: Any, x: Any) -> Any:
    return _arctan2(y, x) if _top(y, x) else np.arctan2(y, x)


#: The configuration core's numerics on jets (:mod:`gimbalpin.numerics`): the core's own
#: arithmetic, run once on jets, gives its exact Jacobian. (The rules themselves, not numpy's
#: functions: the same values, without numpy's dispatch to the jet on every call.)
JET = Numerics(sqrt=_UFUNCS[np.sqrt], atan2=_atan2, abs=_abs, cos=_UFUNCS[np.cos],
               sin=_UFUNCS[np.sin], where=where, rint=np.rint,
               isnan=lambda x: np.isnan(base(x)), clip=lambda x, lo, hi:
               where(base(x) < lo, lo, where(base(x) > hi, hi, x)), first_true=_first)
