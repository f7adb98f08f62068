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
# # Identify a robot from a log, then control it with the identified model
#
# A Fourier excitation (its condition number optimised) is run on the "real" robot — here a two-link arm
# whose forearm carries 0.3 kg that the URDF does not know, with viscous friction — and logged with noisy
# torques, as a real log would be. `ctc.identify` fits the base parameters of eq. (1.a) with friction, and
# computed torque on the identified model tracks a held-out motion far better than on the nominal URDF.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "identify_and_control"
OUT.mkdir(parents=True, exist_ok=True)

nominal = ctc.load_robot("two_link")
true_plant = ctc.build_plant(nominal, payload=[ctc.Payload("link2", 0.3, com=(0.0, 0.0, -0.2))], viscous=0.1)
excitation = ctc.excitation(nominal, harmonics=5, period=10.0, friction=["viscous"], random_trials=20)
gains = ctc.Gains.from_values(40.0, 12.6, nominal.nv)
log = ctc.simulate(true_plant, ctc.ComputedTorque(nominal, gains), excitation.trajectory, duration=10.0)

# The log a real robot gives: a CSV of times, positions and torques with 0.02 N m of noise (no velocities or
# accelerations: ctc differentiates by filtering, the same filter on every regressor column and the torques).
rng = np.random.default_rng(0)
tau_logged = log.tau + rng.normal(0.0, 0.02, log.tau.shape)
header = ["t [s]"] + [f"q_{j} [rad]" for j in nominal.joint_names] + [f"tau_{j} [N m]" for j in nominal.joint_names]
np.savetxt(OUT / "log.csv", np.column_stack([log.t, log.q, tau_logged]), delimiter=",", header=",".join(header),
           comments="")  # fmt: skip
ident = ctc.identify(OUT / "log.csv", nominal, friction="viscous")
for name, value, (low, high) in zip(ident.names, ident.values, ident.intervals, strict=True):
    print(f"{name:40s} {value:10.5f}  [{low:9.5f}, {high:9.5f}]")

# %%
held_out = ctc.paper_trajectory()
for label, model in (("nominal URDF", nominal), ("identified", ident.identified_robot())):
    result = ctc.simulate(true_plant, ctc.ComputedTorque(model, gains), held_out, duration=10.0)
    print(f"{label:13s} max |e| [rad] {result.max_abs_error()}")

# %%
predicted = ident.predict(log.q, log.v, log.a)
fig, axes = plt.subplots(nominal.nv, 1, figsize=(9, 5), sharex=True, constrained_layout=True)
for j, ax in enumerate(axes):
    ax.plot(log.t, tau_logged[:, j], color="0.7", lw=0.6, label="logged (noisy)")
    ax.plot(log.t, predicted[:, j], color="C3", lw=1.0, label="identified model")
    ax.set(ylabel=f"τ{j + 1} [N m]")
    ax.grid(alpha=0.3)
axes[0].set_title("identified vs measured torques on the excitation")
axes[0].legend(frameon=False, ncol=2)
axes[-1].set(xlabel="t [s]")
fig.savefig(OUT / "identified_vs_measured.png", dpi=120)
