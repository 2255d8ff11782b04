"""Rig builder and gimbal attach, with yourdfpy (an optional dependency: ``gimbalpin[urdf]``).

* :func:`build_rig` makes a whole rig (a quadrotor body, a stabilizer, a 2-axis gimbal, a
  camera) from :class:`GimbalParams` and returns its URDF text and config text.
* :func:`attach_gimbal` adds a stabilizer and gimbal to an existing UAV URDF at a named link,
  keeping everything else in it as it was, and returns the new URDF and its config.
* :func:`write_rig` writes a URDF and config pair atomically (no half-written file).

The gimbal chain added (names prefixed with ``GimbalParams.prefix``)::

    <at link> --stabilizer_{outer} (revolute, origin = stabilizer_offset)--> stabilizer_{outer}_link
      --stabilizer_{inner}--> stabilizer_link (S)
      --gimbal_yaw (axis z)--> gimbal_yaw_link --gimbal_pitch (axis y)--> camera_link (C)
      --camera_optical_joint (fixed, rpy -pi/2 0 -pi/2)--> camera_optical_frame (O)

With a camera mount offset or rotation, gimbal_pitch's child is ``gimbal_pitch_link`` and a fixed
joint ``camera_mount`` carries ``camera_link`` at that offset.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InputFileError, InvalidInputError, MissingNameError, RigError
from .config import dump_config
from .rig import RigSettings
from .urdf_io import atomic_write, parse_untrusted_xml, read_urdf_text

__all__ = ["GimbalParams", "attach_gimbal", "build_rig", "write_rig"]


def _yourdfpy() -> Any:
    try:
        import yourdfpy
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise RigError("the rig builder needs yourdfpy: pip install 'gimbalpin[urdf]'") from None
    return yourdfpy


def _vec(value: Sequence[float], name: str, n: int = 3) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InvalidInputError(name, f"{n} finite numbers", repr(value))
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class GimbalParams:
    """Parameters of a stabilizer + gimbal (+ body, for :func:`build_rig`).

    Attributes:
        stabilizer_offset: S's origin in the parent link (B_t_S) [m], (3,).
        stabilizer_order: ``"roll-pitch"`` (roll joint outermost, the note's) or ``"pitch-roll"``.
        camera_offset: C's origin in the gimbal pitch link [m], (3,).
        camera_rpy: C's orientation in the gimbal pitch link, roll-pitch-yaw [rad], (3,).
        yaw_limits: gimbal yaw limits (lower, upper) [rad].
        pitch_limits: gimbal pitch limits (lower, upper) [rad]; positive tilts the camera down.
        stabilizer_limits: limits of both stabilizer joints [rad].
        stabilizer_mass: mass of each stabilizer link [kg].
        gimbal_mass: mass of the yaw link [kg].
        camera_mass: mass of the camera [kg].
        camera_size: camera box (x, y, z) [m].
        body_mass: body mass [kg] (build only).
        body_size: hull box (x, y, z) [m] (build only).
        arm_span: distance from the centre to each rotor [m] (build only).
        rotor_radius: rotor disc radius [m] (build only).
        prefix: prefix of every added name (attach: to avoid clashes with the UAV's names).
    """

    stabilizer_offset: tuple[float, float, float] = (0.12, -0.03, -0.09)
    stabilizer_order: str = "roll-pitch"
    camera_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    camera_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_limits: tuple[float, float] = (-math.radians(165.0), math.radians(165.0))
    pitch_limits: tuple[float, float] = (-math.radians(30.0), math.radians(120.0))
    stabilizer_limits: tuple[float, float] = (-math.pi, math.pi)
    stabilizer_mass: float = 0.03
    gimbal_mass: float = 0.06
    camera_mass: float = 0.16
    camera_size: tuple[float, float, float] = (0.06, 0.07, 0.04)
    body_mass: float = 1.5
    body_size: tuple[float, float, float] = (0.2, 0.12, 0.07)
    arm_span: float = 0.23
    rotor_radius: float = 0.115
    prefix: str = ""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("stabilizer_offset", "camera_offset", "camera_rpy", "camera_size",
                     "body_size"):
            set_(self, name, _vec(getattr(self, name), name))
        for name in ("yaw_limits", "pitch_limits", "stabilizer_limits"):
            lo, hi = _vec(getattr(self, name), name, 2)
            if not lo < hi:
                raise InvalidInputError(name, "lower < upper [rad]", f"({lo}, {hi})")
            set_(self, name, (lo, hi))
        for name in ("stabilizer_mass", "gimbal_mass", "camera_mass", "body_mass", "arm_span",
                     "rotor_radius"):
            x = float(getattr(self, name))
            if not (math.isfinite(x) and x > 0):
                raise InvalidInputError(name, "a positive number", repr(getattr(self, name)))
            set_(self, name, x)
        if any(s <= 0 for s in self.camera_size + self.body_size):
            raise InvalidInputError("camera_size/body_size", "positive sizes [m]")
        if self.stabilizer_order not in ("roll-pitch", "pitch-roll"):
            raise InvalidInputError("stabilizer_order", "'roll-pitch' or 'pitch-roll'",
                                    repr(self.stabilizer_order))
        if not all(c.isalnum() or c in "_-/" for c in self.prefix):
            raise InvalidInputError("prefix", "letters, digits, '_', '-', '/'", repr(self.prefix))

    @property
    def has_mount(self) -> bool:
        """True when the camera is offset or rotated on the gimbal pitch link."""
        return any(self.camera_offset) or any(self.camera_rpy)

    def names(self) -> dict[str, str]:
        """Role -> name of the added joints and frames (the config's [roles])."""
        p = self.prefix
        return {
            "stabilizer_roll": f"{p}stabilizer_roll", "stabilizer_pitch": f"{p}stabilizer_pitch",
            "stabilizer_frame": f"{p}stabilizer_link", "gimbal_yaw": f"{p}gimbal_yaw",
            "gimbal_pitch": f"{p}gimbal_pitch", "camera_frame": f"{p}camera_link",
            "optical_frame": f"{p}camera_optical_frame",
        }


def _origin(xyz: Sequence[float] = (0, 0, 0), rpy: Sequence[float] = (0, 0, 0)) -> np.ndarray:
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz, dtype=float)).homogeneous


def _box_inertia(y: Any, mass: float, size: Sequence[float], xyz: Sequence[float] = (0, 0, 0)):
    x, yy, z = size
    inertia = np.diag([mass / 12 * (yy**2 + z**2), mass / 12 * (x**2 + z**2),
                       mass / 12 * (x**2 + yy**2)])
    return y.Inertial(origin=_origin(xyz), mass=mass, inertia=inertia)


def _material(y: Any, name: str, rgba: Sequence[float]) -> Any:
    return y.Material(name=name, color=y.Color(rgba=np.array(rgba, dtype=float)))


def _visual(y: Any, name: str, geometry: Any, material: Any, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return y.Visual(name=name, origin=_origin(xyz, rpy), geometry=geometry, material=material)


def _box(y: Any, size: Sequence[float]) -> Any:
    return y.Geometry(box=y.Box(size=np.array(size, dtype=float)))


def _cyl(y: Any, radius: float, length: float) -> Any:
    return y.Geometry(cylinder=y.Cylinder(radius=radius, length=length))


def _gimbal_parts(y: Any, params: GimbalParams, parent: str) -> tuple[list, list, list]:
    """Links, joints and materials of the stabilizer + gimbal chain (module docstring)."""
    p, n = params.prefix, params.names()
    silver = _material(y, f"{p}gimbal_silver", (0.70, 0.72, 0.75, 1.0))
    dark = _material(y, f"{p}camera_dark", (0.12, 0.12, 0.14, 1.0))
    lens = _material(y, f"{p}lens_blue", (0.10, 0.30, 0.75, 1.0))
    outer, inner = (("roll", "pitch") if params.stabilizer_order == "roll-pitch"
                    else ("pitch", "roll"))
    axis = {"roll": np.array([1.0, 0.0, 0.0]), "pitch": np.array([0.0, 1.0, 0.0])}
    lo, hi = params.stabilizer_limits

    def limit(lims: tuple[float, float], velocity: float) -> Any:
        return y.Limit(effort=2.0, velocity=velocity, lower=lims[0], upper=lims[1])

    m_s = params.stabilizer_mass
    outer_link = f"{p}stabilizer_{outer}_link"
    links = [
        y.Link(name=outer_link, inertial=_box_inertia(y, m_s, (0.03, 0.03, 0.03)),
               visuals=[_visual(y, f"{outer}_motor", _cyl(y, 0.014, 0.02), silver,
                                (0, 0, 0.07), (0, math.pi / 2, 0))]),
        y.Link(name=n["stabilizer_frame"], inertial=_box_inertia(y, m_s, (0.03, 0.03, 0.03)),
               visuals=[_visual(y, f"{inner}_motor", _cyl(y, 0.014, 0.02), silver,
                                (0, 0, 0.055), (math.pi / 2, 0, 0)),
                        _visual(y, "yaw_motor", _cyl(y, 0.018, 0.012), silver, (0, 0, 0.04))]),
        y.Link(name=f"{p}gimbal_yaw_link",
               inertial=_box_inertia(y, params.gimbal_mass, (0.02, 0.09, 0.04), (0, 0, 0.02)),
               visuals=[_visual(y, "yoke_bar", _box(y, (0.02, 0.09, 0.008)), silver, (0, 0, 0.03)),
                        _visual(y, "yoke_left", _box(y, (0.02, 0.006, 0.036)), silver,
                                (0, 0.042, 0.012)),
                        _visual(y, "yoke_right", _box(y, (0.02, 0.006, 0.036)), silver,
                                (0, -0.042, 0.012))]),
    ]
    joints = [
        y.Joint(name=n[f"stabilizer_{outer}"], type="revolute", parent=parent, child=outer_link,
                origin=_origin(params.stabilizer_offset), axis=axis[outer],
                limit=limit((lo, hi), 1000.0)),
        y.Joint(name=n[f"stabilizer_{inner}"], type="revolute", parent=outer_link,
                child=n["stabilizer_frame"], origin=_origin(), axis=axis[inner],
                limit=limit((lo, hi), 1000.0)),
        y.Joint(name=n["gimbal_yaw"], type="revolute", parent=n["stabilizer_frame"],
                child=f"{p}gimbal_yaw_link", origin=_origin(), axis=np.array([0.0, 0.0, 1.0]),
                limit=limit(params.yaw_limits, 6.0)),
    ]
    cam_size = params.camera_size
    camera_link = y.Link(
        name=n["camera_frame"], inertial=_box_inertia(y, params.camera_mass, cam_size),
        visuals=[_visual(y, "camera_body", _box(y, cam_size), dark),
                 _visual(y, "lens", _cyl(y, 0.016, 0.022), lens,
                         (cam_size[0] / 2 + 0.01, 0, 0), (0, math.pi / 2, 0))])
    pitch_child = f"{p}gimbal_pitch_link" if params.has_mount else n["camera_frame"]
    joints.append(y.Joint(name=n["gimbal_pitch"], type="revolute", parent=f"{p}gimbal_yaw_link",
                          child=pitch_child, origin=_origin(), axis=np.array([0.0, 1.0, 0.0]),
                          limit=limit(params.pitch_limits, 6.0)))
    if params.has_mount:
        links.append(y.Link(name=pitch_child,
                            inertial=_box_inertia(y, 0.01, (0.01, 0.01, 0.01)),
                            visuals=[_visual(y, "pitch_plate", _box(y, (0.03, 0.08, 0.005)),
                                             silver)]))
        joints.append(y.Joint(name=f"{p}camera_mount", type="fixed", parent=pitch_child,
                              child=n["camera_frame"],
                              origin=_origin(params.camera_offset, params.camera_rpy)))
    links.append(camera_link)
    links.append(y.Link(name=n["optical_frame"]))
    joints.append(y.Joint(name=f"{p}camera_optical_joint", type="fixed",
                          parent=n["camera_frame"], child=n["optical_frame"],
                          origin=_origin((0, 0, 0), (-math.pi / 2, 0, -math.pi / 2))))
    return links, joints, [silver, dark, lens]


def _body(y: Any, params: GimbalParams, name: str) -> tuple[Any, list]:
    grey = _material(y, "body_grey", (0.25, 0.27, 0.30, 1.0))
    black = _material(y, "arm_black", (0.08, 0.08, 0.08, 1.0))
    front = _material(y, "rotor_front", (0.90, 0.35, 0.10, 0.85))
    back = _material(y, "rotor_back", (0.55, 0.60, 0.65, 0.85))
    d = params.arm_span / math.sqrt(2.0)
    visuals = [_visual(y, "hull", _box(y, params.body_size), grey)]
    for k, yaw in enumerate((math.pi / 4, -math.pi / 4)):
        visuals.append(_visual(y, f"arm_{k}", _box(y, (2 * params.arm_span, 0.025, 0.02)),
                               black, (0, 0, 0.02), (0, 0, yaw)))
    for sx, label in ((1, "front"), (-1, "back")):
        for sy, side in ((1, "left"), (-1, "right")):
            visuals.append(_visual(y, f"rotor_{label}_{side}",
                                   _cyl(y, params.rotor_radius, 0.006),
                                   front if sx > 0 else back, (sx * d, sy * d, 0.066)))
    size = (2 * d, 2 * d, params.body_size[2])
    link = y.Link(name=name, inertial=_box_inertia(y, params.body_mass, size), visuals=visuals)
    return link, [grey, black, front, back]


def _to_text(y: Any, robot: Any) -> str:
    from lxml import etree  # a dependency of yourdfpy

    tree = y.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml()
    return etree.tostring(tree, pretty_print=True, xml_declaration=True,
                          encoding="utf-8").decode("utf-8")


def build_rig(params: GimbalParams | None = None, name: str = "rig") -> tuple[str, RigSettings]:
    """A whole rig URDF (body + stabilizer + gimbal + camera) and its settings.

    Returns:
        (URDF text, the :class:`~gimbalpin.rig.RigSettings` of its roles).
    """
    y = _yourdfpy()
    params = GimbalParams() if params is None else params
    body, body_mats = _body(y, params, "base_link")
    links, joints, mats = _gimbal_parts(y, params, "base_link")
    robot = y.Robot(name=name, links=[body, *links], joints=joints, materials=body_mats + mats)
    names = {"base_link": "base_link", **params.names()}
    return _to_text(y, robot), RigSettings(names=names)


def attach_gimbal(
    uav_urdf: str | os.PathLike[str], at_link: str, params: GimbalParams | None = None
) -> tuple[str, RigSettings]:
    """Add a stabilizer and gimbal to an existing UAV URDF at ``at_link``.

    Everything in the UAV's URDF is kept as it was (links, joints, visuals with their mesh
    paths, materials); the gimbal's links and joints are appended.

    Returns:
        (new URDF text, its RigSettings: base link = the UAV's root link).

    Raises:
        InputFileError / RigError: the UAV file is missing, unsafe or not a URDF.
        MissingNameError: ``at_link`` is not a link of the UAV (the message lists them).
        RigError: an added name clashes with one of the UAV's (use a prefix).
    """
    y = _yourdfpy()
    params = GimbalParams() if params is None else params
    # the untrusted-file checks, then lxml parses those checked bytes strictly (never the path:
    # yourdfpy's own loader would parse it again, with its own parser, and 'recover' a bad file)
    root = parse_untrusted_xml(read_urdf_text(uav_urdf), str(uav_urdf))
    if root.tag != "robot":
        raise RigError(f"{uav_urdf}: not a URDF (root element <{root.tag}>, expected <robot>)")
    try:
        uav = _urdf_from_element(y, root)
    except Exception as exc:  # yourdfpy raises many kinds on a broken file
        raise RigError(f"{uav_urdf}: yourdfpy could not read it ({exc})") from None
    robot = uav.robot
    link_names = [link.name for link in robot.links]
    if at_link not in link_names:
        raise MissingNameError("link", at_link, link_names, str(uav_urdf))
    links, joints, mats = _gimbal_parts(y, params, at_link)
    taken = set(link_names) | {j.name for j in robot.joints}
    clash = sorted(({link.name for link in links} | {j.name for j in joints}) & taken)
    if clash:
        raise RigError(f"{uav_urdf}: the gimbal's names {clash} already exist in the UAV; "
                       "choose a prefix (--prefix)")
    mat_names = {m.name for m in robot.materials}
    robot.links.extend(links)
    robot.joints.extend(joints)
    robot.materials.extend(m for m in mats if m.name not in mat_names)
    root = _root_link(robot)
    return _to_text(y, robot), RigSettings(names={"base_link": root, **params.names()})


def _urdf_from_element(y: Any, root: Any) -> Any:
    """The yourdfpy model of a parsed URDF, as ``yourdfpy.URDF.load`` builds it after parsing."""
    from lxml import etree

    etree.strip_tags(root, etree.Comment)
    etree.cleanup_namespaces(root)
    return y.URDF(robot=y.URDF._parse_robot(xml_element=root), build_scene_graph=False,
                  load_meshes=False, load_collision_meshes=False)


def _root_link(robot: Any) -> str:
    children = {j.child for j in robot.joints}
    roots = [link.name for link in robot.links if link.name not in children]
    if len(roots) != 1:
        raise RigError(f"the UAV URDF has {len(roots)} root links {roots}; it needs exactly one")
    return roots[0]


def write_rig(
    urdf_text: str, settings: RigSettings, out_dir: str | os.PathLike[str], name: str,
    overwrite: bool = False, header: str = "",
) -> tuple[Path, Path]:
    """Write ``NAME.urdf`` and ``NAME.toml`` into ``out_dir``, atomically.

    Returns:
        (urdf path, config path).

    Raises:
        InputFileError: a target exists (and ``overwrite`` is False) or cannot be written.
    """
    if not name or any(c in name for c in "/\\") or name.startswith("."):
        raise InvalidInputError("name", "a plain file name without folders", repr(name))
    out = Path(out_dir)
    urdf_path, cfg_path = out / f"{name}.urdf", out / f"{name}.toml"
    for path in (urdf_path, cfg_path):
        if path.exists() and not overwrite:
            raise InputFileError(str(path), "exists already (pass --force to overwrite)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputFileError(str(out),
                             f"cannot create the folder ({exc.strerror or exc})") from None
    cfg_text = dump_config(urdf_path.name, settings, header=header)
    atomic_write(urdf_path, urdf_text)
    atomic_write(cfg_path, cfg_text)
    return urdf_path, cfg_path
