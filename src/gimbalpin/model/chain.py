"""The rig's stabilizer chain as constant rotations, read once from the Pinocchio model.

Write the chain from the body B to the stabilizer frame S as
R_WS = R_WB A1 Rot(a1, q1) A2 Rot(a2, q2) A3, with joint 1 the outer one (nearer the body),
a1 and a2 the joint axes in their own frames and A1, A2, A3 the fixed rotations between (from
the model, joints the rig does not use at their held values). This module only reads these
constants and checks that two such joints can level S at all; the levelling solve itself is
:mod:`gimbalpin.configuration` (its one home).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import RigError

if TYPE_CHECKING:
    from .rig import RigModel as Rig

__all__ = ["AXES_TOL", "StabilizerGeometry", "stabilizer_geometry"]

#: Smallest |sin| of the angle between the two stabilizer axes, and smallest |det| of their
#: horizontal parts at rest, for a mechanism that can level S at all.
AXES_TOL = 1e-6

_EZ = np.array([0.0, 0.0, 1.0])
_EX = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class StabilizerGeometry:
    """The fixed rotations of the stabilizer chain (module docstring).

    Attributes:
        outer: role of the joint nearer the body (``"stabilizer_roll"`` or ``"stabilizer_pitch"``).
        inner: role of the other joint.
        order: ``"roll-pitch"`` or ``"pitch-roll"`` (outer first), for messages.
        A1: (3, 3) rotation B -> outer joint frame at rest.
        a1: (3,) outer axis in its frame.
        A2: (3, 3) rotation outer -> inner joint frame at rest.
        a2: (3,) inner axis in its frame.
        b: (3,) inner axis expressed in the outer joint's frame at rest, A2 a2.
        u: (3,) S's z axis expressed in the outer joint's frame at rest (inner joint at zero).
        A3: (3, 3) rotation inner joint frame -> S.
        x_s_b: (3,) S's x axis in B with the stabilizer at zero (the "forward" S should keep).
        note_order: the note's chain: roll about x then pitch about y, no rotated placements
            (A1 = A2 = A3 = I), where the levelling angles are eq. (3)'s -roll, -pitch.
        yaw_on_s: the gimbal yaw joint's parent joint is the inner stabilizer joint.
        yaw_axis_s: (3,) the gimbal yaw axis in S (meaningful when ``yaw_on_s``).
        yaw_x_s: (3,) the x axis of the gimbal yaw joint's frame at zero, in S.
    """

    outer: str
    inner: str
    order: str
    A1: np.ndarray
    a1: np.ndarray
    A2: np.ndarray
    a2: np.ndarray
    b: np.ndarray
    u: np.ndarray
    A3: np.ndarray
    x_s_b: np.ndarray
    note_order: bool
    yaw_on_s: bool
    yaw_axis_s: np.ndarray
    yaw_x_s: np.ndarray


def stabilizer_geometry(rig: Rig) -> StabilizerGeometry:
    """Read and validate the stabilizer chain of a rig (its model, roles and held joints).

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
    pin.framesForwardKinematics(model, data, rig.neutral)
    oMb = data.oMf[rig.frame_ids["base_link"]]
    A1 = oMb.actInv(data.oMi[j1.joint_id]).rotation.copy()
    A2 = data.oMi[j1.joint_id].actInv(data.oMi[j2.joint_id]).rotation.copy()
    A3 = data.oMi[j2.joint_id].actInv(data.oMf[rig.frame_ids["stabilizer_frame"]]).rotation.copy()
    a1, a2 = np.array(j1.axis), np.array(j2.axis)
    b = A2 @ a2
    names = f"{j1.name!r} and {j2.name!r}"
    if np.linalg.norm(np.cross(a1, b)) < AXES_TOL:
        raise RigError(f"the stabilizer joints {names} have parallel axes: they cannot level "
                       "the stabilizer frame (one must tilt about roll, the other about pitch)")
    h1, h2 = (A1 @ a1)[:2], (A1 @ b)[:2]  # horizontal parts in B at rest
    if abs(h1[0] * h2[1] - h1[1] * h2[0]) < AXES_TOL:
        raise RigError(f"the stabilizer joints {names} do not span roll and pitch (their axes "
                       "at rest are not two independent horizontal directions of the body)")
    eye = np.eye(3)
    note_order = bool(outer == "stabilizer_roll" and np.array_equal(A1, eye)
                      and np.array_equal(A2, eye) and np.array_equal(A3, eye)
                      and np.array_equal(a1, _EX) and np.array_equal(b, [0.0, 1.0, 0.0]))
    yaw = rig.joints["gimbal_yaw"]
    yaw_on_s = bool(model.parents[yaw.joint_id] == j2.joint_id)
    M_yaw = model.jointPlacements[yaw.joint_id].rotation
    return StabilizerGeometry(
        outer=outer, inner=inner,
        order="roll-pitch" if outer == "stabilizer_roll" else "pitch-roll",
        A1=A1, a1=a1, A2=A2, a2=a2, b=b, u=A2 @ A3 @ _EZ, A3=A3,
        x_s_b=(A1 @ A2 @ A3)[:, 0].copy(), note_order=note_order, yaw_on_s=yaw_on_s,
        yaw_axis_s=A3.T @ M_yaw @ np.array(yaw.axis), yaw_x_s=A3.T @ M_yaw @ _EX,
    )
