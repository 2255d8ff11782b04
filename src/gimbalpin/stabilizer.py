"""The perfect stabilizer: angles from the body attitude, rates from the levelling constraint.

The stabilizer frame S keeps its z axis vertical and the body's yaw (the note, section 2).

* Angles (note eq. (3)): R_WS = R_WB Rx(-roll) Ry(-pitch) = Rz(yaw), so
  ``stabilizer_roll = -roll`` and ``stabilizer_pitch = -pitch``, with roll-pitch-yaw read from
  R_WB by ``pin.rpy.matrixToRpy``.
* Rates: **not** from the note's Euler-rate formula (7)-(8) (that is the hand derivation's
  business, and the comparison must be independent). Instead, on the Pinocchio model: the angular
  velocity of S in world axes is ``J_S(q)[3:6] @ v`` (``computeFrameJacobian`` with
  ``LOCAL_WORLD_ALIGNED``); levelling means its world-x and world-y components are zero, two
  linear equations in the two stabilizer rates::

      J_S[3:5, stab] @ qdot_stab = -J_S[3:5, others] @ v_others

* Singularity: the 2x2 matrix ``A = J_S[3:5, stab]`` has unit-axis columns, and for the default
  rig ``det A = cos(pitch)`` exactly (the roll axis's horizontal part shrinks to nothing as the
  body's x axis turns vertical, where the body's yaw, hence S's, is undefined). States with
  ``|det A| < STABILIZER_SINGULARITY_TOL = 1e-6`` are refused with a
  :class:`~gimbalpin.errors.SingularityError`: that is ``|pitch|`` within 5.7e-5 deg of 90 deg.
  Up to there the rates are finite (they grow like 1/cos(pitch): about 573 x the body rate at
  89.9 deg).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .errors import RigError, SingularityError

if TYPE_CHECKING:
    from .rig import Rig
    from .state import State

__all__ = [
    "STABILIZER_SINGULARITY_TOL",
    "solve_angles",
    "solve_configuration",
    "stabilizer_angles",
    "stabilizer_rates",
]

#: Smallest accepted |det| of the levelling constraint's 2x2 matrix (= |cos(pitch)| on the
#: default rig). Documented in the module docstring and the README.
STABILIZER_SINGULARITY_TOL = 1e-6

_LEVEL_TOL = 1e-9


def _check_geometry(rig: Rig) -> None:
    """Verify once that this rig's stabilizer is the note's (roll about x, then pitch about y).

    The check is numerical: for a few attitudes, the angles of eq. (3) must make S's z axis
    vertical and S's x axis the horizontal projection of B's x axis.
    """
    if getattr(rig, "_stabilizer_checked", False):
        return
    model, data = rig.model, rig.model.createData()
    fid_s = rig.frame_ids["stabilizer_frame"]
    for rpy in ((0.3, -0.4, 1.1), (-1.2, 0.7, -2.5), (2.8, 0.2, 0.4)):
        R_wb = pin.rpy.rpyToMatrix(*rpy)
        q = _base_configuration(rig, np.zeros(3), R_wb)
        q[rig.joints["stabilizer_roll"].idx_q], q[rig.joints["stabilizer_pitch"].idx_q] = (
            stabilizer_angles(R_wb)
        )
        pin.framesForwardKinematics(model, data, q)
        R_ws = data.oMf[fid_s].rotation
        x_h = np.array([R_wb[0, 0], R_wb[1, 0], 0.0])
        x_h /= np.linalg.norm(x_h)
        if (np.max(np.abs(R_ws[:, 2] - (0.0, 0.0, 1.0))) > _LEVEL_TOL
                or np.max(np.abs(R_ws[:, 0] - x_h)) > _LEVEL_TOL):
            raise RigError(
                f"the stabilizer joints {rig.names['stabilizer_roll']!r} -> "
                f"{rig.names['stabilizer_pitch']!r} do not level frame "
                f"{rig.names['stabilizer_frame']!r} with the note's angles (roll about x, then "
                "pitch about y, no rotation in their placements); this rig is not supported yet"
            )
    rig._stabilizer_checked = True  # type: ignore[attr-defined]


def stabilizer_angles(R_wb: np.ndarray) -> tuple[float, float]:
    """Stabilizer joint angles that level S (note eq. (3)).

    Args:
        R_wb: (3, 3) body attitude, B to W.

    Returns:
        (stabilizer_roll, stabilizer_pitch) [rad] = (-roll, -pitch) of R_wb = Rz Ry Rx.
    """
    roll, pitch, _ = pin.rpy.matrixToRpy(R_wb)
    return -float(roll), -float(pitch)


def _base_configuration(rig: Rig, p_b_w: np.ndarray, R_wb: np.ndarray) -> np.ndarray:
    q = rig._q0.copy()
    q[0:3] = p_b_w
    q[3:7] = pin.Quaternion(R_wb).coeffs()  # x, y, z, w: Pinocchio's free-flyer layout
    return q


def stabilizer_rates(rig: Rig, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Solve the stabilizer joint rates from the levelling constraint, in place in ``v``.

    Args:
        rig: the rig.
        q: (nq,) configuration, stabilizer angles already set.
        v: (nv,) velocity with every rate but the stabilizer's set; the two stabilizer entries
            are overwritten with the solution [rad/s].

    Returns:
        ``v`` (the same array).

    Raises:
        SingularityError: |det| of the 2x2 constraint below :data:`STABILIZER_SINGULARITY_TOL`.
    """
    stab = rig.stabilizer_v
    v[stab] = 0.0
    J = pin.computeFrameJacobian(
        rig.model, rig.data, q, rig.frame_ids["stabilizer_frame"], pin.LOCAL_WORLD_ALIGNED
    )
    A = J[3:5][:, stab]  # world-x and world-y rows of S's angular velocity, stabilizer columns
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    if abs(det) < STABILIZER_SINGULARITY_TOL:
        raise SingularityError(
            "the stabilizer's levelling constraint",
            abs(det),
            STABILIZER_SINGULARITY_TOL,
            "the body's x axis is (nearly) vertical (pitch at +-90 deg), where the body's yaw "
            "and so the stabilizer's are undefined; perturb the attitude",
        )
    b = -(J[3:5] @ v)
    v[stab] = np.array([A[1, 1] * b[0] - A[0, 1] * b[1], A[0, 0] * b[1] - A[1, 0] * b[0]]) / det
    return v


