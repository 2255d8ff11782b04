"""A tracked flight in meshcat: the replayed path, the rig and its camera frustum, the target.

The frames are the viewer's own (:func:`gimbalpin.viz.scene.scene_frame`, one state of the
chosen strategy's simulated gimbal per frame), played by :meth:`RigView.animate` in real time;
the flight's path (white) and the target's (magenta, when it moves) are drawn as lines, and the
whole is written as one self-contained HTML file (:meth:`RigView.write_html`). The frustum
reaches the target (its median depth); the view frames the first frame's rig, frustum, target
and arrows and the whole path, with the legend (:meth:`RigView.default_view`).
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .meshcat_layer import ROOT, RigView, new_visualizer
from .scene import ViewOptions, scene_frame

if TYPE_CHECKING:
    from ..flight.track import TrackResult
    from ..motion.engine import Rig

__all__ = ["MAX_FRAMES", "track_frames", "write_track_html"]

#: At most this many animation frames (samples are taken evenly in time beyond it).
MAX_FRAMES = 400
_PATH_COLOR = 0xFFFFFF
_TARGET_PATH_COLOR = 0xFF88FF


def _samples(n: int, max_frames: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, n - 1, min(n, max_frames))).astype(int))


def track_frames(rig: Rig, result: TrackResult, strategy: str = "feedforward",
                 max_frames: int = MAX_FRAMES, options: ViewOptions | None = None) -> list:
    """[(t [s], SceneFrame)] of the strategy's simulated gimbal at evenly spaced samples."""
    sim = getattr(result, strategy)
    out = []
    states = result.series.states
    for j in _samples(len(result.series.t), max_frames):
        st = states[int(j)].replace(
            gimbal_yaw=float(sim.gimbal_yaw[j]), gimbal_pitch=float(sim.gimbal_pitch[j]),
            gimbal_yaw_rate=float(sim.gimbal_yaw_rate[j]),
            gimbal_pitch_rate=float(sim.gimbal_pitch_rate[j]))
        out.append((float(result.series.t[j]),
                    scene_frame(rig, st, result.target_w[j], result.target_velocity_w, options)))
    return out


def write_track_html(rig: Rig, result: TrackResult, path: str | os.PathLike[str],
                     strategy: str = "feedforward", max_frames: int = MAX_FRAMES) -> Path:
    """Write the animation of a tracked flight as one self-contained HTML file (atomically).

    Args:
        rig: the rig that was tracked (its visual geometry and camera).
        result: :func:`gimbalpin.flight.track.track_flight`'s result.
        path: the HTML file.
        strategy: ``"feedforward"`` or ``"angles_only"``: whose gimbal is drawn.
        max_frames: at most this many frames.
    """
    import meshcat.geometry as g

    options = ViewOptions(point_radius=0.12, show_point=True)
    frames = track_frames(rig, result, strategy, max_frames, options)
    depths = [f.point_depth for _, f in frames if np.isfinite(f.point_depth) and f.point_depth > 0]
    depth = max(0.5, float(np.median(depths))) if depths else 1.5  # reaching the target
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints a URL
        vis = new_visualizer(None)
    view = RigView(vis, rig, options=options, frustum_depth=depth)
    lines = {"path": (result.series.states.p_b_w, _PATH_COLOR)}
    if np.any(result.target_velocity_w):
        lines["target_path"] = (result.target_w, _TARGET_PATH_COLOR)
    for name, (pts, color) in lines.items():
        vis[ROOT]["track"][name].set_object(g.Line(
            g.PointsGeometry(np.ascontiguousarray(pts.T, dtype=np.float32)),
            g.LineBasicMaterial(color=color)))
    span = frames[-1][0] - frames[0][0]
    fps = (len(frames) - 1) / span if span > 0 else 25.0
    view.animate(frames, fps)
    view.show(frames[0][1])  # where the animation starts
    view.default_view(frames[0][1], extra=np.vstack([result.series.states.p_b_w,
                                                     result.target_w]))
    return view.write_html(path)
