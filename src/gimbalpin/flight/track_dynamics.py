"""The limited gimbal of a track: every gimbal axis following the commands under its dynamics.

The commands are the track's (unchanged: sent as the aim asks); each gimbal joint role the rig has
among :data:`~gimbalpin.model.dynamics.AXIS_ROLES` (``gimbal_yaw``, ``gimbal_pitch``,
``gimbal_roll`` where present) follows its command (:meth:`~.track_states.Commands.axis_command`: a
2-axis gimbal's field ``<role>`` and feed-forward rate ``<role>_rate``, the state file's meaning
[rad], [rad/s]; a 3-axis head's joint angle and rate, its motor's) under its
:class:`~gimbalpin.model.dynamics.AxisDynamics`
(:func:`gimbalpin.flight.gimbal_dynamics.follow_commands`): with the feed-forward rates
(``feedforward``) or without (``angles_only``). The axis stops at its joint's limits where the
command is that joint's angle and the rig enforces them (a 3-axis head's three; a 2-axis gimbal's
pitch, and its yaw outside lock mode, where the field is a world heading); elsewhere the batch
path's clamp applies, as for the ideal gimbal. In lock mode the yaw axis's limits apply to the held
heading's rate, not to the motor's (which adds the body's yaw rate): a simplification while the
body's heading changes slowly.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..model.dynamics import AXIS_ROLES
from .gimbal_dynamics import AxisResponse, follow_commands

if TYPE_CHECKING:
    from ..model.dynamics import GimbalDynamics
    from ..motion.engine import Rig
    from .track_states import Commands

__all__ = ["axis_roles", "limited_axes"]


def axis_roles(rig: Rig, commands: Commands) -> tuple[str, ...]:
    """The gimbal joint roles of the rig that the commands set, in :data:`AXIS_ROLES` order."""
    return tuple(r for r in AXIS_ROLES if r in rig.joints
                 and getattr(commands, r, None) is not None)


def _range(rig: Rig, role: str) -> tuple[float, float]:
    """The axis's stops in its field's meaning [rad] ((-inf, inf): left to the batch path)."""
    two_axis = "stabilizer_roll" in rig.joints  # a separate stabilizer: joint-angle fields
    is_joint_angle = not two_axis or role == "gimbal_pitch" or (  # a head: its motors
        role == "gimbal_yaw" and rig.settings.stabilizer_mode != "lock")
    if not (rig.settings.enforce_limits and is_joint_angle):
        return -math.inf, math.inf
    slot = rig.joints[role]
    return float(slot.lower), float(slot.upper)


def limited_axes(rig: Rig, dynamics: GimbalDynamics, t: np.ndarray, commands: Commands,
                 strategy: str, max_step: float = 1e-3) -> dict[str, AxisResponse]:
    """Per axis role, the axis at every sample following the commands one way (module docstring).

    Args:
        rig: the rig (its joints, limits and mode).
        dynamics: every axis's limits.
        t: (N,) the sample times [s].
        commands: the track's commands.
        strategy: ``"angles_only"`` (the commands' rates not used) or ``"feedforward"``.
        max_step: the integrator's largest substep [s].
    """
    out = {}
    for role in axis_roles(rig, commands):
        angle, rate = commands.axis_command(role)
        lower, upper = _range(rig, role)
        out[role] = follow_commands(dynamics.axis(role), t, commands.t, angle,
                                    rate if strategy == "feedforward" else None, lower=lower,
                                    upper=upper, max_step=max_step)
    return out
