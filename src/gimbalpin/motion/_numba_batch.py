"""The batch path's one compiled pass: configuration core and chain, fused (numba).

Imported by :mod:`.batch_kernel` once numba runs. :func:`batch_pass` runs, for each chunk of
:data:`~._numba_chain.CH` states of a batch, first the configuration core on each state's
floats, then the rig's chain across the chunk (:mod:`._numba_chain`'s stages), and writes every
result once, into arrays the caller allocated. The loop over the chunks is :func:`drive`, which
a 3-axis head's pass (:mod:`._numba_head`) runs too, with its own core (:func:`chunk_core`).

The configuration core is not written here: the functions of :mod:`gimbalpin.configuration`
(:func:`~gimbalpin.configuration.levelling.level_note`,
:func:`~gimbalpin.configuration.levelling.level_general`, the subproblems they call, lock
mode's :func:`~gimbalpin.configuration.lock.lock_joint`, the limits'
:func:`~gimbalpin.configuration.limits.beyond` and
:func:`~gimbalpin.configuration.limits.clip_flag`) are compiled from their own code
(:func:`_twin`: the function's code object with its module's names bound to their compiled
twins), called with :data:`XP`, a namespace of compiled functions with the names of
:class:`gimbalpin.numerics.Numerics` (its ``atan2`` :func:`._numba_math.atan2`, which the
compiler vectorises). Only the order of the calls (which mode, which policy) is
this module's. The core is compiled without ``fastmath``: its operations round as numpy's do,
so that a state is singular or beyond a limit here exactly where the numpy code says so (the
caller lets the numpy code raise the error: :mod:`.batch_kernel`).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit
from numba import types as types_nb
from numba.core.errors import NumbaIRAssumptionWarning
from numba.core.imputils import lower_constant
from numba.extending import models, overload, overload_method, register_model, typeof_impl

from .. import vectors
from ..configuration import head3, levelling, limits, lock, subproblems
from ._numba import _kernel
from ._numba_chain import _ROWS, CH, chunk_out
from ._numba_math import atan2
from ._numba_store import NT_MIN, fence

__all__ = ["XP", "NumbaIRAssumptionWarning", "batch_pass", "chunk_core", "core_of", "drive"]

#: The modules whose functions :func:`_twin` compiles when a compiled function calls them.
_CORE = {m.__name__ for m in (head3, levelling, limits, lock, subproblems, vectors)}
_TWINS: dict[Callable[..., Any], Any] = {}


class _Numerics:
    """:class:`gimbalpin.numerics.Numerics`'s functions on one float each, for compiled code.

    A numba type of its own whose methods are overloads inlined where they are called (a
    namespace of plain compiled functions would be called, not inlined, and its loops would
    not vectorise).
    """


class _NumericsType(types_nb.Dummy):
    def __init__(self) -> None:
        super().__init__(name="gimbalpin.Numerics")


_NUMERICS_TYPE = _NumericsType()
register_model(_NumericsType)(models.OpaqueModel)


@typeof_impl.register(_Numerics)
def _typeof_numerics(val: Any, c: Any) -> _NumericsType:
    return _NUMERICS_TYPE


@lower_constant(_NumericsType)
def _numerics_constant(context: Any, builder: Any, ty: Any, pyval: Any) -> Any:
    return context.get_dummy_value()


def _unary(fn: Callable[[Any], Any]) -> Callable[..., Any]:
    """The overload of a method of one float: ``fn`` itself, inlined where it is called."""
    def typer(self, x):  # noqa: ANN001, ANN202
        return lambda self, x: fn(x)

    return typer


for _name, _fn in (("sqrt", math.sqrt), ("abs", abs), ("cos", math.cos), ("sin", math.sin),
                   ("rint", np.rint), ("isnan", math.isnan)):
    overload_method(_NumericsType, _name, inline="always")(_unary(_fn))


@overload_method(_NumericsType, "atan2", inline="always")
def _atan2(self, y, x):  # noqa: D103
    return lambda self, y, x: atan2(y, x)


@overload_method(_NumericsType, "where", inline="always")
def _where(self, c, a, b):  # noqa: D103
    return lambda self, c, a, b: a if c else b


@overload_method(_NumericsType, "clip", inline="always")
def _clip(self, x, lo, hi):  # noqa: D103
    return lambda self, x, lo, hi: min(max(x, lo), hi)


#: The namespace the compiled core is called with (module docstring).
XP = _Numerics()


def _twin(fn: Callable[..., Any]) -> Any:
    """The compiled twin of a core function: its own code, its callees' twins (module doc)."""
    if fn not in _TWINS:
        names = dict(fn.__globals__)
        for name in fn.__code__.co_names:
            value = names.get(name)
            if isinstance(value, types.FunctionType) and value.__module__ in _CORE:
                names[name] = _twin(value)
        _TWINS[fn] = njit(inline="always")(types.FunctionType(
            fn.__code__, names, fn.__name__, fn.__defaults__, fn.__closure__))
    return _TWINS[fn]


