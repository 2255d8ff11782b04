"""The gimbal joints' limits, once: the policies ``"raise"``, ``"clamp"`` and ``"ignore"``.

The configuration solver (:mod:`.solver`) applies the rig's policy (``"raise"`` where its
config enforces the URDF limits, else ``"ignore"``) or the one a caller asks for: ``"clamp"``
clips the gimbal joints' angles to their limits and reports which were clipped (the rates are
left as given), as a tracking simulation of a real gimbal needs. Angles are floats for one
state or (N,) arrays for N (the numerics of :mod:`gimbalpin.numerics`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..conventions import STATE_FIELDS
from ..errors import JointLimitError
from ..numerics import Numerics

__all__ = ["LIMIT_POLICIES", "LIMIT_TOL", "beyond", "check_limits", "clamp", "clip_flag", "pick"]

#: A gimbal angle this far [rad] outside its limits still counts as inside (round-off).
LIMIT_TOL = 1e-12
#: What the solver does with a gimbal joint angle beyond its URDF limits (module docstring).
LIMIT_POLICIES = ("raise", "clamp", "ignore")
#: The gimbal joints' positions in the solver's angle tuples (its ROLES order).
_GIMBAL = ((2, "gimbal_yaw"), (3, "gimbal_pitch"))

Limits = Mapping[str, tuple[float, float]]


def pick(a: Any, i: int | None) -> Any:
    """Element i of a per-state value (itself for one state, or a value shared by all)."""
    return a if i is None or a is None or np.ndim(a) == 0 else a[i]


def beyond(value: Any, lo: float, hi: float) -> Any:
    """True where an angle [rad] is outside [lo, hi] by more than :data:`LIMIT_TOL`."""
    return (value < lo - LIMIT_TOL) | (value > hi + LIMIT_TOL)


def clip_flag(value: Any, lo: float, hi: float, xp: Numerics) -> tuple[Any, Any]:
    """(the angle [rad] clipped to [lo, hi], whether that moved it by more than LIMIT_TOL)."""
    c = xp.clip(value, lo, hi)
    return c, xp.abs(c - value) > LIMIT_TOL


def clamp(limits: Limits, angles: tuple[Any, ...], xp: Numerics
          ) -> tuple[tuple[Any, ...], tuple[Any, Any]]:
    """(angles with the gimbal joints clipped to their limits, (yaw clipped, pitch clipped))."""
    out, flags = list(angles), []
    for k, role in _GIMBAL:
        out[k], flag = clip_flag(angles[k], *limits[role], xp)
        flags.append(flag)
    return tuple(out), (flags[0], flags[1])


def check_limits(limits: Limits, joint_names: Mapping[str, str], angles: tuple[Any, ...],
                 xp: Numerics, offset: int | None,
                 note: Callable[[int | None], str] | None = None) -> None:
    """Raise a JointLimitError for the first gimbal joint angle beyond its limits.

    Args:
        limits: role -> (lower, upper) [rad].
        joint_names: role -> the joint's URDF name.
        angles: the role joints' angles (floats, or (N,) arrays).
        xp: the numerics.
        offset: None for one state, else the batch index of the arrays' first state (the
            error's ``index``).
        note: the message's tail for the yaw joint, given the state's index in the arrays.

    Raises:
        JointLimitError: naming the state's field and carrying its index.
    """
    (y_lo, y_hi), (p_lo, p_hi) = limits["gimbal_yaw"], limits["gimbal_pitch"]
    if xp.first_true(beyond(angles[2], y_lo, y_hi) | beyond(angles[3], p_lo, p_hi)) is None:
        return  # (the common case, in one test)
    for k, role in _GIMBAL:
        lo, hi = limits[role]
        value = angles[k]
        i = xp.first_true(beyond(value, lo, hi))
        if i is None:
            continue
        at = None if offset is None else i
        text = note(at) if note is not None and role == "gimbal_yaw" else ""
        raise JointLimitError(STATE_FIELDS[role], joint_names[role], float(pick(value, at)),
                              lo, hi, text, index=None if offset is None else offset + i)
