"""The batch path's compiled pass: the rig's chain as arrays, walked state by state by one kernel.

:class:`~gimbalpin.motion.batch.BatchChain` walks the chain with numpy passes over the states
(its ``_run_block``: the reference and the fallback). Where the accelerator runs
(:mod:`gimbalpin.motion.kernels`: numba, the default install), the whole batch path is one
compiled loop over the states (:func:`gimbalpin.motion._numba_batch.batch_pass`): the
configuration core (levelling, lock yaw, limits: the functions of
:mod:`gimbalpin.configuration` themselves, compiled) and the chain as arrays: the joints'
fixed placements, axes and roles and the frames' placements, read from the rig's Pinocchio
model when its engine builds the chain (:class:`ChainArrays`; nothing specific to the bundled
rig). Every result is written once, into one allocation (:func:`run_batch`). A state at the
singularity or beyond a limit (policy ``"raise"``) stops the pass; the caller then runs the
numpy code, which raises the error with its index. Tested equal to the numpy walk and to the
reference path (``tests/motion/test_batch_kernel.py``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["FRAMES", "ChainArrays", "run_batch", "run_head"]

#: The frames the kernel writes, in its order (the F axis of its outputs).
FRAMES = ("stabilizer", "camera", "optical")
_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")


@dataclass(frozen=True, eq=False)
class ChainArrays:
    """One rig's chain as the kernel's arrays (S steps, F = 3 frames), built once per engine.

    Attributes:
        parent: (S,) int64, the step each step hangs on (-1: the body B).
        R, t: (S, 3, 3), (S, 3): the step's fixed placement in its parent (rotation, [m]); a
            held joint's is its placement at the held value.
        role: (S,) int64, the role joint's index in the solver's roles ((stabilizer_roll,
            stabilizer_pitch, gimbal_yaw, gimbal_pitch), or a 3-axis head's (gimbal_yaw,
            gimbal_roll, gimbal_pitch)), -1 for a held joint.
        axis: (S, 3) the role joint's unit axis in its own frame (zeros if held).
        fparent, fR, ft: the same for the frames of :data:`FRAMES` (fparent: the step
            of the frame's parent joint).
        support: (F, roles) int64, 1 where the role joint carries the frame.
    """

    parent: np.ndarray
    R: np.ndarray
    t: np.ndarray
    role: np.ndarray
    axis: np.ndarray
    fparent: np.ndarray
    fR: np.ndarray
    ft: np.ndarray
    support: np.ndarray

    @classmethod
    def build(cls, steps: list[tuple[Any, ...]], frames: dict[str, tuple[int, Any, Any]],
              supports: dict[str, list[str]], roles: tuple[str, ...] = _ROLES) -> ChainArrays:
        """The arrays of a :class:`~gimbalpin.motion.batch.BatchChain`'s chain.

        From its steps ``(joint, parent joint, R, t, role or None, axis)``, frames ``name ->
        (parent joint, R, t)``, supports ``name -> [roles]`` and the solver's roles, read from
        the Pinocchio model (joint ids are Pinocchio's; joint 1, the free flyer, is the body).
        """
        index = {1: -1, **{step[0]: s for s, step in enumerate(steps)}}
        S = len(steps)
        parent = np.array([index[st[1]] for st in steps], dtype=np.int64)
        R = np.array([st[2] for st in steps], dtype=float).reshape(S, 3, 3)
        t = np.array([st[3] for st in steps], dtype=float).reshape(S, 3)
        role = np.array([-1 if st[4] is None else roles.index(st[4]) for st in steps],
                        dtype=np.int64)
        axis = np.array([np.zeros(3) if st[5] is None else st[5] for st in steps],
                        dtype=float).reshape(S, 3)
        fr = [frames[name] for name in FRAMES]
        return cls(parent, R, t, role, axis,
                   np.array([index[pj] for pj, _, _ in fr], dtype=np.int64),
                   np.array([Rf for _, Rf, _ in fr], dtype=float),
                   np.array([tf for _, _, tf in fr], dtype=float),
                   np.array([[int(r in supports[name]) for r in roles] for name in FRAMES],
                            dtype=np.int64))


_MODES = {"follow": 0, "lock": 1, "none": 2}
_POLICIES = {"raise": 0, "clamp": 1, "ignore": 2}


def run_batch(chain: ChainArrays, solver: Any, batch: Any, names: list[str], policy: str,
              p_i_w: np.ndarray | None = None, v_i_w: np.ndarray | None = None
              ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...],
                         np.ndarray | None, np.ndarray | None]:
    """The whole batch by the one compiled pass (:func:`gimbalpin.motion._numba_batch.batch_pass`).

    Args:
        chain: the rig's :class:`ChainArrays`.
        solver: its :class:`~gimbalpin.configuration.ConfigurationSolver` (its constants).
        batch: the :class:`~gimbalpin.state.StateBatch` of N states.
        names: the M frames asked, in the outputs' slot order (names of :data:`FRAMES`).
        policy: the limit policy (``"raise"``, ``"clamp"``, ``"ignore"``).
        p_i_w: None, or points in W [m], (3,) one for all states or (N, 3) (one point is
            checked finite by the caller, one per state by the pass: the verdict).
        v_i_w: None, or their velocities in W [m/s], (3,) or (N, 3) (likewise).

    Returns:
        (the verdict: the first state failing a check with policy ``"raise"`` or at the
        singularity (then the outputs are incomplete and the caller lets the numpy code raise),
        else -1, or -1 - flags where a point's position (1) or velocity (2) in C came out not
        finite (the caller looks for the NaN or infinity in p_i_w, v_i_w and raises)),
        Q, the role joints' angles [rad], QD their rates [rad/s] (4 rows of N each; the
        gimbal's, where the core leaves them as given, the batch's own read-only arrays), CL (2,
        N) bool the clamp flags, and (RT (M, 3, 3, N), P, W, V (M, 3, N)) the frames (world
        axes; RT[m, c, i] = R_wf[i, c]), then with points their positions in C [m] and velocities
        relative to C, in C [m/s] (N, 3 each; else None). The floats are views of one
        allocation, written once.
    """
    from . import _numba_batch  # numba runs (the caller checked): never imported otherwise

    n, m = len(batch), len(names)
    # the gimbal joints' angles and rates the core leaves as given are the batch's own
    # (read-only) arrays, not written: the yaw's unless lock mode or clamping, the pitch's
    # unless clamping; the yaw rate's unless lock mode, the pitch rate's always
    lock, clamp = solver.mode == "lock", policy == "clamp"
    qa, qr = 4 if clamp else 3 if lock else 2, 3 if lock else 2
    rows = qa + qr + 18 * m + (0 if p_i_w is None else 6)  # joints, frames, points
    Q, QD, RT, P, W, V, PC, PV = _slab(rows, qa, qr, n, m)
    CL = np.zeros((2, n), dtype=bool)
    want = np.array([names.index(f) if f in names else -1 for f in FRAMES], dtype=np.int64)
    x = _EMPTY if p_i_w is None else _ro(p_i_w).reshape(-1)
    u = _EMPTY if v_i_w is None else _ro(v_i_w).reshape(-1)
    lock_yaw = _EMPTY if batch.lock_yaw is None else _ro(batch.lock_yaw)
    lim = solver.limits
    c = _ro
    with warnings.catch_warnings():
        # numba's pedantic SSA check warns when it inlines the core's conditional expressions
        # (NumbaIRAssumptionWarning, while compiling only; the results are tested)
        warnings.simplefilter("ignore", _numba_batch.NumbaIRAssumptionWarning)
        bad = _numba_batch.batch_pass(
            c(batch.R_wb), c(batch.p_b_w), c(batch.v_b_w), c(batch.omega_b_b), c(batch.gimbal_yaw),
            c(batch.gimbal_pitch), c(batch.gimbal_yaw_rate), c(batch.gimbal_pitch_rate), lock_yaw,
            _MODES[solver.mode], solver.note_order, solver.levelling.constants,
            solver.outer_is_roll, (solver.lock_sign, solver.lock_h0, solver.lock_yaw),
            (*lim["gimbal_yaw"], *lim["gimbal_pitch"]), _POLICIES[policy], chain.parent, chain.R,
            chain.t, chain.role, chain.axis, chain.fparent, chain.fR, chain.ft, chain.support,
            want, x, u, Q, QD, CL, RT, P, W, V, PC, PV)
    Q = (*Q, *(batch.gimbal_yaw, batch.gimbal_pitch)[qa - 2:])
    QD = (*QD, *(batch.gimbal_yaw_rate, batch.gimbal_pitch_rate)[qr - 2:])
    if p_i_w is None:
        return int(bad), Q, QD, CL, (RT, P, W, V), None, None
    return int(bad), Q, QD, CL, (RT, P, W, V), PC.reshape(n, 3), PV.reshape(n, 3)


def run_head(chain: ChainArrays, solver: Any, batch: Any, names: list[str], policy: str,
             p_i_w: np.ndarray | None = None, v_i_w: np.ndarray | None = None
             ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...],
                        np.ndarray | None, np.ndarray | None]:
    """:func:`run_batch` on a 3-axis head (:func:`gimbalpin.motion._numba_head.head_pass`).

    The same arguments (``solver`` a :class:`~gimbalpin.configuration.HeadSolver`) and
    results, with Q, QD and CL of 3 rows each: the roles of :attr:`HeadSolver.roles
    <gimbalpin.configuration.HeadSolver.roles>` (yaw, roll, pitch).
    """
    from . import _numba_batch, _numba_head  # numba runs (the caller checked)

    n, m = len(batch), len(names)
    rows = 6 + 18 * m + (0 if p_i_w is None else 6)  # joints, frames, points
    Q, QD, RT, P, W, V, PC, PV = _slab(rows, 3, 3, n, m)
    CL = np.zeros((3, n), dtype=bool)
    want = np.array([names.index(f) if f in names else -1 for f in FRAMES], dtype=np.int64)
    x = _EMPTY if p_i_w is None else _ro(p_i_w).reshape(-1)
    u = _EMPTY if v_i_w is None else _ro(v_i_w).reshape(-1)
    lock_yaw = _EMPTY if batch.lock_yaw is None else _ro(batch.lock_yaw)
    fields = _ro(np.stack([batch.gimbal_yaw, batch.gimbal_roll, batch.gimbal_pitch,
                           batch.gimbal_yaw_rate, batch.gimbal_roll_rate,
                           batch.gimbal_pitch_rate]))
    lim = tuple(float(b) for r in solver.roles for b in solver.limits[r])
    c = _ro
    with warnings.catch_warnings():  # (as in run_batch)
        warnings.simplefilter("ignore", _numba_batch.NumbaIRAssumptionWarning)
        bad = _numba_head.head_pass(
            c(batch.R_wb), c(batch.p_b_w), c(batch.v_b_w), c(batch.omega_b_b), fields,
            c(batch.gimbal_joints), lock_yaw, solver.constants, solver.mode == "lock",
            float(solver.lock_yaw), solver.chain_index, lim, _POLICIES[policy], chain.parent,
            chain.R, chain.t, chain.role, chain.axis, chain.fparent, chain.fR, chain.ft,
            chain.support, want, x, u, Q, QD, CL, RT, P, W, V, PC, PV)
    if p_i_w is None:
        return int(bad), Q, QD, CL, (RT, P, W, V), None, None
    return int(bad), Q, QD, CL, (RT, P, W, V), PC.reshape(n, 3), PV.reshape(n, 3)


def _slab(rows: int, qa: int, qr: int, n: int, m: int) -> tuple[np.ndarray, ...]:
    """Q (qa, n), QD (qr, n), RT (m, 3, 3, n), P, W, V (m, 3, n), PC, PV (3n): one allocation."""
    slab = _lines(rows * n)
    Q, QD = slab[:qa * n].reshape(qa, n), slab[qa * n:(qa + qr) * n].reshape(qr, n)
    off = [(qa + qr) * n + k * m * n for k in (0, 9, 12, 15, 18)]
    RT = slab[off[0]:off[1]].reshape(m, 3, 3, n)
    P, W, V = (slab[off[k]:off[k + 1]].reshape(m, 3, n) for k in (1, 2, 3))
    return Q, QD, RT, P, W, V, slab[off[4]:off[4] + 3 * n], slab[off[4] + 3 * n:rows * n]


def _lines(size: int) -> np.ndarray:
    """np.empty(size) starting on a 64-byte line (the pass's non-temporal stores: _numba_store)."""
    raw = np.empty(size + 8)
    start = (-(raw.ctypes.data // 8)) % 8
    return raw[start:start + size]


def _ro(a: Any) -> np.ndarray:
    """A contiguous float read-only view: the kernel's inputs are of one type (one compile)."""
    view = np.ascontiguousarray(a, dtype=float).view()
    view.flags.writeable = False
    return view


_EMPTY = _ro(np.empty(0))
