"""The commands of a track, K aims at once: the pointing solve over arrays, the choice in order.

:func:`gimbalpin.flight.track.track_flight` commands the gimbal at K samples; each command is
what :func:`gimbalpin.sensor.aim.aim` gives for that sample's state and the target then
(``clamp=True``, the solution nearest the previous command; at the nadir the yaw free, held
at the previous command's, else the vehicle's heading), or the previous command held where the
aim is singular (a rig whose yaw joint is the inner one) or the target beyond the gimbal's
axes; then, where those exact aims' rates exceed the gimbal's limits, the plan through the
nadir (:mod:`.track_plan`). Here the same solve runs on (K,) arrays
(:mod:`gimbalpin.sensor.pointing` on the array numerics):

1. Q (O at zero gimbal joint angles) and its twist for the K states: one pass of the batch
   path (:func:`gimbalpin.batch_motion`), the stabilizer's singularity raised as the aim does.
2. The roots of the pointing equations from every seed, and the rates' 2x2 system (rates and
   conditioning) at each root, as arrays.
3. The choice (:mod:`gimbalpin.sensor.aim_choice`, the aim's own key): over arrays, the
   candidates and, for every root the previous command may have taken, the root chosen at each
   command; then in order (the choice depends on the previous command) the loop follows that
   table. A command whose decision sits within a factor 2 of a threshold (the yaw axis, the
   rates' conditioning, a target near the optical centre's reach), beyond the distance budget,
   or with rates that overflow, or the yaw free there, is the single aim itself; where each
   joint's range is 2 pi or more, the candidates are chosen one command at a time
   (``aim_choice.choose``).
4. The state-file angles (lock mode's inverse over arrays) and the verification, as the aim's
   (:func:`~gimbalpin.flight.track_states.verify_commands`: the target on the axis and still
   within :data:`~gimbalpin.sensor.aim.AIM_TOL` on the batch path's O, tested equal to the
   reference path), else :class:`~gimbalpin.errors.AimError`; ``track_flight`` runs it
   (:func:`~gimbalpin.flight.track_states.check_aims`) on its feedforward gimbal's batch pass.

The exact aims (:func:`exact_commands`) equal a loop of single aims to round-off (1e-12 rad
here; tests/flight check it).
Frames: targets in W [m] (one per command), their velocity in W [m/s]; angles [rad], rates
[rad/s] in the state file's meaning.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_TARGET_DISTANCE
from ..errors import InvalidInputError, SingularityError
from ..motion.batch import batch_motion
from ..numerics import ARRAY
from ..sensor.aim import aim
from ..sensor.aim_choice import SAME_ROOT, choose, merged, pick, pick_arrays, representatives
from ..sensor.aim_solve import AIM_SINGULARITY_TOL
from ..sensor.pointing import Branch, axis_sine, rate_system, roots, screws_of
from ..state import State, StateBatch
from .series import name_the_row
from .track_plan import Exact, TrackCommands, announce, planned
from .track_states import target_in_optical, verify_commands, with_gimbal

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..motion.gimbal import GimbalChain
    from .replay import FlightSeries

__all__ = ["exact_commands", "track_commands"]

_TWO_PI = 2.0 * math.pi
_GIMBAL = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")
#: A decision this close (a factor) to its threshold is left to the single aim.
_MARGIN = 2.0
#: How each command was decided: aimed here, by the single aim, held (singular).
_AIMED, _SINGLE, _HELD = 1, 2, 3


def _aimed(rig: Rig, st: State, target: np.ndarray, v: np.ndarray,
           previous: tuple[float, float] | None, series: FlightSeries, j: int
           ) -> tuple[tuple[float, ...], bool, tuple[float, float], bool] | None:
    """The single aim of one command: (fields, out of reach, joints, yaw free), or None.

    None where singular (the target on the yaw axis of a rig whose yaw joint is the inner
    one); elsewhere the yaw is free there (held: the previous command's, else the vehicle's
    heading; the series' gimbal columns are not the gimbal's).

    Raises:
        SingularityError: the stabilizer's singularity at the sample (naming its row).
        InvalidInputError: the target there is beyond what the aim takes (farther than
            :data:`~gimbalpin.checks.costs.MAX_TARGET_DISTANCE`, or rates that overflow),
            naming the row: an input to fix, not a pose where the gimbal may hold.
    """
    try:
        a = aim(rig, st, target, v, previous=previous, clamp=True, current_yaw=False,
                warn=False)  # the track announces its rates beyond the limits
    except InvalidInputError as exc:
        raise name_the_row(series, exc, sample=j) from None
    except SingularityError as exc:
        if exc.kind == "stabilizer":
            raise name_the_row(series, exc, sample=j) from None
        return None
    return ((a.gimbal_yaw, a.gimbal_pitch, a.gimbal_yaw_rate, a.gimbal_pitch_rate),
            not a.reachable, (a.joint_yaw, a.joint_pitch), a.yaw_free)


def _candidates(chain: GimbalChain, yaw_outer: bool, found: list[Branch]
                ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None:
    """Each root's one candidate (yaw, pitch) [rad] and whether it is a new solution, (K,).

    A root equal (within :data:`~gimbalpin.sensor.aim_solve.SAME_ROOT`, modulo 2 pi) to an
    earlier one is not new, as in :func:`~gimbalpin.sensor.aim_solve.merged`. None where the
    limits do not give one candidate per root
    (:func:`~gimbalpin.sensor.aim_solve.representatives`).
    """
    out, seen = [], []
    for b in found:
        y, p = (b.theta1, b.theta2) if yaw_outer else (b.theta2, b.theta1)
        new = np.asarray(b.ok, dtype=bool).copy()
        for y0, p0, ok0 in seen:
            same = (ok0 & (np.abs(_wrapped(y - y0)) < SAME_ROOT)
                    & (np.abs(_wrapped(p - p0)) < SAME_ROOT))
            new &= ~same
        seen.append((y, p, np.asarray(b.ok, dtype=bool)))
        rep = representatives(chain, y, p)
        if rep is None:
            return None
        out.append((rep[0], rep[1], new))
    return out


def _choices(chain: GimbalChain, fast: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
             ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The choice at every command for each possible previous one, by the aim's own rule.

    Returns (the root chosen with no previous command (K,), whether the choice is within the
    limits (K,) (whatever the previous), and for each root r the root chosen when the previous
    command was root r's candidate at the sample before (clamped where none was within)).
    """
    first, inside = pick_arrays(chain, fast, None)
    (ly, hy), (lp, hp) = chain.limits
    table = []
    for y, p, _ in fast:
        was = (np.where(inside, y, np.clip(y, ly, hy)), np.where(inside, p, np.clip(p, lp, hp)))
        before = tuple(np.concatenate([[np.nan], x[:-1]]) for x in was)
        table.append(pick_arrays(chain, fast, before)[0])
    return first, inside, table


