"""Untrusted URDFs (``gimbalpin.model.urdf_io``): a DTD is refused however the file is encoded,
only UTF-8 is read, lxml parses strictly what was checked, and an external entity never leaks a
file; entity bombs fail fast and small; missing meshes warn but never break the kinematics;
oversized and binary files are refused.

Each payload (a clean URDF, and DTDs: external, internal and parameter entities, an entity bomb,
lower-case and spaced spellings) is written in each encoding (UTF-8 with and without BOM,
UTF-16/32 in both byte orders with and without BOM, and UTF-8 bytes declaring another encoding)
and read through every route: ``read_urdf_text``, ``Rig.from_urdf``, ``attach_gimbal``, and the
CLI's ``urdf attach`` and ``velocity --urdf``."""

from __future__ import annotations

import codecs
import tracemalloc
import warnings

import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.model.build import GimbalParams, attach_gimbal
from gimbalpin.model.urdf_io import check_untrusted_xml, read_urdf_text

SECRET = "TOP-SECRET-5c1e9"
DECL = '<?xml version="1.0"?>'
CLEAN = gp.default_urdf_path().read_text()
assert CLEAN.startswith(DECL + "\n") and CLEAN.count('<robot name="uav_gimbal">') == 1
STATE = ('{"body": {"position": [0, 0, 0], "rpy": [0, 0, 0]}, "gimbal": {"yaw": 0, "pitch": 0}, '
         '"point": {"position": [1, 0, 0]}}')


def _with_dtd(dtd: str, name: str | None = None, content: str = "") -> str:
    """The default URDF with ``dtd`` after its XML declaration, the robot named ``name``, and
    ``content`` as the robot element's first text."""
    text = CLEAN.replace(DECL + "\n", DECL + "\n" + dtd + "\n", 1)
    return text.replace('<robot name="uav_gimbal">',
                        f'<robot name="{name or "uav_gimbal"}">{content}', 1)


_BOMB = ('<!DOCTYPE robot [\n <!ENTITY lol "lol">\n'
         + "".join(f' <!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">\n'
                   for i in range(1, 10)) + "]>")

#: payload -> text, given the secret file's path.
PAYLOADS = {
    "clean": lambda p: CLEAN,
    "external_entity": lambda p: _with_dtd(  # (XML allows no external entity in an attribute)
        f'<!DOCTYPE robot [<!ENTITY secret SYSTEM "file://{p}">]>', content="&secret;"),
    "internal_entity": lambda p: _with_dtd('<!DOCTYPE robot [<!ENTITY e "EXPANDED">]>', "&e;"),
    "parameter_entity": lambda p: _with_dtd(
        f'<!DOCTYPE robot [<!ENTITY % p SYSTEM "file://{p}"> %p;]>'),
    "entity_bomb": lambda p: _with_dtd(_BOMB, "&lol9;"),
    "lowercase_doctype": lambda p: _with_dtd("<!doctype robot>"),
    "spaced_doctype": lambda p: _with_dtd("<! \n DOCTYPE robot >"),
    "entity_without_doctype": lambda p: _with_dtd("<!ENTITY e 'x'>"),
}


def _declared(encoding: str):
    return lambda t: t.replace(DECL, f'<?xml version="1.0" encoding="{encoding}"?>', 1).encode()


def _utf7_hidden(t: str) -> bytes:
    """Declares UTF-7 and spells every '<!' as UTF-7's '+ADw-!': no '<!' byte is left."""
    return t.replace(DECL, '<?xml version="1.0" encoding="UTF-7"?>', 1) \
            .replace("<!", "+ADw-!").encode()


#: encoding -> bytes of a text. Only the first two are UTF-8.
ENCODINGS = {
    "utf-8": lambda t: t.encode(),
    "utf-8-bom": lambda t: codecs.BOM_UTF8 + t.encode(),
    "utf-16-le": lambda t: t.encode("utf-16-le"),
    "utf-16-be": lambda t: t.encode("utf-16-be"),
    "utf-16-le-bom": lambda t: codecs.BOM_UTF16_LE + t.encode("utf-16-le"),
    "utf-16-be-bom": lambda t: codecs.BOM_UTF16_BE + t.encode("utf-16-be"),
    "utf-32-le": lambda t: t.encode("utf-32-le"),
    "utf-32-be": lambda t: t.encode("utf-32-be"),
    "utf-32-le-bom": lambda t: codecs.BOM_UTF32_LE + t.encode("utf-32-le"),
    "utf-32-be-bom": lambda t: codecs.BOM_UTF32_BE + t.encode("utf-32-be"),
    "ebcdic": lambda t: t.encode("cp500"),
    "declared-iso-8859-1": _declared("ISO-8859-1"),
    "declared-utf-16": _declared("UTF-16"),
    "declared-utf-7-hidden-dtd": _utf7_hidden,
}
UTF8 = {"utf-8", "utf-8-bom"}


@pytest.fixture
def secret_file(tmp_path):
    path = tmp_path / "secret.txt"
    path.write_text(SECRET)
    return path


def _no_secret_anywhere(*texts, folder=None):
    for t in texts:
        assert SECRET not in t and "EXPANDED" not in t
    if folder is not None and folder.exists():
        for f in folder.rglob("*"):
            if f.is_file():
                assert SECRET.encode() not in f.read_bytes(), f


