"""The commands of a track as states, and their check: :class:`Commands`, the aim's verification.

:mod:`.track_commands` decides the K gimbal commands of a track; this module holds what they
are (the commanded states, in the state file's meaning of the gimbal fields [rad], [rad/s]),
the states of a series with computed gimbal fields (:func:`with_gimbal`), and the aim's
verification of the commands decided over arrays on the batch path's O
(:func:`verify_commands`: the target on the optical axis and still within
:data:`~gimbalpin.sensor.aim.AIM_TOL`, eq. (18) over arrays). Frames: targets in W [m], their
velocity in W [m/s].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conventions import STATE_FIELDS
from ..errors import AimError, InvalidInputError
from ..motion.kinematics import CameraMotion, reference_motion
from ..motion.relative import FrameAt, relative_position, relative_velocity
from ..sensor.aim import AIM_TOL
from ..state import StateBatch

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["Commands", "verify_commands", "with_gimbal"]

_GIMBAL = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")


@dataclass(frozen=True, eq=False)
class Commands:
    """The K gimbal commands (state-file meaning of the gimbal fields, [rad], [rad/s]).

    Attributes:
        index: (K,) the sample of each command; t: (K,) its time [s].
        gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate: (K,) the command.
        out_of_reach: (K,) clamped to the joint limits; singular: (K,) the previous one held.
        states: the K commanded states (the samples' states with the command's gimbal fields).
        unverified: (K,) the commands decided over arrays within the limits, whose aim's
            verification is :func:`verify_commands`'s (done unless ``verify=False``).
        motions: the reference path's motion at each command (for the MAVLink commands),
            built when first read.
    """

    index: np.ndarray
    t: np.ndarray
    gimbal_yaw: np.ndarray
    gimbal_pitch: np.ndarray
    gimbal_yaw_rate: np.ndarray
    gimbal_pitch_rate: np.ndarray
    out_of_reach: np.ndarray
    singular: np.ndarray
    states: StateBatch
    unverified: np.ndarray
    rig: Rig = field(repr=False, kw_only=True)

    def __len__(self) -> int:
        return len(self.t)

    @cached_property
    def motions(self) -> list[CameraMotion]:
        """The reference path's motion of each commanded state (built once).

        The limits are ignored: a command is within them, or clamped to them.
        """
        solver = self.rig.engine.solver
        return [reference_motion(self.rig, *solver.qv(s, limits="ignore")) for s in self.states]


def with_gimbal(states: StateBatch, index: np.ndarray | None, yaw: Any = 0.0,
                pitch: Any = 0.0, yaw_rate: Any = 0.0, pitch_rate: Any = 0.0) -> StateBatch:
    """The states at ``index`` (None: all) with these gimbal fields, without validating again.

    The body's fields are the validated batch's; the gimbal fields ((K,) arrays or numbers,
    [rad], [rad/s]) are what the track computed, checked finite here.

    Raises:
        InvalidInputError: a gimbal field that is not finite (naming the command's index).
    """
    pick = (lambda a: a) if index is None else (lambda a: a[index])
    n = len(states) if index is None else len(index)
    fields: dict[str, Any] = {k: None if getattr(states, k) is None else
                              pick(getattr(states, k)) for k in StateBatch.__slots__}
    for name, value in zip(_GIMBAL, (yaw, pitch, yaw_rate, pitch_rate), strict=True):
        a = np.broadcast_to(np.asarray(value, dtype=float), (n,))
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise InvalidInputError(STATE_FIELDS[name], "finite numbers",
                                    repr(float(a[bad[0]])), index=int(bad[0]))
        fields[name] = a
    return StateBatch._trusted(**fields)


def _in_optical(o: Any, at: Any, targets: np.ndarray, v: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(P (K, 3) [m], Pdot (K, 3) [m/s]): the targets relative to O, in O (eq. (18)).

    Args:
        o: the batch path's O (a ``BatchFrame``).
        at: which of its states (an index array).
        targets: (K, 3) the targets in W [m].
        v: (3,) their velocity in W [m/s].
    """
    f = FrameAt(o.R_wf[at], o.p_f_w[at], o.omega_f_w[at], o.v_f_w[at])
    return relative_position(f, targets), relative_velocity(f, targets, v)


def verify_commands(commands: Commands, optical: Any, at: np.ndarray, targets: np.ndarray,
                    v: np.ndarray) -> None:
    """The aim's verification of the commands decided over arrays (``commands.unverified``).

    Args:
        commands: the commands.
        optical: the batch path's O (a ``BatchFrame``) at the commanded states (their joint
            angles within the limits), e.g. a simulation's at the command samples.
        at: (K,) which states of ``optical`` are the K commands'.
        targets: (K, 3) the targets at the commands in W [m].
        v: (3,) their velocity in W [m/s].

    Raises:
        AimError: a command off the axis or moving across it beyond
            :data:`~gimbalpin.sensor.aim.AIM_TOL` (a bug, never expected).
    """
    which = commands.unverified
    if not which.any():
        return
    P, Pd = _in_optical(optical, at, targets, v)
    axis = np.hypot(P[:, 0], P[:, 1]) / np.maximum(1.0, np.linalg.norm(P, axis=1))
    cross_v = np.hypot(Pd[:, 0], Pd[:, 1]) / np.maximum(1.0, np.linalg.norm(Pd, axis=1))
    bad = which & ~((axis <= AIM_TOL) & (cross_v <= AIM_TOL) & (P[:, 2] > 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise AimError(f"the aim at {targets[i].tolist()} failed its verification through "
                       f"the batch path: off-axis {axis[i]:.3g}, cross-axis velocity "
                       f"{cross_v[i]:.3g} (tolerance {AIM_TOL:g}); please report it")