def _fill(out: np.ndarray, reach_out: Any, choice: np.ndarray,
          fast: list[tuple[np.ndarray, np.ndarray, np.ndarray]], inside: np.ndarray,
          systems: list[Any], chain: GimbalChain, yaw_outer: bool) -> None:
    """The fields (joint yaw, pitch, state rates) of the commands whose root ``choice`` chose.

    Beyond the limits: clamped to them, rates zero, out of reach (the single aim's ``clamp``).
    """
    at = np.flatnonzero(choice >= 0)
    b = choice[at]
    (ly, hy), (lp, hp) = chain.limits
    ins = inside[at]
    y = np.stack([f[0] for f in fast])[b, at]
    p = np.stack([f[1] for f in fast])[b, at]
    r = [np.where(ins, np.stack([x[k] for x, _ in systems])[b, at], 0.0) for k in (0, 1)]
    if not yaw_outer:
        r = r[::-1]
    out[0, at] = np.where(ins, y, np.clip(y, ly, hy))
    out[1, at] = np.where(ins, p, np.clip(p, lp, hp))
    out[2, at], out[3, at] = r
    reach_out[at] = ~ins


def _rate_systems(sc: Any, tq: tuple[np.ndarray, ...], found: list[Branch],
                  gain: tuple[float, float], dvq: tuple[np.ndarray, ...]
                  ) -> list[tuple[tuple[np.ndarray, np.ndarray], np.ndarray]]:
    """:func:`~gimbalpin.sensor.pointing.rate_system` at every root, in one call over (B, K)."""
    if not found:
        return []
    (x1, x2), cond = rate_system(sc, tq, np.stack([b.theta1 for b in found]),
                                 np.stack([b.theta2 for b in found]),
                                 np.stack([b.Z for b in found]), gain, dvq, ARRAY)
    return [((x1[b], x2[b]), cond[b]) for b in range(len(found))]


