"""The README's promise about comments: a markup declaration is refused, decided on the parsed
document, so a comment or a CDATA section that merely mentions ``<!DOCTYPE`` is accepted.

Generated (seeded) variants: mentions of declarations (``<!DOCTYPE``, ``<!ENTITY``, with an
internal subset, an external entity, in any case) inside comments and CDATA sections, placed
before, inside and after the robot element, load through every route (the reader, the rig,
attach, the command line); the same declarations as markup (before the root, after it, inside
it, lowercased, spaced) are refused, naming the declaration and its line, and no entity is ever
expanded."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.model.build import GimbalParams, attach_gimbal
from gimbalpin.model.urdf_io import read_urdf_text

CLEAN = gp.default_urdf_path().read_text()
ROOT = '<robot name="uav_gimbal">'
STATE = {"body": {"position": [0, 0, 30], "rpy": [0, 0, 0]}, "gimbal": {"yaw": 0, "pitch": 0.5},
         "point": {"position": [10, 0, 0]}}
MENTIONS = ['<!DOCTYPE robot [<!ENTITY e "EXPANDED">]>', "<!doctype robot>", "<! DOCTYPE x >",
            '<!ENTITY secret SYSTEM "file:///etc/passwd">', "<!ELEMENT robot ANY>",
            '<!DOCTYPE robot SYSTEM "http://example.com/x.dtd">',
            "<!ATTLIST robot a CDATA #IMPLIED>"]


def _mention(rng: np.random.Generator) -> tuple[str, str]:
    """(URDF text that mentions a declaration harmlessly, where)."""
    text = str(rng.choice(MENTIONS))
    wrapper = str(rng.choice(["comment", "cdata"]))
    where = str(rng.choice(["before the root", "inside the root", "after the root"]))
    if wrapper == "cdata" and where != "inside the root":
        where = "inside the root"  # CDATA is character data: inside an element only
    block = f"<!-- {text} -->" if wrapper == "comment" else f"<![CDATA[ {text} ]]>"
    if where == "before the root":
        return CLEAN.replace(ROOT, block + "\n" + ROOT, 1), f"{wrapper} {where}"
    if where == "inside the root":
        return CLEAN.replace(ROOT, ROOT + block, 1), f"{wrapper} {where}"
    return CLEAN.rstrip() + "\n" + block + "\n", f"{wrapper} {where}"


def test_mentions_in_comments_and_cdata_load_everywhere(tmp_path, capsys):
    rng = np.random.default_rng(22)
    state = tmp_path / "s.json"
    state.write_text(json.dumps(STATE))
    seen = set()
    for case in range(14):
        text, where = _mention(rng)
        seen.add(where)
        path = tmp_path / f"m{case}.urdf"
        path.write_text(text)
        assert read_urdf_text(path) == text, where
        gp.Rig.from_urdf(path)
        attach_gimbal(path, "base_link", GimbalParams(prefix="g_"))
        assert main(["velocity", str(state), "--urdf", str(path)]) == 0, where
        out = capsys.readouterr()
        assert "EXPANDED" not in out.out and out.err == "", (where, out.err)
    assert len(seen) >= 3


DECLARATIONS = [
    ("before the root", lambda d: CLEAN.replace(ROOT, d + ROOT, 1)),
    ("after the root", lambda d: CLEAN.rstrip() + d + "\n"),
    ("inside the root", lambda d: CLEAN.replace(ROOT, ROOT + d, 1)),
    ("after a comment", lambda d: CLEAN.replace(ROOT, "<!-- fine -->" + d + ROOT, 1)),
]


@pytest.mark.parametrize("where, place", DECLARATIONS, ids=[w for w, _ in DECLARATIONS])
@pytest.mark.parametrize("decl", MENTIONS)
def test_declarations_as_markup_are_refused(where, place, decl):
    text = place(decl)
    with pytest.raises(gp.RigError, match=r"refused: the file declares <!\w* \.\.\.> at line "
                                          r"\d+") as info:
        gp.Rig.from_urdf_string(text, source="x.urdf")
    assert "EXPANDED" not in str(info.value)
    word = decl[2:].split()[0].upper() if decl[2] != " " else "DOCTYPE"
    assert f"<!{word}" in str(info.value) or "<! " in decl


def test_the_line_named_is_the_declarations():
    text = CLEAN.replace(ROOT, "<!-- one\ntwo\nthree <!DOCTYPE x> -->\n" + ROOT, 1)
    gp.Rig.from_urdf_string(text)  # a mention: fine
    lines = CLEAN[:CLEAN.index(ROOT)].count("\n") + 1
    bad = CLEAN.replace(ROOT, "\n\n<!DOCTYPE robot>" + ROOT, 1)
    with pytest.raises(gp.RigError, match=rf"at line {lines + 2} "):
        gp.Rig.from_urdf_string(bad)
