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
# # Your own URDF: check it, then control it
#
# Any fixed-base URDF loads (a file path, `two_link`, or an example-robot-data name; `CTC_URDF` picks
# another here). `ctc.check_robot` checks Sec. 2's properties of its model (M symmetric and positive
# definite, Ṁ − 2C skew, G = ∂U/∂q, ...); then computed torque moves it from its start to a target with
# gains from time-domain specs (5 % overshoot, 0.5 s settling), its controller sampled at 1 kHz.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "own_urdf"
OUT.mkdir(parents=True, exist_ok=True)

robot = ctc.load_robot(os.environ.get("CTC_URDF", "ur5"))  # your file: ctc.load_robot("path/to/arm.urdf")
report = ctc.check_robot(robot, samples=100)
print(report.table())
assert report.passed

# %%
q_start = robot.q_ref  # the reference configuration (the URDF's zero)
q_end = q_start + np.linspace(0.4, -0.4, robot.nv)  # a joint-space move of ±0.4 rad
motion = ctc.Quintic(q_start, q_end, duration=1.5)
gains = ctc.gains_from_overshoot_settling(5.0, 0.5)
controller = ctc.ComputedTorque(robot, gains)
result = ctc.simulate(robot, controller, motion, duration=2.0, control_period=1e-3)
print("max |e| [rad] per joint:", result.max_abs_error())
print("max |tau| [N m] per joint:", result.max_abs_torque())

# %%
fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
for j, name in enumerate(result.v_names):
    top.plot(result.t, 1e3 * result.e[:, j], label=name)
    bottom.plot(result.t, result.tau[:, j], label=name)
top.set(ylabel="e [mrad]", title=f"{robot.name}: computed torque, 1 kHz, 5 % / 0.5 s gains")
bottom.set(xlabel="t [s]", ylabel="τ [N m]")
for ax in (top, bottom):
    ax.grid(alpha=0.3)
top.legend(frameon=False, ncol=3, fontsize=8)
fig.savefig(OUT / "own_urdf_errors_torques.png", dpi=120)