def _wrapped(x: np.ndarray) -> np.ndarray:
    return x - _TWO_PI * np.rint(x / _TWO_PI)


def exact_commands(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
                   index: np.ndarray, previous: tuple[float, float] | None = None,
                   sub: StateBatch | None = None) -> Exact:
    """The exact aims at the samples ``index``, each nearest the one before (module docstring).

    ``sub``: the series' states at ``index`` (:func:`with_gimbal`), if the caller has them.

    ``previous``: the (yaw, pitch) joint angles [rad] of the command before the first (None:
    none). Raises as :func:`track_commands`.
    """
    engine = rig.engine
    solver, chain = engine.solver, engine.gimbal
    sc = screws_of(rig)
    states = series.states
    K = len(index)
    sub = with_gimbal(states, index) if sub is None else sub
    t_w = targets[index]
    try:  # the target in Q (O at zero joint angles) and its velocity there: eq. (14), (18)
        _, t_q, dv = target_in_optical(
            rig, with_gimbal(sub, None, solver.yaw_for_joint(sub, np.zeros(K))), t_w, v,
            "ignore")
    except SingularityError as exc:  # the single aim raises it, naming the sample
        j = int(index[exc.index])
        _aimed(rig, states[j], targets[j], v, None, series, j)
        raise  # pragma: no cover - the single aim raised
    tq, dvq = (t_q[0], t_q[1], t_q[2]), (dv[:, 0], dv[:, 1], dv[:, 2])
    gain = solver.rate_gain if sc.yaw_outer else solver.rate_gain[::-1]
    with np.errstate(all="ignore"):
        line, sine = axis_sine(sc, tq, ARRAY)
        found = roots(sc, tq, ARRAY)
        systems = _rate_systems(sc, tq, found, gain, dvq)
    o1 = np.array(sc.o1)
    reach = np.linalg.norm(np.array(sc.o2) - o1) + np.linalg.norm(sc.o2)
    far = np.linalg.norm(t_w - sub.p_b_w, axis=1) > MAX_TARGET_DISTANCE * (1.0 - 1e-9)
    unsure = ((line < reach + 1e-6) | ((sine > AIM_SINGULARITY_TOL / _MARGIN)
                                         & (sine < AIM_SINGULARITY_TOL * _MARGIN))
              | far)  # the single aim decides (it also refuses a target beyond the budget)
    regular = ~unsure & ~(sine < AIM_SINGULARITY_TOL)
    # per command: its fields (yaw: the joint's where aimed here), how it was decided
    rows: dict[int, tuple[float, float, float, float]] = {}  # those not filled by _fill
    kind = np.zeros(K, dtype=np.int8)  # _AIMED here, _SINGLE (the single aim), _HELD (singular)
    reach_out = np.zeros(K, dtype=bool)
    free = np.zeros(K, dtype=bool)  # the yaw held (free: the single aim's)
    jrows: dict[int, tuple[float, float]] = {}  # the single aims' joint angles
    fast = _candidates(chain, sc.yaw_outer, found)
    (ly, hy), (lp, hp) = chain.limits
    low, high = AIM_SINGULARITY_TOL / _MARGIN, AIM_SINGULARITY_TOL * _MARGIN

    def single(i: int, j: int, previous: tuple[float, float] | None) -> Any:
        """The single aim of command i (sample j): its joint angles, or None where held."""
        one = _aimed(rig, states[j], targets[j], v, previous, series, j)
        if one is None:
            kind[i] = _HELD
            return None
        rows[i], reach_out[i], kind[i], jrows[i], free[i] = (one[0], one[1], _SINGLE, one[2],
                                                             one[3])
        return one[2]

    choice = np.full(K, -1)  # the root chosen here (fast path)
    if fast is not None:  # the choice for every previous root at once (module docstring)
        first, inside, table = _choices(chain, fast)
        # the aim's rates at each root: decided here (not singular, not the single aim's)
        here = [~(inside & (c < low))
                & (~inside | ((c > high) & np.isfinite(x[0]) & np.isfinite(x[1])))
                for x, c in systems]
        # (the arrays are read element by element only between runs: as Python numbers)
        # where a run of commands keeping root r (the table's choice after r is r, decided
        # here) stops: such a run is taken at once below, as the loop would one by one
        stops = [np.append(np.flatnonzero(~(regular & (x == r) & here[r])), K)
                 for r, x in enumerate(table)]
        picked = np.full(K, -1)
        last = -1  # the previous command's root, where it was the command at i - 1
        # ("root", i, n) or ("joints", (yaw, pitch))
        prev: tuple[Any, ...] | None = None if previous is None else ("joints", previous)

        def previous_() -> tuple[float, float] | None:
            if prev is None or prev[0] == "joints":
                return None if prev is None else prev[1]
            _, i0, n0 = prev
            a = (float(fast[n0][0][i0]), float(fast[n0][1][i0]))
            return a if inside[i0] else (min(max(a[0], ly), hy), min(max(a[1], lp), hp))

        index_l, i = index.tolist(), 0
        while i < K:
            if last >= 0:  # a run keeping root `last` (``stops``)
                e = int(stops[last][np.searchsorted(stops[last], i)])
                if e > i:
                    picked[i:e] = last
                    kind[i:e] = _AIMED
                    prev, i = ("root", e - 1, last), e
                    if i == K:
                        break
            j = index_l[i]
            n = -1
            if regular[i]:
                if prev is None:
                    n = int(first[i])
                elif last >= 0:
                    n = int(table[last][i])
                else:
                    cands = [(float(c[0][i]), float(c[1][i]), k) for k, c in enumerate(fast)
                             if c[2][i]]
                    n = pick(chain, cands, previous_())[3] if cands else -1
            last = -1
            if n >= 0 and here[n][i]:
                picked[i], kind[i], last, prev = n, _AIMED, n, ("root", i, n)
            else:  # near a threshold, or the yaw free (singular rates): the single aim
                got = single(i, j, previous_())
                prev = prev if got is None else ("joints", got)
            i += 1
        choice = picked
    else:
        branches = [Branch(*(np.asarray(x).tolist() for x in (b.theta1, b.theta2, b.Z, b.ok,
                                                               b.iterations))) for b in found]
        rates = [(x[0].tolist(), x[1].tolist(), c.tolist()) for x, c in systems]
        for i, j in enumerate(index.tolist()):
            sols = merged(branches, sc.yaw_outer, i) if regular[i] else []
            if sols:
                p = choose(chain, sols, previous, True, t_w[i])
                r1, r2, conds = rates[p.branch]
                c, x = conds[i], ((r1[i], r2[i]) if p.reachable else (0.0, 0.0))
                if not p.reachable or (c > high and math.isfinite(x[0])
                                       and math.isfinite(x[1])):
                    if not sc.yaw_outer:
                        x = (x[1], x[0])
                    rows[i] = (p.joint_yaw, p.joint_pitch, x[0], x[1])
                    kind[i], reach_out[i] = _AIMED, not p.reachable
                    previous = (p.joint_yaw, p.joint_pitch)
                    continue
            got = single(i, j, previous)  # near a threshold: the single aim
            previous = got if got is not None else previous
    out = np.zeros((4, K))
    for i, row in rows.items():
        out[:, i] = row
    reach_out = np.array(reach_out, dtype=bool)
    if fast is not None and (choice >= 0).any():
        _fill(out, reach_out, choice, fast, inside, systems, chain, sc.yaw_outer)
    aimed, sing = kind == _AIMED, kind == _HELD
    joints = out[:2].copy()  # the joint angles: the aimed rows' here, the single aims' below
    for i, row in jrows.items():
        joints[:, i] = row
    out[0] = np.where(aimed, solver.yaw_for_joint(sub, out[0]), out[0])
    held = tuple(min(max(0.0, lo), hi) for lo, hi in chain.limits)  # before any aim
    for i in np.flatnonzero(sing):
        if not (~sing[:i]).any():
            one_state = sub[int(i):int(i) + 1]
            out[0, i] = float(solver.yaw_for_joint(one_state, [held[0]])[0])
            out[1, i] = held[1]
            joints[:, i] = held
        else:
            out[:2, i] = out[:2, i - 1]
            joints[:, i] = joints[:, i - 1]
        out[2:, i] = 0.0
    return Exact(out, reach_out, sing, np.asarray(free, dtype=bool), joints, aimed & ~reach_out)


