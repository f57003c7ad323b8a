"""URDF joint order for Pinocchio's mimic joints.

Pinocchio (4.1) adds a URDF's joints depth first, visiting the children of a
link in urdfdom's order, which is the alphabetical order of the joint names
(urdfdom keeps joints in a ``std::map``). A mimic joint can only follow a joint
already added, so a follower whose name sorts before its leader's fails to
build: ``The parent joint of the mimic joint is not in the kinematic tree``.
Real grippers do this: Robotiq's 2F-85 description has
``robotiq_85_left_inner_knuckle_joint`` follow ``robotiq_85_left_knuckle_joint``,
its sibling.

:func:`mimic_order` finds such a file and gives joint names that sort in a
depth-first order in which every leader precedes its followers (siblings stay
alphabetical wherever that already works), so that the file can be built from a
copy with those names, and the model's names be put back afterwards.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping


def _tree(root: ET.Element) -> tuple[dict[str, list[tuple[str, str]]], set[str]]:
    """Per link its (joint, child link) pairs, alphabetical by joint; the child links."""
    children: dict[str, list[tuple[str, str]]] = {}
    child_links = set()
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        p, c = parent.get("link", ""), child.get("link", "")
        children.setdefault(p, []).append((j.get("name", ""), c))
        child_links.add(c)
    for pairs in children.values():
        pairs.sort()
    return children, child_links


def _subtree(children: Mapping[str, list[tuple[str, str]]], link: str) -> set[str]:
    """The joints below ``link`` (iterative: a chain may be longer than Python's stack)."""
    out, stack, seen = set(), [link], {link}
    while stack:
        for joint, child in children.get(stack.pop(), []):
            if child not in seen:
                seen.add(child)
                out.add(joint)
                stack.append(child)
    return out


def _depth_first(
    children: Mapping[str, list[tuple[str, str]]],
    roots: list[str],
    leaders: Mapping[str, str],
    reorder: bool,
) -> list[str]:
    """Joint names depth first; with ``reorder``, a sibling subtree waits for its leaders."""
    order: list[str] = []
    done: set[str] = set()
    seen: set[str] = set(roots)

    def pending(link: str) -> list[tuple[str, str]]:
        out = [p for p in children.get(link, []) if p[1] not in seen]
        seen.update(child for _, child in out)
        return out

    stack = [pending(r) for r in reversed(roots)]
    while stack:
        todo = stack[-1]
        if not todo:
            stack.pop()
            continue
        pick = 0
        if reorder:
            for k, (joint, child) in enumerate(todo):
                inside = {joint} | _subtree(children, child)
                if all(leaders[f] in done or leaders[f] in inside for f in inside & leaders.keys()):
                    pick = k
                    break
        joint, child = todo.pop(pick)
        order.append(joint)
        done.add(joint)
        stack.append(pending(child))
    return order


def mimic_order(root: ET.Element, leaders: Mapping[str, str]) -> dict[str, str] | None:
    """New joint names that make Pinocchio add every mimic leader before its followers.

    Args:
        root: the URDF's ``<robot>`` element.
        leaders: follower joint name → leader joint name.

    Returns:
        Old name → new name for every joint (names that sort in the repaired
        depth-first order), or None when urdfdom's own order already has each
        leader first (or no order can: the file is left to Pinocchio's message).
    """
    if not leaders:
        return None
    children, child_links = _tree(root)
    roots = sorted(link for link in children if link not in child_links)

    def leaders_first(order: list[str]) -> bool:
        rank = {j: k for k, j in enumerate(order)}
        return all(rank.get(lead, -1) < rank.get(f, -1) for f, lead in leaders.items())

    if leaders_first(_depth_first(children, roots, leaders, reorder=False)):
        return None
    order = _depth_first(children, roots, leaders, reorder=True)
    if not leaders_first(order):
        return None
    width = len(str(len(order)))
    return {joint: f"j{k:0{width}d}" for k, joint in enumerate(order)}
