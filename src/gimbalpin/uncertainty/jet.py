"""Forward-mode automatic differentiation: a number (or array) with its exact first derivatives.

A :class:`Jet` is a value ``val`` (an array of shape S, or a float) and its derivatives ``der``
(shape S + (k,)) with respect to k input directions. Arithmetic and numpy's functions on jets
apply the chain rule exactly (no step, no truncation: the derivatives are those of the formula,
to rounding), so the library's own arithmetic, written once for floats and arrays, gives its
Jacobians when it is given jets: the configuration core (through :data:`JET`, a
:class:`~gimbalpin.numerics.Numerics`), the lens models of
:mod:`gimbalpin.motion.lens_distortion`, the point's motion in the camera. This is the idea of
Ceres Solver's ``Jet`` (http://ceres-solver.org/automatic_derivatives.html, "Dual Numbers &
Jets") in numpy.

Jets nest: a jet whose ``val`` and ``der`` are themselves jets carries second-order terms. Each
jet has a ``tag``; an operation between jets of different tags treats the lower-tagged one as a
constant of the higher (the outer) one, so derivatives of different nesting levels never mix
("perturbation confusion"). gimbalpin nests one level: the time derivative of the pixel (tag
:data:`TIME`) over the input directions (tag :data:`INPUTS`).

Comparisons compare the values (the innermost floats) and give plain bools: branches taken on a
jet's value are the formula's branches at that value, and their derivative is the branch's
(exact wherever the formula is differentiable).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["INPUTS", "TIME", "Jet", "base", "constant", "derivatives", "seed", "value"]

#: numpy's functions on jets: ufunc -> rule, function -> rule (filled by :mod:`.jet_rules`,
#: which every user of jets imports).
_UFUNCS: dict[Any, Any] = {}
_FUNCTIONS: dict[Any, Any] = {}

#: The tag of the input directions (the outer derivatives).
INPUTS = 1
#: The tag of a time direction nested inside (the pixel's rate).
TIME = 2

_NDARRAY = np.ndarray
_F64 = np.dtype(float)
#: Numbers that broadcast against a der as they are (no trailing axis needed).
_NUMBERS = (float, int, np.float64)


def _tag(x: Any) -> int:
    return x.tag if isinstance(x, Jet) else 0


def base(x: Any) -> Any:
    """The innermost value (floats or a float array) of a jet, nested or not; else ``x``."""
    while isinstance(x, Jet):
        x = x.val
    return x


def _e(x: Any) -> Any:
    """``x`` ready to multiply a der: a trailing axis of length 1, none for a 0-d value.

    (A 0-d value broadcasts against the der S + (k,) as it is; an array of shape S' needs the
    axis so that it meets S, not k.)
    """
    t = type(x)
    if t is _NDARRAY or t is Jet:
        return x[..., None] if x.ndim else x
    if t in _NUMBERS:
        return x
    x = np.asarray(x)
    return x[..., None] if x.ndim else x


def _jet(val: Any, der: Any, tag: int) -> Jet:
    """A jet of a value already a float array, a numpy float or a jet (no conversion)."""
    j = _new(Jet)
    j.val, j.der, j.tag = val, der, tag
    return j


_new = object.__new__


def _shape(x: Any) -> tuple[int, ...]:
    while type(x) is Jet:
        x = x.val
    return x.shape if type(x) is _NDARRAY or type(x) is np.float64 else np.shape(x)


class Jet:
    """A value and its derivatives in k directions (module docstring).

    Attributes:
        val: the value, a float array of shape S (a numpy float where S is ()), or a Jet of a
            lower tag (nested).
        der: its derivatives, shape S + (k,): ``der[..., j]`` = d val / d direction j.
        tag: the level (:data:`INPUTS`, :data:`TIME`).
    """

    __slots__ = ("val", "der", "tag")
    __array_priority__ = 1000

    def __init__(self, val: Any, der: Any, tag: int = INPUTS) -> None:
        if not (type(val) is Jet or type(val) is _NDARRAY and val.dtype is _F64):
            val = np.asarray(val, dtype=float)
        self.val = val
        self.der = der
        self.tag = tag

    # ------------------------------------------------------------------ shape
    @property
    def shape(self) -> tuple[int, ...]:
        """The value's shape S."""
        return _shape(self.val)

    @property
    def ndim(self) -> int:
        """len(S)."""
        return len(_shape(self.val))

    @property
    def k(self) -> int:
        """The number of directions."""
        return int(_shape(self.der)[-1])

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"Jet(val={self.val!r}, der={self.der!r}, tag={self.tag})"

    def __getitem__(self, key: Any) -> Jet:
        if type(key) is int:  # a leading index: the der's the same
            return _jet(self.val[key], self.der[key], self.tag)
        key = key if isinstance(key, tuple) else (key,)
        return _jet(self.val[key], self.der[(*key, slice(None))], self.tag)

    def __setitem__(self, key: Any, value: Any) -> None:
        key = key if isinstance(key, tuple) else (key,)
        key = tuple(base(k) if isinstance(k, Jet) else k for k in key)
        if _tag(value) == self.tag:
            self.val[key] = value.val
            self.der[(*key, slice(None))] = value.der
        else:
            self.val[key] = value
            self.der[(*key, slice(None))] = 0.0

    @property
    def T(self) -> Jet:  # noqa: N802 (numpy's name)
        """The transpose of the value's axes (the directions stay last)."""
        n = self.ndim
        return _jet(self.val.T, self.der.transpose((*range(n - 1, -1, -1), n)), self.tag)

    def _constant(self, other: Any) -> bool:
        return _tag(other) < self.tag

    # ------------------------------------------------------------------ arithmetic
    # (each operation's fast path first: the other operand a jet of this tag; then a higher
    # tag's jet, which takes this one as its constant; then a constant of this one)
    def __neg__(self) -> Jet:
        return _jet(-self.val, -self.der, self.tag)

    def __pos__(self) -> Jet:
        return self

    def __add__(self, o: Any) -> Any:
        if isinstance(o, Jet):
            if o.tag == self.tag:
                return _jet(self.val + o.val, self.der + o.der, self.tag)
            if o.tag > self.tag:
                return o.__radd__(self)
        v = self.val + o
        return _jet(v, self.der if type(o) in _NUMBERS else _grow(self.der, v), self.tag)

    def __radd__(self, o: Any) -> Jet:
        return self.__add__(o)

    def __sub__(self, o: Any) -> Any:
        if isinstance(o, Jet):
            if o.tag == self.tag:
                return _jet(self.val - o.val, self.der - o.der, self.tag)
            if o.tag > self.tag:
                return o.__rsub__(self)
        v = self.val - o
        return _jet(v, self.der if type(o) in _NUMBERS else _grow(self.der, v), self.tag)

    def __rsub__(self, o: Any) -> Jet:
        v = o - self.val
        return _jet(v, -self.der if type(o) in _NUMBERS else _grow(-self.der, v), self.tag)

    def __rpow__(self, o: Any) -> Jet:
        raise TypeError("a constant to a jet's power is not differentiated here")

    def __mul__(self, o: Any) -> Any:
        if isinstance(o, Jet):
            if o.tag == self.tag:
                sv, ov = self.val, o.val
                return _jet(sv * ov, self.der * _e(ov) + _e(sv) * o.der, self.tag)
            if o.tag > self.tag:
                return o.__rmul__(self)
        return _jet(self.val * o, self.der * _e(o), self.tag)

    def __rmul__(self, o: Any) -> Jet:
        return _jet(o * self.val, _e(o) * self.der, self.tag)

    def __truediv__(self, o: Any) -> Any:
        if isinstance(o, Jet):
            if o.tag == self.tag:
                ov = o.val
                v = self.val / ov
                return _jet(v, (self.der - _e(v) * o.der) / _e(ov), self.tag)
            if o.tag > self.tag:
                return o.__rtruediv__(self)
        return _jet(self.val / o, self.der / _e(o), self.tag)

    def __rtruediv__(self, o: Any) -> Jet:
        v = o / self.val
        return _jet(v, -_e(v / self.val) * self.der, self.tag)

    def __pow__(self, p: Any) -> Jet:
        if isinstance(p, Jet):
            raise TypeError("a jet's power is taken to a constant exponent only")
        return _jet(self.val ** p, _e(p * self.val ** (p - 1)) * self.der, self.tag)

    def __matmul__(self, o: Any) -> Any:
        return _FUNCTIONS[np.matmul](self, o)

    def __rmatmul__(self, o: Any) -> Any:
        return _FUNCTIONS[np.matmul](o, self)

    # ------------------------------------------------------------------ comparisons
    def __lt__(self, o: Any) -> Any:
        return base(self) < base(o)

    def __le__(self, o: Any) -> Any:
        return base(self) <= base(o)

    def __gt__(self, o: Any) -> Any:
        return base(self) > base(o)

    def __ge__(self, o: Any) -> Any:
        return base(self) >= base(o)

    def __eq__(self, o: Any) -> Any:  # type: ignore[override]
        return base(self) == base(o)

    def __ne__(self, o: Any) -> Any:  # type: ignore[override]
        return base(self) != base(o)

    __hash__ = None  # type: ignore[assignment]

    def __bool__(self) -> bool:
        return bool(base(self))

    def __float__(self) -> float:
        raise TypeError("float() of a jet would drop its derivatives; take jet.value")

    # ------------------------------------------------------------------ numpy
    def __array_ufunc__(self, ufunc: Any, method: str, *args: Any, **kwargs: Any) -> Any:
        if method != "__call__" or kwargs.get("out") is not None:
            return NotImplemented
        rule = _UFUNCS.get(ufunc)
        if rule is None:
            return NotImplemented
        return rule(*args)

    def __array_function__(self, func: Any, types: Any, args: Any, kwargs: Any) -> Any:
        rule = _FUNCTIONS.get(func)
        if rule is None:
            return NotImplemented
        return rule(*args, **kwargs)


