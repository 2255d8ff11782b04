"""The thin meshcat layer: send what :mod:`gimbalpin.viz.scene` computed, under ``gimbalpin/``.

Two ways to a viewer:

* a live meshcat server (:mod:`gimbalpin.viz.server`, loopback only), and
* no server at all: :class:`RecordingWindow` keeps the scene the way meshcat's own server does
  (its ``ZMQWebSocketBridge`` logic, run in-process on a stand-in object) and writes the
  self-contained HTML (:meth:`RigView.static_html`), with the viewer's JavaScript inlined.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import RigError
from ..model.urdf_io import resolve_meshes_for_drawing
from ..optional import require
from .geometry import ArrowShape, frustum_segments, viewer_camera_position
from .meshes import MeshProbe
from .scene import LEGEND, TRIAD_LENGTHS, SceneFrame, ViewOptions

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["RecordingWindow", "RigView", "new_visualizer"]

ROOT = "gimbalpin"
_TINY = 1e-6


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
        frustum_depth: depth of the frustum [m].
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

    def set_view(self, target: Any, eye: Any) -> None:
        """Look from ``eye`` at ``target`` (both in W [m]; see ``viewer_camera_position``)."""
        shift = np.eye(4)
        shift[:3, 3] = -np.asarray(target, dtype=float)
        self.root.set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis["/Axes"].set_property("visible", False)  # gimbalpin draws W's triad itself
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", viewer_camera_position(target, eye))

    def static_html(self) -> str:
        """The self-contained HTML of the scene (the viewer's JavaScript inlined)."""
        return self.vis.static_html()

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` atomically (a one-file transaction)."""
        from ..output_files import OutputFiles

        with OutputFiles() as out:
            out.write_text(path, self.static_html(), "the HTML view")
        return Path(path)
