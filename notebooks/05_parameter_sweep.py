# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 05 Parameter sweeps (Fig. 15)
#
# `wheelrail_jax.sweep` runs a study, a grid or a list of cases, in vmapped batches that are
# sharded over the local devices and, optionally, spread over Dask workers; results go to a
# resumable table (`results.parquet`, `results.csv`). The same study runs from the command
# line: `wheelrail sweep --config study.toml --out DIR`.
#
# 1. A static study: the non-Hertzian patch of S1002 on UIC60 1:40 against the lateral shift
#    and the KP scaling ε (one compiled batch for all cases).
# 2. The paper's Fig. 15 study (full mode only: 20 runs of 10 s of the bogie): the time and
#    error ratios of eq. 58 for Δs and Δθ.
#
# `WHEELRAIL_FAST=1`: a coarse strip grid and fewer cases for part 1, part 2 left out.

# %%
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np
import pyarrow.parquet as pq

import wheelrail_jax as wr
from wheelrail_jax import sweep

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()

# %% [markdown]
# ## A static study: patch size against shift and ε
#
# Cases that differ only in array values (shift, yaw, load, ε, friction, speed) share one
# compiled, vmapped program; the study is resumable, so running this cell again skips the
# finished cases.

# %%
shifts = [0.0, 0.003] if FAST else [0.0, 0.001, 0.002, 0.003, 0.004, 0.005]
epsilons = [0.5, 0.6] if FAST else [0.45, 0.5, 0.55, 0.6, 0.65]
study = sweep.Study.build(
    "static",
    base={"method": "nonhertz", "tangential": "polach", "vertical_load_N": 1e4,
          "ds_m": 4e-4 if FAST else 1e-4, "dtheta_deg": 15.0 if FAST else 5.0},
    grid={"shift_m": shifts, "epsilon": epsilons},
    batch_size=4 if FAST else 8,
    name="static_epsilon",
)
summary = sweep.run_sweep(study, OUT / "static_sweep", workers=0, progress=False)
print(f"{summary.computed} computed, {summary.skipped} already done, {summary.failed} failed;"
      f" table {summary.table.name}")

# %%
table = pq.read_table(summary.table).to_pydict()
fig, axes = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
for eps in epsilons:
    rows = sorted((s, i) for i, (s, e) in enumerate(zip(table["shift_m"], table["epsilon"]))
                  if e == eps and table["status"][i] == "ok")
    s = np.array([r[0] for r in rows])
    for ax, metric, scale in zip(axes, ("left_penetration_m", "left_patch_length_m",
                                        "left_patch_width_m"), (1e6, 1e3, 1e3)):
        ax.plot(s * 1e3, np.array([table[metric][i] for _, i in rows]) * scale, "o-",
                label=f"ε = {eps}")
for ax, label in zip(axes, ("penetration [µm]", "patch length [mm]", "patch width [mm]")):
    ax.set_xlabel("lateral shift [mm]")
    ax.set_ylabel(f"left wheel {label}")
    ax.grid(True, alpha=0.3)
axes[0].legend()
fig.suptitle("S1002 / UIC60 1:40, 10 kN per wheel, KP patch")
fig.savefig(OUT / "05_static_sweep.png", dpi=100)

# %% [markdown]
# A smaller ε admits only the strips with a smaller undeformed distance (g < ε δ): the
# patch narrows, so the same load needs a larger penetration.

# %%
centre = [i for i, s in enumerate(table["shift_m"]) if s == 0.0 and table["status"][i] == "ok"]
for i in sorted(centre, key=lambda i: table["epsilon"][i]):
    print(f"ε = {table['epsilon'][i]}: width {table['left_patch_width_m'][i] * 1e3:.2f} mm, "
          f"penetration {table['left_penetration_m'][i] * 1e6:.2f} µm")

# %% [markdown]
# ## The paper's Fig. 15 study (full mode)
#
# The study file ships with the package: the bogie on tangent track for 10 s, non-Hertzian
# with Δs ∈ {0.1, 0.2, 0.3} mm and Δθ ∈ {10, 5, 2.5}°, and Hertzian, each with e = 0.75 and
# e = 1. `sweep.fig15_table` evaluates eq. 58 (time ratio and error ratio of the left
# leading wheel's normal force against the 0.1 mm / 2.5° reference) beside the paper's values.
# It takes hours on two cores; with Dask workers on more machines it spreads out.

# %%
if not FAST:
    import importlib.resources

    path = importlib.resources.files("wheelrail_jax.sweep") / "studies" / "fig15_bogie_tangent.toml"
    fig15 = sweep.run_sweep(sweep.load_study(path), OUT / "fig15", workers=0, progress=True)
    for row in sweep.fig15_table(fig15.records):
        print(row)
