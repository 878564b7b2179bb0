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
# # 06 Gradient-based identification of ε and e
#
# Every model in the library is differentiable, so its parameters can be identified from
# measurements by gradient-based least squares (`wheelrail_jax.calibrate`: Levenberg-Marquardt
# as an optax transformation, bounded parameters, standard errors from the Gauss-Newton
# curvature). Two identifications from synthetic measurements with noise, where the true
# values are known:
#
# 1. the Kik-Piotrowski scaling ε (eq. 32) from static patch measurements (penetration,
#    patch length, width and area at several lateral shifts);
# 2. the coefficient of restitution e (eq. 43) from the normal-force history of a wheelset
#    dropped onto the rails.
#
# `WHEELRAIL_FAST=1`: coarse strips, fewer measurements, a shorter drop.

# %%
import math
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import wheelrail_jax as wr
from wheelrail_jax import calibrate, simulate

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()
rng = np.random.default_rng(2020)

# %% [markdown]
# ## ε from static patch measurements
#
# The "measurements" are made by the non-Hertzian model itself at ε = 0.55 with 0.3 %
# noise; the fit starts at ε = 0.70.

# %%
ds, dtheta_deg = (4e-4, 15.0) if FAST else (1e-4, 5.0)
model = wr.ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dtheta_deg),
                        tangential="polach")
geometry = wr.WheelsetGeometry.build(wr.split_tread_flange(wr.s1002()), nominal_radius=0.46)
track = wr.tangent_track(wr.rail_profile("uic60"))
quantities = ["penetration_m", "patch_length_m", "patch_width_m", "area_m2"]
shifts = [0.0015, 0.003] if FAST else [0.0, 0.0015, 0.003, 0.0045]
rows = [(s, 0.0, 1e4, 0, q) for s in shifts for q in quantities]  # 0: the left wheel
data = calibrate.StaticData(*(np.array([r[k] for r in rows]) for k in range(5)),
                            np.ones(len(rows)))
truth = np.asarray(calibrate.static_model_values(model, geometry, track, data,
                                                 {"epsilon": 0.55}))
measured = truth * (1 + 0.003 * rng.standard_normal(truth.size))
data = calibrate.StaticData(*(np.array([r[k] for r in rows]) for k in range(5)), measured)

result, fitted = calibrate.calibrate_static(model, geometry, track, data, {"epsilon": 0.70},
                                            progress=False)


def estimate(result, name):
    err = result.std_error[name]  # None where the data do not determine the parameter
    return f"{result.params[name]:.4f} ± {err:.4f}" if err is not None else \
        f"{result.params[name]:.4f} (standard error undetermined)"


print(f"ε = {estimate(result, 'epsilon')} (true 0.55), converged: {result.converged}, "
      f"{result.iterations} evaluations")

fig, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
ax.plot(measured / truth, "o", label="measured / true")
ax.plot(fitted / truth, "x", label="fitted / true")
ax.set_xlabel("measurement")
ax.set_ylabel("ratio to the ε = 0.55 model")
ax.grid(True, alpha=0.3)
ax.legend()
fig.savefig(OUT / "06_epsilon_fit.png", dpi=100)

# %% [markdown]
# ## e from a wheelset drop
#
# The ML95 wheelset falls 0.2 mm onto the rails (Hertzian contact); its left tread normal
# force is "measured" with e = 0.8 and 1 % noise. The gradient of the simulated history with
# respect to e comes through the diffrax integration (forward mode).

# %%
duration = 0.03 if FAST else 0.06
scenario = simulate.with_values(simulate.load_scenario("wheelset_tangent"),
                                {"contact.method": "hertz", "duration_s": duration})
column = "ws1_left_tread_N_N"
t = np.arange(1, round(duration * 1e3) + 1) * 1e-3
template = calibrate.TimeSeriesData(t, {column: np.ones(t.size)})
exact = np.asarray(calibrate.simulation_model_values(scenario, template,
                                                     {"restitution": 0.8})[column])
rms = float(np.sqrt(np.mean(exact**2)))
noisy = exact + 0.01 * rms * rng.standard_normal(t.size)
result_e, fitted_e = calibrate.calibrate_simulation(
    scenario, calibrate.TimeSeriesData(t, {column: noisy}), {"restitution": 0.6},
    progress=False)
print(f"e = {estimate(result_e, 'restitution')} (true 0.8), converged: {result_e.converged}")

fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
ax.plot(t * 1e3, noisy / 1e3, ".", label="measured (e = 0.8, 1 % noise)")
ax.plot(t * 1e3, fitted_e[column] / 1e3, "-",
        label=f"fitted, e = {result_e.params['restitution']:.3f}")
ax.set_xlabel("t [ms]")
ax.set_ylabel("left tread normal force [kN]")
ax.grid(True, alpha=0.3)
ax.legend()
fig.savefig(OUT / "06_restitution_fit.png", dpi=100)
