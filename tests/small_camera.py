"""A rig folder with a small camera (64 x 48 px) and a state file: the cost tests' fixture."""

from __future__ import annotations

import json
from pathlib import Path

import gimbalpin as gp
from gimbalpin.model.camera import Intrinsics

STATE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7]},
         "gimbal": {"yaw": 0.35, "pitch": 0.9}}
K = Intrinsics(fx=40.0, fy=40.0, cx=32.0, cy=24.0, width=64, height=48)
CAMERA = "\n[camera]\nfx = 40.0\nfy = 40.0\ncx = 32.0\ncy = 24.0\nwidth = {w}\nheight = {h}\n"


def small_camera_config(d: Path, w: int = 64, h: int = 48) -> Path:
    """Write rig.urdf (the bundled one), rig.toml (a w x h camera) and s.json into d."""
    urdf = d / "rig.urdf"
    urdf.write_text(gp.default_urdf_path().read_text())
    cfg = d / "rig.toml"
    cfg.write_text(gp.config_template(urdf.name) + CAMERA.format(w=w, h=h))
    (d / "s.json").write_text(json.dumps(STATE))
    return cfg
