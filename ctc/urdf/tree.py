"""The URDF's kinematic tree: every joint end a link, one parent per link, one root, all links reached."""

from __future__ import annotations

from ctc.urdf.parse import MOVABLE, Urdf, file_error, links_below, movable_joints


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
    """Refuse links that are not one tree, or no movable joint left; sets ``urdf.root``."""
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
    if not any(j.kind in MOVABLE for j in urdf.joints):
        raise file_error(urdf, "the robot has no movable joint (all joints are fixed)")
    if not movable_joints(urdf):
        raise file_error(urdf, f"no movable joint is left after locking {', '.join(sorted(urdf.lock))}")
