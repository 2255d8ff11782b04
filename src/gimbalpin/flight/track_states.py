"""The commands of a track as states, and their check: :class:`Commands`, the aim's verification.

:mod:`.track_commands` decides the K gimbal commands of a track; this module holds what they
are (the commanded states, in the state file's meaning of the gimbal fields [rad], [rad/s]),
the states of a series with computed gimbal fields (:func:`with_gimbal`), the target in O
along N states by one batch pass (:func:`target_in_optical`), and the aim's verification of
the commands decided over arrays on the batch path's O (:func:`verify_commands`,
:func:`check_aims`: the target on the optical axis and still within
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
from ..motion.batch import batch_motion
from ..motion.kinematics import CameraMotion, reference_motion
from ..motion.points import point_position
from ..motion.relative import FrameAt, relative_position, relative_velocity
from ..sensor.aim import AIM_TOL
from ..state import StateBatch

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["STRATEGIES", "Commands", "check_aims", "target_in_optical", "verify_commands",
           "with_gimbal"]

#: The two ways an ideal gimbal follows a track's commands (:mod:`.track`).
STRATEGIES = ("angles_only", "feedforward")
_GIMBAL = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate",
           "gimbal_roll", "gimbal_roll_rate")
_BODY = tuple(k for k in StateBatch.__slots__ if k not in (*_GIMBAL, "gimbal_joints"))


@dataclass(frozen=True, eq=False)
class Commands:
    """The K gimbal commands (state-file meaning of the gimbal fields, [rad], [rad/s]).

    Attributes:
        index: (K,) the sample of each command; t: (K,) its time [s].
        gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate: (K,) the command.
        gimbal_roll, gimbal_roll_rate: (K,) a 3-axis head's commanded camera roll [rad] and
            its rate [rad/s] (None on a 2-axis gimbal).
        head_joints, head_joint_rates: a 3-axis head's (3, K) joint angles [rad] and rates
            [rad/s], (yaw, roll, pitch) (None on a 2-axis gimbal): what its motors follow.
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
    gimbal_roll: np.ndarray | None = field(default=None, kw_only=True)
    gimbal_roll_rate: np.ndarray | None = field(default=None, kw_only=True)
    head_joints: np.ndarray | None = field(default=None, kw_only=True)
    head_joint_rates: np.ndarray | None = field(default=None, kw_only=True)

    def __len__(self) -> int:
        return len(self.t)

    def axis_command(self, role: str) -> tuple[np.ndarray, np.ndarray]:
        """(K,) the angles [rad] and rates [rad/s] the gimbal axis ``role`` is commanded.

        The state file's fields of a 2-axis gimbal (``gimbal_yaw``, ``gimbal_yaw_rate``, ...);
        a 3-axis head's joint angles and rates (its motors: :attr:`head_joints`).
        """
        if self.head_joints is not None:
            k = ("gimbal_yaw", "gimbal_roll", "gimbal_pitch").index(role)
            return self.head_joints[k], self.head_joint_rates[k]
        return getattr(self, role), getattr(self, f"{role}_rate")

    @cached_property
    def motions(self) -> list[CameraMotion]:
        """The reference path's motion of each commanded state (built once).

        The limits are ignored: a command is within them, or clamped to them.
        """
        solver = self.rig.engine.solver
        return [reference_motion(self.rig, *solver.qv(s, limits="ignore")) for s in self.states]


def with_gimbal(states: StateBatch, index: np.ndarray | None, yaw: Any = 0.0,
                pitch: Any = 0.0, yaw_rate: Any = 0.0, pitch_rate: Any = 0.0, roll: Any = 0.0,
                roll_rate: Any = 0.0, joints: bool = False) -> StateBatch:
    """The states at ``index`` (None: all) with these gimbal fields, without validating again.

    The body's fields are the validated batch's; the gimbal fields ((K,) arrays or numbers,
    [rad], [rad/s]; a 3-axis head's camera roll and its rate too) are what the track computed,
    checked finite here; ``joints``: they are a 3-axis head's joint angles and rates (the
    states' ``gimbal_joints``), else the state file's commanded fields.

    Raises:
        InvalidInputError: a gimbal field that is not finite (naming the command's index).
    """
    n = len(states) if index is None else len(index)
    fields: dict[str, Any] = {}
    for k in _BODY:  # (the gimbal fields are replaced: not indexed)
        a = getattr(states, k)
        fields[k] = a if a is None or index is None else a[index]
    fields["gimbal_joints"] = np.broadcast_to(bool(joints), (n,))
    for name, value in zip(_GIMBAL, (yaw, pitch, yaw_rate, pitch_rate, roll, roll_rate),
                           strict=True):
        a = np.asarray(value, dtype=float)
        if a.shape != (n,):
            a = np.broadcast_to(a, (n,))
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a))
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


