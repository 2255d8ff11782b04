"""Camera pose and twist through Pinocchio.

The three reference frames of Pinocchio, and what the linear part of a twist means in each
(written for a frame F, e.g. the camera frame C):

* ``"local"`` (``pin.LOCAL``): [v; omega] = velocity of F's origin and angular velocity of F,
  both expressed in F's axes.
* ``"local_world_aligned"`` (``pin.LOCAL_WORLD_ALIGNED``): velocity of F's origin and angular
  velocity, both expressed in world axes. This is ``d/dt p_f_w`` and ``omega_f_w``.
* ``"world"`` (``pin.WORLD``): the spatial twist, in world axes. Its angular part is
  ``omega_f_w``, but its linear part is the velocity of the body point that is passing through
  the **world origin**: ``v_world = v_lwa + p_f_w x omega_f_w``. It is **not** the velocity of F's
  origin (a classic mistake).

Every twist here is ordered [linear (m/s); angular (rad/s)], shape (6,) (Pinocchio's order;
Drake and MuJoCo put angular first).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError

if TYPE_CHECKING:
    from ..model.rig import Rig
    from ..state import State

__all__ = [
    "REFERENCE_FRAMES",
    "CameraMotion",
    "FrameMotion",
    "camera_motion",
    "frame_pose",
    "frame_twist",
    "reference_frame",
]

#: Names accepted for a twist's reference frame, and the Pinocchio enum each stands for.
REFERENCE_FRAMES = {
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    "world": pin.ReferenceFrame.WORLD,
}

_FRAME_ROLE = {"camera": "camera_frame", "optical": "optical_frame",
               "stabilizer": "stabilizer_frame", "body": "base_link"}


def reference_frame(reference: str | pin.ReferenceFrame) -> pin.ReferenceFrame:
    """Resolve a reference-frame name (``"local"``, ``"local_world_aligned"``, ``"world"``)."""
    if isinstance(reference, pin.ReferenceFrame):
        return reference
    key = str(reference).lower()
    if key not in REFERENCE_FRAMES:
        raise InvalidInputError("reference", f"one of {sorted(REFERENCE_FRAMES)}", repr(reference))
    return REFERENCE_FRAMES[key]


@dataclass(frozen=True, eq=False)
class FrameMotion:
    """Pose and twist of one frame F of the rig at one state.

    Attributes:
        name: the frame's URDF name.
        R_wf: (3, 3) rotation taking F coordinates to W.
        p_f_w: (3,) position of F's origin in W [m].
        twist_local: (6,) [v_f_f; omega_f_f]: velocity of F's origin and angular velocity of F
            relative to W, expressed in F (``pin.LOCAL``) [m/s; rad/s].
        twist_local_world_aligned: (6,) [v_f_w; omega_f_w]: the same, expressed in W
            (``pin.LOCAL_WORLD_ALIGNED``).
        twist_world: (6,) spatial twist in W (``pin.WORLD``): linear part is
            v_f_w + p_f_w x omega_f_w, the velocity of the point at W's origin.
    """

    name: str
    R_wf: np.ndarray
    p_f_w: np.ndarray
    twist_local: np.ndarray
    twist_local_world_aligned: np.ndarray
    twist_world: np.ndarray

    def twist(self, reference: str | pin.ReferenceFrame = "local") -> np.ndarray:
        """Twist (6,) [linear; angular] in ``reference`` (see the module docstring)."""
        ref = reference_frame(reference)
        if ref == pin.ReferenceFrame.LOCAL:
            return self.twist_local
        if ref == pin.ReferenceFrame.LOCAL_WORLD_ALIGNED:
            return self.twist_local_world_aligned
        return self.twist_world

    @property
    def omega_f_f(self) -> np.ndarray:
        """Angular velocity of F relative to W, expressed in F [rad/s], (3,)."""
        return self.twist_local[3:]

    @property
    def omega_f_w(self) -> np.ndarray:
        """Angular velocity of F relative to W, expressed in W [rad/s], (3,)."""
        return self.twist_local_world_aligned[3:]

    @property
    def v_f_f(self) -> np.ndarray:
        """Velocity of F's origin relative to W, expressed in F [m/s], (3,)."""
        return self.twist_local[:3]

    @property
    def v_f_w(self) -> np.ndarray:
        """Velocity of F's origin relative to W, expressed in W [m/s], (3,)."""
        return self.twist_local_world_aligned[:3]


