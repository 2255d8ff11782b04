"""The thin meshcat layer: send what :mod:`gimbalpin.viz.scene` computed, under ``gimbalpin/``.

Two ways to a viewer:

* a live meshcat server (:mod:`gimbalpin.viz.server`, loopback only), and
* no server at all: :class:`RecordingWindow` keeps the scene the way meshcat's own server does
  (its ``ZMQWebSocketBridge`` logic, run in-process on a stand-in object) and writes the
  self-contained HTML (:meth:`RigView.static_html`), with the viewer's JavaScript inlined.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import RigError
from ..model.urdf_io import resolve_meshes_for_drawing
from ..optional import require
from .geometry import (
    VIEWER_FAR,
    VIEWER_FOV_DEG,
    ArrowShape,
    frustum_segments,
    legend_rows,
    viewer_camera_position,
)
from .meshes import MeshProbe
from .scene import (
    LEGEND,
    LEGEND_LINES,
    TRIAD_LENGTHS,
    SceneFrame,
    ViewOptions,
    default_view,
    view_points,
)

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["RecordingWindow", "RigView", "new_visualizer"]

ROOT = "gimbalpin"
_TINY = 1e-6
#: The legend's rows per view height, and the characters of its longest line.
_LEGEND_ROWS_PER_VIEW = 24
_LEGEND_CHARS = max(len(text) for _, _, text in LEGEND_LINES)
#: three.js material settings of the legend: one-sided (its back would show the words
#: mirrored), drawn over the scene (no depth test) and hiding nothing behind it.
_OVERLAY = {"side": 0, "depthTest": False, "depthWrite": False}
#: The point's least drawn radius in the default view [px of a 600 px high window].
_POINT_MIN_PX = 4.0


def _meshcat() -> Any:
    meshcat = require("meshcat", "the viewer (gimbalpin view)")
    require("meshcat.geometry", "the viewer (gimbalpin view)")
    return meshcat


class _Socket:
    def __init__(self) -> None:
        self.reply: bytes = b""

    def send(self, data: bytes) -> None:
        self.reply = data


class _Bridge:
    """Stand-in for meshcat's ZMQWebSocketBridge: its scene tree, no sockets."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.zmq_socket = _Socket()

    def forward_to_websockets(self, frames: Any) -> None:  # no browser is connected
        pass


class RecordingWindow:
    """A meshcat ``ViewerWindow`` that records the scene in-process (no server, no port)."""

    def __init__(self) -> None:
        _meshcat()
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

        self._handle = ZMQWebSocketBridge.handle_zmq
        self._bridge = _Bridge()
        self.web_url = ""
        self.zmq_url = ""

    def send(self, command: Any) -> None:
        """Record one meshcat command, exactly as the server would."""
        import umsgpack

        data = command.lower()
        self._handle(self._bridge, [data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                                    umsgpack.packb(data)])

    def get_scene(self) -> str:
        """The self-contained HTML of the recorded scene."""
        self._handle(self._bridge, [b"get_scene"])
        return self._bridge.zmq_socket.reply.decode("utf-8")

    def get_image(self) -> Any:  # pragma: no cover - needs a browser
        """A recorded scene has no browser: use a live server for images."""
        raise RigError("a recorded scene has no browser to capture; use a live server")


def new_visualizer(zmq_url: str | None = None) -> Any:
    """A ``meshcat.Visualizer``: on a running server at ``zmq_url``, else a recording one."""
    meshcat = _meshcat()
    if zmq_url is None:
        return meshcat.Visualizer(window=RecordingWindow())
    return meshcat.Visualizer(zmq_url=zmq_url)


def _color_material(g: Any, color: int, opacity: float = 1.0) -> Any:
    return g.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


