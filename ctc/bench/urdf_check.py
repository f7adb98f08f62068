"""The URDF check's cost on a large robot file, against Pinocchio's own load of the same file.

The workload is a "comb" of ``links`` links: a chain of ``movable`` revolute joints,
each of its links carrying a chain of fixed, welded links (sensor and cable frames
in a real file), ``links`` links in all and a depth of about ``movable`` +
``links / movable`` joints, well inside :data:`ctc.urdf.tree.MAX_TREE_DEPTH`. Every
link has an ``<inertial>``. The figure is the time of
:func:`ctc.urdf.validation.validate_urdf_text` (parse, tree, inertias, M(q) at four
configurations) and, as the ratio's anchor, of ``pin.buildModelFromXML`` on the
same text; both are medians of ``repeats`` runs.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import pinocchio as pin

from ctc.urdf.validation import validate_urdf_text

_INERTIAL = (
    '<inertial><origin xyz="0 0 0.05"/><mass value="0.5"/>'
    '<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>'
)


def comb_urdf(links: int = 10_000, movable: int = 100) -> str:
    """URDF text of ``links`` links (and a root): ``movable`` revolute joints in a chain, the others welded on."""
    parts = ['<robot name="comb"><link name="base"/>']
    rest = links - movable  # welded links, spread evenly over the teeth, the remainder on the last
    for i in range(movable):
        parent = "base" if i == 0 else f"arm{i - 1}"
        parts.append(f'<link name="arm{i}">{_INERTIAL}</link>')
        axis = ("1 0 0", "0 1 0", "0 0 1")[i % 3]
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="arm{i}"/>'
            f'<origin xyz="0 0 0.1" rpy="0.1 0 0"/><axis xyz="{axis}"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="2"/></joint>'
        )
        welded = rest // movable + (rest % movable if i == movable - 1 else 0)
        for k in range(welded):
            prev = f"arm{i}" if k == 0 else f"t{i}_{k - 1}"
            parts.append(f'<link name="t{i}_{k}">{_INERTIAL}</link>')
            parts.append(
                f'<joint name="f{i}_{k}" type="fixed"><parent link="{prev}"/><child link="t{i}_{k}"/>'
                '<origin xyz="0.01 0 0"/></joint>'
            )
    parts.append("</robot>")
    return "".join(parts)


def _median_times(call: Any, repeats: int) -> tuple[float, float]:
    """Median wall-clock and CPU seconds of ``call()``."""
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        call()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def urdf_check(links: int = 10_000, movable: int = 100, repeats: int = 3) -> dict[str, Any]:
    """Time the URDF check and Pinocchio's load of the :func:`comb_urdf` file.

    Returns:
        ``links``, ``movable_joints``, ``check_s`` and ``check_cpu_s`` (median wall-clock
        and CPU seconds of the check; the check runs on one thread, so CPU time is what it
        costs on a shared machine), ``pinocchio_load_s`` (median wall-clock seconds of
        ``pin.buildModelFromXML``) and ``ratio_vs_pinocchio`` (check_s / pinocchio_load_s).
    """
    text = comb_urdf(links, movable)
    check, check_cpu = _median_times(lambda: validate_urdf_text(text), repeats)
    load, _ = _median_times(lambda: pin.buildModelFromXML(text), repeats)
    return {
        "links": links,
        "movable_joints": movable,
        "check_s": check,
        "check_cpu_s": check_cpu,
        "pinocchio_load_s": load,
        "ratio_vs_pinocchio": check / load,
    }