@dataclass(frozen=True, eq=False)
class CameraMotion:
    """Everything Pinocchio says about the rig at one state.

    Attributes:
        q: (nq,) Pinocchio configuration (stabilizer solved).
        v: (nv,) Pinocchio velocity (stabilizer rates solved).
        camera: motion of the camera frame C (``camera_link``).
        optical: motion of the optical frame O (``camera_optical_frame``).
        stabilizer: motion of the stabilizer frame S.
        body: motion of the body frame B.
    """

    q: np.ndarray
    v: np.ndarray
    camera: FrameMotion
    optical: FrameMotion
    stabilizer: FrameMotion
    body: FrameMotion

    def frame(self, which: str) -> FrameMotion:
        """The motion of ``"camera"``, ``"optical"``, ``"stabilizer"`` or ``"body"``."""
        if which not in _FRAME_ROLE:
            raise InvalidInputError("frame", f"one of {sorted(_FRAME_ROLE)}", repr(which))
        return getattr(self, which)


def _frame_motion(rig: Rig, role: str) -> FrameMotion:
    """Read one frame's pose and twists from ``rig.data`` (after forwardKinematics(q, v))."""
    model, data = rig.model, rig.data
    fid = rig.frame_ids[role]
    oMf = pin.updateFramePlacement(model, data, fid)
    local = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector.copy()
    lwa = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector.copy()
    world = pin.getFrameVelocity(model, data, fid, pin.WORLD).vector.copy()
    return FrameMotion(
        name=model.frames[fid].name,
        R_wf=oMf.rotation.copy(),
        p_f_w=oMf.translation.copy(),
        twist_local=local,
        twist_local_world_aligned=lwa,
        twist_world=world,
    )


def camera_motion(rig: Rig, state: State) -> CameraMotion:
    """Pose and twist of the camera (and of S, B and the optical frame) at ``state``.

    Solves the stabilizer (:func:`gimbalpin.stabilizer.solve_configuration`), then runs
    ``pin.forwardKinematics(model, data, q, v)`` and reads each frame with
    ``pin.updateFramePlacement`` and ``pin.getFrameVelocity`` in LOCAL, LOCAL_WORLD_ALIGNED and
    WORLD.

    Args:
        rig: the rig (its ``data`` buffer is overwritten).
        state: the state.

    Returns:
        A :class:`CameraMotion` snapshot (arrays are copies, independent of ``rig.data``).
    """
    q, v = rig.configuration(state)
    pin.forwardKinematics(rig.model, rig.data, q, v)
    return CameraMotion(
        q=q,
        v=v,
        camera=_frame_motion(rig, "camera_frame"),
        optical=_frame_motion(rig, "optical_frame"),
        stabilizer=_frame_motion(rig, "stabilizer_frame"),
        body=_frame_motion(rig, "base_link"),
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
    if frame not in _FRAME_ROLE:
        raise InvalidInputError("frame", f"one of {sorted(_FRAME_ROLE)}", repr(frame))
    from ..configuration.stabilizer import solve_angles

    q = solve_angles(rig, state)
    fid = rig.frame_ids[_FRAME_ROLE[frame]]
    pin.forwardKinematics(rig.model, rig.data, q)
    return pin.updateFramePlacement(rig.model, rig.data, fid).copy()


def frame_twist(
    rig: Rig,
    state: State,
    frame: str = "camera",
    reference: str | pin.ReferenceFrame = "local",
) -> np.ndarray:
    """Twist of a rig frame by the Jacobian route, ``computeFrameJacobian(q, frame, ref) @ v``.

    An independent Pinocchio route to the same twist that :func:`camera_motion` reads with
    ``getFrameVelocity``.

    Args:
        rig: the rig.
        state: the state.
        frame: ``"camera"``, ``"optical"``, ``"stabilizer"`` or ``"body"``.
        reference: ``"local"``, ``"local_world_aligned"`` or ``"world"`` (module docstring).

    Returns:
        (6,) twist [linear (m/s); angular (rad/s)] of the frame relative to W, in ``reference``.
    """
    if frame not in _FRAME_ROLE:
        raise InvalidInputError("frame", f"one of {sorted(_FRAME_ROLE)}", repr(frame))
    ref = reference_frame(reference)
    q, v = rig.configuration(state)
    J = pin.computeFrameJacobian(rig.model, rig.data, q, rig.frame_ids[_FRAME_ROLE[frame]], ref)
    return J @ v