class RigView:
    """A rig drawn in a meshcat visualizer, with triads, point, arrows and frustum.

    Args:
        vis: a ``meshcat.Visualizer`` (:func:`new_visualizer`).
        rig: the rig; its visual geometry comes from its URDF (missing meshes become
            placeholder boxes, with a warning).
        options: scales (:class:`~gimbalpin.viz.scene.ViewOptions`).
        frustum_depth: depth of the frustum [m] (the CLI: the point's,
            :func:`gimbalpin.viz.scene.frustum_depth`).
    """

    def __init__(self, vis: Any, rig: Rig, options: ViewOptions | None = None,
                 frustum_depth: float = 1.5) -> None:
        meshcat = _meshcat()
        g = meshcat.geometry
        self.vis = vis
        self.rig = rig
        self.options = ViewOptions() if options is None else options
        self.root = vis[ROOT]
        self._load_visual_model()
        for name, length in TRIAD_LENGTHS.items():
            self.root["frames"][name].set_object(g.triad(length))
        self.root["point"].set_object(g.Sphere(self.options.point_radius),
                                      g.MeshBasicMaterial(color=LEGEND["point"][0]))
        for name in ("camera_velocity", "camera_angular_velocity", "point_velocity"):
            node = self.root["arrows"][name]
            mat = _color_material(g, LEGEND[name][0])
            node["shaft"].set_object(g.Cylinder(1.0, radius=0.012), mat)
            node["head"].set_object(g.Cylinder(1.0, radiusTop=0.0, radiusBottom=0.03), mat)
        self.frustum_depth = float(frustum_depth)
        segs = frustum_segments(rig.settings.camera, frustum_depth)
        pts = segs.reshape(-1, 3).T.astype(np.float32)
        self.root["frustum"].set_object(g.LineSegments(
            g.PointsGeometry(pts), g.LineBasicMaterial(color=LEGEND["frustum"][0])))

    def _load_visual_model(self) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        rig = self.rig
        if rig.urdf_text is None:  # pragma: no cover - every loader keeps the text
            raise RigError("this rig was not loaded from a URDF; nothing to draw")
        urdf_dir = rig.urdf_path.parent if rig.urdf_path is not None else None
        probe = MeshProbe()  # a file that exists but is no mesh: a placeholder, not an error
        xml, _ = resolve_meshes_for_drawing(  # a rig loaded from a file warned of missing ones
            rig.urdf_text, urdf_dir, rig.source, rig.settings.package_dirs, loadable=probe,
            warn_not_found=rig.urdf_path is None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            visual = pin.buildGeomFromUrdfString(rig.model, xml, pin.GeometryType.VISUAL,
                                                 mesh_loader=probe.loader)
        self.visual_model = visual
        self.visual_data = visual.createData()
        self._pin_viz = MeshcatVisualizer(rig.model, pin.GeometryModel(), visual)
        self._pin_viz.initViewer(viewer=self.vis)
        self._pin_viz.loadViewerModel(rootNodeName=f"{ROOT}/rig")
        self._geom_paths = [
            self._pin_viz.getViewerNodeName(gobj, pin.GeometryType.VISUAL)
            for gobj in visual.geometryObjects
        ]

    # ------------------------------------------------------------------ poses of one frame
    def _geometry_poses(self, q: np.ndarray) -> list[np.ndarray]:
        """Poses of the visual geometry, as Pinocchio's MeshcatVisualizer.display computes them."""
        from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

        data = self.rig.model.createData()
        pin.forwardKinematics(self.rig.model, data, q)
        pin.updateGeometryPlacements(self.rig.model, data, self.visual_model, self.visual_data)
        return [applyScalingOnHomegeneousTransform(oMg.homogeneous, gobj.meshScale)
                for gobj, oMg in zip(self.visual_model.geometryObjects, self.visual_data.oMg,
                                     strict=True)]

    @staticmethod
    def _arrow_parts(a: ArrowShape) -> tuple[np.ndarray, tuple[list, list], tuple[list, list]]:
        T = np.eye(4)
        T[:3, :3] = a.rotation
        T[:3, 3] = a.start
        shaft = max(a.shaft_length, _TINY)
        head = max(a.head_length, _TINY)
        return (T, ([0.0, shaft / 2, 0.0], [1.0, shaft, 1.0]),
                ([0.0, a.shaft_length + head / 2, 0.0], [1.0, head, 1.0]))

    @staticmethod
    def _ts(position: list, scale: list) -> np.ndarray:
        T = np.diag([scale[0], scale[1], scale[2], 1.0])
        T[:3, 3] = position
        return T

    def show(self, frame: SceneFrame) -> None:
        """Draw one state."""
        for path, T in zip(self._geom_paths, self._geometry_poses(frame.q), strict=True):
            self.vis[path].set_transform(T)
        for name in ("body", "stabilizer", "camera"):
            self.root["frames"][name].set_transform(frame.transforms[name])
        self.root["frustum"].set_transform(frame.transforms["optical"])
        self._show_point(frame)
        for name in ("camera_velocity", "camera_angular_velocity", "point_velocity"):
            node = self.root["arrows"][name]
            if name not in frame.arrows:
                node.set_property("visible", False)
                continue
            node.set_property("visible", True)
            T, shaft, head = self._arrow_parts(frame.arrows[name])
            node.set_transform(T)
            node["shaft"].set_transform(self._ts(*shaft))
            node["head"].set_transform(self._ts(*head))

    def _show_point(self, frame: SceneFrame) -> None:
        node = self.root["point"]
        if frame.point is None:
            node.set_property("visible", False)
            return
        node.set_property("visible", True)
        T = np.eye(4)
        T[:3, 3] = frame.point
        node.set_transform(T)

    def animate(self, frames: list[tuple[float, SceneFrame]], fps: float,
                repetitions: int = 1000) -> None:
        """Play a sequence of states as a meshcat animation (arrows follow)."""
        meshcat = _meshcat()
        from meshcat.animation import Animation

        self.show(frames[0][1])
        anim = Animation(default_framerate=fps)
        for k, (_, frame) in enumerate(frames):
            with anim.at_frame(self.vis, k) as f:
                for path, T in zip(self._geom_paths, self._geometry_poses(frame.q), strict=True):
                    f[path].set_transform(T)
                for name in ("body", "stabilizer", "camera"):
                    f[ROOT]["frames"][name].set_transform(frame.transforms[name])
                f[ROOT]["frustum"].set_transform(frame.transforms["optical"])
                if frame.point is not None:
                    T = np.eye(4)
                    T[:3, 3] = frame.point
                    f[ROOT]["point"].set_transform(T)
                for name, a in frame.arrows.items():
                    T, shaft, head = self._arrow_parts(a)
                    node = f[ROOT]["arrows"][name]
                    node.set_transform(T)
                    node["shaft"].set_property("position", "vector3", shaft[0])
                    node["shaft"].set_property("scale", "vector3", shaft[1])
                    node["head"].set_property("position", "vector3", head[0])
                    node["head"].set_property("scale", "vector3", head[1])
        del meshcat
        self.vis.set_animation(anim, play=True, repetitions=repetitions)

    def rig_points(self, q: np.ndarray) -> np.ndarray:
        """(8 M, 3) corners in W [m] of each visual geometry's bounding box, at q (nq,)."""
        data = self.rig.model.createData()
        pin.forwardKinematics(self.rig.model, data, q)
        pin.updateGeometryPlacements(self.rig.model, data, self.visual_model, self.visual_data)
        signs = np.array([[(k >> i) & 1 for i in range(3)] for k in range(8)], dtype=float)
        out = []
        for gobj, oMg in zip(self.visual_model.geometryObjects, self.visual_data.oMg,
                             strict=True):
            try:
                gobj.geometry.computeLocalAABB()
                lo, hi = gobj.geometry.aabb_local.min_, gobj.geometry.aabb_local.max_
            except (AttributeError, RuntimeError):  # pragma: no cover - a shape without a box
                lo = hi = np.zeros(3)
            corners = lo + signs * (np.asarray(hi) - np.asarray(lo))
            out.append(corners @ oMg.rotation.T + oMg.translation)
        return np.vstack(out) if out else np.zeros((0, 3))

    def default_view(self, frame: SceneFrame, extra: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Look at the rig, the frustum, the point and the arrows, with the legend.

        Also frames ``extra`` (K, 3) points in W [m] (a flight's path). Returns (target, eye)
        in W [m] (:func:`gimbalpin.viz.scene.default_view`); the far plane reaches past
        every framed point.
        """
        rig_pts = self.rig_points(frame.q)
        target, eye = default_view(frame, self.rig.settings.camera, self.frustum_depth,
                                   rig_pts, extra)
        self.set_view(target, eye, far=self._far(frame, rig_pts, eye, extra))
        if frame.point is not None:  # at least a few pixels wide, however far it is
            g = _meshcat().geometry
            dist = float(np.linalg.norm(frame.point - eye))
            px = 2 * dist * math.tan(math.radians(VIEWER_FOV_DEG) / 2) / 600.0  # [m] per px
            radius = max(self.options.point_radius, _POINT_MIN_PX * px)
            self.root["point"].set_object(g.Sphere(radius),
                                          g.MeshBasicMaterial(color=LEGEND["point"][0]))
        return target, eye

    def _far(self, frame: SceneFrame, rig_pts: np.ndarray, eye: np.ndarray, extra: Any) -> float:
        pts = view_points(frame, self.rig.settings.camera, self.frustum_depth, rig_pts)
        if extra is not None:
            pts = np.vstack([pts, np.asarray(extra, dtype=float).reshape(-1, 3)])
        return 1.5 * float(np.max(np.linalg.norm(pts - eye, axis=1)))

    def set_view(self, target: Any, eye: Any, far: float | None = None) -> None:
        """Look from ``eye`` at ``target``, with the legend in the view's top-left corner.

        Both in W [m] (see ``viewer_camera_position``). ``far``: the viewer camera's far plane
        [m], where more than meshcat's 100 m is needed.
        """
        shift = np.eye(4)
        shift[:3, 3] = -np.asarray(target, dtype=float)
        self.root.set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis["/Axes"].set_property("visible", False)  # gimbalpin draws W's triad itself
        if far is not None and far > VIEWER_FAR:
            g = _meshcat().geometry
            self.vis["/Cameras/default/rotated"].set_object(
                g.PerspectiveCamera(fov=VIEWER_FOV_DEG, aspect=1.0, near=0.01, far=far))
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", viewer_camera_position(target, eye))
        self.legend(target, eye)

    def legend(self, target: Any, eye: Any) -> None:
        """Draw the legend (:data:`gimbalpin.viz.scene.LEGEND_LINES`) facing ``eye``.

        Under ``gimbalpin/legend/<item>`` (each line can be hidden in meshcat's controls): a
        swatch of the item's colour and its words, in the view's top-left corner, 0.3 m in
        front of the eye (or nearer, where the target is nearer), rows of a 24th of the view's
        height (meshcat has no legend of its own: these are objects of the scene).
        """
        g = _meshcat().geometry
        dist = float(np.linalg.norm(np.asarray(target, float) - np.asarray(eye, float)))
        poses, row = legend_rows(target, eye, len(LEGEND_LINES), min(0.3, 0.5 * dist),
                                 _LEGEND_ROWS_PER_VIEW)
        # the text's width, for letters 0.7 row high: monospace, 0.6 em a character
        side = 0.7 * row * 0.6 * _LEGEND_CHARS
        for (item, colour, text), T in zip(LEGEND_LINES, poses, strict=True):
            node = self.root["legend"][item]
            node.set_transform(T)
            colours = (0xFF0000, 0x00FF00, 0x0000FF) if colour is None else (colour,)
            for k, c in enumerate(colours):
                sw = node["swatch"][str(k)]
                sw.set_object(g.Box([0.7 * row / len(colours), 0.6 * row, 1e-4]),
                              g.MeshBasicMaterial(color=c, **_OVERLAY))
                sw.set_transform(self._ts([(0.15 + 0.7 * (k + 0.5) / len(colours)) * row,
                                           0.0, 0.0], [1.0, 1.0, 1.0]))
            label = node["label"]
            label.set_object(g.Box([side, side, 1e-4]), g.MeshBasicMaterial(
                map=g.GenericTexture({"type": "_text", "text": text.ljust(_LEGEND_CHARS),
                                      "font_size": 48, "font_face": "monospace"}),
                transparent=True, **_OVERLAY))
            # the canvas writes on its middle line: the letters' middle is 0.35 em above it
            label.set_transform(self._ts([1.2 * row + side / 2, -0.25 * row, 0.0],
                                         [1.0, 1.0, 1.0]))

    def static_html(self) -> str:
        """The self-contained HTML of the scene (the viewer's JavaScript inlined)."""
        return self.vis.static_html()

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` atomically (a one-file transaction)."""
        from ..output_files import OutputFiles

        with OutputFiles() as out:
            out.write_text(path, self.static_html(), "the HTML view")
        return Path(path)
