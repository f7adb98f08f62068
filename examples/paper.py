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
# # The paper's study: computed torque on the two-link arm
#
# The arm of Table 1, the paper's gains K_p = 40, K_d = 12.6 (eq. 4) and its trajectory, 10 s at 1 ms.
# Under continuous control the exact model tracks to round-off (eq. 5 from e(0) = 0); with the controller
# sampled every millisecond (a zero-order hold, as a real controller is) the errors are the paper's ~1e-3 rad
# of Fig. 4.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "paper"
OUT.mkdir(parents=True, exist_ok=True)

robot = ctc.load_robot("two_link")  # robots/two_link.urdf, made from Table 1
controller = ctc.ComputedTorque(robot, ctc.Gains.from_values(40.0, 12.6, robot.nv))
trajectory = ctc.paper_trajectory()
continuous = ctc.simulate(robot, controller, trajectory, duration=10.0)
sampled = ctc.simulate(robot, controller, trajectory, duration=10.0, control_period=1e-3)
print("max |e| [rad], continuous:", continuous.max_abs_error())
print("max |e| [rad], sampled 1 ms:", sampled.max_abs_error())

# %% [markdown]
# Fig. 2 (positions against the desired ones) and Fig. 4 (the errors of the sampled loop).

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
for j, ax in enumerate(axes):
    ax.plot(sampled.t, sampled.q_des[:, j], color="0.6", lw=3, label="desired")
    ax.plot(sampled.t, sampled.q[:, j], color="C0", lw=1.2, label="computed torque, 1 ms")
    ax.set(title=f"joint {j + 1}", xlabel="t [s]", ylabel="q [rad]")
    ax.grid(alpha=0.3)
axes[0].legend(frameon=False)
fig.savefig(OUT / "paper_positions.png", dpi=120)

fig, ax = plt.subplots(figsize=(10, 3.6), constrained_layout=True)
for j in range(robot.nv):
    ax.plot(sampled.t, 1e3 * sampled.e[:, j], lw=1.2, label=f"joint {j + 1}, sampled 1 ms")
ax.plot(continuous.t, 1e3 * continuous.e[:, 0], color="k", ls=":", label="continuous (both joints ~1e-12)")
ax.set(title="tracking error (Fig. 4)", xlabel="t [s]", ylabel="e [mrad]")
ax.grid(alpha=0.3)
ax.legend(frameon=False, ncol=3)
fig.savefig(OUT / "paper_errors.png", dpi=120)
print("figures in", OUT)
