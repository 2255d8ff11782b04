"""Pure geometry of what the viewer draws: arrows, triads, the camera frustum, the viewer camera.

No meshcat here: every function takes and returns numpy arrays (frames and units as in the
README), so that what is drawn is tested on its own; :mod:`gimbalpin.viz.meshcat_layer` only
sends it.

meshcat (three.js) conventions used: a cylinder lies along its local +Y axis, centred on its
origin; the viewer camera is a 75 deg (vertical field of view) perspective camera whose orbit
controls look at the viewer's origin, z up (by default from (3, 0, 1)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..motion.optics import DEFAULT_INTRINSICS as _DEFAULT

__all__ = [
    "DEFAULT_INTRINSICS",
    "VIEWER_FOV_DEG",
    "ArrowShape",
    "arrow_shape",
    "frustum_corners",
    "frustum_segments",
    "project_to_viewer",
    "rotation_y_to",
    "viewer_camera_position",
]

#: Intrinsics used for the frustum when a rig config gives none (those of
#: :data:`gimbalpin.optics.DEFAULT_INTRINSICS`, as a mapping).
DEFAULT_INTRINSICS = _DEFAULT.as_dict()

#: Vertical field of view of meshcat's default viewer camera [deg].
VIEWER_FOV_DEG = 75.0


def rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose +Y column is the unit vector of ``direction`` (3,).

    The other two columns complete a right-handed orthonormal basis (chosen continuously away
    from the world z axis). A zero direction gives the identity.
    """
    d = np.asarray(direction, dtype=float)
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return np.eye(3)
    y = d / n
    helper = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


@dataclass(frozen=True)
class ArrowShape:
    """An arrow from ``start`` along ``vector`` (both in W), as the viewer draws it.

    Attributes:
        start: (3,) tail [m].
        rotation: (3, 3) rotation taking the arrow's local +Y onto its direction.
        length: total drawn length [m] (scale x |vector|).
        shaft_length: length of the shaft [m]; the head is the rest.
        head_length: length of the conical head [m].
    """

    start: np.ndarray
    rotation: np.ndarray
    length: float
    shaft_length: float
    head_length: float

    @property
    def tip(self) -> np.ndarray:
        """(3,) the arrow's tip in W [m]."""
        return self.start + self.rotation[:, 1] * self.length


def arrow_shape(start: Any, vector: Any, scale: float, max_head: float = 0.12) -> ArrowShape:
    """The drawn arrow for a vector quantity.

    Args:
        start: (3,) tail in W [m].
        vector: (3,) the quantity, in W axes (a velocity [m/s] or angular velocity [rad/s]).
        scale: drawn length per unit of the quantity [m per (m/s) or m per (rad/s)].
        max_head: longest head [m]; the head is at most a quarter of the arrow.

    Returns:
        An :class:`ArrowShape`; a zero vector gives a zero-length arrow.
    """
    v = np.asarray(vector, dtype=float)
    length = scale * float(np.linalg.norm(v))
    head = min(0.25 * length, max_head)
    return ArrowShape(start=np.asarray(start, dtype=float), rotation=rotation_y_to(v),
                      length=length, shaft_length=length - head, head_length=head)


def _intrinsics(intrinsics: Mapping[str, Any] | None) -> Mapping[str, Any]:
    k = DEFAULT_INTRINSICS if intrinsics is None else intrinsics
    missing = {"fx", "fy", "cx", "cy", "width", "height"} - set(k)
    if missing:
        raise InvalidInputError("camera", "intrinsics fx, fy, cx, cy, width, height",
                                f"missing {sorted(missing)}")
    return k


def frustum_corners(intrinsics: Mapping[str, Any] | None, depth: float) -> np.ndarray:
    """Corners of the image rectangle at ``depth``, in the optical frame O [m], shape (4, 3).

    The corners of pixels (0, 0), (width, 0), (width, height), (0, height) back-projected with the
    pinhole model: (u - cx) d / fx, (v - cy) d / fy, d (O: z forward, x right, y down).
    """
    k = _intrinsics(intrinsics)
    if not depth > 0:
        raise InvalidInputError("depth", "a positive distance [m]", repr(depth))
    w, h = float(k["width"]), float(k["height"])
    uv = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
    x = (uv[:, 0] - float(k["cx"])) * depth / float(k["fx"])
    y = (uv[:, 1] - float(k["cy"])) * depth / float(k["fy"])
    return np.column_stack([x, y, np.full(4, float(depth))])


def frustum_segments(intrinsics: Mapping[str, Any] | None, depth: float) -> np.ndarray:
    """Line segments of the frustum in O [m], shape (8, 2, 3): 4 edges from the centre, 4 sides."""
    c = frustum_corners(intrinsics, depth)
    apex = np.zeros(3)
    segs = [(apex, c[i]) for i in range(4)] + [(c[i], c[(i + 1) % 4]) for i in range(4)]
    return np.array(segs)


def viewer_camera_position(target: Any, eye: Any) -> list[float]:
    """The ``position`` property of meshcat's camera object that puts it at ``eye``.

    meshcat's OrbitControls look at the viewer's origin, so gimbalpin shifts its scene by
    ``-target`` (the node ``gimbalpin`` and the grid) and places the camera at ``eye - target``.
    The camera object lives in the node ``/Cameras/default/rotated``, turned +90 deg about x
    (y up), so a world offset (x, y, z) is the local position (x, z, -y).

    Args:
        target: (3,) the point looked at, in W [m].
        eye: (3,) the viewer camera's position, in W [m].
    """
    d = np.asarray(eye, dtype=float) - np.asarray(target, dtype=float)
    if float(np.linalg.norm(d)) < 1e-9:
        raise InvalidInputError("eye", "a point away from the target", repr(eye))
    return [float(d[0]), float(d[2]), float(-d[1])]


def project_to_viewer(points: Any, target: Any, eye: Any, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (u right, v down) of world points in meshcat's viewer camera.

    The camera as :func:`viewer_camera_position` sets it: at ``eye``, looking at ``target``, the
    world z axis up, a vertical field of view of :data:`VIEWER_FOV_DEG`.

    Args:
        points: (N, 3) or (3,) points in W [m].
        target: (3,) the point looked at [m].
        eye: (3,) the camera position [m].
        width: canvas width [px].
        height: canvas height [px].

    Returns:
        (N, 2) or (2,) pixel coordinates; NaN for points behind the viewer camera.
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    eye = np.asarray(eye, dtype=float)
    target = np.asarray(target, dtype=float)
    z = (eye - target) / np.linalg.norm(eye - target)  # three.js: the camera looks along -z
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rel = P - eye
    pc = np.column_stack([rel @ x, rel @ y, rel @ z])
    depth = -pc[:, 2]
    tan = math.tan(math.radians(VIEWER_FOV_DEG) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc_x = pc[:, 0] / depth / (tan * width / height)
        ndc_y = pc[:, 1] / depth / tan
    uv = np.column_stack([(ndc_x + 1) / 2 * width, (1 - ndc_y) / 2 * height])
    uv[depth <= 0] = np.nan
    return uv[0] if np.ndim(points) == 1 else uv
