"""Whether a rig has the note's geometry, and the parameters of its closed form if so.

The note's closed form (:mod:`gimbalpin.routes.derivation`) applies when: B is the root
joint's frame; stabilizer roll (axis x) -> pitch (axis y) -> gimbal yaw (axis z) -> gimbal
pitch (axis y) form a chain; only the first joint's placement is offset (by B_t_S, no
rotation); S is the body frame of the stabilizer pitch joint; the stabilizer is in follow mode.
The camera frame may be any frame fixed to the gimbal pitch joint (a mount offset R_gc, t_gc,
gimbalpin's extension of the note).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import RigError

if TYPE_CHECKING:
    from .rig import RigModel as Rig

__all__ = ["NoteGeometry", "note_geometry"]


@dataclass(frozen=True)
class NoteGeometry:
    """The parameters of the note's closed form on a rig that has the note's geometry.

    Attributes:
        t_bs: (3,) stabilizer offset B_t_S = B_t_G, expressed in B [m].
        R_gc: (3, 3) rotation of the camera frame C relative to the gimbal pitch link G (the
            note's C); identity on the default rig.
        t_gc: (3,) C's origin in G [m]; zero on the default rig.
    """

    t_bs: np.ndarray
    R_gc: np.ndarray
    t_gc: np.ndarray


def note_geometry(rig: Rig) -> NoteGeometry:
    """The note's parameters if ``rig`` has the note's geometry (module docstring).

    Raises:
        RigError: it has not (the message gives the first reason and how many more).
    """
    model = rig.model
    chain = ["stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch"]
    axes = {"stabilizer_roll": (1.0, 0.0, 0.0), "stabilizer_pitch": (0.0, 1.0, 0.0),
            "gimbal_yaw": (0.0, 0.0, 1.0), "gimbal_pitch": (0.0, 1.0, 0.0)}
    reasons = []
    if rig.settings.stabilizer_mode != "follow":
        reasons.append(f"the stabilizer is in {rig.settings.stabilizer_mode!r} mode (the "
                       "note's is 'follow')")
    parent = 1
    for i, role in enumerate(chain):
        slot = rig.joints[role]
        if model.parents[slot.joint_id] != parent:
            reasons.append(f"{slot.name!r} is not the child of the previous joint in the chain")
        if not np.allclose(slot.axis, axes[role], atol=1e-12):
            reasons.append(f"{slot.name!r} has axis {list(slot.axis)}, the note's is "
                           f"{list(axes[role])}")
        M = model.jointPlacements[slot.joint_id]
        if not np.allclose(M.rotation, np.eye(3), atol=1e-12):
            reasons.append(f"{slot.name!r} has a rotated origin")
        if i > 0 and not np.allclose(M.translation, 0.0, atol=1e-12):
            reasons.append(f"{slot.name!r} has an offset origin (the note has C at S's origin)")
        parent = slot.joint_id
    s_frame = model.frames[rig.frame_ids["stabilizer_frame"]]
    if (s_frame.parentJoint != rig.joints["stabilizer_pitch"].joint_id
            or not s_frame.placement.isIdentity(1e-12)):
        reasons.append(f"frame {s_frame.name!r} is not the body frame of the stabilizer pitch")
    c_frame = model.frames[rig.frame_ids["camera_frame"]]
    if c_frame.parentJoint != rig.joints["gimbal_pitch"].joint_id:
        reasons.append(f"frame {c_frame.name!r} is not fixed to the gimbal pitch joint")
    if reasons:
        more = f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""
        raise RigError(f"the note's closed form does not apply to this rig: {reasons[0]}{more}")
    return NoteGeometry(
        t_bs=model.jointPlacements[rig.joints["stabilizer_roll"].joint_id].translation.copy(),
        R_gc=c_frame.placement.rotation.copy(),
        t_gc=c_frame.placement.translation.copy(),
    )
