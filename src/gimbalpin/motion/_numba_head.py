"""The batch path's one compiled pass on a 3-axis head: the head's solve and the chain, fused.

:func:`head_pass` is :func:`gimbalpin.motion._numba_batch.batch_pass`'s counterpart for a rig
with a 3-axis head (``rig.head == "3-axis"``, :class:`~gimbalpin.configuration.HeadSolver`):
for each chunk of :data:`~._numba_chain.CH` states, the head's joints on each state's floats,
then the chain across the chunk (:mod:`._numba_chain`'s stages, the 2-axis pass's own), every
result written once into arrays the caller allocated (:func:`.batch_kernel.run_head`).

The head's maths is not written here: :func:`gimbalpin.configuration.head3.target_attitude`,
:func:`~gimbalpin.configuration.head3.solve_head`, its refusal
(:func:`~gimbalpin.configuration.head3.refused`), lock mode's
:func:`~gimbalpin.configuration.lock.held_heading` and the limits'
:func:`~gimbalpin.configuration.limits.beyond` and
:func:`~gimbalpin.configuration.limits.clip_flag` are compiled from their own code
(:func:`._numba_batch._twin`) and called with its :data:`~._numba_batch.XP`. This module only
orders the calls as :meth:`HeadSolver.joints <gimbalpin.configuration.HeadSolver.joints>`
does: the solve, the state's own joint angles where ``gimbal_joints`` is true, then the
limit policy on all three joints. A state the numpy code refuses (gimbal lock, an undefined
heading, an unreachable attitude, or beyond a limit with policy ``"raise"``) stops the pass:
its index is returned and the caller lets the numpy code raise the error.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import overload

from ..configuration import head3
from ._numba import _kernel
from ._numba_batch import (
    CLAMP,
    RAISE,
    XP,
    _beyond,
    _clip_flag,
    _held_heading,
    _rows,
    _twin,
    chunk_core,
    core_of,
    drive,
)
from ._numba_chain import CH

__all__ = ["head_pass"]

_target = _twin(head3.target_attitude)
_solve = _twin(head3.solve_head)
_refused = _twin(head3.refused)

#: Rows of the chunk's state buffer Z (each CH numbers): the body (rows 0-17, as a chain
#: step's), the state's gimbal fields (yaw, roll, pitch, their rates: the roles' order),
#: gimbal_joints (1.0 or 0.0), lock_yaw, omega_B in B; then the role joints: the chain's trig
#: rows (cos, sin of role r at _TRIG + 2r, + 2r + 1; its rate at _TRIG + 8 + r), the angles,
#: the clamp flags, the verdict.
_FIELDS, _GIVEN, _HELD, _WB, _TRIG, _Q, _CLAMP, _FAIL, _ZROWS = 18, 24, 25, 26, 29, 41, 44, 47, 48


@njit(inline="always")
def _state(Z, k, K, R, wb, held, order, lim, raise_, clamp):  # noqa: D417
    """State k of :func:`_joints`, its held heading given (None in follow mode)."""
    F = _FIELDS * CH + k
    fy, fr, fp = Z[F], Z[F + CH], Z[F + 2 * CH]
    ry, rr, rp = Z[F + 3 * CH], Z[F + 4 * CH], Z[F + 5 * CH]
    given = Z[_GIVEN * CH + k] != 0.0
    Rc, w, h = _target(R, wb, fy, fp, fr, ry, rp, rr, held, XP)
    sol = _solve(K, R, wb, Rc, w, XP)
    fail = _refused(sol, h, given, XP)
    q, qd = sol.q, sol.rates
    a0, a1, a2 = (fy, fr, fp) if given else (q[order[0]], q[order[1]], q[order[2]])
    w0, w1, w2 = (ry, rr, rp) if given else (qd[order[0]], qd[order[1]], qd[order[2]])
    if raise_:
        fail = fail | _beyond(a0, lim[0], lim[1]) | _beyond(a1, lim[2], lim[3]) | _beyond(
            a2, lim[4], lim[5])
    c0 = c1 = c2 = False
    if clamp:
        a0, c0 = _clip_flag(a0, lim[0], lim[1], XP)
        a1, c1 = _clip_flag(a1, lim[2], lim[3], XP)
        a2, c2 = _clip_flag(a2, lim[4], lim[5], XP)
    A, T, C = _Q * CH + k, (_TRIG + 8) * CH + k, _CLAMP * CH + k
    Z[A], Z[A + CH], Z[A + 2 * CH] = a0, a1, a2
    Z[T], Z[T + CH], Z[T + 2 * CH] = w0, w1, w2
    Z[C], Z[C + CH] = 1.0 if c0 else 0.0, 1.0 if c1 else 0.0
    Z[C + 2 * CH] = 1.0 if c2 else 0.0
    Z[_FAIL * CH + k] = 1.0 if fail else 0.0


@njit(nogil=True, error_model="numpy")
def _joints(Z, m, K, lock, config_yaw, order, lim, policy):  # noqa: D417
    """The head's joints of a chunk's m states, from Z's body and field rows (module doc).

    K: the head's :class:`~gimbalpin.configuration.head3.HeadConstants`; config_yaw: lock
    mode's heading where a state gives none; order: the chain's position of each role's
    joint; lim: the roles' (lo, hi) [rad], flat. Writes Z's angle, rate, clamp and verdict
    rows. Each loop has its mode and policy as constants (the compiler unswitches them).
    """
    raise_, clamp = policy == RAISE, policy == CLAMP
    W = _WB * CH
    if lock:
        for k in range(m):
            held = _held_heading(config_yaw, Z[_HELD * CH + k], XP)
            _state(Z, k, K, _rows(Z, k), (Z[W + k], Z[W + CH + k], Z[W + 2 * CH + k]), held,
                   order, lim, raise_, clamp)
    else:
        for k in range(m):
            _state(Z, k, K, _rows(Z, k), (Z[W + k], Z[W + CH + k], Z[W + 2 * CH + k]), None,
                   order, lim, raise_, clamp)


@overload(chunk_core)
def _core(Z, c0, m, core):  # noqa: D417
    """The head's core of a chunk (:func:`._numba_batch.chunk_core`): its fields, its joints."""
    if not core_of(core, head3.HeadConstants):
        return None

    def impl(Z, c0, m, core):
        K, w_b, fields, given, lock_yaw, lock, config_yaw, order, lim, policy = core
        for r in range(6):
            row = fields[r]
            for k in range(m):
                Z[(_FIELDS + r) * CH + k] = row[c0 + k]
        has_lock = lock_yaw.shape[0] > 0
        for k in range(m):
            g = c0 + k
            Z[_GIVEN * CH + k] = given[g]
            Z[_HELD * CH + k] = lock_yaw[g] if has_lock else np.nan
            Z[_WB * CH + k], Z[(_WB + 1) * CH + k] = w_b[g, 0], w_b[g, 1]
            Z[(_WB + 2) * CH + k] = w_b[g, 2]
        _joints(Z, m, K, lock, config_yaw, order, lim, policy)

    return impl


