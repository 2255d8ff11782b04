"""The perfect stabilizer: angles from the body attitude, rates from the levelling constraint.

The stabilizer frame S keeps its z axis vertical ("follow" mode: it keeps the body's yaw, as far
as its mechanism allows). Everything is solved on the Pinocchio model, for any rig whose two
stabilizer joints level S, in either order along the chain.

* **Angles.** Write the chain's rotations as R_WS = R_WB A1 Rot(a1, q1) A2 Rot(a2, q2) A3, with
  joint 1 the outer one (nearer the body), a1 and a2 the joint axes in their own frames and A1,
  A2, A3 the fixed rotations between (from the model, extra joints at their held values).
  Levelling, z_S = z_W, reads Rot(b, q2) u = Rot(a1, -q1) w with b = A2 a2, u = A2 A3 e_z and
  w = A1^T R_WB^T e_z: a vector c that lies on two cones, one about a1 and one about b (Paden and
  Kahan's subproblem 2). It has up to two solutions; gimbalpin takes the one whose S x axis is
  nearest the horizontal projection of the body's forward direction (the "body's yaw"). On the
  note's rig (roll about x, then pitch about y) this gives exactly eq. (3):
  ``stabilizer_roll = -roll`` and ``stabilizer_pitch = -pitch``, and S keeps the body's yaw
  exactly; with pitch outermost, S is level but its yaw differs from the body's by a small
  amount that the mechanism imposes.
* **Rates.** **Not** from the note's Euler-rate formula (7)-(8) (that is the hand derivation's
  business, and the comparison must be independent). The angular velocity of S in world axes is
  ``J_S(q)[3:6] @ v`` (``computeFrameJacobian`` with ``LOCAL_WORLD_ALIGNED``); levelling means its
  world-x and world-y components are zero, two linear equations in the two stabilizer rates::

      J_S[3:5, stab] @ qdot_stab = -J_S[3:5, others] @ v_others

* **Singularity.** The 2x2 matrix ``A = J_S[3:5, stab]`` has unit-axis columns; on the default
  rig ``det A = cos(pitch)`` exactly (the roll axis's horizontal part shrinks to nothing as the
  body's x axis turns vertical, where the body's yaw, hence S's, is undefined). States with
  ``|det A| < STABILIZER_SINGULARITY_TOL = 1e-6`` are refused with a
  :class:`~gimbalpin.errors.SingularityError`: on the default rig that is ``|pitch|`` within
  5.7e-5 deg of 90 deg. Up to there the rates are finite (they grow like 1/cos(pitch): about
  573 x the body rate at 89.9 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import RigError, SingularityError

if TYPE_CHECKING:
    from ..model.rig import Rig
    from ..state import State

__all__ = [
    "STABILIZER_SINGULARITY_TOL",
    "StabilizerGeometry",
    "levelling_margin",
    "lock_yaw_angle",
    "solve_angles",
    "solve_configuration",
    "stabilizer_angles",
    "stabilizer_geometry",
    "stabilizer_rates",
]

#: Smallest accepted |det| of the levelling constraint's 2x2 matrix (= |cos(pitch)| on the
#: default rig). Documented in the module docstring and the README.
STABILIZER_SINGULARITY_TOL = 1e-6

#: Smallest |sin| of the angle between the two stabilizer axes, and smallest |det| of their
#: horizontal parts at rest, for a mechanism that can level S at all.
_AXES_TOL = 1e-6


@dataclass(frozen=True)
class StabilizerGeometry:
    """The fixed rotations of the stabilizer chain (module docstring), read once from the model.

    Attributes:
        outer: role of the joint nearer the body (``"stabilizer_roll"`` or ``"stabilizer_pitch"``).
        inner: role of the other joint.
        order: ``"roll-pitch"`` or ``"pitch-roll"`` (outer first), for messages.
        A1: (3, 3) rotation B -> outer joint frame at rest.
        a1: (3,) outer axis in its frame.
        b: (3,) inner axis expressed in the outer joint's frame at rest.
        u: (3,) S's z axis expressed in the outer joint's frame at rest (inner joint at zero).
        A2: (3, 3) rotation outer -> inner joint frame at rest.
        A3: (3, 3) rotation inner joint frame -> S.
        x_s_b: (3,) S's x axis in B with the stabilizer at zero (the "forward" S should keep).
    """

    outer: str
    inner: str
    order: str
    A1: np.ndarray
    a1: np.ndarray
    b: np.ndarray
    u: np.ndarray
    A2: np.ndarray
    A3: np.ndarray
    x_s_b: np.ndarray


def stabilizer_geometry(rig: Rig) -> StabilizerGeometry:
    """Read and validate the stabilizer chain of a rig.

    Raises:
        RigError: the joints are not in one chain, their axes are parallel, or they cannot level
            S (their horizontal parts at rest do not span roll and pitch).
    """
    model = rig.model
    roll, pitch = rig.joints["stabilizer_roll"], rig.joints["stabilizer_pitch"]
    if roll.joint_id in model.supports[pitch.joint_id]:
        outer, inner = "stabilizer_roll", "stabilizer_pitch"
    elif pitch.joint_id in model.supports[roll.joint_id]:
        outer, inner = "stabilizer_pitch", "stabilizer_roll"
    else:  # pragma: no cover - excluded by Rig's structure check (S is carried by both)
        raise RigError("the two stabilizer joints are not in one chain")
    j1, j2 = rig.joints[outer], rig.joints[inner]
    data = model.createData()
    q = rig.neutral
    pin.framesForwardKinematics(model, data, q)
    oMb = data.oMf[rig.frame_ids["base_link"]]
    A1 = oMb.actInv(data.oMi[j1.joint_id]).rotation
    A2 = data.oMi[j1.joint_id].actInv(data.oMi[j2.joint_id]).rotation
    A3 = data.oMi[j2.joint_id].actInv(data.oMf[rig.frame_ids["stabilizer_frame"]]).rotation
    a1, a2 = np.array(j1.axis), np.array(j2.axis)
    b = A2 @ a2
    names = f"{j1.name!r} and {j2.name!r}"
    if np.linalg.norm(np.cross(a1, b)) < _AXES_TOL:
        raise RigError(f"the stabilizer joints {names} have parallel axes: they cannot level "
                       "the stabilizer frame (one must tilt about roll, the other about pitch)")
    h1, h2 = (A1 @ a1)[:2], (A1 @ b)[:2]  # horizontal parts in B at rest
    if abs(h1[0] * h2[1] - h1[1] * h2[0]) < _AXES_TOL:
        raise RigError(f"the stabilizer joints {names} do not span roll and pitch (their axes "
                       "at rest are not two independent horizontal directions of the body)")
    order = "roll-pitch" if outer == "stabilizer_roll" else "pitch-roll"
    return StabilizerGeometry(
        outer=outer, inner=inner, order=order, A1=A1.copy(), a1=a1, b=b,
        u=A2 @ A3 @ np.array([0.0, 0.0, 1.0]),
        A2=A2.copy(), A3=A3.copy(), x_s_b=(A1 @ A2 @ A3)[:, 0].copy(),
    )


def _angle_about(k: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Angle [rad] of the rotation about unit axis k taking x's direction to y's (both off k)."""
    return math.atan2(float(k @ np.cross(x, y)), float(x @ y - (k @ x) * (k @ y)))


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.asarray(pin.exp3(axis * angle))


