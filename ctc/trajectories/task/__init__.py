"""Task-space trajectories: desired motions of one frame (issue 23), for the ``task_space`` controller.

One module per kind: :mod:`.line` (``task_line``), :mod:`.circle` (``task_circle``), :mod:`.waypoints`
(``task_waypoints``), :mod:`.data` (``task_data``); poses, the sample record and the quintic timing in
:mod:`.base`. Positions [m] and rotations in the world frame; velocities and accelerations world-aligned.
"""

from ctc.trajectories.task.base import CURRENT, Pose, TaskSample, TaskTrajectory
from ctc.trajectories.task.circle import TaskCircle
from ctc.trajectories.task.data import TaskData
from ctc.trajectories.task.line import TaskLine
from ctc.trajectories.task.waypoints import TaskWaypoints

__all__ = ["CURRENT", "TASK_TRAJECTORIES", "Pose", "TaskCircle", "TaskData", "TaskLine", "TaskSample",
           "TaskTrajectory", "TaskWaypoints"]  # fmt: skip

#: The task-space kinds by name.
TASK_TRAJECTORIES: dict[str, type[TaskTrajectory]] = {
    c.kind: c for c in (TaskLine, TaskCircle, TaskWaypoints, TaskData)
}
