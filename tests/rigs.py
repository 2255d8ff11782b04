"""Rigs the core did not ship, built for the tests (by the builder, by attach, by hand edits),
and reachable aims on them (shared by the sensor and flight tests)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import gimbalpin as gp
from gimbalpin.model.settings import RigSettings
from gimbalpin.routes.check import sample_scenarios

IRIS_REL = Path("cmeel.prefix/share/example-robot-data/robots/iris_description/robots/iris.urdf")


def iris_urdf() -> Path | None:
    """The PX4 Iris URDF shipped by the PyPI package example-robot-data, if installed."""
    for entry in sys.path:
        candidate = Path(entry) / IRIS_REL
        if candidate.is_file():
            return candidate
    return None


def default_text() -> str:
    return gp.default_urdf_path().read_text()


def edited_default(old: str, new: str) -> str:
    text = default_text()
    assert text.count(old) == 1, old
    return text.replace(old, new)


def rotated_stabilizer_rig() -> gp.Rig:
    """The default rig with a rotated and offset placement between the two stabilizer joints."""
    text = edited_default(
        '<joint name="stabilizer_pitch" type="revolute">\n    <parent link="stabilizer_roll_link"/>'
        '\n    <child link="stabilizer_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<joint name="stabilizer_pitch" type="revolute">\n    <parent link="stabilizer_roll_link"/>'
        '\n    <child link="stabilizer_link"/>\n'
        '    <origin xyz="0.01 0.02 -0.015" rpy="0 0 0.35"/>',
    )
    return gp.Rig.from_urdf_string(text, settings=RigSettings(), source="rotated-stabilizer")


def built(**kw) -> gp.Rig:
    """A rig from the builder with these GimbalParams."""
    from gimbalpin.model.build import GimbalParams, build_rig

    text, settings = build_rig(GimbalParams(**kw))
    return gp.Rig.from_urdf_string(text, settings=settings, source=f"built {kw}")


def held_joint_rig() -> gp.Rig:
    """The default rig with an extra revolute joint (general axis) held at 0.7 rad."""
    text = default_text().replace("</robot>", """
  <joint name="gear" type="revolute"><parent link="base_link"/><child link="gear_link"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="gear_link"/></robot>""")
    return gp.Rig.from_urdf_string(text, settings=RigSettings(held={"gear": 0.7}),
                                   source="held-joint")


def general_rigs() -> dict[str, gp.Rig]:
    """Every rig shape the tests build: the note's, the other order, mounts, placements."""
    from gimbalpin.model.build import attach_gimbal

    out = {"default": gp.Rig.default(), "pitch-roll": built(stabilizer_order="pitch-roll"),
           "mounted": built(camera_offset=(0.03, -0.01, 0.02), camera_rpy=(0.1, 0.3, -0.2)),
           "rotated-stabilizer": rotated_stabilizer_rig(), "held-joint": held_joint_rig()}
    iris = iris_urdf()
    if iris is not None:
        t, s = attach_gimbal(iris, "iris__base_link")
        out["iris"] = gp.Rig.from_urdf_string(t, settings=s, source="iris")
    return out


def mode_rig(mode: str, lock_yaw: float = 0.7, enforce: bool = True) -> gp.Rig:
    """The default rig in a stabilizer mode."""
    return gp.Rig.from_urdf_string(default_text(), settings=RigSettings(
        stabilizer_mode=mode, lock_yaw=lock_yaw, enforce_limits=enforce), source=f"{mode} rig")


def reachable_cases(rig, n, seed):
    """States from the sampler (gimbal within the limits) and targets on their optical axes."""
    rng = np.random.default_rng(seed)
    out = []
    for sc in sample_scenarios(rig, n, seed):
        pose = gp.frame_pose(rig, sc.state, "optical")
        target = pose.translation + rng.uniform(1.0, 100.0) * pose.rotation[:, 2]
        out.append((sc.state.replace(gimbal_yaw=0.0, gimbal_pitch=0.0, gimbal_yaw_rate=0.0,
                                     gimbal_pitch_rate=0.0), target, rng.uniform(-5, 5, 3)))
    return out