def solve_angles(rig: Rig, state: State) -> np.ndarray:
    """Pinocchio configuration q (nq,) of a state, the stabilizer angles levelled (eq. (3)).

    Layout: [p_b_w [m], quaternion x y z w of R_wb, joint angles [rad] by joint index].
    """
    _check_geometry(rig)
    joints = rig.joints
    q = _base_configuration(rig, state.p_b_w, state.R_wb)
    q[joints["stabilizer_roll"].idx_q], q[joints["stabilizer_pitch"].idx_q] = stabilizer_angles(
        state.R_wb
    )
    q[joints["gimbal_yaw"].idx_q] = state.alpha
    q[joints["gimbal_pitch"].idx_q] = state.beta
    return q


def solve_configuration(rig: Rig, state: State) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio (q, v) of a state, the stabilizer levelled (angles eq. (3), rates constrained).

    Args:
        rig: the rig.
        state: body pose and velocity, gimbal angles and rates.

    Returns:
        q: (nq,) = [p_b_w, quaternion x y z w of R_wb, joint angles by joint index] [m, -, rad];
        v: (nv,) = [R_wb^T v_b_w (B axes) [m/s], omega_b_b [rad/s], joint rates [rad/s]].
    """
    joints = rig.joints
    q = solve_angles(rig, state)
    v = np.zeros(rig.model.nv)
    v[0:3] = state.R_wb.T @ state.v_b_w  # free-flyer linear velocity is expressed in B
    v[3:6] = state.omega_b_b
    v[joints["gimbal_yaw"].idx_v] = state.alpha_dot
    v[joints["gimbal_pitch"].idx_v] = state.beta_dot
    stabilizer_rates(rig, q, v)
    return q, v
