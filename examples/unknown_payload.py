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
# # An unknown payload: what each controller does
#
# The true arm carries 0.5 kg at the forearm's tip that no controller knows of (eq. 1 with a plant that
# differs from the model). Computed torque then no longer cancels the dynamics exactly: its error is no
# longer eq. (5)'s zero. PD alone, PD + gravity compensation, computed torque and adaptive computed torque
# (which estimates the parameters online, on the regressor of eq. 1.a) follow the paper's motion.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "unknown_payload"
OUT.mkdir(parents=True, exist_ok=True)

robot = ctc.load_robot("two_link")
payload = ctc.Payload("link2", 0.5, com=(0.0, 0.0, -0.2))  # a point mass at the forearm's tip [kg, m]
plant = ctc.build_plant(robot, payload=[payload])  # the true robot; the controllers keep `robot`
gains = ctc.Gains.from_values(40.0, 12.6, robot.nv)
results = {}
for kind in ("pd", "pd_gravity", "ctc", "adaptive"):
    controller = ctc.make_controller(kind, robot, gains)
    results[kind] = ctc.simulate(plant, controller, ctc.paper_trajectory(), duration=10.0, control_period=1e-3)
    print(f"{kind:11s} max |e| [rad] {results[kind].max_abs_error()}")

# %%
fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
for kind, result in results.items():
    ax.semilogy(result.t, np.linalg.norm(result.e, axis=1) + 1e-12, label=kind)
ax.set(xlabel="t [s]", ylabel="‖e‖ [rad]", title="0.5 kg unknown payload: tracking error by controller")
ax.grid(alpha=0.3, which="both")
ax.legend(frameon=False, ncol=4)
fig.savefig(OUT / "unknown_payload_errors.png", dpi=120)
