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
from ..numerics import SCALAR, Numerics

__all__ = ["LIMIT_POLICIES", "LIMIT_TOL", "check_limits", "clamp", "pick"]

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


def clamp(limits: Limits, angles: tuple[Any, ...], xp: Numerics
          ) -> tuple[tuple[Any, ...], tuple[Any, Any]]:
    """(angles with the gimbal joints clipped to their limits, (yaw clipped, pitch clipped))."""
    out, flags = list(angles), []
    for k, role in _GIMBAL:
        lo, hi = limits[role]
        value = angles[k]
        c = min(max(value, lo), hi) if xp is SCALAR else np.clip(value, lo, hi)
        flags.append(xp.abs(c - value) > LIMIT_TOL)
        out[k] = c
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
    for k, role in _GIMBAL:
        lo, hi = limits[role]
        value = angles[k]
        i = xp.first_true((value < lo - LIMIT_TOL) | (value > hi + LIMIT_TOL))
        if i is None:
            continue
        at = None if offset is None else i
        text = note(at) if note is not None and role == "gimbal_yaw" else ""
        raise JointLimitError(STATE_FIELDS[role], joint_names[role], float(pick(value, at)),
                              lo, hi, text, index=None if offset is None else offset + i)
