"""The commands of a track on a 3-axis head: one head aim per command, each nearest the last.

:func:`gimbalpin.flight.track_commands.track_commands` hands a 3-axis rig here. Each command is
:func:`gimbalpin.sensor.aim.aim` at that sample's state and target
(:mod:`gimbalpin.sensor.head_aim`: the camera attitude with the target on the optical axis and the
image level, and the field rates that keep both still; ``clamp=True``; ``previous`` the command
before, so that passing over the target pitches past 90 deg where the pitch range allows instead of
turning the yaw by half a turn, and the yaw free at the nadir holds the previous command's heading,
else the vehicle's). Every aim verifies itself through the reference path (``unverified`` all
False). Where the head cannot hold the attitude (gimbal lock: the middle joint at +-90 deg; an
attitude its axes do not reach; an undefined heading) the previous command is held (``singular``),
as on a 2-axis rig.

The plan through the nadir of :mod:`.track_plan` (holding the yaw joint while the pitch alone aims)
is a 2-axis gimbal's; on a head the exact aims are kept, their joint rates checked against the rig's
limits (``rates_within_limits``, one :class:`~gimbalpin.errors.GimbalRateWarning` line,
:func:`~.track_plan.announce`) and the limited gimbal of ``track`` shows what the limits do with
them. Frames: targets in W [m], their velocity in W [m/s]; the fields [rad], [rad/s] in the state
file's meaning (a head's camera attitude).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidInputError, SingularityError
from ..sensor.aim import aim
from ..sensor.rate_limits import gimbal_rate_limits
from .series import name_the_row
from .track_plan import TrackCommands, announce
from .track_states import with_gimbal

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from .replay import FlightSeries

__all__ = ["head_commands"]


def head_commands(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
                  index: np.ndarray) -> TrackCommands:
    """The commands at the samples ``index`` on a 3-axis head (module docstring).

    Args:
        rig: a 3-axis rig.
        series: the flight (its gimbal columns are ignored).
        targets: (N, 3) the target at every sample, in W [m].
        v: (3,) its velocity in W [m/s].
        index: (K,) the command samples, increasing.

    Raises:
        InvalidInputError: a target beyond what the aim takes, naming the row.
    """
    states = series.states
    K = len(index)
    out = np.zeros((6, K))  # yaw, pitch, yaw_rate, pitch_rate, roll, roll_rate
    joints, rates = np.zeros((3, K)), np.zeros((3, K))  # (yaw, roll, pitch) joints
    reach, singular, free = (np.zeros(K, dtype=bool) for _ in range(3))
    within = np.ones(K, dtype=bool)
    previous = None
    for i, j in enumerate(index.tolist()):
        try:
            a = aim(rig, states[j], targets[j], v, previous=previous, clamp=True,
                    current_yaw=False, warn=False)  # announced once below
        except InvalidInputError as exc:
            raise name_the_row(series, exc, sample=j) from None
        except SingularityError:
            singular[i] = True  # the previous command held (zero before any), still
            if i:
                out[(0, 1, 4), i], joints[:, i] = out[(0, 1, 4), i - 1], joints[:, i - 1]
            continue
        st = a.state
        out[:, i] = (st.gimbal_yaw, st.gimbal_pitch, st.gimbal_yaw_rate, st.gimbal_pitch_rate,
                     st.gimbal_roll, st.gimbal_roll_rate)
        joints[:, i] = (a.joint_yaw, a.joint_roll, a.joint_pitch)
        rates[:, i] = (a.joint_yaw_rate, a.joint_roll_rate, a.joint_pitch_rate)
        reach[i], free[i], within[i] = not a.reachable, a.yaw_free, a.rates_within_limits
        previous = a
    commanded = with_gimbal(states, index, *out[:4], roll=out[4], roll_rate=out[5])
    result = TrackCommands(
        index=index, t=np.asarray(series.t)[index], gimbal_yaw=out[0], gimbal_pitch=out[1],
        gimbal_yaw_rate=out[2], gimbal_pitch_rate=out[3], gimbal_roll=out[4],
        gimbal_roll_rate=out[5], out_of_reach=reach, singular=singular, states=commanded,
        unverified=np.zeros(K, dtype=bool), yaw_free=free, plan=np.full(K, "", dtype=object),
        joint_yaw=joints[0], joint_pitch=joints[2], rates_within_limits=within,
        rate_limits=gimbal_rate_limits(rig), head_joint_rates=rates, rig=rig)
    announce(result)
    return result
