"""The rig builder and gimbal attach (``gimbalpin.model.build``): round trips through Pinocchio
and yourdfpy; a rig name must be a plain file name (generated, seeded); attach writes where the
meshes are found, and missing meshes are one line."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
import yourdfpy

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.model.build import GimbalParams, attach_gimbal, build_rig, rig_name, write_rig
from gimbalpin.routes.check import run_check, sample_scenarios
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
    report = run_check(rig, sample_scenarios(rig, 100, seed=1))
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


# ------------------------------------------------------------------ rig names


def _bad_names(rng):
    names = ["", ".hidden", "-x", "a/b", "../up", "a\\b", "a b", "a\nb", "a\rb", "a\tb",
             "x" * 101, "rig\x00", "r\x7fg", "r\u200bg", "ok;rm", "a:b", "a*b"]
    for _ in range(20):
        c = chr(int(rng.choice([rng.integers(0, 32), rng.integers(127, 160), 0x2028,
                                ord(str(rng.choice(list(" /\\:*?\"<>|'`$;&"))))])))
        k = int(rng.integers(0, 5))
        names.append("rig"[:k] + c + "rig"[k:])
    return names


def test_a_rig_name_must_be_a_plain_file_name(tmp_path, capsys):
    rng = np.random.default_rng(9)
    for name in ("rig", "my_rig-2", "Rig.v2", "drone7"):
        assert rig_name(name) == name
    out = tmp_path / "out"
    for name in _bad_names(rng):
        with pytest.raises(gp.InvalidInputError, match="^name: expected a plain file name"):
            rig_name(name)
        if "\0" in name:
            continue  # argv cannot carry a NUL byte
        assert main(["urdf", "build", "--out", str(out), "--name", name]) == 2, repr(name)
        o, err = capsys.readouterr()
        assert o == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert not out.exists(), repr(name)  # not even the folder


# ------------------------------------------------------------------ attach and its meshes


def test_attach_writes_where_the_meshes_are(tmp_path):
    uav = tmp_path / "uav"
    (uav / "meshes").mkdir(parents=True)
    stl = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
           "endloop\nendfacet\nendsolid t\n")
    (uav / "meshes" / "hull.stl").write_text(stl)
    (uav / "pkg" / "meshes").mkdir(parents=True)
    (uav / "pkg" / "meshes" / "arm.stl").write_text(stl)
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="meshes/hull.stl"/></geometry></visual><visual><geometry>'
        '<mesh filename="package://pkg/meshes/arm.stl"/></geometry>', 1)
    urdf = uav / "uav.urdf"
    urdf.write_text(text)
    out = tmp_path / "elsewhere" / "rigs"
    text2, settings = attach_gimbal(urdf, "base_link", GimbalParams(prefix="g_"))
    assert set(settings.package_dirs) == {str(uav.resolve()), str((uav / "pkg").resolve())}
    _, cfg = write_rig(text2, settings, out, "rig")
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        gp.Rig.from_config(cfg)  # found from the rig's own folder, through package_dirs
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "config", "--check", str(cfg)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_missing_meshes_are_one_line_and_yourdfpy_says_nothing(tmp_path):
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="package://nowhere/a.stl"/></geometry></visual><visual>'
        '<geometry><mesh filename="meshes/b.dae"/></geometry>', 1)
    urdf = tmp_path / "uav.urdf"
    urdf.write_text(text)
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "urdf", "attach", str(urdf), "--at",
                        "base_link", "--prefix", "g_", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr  # the load back says it once; no source line, no logging
    assert lines[0].startswith("gimbalpin urdf: warning: ") and "2 visual mesh file(s)" in lines[0]
    assert "Unable to resolve" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "view", "--config",
                        str(tmp_path / "o" / "rig.toml"), "--html", str(tmp_path / "v.html")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.skipif(IRIS is None, reason="example-robot-data is not installed")
def test_the_iris_attached_finds_its_meshes(tmp_path):
    text, settings = attach_gimbal(IRIS, "iris__base_link")
    _, cfg = write_rig(text, settings, tmp_path, "iris_rig")
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        gp.Rig.from_config(cfg)
