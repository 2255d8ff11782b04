"""A URDF's links and joints must make one tree; say plainly where they do not.

Pinocchio's parser reports a link that is the child of two joints as a body it cannot find
elsewhere in the tree; this check, made before Pinocchio or yourdfpy sees the model, names the
link and the joints instead.
"""

from __future__ import annotations

from typing import Any

from ..errors import RigError

__all__ = ["check_tree"]


def check_tree(root: Any, source: str) -> None:
    """Refuse a URDF whose links and joints are not one tree, saying what is wrong.

    ``root`` is the ``<robot>`` element (xml.etree or lxml). Checked: every link and joint
    name given once, every joint's parent and child a defined link, each link the child of at
    most one joint, exactly one root link. (Pinocchio's parser would report some of these as a
    missing body elsewhere in the tree.)

    Raises:
        RigError: naming the link or joint.
    """
    links = [e.get("name") for e in root.findall("link")]
    joints = root.findall("joint")
    for kind, names in (("link", links), ("joint", [j.get("name") for j in joints])):
        seen: set[Any] = set()
        for name in names:
            if name in seen:
                raise RigError(f"{source}: the {kind} name {name!r} is defined twice; give each "
                               f"{kind} its own name")
            seen.add(name)
    defined = set(links)
    parent_of: dict[str, str] = {}
    for j in joints:
        jname = j.get("name")
        for end in ("parent", "child"):
            e = j.find(end)
            link = e.get("link") if e is not None else None
            if link is None:
                raise RigError(f"{source}: joint {jname!r} has no <{end} link=...>")
            if link not in defined:
                raise RigError(f"{source}: joint {jname!r} names the {end} link {link!r}, which "
                               "the URDF does not define")
        child = j.find("child").get("link")
        if child in parent_of:
            raise RigError(f"{source}: link {child!r} is the child of two joints "
                           f"({parent_of[child]!r} and {jname!r}); in a URDF each link hangs "
                           "from one joint (a tree): remove one, or give it its own link")
        parent_of[child] = jname
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        why = ("every link is a joint's child: the joints make a loop" if not roots else
               f"{len(roots)} links are no joint's child ({', '.join(map(repr, roots[:5]))}"
               f"{', ...' if len(roots) > 5 else ''}): join them to the tree")
        raise RigError(f"{source}: not one tree of links: {why}")
