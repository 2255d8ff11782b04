"""URDFs whose links are not one tree (``gimbalpin.model.urdf_tree``): a link with two parents, a
joint naming a missing link, a name given twice, a link joined to nothing: each named, by
``Rig.from_urdf`` and by attach. Generated (seeded) variants."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.model.build import GimbalParams, attach_gimbal


def _links_and_joints():
    import xml.etree.ElementTree as ET

    root = ET.fromstring(gp.default_urdf_path().read_text())
    return ([e.get("name") for e in root.findall("link")],
            [e.get("name") for e in root.findall("joint")])


def test_links_that_are_not_one_tree_are_named(tmp_path):
    rng = np.random.default_rng(13)
    links, _ = _links_and_joints()
    text = gp.default_urdf_path().read_text()
    path = tmp_path / "r.urdf"
    for case in range(20):
        child = str(rng.choice(links[1:]))
        parent = str(rng.choice([x for x in links if x != child]))
        kind = case % 4
        if kind == 0:  # a second parent joint
            extra = (f'<joint name="extra_{case}" type="fixed"><parent link="{parent}"/>'
                     f'<child link="{child}"/></joint>')
            want = rf"link '{child}' is the child of two joints \('.*' and 'extra_{case}'\)"
        elif kind == 1:  # a joint naming a link that is not there
            extra = (f'<joint name="extra_{case}" type="fixed"><parent link="{parent}"/>'
                     f'<child link="ghost_{case}"/></joint>')
            want = rf"joint 'extra_{case}' names the child link 'ghost_{case}'"
        elif kind == 2:  # a name given twice
            extra = f'<link name="{child}"/>'
            want = rf"the link name '{child}' is defined twice"
        else:  # a link joined to nothing
            extra = f'<link name="loose_{case}"/>'
            want = r"not one tree of links: 2 links are no joint's child"
        path.write_text(text.replace("</robot>", extra + "</robot>"))
        with pytest.raises(gp.RigError, match=want):
            gp.Rig.from_urdf(path)
        with pytest.raises(gp.RigError, match=want):
            attach_gimbal(path, "base_link", GimbalParams(prefix="g_"))