def levelling_margin(rig: Rig, R_wb: np.ndarray) -> float:
    """How far an attitude is from the stabilizer's flip, where S's yaw is undefined.

    Half the gap between the two levelled solutions' alignment with the body's heading (module
    docstring): ``|cos(pitch)|`` on the note's rig (roll joint outermost), ``|cos(roll)|``-like
    for pitch outermost; 0 where the mechanism cannot choose (or cannot level at all).
    """
    return _solve(rig, R_wb)[2]


def _solve(rig: Rig, R_wb: np.ndarray) -> tuple[float, float, float]:
    g = rig.stabilizer
    w = g.A1.T @ (R_wb.T @ np.array([0.0, 0.0, 1.0]))  # world up, in the outer joint frame
    a, b, u = g.a1, g.b, g.u
    ab = float(a @ b)
    den = 1.0 - ab * ab
    aw, bu = float(a @ w), float(b @ u)
    alpha = (aw - ab * bu) / den
    beta = (bu - ab * aw) / den
    n = np.cross(a, b)
    c0 = alpha * a + beta * b
    gamma2 = (1.0 - float(c0 @ c0)) / float(n @ n)
    if gamma2 < -1e-9:  # no real solution: beyond the mechanism's reach
        return math.nan, math.nan, 0.0
    gamma = math.sqrt(max(gamma2, 0.0))
    forward = R_wb @ g.x_s_b
    forward[2] = 0.0
    branches = []
    for sign in (1.0, -1.0):
        c = c0 + sign * gamma * n
        q2 = _angle_about(b, u, c)
        q1 = -_angle_about(a, w, c)
        R_ws = R_wb @ g.A1 @ _rot(a, q1) @ g.A2 @ _rot(g.A2.T @ b, q2) @ g.A3
        branches.append((float(R_ws[:, 0] @ forward), q1, q2))
    branches.sort(reverse=True)
    (best, q_outer, q_inner), (other, _, _) = branches
    margin = 0.5 * (best - other)
    if g.outer == "stabilizer_roll":
        return q_outer, q_inner, margin
    return q_inner, q_outer, margin


