"""A URDF's links and joints must make one tree, of bounded cost; say plainly where they do not.

Pinocchio's parser reports a link that is the child of two joints as a body it cannot find
elsewhere in the tree; this check, made before Pinocchio or yourdfpy sees the model, names the
link and the joints instead.

It also bounds what the tree will cost before anyone pays it (:mod:`gimbalpin.budgets`): a
190 KB URDF with 1,000 revolute joints would make Pinocchio's workspace grow past 20 GB (it
grows as the cube of the degrees of freedom), 6,000 nested links crash its parser (a
segmentation fault, no message; 250 do in a thread with a 512 KiB stack), 60,000 links take
minutes. So the links
(:data:`~gimbalpin.budgets.MAX_URDF_LINKS`), the moving joints' degrees of freedom
(:data:`~gimbalpin.budgets.MAX_URDF_DOF`) and the depth of the tree
(:data:`~gimbalpin.budgets.MAX_URDF_DEPTH`) are counted first, and every placement
(``<origin xyz rpy>`` of a joint, and of a link's inertial, visual and collision parts) must be
three finite numbers within :data:`~gimbalpin.budgets.MAX_URDF_OFFSET` [m] and
:data:`~gimbalpin.budgets.MAX_URDF_ANGLE` [rad]: a stabilizer 1e300 m from the body is a typo or
a crafted file, never a rig.
"""

from __future__ import annotations

from typing import Any

from ..budgets import (
    MAX_URDF_ANGLE,
    MAX_URDF_DEPTH,
    MAX_URDF_DOF,
    MAX_URDF_LINKS,
    MAX_URDF_OFFSET,
)
from ..errors import RigError

__all__ = ["JOINT_DOF", "check_cost", "check_placements", "check_tree"]

#: Degrees of freedom of each URDF joint type (an unknown type: Pinocchio says so).
JOINT_DOF = {"fixed": 0, "revolute": 1, "continuous": 1, "prismatic": 1, "planar": 3,
             "floating": 6}


def check_tree(root: Any, source: str) -> None:
    """Refuse a URDF whose links and joints are not one tree, saying what is wrong.

    ``root`` is the ``<robot>`` element (xml.etree or lxml). Checked: every link and joint
    name given once, every joint's parent and child a defined link, each link the child of at
    most one joint, exactly one root link. (Pinocchio's parser would report some of these as a
    missing body elsewhere in the tree.)

    Before all that, its cost (:func:`check_cost`) and its placements
    (:func:`check_placements`).

    Raises:
        RigError: naming the link or joint, or the bound exceeded.
    """
    links = [e.get("name") for e in root.findall("link")]
    joints = root.findall("joint")
    check_cost(root, source)
    check_placements(root, source)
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
    _check_depth(roots[0], parent_of, {j.get("name"): j for j in joints}, source)


def check_cost(root: Any, source: str) -> None:
    """Refuse a URDF with more links or moving degrees of freedom than the limits.

    Counted on the parsed elements, before any model is built: links (at most
    :data:`~gimbalpin.budgets.MAX_URDF_LINKS`) and the degrees of freedom of the moving joints
    (:data:`JOINT_DOF`; at most :data:`~gimbalpin.budgets.MAX_URDF_DOF`).

    Raises:
        RigError: the count and the limit, and why there is one.
    """
    n_links = len(root.findall("link"))
    if n_links > MAX_URDF_LINKS:
        raise RigError(f"{source}: refused: {n_links} links, more than gimbalpin takes "
                       f"({MAX_URDF_LINKS}: Pinocchio's parser takes time quadratic in them); "
                       "a rig needs far fewer: remove the links it does not use")
    joints = root.findall("joint")
    dof = sum(JOINT_DOF.get(str(j.get("type", "")), 1) for j in joints)
    if dof > MAX_URDF_DOF:
        moving = sum(1 for j in joints if JOINT_DOF.get(str(j.get("type", "")), 1))
        raise RigError(f"{source}: refused: {moving} moving joints with {dof} degrees of "
                       f"freedom, more than gimbalpin takes ({MAX_URDF_DOF}: Pinocchio's "
                       "workspace grows as their cube, 200 take 1 GB); make the joints the rig "
                       "does not move fixed")


def _check_depth(root_link: str, parent_of: dict[str, str], joints: dict[Any, Any],
                 source: str) -> None:
    """Refuse a tree deeper than :data:`~gimbalpin.budgets.MAX_URDF_DEPTH` (no recursion here)."""
    parent_link = {child: joints[j].find("parent").get("link") for child, j in parent_of.items()}
    depth: dict[str, int] = {root_link: 0}
    for link in parent_link:
        chain: list[str] = []
        seen: set[str] = set()
        node = link
        while node not in depth:  # walk up to a link whose depth is known
            if node in seen:
                raise RigError(f"{source}: not one tree of links: the joints make a loop "
                               f"through link {node!r}; remove one of its joints")
            seen.add(node)
            chain.append(node)
            node = parent_link[node]
        d = depth[node]
        for n in reversed(chain):
            d += 1
            depth[n] = d
            if d > MAX_URDF_DEPTH:
                raise RigError(f"{source}: refused: link {n!r} is {d} links deep, deeper than "
                               f"gimbalpin takes ({MAX_URDF_DEPTH}: Pinocchio's parser recurses "
                               "along the chain and can crash); a rig's chains are short")


def _numbers(text: str | None, default: str) -> list[float] | None:
    try:
        return [float(x) for x in (default if text is None else text).split()]
    except ValueError:
        return None


def check_placements(root: Any, source: str) -> None:
    """Refuse a placement that is not three finite numbers within the limits (module docstring).

    Checked: the ``<origin>`` of every joint and of every link's ``<inertial>``, ``<visual>``
    and ``<collision>``; ``xyz`` within +-:data:`~gimbalpin.budgets.MAX_URDF_OFFSET` [m],
    ``rpy`` within +-:data:`~gimbalpin.budgets.MAX_URDF_ANGLE` [rad].

    Raises:
        RigError: naming the joint or link, the attribute and its value.
    """
    places = [(f"joint {j.get('name')!r}", j.find("origin")) for j in root.findall("joint")]
    for link in root.findall("link"):
        for part in ("inertial", "visual", "collision"):
            for e in link.findall(part):
                places.append((f"link {link.get('name')!r} ({part})", e.find("origin")))
    for where, origin in places:
        if origin is None:
            continue
        for attr, bound, unit in (("xyz", MAX_URDF_OFFSET, "m"), ("rpy", MAX_URDF_ANGLE, "rad")):
            text = origin.get(attr)
            values = _numbers(text, "0 0 0")
            ok = values is not None and len(values) == 3 and all(
                abs(v) <= bound for v in values)  # NaN fails the comparison too
            if not ok:
                raise RigError(f"{source}: {where}: <origin {attr}={text!r}> must be three "
                               f"finite numbers within +-{bound:g} {unit}; a placement beyond "
                               "that is a typo (or a crafted file), never a rig")