def track_commands(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
                   index: np.ndarray, verify: bool = True) -> TrackCommands:
    """The commands at the samples ``index`` (module docstring), planned through the nadir.

    The exact aims (:func:`exact_commands`), then where their rates exceed the rig's limits
    the plan through the nadir (:func:`~gimbalpin.flight.track_plan.planned`).

    Args:
        rig: the rig.
        series: the flight (its gimbal columns are ignored).
        targets: (N, 3) the target at every sample, in W [m].
        v: (3,) its velocity in W [m/s].
        index: (K,) the command samples, increasing.
        verify: verify the commands decided over arrays here, through the batch path; False:
            the caller does (:func:`verify_commands`, e.g. on its own batch pass over the
            commanded states), the commands to verify in ``Commands.unverified``.

    Raises:
        SingularityError: the stabilizer's singularity at a command's sample (naming it).
        AimError: an aim that fails its verification (a bug, never expected).
    """
    if rig.head == "3-axis":  # one head aim per command (:mod:`.track_heads`)
        from .track_heads import head_commands

        return head_commands(rig, series, targets, v, index)
    K = len(index)
    sub = with_gimbal(series.states, index)  # the command samples' states, indexed once

    def exact(rig: Rig, series: FlightSeries, targets: np.ndarray, v: np.ndarray,
              at: np.ndarray, previous: tuple[float, float] | None = None) -> Exact:
        return exact_commands(rig, series, targets, v, at, previous,
                              sub=sub if at is index else None)

    ex = planned(rig, series, targets, v, index, exact)
    commanded = with_gimbal(sub, None, *ex.out)
    result = TrackCommands(index=index, t=np.asarray(series.t)[index],
                           **{k: ex.out[n].copy() for n, k in enumerate(_GIMBAL)},
                           out_of_reach=ex.reach, singular=ex.singular, states=commanded,
                           unverified=ex.unverified, yaw_free=ex.free, plan=ex.plan,
                           joint_yaw=ex.joints[0], joint_pitch=ex.joints[1],
                           rates_within_limits=ex.within, rate_limits=ex.limits, rig=rig)
    if verify and result.unverified.any():
        o = batch_motion(rig, commanded, frames=("optical",), limits="ignore").optical
        verify_commands(result, o, np.arange(K), targets[index], v)
    announce(result)
    return result
