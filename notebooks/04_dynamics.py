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
# # 04 Dynamics: wheelset, bogie and vehicle
#
# Time-domain simulations of the paper's §7.2 with `wr.simulate` (diffrax): the shipped
# scenarios of the ML95 metro vehicle (Tab. 4),
#
# - `wheelset_tangent`: one wheelset dropped onto tangent track at 10 m/s (Fig. 16);
# - `bogie_tangent`: a bogie on tangent track at 18.3 m/s (Fig. 17-18);
# - `vehicle_curve`: the vehicle through a 300 m curve (Fig. 19-21).
#
# A scenario is a TOML file (`wheelrail simulate --print-scenario NAME`); `with_values`
# replaces single keys. `WHEELRAIL_FAST=1` runs a few tens of milliseconds of each, with the
# Hertzian method; the full mode runs the paper's durations with both methods.

# %%
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import wheelrail_jax as wr
from wheelrail_jax import simulate

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()

print(simulate.scenario_names())

# %% [markdown]
# ## A wheelset dropped onto the rails (Fig. 16)
#
# The wheelset starts 0.2 mm above first contact with a 2 mm lateral offset. Until the first
# impact it falls freely: its height follows z0 - g t² / 2, a closed-form check of the
# integration (the contact forces are exactly zero before the wheels touch).

# %%
duration = 0.03 if FAST else 1.0
methods = ("hertz",) if FAST else ("hertz", "nonhertz")
wheelset = {}
for method in methods:
    scenario = simulate.with_values(simulate.load_scenario("wheelset_tangent"), {
        "contact.method": method, "duration_s": duration,
        "solver.output_rate_hz": 2000.0})
    wheelset[method] = wr.simulate(scenario, progress=False)
    print(method, wheelset[method].status, f"{wheelset[method].summary['wall_s']:.1f} s wall")

res = wheelset["hertz"]
t, z = res.time, res.columns["ws1_z_m"]
g = res.summary["scenario"]["gravity_m_s2"]
normal = res.columns["ws1_left_tread_N_N"] + res.columns["ws1_right_tread_N_N"]
before = t < t[np.argmax(normal > 0)]  # samples before the first contact
fall = z[0] - 0.5 * g * t[before] ** 2
print(f"free fall over {t[before][-1] * 1e3:.1f} ms: max |z - (z0 - g t^2/2)| = "
      f"{np.max(np.abs(z[before] - fall)):.2e} m")

fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
for method, r in wheelset.items():
    ax.plot(r.time, r.columns["ws1_left_tread_N_N"] / 1e3, label=method)
weight = res.summary["scenario"]["total_mass_kg"] * g
ax.axhline(weight / 2e3, color="k", ls=":", label="half the weight")
ax.set_xlabel("t [s]")
ax.set_ylabel("left tread normal force [kN]")
ax.set_title("ML95 wheelset dropped onto UIC50 1:20 (Fig. 16)")
ax.grid(True, alpha=0.3)
ax.legend()
fig.savefig(OUT / "04_wheelset_drop.png", dpi=100)

# %% [markdown]
# ## Bogie on tangent track and vehicle in a curve (Fig. 17-21)
#
# `simulate.plot_results` draws the paper's figure types from the result columns: the
# normal force of the leading wheelset's left tread, its lateral displacement and, in the
# curve, the contact points and the flange force of the outer wheel.

# %%
runs = {"bogie_tangent": 0.02 if FAST else 3.0, "vehicle_curve": 0.01 if FAST else 40.0}
for name, duration in runs.items():
    scenario = simulate.with_values(simulate.load_scenario(name), {
        "contact.method": "hertz", "duration_s": duration})
    result = wr.simulate(scenario, progress=False)
    print(name, result.status, f"simulated {result.summary['simulated_s']} s in "
          f"{result.summary['wall_s']:.1f} s; {len(result.columns)} columns")
    paths = simulate.plot_results(result.columns, result.summary, OUT / name)
    print("  figures:", [p.name for p in paths])