def target_in_optical(rig: Rig, batch: StateBatch, targets: np.ndarray, v: np.ndarray | None,
                      limits: str, at: np.ndarray | None = None) -> tuple[Any, np.ndarray,
                                                                          Any]:
    """The batch path's one pass over N states: the target in O at each (eq. (14), (18)).

    Where O is fixed on C's joint (the bundled rig), the target's position and velocity in C
    come out of the batch path's own pass (``p_i_w``, ``v_i_w``) and are moved to O by its
    fixed placement (:attr:`~gimbalpin.motion.batch.BatchChain.optical_in_camera`); else
    from O (:func:`gimbalpin.motion.points.point_position`).

    Args:
        rig: the rig.
        batch: the N states.
        targets: (N, 3) the target at each state, in W [m].
        v: (3,) its velocity in W [m/s], or None: no velocity wanted.
        limits: the limit policy of the pass.
        at: the states whose target velocity is wanted (``v`` given; None: all).

    Returns:
        (the pass's ``JointSolution``, P (3, N) the target in O [m] as columns, Pdot (len(at),
        3) its velocity relative to O at ``at``, in O [m/s], or None without ``v``).

    Raises:
        as :func:`gimbalpin.batch_motion`.
    """
    placed = rig.engine.chain.optical_in_camera
    if placed is None:
        motion = batch_motion(rig, batch, frames=("camera", "optical"), limits=limits)
        P = point_position(motion, targets, "optical").T
        at = slice(None) if at is None else at
        Pd = None if v is None else _in_optical(motion.optical, at, targets[at], v)[1]
        return motion.configuration, P, Pd
    motion = batch_motion(rig, batch, targets, v, frames=("camera",), limits=limits)
    R, t = placed
    P = _rotated(motion.p_i_c.T, R, t)  # R_co^T (p_i_c - t_co)
    Pd = None if v is None else _rotated(
        (motion.pdot_i_c if at is None else motion.pdot_i_c[at]).T, R, None).T  # R_co^T pdot
    return motion.configuration, P, Pd


def _rotated(x: np.ndarray, R: np.ndarray, t: np.ndarray | None) -> np.ndarray:
    """(3, N) R^T (x - t) of the columns x (3, N) (t None: zero), by columns (no BLAS call)."""
    d = (x[0], x[1], x[2]) if t is None or not t.any() else (x[0] - t[0], x[1] - t[1],
                                                               x[2] - t[2])
    out = np.empty(x.shape)
    for k in range(3):
        out[k] = d[0] * R[0, k] + d[1] * R[1, k] + d[2] * R[2, k]
    return out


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
    if not commands.unverified.any():
        return
    P, Pd = _in_optical(optical, at, targets, v)
    check_aims(commands, P, Pd, targets)


def check_aims(commands: Commands, P: np.ndarray, Pd: np.ndarray, targets: np.ndarray) -> None:
    """:func:`verify_commands` on the targets already in O at the K commanded states.

    Args:
        commands: the commands.
        P: (K, 3) each command's target in O [m].
        Pd: (K, 3) its velocity relative to O, in O [m/s].
        targets: (K, 3) the targets in W [m] (for the message).

    Raises:
        AimError: as :func:`verify_commands`.
    """
    which = commands.unverified
    if not which.any():
        return
    axis = np.hypot(P[:, 0], P[:, 1]) / np.maximum(1.0, np.linalg.norm(P, axis=1))
    cross_v = np.hypot(Pd[:, 0], Pd[:, 1]) / np.maximum(1.0, np.linalg.norm(Pd, axis=1))
    bad = which & ~((axis <= AIM_TOL) & (cross_v <= AIM_TOL) & (P[:, 2] > 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise AimError(f"the aim at {targets[i].tolist()} failed its verification through "
                       f"the batch path: off-axis {axis[i]:.3g}, cross-axis velocity "
                       f"{cross_v[i]:.3g} (tolerance {AIM_TOL:g}); please report it")
