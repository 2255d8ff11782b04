"""Rig roles (``gimbalpin.model.roles``): an optical or camera frame the camera does not carry is
refused, naming the role, by the loader and by ``gimbalpin config --check``."""

from __future__ import annotations

import shutil

import pytest

import gimbalpin as gp
from gimbalpin.cli import main


def _rig_with_frame(tmp_path, parent_link, fixed=True):
    """The default URDF with a frame 'probe_frame' on ``parent_link`` (by a fixed joint, or by
    a revolute one); returns the URDF path."""
    text = gp.default_urdf_path().read_text()
    kind = "fixed" if fixed else "revolute"
    limit = "" if fixed else '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" ' \
                             'velocity="1"/>'
    joint = (f'<link name="probe_frame"/><joint name="probe_joint" type="{kind}">'
             f'<parent link="{parent_link}"/><child link="probe_frame"/>'
             f'<origin xyz="0.01 0 0" rpy="-1.5708 0 -1.5708"/>{limit}</joint></robot>')
    path = tmp_path / f"probe_{parent_link}_{kind}.urdf"
    path.write_text(text.replace("</robot>", joint))
    return path


@pytest.mark.parametrize("role", ["optical_frame", "camera_frame"])
def test_a_frame_the_camera_does_not_carry_is_refused(tmp_path, rig, role):
    names = dict(rig.settings.names)
    links = ["base_link", "stabilizer_roll_link", "stabilizer_link", "gimbal_yaw_link"]
    links = [name for name in links if name in {f.name for f in rig.model.frames}]
    assert len(links) >= 3
    for link in links:  # the body, the stabilizer, under the yaw link: none carries the camera
        urdf = _rig_with_frame(tmp_path, link)
        for frame in ("probe_frame", link):
            with pytest.raises(gp.RigError, match=rf"roles\.{role}\) is not carried by joint"):
                gp.Rig.from_urdf(urdf, {**names, role: frame})
    for fixed in (True, False):  # fixed to the camera, or through a held joint: both rigid
        ok = _rig_with_frame(tmp_path, "camera_link", fixed=fixed)
        other = gp.Rig.from_urdf(ok, {**names, role: "probe_frame"})
        assert other.names[role] == "probe_frame"


def test_an_optical_frame_off_the_camera_fails_the_config_check_in_one_line(tmp_path, capsys):
    shutil.copy(gp.default_urdf_path(), tmp_path / "r.urdf")
    cfg = gp.config_template().replace('urdf = "uav_gimbal.urdf"', 'urdf = "r.urdf"').replace(
        'optical_frame = "camera_optical_frame"', 'optical_frame = "base_link"')
    (tmp_path / "r.toml").write_text(cfg)
    assert main(["config", "--check", str(tmp_path / "r.toml")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "'base_link' (roles.optical_frame)" in err
