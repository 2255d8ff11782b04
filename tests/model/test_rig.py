"""The default rig URDF and the Rig loader, including bad URDFs."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.conventions import DEFAULT_RIG_NAMES, R_CO_OPTICAL


def test_default_urdf_is_found_inside_the_package():
    path = gp.default_urdf_path()
    assert path.is_file()
    assert path.name == "uav_gimbal.urdf"
    assert "gimbalpin" in path.parts  # shipped with the package, not looked up in a checkout


def test_public_names_and_joint_types(rig):
    model = rig.model
    assert model.joints[1].shortname() == "JointModelFreeFlyer"
    want = {"stabilizer_roll": "JointModelRX", "stabilizer_pitch": "JointModelRY",
            "gimbal_yaw": "JointModelRZ", "gimbal_pitch": "JointModelRY"}
    for name, kind in want.items():
        assert model.joints[model.getJointId(name)].shortname() == kind, name
    # the chain order is base -> roll -> pitch -> yaw -> pitch
    ids = [model.getJointId(n) for n in want]
    assert [model.parents[i] for i in ids] == [1, *ids[:-1]]
    for frame in ("base_link", "stabilizer_link", "camera_link", "camera_optical_frame"):
        assert model.existFrame(frame), frame
    assert set(rig.names.values()) == set(DEFAULT_RIG_NAMES.values())


def test_stabilizer_offset_has_three_nonzero_components(rig):
    t_bs = rig.note_geometry().t_bs
    assert np.all(np.abs(t_bs) > 1e-3), t_bs
    np.testing.assert_array_equal(rig.placement_in_body("stabilizer_frame").translation, t_bs)
    # C has no translation from S (the note, section 2): B_t_C = B_t_S
    np.testing.assert_array_equal(rig.placement_in_body("camera_frame").translation, t_bs)


def test_camera_axes_equal_stabilizer_axes_at_zero_gimbal(rig):
    R_bc = rig.placement_in_body("camera_frame").rotation
    np.testing.assert_allclose(R_bc, np.eye(3), atol=1e-15)


def test_optical_frame_is_ros_optical(rig):
    M = rig.placement_in_body("camera_frame").actInv(rig.placement_in_body("optical_frame"))
    np.testing.assert_allclose(M.rotation, R_CO_OPTICAL, atol=1e-15)
    np.testing.assert_allclose(M.rotation, pin.rpy.rpyToMatrix(-np.pi / 2, 0, -np.pi / 2),
                               atol=1e-15)
    # z forward (camera x), x right (camera -y), y down (camera -z)
    np.testing.assert_allclose(M.rotation[:, 2], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(M.rotation[:, 0], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(M.rotation[:, 1], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(M.translation, 0.0, atol=0)


def test_limits_in_the_urdf(rig):
    for role in ("stabilizer_roll", "stabilizer_pitch"):
        slot = rig.joints[role]
        assert (slot.lower, slot.upper) == pytest.approx((-np.pi, np.pi), abs=1e-12)
    yaw, pitch = rig.joints["gimbal_yaw"], rig.joints["gimbal_pitch"]
    assert (yaw.lower, yaw.upper) == pytest.approx(np.radians([-165.0, 165.0]), abs=1e-12)
    assert (pitch.lower, pitch.upper) == pytest.approx(np.radians([-30.0, 120.0]), abs=1e-12)


def test_masses_inertias_and_visuals_are_plausible(rig):
    model = rig.model
    masses = [model.inertias[i].mass for i in range(1, model.njoints)]
    assert all(m > 0 for m in masses)
    assert 1.0 < sum(masses) < 3.0  # a 1.5 kg quad with a gimbal camera
    for i in range(1, model.njoints):
        eig = np.linalg.eigvalsh(model.inertias[i].inertia)
        assert np.all(eig > 0), model.names[i]
        assert eig.max() <= eig.sum() - eig.max() + 1e-12  # triangle inequality
    root = ET.parse(gp.default_urdf_path()).getroot()
    visuals = {link.get("name"): len(link.findall("visual")) for link in root.iter("link")}
    assert visuals["base_link"] >= 10  # hull, arms, motors, rotors, gear
    assert visuals["camera_link"] >= 2 and visuals["gimbal_yaw_link"] >= 1


def test_rig_copy_has_its_own_engine_and_data(rig):
    other = rig.copy()
    assert other.model is rig.model and other.engine.data is not rig.engine.data


def test_missing_file(tmp_path):
    with pytest.raises(gp.InputFileError, match="no such file"):
        gp.Rig.from_urdf(tmp_path / "nope.urdf")
    with pytest.raises(gp.InputFileError, match="folder"):
        gp.Rig.from_urdf(tmp_path)


def test_unparsable_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name=")
    with pytest.raises(gp.RigError, match="not valid XML"):
        gp.Rig.from_urdf(bad)
    bad.write_text("<sdf version='1.6'/>")
    with pytest.raises(gp.RigError, match="not a URDF"):
        gp.Rig.from_urdf(bad)
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                   "<parent link='a'/><child link='missing'/></joint></robot>")
    with pytest.raises(gp.RigError, match="names the child link 'missing', which the URDF does "
                                          "not define"):
        gp.Rig.from_urdf(bad)


def _default_text() -> str:
    return gp.default_urdf_path().read_text()


def test_missing_joint_lists_what_the_urdf_has(tmp_path):
    text = _default_text().replace('name="gimbal_yaw"', 'name="pan_joint"')
    with pytest.raises(gp.MissingNameError) as info:
        gp.Rig.from_urdf_string(text, source="renamed.urdf")
    err = info.value
    assert err.kind == "joint" and err.name == "gimbal_yaw"
    assert "pan_joint" in err.available and "stabilizer_roll" in err.available
    assert "pan_joint" in str(err) and "renamed.urdf" in str(err)


def test_missing_frame_lists_what_the_urdf_has():
    text = _default_text().replace("camera_optical_frame", "cam_opt")
    with pytest.raises(gp.MissingNameError, match="cam_opt") as info:
        gp.Rig.from_urdf_string(text)
    assert info.value.kind == "frame" and info.value.name == "camera_optical_frame"


def test_role_joint_must_be_revolute():
    text = _default_text().replace('name="gimbal_pitch" type="revolute"',
                                   'name="gimbal_pitch" type="prismatic"')
    with pytest.raises(gp.RigError, match="must be revolute"):
        gp.Rig.from_urdf_string(text)


def test_closed_form_geometry_is_detected():
    text = _default_text().replace(
        '<joint name="gimbal_pitch" type="revolute">\n    <parent link="gimbal_yaw_link"/>\n'
        '    <child link="camera_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<joint name="gimbal_pitch" type="revolute">\n    <parent link="gimbal_yaw_link"/>\n'
        '    <child link="camera_link"/>\n    <origin xyz="0.02 0 -0.01" rpy="0 0 0"/>')
    rig = gp.Rig.from_urdf_string(text)
    with pytest.raises(gp.RigError, match="offset origin"):
        rig.note_geometry()


def test_role_joint_with_a_zero_axis_or_continuous_type():
    text = _default_text()
    zero = text.replace(
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        '    <axis xyz="0 0 1"/>',
        '<child link="gimbal_yaw_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        '    <axis xyz="0 0 0"/>')
    assert zero != text
    with pytest.raises(gp.RigError, match="zero rotation axis"):
        gp.Rig.from_urdf_string(zero)
    cont = text.replace('name="gimbal_yaw" type="revolute"', 'name="gimbal_yaw" type="continuous"')
    with pytest.raises(gp.RigError, match="continuous"):
        gp.Rig.from_urdf_string(cont)
    prismatic = text.replace('name="gimbal_yaw" type="revolute"',
                             'name="gimbal_yaw" type="prismatic"')
    with pytest.raises(gp.RigError, match="it is prismatic"):
        gp.Rig.from_urdf_string(prismatic)
