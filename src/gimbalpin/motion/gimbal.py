"""The gimbal's two joints as a chain: the optical frame's pose and Jacobian at given angles.

With the body's pose given and the stabilizer solved (:mod:`gimbalpin.configuration`), the
optical frame O depends on the two gimbal joint angles alone::

    W_M_O(theta_1, theta_2) = W_M_1 Rot(a_1, theta_1) M_12 Rot(a_2, theta_2) M_2O

(joint 1 the outer gimbal joint, nearer S). :class:`GimbalChain` reads what the pointing solve
(:mod:`gimbalpin.sensor.aim_solve`) needs of a rig once, and evaluates O's pose and its LOCAL
frame Jacobian (Pinocchio: ``computeJointJacobians``, ``updateFramePlacement``,
``getFrameJacobian``) on its engine's ``Data``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ..configuration import ConfigurationSolver
    from ..model.rig import RigModel

__all__ = ["GimbalChain"]


class GimbalChain:
    """The gimbal joints of one rig (module docstring).

    Args:
        rig: the rig's model.
        solver: its configuration solver (limits, mode, q layout).
        data: the Pinocchio ``Data`` this chain evaluates on (its engine's).

    Attributes:
        joint_names: URDF names of (gimbal_yaw, gimbal_pitch).
        limits: ((lower, upper) of the yaw joint, of the pitch joint) [rad], infinite when the
            rig does not enforce them.
        mid: the middle of each joint's URDF range [rad] (a seed inside the limits).
        yaw_outer: the yaw joint is the outer one (nearer S).
        lock: lock mode (the yaw joint angle is the core's wrapped one, in [-pi, pi]).
        iv: (idx_v of the yaw joint, of the pitch joint).
    """

    def __init__(self, rig: RigModel, solver: ConfigurationSolver, data: Any) -> None:
        model = rig.model
        self.model, self.data, self.solver = model, data, solver
        self.fid = rig.frame_ids["optical_frame"]
        yaw, pitch = rig.joints["gimbal_yaw"], rig.joints["gimbal_pitch"]
        self.joint_names = (yaw.name, pitch.name)
        self.iv = (yaw.idx_v, pitch.idx_v)
        self.yaw_outer = yaw.joint_id in list(model.supports[pitch.joint_id])
        self.outer_jid = yaw.joint_id if self.yaw_outer else pitch.joint_id
        urdf = ((yaw.lower, yaw.upper), (pitch.lower, pitch.upper))
        self.mid = tuple(0.5 * (lo + hi) for lo, hi in urdf)
        self.limits = urdf if solver.policy != "ignore" else ((-math.inf, math.inf),) * 2
        self.lock = solver.mode == "lock"

    def frame_jacobian(self, p_b_w: Any, R_wb: Any, stabilizer: tuple[float, float],
                       theta: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """O's pose and its whole LOCAL frame Jacobian at the gimbal joint angles ``theta``.

        Args:
            p_b_w: (x, y, z) the body's position in W [m].
            R_wb: R_WB as rows of floats.
            stabilizer: the stabilizer joints' (roll, pitch) angles [rad] (the core's).
            theta: (yaw, pitch) gimbal *joint* angles [rad].

        Returns:
            (R_wo (3, 3), p_o_w (3,) [m], J (6, nv)): ``J @ v`` is O's twist [v; omega] in O.
        """
        q, _ = self.solver.pack(p_b_w, R_wb, None, None,
                                (stabilizer[0], stabilizer[1], float(theta[0]),
                                 float(theta[1])), None)
        pin.computeJointJacobians(self.model, self.data, np.array(q))
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        J = pin.getFrameJacobian(self.model, self.data, self.fid, pin.LOCAL)
        return M.rotation.copy(), M.translation.copy(), J

    def outer_origin(self) -> np.ndarray:
        """(3,) the outer gimbal joint's origin in W [m] at the last :meth:`frame_jacobian`."""
        return self.data.oMi[self.outer_jid].translation.copy()
