"""The joint solution of N states: the configuration core's result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..state import StateBatch

if TYPE_CHECKING:
    from .solver import ConfigurationSolver

__all__ = ["ROLES", "JointSolution"]

#: The role joints, in the order the solver gives them.
ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")


@dataclass(frozen=True, eq=False)
class JointSolution:
    """The rig's four role joints for N states (one state: N = 1).

    Attributes:
        states: the states (a :class:`~gimbalpin.state.StateBatch`).
        angles: role -> (N,) joint angles [rad] (``gimbal_yaw`` is the *joint*'s angle, which
            in lock mode differs from the state's gimbal_yaw).
        rates: role -> (N,) joint rates [rad/s].
        clamped: ``gimbal_yaw``/``gimbal_pitch`` -> (N,) bool: the joint's angle was clipped
            to its limits (the ``"clamp"`` limit policy; all False otherwise).
    """

    states: StateBatch
    angles: dict[str, np.ndarray]
    rates: dict[str, np.ndarray]
    solver: ConfigurationSolver = field(repr=False)
    clamped: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.states)

    def __repr__(self) -> str:
        return f"JointSolution(N={len(self)}, mode={self.solver.mode!r})"

    @property
    def stabilizer_angles(self) -> np.ndarray:
        """(N, 2) [stabilizer_roll, stabilizer_pitch] joint angles [rad].

        Raises:
            RigError: a 3-axis head (no stabilizer; :data:`~.head_solver.TWO_AXIS_ONLY`).
        """
        return np.column_stack(self._stabilizer(self.angles))

    @property
    def stabilizer_rates(self) -> np.ndarray:
        """(N, 2) their rates [rad/s] (a 3-axis head: RigError)."""
        return np.column_stack(self._stabilizer(self.rates))

    @staticmethod
    def _stabilizer(values: dict[str, np.ndarray]) -> list[np.ndarray]:
        if "stabilizer_roll" not in values:
            from ..errors import RigError
            from .head_fields import TWO_AXIS_ONLY

            raise RigError(TWO_AXIS_ONLY)
        return [values["stabilizer_roll"], values["stabilizer_pitch"]]

    @property
    def any_clamped(self) -> np.ndarray:
        """(N,) bool: a gimbal joint of the state was clipped to its limits."""
        n = len(self)
        out = np.zeros(n, dtype=bool)
        for mask in self.clamped.values():
            out |= np.broadcast_to(mask, (n,))
        return out

    def q(self) -> np.ndarray:
        """(N, nq) Pinocchio configurations (layout: :mod:`gimbalpin.configuration.solver`)."""
        return self.solver.pack_arrays(self.states, self.angles, None)[0]

    def v(self) -> np.ndarray:
        """(N, nv) Pinocchio velocities (layout: :mod:`gimbalpin.configuration.solver`)."""
        V = self.solver.pack_arrays(self.states, self.angles, self.rates)[1]
        assert V is not None
        return V
