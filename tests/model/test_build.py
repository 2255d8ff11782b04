"""The rig builder and gimbal attach: round trips through Pinocchio and yourdfpy."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import yourdfpy

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.model.build import GimbalParams, attach_gimbal, build_rig, write_rig
from rigs import iris_urdf

from conftest import assert_close

PARAMS = [
    GimbalParams(),
    GimbalParams(stabilizer_order="pitch-roll", stabilizer_offset=(0.1, 0.05, -0.12)),
    GimbalParams(camera_offset=(0.03, 0.01, -0.02), camera_rpy=(0.1, -0.2, 0.3),
                 yaw_limits=(-1.0, 2.0), pitch_limits=(-0.2, 1.5), prefix="g_"),
]


def pinocchio_and_yourdfpy_agree(urdf_path, rig, rng, n=30):
    """yourdfpy's forward kinematics (an independent parser and FK) against Pinocchio's."""
    y = yourdfpy.URDF.load(str(urdf_path), build_scene_graph=True, load_meshes=False)
    base, cam = rig.names["base_link"], rig.names["camera_frame"]
    for _ in range(n):
        q = rig.neutral
        cfg = {}
        for name in y.actuated_joint_names:
            jid = rig.model.getJointId(name)
            lo = max(rig.model.lowerPositionLimit[rig.model.joints[jid].idx_q], -3.0)
            hi = min(rig.model.upperPositionLimit[rig.model.joints[jid].idx_q], 3.0)
            value = rng.uniform(lo, hi)
            cfg[name] = value
            q[rig.model.joints[jid].idx_q] = value
        y.update_cfg(cfg)
        T_y = y.get_transform(frame_to=cam, frame_from=base)
        T_p = rig.placement_in_body("camera_frame", q).homogeneous
        assert_close(T_p, T_y, 1e-12, "camera pose: Pinocchio vs yourdfpy")
        T_o = y.get_transform(frame_to=rig.names["optical_frame"], frame_from=base)
        assert_close(rig.placement_in_body("optical_frame", q).homogeneous, T_o, 1e-12, "optical")


@pytest.mark.parametrize("params", PARAMS, ids=["default", "pitch-roll", "mounted"])
def test_build_round_trip(tmp_path, params):
    text, settings = build_rig(params, name="r")
    urdf, cfg = write_rig(text, settings, tmp_path, "r")
    rig = gp.Rig.from_config(cfg)  # loads in Pinocchio, through the written config
    yourdfpy.URDF.load(str(urdf), build_scene_graph=True, load_meshes=False)  # and in yourdfpy
    assert rig.stabilizer.order == params.stabilizer_order
    assert rig.joints["gimbal_yaw"].lower == pytest.approx(params.yaw_limits[0])
    assert rig.joints["gimbal_pitch"].upper == pytest.approx(params.pitch_limits[1])
    assert rig.names["camera_frame"] == f"{params.prefix}camera_link"
    pinocchio_and_yourdfpy_agree(urdf, rig, np.random.default_rng(0))
    report = gp.run_check(rig, gp.sample_scenarios(rig, 100, seed=1))
    assert report.passed, report.format_table()


def test_builder_parameters_reach_the_urdf():
    p = GimbalParams(stabilizer_offset=(0.2, 0.1, -0.3), camera_mass=0.5, body_mass=2.5,
                     camera_size=(0.1, 0.08, 0.06))
    text, settings = build_rig(p)
    rig = gp.Rig.from_urdf_string(text, settings=settings)
    assert_close(rig.placement_in_body("stabilizer_frame").translation, [0.2, 0.1, -0.3], 1e-15,
                 "offset")
    masses = [rig.model.inertias[i].mass for i in range(rig.model.njoints)]
    assert 2.5 in masses and any(abs(m - 0.5) < 1e-12 for m in masses)
    assert 'box size="0.1 0.08 0.06"' in text


def test_bad_builder_parameters():
    with pytest.raises(gp.InvalidInputError, match="yaw_limits"):
        GimbalParams(yaw_limits=(1.0, -1.0))
    with pytest.raises(gp.InvalidInputError, match="stabilizer_offset"):
        GimbalParams(stabilizer_offset=(0.0, math.nan, 0.0))
    with pytest.raises(gp.InvalidInputError, match="stabilizer_order"):
        GimbalParams(stabilizer_order="yaw-pitch")
    with pytest.raises(gp.InvalidInputError, match="camera_mass"):
        GimbalParams(camera_mass=0.0)


def test_write_rig_refuses_to_overwrite_and_leaves_no_partial_file(tmp_path):
    text, settings = build_rig()
    write_rig(text, settings, tmp_path, "r")
    with pytest.raises(gp.InputFileError, match="exists already"):
        write_rig(text, settings, tmp_path, "r")
    write_rig(text, settings, tmp_path, "r", overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.toml", "r.urdf"]
    with pytest.raises(gp.InvalidInputError, match="name"):
        write_rig(text, settings, tmp_path, "../evil")


IRIS = iris_urdf()
needs_iris = pytest.mark.skipif(IRIS is None, reason="example-robot-data is not installed")


@needs_iris
def test_attach_keeps_everything_else_as_it_was(tmp_path):
    text, settings = attach_gimbal(IRIS, "iris__base_link")
    out = tmp_path / "iris_gimbal.urdf"
    out.write_text(text)
    before = yourdfpy.URDF.load(str(IRIS), build_scene_graph=False, load_meshes=False).robot
    after = yourdfpy.URDF.load(str(out), build_scene_graph=False, load_meshes=False).robot
    joints = {j.name: j for j in after.joints}
    links = {link.name: link for link in after.links}
    for j in before.joints:
        k = joints[j.name]
        assert (k.type, k.parent, k.child) == (j.type, j.parent, j.child)
        assert_close(k.origin, j.origin, 0, j.name)
        if j.axis is not None:
            assert_close(k.axis, j.axis, 0, j.name)
        if j.limit is not None:
            assert (k.limit.lower, k.limit.upper) == (j.limit.lower, j.limit.upper)
    for link in before.links:
        new = links[link.name]
        assert len(new.visuals) == len(link.visuals) and len(new.collisions) == len(link.collisions)
        for va, vb in zip(link.visuals, new.visuals, strict=True):
            if va.geometry.mesh is not None:
                assert vb.geometry.mesh.filename == va.geometry.mesh.filename  # package:// kept
        if link.inertial is not None:
            assert new.inertial.mass == link.inertial.mass
            assert_close(new.inertial.inertia, link.inertial.inertia, 0, link.name)
    added = set(joints) - {j.name for j in before.joints}
    assert added == {"stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch",
                     "camera_optical_joint"}
    assert settings.names["base_link"] == "iris__base_link"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp.MissingMeshWarning)
        rig = gp.Rig.from_urdf(out, settings=settings)
    pinocchio_and_yourdfpy_agree(out, rig, np.random.default_rng(4))


@needs_iris
def test_attach_errors(tmp_path):
    with pytest.raises(gp.MissingNameError) as info:
        attach_gimbal(IRIS, "iris__frame")
    assert "iris__base_link" in info.value.available
    text, _ = attach_gimbal(IRIS, "iris__base_link")
    twice = tmp_path / "twice.urdf"
    twice.write_text(text)
    with pytest.raises(gp.RigError, match="already exist.*prefix"):
        attach_gimbal(twice, "iris__base_link")
    text2, settings2 = attach_gimbal(twice, "iris__base_link", GimbalParams(prefix="second_"))
    assert settings2.names["gimbal_yaw"] == "second_gimbal_yaw"
    with pytest.raises(gp.InputFileError, match="no such file"):
        attach_gimbal(tmp_path / "none.urdf", "base_link")


def test_cli_build_and_attach(tmp_path, capsys):
    out = tmp_path / "rigs"
    assert main(["urdf", "build", "--out", str(out), "--name", "quad", "--order", "pitch-roll",
                 "--camera-offset", "0.03,0,-0.02", "--camera-rpy", "0,0.2,0",
                 "--yaw-limits=-2,2", "--masses", "0.04,0.07,0.2"]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "pitch-roll" in text
    assert main(["check", "--config", str(out / "quad.toml"), "--samples", "50"]) == 0
    capsys.readouterr()
    assert main(["urdf", "build", "--out", str(out), "--name", "quad"]) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(["urdf", "build", "--out", str(out), "--camera-offset", "1,2"]) == 2
    assert "3 comma-separated" in capsys.readouterr().err
    uav = tmp_path / "uav.urdf"
    uav.write_text('<robot name="uav"><link name="body"/><joint name="prop" type="continuous">'
                   '<parent link="body"/><child link="prop_link"/><axis xyz="0 0 1"/></joint>'
                   '<link name="prop_link"/></robot>')
    assert main(["urdf", "attach", str(uav), "--at", "body", "--out", str(out),
                 "--name", "uav_gimbal"]) == 0
    capsys.readouterr()
    assert main(["check", "--config", str(out / "uav_gimbal.toml"), "--samples", "30"]) == 0
    capsys.readouterr()
    assert main(["urdf", "attach", str(uav), "--at", "wing", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no link named 'wing'" in err and "body" in err and len(err.strip().splitlines()) == 1
