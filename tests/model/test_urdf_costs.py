"""A URDF's cost is bounded before Pinocchio sees the tree, and no URDF crashes the process.

Generated (seeded) URDFs over each bound of gimbalpin.budgets: moving joints of every type (their
degrees of freedom), links (flat and nested), the depth of the tree, placements (every
``<origin>`` of joints and links' parts: huge, NaN, infinite, malformed). Through the library
(a RigError naming the file and the bound, Pinocchio never called) and the command line, in a
child under a memory cap (tests/capped.py): 1,000 joints (20 GB before the fix) and 6,000 nested
links (a segmentation fault before) are one line, exit 2, at once. Placements at the bounds load.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from capped import one_line_refusal, run
from gimbalpin.budgets import (
    MAX_URDF_ANGLE,
    MAX_URDF_DEPTH,
    MAX_URDF_DOF,
    MAX_URDF_LINKS,
    MAX_URDF_OFFSET,
)
from gimbalpin.model.urdf_tree import JOINT_DOF

BASE = gp.default_urdf_path().read_text()
STATE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7]},
         "gimbal": {"yaw": 0.35, "pitch": 0.6}, "point": {"position": [20.0, 28.0, 0.0]}}
LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
N_BASE = BASE.count("<link name=")  # the bundled rig's own links


def extra(n: int, kinds: list[str], nested: bool, origin: str = "0.01 0 0") -> str:
    """The bundled rig with ``n`` more links hung from base_link, each by a joint of a kind."""
    parts, parent = [], "base_link"
    for i in range(n):
        kind = kinds[i % len(kinds)]
        axis = "" if kind in ("fixed", "floating") else '<axis xyz="0 0 1"/>'
        limit = LIMIT if kind in ("revolute", "prismatic") else ""
        parts.append(f'<link name="x{i}"/><joint name="xj{i}" type="{kind}"><parent '
                     f'link="{parent}"/><child link="x{i}"/><origin xyz="{origin}"/>{axis}'
                     f'{limit}</joint>')
        if nested:
            parent = f"x{i}"
    return BASE.replace("</robot>", "".join(parts) + "</robot>")


@pytest.fixture
def no_pinocchio(monkeypatch):
    """Pinocchio's builder must not be reached for a refused URDF."""
    def refuse(*a, **k):
        raise AssertionError("Pinocchio saw a URDF that should have been refused first")

    monkeypatch.setattr(pin, "buildModelFromXML", refuse)


def test_moving_joints_beyond_the_bound_are_refused_before_pinocchio(no_pinocchio):
    rng = np.random.default_rng(1)
    moving = [k for k, dof in JOINT_DOF.items() if dof]
    for case in range(12):
        kinds = list(rng.choice(moving, size=int(rng.integers(1, 4))))
        per = np.mean([JOINT_DOF[k] for k in kinds])
        n = int(MAX_URDF_DOF / per) + int(rng.integers(2, 40)) * (1 + case % 3 * 10)
        text = extra(n, kinds + ["fixed"] * int(rng.integers(0, 2)), bool(rng.integers(0, 2)))
        with pytest.raises(gp.RigError, match=r"case\d+\.urdf: refused: \d+ moving joints with "
                                              r"\d+ degrees of freedom, more than gimbalpin "
                                              rf"takes \({MAX_URDF_DOF}"):
            gp.Rig.from_urdf_string(text, source=f"case{case}.urdf")


def test_links_beyond_the_bound_are_refused_before_pinocchio(no_pinocchio):
    rng = np.random.default_rng(2)
    for _ in range(4):
        n = MAX_URDF_LINKS + int(rng.integers(1, 3000))
        with pytest.raises(gp.RigError, match=rf"refused: {n + N_BASE} links, more than gimbalpin "
                                              rf"takes \({MAX_URDF_LINKS}"):
            gp.Rig.from_urdf_string(extra(n, ["fixed"], nested=False))


def test_a_tree_deeper_than_the_bound_is_refused_before_pinocchio(no_pinocchio):
    for n in (MAX_URDF_DEPTH + 1, MAX_URDF_DEPTH + 7, 3 * MAX_URDF_DEPTH, 1900):
        with pytest.raises(gp.RigError, match=rf"links deep, deeper than gimbalpin takes "
                                              rf"\({MAX_URDF_DEPTH}"):
            gp.Rig.from_urdf_string(extra(n, ["fixed"], nested=True))