_level_note = _twin(levelling.level_note)
_level_general = _twin(levelling.level_general)
_singular = _twin(levelling.singular)
_held_heading = _twin(lock.held_heading)
_lock_joint = _twin(lock.lock_joint)
_beyond = _twin(limits.beyond)
_clip_flag = _twin(limits.clip_flag)

@njit(nogil=True)
def load_body(R_wb, p_b, v_b, w_b, Z, c0, m):  # noqa: D417
    """Z's first 18 rows: the body of states c0 .. c0 + m - 1.

    (R_WB row-major, p_B, omega_B in W, v_B: a chain step's rows.)
    """
    for k in range(m):
        g = c0 + k
        wx, wy, wz = w_b[g, 0], w_b[g, 1], w_b[g, 2]
        for i in range(3):
            r0, r1, r2 = R_wb[g, i, 0], R_wb[g, i, 1], R_wb[g, i, 2]
            Z[3 * i * CH + k], Z[(3 * i + 1) * CH + k] = r0, r1
            Z[(3 * i + 2) * CH + k] = r2
            Z[(9 + i) * CH + k] = p_b[g, i]
            Z[(12 + i) * CH + k] = r0 * wx + r1 * wy + r2 * wz
            Z[(15 + i) * CH + k] = v_b[g, i]


def core_of(core: Any, cls: type) -> bool:
    """True where a :func:`chunk_core` core's numba type is a tuple whose first member is a cls."""
    return isinstance(core, types_nb.BaseTuple) and getattr(
        core.types[0], "instance_class", None) is cls


def chunk_core(Z, c0, m, core):  # noqa: ANN001, ANN201
    """A pass's configuration core on a chunk (compiled code only: numba overloads).

    Each pass registers its own (``numba.extending.overload``) for its ``core``, a tuple of
    its inputs whose first member, its constants' class, says whose it is. It reads states
    c0 .. c0 + m - 1 of its inputs and writes Z's rows (:func:`drive`).
    """
    raise NotImplementedError("compiled code only")


@njit(nogil=True)
def drive(R_wb, p_b, v_b, w_b, core, zrows, rows, roles, clamp, chain, want, x, u, Q, QD, CL,
          frames, PC, PV):  # noqa: D417
    """A compiled pass over N states: for each chunk, the body, the core, then the results.

    R_wb (N, 3, 3), p_b, v_b (N, 3) in W [m, m/s], w_b (N, 3) omega_B in B [rad/s]; core: the
    pass's core's inputs (:func:`chunk_core`); zrows: the rows of its state buffer Z (the
    first 18 the body's, :func:`load_body`); rows, roles, clamp: :func:`chunk_out`'s; chain,
    want, x, u and the results as :func:`chunk_out` takes them. Returns the index of the
    first state failing a check (the results then incomplete), else -1 - the points' flags.
    """
    n = R_wb.shape[0]
    buf = np.empty((chain[0].shape[0] + 2) * _ROWS * CH)  # the steps, a frame, a placement
    Z = np.empty(zrows * CH)
    nt = n >= NT_MIN  # a result larger than the caches: written past them (._numba_store)
    pts = np.empty(6 * CH)  # the chunk's points (PC's, then PV's), copied like the frames
    odd = 0
    for c0 in range(0, n, CH):
        m = min(CH, n - c0)
        load_body(R_wb, p_b, v_b, w_b, Z, c0, m)
        chunk_core(Z, c0, m, core)
        bad, flags = chunk_out(Z, rows, roles, c0, m, nt, clamp, buf, chain, want, x, u, Q, QD,
                               CL, frames, PC, PV, pts)
        if bad >= 0:
            return bad
        odd |= flags
    fence()
    return -1 - odd


#: Modes and policies as the kernel's integers.
FOLLOW, LOCK, NONE = 0, 1, 2
RAISE, CLAMP, IGNORE = 0, 1, 2


#: Rows of the chunk's state buffer Z (each CH numbers): the body (rows 0-17, as a chain
#: step's: R_WB row-major, p_B, omega_B in W, v_B), the states' gimbal fields, the
#: levelling's fields, then the role joints: the chain's trig rows (cos, sin of role r at
#: _TRIG + 2r, + 2r + 1; its rate at _TRIG + 8 + r), the angles, the clamp flags, the verdict.
_GIM, _LOCK, _LEV, _TRIG, _Q, _CLAMP, _FAIL, _ZROWS = 18, 22, 23, 36, 48, 52, 54, 55


