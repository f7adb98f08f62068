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
# # Export: the controller as a C library, proven equal to the simulator's
#
# A sampled adaptive computed-torque run with noisy encoders and a one-period command delay is exported as
# `ctc_law.h` / `ctc_law.c` (C99, libm only), compiled with the strict flags, and fed the run's recorded
# measurements period by period through `ctc_law_step`: it gives the commands the simulator applied, to
# round-off. The same C drops into a ros2_control controller's `update()` or a fixed-rate loop.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc
from ctc.export import check_run, compile_export

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "export"
OUT.mkdir(parents=True, exist_ok=True)

spec = ctc.RunSpec().with_values({
    "controller.kind": "adaptive",
    "controller.delay_periods": 1,
    "sensor.position_noise": 1e-4,  # σ [rad] of the encoders
    "simulation.duration": 3.0,
    "simulation.control_period": 1e-3,
})  # fmt: skip
run = ctc.run(spec, out=OUT / "run", figures=False, force=True)
check = check_run(OUT / "run", out=OUT / "law")  # writes, compiles and replays
print(check.line())
print("exported:", sorted(p.name for p in (OUT / "law").iterdir() if p.is_file()))

# %%
law = compile_export(OUT / "law")
state = law.new_state()
steps = range(0, len(run.t), 1)  # every row is a control instant here (dt = control period)
tau_c = np.array([law.step(state, float(run.t[k]), run.q_meas[k], run.v_meas[k], run.q_des[k], run.v_des[k],
                           run.a_des[k]) for k in steps])  # fmt: skip
delayed = np.maximum(np.arange(len(tau_c)) - 1, 0)  # step k returns the command of period k − 1 (the delay)
difference = np.abs(tau_c - run.tau_cmd[delayed])
fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True, constrained_layout=True)
for j in range(2):
    top.plot(run.t, run.tau_cmd[:, j], color="0.7", lw=3, label=f"simulator τ{j + 1}" if j == 0 else None)
    top.plot(run.t[delayed], tau_c[:, j], lw=1, label=f"ctc_law_step τ{j + 1}")
bottom.semilogy(run.t, difference.max(axis=1) + 1e-18, color="C3")
top.set(ylabel="τ [N m]", title="the exported C law replaying a noisy, delayed, adaptive run")
bottom.set(xlabel="t [s]", ylabel="|Δτ| [N m]")
top.legend(frameon=False, ncol=3)
for ax in (top, bottom):
    ax.grid(alpha=0.3, which="both")
fig.savefig(OUT / "export_replay.png", dpi=120)
print("max |Δτ| [N m]:", difference.max())
