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

Through the nadir (the exact aims' joint rates, or a joint's step between two commands, beyond the
rig's limits with the target within :data:`~.track_plan.NADIR_CONE` of the vertical) a
yaw-roll-pitch head (its yaw the outer joint, its roll the middle one) plans, as a 2-axis gimbal
does, and says which in ``plan``: ``pitch_over`` where its pitch reaches past 90 deg, the yaw joint
held while the roll and pitch joints aim (:mod:`gimbalpin.sensor.head_hold`; the roll joint takes
the line of sight's sideways part) until the exact aims are within a step again; else ``yaw_ahead``,
the yaw joint turned at its rate limit from its angle before the segment to the exact aim's after
it, over |dyaw| / limit centred on the segment (ahead of time), the roll and pitch joints aiming. A
segment the held aims cannot serve keeps its exact aims. Rates beyond the limits left are
``rates_within_limits`` False and one :class:`~gimbalpin.errors.GimbalRateWarning` line
(:func:`~.track_plan.announce`); the limited gimbal of ``track`` shows what the limits do. A
yaw-pitch-roll head keeps its exact aims (its inner roll turns the camera about the optical axis).
Frames: targets in W [m], their velocity in W [m/s]; the fields [rad], [rad/s] in the state
file's meaning (a head's camera attitude).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError, SingularityError
from ..sensor.aim import aim
from ..sensor.rate_limits import gimbal_rate_limits
from .series import name_the_row
from .track_plan import NADIR_CONE, TrackCommands, announce
from .track_states import with_gimbal

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..sensor.aimed import AimResult
    from ..state import State
    from .replay import FlightSeries

__all__ = ["head_commands"]

_HALF_PI = 0.5 * math.pi
#: A joint step between two commands beyond this times what its rate limit turns in the
#: period is too fast (as :mod:`.track_plan`'s).
_STEP = 1.5


def _step(a: AimResult, b: AimResult) -> float:
    """The largest joint step [rad] from command b to a."""
    return max(abs(a.joint_yaw - b.joint_yaw), abs(a.joint_roll - b.joint_roll),
               abs(a.joint_pitch - b.joint_pitch))


def _near_nadir(state: State, target: np.ndarray) -> bool:
    """The target within NADIR_CONE of straight below (or above) the body."""
    d = target - state.p_b_w
    return math.hypot(d[0], d[1]) < math.tan(NADIR_CONE) * abs(d[2])


def _yaw_ahead(aims: list[AimResult | None], plan: np.ndarray, fast: np.ndarray, t: np.ndarray,
               limit: float, one: Callable[..., AimResult | None]) -> None:
    """Each segment of fast commands: the yaw joint turned at its limit, ahead of time.

    From its angle at the command before the segment to the exact aim's after it, over
    |dyaw| / ``limit`` centred on the segment, the roll and pitch joints
    aiming (:func:`gimbalpin.sensor.head_hold.held_aim`); the commands so planned are
    ``yaw_ahead``. A segment the held aims cannot serve (out of reach) keeps its exact aims.
    """
    K = len(aims)
    i = 0
    while i < K:
        if not fast[i]:
            i += 1
            continue
        s = i
        while i + 1 < K and fast[i + 1]:
            i += 1
        e, i = i, i + 1
        before, after = (aims[s - 1] if s else None), (aims[e + 1] if e + 1 < K else None)
        if before is None or after is None:
            continue
        y0, dy = before.joint_yaw, after.joint_yaw - before.joint_yaw
        span = abs(dy) / limit
        t0 = 0.5 * (t[s] + t[e]) - 0.5 * span  # centred on the segment
        rows = [k for k in range(K) if t0 <= t[k] <= t0 + span or s <= k <= e]
        rows = [k for k in rows if k >= 1]
        planned: dict[int, AimResult] = {}
        for k in rows:
            x = min(max((t[k] - t0) / span, 0.0), 1.0) if span > 0 else 1.0
            rate = math.copysign(limit, dy) if 0.0 < x < 1.0 else 0.0
            h = one(k, planned.get(k - 1, aims[k - 1]), hold_yaw=y0 + x * dy,
                    hold_yaw_rate=rate)
            if h is None or not h.reachable:
                planned = {}
                break
            planned[k] = h
        for k, h in planned.items():
            aims[k], plan[k] = h, "yaw_ahead"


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
    plan = np.full(K, "", dtype=object)
    limits = np.array(gimbal_rate_limits(rig))
    t = np.asarray(series.t, dtype=float)[index]
    yaw_outer = rig.head3.order[0] == "gimbal_yaw"
    # the yaw held, the roll and pitch joints aim: a yaw-roll-pitch head's (a yaw-pitch-roll
    # head's inner roll turns the camera about the optical axis, its pitch stays within 90 deg)
    holds = yaw_outer and rig.head3.order[1] == "gimbal_roll"
    pitch_over = holds and rig.joints["gimbal_pitch"].upper > _HALF_PI
    aims: list[AimResult | None] = [None] * K
    fast = np.zeros(K, dtype=bool)  # beyond the limits (rates, or the step) near the nadir
    previous, held = None, None  # the command before; the yaw joint held (a plan), or None

    def one(j: int, previous: AimResult | None, **kw: Any) -> AimResult | None:
        try:
            return aim(rig, states[j], targets[j], v, previous=previous, clamp=True,
                       current_yaw=False, warn=False, **kw)  # announced once below
        except InvalidInputError as exc:
            if "hold_yaw" in kw and exc.base_field == "hold_yaw":
                return None  # the other joints cannot aim from the held yaw: no plan here
            raise name_the_row(series, exc, sample=j) from None
        except SingularityError:
            return None

    for i, j in enumerate(index.tolist()):
        a = one(j, previous)
        if previous is not None and yaw_outer:
            too_fast = a is None or not a.rates_within_limits or _step(a, previous) > (
                _STEP * limits * (t[i] - t[i - 1])).min()
            fast[i] = too_fast and _near_nadir(states[j], targets[j])
            if pitch_over:
                if held is None and fast[i]:
                    held = previous.joint_yaw
                if held is not None and not too_fast:
                    held = None  # the exact aims again, within a step of the plan's last
                if held is not None:
                    h = one(j, previous, hold_yaw=held)
                    if h is None or not h.reachable:
                        held = None
                    else:
                        a, plan[i] = h, "pitch_over"
        aims[i] = a
        previous = a if a is not None else previous
    if holds and not pitch_over:
        _yaw_ahead(aims, plan, fast, t, float(limits[0]),
                   lambda i, prev, **kw: one(int(index[i]), prev, **kw))
    out = np.zeros((6, K))  # yaw, pitch, yaw_rate, pitch_rate, roll, roll_rate
    joints, rates = np.zeros((3, K)), np.zeros((3, K))  # (yaw, roll, pitch) joints
    reach, singular, free = (np.zeros(K, dtype=bool) for _ in range(3))
    within = np.ones(K, dtype=bool)
    previous = None
    for i, a in enumerate(aims):
        if a is None:  # gimbal lock, an attitude the axes do not reach: the previous held
            singular[i] = True
            if i:
                out[(0, 1, 4), i], joints[:, i] = out[(0, 1, 4), i - 1], joints[:, i - 1]
            continue
        st = a.state
        if st.gimbal_joints:  # (a plan's command exactly at the fields' singularity)
            st = previous.state if previous is not None else st
        out[:, i] = (st.gimbal_yaw, st.gimbal_pitch, st.gimbal_yaw_rate, st.gimbal_pitch_rate,
                     st.gimbal_roll, st.gimbal_roll_rate)
        joints[:, i] = (a.joint_yaw, a.joint_roll, a.joint_pitch)
        rates[:, i] = (a.joint_yaw_rate, a.joint_roll_rate, a.joint_pitch_rate)
        reach[i], free[i], within[i] = not a.reachable, a.yaw_free, a.rates_within_limits
        previous = a
    commanded = with_gimbal(states, index, joints[0], joints[2], rates[0], rates[2],
                            joints[1], rates[1], joints=True)
    result = TrackCommands(
        index=index, t=np.asarray(series.t)[index], gimbal_yaw=out[0], gimbal_pitch=out[1],
        gimbal_yaw_rate=out[2], gimbal_pitch_rate=out[3], gimbal_roll=out[4],
        gimbal_roll_rate=out[5], out_of_reach=reach, singular=singular, states=commanded,
        unverified=np.zeros(K, dtype=bool), yaw_free=free, plan=plan,
        joint_yaw=joints[0], joint_pitch=joints[2], rates_within_limits=within,
        rate_limits=gimbal_rate_limits(rig), head_joints=joints, head_joint_rates=rates,
        rig=rig)
    announce(result)
    return result