def stabilizer_angles(rig: Rig, R_wb: np.ndarray) -> tuple[float, float]:
    """Stabilizer joint angles that level S for a body attitude (module docstring).

    Args:
        rig: the rig.
        R_wb: (3, 3) body attitude, B to W.

    Returns:
        (stabilizer_roll, stabilizer_pitch) [rad], in (-pi, pi]; on the note's rig
        (-roll, -pitch) of R_wb = Rz Ry Rx (eq. (3)).

    Raises:
        SingularityError: the attitude is at the stabilizer's flip (:func:`levelling_margin`
            below :data:`STABILIZER_SINGULARITY_TOL`), where S's yaw is undefined, or beyond
            what the two joints can level.
    """
    q_roll, q_pitch, margin = _solve(rig, R_wb)
    if margin < STABILIZER_SINGULARITY_TOL:
        raise SingularityError(
            "the stabilizer's levelling", margin, STABILIZER_SINGULARITY_TOL,
            f"S's yaw is undefined at this attitude ({rig.stabilizer.order} stabilizer: the "
            "body's x axis is vertical, or the mechanism is at its flip; pitch at +-90 deg for "
            "the note's roll-pitch order); perturb the attitude",
        )
    return q_roll, q_pitch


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


def _check_lock(rig: Rig) -> None:
    """Lock mode needs the gimbal yaw joint on S with a vertical axis (checked once)."""
    if getattr(rig, "_lock_checked", False):
        return
    model = rig.model
    yaw = rig.joints["gimbal_yaw"]
    inner = rig.joints[rig.stabilizer.inner]
    axis_s = (rig.stabilizer.A3.T @ model.jointPlacements[yaw.joint_id].rotation
              @ np.array(yaw.axis)) if model.parents[yaw.joint_id] == inner.joint_id else None
    if axis_s is None or abs(abs(axis_s[2]) - 1.0) > 1e-9:
        raise RigError(
            f"lock mode needs the gimbal yaw joint {yaw.name!r} directly on the stabilizer, "
            "turning about S's z axis; this rig's is not"
        )
    rig._lock_checked = True  # type: ignore[attr-defined]


def lock_yaw_angle(rig: Rig, q: np.ndarray, alpha: float,
                   lock_yaw: float | None = None) -> float:
    """The gimbal yaw joint angle [rad] that heads its link at ``lock_yaw + alpha`` (lock mode).

    ``q`` has the stabilizer levelled; the angle is wrapped to (-pi, pi].
    """
    _check_lock(rig)
    yaw = rig.joints["gimbal_yaw"]
    data = rig.model.createData()
    q0 = q.copy()
    q0[yaw.idx_q] = 0.0
    pin.forwardKinematics(rig.model, data, q0)
    R = data.oMi[yaw.joint_id].rotation
    sign = 1.0 if (R @ np.array(yaw.axis))[2] > 0 else -1.0
    heading = math.atan2(R[1, 0], R[0, 0])
    held = rig.settings.lock_yaw if lock_yaw is None else lock_yaw
    target = held + alpha - heading
    return math.remainder(sign * target, 2 * math.pi)


