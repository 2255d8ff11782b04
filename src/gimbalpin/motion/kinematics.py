"""The reference path for one state: the configuration core, then Pinocchio's kinematics.

:func:`camera_motion` takes (q, v) from :mod:`gimbalpin.configuration` and reads every rig
frame with ``pin.forwardKinematics(model, data, q, v)``, ``pin.updateFramePlacement`` and
``pin.getFrameVelocity`` in the three reference frames (their names and meaning:
:mod:`gimbalpin.motion.frames`). Everything else about one state is compared with it: the batch
path and the hot path (same core, other kinematics) and the independent routes
(:mod:`gimbalpin.routes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ..model.camera import Intrinsics
from ..state import State
from .frames import REFERENCE_FRAMES, TwistViews, reference_frame

if TYPE_CHECKING:
    from .engine import Rig

__all__ = [
    "FRAME_ROLES_OF",
    "REFERENCE_FRAMES",
    "CameraMotion",
    "FrameMotion",
    "camera_motion",
    "frame_pose",
    "reference_frame",
    "reference_motion",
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


def _checked(rig: Any, state: Any, what: str = "state") -> None:
    """Refuse what is not a rig and a State, naming the argument (not an AttributeError)."""
    if not hasattr(rig, "engine"):
        raise InvalidInputError("rig", "a gimbalpin.Rig (Rig.default(), Rig.from_config(...))",
                                type(rig).__name__)
    if not isinstance(state, State):
        raise InvalidInputError(what, "a gimbalpin.State (State.from_rpy(...), "
                                "State.from_dict(...)); for N states a StateBatch with "
                                "batch_motion", type(state).__name__)


def _frame_motion(rig: Rig, role: str) -> FrameMotion:
    """Read one frame's pose and twists from the engine's Data (after forwardKinematics(q, v))."""
    model, data = rig.model, rig.engine.data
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
        rig: the rig.
        state: the state.

    Returns:
        A :class:`CameraMotion` snapshot (arrays are copies, independent of any buffer).

    Raises:
        InvalidInputError: ``rig`` is not a Rig or ``state`` not a State.
        SingularityError: the stabilizer's singularity (body pitch at +-90 deg on the note's rig).
        JointLimitError: a gimbal angle outside its limits, when the rig enforces them.
    """
    _checked(rig, state)
    q, v = rig.engine.solver.qv(state)
    return reference_motion(rig, q, v)


def reference_motion(rig: Rig, q: np.ndarray, v: np.ndarray) -> CameraMotion:
    """The reference path's kinematics at a configuration the core packed (q (nq,), v (nv,)).

    ``pin.forwardKinematics(model, data, q, v)`` on the rig engine's Data, then per frame
    ``updateFramePlacement`` and ``getFrameVelocity`` in the three reference frames. For
    callers that already hold the core's (q, v) (the aim's verification); else
    :func:`camera_motion`.
    """
    pin.forwardKinematics(rig.model, rig.engine.data, q, v)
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
    _checked(rig, state)
    if not isinstance(frame, str) or frame not in FRAME_ROLES_OF:
        raise InvalidInputError("frame", f"one of {sorted(FRAME_ROLES_OF)}", repr(frame))
    q = rig.engine.solver.q_of(state)
    fid = rig.frame_ids[FRAME_ROLES_OF[frame]]
    data = rig.engine.data
    pin.forwardKinematics(rig.model, data, q)
    return pin.updateFramePlacement(rig.model, data, fid).copy()

