"""The reference path for one state: the configuration core, then Pinocchio's kinematics.

:func:`camera_motion` takes (q, v) from :mod:`gimbalpin.configuration` and reads every rig
frame with ``pin.forwardKinematics(model, data, q, v)``, ``pin.updateFramePlacement`` and
``pin.getFrameVelocity`` in the three reference frames (their names and meaning:
:mod:`gimbalpin.motion.frames`). Everything else about one state is compared with it: the batch
path and the hot path (same core, other kinematics) and the independent routes
(:mod:`gimbalpin.routes`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..configuration import solver_for
from ..errors import GimbalpinDeprecationWarning, InvalidInputError
from ..model.camera import Intrinsics
from .frames import REFERENCE_FRAMES, TwistViews, reference_frame

if TYPE_CHECKING:
    from ..model.rig import Rig
    from ..state import State

__all__ = [
    "FRAME_ROLES_OF",
    "REFERENCE_FRAMES",
    "CameraMotion",
    "FrameMotion",
    "camera_motion",
    "frame_pose",
    "frame_twist",
    "reference_frame",
]

#: The frames a motion reports: name -> the rig role it is.
FRAME_ROLES_OF = {"camera": "camera_frame", "optical": "optical_frame",
                  "stabilizer": "stabilizer_frame", "body": "base_link"}


@dataclass(frozen=True, eq=False)
class FrameMotion(TwistViews):
    """Pose and twist of one frame F of the rig at one state.

    Attributes:
        name: the frame's URDF name.
        R_wf: (3, 3) rotation taking F coordinates to W.
        p_f_w: (3,) position of F's origin in W [m].
        twist_local: (6,) [v_f_f; omega_f_f], in F (``pin.LOCAL``) [m/s; rad/s].
        twist_world_aligned: (6,) [v_f_w; omega_f_w], in W (``pin.LOCAL_WORLD_ALIGNED``).
        twist_spatial: (6,) the spatial twist in W (``pin.WORLD``): linear part
            v_f_w + p_f_w x omega_f_w, the velocity of the point at W's origin.

    Also ``twist(reference)``, ``v_f_f``, ``omega_f_f``, ``v_f_w``, ``omega_f_w``
    (:class:`~gimbalpin.motion.frames.TwistViews`).
    """

    name: str
    R_wf: np.ndarray
    p_f_w: np.ndarray
    twist_local: np.ndarray
    twist_world_aligned: np.ndarray
    twist_spatial: np.ndarray


@dataclass(frozen=True, eq=False)
class CameraMotion:
    """Everything the reference path says about the rig at one state.

    Attributes:
        q: (nq,) Pinocchio configuration (:mod:`gimbalpin.configuration`).
        v: (nv,) Pinocchio velocity.
        camera: motion of the camera frame C (``camera_link``).
        optical: motion of the optical frame O (``camera_optical_frame``).
        stabilizer: motion of the stabilizer frame S.
        body: motion of the body frame B.
        intrinsics: the rig's camera (``rig.intrinsics``), the default of the optics.
    """

    q: np.ndarray
    v: np.ndarray
    camera: FrameMotion
    optical: FrameMotion
    stabilizer: FrameMotion
    body: FrameMotion
    intrinsics: Intrinsics | None = None

    def frame(self, which: str) -> FrameMotion:
        """The motion of ``"camera"``, ``"optical"``, ``"stabilizer"`` or ``"body"``."""
        if which not in FRAME_ROLES_OF:
            raise InvalidInputError("frame", f"one of {sorted(FRAME_ROLES_OF)}", repr(which))
        return getattr(self, which)


def _frame_motion(rig: Rig, role: str) -> FrameMotion:
    """Read one frame's pose and twists from ``rig.data`` (after forwardKinematics(q, v))."""
    model, data = rig.model, rig.data
    fid = rig.frame_ids[role]
    oMf = pin.updateFramePlacement(model, data, fid)
    return FrameMotion(
        name=model.frames[fid].name,
        R_wf=oMf.rotation.copy(),
        p_f_w=oMf.translation.copy(),
        twist_local=pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector.copy(),
        twist_world_aligned=pin.getFrameVelocity(
            model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector.copy(),
        twist_spatial=pin.getFrameVelocity(model, data, fid, pin.WORLD).vector.copy(),
    )


def camera_motion(rig: Rig, state: State) -> CameraMotion:
    """Pose and twist of the camera (and of S, B and the optical frame) at ``state``.

    (q, v) from the configuration core (stabilizer solved in the rig's mode, limits checked),
    then ``pin.forwardKinematics(model, data, q, v)`` and, per frame,
    ``pin.updateFramePlacement`` and ``pin.getFrameVelocity`` in LOCAL, LOCAL_WORLD_ALIGNED and
    WORLD.

    Args:
        rig: the rig (its ``data`` buffer is overwritten).
        state: the state.

    Returns:
        A :class:`CameraMotion` snapshot (arrays are copies, independent of ``rig.data``).

    Raises:
        SingularityError: the stabilizer's singularity (body pitch at +-90 deg on the note's rig).
        JointLimitError: a gimbal angle outside its limits, when the rig enforces them.
    """
    q, v = solver_for(rig).qv(state)
    pin.forwardKinematics(rig.model, rig.data, q, v)
    return CameraMotion(
        q=q, v=v,
        camera=_frame_motion(rig, "camera_frame"),
        optical=_frame_motion(rig, "optical_frame"),
        stabilizer=_frame_motion(rig, "stabilizer_frame"),
        body=_frame_motion(rig, "base_link"),
        intrinsics=rig.intrinsics,
    )


def frame_pose(rig: Rig, state: State, frame: str = "camera") -> pin.SE3:
    """Pose of a rig frame from the angles alone (no velocities): ``framesForwardKinematics``.

    Args:
        rig: the rig.
        state: the state (only its pose and gimbal angles are used).
        frame: ``"camera"``, ``"optical"``, ``"stabilizer"`` or ``"body"``.

    Returns:
        ``pin.SE3`` W_M_F (a copy): rotation R_wf (F to W) and the origin p_f_w [m].
    """
    if frame not in FRAME_ROLES_OF:
        raise InvalidInputError("frame", f"one of {sorted(FRAME_ROLES_OF)}", repr(frame))
    q = solver_for(rig).q_of(state)
    fid = rig.frame_ids[FRAME_ROLES_OF[frame]]
    pin.forwardKinematics(rig.model, rig.data, q)
    return pin.updateFramePlacement(rig.model, rig.data, fid).copy()


def frame_twist(rig: Rig, state: State, frame: str = "camera",
                reference: str | pin.ReferenceFrame = "local") -> np.ndarray:
    """Deprecated (gimbalpin 0.1): the twist by ``computeFrameJacobian(q, frame, ref) @ v``.

    Use ``camera_motion(rig, state).frame(frame).twist(reference)``; the Jacobian route is
    compared with it in ``tests/test_kinematics.py``.
    """
    warnings.warn("gimbalpin.frame_twist is deprecated; use camera_motion(rig, state)"
                  ".frame(frame).twist(reference)", GimbalpinDeprecationWarning, stacklevel=2)
    if frame not in FRAME_ROLES_OF:
        raise InvalidInputError("frame", f"one of {sorted(FRAME_ROLES_OF)}", repr(frame))
    ref = reference_frame(reference)
    q, v = solver_for(rig).qv(state)
    J = pin.computeFrameJacobian(rig.model, rig.data, q, rig.frame_ids[FRAME_ROLES_OF[frame]], ref)
    return J @ v
