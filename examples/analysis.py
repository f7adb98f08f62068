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
# # The sampled, delayed loop: what a delay does to the paper's design, exactly
#
# Gains designed on the continuous error system (eq. 6: ω_n = 150 rad/s, ζ = 1) run sampled every 5 ms with
# a command delay of 2 periods. `ctc.analysis` writes that loop as the exact discrete-time system it is: its
# spectral radius above 1 says the run diverges before it runs, and the same analysis designs gains that
# meet 5 % overshoot and 0.3 s settling on the sampled, delayed loop. Both are then simulated.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ctc.analysis.design import design_sampled_gains
from ctc.analysis.linearise import coupled_loop_of_run
from ctc.analysis.loop import JointLoop
from ctc.analysis.plots import region_figure, write_figures
from ctc.analysis.report import analyze
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "analysis"
OUT.mkdir(parents=True, exist_ok=True)

hold = {"kind": "quintic", "q_start": [0.3, 0.5], "q_end": [0.3, 0.5], "duration": 1.0}  # regulation at q*
sampled = {"simulation.control_period": 0.005, "controller.delay_periods": 2, "simulation.initial_error": 0.01,
           "simulation.duration": 1.5, "trajectory": hold}  # fmt: skip
fast = build_run(RunSpec().with_values({**sampled, "controller.wn": 150.0, "controller.zeta": 1.0}))
print(analyze(fast).table())

stiffness = coupled_loop_of_run(fast).stiffness  # gravity's K_g = M⁻¹ ∂G/∂q at the desired start [1/s²]
design = design_sampled_gains(5.0, 0.3, JointLoop(1.0, 1.0, period=0.005, delay_periods=2), stiffness)
print("sampled design K_p", design.gains.kp, "K_d", design.gains.kd, "(continuous: K_p", design.continuous.kp, ")")
designed = build_run(RunSpec().with_values({**sampled, "controller.kp": design.gains.kp.tolist(),
                                            "controller.kd": design.gains.kd.tolist()}))  # fmt: skip
report = analyze(designed)
write_figures(report, OUT)  # <joint>_bode.png, <joint>_nyquist.png, <joint>_region.png

# %%
results = {}
for label, run in (("ω_n 150 (continuous design)", fast), ("designed for T = 5 ms, d = 2", designed)):
    try:
        results[label] = run.simulate()
    except Exception as err:  # the diverged run: its record up to the divergence
        results[label] = getattr(err, "result", None)
fig, left = plt.subplots(figsize=(8, 4), constrained_layout=True)
for label, result in results.items():
    if result is not None:
        left.semilogy(result.t, np.abs(result.e[:, 1]) + 1e-12, label=label)
left.set(xlabel="t [s]", ylabel="|e₂| [rad]", title="holding q*, from a 10 mrad error, sampled 5 ms, delay 2")
left.legend(frameon=False)
left.grid(alpha=0.3, which="both")
fig.savefig(OUT / "analysis_errors.png", dpi=120)
region = region_figure(report.joints[1])  # the stability region of joint 2 with the designed gains marked
region.savefig(OUT / "analysis_region.png", dpi=110)