def solve_angles(rig: Rig, state: State) -> np.ndarray:
    """Pinocchio configuration q (nq,) of a state, the stabilizer solved for the rig's mode.

    Layout: [p_b_w [m], quaternion x y z w of R_wb, joint values [rad] by joint index]; joints
    the rig does not use keep their held values. Modes: ``follow`` (levelled, module docstring),
    ``lock`` (levelled, and the gimbal yaw joint turned so that its link heads
    ``lock_yaw + alpha`` in the world), ``none`` (stabilizer joints at zero).

    Raises:
        JointLimitError: a gimbal angle outside its URDF limits (when the rig enforces them).
    """
    joints = rig.joints
    mode = rig.settings.stabilizer_mode
    q = _base_configuration(rig, state.p_b_w, state.R_wb)
    if mode != "none":
        q[joints["stabilizer_roll"].idx_q], q[joints["stabilizer_pitch"].idx_q] = (
            stabilizer_angles(rig, state.R_wb))
    else:
        q[joints["stabilizer_roll"].idx_q] = q[joints["stabilizer_pitch"].idx_q] = 0.0
    q[joints["gimbal_pitch"].idx_q] = state.beta
    yaw = (lock_yaw_angle(rig, q, state.alpha, getattr(state, "lock_yaw", None))
           if mode == "lock" else state.alpha)
    rig.check_limits(state, yaw)
    q[joints["gimbal_yaw"].idx_q] = yaw
    return q


def solve_configuration(rig: Rig, state: State) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio (q, v) of a state, the stabilizer levelled (angles solved, rates constrained).

    Args:
        rig: the rig.
        state: body pose and velocity, gimbal angles and rates.

    Returns:
        q: (nq,) = [p_b_w, quaternion x y z w of R_wb, joint values by joint index] [m, -, rad];
        v: (nv,) = [R_wb^T v_b_w (B axes) [m/s], omega_b_b [rad/s], joint rates [rad/s]]
        (joints the rig does not use have zero rate).
    """
    joints = rig.joints
    q = solve_angles(rig, state)
    v = np.zeros(rig.model.nv)
    v[0:3] = state.R_wb.T @ state.v_b_w  # free-flyer linear velocity is expressed in B
    v[3:6] = state.omega_b_b
    v[joints["gimbal_yaw"].idx_v] = state.alpha_dot
    v[joints["gimbal_pitch"].idx_v] = state.beta_dot
    mode = rig.settings.stabilizer_mode
    if mode == "none":
        v[rig.stabilizer_v] = 0.0
        return q, v
    stabilizer_rates(rig, q, v)
    if mode == "lock":  # the yaw link turns at alpha_dot in the world: the joint makes up S's
        v[joints["gimbal_yaw"].idx_v] = 0.0
        J = pin.computeFrameJacobian(rig.model, rig.data, q, rig.frame_ids["stabilizer_frame"],
                                     pin.LOCAL_WORLD_ALIGNED)
        omega_s_z = float(J[5] @ v)
        sign = 1.0 if lock_axis_up(rig, q) else -1.0
        v[joints["gimbal_yaw"].idx_v] = sign * (state.alpha_dot - omega_s_z)
    return q, v


def lock_axis_up(rig: Rig, q: np.ndarray) -> bool:
    """True when the gimbal yaw axis points up in the world at ``q`` (S level)."""
    yaw = rig.joints["gimbal_yaw"]
    data = rig.model.createData()
    pin.forwardKinematics(rig.model, data, q)
    return bool((data.oMi[yaw.joint_id].rotation @ np.array(yaw.axis))[2] > 0)
