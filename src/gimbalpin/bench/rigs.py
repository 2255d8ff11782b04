"""Variants of the bundled rig for the benchmarks, made by editing its URDF text.

No optional package is needed (the yourdfpy builder makes such rigs too; the tests use both):

* ``pitch-roll``: the stabilizer's joints in the other order (pitch outermost): the general
  two-cone levelling solve;
* ``rotated-stabilizer``: a rotated and offset placement between the two stabilizer joints;
* ``mounted``: the camera on a fixed mount (offset and rotated) on the gimbal pitch link;
* ``held-joint``: an extra revolute joint (landing gear, a general axis) held at 0.7 rad;
* ``head3``: the bundled 3-axis rig (``uav_head3.toml``: a yaw-roll-pitch head, no
  stabilizer).
"""

from __future__ import annotations

from ..model.settings import RigSettings, default_urdf_path
from ..motion.engine import Rig

__all__ = ["VARIANTS", "variant_rig"]


def _text() -> str:
    return default_urdf_path().read_text(encoding="utf-8")


def _edit(text: str, old: str, new: str) -> str:
    if text.count(old) != 1:  # pragma: no cover - the bundled URDF changed
        raise RuntimeError(f"the bundled URDF no longer has {old!r} once")
    return text.replace(old, new)


def _pitch_roll() -> Rig:
    t = _text()
    t = _edit(t, '<origin xyz="0.12 -0.03 -0.09" rpy="0 0 0"/>\n    <axis xyz="1 0 0"/>',
              '<origin xyz="0.12 -0.03 -0.09" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>')
    t = _edit(t, '<child link="stabilizer_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
              '    <axis xyz="0 1 0"/>', '<child link="stabilizer_link"/>\n    <origin xyz="0 0 0" '
              'rpy="0 0 0"/>\n    <axis xyz="1 0 0"/>')
    names = dict(RigSettings().names)  # the outer joint now cancels pitch, the inner roll
    names["stabilizer_roll"], names["stabilizer_pitch"] = "stabilizer_pitch", "stabilizer_roll"
    return Rig.from_urdf_string(t, settings=RigSettings(names=names), source="pitch-roll")


def _rotated() -> Rig:
    old = '<child link="stabilizer_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>'
    t = _edit(_text(), old, old.replace('xyz="0 0 0" rpy="0 0 0"',
                                        'xyz="0.01 0.02 -0.015" rpy="0 0 0.35"'))
    return Rig.from_urdf_string(t, source="rotated-stabilizer")


def _mounted() -> Rig:
    t = _edit(_text(), "</robot>", """
  <joint name="camera_mount" type="fixed"><parent link="camera_link"/>
    <child link="mounted_camera"/><origin xyz="0.03 -0.01 0.02" rpy="0.1 0.3 -0.2"/></joint>
  <link name="mounted_camera"/></robot>""")
    names = dict(RigSettings().names, camera_frame="mounted_camera", optical_frame=None)
    return Rig.from_urdf_string(t, settings=RigSettings(names=names), source="mounted")


def _held() -> Rig:
    t = _edit(_text(), "</robot>", """
  <joint name="gear" type="revolute"><parent link="base_link"/><child link="gear_link"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="gear_link"/></robot>""")
    return Rig.from_urdf_string(t, settings=RigSettings(held={"gear": 0.7}), source="held-joint")


def _head3() -> Rig:
    return Rig.from_config(default_urdf_path().parent / "uav_head3.toml")


VARIANTS = {"default": Rig.default, "pitch-roll": _pitch_roll, "rotated-stabilizer": _rotated,
            "mounted": _mounted, "held-joint": _held, "head3": _head3}


def variant_rig(name: str, mode: str = "follow") -> Rig:
    """The variant ``name`` (:data:`VARIANTS`) with the stabilizer in ``mode``."""
    rig = VARIANTS[name]()
    return rig if mode == rig.settings.stabilizer_mode else rig.with_settings(stabilizer_mode=mode)
