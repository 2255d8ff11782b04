"""The batch path's compiled pass: the rig's chain as arrays, walked state by state by one kernel.

:class:`~gimbalpin.motion.batch.BatchChain` walks the chain with numpy passes over the states
(its ``_run_block``: the reference and the fallback). Where the accelerator runs
(:mod:`gimbalpin.motion.kernels`: numba, the default install), the same walk is one compiled
loop over the states (:func:`gimbalpin.motion._numba.chain_pass`) on the chain as arrays: the
joints' fixed placements, axes and roles and the frames' placements, read from the rig's
Pinocchio model when its engine builds the chain (:class:`ChainArrays`; nothing specific to the
bundled rig). The configuration core (levelling, gimbal angles, limits) stays numpy: it runs
first, per block, and hands the kernel the role joints' angles, rates and the stabilizer's
cosines and sines. Tested equal to the numpy walk and to the reference path
(``tests/motion/test_batch_kernel.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

__all__ = ["FRAMES", "ChainArrays", "run_block"]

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
        role: (S,) int64, the role joint's index in (stabilizer_roll, stabilizer_pitch,
            gimbal_yaw, gimbal_pitch), -1 for a held joint.
        axis: (S, 3) the role joint's unit axis in its own frame (zeros if held).
        fparent, fR, ft: the same for the frames of :data:`FRAMES` (fparent: the step
            of the frame's parent joint).
        support: (F, 4) int64, 1 where the role joint carries the frame.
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
              supports: dict[str, list[str]]) -> ChainArrays:
        """The arrays of a :class:`~gimbalpin.motion.batch.BatchChain`'s chain.

        From its steps ``(joint, parent joint, R, t, role or None, axis)``, frames ``name ->
        (parent joint, R, t)`` and supports ``name -> [roles]``, read from the Pinocchio
        model (joint ids are Pinocchio's; joint 1, the free flyer, is the body).
        """
        index = {1: -1, **{step[0]: s for s, step in enumerate(steps)}}
        S = len(steps)
        parent = np.array([index[st[1]] for st in steps], dtype=np.int64)
        R = np.array([st[2] for st in steps], dtype=float).reshape(S, 3, 3)
        t = np.array([st[3] for st in steps], dtype=float).reshape(S, 3)
        role = np.array([-1 if st[4] is None else _ROLES.index(st[4]) for st in steps],
                        dtype=np.int64)
        axis = np.array([np.zeros(3) if st[5] is None else st[5] for st in steps],
                        dtype=float).reshape(S, 3)
        fr = [frames[name] for name in FRAMES]
        return cls(parent, R, t, role, axis,
                   np.array([index[pj] for pj, _, _ in fr], dtype=np.int64),
                   np.array([Rf for _, Rf, _ in fr], dtype=float),
                   np.array([tf for _, _, tf in fr], dtype=float),
                   np.array([[int(r in supports[name]) for r in _ROLES] for name in FRAMES],
                            dtype=np.int64))


def _rows(values: tuple[Any, ...], n: int) -> np.ndarray:
    """(len(values), n) array of per-state values (a float is broadcast)."""
    out = np.empty((len(values), n))
    for i, x in enumerate(values):
        out[i] = x
    return out


def run_block(K: ModuleType, chain: ChainArrays, batch: Any, joints: Any, start: int,
              want: np.ndarray, out: tuple[np.ndarray, ...]) -> None:
    """The compiled chain over one block of states, written at columns ``start ..``.

    Args:
        K: the accelerator's kernels (:func:`gimbalpin.motion.kernels.kernels`).
        chain: the rig's :class:`ChainArrays`.
        batch: the block's :class:`~gimbalpin.state.StateBatch`.
        joints: the configuration core's :class:`~gimbalpin.configuration.solver.RoleJoints`
            for the block.
        start: the block's first state in the whole batch.
        want: (F,) int64: for each frame of :data:`FRAMES` its slot in ``out``, -1 to skip it.
        out: (RT (M, 3, 3, N), p (M, 3, N), omega (M, 3, N), v (M, 3, N)): the whole batch's
            outputs for the M frames asked (world axes, [m], [rad/s], [m/s]).
    """
    n = len(batch)
    (c0, s0), (c1, s1) = joints.trig
    from . import _numba_chain  # numba runs (K is its kernels): never imported otherwise

    c = np.ascontiguousarray
    _numba_chain.chain_pass(c(batch.R_wb), c(batch.p_b_w), c(batch.v_b_w), c(batch.omega_b_b),
                            _rows(joints.angles, n), _rows(joints.rates, n),
                            _rows((c0, s0, c1, s1), n).reshape(2, 2, n), start, chain.parent,
                            chain.R, chain.t, chain.role, chain.axis, chain.fparent, chain.fR,
                            chain.ft, chain.support, want, *out)
