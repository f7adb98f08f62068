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
# # Adaptive computed torque: learning an unknown payload
#
# Slotine and Li's adaptive law: τ = Y(q, q̇, q̇_r, q̈_r) Φ̂ + K_D s, Φ̂̇ = Γ Yᵀ s, with s = ė + Λ e. Holding a
# pose under an unknown 0.5 kg payload, fixed computed torque keeps a steady-state error
# (K_p⁻¹ M̂⁻¹ (G − Ĝ)); the adaptive law drives it to zero while its estimate of the forearm's mass grows.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "adaptive"
OUT.mkdir(parents=True, exist_ok=True)

robot = ctc.load_robot("two_link")
plant = ctc.build_plant(robot, payload=[ctc.Payload("link2", 0.5, com=(0.0, 0.0, -0.2))])
gains = ctc.Gains.from_values(40.0, 12.6, robot.nv)
hold = ctc.Quintic([0.6, 0.9], [0.6, 0.9], duration=1.0)  # hold q_des = (0.6, 0.9) rad
fixed = ctc.simulate(plant, ctc.ComputedTorque(robot, gains), hold, duration=30.0, q0=[0.6, 0.9])
adaptive_law = ctc.AdaptiveComputedTorque(robot, gains)
adaptive = ctc.simulate(plant, adaptive_law, hold, duration=30.0, q0=[0.6, 0.9])
print("final |e| [rad], fixed:   ", np.abs(fixed.e[-1]))
print("final |e| [rad], adaptive:", np.abs(adaptive.e[-1]))
mass = adaptive_law.parameter_names.index("m_link2")
print("estimated forearm mass [kg]:", adaptive.phi[0, mass], "->", adaptive.phi[-1, mass])

# %%
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
left.semilogy(fixed.t, np.linalg.norm(fixed.e, axis=1) + 1e-16, label="computed torque")
left.semilogy(adaptive.t, np.linalg.norm(adaptive.e, axis=1) + 1e-16, label="adaptive")
left.set(xlabel="t [s]", ylabel="‖e‖ [rad]", title="holding a pose, 0.5 kg unknown payload")
left.legend(frameon=False)
right.plot(adaptive.t, adaptive.phi[:, mass], color="C1")
right.set(xlabel="t [s]", ylabel="m̂ [kg]", title="the adaptive law's forearm mass")
for ax in (left, right):
    ax.grid(alpha=0.3)
fig.savefig(OUT / "adaptive_hold.png", dpi=120)