@pytest.mark.parametrize("encoding", list(ENCODINGS))
@pytest.mark.parametrize("payload", list(PAYLOADS))
def test_every_payload_in_every_encoding_through_every_route(tmp_path, secret_file, capsys,
                                                              payload, encoding):
    text = PAYLOADS[payload](secret_file)
    raw = ENCODINGS[encoding](text)
    path = tmp_path / "uav.urdf"
    path.write_bytes(raw)
    accepted = payload == "clean" and encoding in UTF8
    if payload != "clean" and not encoding.startswith(("utf-8", "declared-iso", "declared-utf-16")):
        assert b"<!" not in raw  # a byte-level check alone would have let this one through
    state = tmp_path / "s.json"
    state.write_text(STATE)
    out = tmp_path / "out"
    params = GimbalParams(prefix="g_")

    if accepted:
        assert read_urdf_text(path) == text  # the UTF-8 BOM dropped, nothing else changed
        gp.Rig.from_urdf(path)
        new, settings = attach_gimbal(path, "base_link", params)
        assert 'name="g_gimbal_pitch"' in new and settings.names["base_link"] == "base_link"
        assert main(["urdf", "attach", str(path), "--at", "base_link", "--prefix", "g_",
                     "--out", str(out)]) == 0
        assert main(["velocity", str(state), "--urdf", str(path)]) == 0
        captured = capsys.readouterr()
        _no_secret_anywhere(captured.out, captured.err, folder=out)
        return

    expected = gp.RigError if encoding in UTF8 else gp.InputFileError
    hint = "refused" if encoding in UTF8 else "UTF-8"
    for route in (lambda: read_urdf_text(path), lambda: gp.Rig.from_urdf(path),
                  lambda: attach_gimbal(path, "base_link", params)):
        with pytest.raises(expected, match=hint) as info:
            route()
        assert str(path) in str(info.value)
        _no_secret_anywhere(str(info.value))
    for argv in (["urdf", "attach", str(path), "--at", "base_link", "--prefix", "g_",
                  "--out", str(out)],
                 ["velocity", str(state), "--urdf", str(path)]):
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and str(path) in lines[0] and hint in lines[0], captured.err
        assert "Traceback" not in captured.err and captured.out == ""
        _no_secret_anywhere(captured.out, captured.err)
    assert not out.exists()  # nothing written


@pytest.mark.parametrize("payload", list(PAYLOADS))
@pytest.mark.parametrize("declared", [None, "UTF-8", "utf8", "ISO-8859-1", "UTF-16", "ASCII"])
def test_from_urdf_string_refuses_dtds_and_declared_encodings(secret_file, payload, declared):
    text = PAYLOADS[payload](secret_file)
    if declared is not None:
        text = text.replace(DECL, f'<?xml version="1.0" encoding="{declared}"?>', 1)
    if payload == "clean" and declared in (None, "UTF-8", "utf8"):
        rig = gp.Rig.from_urdf_string(text)
        assert rig.urdf_text == text
        assert check_untrusted_xml(("\ufeff" + text).encode(), "s") == text  # a BOM is dropped
        return
    with pytest.raises(gp.GimbalpinError) as info:
        gp.Rig.from_urdf_string(text)
    assert ("refused" if payload != "clean" and declared in (None, "UTF-8", "utf8")
            else "UTF-8") in str(info.value)
    _no_secret_anywhere(str(info.value))


def test_the_payloads_are_live_where_a_parser_is_not_told_otherwise(tmp_path, secret_file):
    """What the refusals protect against, with lxml as installed: its default parser expands
    an internal entity from UTF-16 bytes with no '<!' byte, and a parser that resolves entities
    reads the secret file. (If these stop holding, the tests above prove less.)"""
    from lxml import etree

    raw = _with_dtd('<!DOCTYPE robot [<!ENTITY e "EXPANDED">]>', "&e;").encode("utf-16-le")
    assert b"<!" not in raw
    assert etree.fromstring(raw).get("name") == "EXPANDED"
    xxe = PAYLOADS["external_entity"](secret_file).encode()
    parser = etree.XMLParser(resolve_entities=True, load_dtd=True, no_network=True)
    assert etree.fromstring(xxe, parser).text.startswith(SECRET)


MALFORMED = CLEAN.replace('<link name="camera_optical_frame"/>',
                          '<link name="camera_optical_frame">')  # never closed


def test_a_malformed_urdf_is_refused_never_recovered(tmp_path, capsys):
    import yourdfpy

    assert MALFORMED != CLEAN
    path = tmp_path / "broken.urdf"
    path.write_text(MALFORMED)
    # yourdfpy's own loader falls back to recover=True and makes a robot of it:
    recovered = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    assert "camera_optical_frame" in [link.name for link in recovered.robot.links]
    capsys.readouterr()  # (its logger's lines)
    with pytest.raises(gp.RigError, match=r"broken.urdf: not well-formed XML .*line \d+"):
        attach_gimbal(path, "base_link", GimbalParams(prefix="g_"))
    out = tmp_path / "out"
    assert main(["urdf", "attach", str(path), "--at", "base_link", "--prefix", "g_",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not well-formed" in err, err
    assert not out.exists()


@pytest.mark.parametrize("bad, needle", [
    (CLEAN.replace("<robot", "<robot\0", 1), "NUL"),
    (CLEAN.replace("<robot", "<!-- a comment is fine --><![CDATA[ ]]><!X", 1), "refused"),
    # (a comment that mentions <!DOCTYPE is text: accepted since issue 22, tests/model/)
])
def test_nul_and_other_markup_declarations(tmp_path, bad, needle):
    path = tmp_path / "x.urdf"
    path.write_text(bad)
    with pytest.raises(gp.GimbalpinError, match=needle):
        read_urdf_text(path)


def test_comments_and_cdata_are_not_declarations(tmp_path):
    text = CLEAN.replace('<robot name="uav_gimbal">',
                         '<!-- note --><robot name="uav_gimbal"><![CDATA[ x ]]>', 1)
    path = tmp_path / "ok.urdf"
    path.write_text(text)
    assert read_urdf_text(path) == text
    attach_gimbal(path, "base_link", GimbalParams(prefix="g_"))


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
