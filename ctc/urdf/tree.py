"""The URDF's kinematic tree: joint ends, one parent per link, one root, all links reached, depth, mimics.

Pinocchio's URDF parser walks the tree recursively, and a deep enough tree overflows
its stack: a chain of one revolute and 3 800 fixed joints (or 3 800 revolute ones)
crashes the process (segmentation fault, nothing printed) with the default 8 MiB stack
of pin 4.1 here, 3 600 still loads. :func:`check_tree` refuses trees deeper than
:data:`MAX_TREE_DEPTH` joints before Pinocchio reads them.

Pinocchio builds the joints depth first, the children of a link in the order of their
joint names (urdfdom keeps them in a sorted map): :func:`pinocchio_order`. A mimic
joint must come after the joint it mimics in that order (Pinocchio 4.1 refuses it
otherwise), and may not mimic a mimic joint or a joint with another number of
configuration entries (continuous vs revolute).
"""

from __future__ import annotations

from ctc.urdf.parse import MOVABLE, Joint, Urdf, child_joints, file_error, links_below, movable_joints

#: Trees deeper than this many joints (root to the farthest link) are refused; Pinocchio crashes past ~3 700.
MAX_TREE_DEPTH = 1000


def parent_joints(urdf: Urdf) -> dict[str, str]:
    """Child link -> its parent joint; refuses a joint end that is no link, and a link with two parents."""
    parent_of: dict[str, str] = {}
    for j in urdf.joints:
        for end in (j.parent, j.child):
            if end not in urdf.links:
                raise file_error(
                    urdf, f"joint {j.name!r} refers to link {end!r}, which does not exist", joint=j.name, link=end
                )
        if j.child in parent_of:
            raise file_error(
                urdf,
                f"link {j.child!r} has two parent joints: {parent_of[j.child]!r} and {j.name!r}",
                link=j.child,
                joint=j.name,
            )
        parent_of[j.child] = j.name
    return parent_of


def check_tree(urdf: Urdf) -> None:
    """Refuse links that are not one tree, a tree too deep, bad mimics, or no movable joint left; sets ``urdf.root``.

    Locking a joint that others mimic locks them too: they are added to ``urdf.lock``.
    """
    parent_of = parent_joints(urdf)
    roots = [name for name in urdf.links if name not in parent_of]
    if not urdf.links:
        raise file_error(urdf, "the robot has no <link> element")
    if not roots:
        raise file_error(urdf, "no root link: every link has a parent joint (the joints form a cycle)")
    if len(roots) > 1:
        raise file_error(urdf, f"expected one tree, got {len(roots)} root links: {', '.join(roots[:5])}", link=roots[1])
    urdf.root = roots[0]
    reached = set(links_below(urdf, urdf.root))
    lost = [name for name in urdf.links if name not in reached]
    if lost:
        raise file_error(
            urdf, f"links not connected to root {urdf.root!r} (a cycle): {', '.join(lost[:5])}", link=lost[0]
        )
    _check_depth(urdf)
    if not any(j.kind in MOVABLE for j in urdf.joints):
        raise file_error(urdf, "the robot has no movable joint (all joints are fixed)")
    _check_mimics(urdf)
    if not movable_joints(urdf):
        raise file_error(urdf, f"no movable joint is left after locking {', '.join(sorted(urdf.lock))}")


def _check_depth(urdf: Urdf) -> None:
    """Refuse a tree with a link more than :data:`MAX_TREE_DEPTH` joints from the root (breadth first, no recursion)."""
    level, depth = [urdf.root], 0
    while level:
        nxt = [j.child for link in level for j in child_joints(urdf, link)]
        if nxt:
            depth += 1
        if depth > MAX_TREE_DEPTH:
            raise file_error(
                urdf,
                f"the tree is more than {MAX_TREE_DEPTH} joints deep (link {nxt[0]!r} is {depth} joints from the "
                "root): Pinocchio's URDF parser would overflow its stack and crash",
                link=nxt[0],
            )
        level = nxt


def pinocchio_order(urdf: Urdf) -> list[Joint]:
    """Every joint in the order Pinocchio builds them: depth first, siblings by joint name."""
    order: list[Joint] = []
    stack = sorted(child_joints(urdf, urdf.root), key=lambda j: j.name, reverse=True)
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(sorted(child_joints(urdf, j.child), key=lambda c: c.name, reverse=True))
    return order


def _check_mimics(urdf: Urdf) -> None:
    """Refuse mimics of missing, fixed, mimic or later-built joints, or of another configuration size."""
    if not any(j.mimic is not None for j in urdf.joints):
        return
    position = {j.name: k for k, j in enumerate(pinocchio_order(urdf))}
    by_name = {j.name: j for j in urdf.joints}
    for j in urdf.joints:
        if j.mimic is None:
            continue
        target = by_name.get(j.mimic.joint)
        what = f"joint {j.name!r} mimics joint {j.mimic.joint!r}"
        if target is None:
            raise file_error(urdf, f"{what}, which does not exist", joint=j.name)
        if target is j or target.kind not in MOVABLE:
            why = "itself" if target is j else f"a {target.kind} joint"
            raise file_error(urdf, f"{what}: it cannot mimic {why}", joint=j.name)
        if target.mimic is not None:
            raise file_error(
                urdf, f"{what}, itself a mimic of {target.mimic.joint!r}: mimic the joint it mimics", joint=j.name
            )
        if (target.kind == "continuous") != (j.kind == "continuous"):
            raise file_error(
                urdf,
                f"{what}: a {j.kind} joint cannot mimic a {target.kind} one (other configuration size)",
                joint=j.name,
            )
        if position[target.name] > position[j.name]:
            raise file_error(
                urdf,
                f"{what}, which Pinocchio builds after it (depth first, siblings by joint name): "
                "Pinocchio 4.1 cannot build that mimic; rename the joints so that the mimicked one comes first",
                joint=j.name,
            )
        if target.name in urdf.lock:
            urdf.lock = urdf.lock | {j.name}