def _grow(der: Any, val: Any) -> Any:
    """``der`` broadcast to ``val``'s shape + (k,) (a constant of a larger shape was added)."""
    shape = _shape(val)
    if _shape(der)[:-1] == shape:
        return der
    if isinstance(der, Jet):
        return der * np.ones(shape + (1,))
    return np.broadcast_to(der, shape + der.shape[-1:]).copy()


def seed(values: Any, start: int, k: int, tag: int = INPUTS) -> Jet:
    """Jets of ``values`` (n,) [or a scalar] that are directions start .. start + n - 1 of k."""
    v = np.asarray(values, dtype=float)
    n = v.size
    der = np.zeros((n, k))
    der[np.arange(n), start + np.arange(n)] = 1.0
    return Jet(v, der.reshape(v.shape + (k,)), tag)


def constant(values: Any, k: int, tag: int = INPUTS) -> Jet:
    """A jet of ``values`` with zero derivatives in k directions."""
    v = np.asarray(values, dtype=float)
    return Jet(v, np.zeros(v.shape + (k,)), tag)


def value(x: Any) -> np.ndarray:
    """The value of a jet (its own level's), or ``x`` as an array."""
    return np.asarray(x.val if isinstance(x, Jet) else x, dtype=float)


def derivatives(x: Any, k: int) -> np.ndarray:
    """The derivatives S + (k,) of a jet (zeros for a constant)."""
    if isinstance(x, Jet):
        return np.asarray(x.der, dtype=float)
    return np.zeros(np.shape(x) + (k,))
