# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: -all
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
# ---

# %% [markdown]
# # Task space: the UR5's tool along a line, with the error dynamics of eq. (5)
#
# Computed torque in task space linearises the error of a frame instead of the joints': the tool's pose
# error obeys ë + K_d ė + K_p e = 0 exactly (exact model, continuous control), here from a 2 cm offset at the
# start while the tool follows a straight line with its orientation turning along the geodesic.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc
from ctc.controller import TaskSpace
from ctc.trajectories.task import TaskLine

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "task_space"
OUT.mkdir(parents=True, exist_ok=True)

robot = ctc.load_robot("ur5")
q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
gains = ctc.gains_from_wn_zeta(8.0, 0.9).to_gains(6)  # per task axis: K_p = 64, K_d = 14.4
law = TaskSpace(robot, gains, frame="tool0", task="pose")
pose0 = np.array(law.frame_pose(q0).vector())  # [x, y, z, rx, ry, rz] of the tool at q0 [m, rad]
start = pose0 + np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])  # 2 cm from where the tool is: the initial error
end = pose0 + np.array([0.15, 0.10, -0.05, 0.0, 0.0, 0.3])  # 18 cm away, the rotation vector's z grown by 0.3 rad
line = TaskLine(end=list(end), duration=2.0, start=list(start))
result = ctc.simulate(robot, law, line, duration=2.5, q0=q0, v0=np.zeros(6))
print("engine:", result.info.engine, " max |task error|:", result.info.task["max_abs_task_error"])

# %%
t = result.t
zeta, wn = 0.9, 8.0
wd = wn * np.sqrt(1 - zeta**2)  # eq. (5) from e(0) = 20 mm, ė(0) = 0, ζ = 0.9, ω_n = 8 rad/s:
design = 0.02 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
print("measured e_x − eq. (5) [m]:", np.max(np.abs(result.ex[:, 0] - design)))
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for k, axis in enumerate(("x", "y", "z")):
    left.plot(t, 1e3 * result.ex[:, k], label=f"e_{axis}")
left.plot(t, 1e3 * design, "k:", lw=2, label="eq. (5), analytic")
left.set(xlabel="t [s]", ylabel="position error [mm]", title="the tool's error: eq. (5) in task space")
left.legend(frameon=False)
right.plot(result.x_des[:, 0], result.x_des[:, 1], color="0.6", lw=4, label="desired")
right.plot(result.x[:, 0], result.x[:, 1], color="C0", label="tool")
right.set(xlabel="x [m]", ylabel="y [m]", title="the path seen from above", aspect="equal")
right.legend(frameon=False)
for ax in (left, right):
    ax.grid(alpha=0.3)
fig.savefig(OUT / "task_space_line.png", dpi=120)
