"""What the viewer shows for a state, as numbers: node transforms, arrows, the point.

Colours and scales (the legend; also in the README):

* triads W, B, S, C: x red, y green, z blue; lengths 1.0 (W), 0.35 (B), 0.25 (S), 0.2 (C) m;
* point (magenta): the world point p_i_w, a sphere of radius 0.06 m;
* camera velocity (orange): v_C, velocity of C's origin in W axes, at C, 0.25 m per m/s;
* camera angular velocity (purple): omega_C in W axes, at C, 0.5 m per rad/s;
* point velocity (cyan): the point's velocity relative to the camera, R_WC C_pdot_i (W axes),
  at the point, 0.25 m per m/s;
* frustum (yellow): the camera's field of view (config intrinsics, else
  :data:`~gimbalpin.viz.geometry.DEFAULT_INTRINSICS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..euler import body_rates_from_rpy_rates
from ..motion.kinematics import camera_motion
from ..motion.points import point_velocity
from ..scenario import Scenario
from ..state import State
from .geometry import ArrowShape, arrow_shape

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = [
    "LEGEND",
    "SceneFrame",
    "ViewOptions",
    "builtin_manoeuvre",
    "default_view",
    "scene_frame",
    "view_scenario",
]

#: item -> (colour 0xRRGGBB, meaning). Triads use red, green, blue for x, y, z.
LEGEND: dict[str, tuple[int, str]] = {
    "point": (0xFF00FF, "the world point p_i_w"),
    "camera_velocity": (0xFF8C00, "v_C: velocity of C's origin, W axes, drawn at C"),
    "camera_angular_velocity": (0x9B30FF, "omega_C: angular velocity of C, W axes, drawn at C"),
    "point_velocity": (0x00E5FF, "velocity of the point relative to C, W axes, at the point"),
    "frustum": (0xFFD700, "the camera's field of view"),
}

TRIAD_LENGTHS = {"world": 1.0, "body": 0.35, "stabilizer": 0.25, "camera": 0.2}


@dataclass(frozen=True)
class ViewOptions:
    """Scales and sizes of the drawing.

    Attributes:
        velocity_scale: drawn length per m/s of v_C [m / (m/s)].
        angular_scale: drawn length per rad/s of omega_C [m / (rad/s)].
        point_velocity_scale: drawn length per m/s of the point's relative velocity.
        point_radius: radius of the point's sphere [m].
        frustum_depth: depth of the drawn frustum [m]; None: the point's depth, within [0.5, 5].
        show_point: draw the point (and its velocity).
    """

    velocity_scale: float = 0.25
    angular_scale: float = 0.5
    point_velocity_scale: float = 0.25
    point_radius: float = 0.06
    frustum_depth: float | None = None
    show_point: bool = True


@dataclass(frozen=True, eq=False)
class SceneFrame:
    """Everything that moves, for one state.

    Attributes:
        q: (nq,) the rig's configuration (for its visual geometry).
        transforms: node name -> (4, 4) pose in W of the triads ("body", "stabilizer",
            "camera") and of the frustum ("optical").
        arrows: name -> :class:`~gimbalpin.viz.geometry.ArrowShape`.
        point: (3,) the point in W [m], or None.
        point_depth: the point's depth along the optical axis [m] (z in O).
    """

    q: np.ndarray
    transforms: dict[str, np.ndarray]
    arrows: dict[str, ArrowShape]
    point: np.ndarray | None
    point_depth: float = field(default=math.nan)


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def scene_frame(rig: Rig, state: State, p_i_w: Any = None, v_i_w: Any = None,
                options: ViewOptions | None = None) -> SceneFrame:
    """The drawing of one state (module docstring for what each item means).

    Args:
        rig: the rig.
        state: the state.
        p_i_w: (3,) the world point [m], or None.
        v_i_w: (3,) its velocity in W [m/s], or None (static).
        options: scales.

    Returns:
        A :class:`SceneFrame`.
    """
    opt = ViewOptions() if options is None else options
    m = camera_motion(rig, state)
    cam = m.camera
    transforms = {
        "body": _pose(m.body.R_wf, m.body.p_f_w),
        "stabilizer": _pose(m.stabilizer.R_wf, m.stabilizer.p_f_w),
        "camera": _pose(cam.R_wf, cam.p_f_w),
        "optical": _pose(m.optical.R_wf, m.optical.p_f_w),
    }
    arrows = {
        "camera_velocity": arrow_shape(cam.p_f_w, cam.v_f_w, opt.velocity_scale),
        "camera_angular_velocity": arrow_shape(cam.p_f_w, cam.omega_f_w, opt.angular_scale),
    }
    point = None
    depth = math.nan
    if p_i_w is not None and opt.show_point:
        point = np.asarray(p_i_w, dtype=float)
        pdot_c = point_velocity(m, point, v_i_w)
        arrows["point_velocity"] = arrow_shape(point, cam.R_wf @ pdot_c,
                                               opt.point_velocity_scale)
        depth = float(m.optical.R_wf[:, 2] @ (point - m.optical.p_f_w))
    return SceneFrame(q=m.q, transforms=transforms, arrows=arrows, point=point,
                      point_depth=depth)


def default_view(state: State, p_i_w: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Where the viewer camera looks from and at: (target, eye), both in W [m].

    The target is midway between the body and the point (the body alone without a point); the
    eye is behind the body and to its left, 35 deg above the horizon, far enough to see both
    (at least 2 m, 1.15 x their distance).
    """
    body = np.asarray(state.p_b_w, dtype=float)
    target = body.copy() if p_i_w is None else 0.5 * (body + np.asarray(p_i_w, dtype=float))
    spread = 0.0 if p_i_w is None else float(np.linalg.norm(np.asarray(p_i_w) - body))
    dist = max(2.0, 1.15 * spread)
    heading = math.atan2(state.R_wb[1, 0], state.R_wb[0, 0]) + 0.6
    elev = math.radians(35.0)
    back = np.array([-math.cos(heading) * math.cos(elev), -math.sin(heading) * math.cos(elev),
                     math.sin(elev)])
    return target, target + dist * back


