"""``gimbalpin config --check``: what it prints of a config, against the files themselves.

The expected values are read back from the TOML written here and from the URDF's own
``<limit>`` elements (parsed with the standard library), not from the rig.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import pytest

import gimbalpin as gp
from gimbalpin.cli import main

ROLES = [f'{r} = "{r}"' for r in ("base_link", "stabilizer_roll", "stabilizer_pitch",
                                   "gimbal_yaw", "gimbal_pitch")] + ['camera_frame = "camera_link"']
CAMERA = {"fx": 800.0, "fy": 820.0, "cx": 600.0, "cy": 350.0, "width": 1280, "height": 720}


def _config(tmp_path, *, mode="follow", lock_yaw=0.0, enforce=True, camera=None, held=None):
    urdf = gp.default_urdf_path().read_text()
    if held:
        urdf = urdf.replace("</robot>", """
  <joint name="gear" type="revolute"><parent link="base_link"/><child link="gear_link"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="gear_link"/></robot>""")
    (tmp_path / "r.urdf").write_text(urdf)
    lines = ['[rig]', 'urdf = "r.urdf"', "[roles]", *ROLES, "[stabilizer]", f'mode = "{mode}"',
             f"lock_yaw = {lock_yaw!r}", "[limits]", f"enforce = {str(enforce).lower()}"]
    if held:
        lines += ["[joints]", *(f"{k} = {v!r}" for k, v in held.items())]
    if camera:
        lines += ["[camera]", *(f"{k} = {v!r}" for k, v in camera.items())]
    cfg = tmp_path / "r.toml"
    cfg.write_text("\n".join(lines) + "\n")
    return cfg


def _check(cfg, capsys):
    assert main(["config", "--check", str(cfg)]) == 0
    return capsys.readouterr().out


def _urdf_limits_deg():
    root = ET.fromstring(gp.default_urdf_path().read_text())
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if lim is not None:
            out[j.get("name")] = (math.degrees(float(lim.get("lower"))),
                                  math.degrees(float(lim.get("upper"))))
    return out


def test_the_camera_section_and_its_field_of_view(tmp_path, capsys):
    out = _check(_config(tmp_path, camera=CAMERA), capsys)
    line = next(s for s in out.splitlines() if s.strip().startswith("camera"))
    assert "[camera]" in line and "default" not in line
    assert "fx 800, fy 820, cx 600, cy 350 px, image 1280 x 720 px" in line
    # field of view of a pinhole: the angles to the image's left and right edges from the axis
    fov_x = math.degrees(math.atan(600 / 800) + math.atan(680 / 800))
    fov_y = math.degrees(math.atan(350 / 820) + math.atan(370 / 820))
    assert f"field of view {fov_x:.1f} x {fov_y:.1f} deg" in out


def test_without_a_camera_section_it_says_the_default(tmp_path, capsys):
    out = _check(_config(tmp_path), capsys)
    assert "camera (default, no [camera])" in out
    assert "image 1920 x 1080 px" in out and "field of view 84.0 x" in out


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
def test_the_mode_and_the_lock_heading(tmp_path, capsys, mode):
    out = _check(_config(tmp_path, mode=mode, lock_yaw=0.5), capsys)
    assert re.search(rf"^  mode {mode}: ", out, re.M)
    assert "lock heading lock_yaw = +0.5000 rad (+28.6 deg)" in out
    assert ("used in lock mode only" in out) == (mode != "lock")


def test_the_joints_limits_and_whether_they_are_enforced(tmp_path, capsys):
    truth = _urdf_limits_deg()
    for enforce in (True, False):
        out = _check(_config(tmp_path, enforce=enforce), capsys)
        for name in ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch"):
            lo, hi = truth[name]
            row = next(s for s in out.splitlines() if s.strip().startswith(name))
            assert f"limits [{lo:+.1f}, {hi:+.1f}] deg" in row, row
        assert f"[limits] enforce = {str(enforce).lower()}" in out
        assert ("limits enforced" in out) == enforce


def test_held_joints_are_listed_with_their_values(tmp_path, capsys):
    out = _check(_config(tmp_path, held={"gear": 0.4}), capsys)
    assert "held joints [joints]: 'gear' = +0.4" in out and "+ 1 held joints" in out
    assert "held joints [joints]: none set" in _check(_config(tmp_path), capsys)


def test_the_gimbal_dynamics_per_axis_or_none(tmp_path, capsys):
    cfg = _config(tmp_path)
    assert "gimbal dynamics: none ([gimbal.dynamics] absent" in _check(cfg, capsys)
    cfg.write_text(cfg.read_text() + "[gimbal.dynamics]\nrate_limit = 1.5\n"
                   "acceleration_limit = 4.0\ntime_constant = 0.2\nlatency = 0.03\n"
                   "[gimbal.dynamics.gimbal_pitch]\nrate_limit = 0.5\n")
    out = _check(cfg, capsys)
    assert "gimbal dynamics [gimbal.dynamics] (track's limited gimbal):" in out
    yaw = next(s for s in out.splitlines() if s.strip().startswith("gimbal_yaw ") and "rate" in s)
    pitch = next(s for s in out.splitlines()
                 if s.strip().startswith("gimbal_pitch ") and "rate" in s)
    assert f"rate {math.degrees(1.5):g} deg/s, acceleration {math.degrees(4.0):g} deg/s^2, " \
        "time constant 0.2 s, latency 0.03 s" in yaw
    assert f"rate {math.degrees(0.5):g} deg/s" in pitch
