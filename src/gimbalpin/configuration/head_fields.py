"""Where a 2-axis rig meets a 3-axis head's state fields, and what a head cannot do yet.

A leaf of the configuration core (no import of the solvers): :func:`head_fields_refused` for
the 2-axis solver and the 2-axis compiled batch pass (a 3-axis head's pass takes the fields),
:data:`NOT_YET` for the paths that do not take a head yet (the 3-axis solver,
:class:`~.result.JointSolution`'s stabilizer angles).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidInputError

__all__ = ["NOT_YET", "head_fields_refused"]

#: What the paths that do not take a 3-axis head yet say (the aim and what builds on it).
NOT_YET = ("this needs a 2-axis gimbal on a stabilizer: the aim and what builds on it (track, "
           "the MAVLink gimbal commands) and the results of replay and series (their stabilizer "
           "columns) do not take a 3-axis head yet (velocity, check, locate, flow, view, "
           "batch_motion and Pipeline do)")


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