def test_the_bounds_themselves_load():
    rig = gp.Rig.from_urdf_string(extra(MAX_URDF_DOF - 4, ["revolute"], nested=False))
    assert rig.model.nv == 6 + MAX_URDF_DOF  # the free-flyer and every joint
    gp.Rig.from_urdf_string(extra(MAX_URDF_DEPTH, ["fixed"], nested=True))  # deepest: x{n-1}
    gp.Rig.from_urdf_string(extra(MAX_URDF_LINKS - N_BASE, ["fixed"], nested=False))


def _place(where: str, value: str, attr: str) -> str:
    """The bundled rig with ``attr`` of one ``<origin>`` (a joint's, or a new link's part) set."""
    if where == "joint":
        old = '<origin xyz="0.12 -0.03 -0.09" rpy="0 0 0"/>'
        new = (f'<origin xyz="{value}"/>' if attr == "xyz" else
               f'<origin xyz="0.12 -0.03 -0.09" rpy="{value}"/>')
        return BASE.replace(old, new, 1)
    inner = ("<mass value='1'/>" if where == "inertial" else
             "<geometry><box size='1 1 1'/></geometry>")
    return BASE.replace("</robot>", f'<link name="extra"><{where}><origin {attr}="{value}"/>'
                        f"{inner}</{where}></link><joint name=\"ej\" type=\"fixed\"><parent "
                        'link="base_link"/><child link="extra"/></joint></robot>')


def test_placements_beyond_the_bounds_are_refused(no_pinocchio):
    rng = np.random.default_rng(3)
    bad = ["1e300", "-1e300", "nan", "inf", "-inf", "1e7", "2e6", "1 2", "1 2 3 4", "a b c"]
    for _ in range(30):
        where = str(rng.choice(["joint", "visual", "inertial", "collision"]))
        attr = str(rng.choice(["xyz", "rpy"]))
        token = str(rng.choice(bad))
        comps = ["0.1"] * 3
        comps[int(rng.integers(0, 3))] = token
        value = token if " " in token else " ".join(comps)
        text = _place(where, value, attr)
        with pytest.raises(gp.RigError, match=rf"<origin {attr}='{value}'> must be three finite "
                                              r"numbers within"):
            gp.Rig.from_urdf_string(text)


def test_placements_at_the_bounds_load():
    for where, attr, v in (("joint", "xyz", MAX_URDF_OFFSET), ("visual", "rpy", MAX_URDF_ANGLE),
                           ("inertial", "xyz", -MAX_URDF_OFFSET)):
        gp.Rig.from_urdf_string(_place(where, f"{v:g} 0 0", attr))


@pytest.mark.parametrize("kind", ["1000 revolute joints", "200 planar joints",
                                  "6000 nested links", "60000 links", "stabilizer at 1e300 m"])
def test_costly_urdfs_are_one_line_at_once_on_the_command_line(tmp_path, kind):
    n = int(kind.split()[0]) if kind[0].isdigit() else 0
    if "revolute" in kind:
        text = extra(n, ["revolute"], nested=False)
    elif "planar" in kind:
        text = extra(n, ["planar"], nested=True)
    elif "nested" in kind:
        text = extra(n, ["fixed"], nested=True)
    elif "60000" in kind:
        text = extra(n, ["fixed"], nested=False)
    else:
        text = BASE.replace('<origin xyz="0.12 -0.03 -0.09"', '<origin xyz="1e300 -0.03 -0.09"')
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    (tmp_path / "s.json").write_text(json.dumps(STATE))
    for argv in (["check", "--samples", "5", "--urdf", str(urdf)],
                 ["velocity", str(tmp_path / "s.json"), "--urdf", str(urdf)],
                 ["urdf", "attach", str(urdf), "--at", "base_link", "--prefix", "g_", "--out",
                  str(tmp_path / "out")]):
        r = run(argv, cwd=tmp_path, cap=1 << 30, timeout=60)  # 1 GiB: 200 joints need more
        assert one_line_refusal(r, "r.urdf") is None, (kind, argv, r.returncode, r.stderr[-300:])
        assert "refused" in r.stderr or "must be three finite numbers" in r.stderr
    assert not (tmp_path / "out").exists()
