"""Where a 2-axis rig meets a 3-axis head's state fields, and a 2-axis gimbal's own concepts.

A leaf of the configuration core (no import of the solvers): :func:`head_fields_refused` for
the 2-axis solver and the 2-axis compiled batch pass (a 3-axis head's pass takes the fields),
:data:`TWO_AXIS_ONLY` for a 2-axis gimbal's own concepts asked of a head (the 3-axis solver,
:class:`~.result.JointSolution`'s stabilizer angles, the 2-axis aim's gimbal chain).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidInputError

__all__ = ["TWO_AXIS_ONLY", "head_fields_refused"]

#: What the 2-axis gimbal's own concepts say on a 3-axis head (the stabilizer's angles, the
#: split solve level -> gimbal, lock mode's yaw joint, the gimbal chain of the 2-axis aim).
TWO_AXIS_ONLY = ("this is a 2-axis gimbal's (a stabilizer and two gimbal joints): a 3-axis head "
                 "has no stabilizer, and its aim, track and results are its own "
                 "(gimbalpin.sensor.head_aim, gimbalpin.flight.track_heads, the head_* columns)")


def head_fields_refused(mode: str, roll: Any, roll_rate: Any, joints: Any,
                        offset: int = 0) -> None:
    """Refuse the fields of a 3-axis head where a 2-axis rig cannot honour them.

    A 2-axis gimbal has no roll joint: ``gimbal.roll`` and ``gimbal.roll_rate`` must be 0. Its
    gimbal fields are its joint angles in modes follow and none (``gimbal.joints`` changes
    nothing there), but not in lock mode (the yaw is the heading's): ``gimbal.joints`` true is
    refused there rather than ignored. ``roll``, ``roll_rate``, ``joints``: one state's
    values, or (N,) arrays (``offset``: the index of the first, for the error's index).

    Raises:
        InvalidInputError: naming the field (and the state's index in a batch).
    """
    for field, values in (("roll", roll), ("roll_rate", roll_rate)):
        bad = np.flatnonzero(np.atleast_1d(np.asarray(values)) != 0.0)
        if bad.size:
            raise InvalidInputError(f"gimbal.{field}", "0 on a 2-axis gimbal (it has no roll "
                                    "joint; a 3-axis head's rig names a gimbal_roll role)",
                                    repr(float(np.atleast_1d(values)[bad[0]])),
                                    index=None if np.ndim(values) == 0 else offset + int(bad[0]))
    if mode == "lock":
        bad = np.flatnonzero(np.atleast_1d(np.asarray(joints, dtype=bool)))
        if bad.size:
            raise InvalidInputError("gimbal.joints", "false in lock mode on a 2-axis gimbal (its "
                                    "gimbal.yaw is relative to lock_yaw there, not the joint's "
                                    "angle)", "true",
                                    index=None if np.ndim(joints) == 0 else offset + int(bad[0]))
