"""What the viewer shows for a state, as numbers: node transforms, arrows, the point.

Colours and scales (the legend; also in the README):

* triads W, B, S, C: x red, y green, z blue; lengths 1.0 (W), 0.35 (B), 0.25 (S), 0.2 (C) m;
* point (magenta): the world point p_i_w, a sphere of radius 0.06 m;
* camera velocity (orange): v_C, velocity of C's origin in W axes, at C, 0.25 m per m/s;
* camera angular velocity (purple): omega_C in W axes, at C, 0.5 m per rad/s;
* point velocity (cyan): the point's velocity relative to the camera, R_WC C_pdot_i (W axes),
  at the point, 0.25 m per m/s;
* frustum (yellow): the camera's field of view (config intrinsics, else
  :data:`~gimbalpin.viz.geometry.DEFAULT_INTRINSICS`), out to the point's depth
  (:func:`frustum_depth`).

The default view (:func:`default_view`) looks over the camera's shoulder, along its optical
axis (at most 80 deg from the horizon), from the nearest eye that frames the rig, the whole
frustum, the point and the arrows (:func:`gimbalpin.viz.geometry.frame_points`).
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
from .geometry import ArrowShape, arrow_shape, frame_points, frustum_corners, project_to_viewer

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = [
    "LEGEND",
    "SceneFrame",
    "ViewOptions",
    "builtin_manoeuvre",
    "default_view",
    "frustum_depth",
    "frustum_points",
    "scene_frame",
    "view_points",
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

#: The legend's lines: (item, its colour, the words). Triads: x red, y green, z blue.
LEGEND_LINES: tuple[tuple[str, int | None, str], ...] = (
    ("triads", None, "triads W B S C: x red y green z blue"),
    ("point", LEGEND["point"][0], "point p_i (magenta)"),
    ("camera_velocity", LEGEND["camera_velocity"][0], "v_C camera velocity (orange)"),
    ("camera_angular_velocity", LEGEND["camera_angular_velocity"][0],
     "omega_C camera rotation (purple)"),
    ("point_velocity", LEGEND["point_velocity"][0], "point velocity rel. to C (cyan)"),
    ("frustum", LEGEND["frustum"][0], "frustum: field of view (yellow)"),
)

#: The frustum's depth without a point in front of the camera [m], and its least depth.
FRUSTUM_DEPTH_DEFAULT, FRUSTUM_DEPTH_MIN = 1.5, 0.5
#: The default view's line of sight is at most this far from the horizon [rad].
MAX_VIEW_ELEVATION = math.radians(80.0)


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


def frustum_depth(frame: SceneFrame) -> float:
    """The depth [m] the frustum is drawn to, so that it reaches the point.

    The point's depth along the optical axis (at least 0.5 m); 1.5 m without a point in front.
    """
    d = frame.point_depth
    if not (math.isfinite(d) and d > 0):
        return FRUSTUM_DEPTH_DEFAULT
    return max(FRUSTUM_DEPTH_MIN, float(d))


def frustum_points(frame: SceneFrame, intrinsics: Any, depth: float) -> np.ndarray:
    """(5, 3) the frustum's apex (O's origin) and its four far corners at ``depth``, in W [m]."""
    T = frame.transforms["optical"]
    corners = frustum_corners(intrinsics, depth) @ T[:3, :3].T + T[:3, 3]
    return np.vstack([T[:3, 3], corners])


def view_points(frame: SceneFrame, intrinsics: Any, depth: float,
                rig_points: Any = None) -> np.ndarray:
    """(K, 3) what the default view must show, in W [m].

    The frustum (:func:`frustum_points`), the triads' origins and tips (B, S, C), the point,
    the arrows' tips, and ``rig_points`` ((M, 3): the rig's visual geometry, e.g.
    :meth:`gimbalpin.viz.meshcat_layer.RigView.rig_points`).
    """
    pts = [frustum_points(frame, intrinsics, depth)]
    for name in ("body", "stabilizer", "camera"):
        T = frame.transforms[name]
        pts.append(T[:3, 3] + TRIAD_LENGTHS[name] * np.vstack([np.zeros(3), T[:3, :3].T]))
    if frame.point is not None:
        pts.append(frame.point[None, :])
    pts += [np.vstack([a.start, a.tip]) for a in frame.arrows.values()]
    if rig_points is not None:
        pts.append(np.asarray(rig_points, dtype=float).reshape(-1, 3))
    return np.vstack(pts)


def _direction(heading: float, elev: float) -> list[float]:
    """Unit view direction in W: ``heading`` from x towards y, ``elev`` below the horizon."""
    e = min(max(elev, -MAX_VIEW_ELEVATION), MAX_VIEW_ELEVATION)
    return [math.cos(e) * math.cos(heading), math.cos(e) * math.sin(heading), -math.sin(e)]


def default_view(frame: SceneFrame, intrinsics: Any, depth: float, rig_points: Any = None,
                 extra: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Where the viewer camera looks from and at: (target, eye), both in W [m].

    Over the camera's shoulder: along its optical axis (the line of sight kept within 80 deg
    of the horizon: the viewer's up is z), from the nearest eye that frames
    :func:`view_points` (and ``extra`` (K, 3) points, e.g. a flight's path) with a margin
    (:func:`gimbalpin.viz.geometry.frame_points`). Where the rig would hide the point (the
    point's image within the rig's image, for an 800 x 600 window), the line of sight turns
    by the smallest of 5, 10, ... 20 deg (up, down, left, right) that shows both, and of
    those the one that draws the rig largest.

    Args:
        frame: the state's drawing.
        intrinsics: the camera's intrinsics (a mapping, or None for the default).
        depth: the frustum's depth [m] (:func:`frustum_depth`).
        rig_points: (M, 3) the rig's visual geometry in W [m], or None (the triads then).
        extra: (K, 3) more points to frame, in W [m], or None.
    """
    axis = frame.transforms["optical"][:3, 2]
    heading = math.atan2(axis[1], axis[0]) if math.hypot(axis[0], axis[1]) > 1e-9 else \
        math.atan2(frame.transforms["body"][1, 0], frame.transforms["body"][0, 0])
    elev = math.asin(max(-1.0, min(1.0, -float(axis[2]))))  # down positive
    pts = view_points(frame, intrinsics, depth, rig_points)
    if extra is not None:
        pts = np.vstack([pts, np.asarray(extra, dtype=float).reshape(-1, 3)])
    rig = view_points(frame, intrinsics, depth)[5:17] if rig_points is None else \
        np.asarray(rig_points, dtype=float).reshape(-1, 3)  # [5:17]: the triads

    def clear(view: tuple[np.ndarray, np.ndarray]) -> float | None:
        """The rig's drawn size [px] if the point is clear of the rig's image, else None."""
        uv = project_to_viewer(np.vstack([rig, frame.point]), *view, 800, 600)
        lo, hi = np.nanmin(uv[:-1], axis=0), np.nanmax(uv[:-1], axis=0)
        return None if np.all((uv[-1] > lo - 8) & (uv[-1] < hi + 8)) else float(
            np.linalg.norm(hi - lo))

    best = frame_points(pts, _direction(heading, elev))
    if frame.point is None or clear(best) is not None:
        return best
    for step in np.radians([5.0, 10.0, 15.0, 20.0]):
        views = [frame_points(pts, _direction(heading + d_az, elev + d_el))
                 for d_az, d_el in ((0, step), (0, -step), (step, 0), (-step, 0))]
        sizes = [(size, k) for k, v in enumerate(views) if (size := clear(v)) is not None]
        if sizes:
            return views[max(sizes)[1]]
    return best


def view_scenario() -> Scenario:
    """A scenario framed for viewing: a quadrotor 2.5 m up, banked and turning.

    Its camera is tilted 35 deg down at a ground mark about 3.5 m ahead on the left.
    """
    return Scenario.from_dict({  # a state file's dictionary (README, "State files")
        "body": {"position": [0.0, 0.0, 2.5], "rpy": np.radians([8.0, -4.0, 40.0]).tolist(),
                 "linear_velocity": [1.2, 1.0, 0.1], "angular_velocity": [0.1, -0.05, 0.3]},
        "gimbal": {"yaw": math.radians(20.0), "pitch": math.radians(35.0), "yaw_rate": 0.3,
                   "pitch_rate": -0.1},
        "point": {"position": [1.8, 3.0, 0.0]},
    })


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