@_kernel(nogil=True, fastmath={"contract"})
def head_pass(R_wb, p_b, v_b, w_b, fields, given, lock_yaw, K, lock, config_yaw, order, lim,
              policy, parent, Rs, ts, role, axis, fparent, fR, ft, support, want, x, u, Q, QD,
              CL, RT, P, W, V, PC, PV):  # noqa: D417
    """The batch path for N states of a 3-axis head: its joints, then the chain (module doc).

    Inputs, per state: R_wb (N, 3, 3), p_b, v_b (N, 3) in W [m, m/s], w_b (N, 3) omega_B in
    B [rad/s], fields (6, N) the gimbal fields in the roles' order (yaw, roll, pitch [rad],
    their rates [rad/s]), given (N,) 1.0 where ``gimbal_joints``, lock_yaw (N,) or empty (the
    config's heading for all); the head's constants (K, lock, config_yaw, order, lim, policy:
    :func:`_joints`) and the chain's arrays
    (:class:`~gimbalpin.motion.batch_kernel.ChainArrays`, roles in the head's order). Writes
    Q, QD (3, N) the joints' angles [rad] and rates [rad/s], CL (3, N) the clamp flags, and
    the frames, points and verdict as :func:`gimbalpin.motion._numba_batch.batch_pass`.
    """
    return drive(R_wb, p_b, v_b, w_b, (K, w_b, fields, given, lock_yaw, lock, config_yaw, order,
                                       lim, policy),
                 _ZROWS, (_FAIL, _Q, _TRIG, _CLAMP), (0, 3), policy == CLAMP,
                 (parent, Rs, ts, role, axis, fparent, fR, ft, support), want, x, u, Q, QD, CL,
                 (RT, P, W, V), PC, PV)
