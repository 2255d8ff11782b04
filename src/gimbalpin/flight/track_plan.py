"""A track's plan through the nadir: where the exact aims' rates exceed the gimbal's limits.

Passing over (or beside) the target, the exact aim's yaw sweeps half a turn in the time the
line of sight takes to pass the yaw axis: 8 m/s at 3 cm from it is 267 rad/s, at the nadir
itself a step of pi between two commands. Where a command's yaw rate (the joint's, the URDF's
``velocity`` limit, :func:`gimbalpin.sensor.rate_limits.gimbal_rate_limits`) or the step from
the command before (more than 1.5 times what the limit turns in the period) exceeds it, the
commands of that stretch (a *segment*) are planned instead where the target comes within
:data:`NADIR_CONE` = 20 deg of the yaw axis there (a nadir to pass; elsewhere, and for a pitch
rate beyond its limit, the exact aims stay and are announced), in order of time:

* ``pitch_over`` where the pitch range allows past 90 deg (its upper limit beyond pi/2, or its
  lower below -pi/2): the yaw held at the command's before the segment, the pitch alone
  aiming (:func:`gimbalpin.sensor.aim.aim` with ``hold_yaw``), through the nadir and past 90
  deg: no half turn of the yaw. Taken where every command of the segment is within the pitch
  range.
* ``yaw_ahead`` otherwise: the yaw turns from its value before to the exact aim's after, at
  its rate limit, over |dyaw| / limit centred on the segment's worst command (ahead of time:
  it may start before the segment), the pitch aiming for the yaw of each command (clamped
  to its range, out of reach where it cannot).

The commands after a segment are the exact aims again, nearest the planned one before. The
planned commands are ``yaw_free`` (the yaw held, not aimed: the target off the optical axis by
its distance from the plane the pitch sweeps) and flagged with their plan. Rates beyond the
limits left (a pitch rate the plan cannot lower) are ``rates_within_limits`` False and one
:class:`~gimbalpin.errors.GimbalRateWarning` line (:func:`announce`). The joint
rates checked are the state rates times the core's ``rate_gain`` (lock mode's make-up of the
vehicle's turn left out); the MAVLink command checks the exact joint rates again
(:func:`gimbalpin.flight.mavlink_command.gimbal_command` with the rig).
Frames: targets in W [m], their velocity in W [m/s]; angles [rad], rates [rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import JointLimitError
from ..numerics import SCALAR
from ..sensor.aim import aim
from ..sensor.aim_solve import at_zero, base_of
from ..sensor.pointing import axis_sine
from ..sensor.rate_limits import RATE_LIMIT_TOL, gimbal_rate_limits, gimbal_roles, warn_rates
from .track_states import Commands

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from .replay import FlightSeries

__all__ = ["NADIR_CONE", "PLANS", "STEP_FACTOR", "Exact", "TrackCommands", "announce", "planned"]

#: The plans through the nadir (module docstring).
PLANS = ("pitch_over", "yaw_ahead")
#: A step between two commands beyond this many times what the rate limit turns is a jump.
STEP_FACTOR = 1.5
#: A segment is planned where the target comes this close [rad] to the yaw axis (the nadir).
NADIR_CONE = math.radians(20.0)


class Exact(NamedTuple):
    """K commands as arrays: the exact aims', then the planned ones.

    Attributes:
        out: (4, K) gimbal yaw, pitch [rad], yaw rate, pitch rate [rad/s] (state file's).
        reach: (K,) out of reach (clamped); singular: (K,) the previous command held.
        free: (K,) the yaw held (free at the nadir, or planned).
        joints: (2, K) the yaw and pitch joint angles [rad].
        unverified: (K,) decided over arrays (to verify on the batch path).
        plan: (K,) "" or the plan of :data:`PLANS`; within: (K,) rates within the limits.
        limits: the (yaw, pitch) joint rate limits [rad/s].
    """

    out: np.ndarray
    reach: np.ndarray
    singular: np.ndarray
    free: np.ndarray
    joints: np.ndarray
    unverified: np.ndarray
    plan: Any = None
    within: Any = None
    limits: Any = None


@dataclass(frozen=True, eq=False, kw_only=True)  # (kw_only: whatever Commands' defaults)
class TrackCommands(Commands):
    """:class:`~gimbalpin.flight.track_states.Commands` with the plan through the nadir.

    Attributes:
        yaw_free: (K,) the yaw held, not aimed (the nadir, or a plan).
        plan: (K,) "" (the exact aim) or the plan through the nadir (:data:`PLANS`).
        joint_yaw, joint_pitch: (K,) the joint angles [rad].
        rates_within_limits: (K,) the command's joint rates within the rig's limits.
        rate_limits: the joint rate limits [rad/s] (inf: none), in
            :func:`~gimbalpin.sensor.rate_limits.gimbal_roles` order.
    """

    yaw_free: np.ndarray
    plan: np.ndarray
    joint_yaw: np.ndarray
    joint_pitch: np.ndarray
    rates_within_limits: np.ndarray
    rate_limits: tuple[float, ...]

    def joint_rates(self) -> dict[str, np.ndarray]:
        """Role -> (K,) joint rates [rad/s] as checked (module docstring)."""
        if self.head_joint_rates is not None:
            return dict(zip(gimbal_roles(self.rig), self.head_joint_rates, strict=True))
        gain = self.rig.engine.solver.rate_gain
        return {"gimbal_yaw": gain[0] * self.gimbal_yaw_rate,
                "gimbal_pitch": gain[1] * self.gimbal_pitch_rate}

    def plan_summary(self) -> dict[str, Any]:
        """The plans used, the counts, the largest joint rates [rad/s] and the limits."""
        rates = self.joint_rates()
        used = [p for p in PLANS if np.any(self.plan == p)]
        return {"plans": used,
                "planned_commands": {p: int(np.sum(self.plan == p)) for p in used},
                "yaw_free_commands": int(np.sum(self.yaw_free)),
                "commands_beyond_rate_limits": int(np.sum(~self.rates_within_limits)),
                "max_joint_rate": {r: float(np.max(np.abs(x), initial=0.0))
                                   for r, x in rates.items()},
                "rate_limits": {r: _finite(x) for r, x in zip(rates, self.rate_limits,
                                                              strict=True)}}


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _badness(t: np.ndarray, ex: Exact, gain: tuple[float, float],
             limits: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(K,) how far beyond its limit each command's yaw is (> 1: beyond), and whether by a step.

    The yaw only: a pitch rate beyond its limit is no nadir a plan can pass (announced).
    """
    rate = np.abs(gain[0] * ex.out[2]) / limits[0]
    step = np.zeros(len(t))
    if len(t) > 1:
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.abs(np.diff(ex.joints[0])) / (limits[0] * np.diff(t)) / STEP_FACTOR
        step[1:] = np.nan_to_num(s, nan=0.0)
    return np.maximum(rate, step), step > rate


def _segment(bad: np.ndarray, start: int) -> tuple[int, int] | None:
    """The first run of commands beyond the limits from ``start`` (gaps of one merged)."""
    over = np.flatnonzero(bad[start:] > 1.0 + RATE_LIMIT_TOL) + start
    if not over.size:
        return None
    a = b = int(over[0])
    for k in over[1:].tolist():
        if k > b + 2:
            break
        b = k
    return a, b


def _near_nadir(rig: Rig, series: FlightSeries, targets: np.ndarray, index: np.ndarray,
                seg: tuple[int, int]) -> bool:
    """Some command of the segment sees the target within :data:`NADIR_CONE` of the yaw axis."""
    for i in range(seg[0], seg[1] + 1):
        j = int(index[i])
        st = series.states[j]
        zero = at_zero(rig, base_of(rig, st), st)
        if axis_sine(zero.screws, zero.local(targets[j]), SCALAR)[1] < math.sin(NADIR_CONE):
            return True
    return False


def _rows(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
          index: np.ndarray, span: range, yaw_at: Callable[[int], tuple[float, float]],
          previous: tuple[float, float], clamp: bool) -> list[tuple[int, Any]] | None:
    """The held-yaw aims of the commands ``span`` (None: one beyond the pitch range)."""
    out = []
    for i in span:
        j = int(index[i])
        yaw, rate = yaw_at(i)
        try:
            a = aim(rig, series.states[j], targets[j], v, previous=previous, clamp=clamp,
                    hold_yaw=yaw, hold_yaw_rate=rate, warn=False)
        except JointLimitError:
            return None
        out.append((i, a))
        previous = (a.joint_yaw, a.joint_pitch)
    return out


def _plan(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
          index: np.ndarray, t: np.ndarray, ex: Exact, seg: tuple[int, int], floor: int,
          bad: np.ndarray, by_step: np.ndarray, limits: tuple[float, float]
          ) -> tuple[str, list[tuple[int, Any]], int]:
    """(the plan, its aims (command, AimResult), the first command after it)."""
    a, b = seg
    K = len(index)
    chain = rig.engine.gimbal
    lo, hi = chain.limits[1]
    i0 = a - 1 if a > 0 else a
    entering = (float(ex.joints[0, i0]), float(ex.joints[1, i0]))
    if hi > math.pi / 2 + 1e-9 or lo < -math.pi / 2 - 1e-9:  # the pitch may pass 90 deg
        rows = _rows(rig, series, targets, v, index, range(a, b + 1),
                     lambda i: (entering[0], 0.0), entering, clamp=False)
        if rows is not None:
            return "pitch_over", rows, b + 1
    worst = a + int(np.argmax(bad[a:b + 1]))
    t_c = 0.5 * (t[worst - 1] + t[worst]) if by_step[worst] and worst > 0 else t[worst]
    y_out = float(ex.joints[0, min(b + 1, K - 1)])
    ly = limits[0]
    gain = rig.engine.solver.rate_gain[0]
    # ahead of time: the turn centred on the worst command, starting after the command before
    T = abs(y_out - entering[0]) / ly
    s0 = max(floor, min(a, int(np.searchsorted(t, t_c - 0.5 * T))))
    y_in = float(ex.joints[0, s0 - 1]) if s0 > 0 else entering[0]
    T = abs(y_out - y_in) / ly
    t_s = max(t_c - 0.5 * T, float(t[s0 - 1]) if s0 > 0 else float(t[s0]))
    sign = math.copysign(1.0, y_out - y_in)
    e = max(b + 1, int(np.searchsorted(t, t_s + T, side="right")))

    def yaw_at(i: int) -> tuple[float, float]:
        dt = min(max(float(t[i]) - t_s, 0.0), T)
        turning = t_s <= t[i] < t_s + T
        return y_in + sign * ly * dt, (sign * ly / gain if turning else 0.0)

    start = (y_in, float(ex.joints[1, s0 - 1]) if s0 > 0 else entering[1])
    rows = _rows(rig, series, targets, v, index, range(s0, min(e, K)), yaw_at, start,
                 clamp=True)
    assert rows is not None  # (clamped: never None)
    return "yaw_ahead", rows, min(e, K)


def planned(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
            index: np.ndarray, exact: Callable[..., Exact]) -> Exact:
    """The commands at ``index``: the exact aims, planned through the nadir (module doc).

    Args:
        rig: the rig.
        series: the flight (its gimbal columns are ignored).
        targets: (N, 3) the target at every sample, in W [m].
        v: (3,) its velocity in W [m/s].
        index: (K,) the command samples, increasing.
        exact: the exact aims of a run of commands, ``exact(rig, series, targets, v, index,
            previous=None)`` (:func:`~gimbalpin.flight.track_commands.exact_commands`).
    """
    limits = gimbal_rate_limits(rig)
    gain = rig.engine.solver.rate_gain
    t = np.asarray(series.t, dtype=float)[index]
    K = len(index)
    ex = exact(rig, series, targets, v, index)
    ex = ex._replace(plan=np.full(K, "", dtype=object))
    start = 0
    for _ in range(K):  # each pass plans at least one command further
        bad, by_step = _badness(t, ex, gain, limits)
        seg = _segment(bad, start)
        if seg is None:
            break
        if not _near_nadir(rig, series, targets, index, seg):
            start = seg[1] + 1  # no nadir there: the exact aims, announced
            continue
        name, rows, e = _plan(rig, series, targets, v, index, t, ex, seg, start, bad, by_step,
                              limits)
        for i, a in rows:
            ex.out[:, i] = (a.gimbal_yaw, a.gimbal_pitch, a.gimbal_yaw_rate, a.gimbal_pitch_rate)
            ex.joints[:, i] = (a.joint_yaw, a.joint_pitch)
            ex.reach[i], ex.free[i], ex.plan[i] = not a.reachable, True, name
            ex.singular[i] = ex.unverified[i] = False
        if e < K:  # the exact aims again, nearest the last planned command
            rest = exact(rig, series, targets, v, index[e:],
                         previous=(float(ex.joints[0, e - 1]), float(ex.joints[1, e - 1])))
            for mine, theirs in zip(ex[:6], rest[:6], strict=True):
                mine[..., e:] = theirs
        start = max(e, seg[0] + 1)
        if e >= K:
            break
    rate = np.maximum(np.abs(gain[0] * ex.out[2]) / limits[0],
                      np.abs(gain[1] * ex.out[3]) / limits[1])
    return ex._replace(within=rate <= 1.0 + RATE_LIMIT_TOL, limits=limits)


def announce(commands: TrackCommands) -> None:
    """One :class:`~gimbalpin.errors.GimbalRateWarning` line: rates beyond limits.

    Only where a command's joint rates exceed the limits (module docstring).
    """
    beyond = ~commands.rates_within_limits
    if not beyond.any():
        return
    rates = list(commands.joint_rates().values())
    k = int(np.argmax(np.max([np.abs(r) / lim for r, lim in zip(rates, commands.rate_limits,
                                                                 strict=True)], axis=0)))
    warn_rates(f"track: {int(beyond.sum())} of {len(beyond)} commands (the worst at "
               f"{float(commands.t[k]):.3f} s)", tuple(float(r[k]) for r in rates),
               commands.rate_limits, "; flagged in rates_within_limits", stacklevel=4)
