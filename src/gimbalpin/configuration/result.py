"""The configuration of N states (the core's result) and the quaternion of an attitude."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..state import StateBatch

if TYPE_CHECKING:
    from .solver import ConfigurationSolver

__all__ = ["ROLES", "Configuration", "quaternion_xyzw", "quaternions_xyzw"]

#: The role joints, in the order :meth:`ConfigurationSolver.joints` gives them.
ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
_ROLES = ROLES


@dataclass(frozen=True, eq=False)
class Configuration:
    """The rig's four role joints for N states (one state: N = 1).

    Attributes:
        states: the states (a :class:`~gimbalpin.state.StateBatch`).
        angles: role -> (N,) joint angles [rad] (``gimbal_yaw`` is the *joint*'s angle, which
            in lock mode differs from the state's gimbal_yaw).
        rates: role -> (N,) joint rates [rad/s].
    """

    states: StateBatch
    angles: dict[str, np.ndarray]
    rates: dict[str, np.ndarray]
    solver: ConfigurationSolver = field(repr=False)

    def __len__(self) -> int:
        return len(self.states)

    @property
    def stabilizer_angles(self) -> np.ndarray:
        """(N, 2) [stabilizer_roll, stabilizer_pitch] joint angles [rad]."""
        return np.column_stack([self.angles["stabilizer_roll"], self.angles["stabilizer_pitch"]])

    @property
    def stabilizer_rates(self) -> np.ndarray:
        """(N, 2) their rates [rad/s]."""
        return np.column_stack([self.rates["stabilizer_roll"], self.rates["stabilizer_pitch"]])

    def q(self) -> np.ndarray:
        """(N, nq) Pinocchio configurations (layout: module docstring)."""
        s = self.solver
        Q = np.tile(s.q0, (len(self), 1))
        Q[:, 0:3] = self.states.p_b_w
        Q[:, 3:7] = quaternions_xyzw(self.states.R_wb)
        for role in _ROLES:
            Q[:, s.idx_q[role]] = self.angles[role]
        return Q

    def v(self) -> np.ndarray:
        """(N, nv) Pinocchio velocities (layout: module docstring)."""
        s = self.solver
        V = np.zeros((len(self), s.nv))
        V[:, 0:3] = np.einsum("nji,nj->ni", self.states.R_wb, self.states.v_b_w)
        V[:, 3:6] = self.states.omega_b_b
        for role in _ROLES:
            V[:, s.idx_v[role]] = self.rates[role]
        return V


def quaternion_xyzw(R: Any) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of one rotation given as rows of floats.

    Shepperd's method: the scalar form of :func:`quaternions_xyzw` (the same branches and
    formulas), about twice as fast as ``pin.Quaternion(R)`` from Python.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    t = r00 + r11 + r22
    if t >= r00 and t >= r11 and t >= r22:
        s = 2.0 * math.sqrt(1.0 + t)
        return (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s
    if r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return 0.25 * s, (r10 + r01) / s, (r20 + r02) / s, (r21 - r12) / s
    if r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r22 - r00)
        return (r01 + r10) / s, 0.25 * s, (r21 + r12) / s, (r02 - r20) / s
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s


def quaternions_xyzw(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions [x, y, z, w] of (N, 3, 3) rotations (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R, axis1=1, axis2=2)
    d = np.stack([t, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = np.argmax(d, axis=1)
    q = np.empty((len(R), 4))
    for case in range(4):
        m = k == case
        if not m.any():
            continue
        r = R[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + t[m])
            q[m] = np.column_stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                    (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s])
        else:
            i = case - 1
            j, k2 = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k2, k2])
            out = np.empty((int(m.sum()), 4))
            out[:, i] = 0.25 * s
            out[:, j] = (r[:, j, i] + r[:, i, j]) / s
            out[:, k2] = (r[:, k2, i] + r[:, i, k2]) / s
            out[:, 3] = (r[:, k2, j] - r[:, j, k2]) / s
            q[m] = out
    return q
