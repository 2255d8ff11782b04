"""Rigs the core did not ship, built for the tests (by the builder, by attach, by hand edits)."""

from __future__ import annotations

import sys
from pathlib import Path

import gimbalpin as gp
from gimbalpin.model.rig import RigSettings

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