@njit(inline="always")
def _at(Z, row, k):  # noqa: D103
    return Z[row * CH + k]


@njit(inline="always")
def _rows(Z, k):  # noqa: D103
    return ((Z[k], Z[CH + k], Z[2 * CH + k]), (Z[3 * CH + k], Z[4 * CH + k], Z[5 * CH + k]),
            (Z[6 * CH + k], Z[7 * CH + k], Z[8 * CH + k]))


@njit(inline="always")
def _store(lev, Z, k):  # noqa: D103
    o = _LEV * CH + k
    (Z[o], Z[o + CH], Z[o + 2 * CH], Z[o + 3 * CH], Z[o + 4 * CH], Z[o + 5 * CH],
     Z[o + 6 * CH], Z[o + 7 * CH], Z[o + 8 * CH], Z[o + 9 * CH], Z[o + 10 * CH],
     Z[o + 11 * CH], Z[o + 12 * CH]) = lev


@njit(nogil=True, error_model="numpy")
def _level(Z, m, note, K):  # noqa: D417
    """The levelling of a chunk's m states, from Z's body rows into its levelling rows.

    note: the note's chain (else the general solve with K,
    :class:`~gimbalpin.configuration.levelling.LevelConstants`). One buffer read and written,
    so that the compiler vectorises the loop.
    """
    if note:
        for k in range(m):
            R = _rows(Z, k)
            _store(_level_note(R, (_at(Z, 12, k), _at(Z, 13, k), _at(Z, 14, k)), XP), Z, k)
    else:
        for k in range(m):
            R = _rows(Z, k)
            _store(_level_general(K, R, (_at(Z, 12, k), _at(Z, 13, k), _at(Z, 14, k)), XP),
                   Z, k)


@njit(inline="always")
def _joint(Z, k, lock, roll_outer, lk, lim, raise_, clamp):  # noqa: D417
    """State k of :func:`_joints` (``lock``, ``raise_``, ``clamp``: constants where inlined)."""
    L = _LEV * CH + k
    jy, jp = _at(Z, _GIM, k), _at(Z, _GIM + 1, k)
    jr, pr = _at(Z, _GIM + 2, k), _at(Z, _GIM + 3, k)
    low = _singular(Z[L + 8 * CH], Z[L + 9 * CH], XP)
    fail = low[0] | low[1]
    if lock:
        held = _held_heading(lk[2], _at(Z, _LOCK, k), XP)
        jy, jr = _lock_joint(lk[0], lk[1], held, jy, jr, Z[L + 10 * CH], Z[L + 11 * CH],
                             Z[L + 12 * CH], XP)
    if raise_:
        fail = fail | _beyond(jy, lim[0], lim[1]) | _beyond(jp, lim[2], lim[3])
    fy = fp = False
    if clamp:
        jy, fy = _clip_flag(jy, lim[0], lim[1], XP)
        jp, fp = _clip_flag(jp, lim[2], lim[3], XP)
    q_o, q_i, c_o, s_o = Z[L], Z[L + CH], Z[L + 2 * CH], Z[L + 3 * CH]
    c_i, s_i, r_o, r_i = Z[L + 4 * CH], Z[L + 5 * CH], Z[L + 6 * CH], Z[L + 7 * CH]
    T, A = _TRIG * CH + k, _Q * CH + k
    Z[T], Z[T + CH] = (c_o, s_o) if roll_outer else (c_i, s_i)
    Z[T + 2 * CH], Z[T + 3 * CH] = (c_i, s_i) if roll_outer else (c_o, s_o)
    Z[T + 8 * CH], Z[T + 9 * CH] = (r_o, r_i) if roll_outer else (r_i, r_o)
    Z[T + 10 * CH], Z[T + 11 * CH] = jr, pr
    Z[A], Z[A + CH] = (q_o, q_i) if roll_outer else (q_i, q_o)
    Z[A + 2 * CH], Z[A + 3 * CH] = jy, jp
    Z[_CLAMP * CH + k], Z[(_CLAMP + 1) * CH + k] = 1.0 if fy else 0.0, 1.0 if fp else 0.0
    Z[_FAIL * CH + k] = 1.0 if fail else 0.0


