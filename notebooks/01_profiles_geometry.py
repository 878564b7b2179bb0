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
# # 01 Profiles and rigid contact geometry
#
# The S1002 wheel and the UIC60 and UIC50 rails as cubic splines (paper §3, eq. 8-16), the
# wheel's split into a convex tread and a flange part (Fig. 9a), and the zero-load contact
# geometry of a wheelset on tangent track against its lateral shift: contact positions,
# contact angles, the rolling-radius difference Δr and the equivalent conicity (EN 15302).
#
# Conventions (`docs/conventions.md`): profile `y` towards the field side, `z` downwards;
# the wheelset shift is positive to the left; Δr = r_left - r_right.
#
# `WHEELRAIL_FAST=1` selects coarse settings (the test suite runs every notebook so).

# %%
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import wheelrail_jax as wr

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()  # later runs skip XLA compilation

# %% [markdown]
# ## Profiles
#
# `wr.s1002()` is generated from the standard's piecewise definition; the rails are built
# from their head arcs, inclined by the rail cant (UIC60 at 1:40, UIC50 at 1:20 by default).
# A profile is evaluated with its slope and curvature anywhere; outside its tabulated range it
# continues along its end tangents (`contains(y)` tells where it is real).

# %%
wheel = wr.s1002()
uic60 = wr.rail_profile("uic60")     # 1:40
uic50 = wr.rail_profile("uic50")     # 1:20
split = wr.tread_flange_split(wheel)
tread, flange = split.tread, split.flange

y = np.linspace(-0.03, 0.03, 7)
print("S1002 z(y) [mm]:", np.round(np.asarray(wheel.z(y)) * 1e3, 3))
print("slope dz/dy:", np.round(np.asarray(wheel.dz(y)), 4))
print(f"tread part = wheel for y >= {split.tread_start * 1e3:.2f} mm, "
      f"flange part = wheel for y <= {split.flange_end * 1e3:.2f} mm")

fig, (ax_w, ax_r) = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
wr.plot_profiles(ax_w, wheel, lw=3, color="0.8")
wr.plot_profiles(ax_w, tread, flange, lw=1)
ax_w.set_title("S1002 and its tread / flange parts (Fig. 9a)")
wr.plot_profiles(ax_r, uic60, uic50)
ax_r.set_title("UIC60 1:40 and UIC50 1:20")
for ax in (ax_w, ax_r):
    ax.grid(True, alpha=0.3)
fig.savefig(OUT / "01_profiles.png", dpi=100)

# %% [markdown]
# ## Rigid contact geometry on UIC60 1:40
#
# `wr.rigid_contact` solves, for a batch of lateral shifts in one call, the wheelset height
# and roll so that both wheels just touch (the contact search of eq. 18 on each zone).

# %%
r0 = 0.46
geometry = wr.WheelsetGeometry.build((tread, flange), nominal_radius=r0, profile_distance=1.5)
track = wr.tangent_track(uic60, gauge=1.435, gauge_depth=0.014)
step = 1e-3 if FAST else 2.5e-4
shifts = np.round(np.arange(-0.010, 0.010 + 1e-12, step), 9)
rigid = wr.rigid_contact(geometry, track, shifts)
print(f"{int(np.sum(rigid.converged))} of {len(shifts)} shifts converged")

delta_r = np.asarray(rigid.delta_r)
wheel_y = np.asarray(rigid.wheel_y)
angle = np.asarray(rigid.contact_angle)

fig, axes = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
axes[0].plot(shifts * 1e3, wheel_y[:, 0] * 1e3, ".-", label="left")
axes[0].plot(shifts * 1e3, wheel_y[:, 1] * 1e3, ".-", label="right")
axes[0].set_ylabel("contact point on the wheel, y [mm]")
axes[1].plot(shifts * 1e3, np.degrees(angle[:, 0]), ".-", label="left")
axes[1].plot(shifts * 1e3, np.degrees(angle[:, 1]), ".-", label="right")
axes[1].set_ylabel("contact angle [deg]")
axes[2].plot(shifts * 1e3, delta_r * 1e3, ".-")
axes[2].set_ylabel("Δr = r_left - r_right [mm]")
for ax in axes:
    ax.set_xlabel("lateral shift [mm] (+ left)")
    ax.grid(True, alpha=0.3)
axes[0].legend()
fig.savefig(OUT / "01_rigid_geometry.png", dpi=100)

# %% [markdown]
# Symmetry check: the track and the wheelset are mirror-symmetric, so Δr(-y) = -Δr(y) and
# the left wheel at -y sees what the right wheel sees at +y.

# %%
print("max |Δr(y) + Δr(-y)| [m]:", float(np.max(np.abs(delta_r + delta_r[::-1]))))
print("max |y_left(y) - y_right(-y)| [m]:",
      float(np.max(np.abs(wheel_y[:, 0] - wheel_y[::-1, 1]))))

# %% [markdown]
# ## Equivalent conicity
#
# EN 15302: the conicity of the linear wheelset with the same kinematic (Klingel) wavelength
# at amplitude ŷ, from the nonlinear Δr(y); the first-harmonic linearisation beside it.
# First a closed-form check: for a linear Δr = 2 tan(γ) y both return tan(γ) exactly.

# %%
gamma = 0.15
linear = wr.equivalent_conicity(shifts, 2 * gamma * shifts, 3e-3, nominal_radius=r0)
print(f"linear Δr with tan γ = {gamma}: Klingel {float(linear):.6f}")

amplitudes = np.linspace(0.5e-3, 6e-3, 6 if FAST else 23)
klingel = wr.equivalent_conicity(shifts, delta_r, amplitudes, nominal_radius=r0)
harmonic = wr.equivalent_conicity(shifts, delta_r, amplitudes, nominal_radius=r0,
                                  method="harmonic")
at3 = wr.equivalent_conicity(shifts, delta_r, 3e-3, nominal_radius=r0)
print(f"S1002 / UIC60 1:40: equivalent conicity at 3 mm amplitude {float(at3):.4f}")

fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
ax.plot(amplitudes * 1e3, klingel, "o-", label="EN 15302 (Klingel wavelength)")
ax.plot(amplitudes * 1e3, harmonic, "s--", label="first harmonic")
ax.set_xlabel("amplitude ŷ [mm]")
ax.set_ylabel("tan γ_e [-]")
ax.set_title("S1002 / UIC60 1:40, gauge 1435 mm")
ax.grid(True, alpha=0.3)
ax.legend()
fig.savefig(OUT / "01_conicity.png", dpi=100)
