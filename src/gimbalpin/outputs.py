"""The one guard of results: no infinity or NaN leaves gimbalpin as if it were a number.

:mod:`gimbalpin.inputs` refuses non-finite input, but finite input can still overflow inside
the computation (a body rate of 1e308 rad/s times a lever arm is infinite; infinity minus
infinity is NaN). Every writer of results (``velocity`` and ``demo``, text and JSON; ``view``;
the results CSV of ``series`` and ``replay``; the arrays of ``flow --out``) passes what it is
about to write through :func:`ensure_finite` (one result), :func:`ensure_finite_rows` (a table
over samples) or :func:`ensure_finite_arrays` (arrays, e.g. an image's) first,
so that a result that overflowed is an :class:`~gimbalpin.errors.InvalidInputError` naming the
input that caused it, and nothing is written.

The input named is the one of largest magnitude (for a table: in the first sample whose
result is not finite): overflow comes from numbers near the float range's end (1.8e308), and
the message says which result overflowed. Values undefined by design stay as documented and are
not overflow: ``None`` (a JSON null, e.g. the pixel of a point behind the camera) is skipped
by :func:`ensure_finite`, and :func:`ensure_finite_rows` takes a mask of the cells that are
undefined by design (the pixel columns where ``image_behind_camera`` is 1).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from .errors import InvalidInputError
from .inputs import describe

__all__ = ["ensure_finite", "ensure_finite_arrays", "ensure_finite_rows", "first_non_finite",
           "largest_input"]


def _numbers(value: Any, path: str) -> Iterator[tuple[str, Any]]:
    """(path, non-finite number) for every non-finite number in a nested result."""
    if value is None or isinstance(value, str | bool | np.bool_):
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and value.size and not np.all(np.isfinite(value)):
            bad = np.argwhere(~np.isfinite(value))[0]
            yield f"{path}[{', '.join(str(int(i)) for i in bad)}]", value[tuple(bad)]
        elif value.dtype == object:
            for i, x in enumerate(value.reshape(-1)):
                yield from _numbers(x, f"{path}[{i}]")
        return
    if isinstance(value, numbers.Integral):  # an integer is finite
        return
    if isinstance(value, numbers.Number):
        if not math.isfinite(abs(complex(value))):
            yield path, value
        return
    if isinstance(value, Mapping):
        for k, v in value.items():
            yield from _numbers(v, f"{path}.{k}" if path else str(k))
        return
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _numbers(getattr(value, f.name), f"{path}.{f.name}" if path else f.name)
        return
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{path}[{i}]")


def first_non_finite(result: Any) -> tuple[str, Any] | None:
    """(path, value) of the first infinity or NaN in a nested result, or None.

    ``result`` may nest mappings, dataclasses, lists, tuples, numpy arrays and numbers;
    ``None``, strings and booleans are skipped. Paths read ``camera.twist_local.linear[0]``.
    """
    return next(_numbers(result, ""), None)


def largest_input(inputs: Mapping[str, Any]) -> tuple[str, Any] | None:
    """(field, value) of the input of largest magnitude (its largest finite |x|), or None."""
    best: tuple[float, str, Any] | None = None
    for field, value in inputs.items():
        if value is None:
            continue
        arr = np.abs(np.asarray(value, dtype=float))
        arr = arr[np.isfinite(arr)]
        if not arr.size:
            continue
        m = float(arr.max())
        if best is None or m > best[0]:
            best = (m, field, value)
    return None if best is None else (best[1], best[2])


def _error(field: str, got: Any, where: str, value: Any) -> InvalidInputError:
    kind = "NaN" if isinstance(value, float | np.floating) and math.isnan(value) else \
        "infinity" if isinstance(value, float | np.floating) else "not finite"
    return InvalidInputError(
        field, f"values small enough for the results to stay finite ({where} overflowed to "
               f"{kind}; gimbalpin computes in 64-bit floats, |x| < 1.8e308)", got)


def ensure_finite(result: Any, inputs: Mapping[str, Any], what: str = "the result") -> None:
    """Refuse a result with an infinity or NaN in it (module docstring).

    Args:
        result: what is about to be written (nested; see :func:`first_non_finite`).
        inputs: field name (as the user wrote it, ``body.linear_velocity``) -> its value.
        what: the result, for messages when no input can be named.

    Raises:
        InvalidInputError: naming the input of largest magnitude, and the result that
            overflowed.
    """
    bad = first_non_finite(result)
    if bad is None:
        return
    path, value = bad
    culprit = largest_input(inputs)
    if culprit is None:
        raise InvalidInputError(what, "finite numbers", f"{path} = {value}")
    raise _error(culprit[0], describe(_plain(culprit[1])), path or what, value)


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def ensure_finite_rows(columns: Mapping[str, np.ndarray], inputs: Mapping[str, np.ndarray],
                       row: Callable[[int], str], undefined: Mapping[str, np.ndarray] | None = None,
                       constants: Mapping[str, Any] | None = None) -> None:
    """Refuse a results table with an infinity or NaN where a number must be.

    Args:
        columns: result column -> (N,) values.
        inputs: input column -> (N,) values (the samples' inputs, as the user's file names
            them, e.g. ``vx``).
        row: sample index -> how the user finds it (``"states.csv line 7"``).
        undefined: result column -> (N,) bool, True where the value is undefined by design
            (NaN allowed there).
        constants: inputs shared by every sample (e.g. ``{"--point": p_i_w}``), named alone.

    Raises:
        InvalidInputError: ``"<row>, column '<input>'"`` of the input of largest magnitude in
            the first sample whose result is not finite (or the constant's name, if it is the
            largest).
    """
    undefined = undefined or {}
    first: tuple[int, str] | None = None
    for name, col in columns.items():
        bad = ~np.isfinite(np.asarray(col, dtype=float))
        if name in undefined:
            bad &= ~np.asarray(undefined[name], dtype=bool)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            if first is None or k < first[0]:
                first = (k, name)
    if first is None:
        return
    k, name = first
    value = float(np.asarray(columns[name], dtype=float)[k])
    shared = dict(constants or {})
    culprit = largest_input({**{c: np.asarray(v)[k] for c, v in inputs.items()}, **shared})
    if culprit is None:
        raise InvalidInputError(row(k), "finite numbers", f"{name} = {value}")
    if culprit[0] in shared:
        raise _error(culprit[0], describe(_plain(culprit[1])), f"{name} at {row(k)}", value)
    raise _error(f"{row(k)}, column {culprit[0]!r}", describe(float(culprit[1])), name, value)


def ensure_finite_arrays(arrays: Mapping[str, np.ndarray], inputs: Mapping[str, Any],
                         undefined: Mapping[str, np.ndarray] | None = None,
                         what: str = "the arrays") -> None:
    """Refuse arrays about to be written with an infinity, or a NaN where a number must be.

    Args:
        arrays: name -> array (e.g. the ``.npz`` of ``gimbalpin flow``).
        inputs: field name -> value, as for :func:`ensure_finite` (the largest is named).
        undefined: name -> boolean mask, broadcastable to that array: True where a NaN is
            undefined by design (a pixel without a valid depth). Arrays not listed may hold
            no NaN.
        what: the arrays, for messages when no input can be named.

    Raises:
        InvalidInputError: naming the input of largest magnitude and the array and index
            that is not finite.
    """
    undefined = undefined or {}
    for name, arr in arrays.items():
        a = np.asarray(arr)
        if a.dtype.kind not in "fc" or not a.size:
            continue
        bad = np.isinf(a)
        nan = np.isnan(a)
        if name in undefined:
            nan &= ~np.broadcast_to(np.asarray(undefined[name], dtype=bool)[..., None]
                                    if np.ndim(undefined[name]) < a.ndim else
                                    np.asarray(undefined[name], dtype=bool), a.shape)
        bad |= nan
        if not bad.any():
            continue
        index = np.argwhere(bad)[0]
        path = f"{name}[{', '.join(str(int(i)) for i in index)}]"
        ensure_finite({path: a[tuple(index)]}, inputs, what)