@njit(nogil=True, error_model="numpy")
def _joints(Z, m, mode, roll_outer, lk, lim, policy):  # noqa: D417
    """The role joints of a chunk's m states, from Z's gimbal and levelling rows (module doc).

    lk = (sign, h0, config heading) of lock mode; lim = (yaw lo, hi, pitch lo, hi) [rad].
    Writes Z's trig, angle, clamp and verdict rows (verdict 1.0: at the singularity, or beyond
    a limit with policy ``raise``). Each loop has its mode and policy as constants, so that
    it runs without branches (vectorised).
    """
    if mode == NONE:  # S rigid on B: the stabilizer joints at zero, never singular
        for k in range(m):
            L = _LEV * CH + k
            Z[L] = Z[L + CH] = Z[L + 3 * CH] = Z[L + 5 * CH] = 0.0
            Z[L + 6 * CH] = Z[L + 7 * CH] = 0.0
            Z[L + 2 * CH] = Z[L + 4 * CH] = Z[L + 8 * CH] = Z[L + 9 * CH] = 1.0
    lock, check, clip = mode == LOCK, policy == RAISE, policy == CLAMP
    for k in range(m):  # the three flags are the same for every state: the compiler unswitches
        _joint(Z, k, lock, roll_outer, lk, lim, check, clip)


@overload(chunk_core)
def _core(Z, c0, m, core):  # noqa: D417
    """The 2-axis core of a chunk (:func:`chunk_core`): fields, levelling, joints."""
    if not core_of(core, levelling.LevelConstants):
        return None

    def impl(Z, c0, m, core):
        K, yaw, pitch, yaw_rate, pitch_rate, lock_yaw, mode, note, roll_outer, lk, lim, policy \
            = core
        for k in range(m):
            g = c0 + k
            Z[_GIM * CH + k], Z[(_GIM + 1) * CH + k] = yaw[g], pitch[g]
            Z[(_GIM + 2) * CH + k], Z[(_GIM + 3) * CH + k] = yaw_rate[g], pitch_rate[g]
        if mode == LOCK:
            has_lock = lock_yaw.shape[0] > 0
            for k in range(m):
                Z[_LOCK * CH + k] = lock_yaw[c0 + k] if has_lock else np.nan
        if mode != NONE:
            _level(Z, m, note, K)
        _joints(Z, m, mode, roll_outer, lk, lim, policy)

    return impl


@_kernel(nogil=True, fastmath={"contract"})
def batch_pass(R_wb, p_b, v_b, w_b, yaw, pitch, yaw_rate, pitch_rate, lock_yaw, mode, note, K,
               roll_outer, lk, lim, policy, parent, Rs, ts, role, axis, fparent, fR, ft,
               support, want, x, u, Q, QD, CL, RT, P, W, V, PC, PV):  # noqa: D417
    """The batch path for N states: the configuration core, then the chain (module doc).

    Inputs, per state: R_wb (N, 3, 3), p_b, v_b (N, 3) in W [m, m/s], w_b (N, 3) omega_B in
    B [rad/s], the gimbal fields (N,) [rad, rad/s], lock_yaw (N,) or empty (the config's
    heading for all); the core's constants (mode, note: the
    note's chain, K: :class:`~gimbalpin.configuration.levelling.LevelConstants`, roll_outer,
    lk, lim, policy) and the chain's arrays
    (:class:`~gimbalpin.motion.batch_kernel.ChainArrays`). Writes Q, QD (their first 2 to 4
    rows), CL as :func:`_core` and, for each frame f of
    :data:`~gimbalpin.motion.batch_kernel.FRAMES` with want[f] >= 0, its pose and twist in
    slot want[f] of RT (M, 3, 3, N) (RT[m, c, i] = R_wf[i, c]), P, W,
    V (M, 3, N) (world axes). Where x is not empty (points in W [m], flat: one (3,) for all
    states or 3N; u their velocities, flat likewise, or empty), eq. (18)'s one compiled kernel
    (:func:`gimbalpin.motion._numba.batch_points`) gives each state's point in C and its
    velocity relative to C, in C (PC, PV, flat 3N), on the chunk's camera frame while it is
    in cache. Stops at the first chunk with a state failing a check and returns that state's
    index; else -1, or -1 - flags where a point's position (flag 1) or velocity (flag 2) in C
    is not finite (a NaN or an infinity in x or u, or an overflow: the caller checks which).
    """
    return drive(R_wb, p_b, v_b, w_b, (K, yaw, pitch, yaw_rate, pitch_rate, lock_yaw, mode,
                                       note, roll_outer, lk, lim, policy),
                 _ZROWS, (_FAIL, _Q, _TRIG, _CLAMP), (2, 4), policy == CLAMP,
                 (parent, Rs, ts, role, axis, fparent, fR, ft, support), want, x, u, Q, QD, CL,
                 (RT, P, W, V), PC, PV)