def view_scenario() -> Scenario:
    """A scenario framed for viewing: a quadrotor 2.5 m up, banked and turning.

    Its camera is tilted 35 deg down at a ground mark about 3.5 m ahead on the left.
    """
    state = State.from_rpy(
        position=[0.0, 0.0, 2.5],
        rpy=np.radians([8.0, -4.0, 40.0]),
        linear_velocity=[1.2, 1.0, 0.1],
        angular_velocity=[0.1, -0.05, 0.3],
        gimbal_yaw=math.radians(20.0),
        gimbal_pitch=math.radians(35.0),
        gimbal_yaw_rate=0.3,
        gimbal_pitch_rate=-0.1,
    )
    return Scenario(state, np.array([1.8, 3.0, 0.0]), np.zeros(3))


def builtin_manoeuvre(duration: float = 6.0, fps: float = 25.0) -> list[tuple[float, State]]:
    """A short manoeuvre: roll and pitch oscillations during a yaw turn while the gimbal sweeps.

    The body climbs and drifts slowly; every rate is the exact time derivative of the motion
    (body rates from the Euler-angle rates through ``pin.rpy.computeRpyJacobian``), so the
    arrows are the motion's true velocities.

    Args:
        duration: length [s].
        fps: samples per second.

    The gimbal sweeps within +-34 deg of yaw and 14..55 deg of pitch, inside common limits.

    Returns:
        [(t [s], State)] at t = k / fps.
    """
    out = []
    n = max(2, int(round(duration * fps)) + 1)
    for k in range(n):
        t = k / fps
        w1, w2, w3, w4 = 2 * math.pi / 3.0, 2 * math.pi / 2.0, 2 * math.pi / 6.0, 2 * math.pi / 4.0
        rpy = np.array([0.25 * math.sin(w1 * t), 0.15 * math.sin(w2 * t), 0.7 + 0.4 * t])
        rpy_dot = np.array([0.25 * w1 * math.cos(w1 * t), 0.15 * w2 * math.cos(w2 * t), 0.4])
        pos = np.array([0.3 * t, 0.2 * t, 2.5 + 0.1 * math.sin(w3 * t)])
        vel = np.array([0.3, 0.2, 0.1 * w3 * math.cos(w3 * t)])
        state = State(
            p_b_w=pos, R_wb=pin.rpy.rpyToMatrix(*rpy), v_b_w=vel,
            omega_b_b=body_rates_from_rpy_rates(rpy, rpy_dot),
            gimbal_yaw=0.6 * math.sin(w3 * t), gimbal_pitch=0.6 + 0.35 * math.sin(w4 * t),
            gimbal_yaw_rate=0.6 * w3 * math.cos(w3 * t),
            gimbal_pitch_rate=0.35 * w4 * math.cos(w4 * t),
        )
        out.append((t, state))
    return out
