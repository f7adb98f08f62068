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
# # A sweep: the paper's gains under an unknown payload, read back with pandas
#
# Which K_p keeps the tracking error small, up to which payload? A grid of 5 K_p × 5 payload masses on the
# paper's arm and motion (K_d = 12.6, controller sampled at 1 kHz), one row of figures per case, read back as
# a pandas DataFrame and drawn as a heat map. `ctc sweep spec.toml --out DIR` runs the same from the shell.

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ctc

OUT = Path(os.environ.get("CTC_EXAMPLES_OUT", "examples_out")) / "sweep_gains_payload"
OUT.mkdir(parents=True, exist_ok=True)

spec = {
    "duration": 4.0,
    "control_period": 0.001,
    "controller": {"kd": 12.6},
    "plant": {"payload": {"link": "link2", "mass": 0.0, "com": [0.0, 0.0, -0.2]}},
    "sweep": {
        "kind": "grid",
        "controller.kp": [10, 20, 40, 80, 160],
        "plant.payload.mass": [0.0, 0.25, 0.5, 0.75, 1.0],
    },
}
result = ctc.sweep(spec, out=OUT / "sweep", force=True, figures=False)
table = result.to_pandas()
print(table[["controller.kp", "plant.payload.mass", "status", "peak_abs_error"]].head(10))

# %%
grid = table.pivot(index="plant.payload.mass", columns="controller.kp", values="peak_abs_error")
fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
levels = np.log10(grid.to_numpy())
image = ax.imshow(levels, origin="lower", cmap="viridis", aspect="auto")
bright = levels > levels.min() + 0.6 * (levels.max() - levels.min())  # dark text on the bright cells
ax.set_xticks(range(grid.shape[1]), [f"{k:g}" for k in grid.columns])
ax.set_yticks(range(grid.shape[0]), [f"{m:g}" for m in grid.index])
for (i, j), value in np.ndenumerate(grid.to_numpy()):
    ax.text(j, i, f"{value:.2g}", ha="center", va="center", color="k" if bright[i, j] else "w", fontsize=9)
ax.set(xlabel="K_p [1/s²]", ylabel="payload [kg]", title="peak |e| [rad] (log colour)")
fig.colorbar(image, label="log10 peak |e| [rad]")
fig.savefig(OUT / "sweep_heat_map.png", dpi=120)
print("best case:", result.best["id"], "K_p", result.best["controller.kp"])
