"""The single-state hot path: state in, camera twist and a point's camera-frame velocity out.

For control loops (one state at a time, hundreds of times a second): everything that does not
depend on the state (model, Data buffer, frame ids, index tables, q and v buffers) is made once
in :class:`Pipeline`; per call there is no Python loop over joints and no validation beyond what
the arithmetic needs. On rigs with the note's stabilizer order (roll about x, then pitch about
y) the stabilizer's angles and rates are closed forms of R_WB (eq. (3), and the levelling
constraint's 2x2 solve written out); on other rigs the pipeline falls back to
:func:`gimbalpin.stabilizer.solve_configuration`. Either way it equals the reference path
(:func:`gimbalpin.kinematics.camera_motion` then :func:`gimbalpin.points.point_velocity`) to
round-off (``tests/test_pipeline.py``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..configuration.stabilizer import STABILIZER_SINGULARITY_TOL, solve_configuration
from ..errors import SingularityError
from ..state import State

if TYPE_CHECKING:
    from ..model.rig import Rig

__all__ = ["Pipeline"]


class Pipeline:
    """Camera twist and point velocity for one state at a time, with no per-call set-up.

    Args:
        rig: the rig (the pipeline keeps its own Pinocchio Data buffer).
    """

    def __init__(self, rig: Rig) -> None:
        from .batch import BatchKinematics

        self.rig = rig
        self.model = rig.model
        self.data = rig.model.createData()
        self.q = rig.neutral
        self.v = np.zeros(rig.model.nv)
        j = rig.joints
        self._iq = (j["stabilizer_roll"].idx_q, j["stabilizer_pitch"].idx_q,
                    j["gimbal_yaw"].idx_q, j["gimbal_pitch"].idx_q)
        self._iv = (j["stabilizer_roll"].idx_v, j["stabilizer_pitch"].idx_v,
                    j["gimbal_yaw"].idx_v, j["gimbal_pitch"].idx_v)
        self._fid = rig.frame_ids["camera_frame"]
        self._fast = (BatchKinematics(rig)._note_order
                      and rig.settings.stabilizer_mode == "follow")
        lim = (j["gimbal_yaw"].lower, j["gimbal_yaw"].upper, j["gimbal_pitch"].lower,
               j["gimbal_pitch"].upper)
        self._limits = lim if rig.settings.enforce_limits else None

    def __call__(self, p_b_w: np.ndarray, R_wb: np.ndarray, v_b_w: np.ndarray,
                 omega_b_b: np.ndarray, alpha: float, beta: float, alpha_dot: float,
                 beta_dot: float, p_i_w: np.ndarray, v_i_w: np.ndarray | None = None,
                 lock_yaw: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One state through the pipeline.

        Args:
            p_b_w: (3,) body position in W [m].
            R_wb: (3, 3) body attitude (B to W), a rotation (not checked here).
            v_b_w: (3,) body velocity in W [m/s].
            omega_b_b: (3,) body angular velocity in B [rad/s].
            alpha: gimbal yaw [rad].
            beta: gimbal pitch [rad].
            alpha_dot: gimbal yaw rate [rad/s].
            beta_dot: gimbal pitch rate [rad/s].
            p_i_w: (3,) the world point [m].
            v_i_w: (3,) its velocity in W [m/s], or None for a static point.
            lock_yaw: lock mode's held heading [rad], None for the config's.

        Returns:
            (twist of C in C, [v; omega] (6,) [m/s; rad/s] (``pin.LOCAL``),
            the point's velocity relative to C, in C, (3,) [m/s]).

        Raises:
            SingularityError: the stabilizer's singularity (body pitch at +-90 deg).
            JointLimitError: a gimbal angle outside the URDF limits (when enforced).
        """
        if self._limits is not None and self._fast:
            lo_a, hi_a, lo_b, hi_b = self._limits
            if not (lo_a - 1e-12 <= alpha <= hi_a + 1e-12 and lo_b - 1e-12 <= beta <= hi_b + 1e-12):
                self.rig.check_limits(State(p_b_w, R_wb, v_b_w, omega_b_b, alpha, beta))
        q, v = self.q, self.v
        if self._fast:
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_wb.tolist()
            cp = math.sqrt(r21 * r21 + r22 * r22)  # cos(pitch)
            h = math.sqrt(r00 * r00 + r10 * r10)  # |horizontal heading| = cos(pitch)
            if h < STABILIZER_SINGULARITY_TOL:
                raise SingularityError(
                    "the stabilizer's levelling", h, STABILIZER_SINGULARITY_TOL,
                    "pitch at +-90 deg, where S's yaw is undefined; perturb the attitude")
            wx, wy, wz = omega_b_b.tolist()
            ox = r00 * wx + r01 * wy + r02 * wz  # R_wb omega_b_b: world x, y components
            oy = r10 * wx + r11 * wy + r12 * wz
            # levelling: [a1 a2]_xy rates = -omega_xy, a1 = R_wb e_x, a2 = Rz(yaw) e_y
            c_y, s_y = r00 / h, r10 / h
            det = r00 * c_y + r10 * s_y
            q[0:3] = p_b_w
            q[3:7] = pin.Quaternion(R_wb).coeffs()
            q[self._iq[0]] = -math.atan2(r21, r22)
            q[self._iq[1]] = -math.atan2(-r20, cp)
            q[self._iq[2]] = alpha
            q[self._iq[3]] = beta
            ux, uy, uz = v_b_w.tolist()
            v[0:6] = (r00 * ux + r10 * uy + r20 * uz,  # R_wb^T v_b_w: the free-flyer's
                      r01 * ux + r11 * uy + r21 * uz,  # linear velocity is expressed in B
                      r02 * ux + r12 * uy + r22 * uz, wx, wy, wz)
            v[self._iv[0]] = (c_y * -ox + s_y * -oy) / det
            v[self._iv[1]] = (r00 * -oy - r10 * -ox) / det
            v[self._iv[2]] = alpha_dot
            v[self._iv[3]] = beta_dot
        else:
            qq, vv = solve_configuration(self.rig, State(p_b_w, R_wb, v_b_w, omega_b_b, alpha,
                                                          beta, alpha_dot, beta_dot, lock_yaw))
            q[:], v[:] = qq, vv
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        M = pin.updateFramePlacement(model, data, self._fid)
        twist = pin.getFrameVelocity(model, data, self._fid, pin.LOCAL).vector
        vx, vy, vz, wx, wy, wz = twist.tolist()
        (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = M.rotation.tolist()
        tx, ty, tz = M.translation.tolist()
        px, py, pz = p_i_w.tolist()
        dx, dy, dz = px - tx, py - ty, pz - tz
        x = c00 * dx + c10 * dy + c20 * dz  # p_i_c = R_wc^T (p_i_w - p_c_w)
        y = c01 * dx + c11 * dy + c21 * dz
        z = c02 * dx + c12 * dy + c22 * dz
        ux = -vx - (wy * z - wz * y)  # pdot = -v - omega x p_i_c (eq. (18) in C)
        uy = -vy - (wz * x - wx * z)
        uz = -vz - (wx * y - wy * x)
        if v_i_w is not None:
            ax, ay, az = v_i_w.tolist()
            ux += c00 * ax + c10 * ay + c20 * az
            uy += c01 * ax + c11 * ay + c21 * az
            uz += c02 * ax + c12 * ay + c22 * az
        return twist, np.array((ux, uy, uz))

    def state(self, state: State, p_i_w: Any, v_i_w: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """The same, for a :class:`~gimbalpin.state.State`."""
        return self(state.p_b_w, state.R_wb, state.v_b_w, state.omega_b_b, state.alpha,
                    state.beta, state.alpha_dot, state.beta_dot, np.asarray(p_i_w, dtype=float),
                    None if v_i_w is None else np.asarray(v_i_w, dtype=float), state.lock_yaw)
