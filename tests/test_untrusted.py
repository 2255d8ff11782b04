"""Untrusted URDFs: external entities must not read files, entity bombs must fail fast and small,
missing meshes warn but never break the kinematics."""

from __future__ import annotations

import tracemalloc
import warnings

import pytest

import gimbalpin as gp
from gimbalpin.cli import main

XXE = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY secret SYSTEM "file://{path}">]>
<robot name="&secret;"><link name="base_link"/></robot>
"""

BOMB = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
        + "".join(f' <!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">\n'
                  for i in range(1, 10))
        + ']>\n<robot name="&lol9;"><link name="base_link"/></robot>\n')


def test_external_entity_is_refused_before_any_file_is_read(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET")
    urdf = tmp_path / "xxe.urdf"
    urdf.write_text(XXE.format(path=secret))
    with pytest.raises(gp.RigError, match="refused.*DOCTYPE") as info:
        gp.Rig.from_urdf(urdf)
    assert "TOP-SECRET" not in str(info.value)
    with pytest.raises(gp.RigError, match="refused"):
        gp.Rig.from_urdf_string(XXE.format(path=secret))


def test_entity_bomb_is_refused_before_parsing_and_small(tmp_path, monkeypatch):
    """Quickly = before any XML parser runs (no parser is even called), with little memory."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    def no_parser(*args, **kwargs):
        raise AssertionError("an XML parser was called on an entity bomb")

    monkeypatch.setattr(ET, "fromstring", no_parser)
    monkeypatch.setattr(pin, "buildModelFromXML", no_parser)
    urdf = tmp_path / "bomb.urdf"
    urdf.write_text(BOMB)
    tracemalloc.start()
    with pytest.raises(gp.RigError, match="refused"):
        gp.Rig.from_urdf(urdf)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 2_000_000, peak  # the expansion would be 10^9 'lol's


def test_untrusted_files_through_attach_and_the_cli(tmp_path, capsys):
    from gimbalpin.model.build import attach_gimbal

    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET")
    urdf = tmp_path / "xxe.urdf"
    urdf.write_text(XXE.format(path=secret))
    with pytest.raises(gp.RigError, match="refused"):
        attach_gimbal(urdf, "base_link")
    state = tmp_path / "s.json"
    state.write_text('{"body": {"position": [0, 0, 0], "rpy": [0, 0, 0]}, '
                     '"gimbal": {"yaw": 0, "pitch": 0}, "point": {"position": [1, 0, 0]}}')
    bomb = tmp_path / "bomb.urdf"
    bomb.write_text(BOMB)
    for path in (urdf, bomb):
        assert main(["velocity", str(state), "--urdf", str(path)]) == 2
        err = capsys.readouterr().err
        assert "refused" in err and "TOP-SECRET" not in err
        assert len(err.strip().splitlines()) == 1


def test_missing_mesh_is_a_warning_and_the_kinematics_work(tmp_path, generic_state):
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="package://nowhere/meshes/hull.stl"/></geometry>')
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(text)
    with pytest.warns(gp.MissingMeshWarning, match="hull.stl"):
        rig = gp.Rig.from_urdf(urdf)
    m = gp.camera_motion(rig, generic_state)
    ref = gp.camera_motion(gp.Rig.default(), generic_state)
    assert (m.camera.twist_local == ref.camera.twist_local).all()
    (tmp_path / "nowhere" / "meshes").mkdir(parents=True)
    (tmp_path / "nowhere" / "meshes" / "hull.stl").write_text("solid x\nendsolid x\n")
    with warnings.catch_warnings():  # found through the URDF's own folder now
        warnings.simplefilter("error", gp.MissingMeshWarning)
        gp.Rig.from_urdf(urdf)


def test_oversized_and_binary_files(tmp_path, monkeypatch):
    from gimbalpin.model import urdf_io as urdfio

    big = tmp_path / "big.urdf"
    big.write_text("<robot name='x'>" + " " * 2000 + "</robot>")
    monkeypatch.setattr(urdfio, "MAX_URDF_BYTES", 1000)
    with pytest.raises(gp.InputFileError, match="larger than the limit for a URDF"):
        gp.Rig.from_urdf(big)
    monkeypatch.undo()
    binary = tmp_path / "bin.urdf"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(gp.InputFileError, match="UTF-8"):
        gp.Rig.from_urdf(binary)
