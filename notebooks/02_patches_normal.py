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
# # 02 Hertzian and non-Hertzian contact patches and normal forces
#
# The static normal problem of the paper's §7.1.1: S1002 (r0 = 0.43 m) on UIC50 1:20, a
# centred wheelset pressed down until each tread contact carries the weight per wheel of a
# wheelset (5440 N), a bogie (10301 N) or a vehicle (23985 N).
#
# - Hertz (`method="hertz"`): the ellipse from the curvatures at the contact point
#   (eq. 19-20), N = K_H δ^1.5 (eq. 39).
# - Non-Hertzian (`method="nonhertz"`): the undeformed distance on strips of width Δs
#   (eq. 22-31, Fig. 6), the Kik-Piotrowski patch where g < ε δ (eq. 32-33) and the normal
#   force by the polar integral with angular step Δθ (eq. 44-49); paper Fig. 10.
#
# `WHEELRAIL_FAST=1` selects Δs = 0.2 mm and Δθ = 10° (the paper's coarsest settings).

# %%
import math
import os
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import wheelrail_jax as wr

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()

LOADS = {"wheelset": 5440.0, "bogie": 10301.0, "vehicle": 23985.0}
RIGHT, TREAD = 1, 0  # side and zone indices of the contact arrays
DS = 2e-4 if FAST else 1e-4
DTHETA_DEG = 10.0 if FAST else 5.0

# %%
tread, flange = wr.split_tread_flange(wr.s1002())
geometry = wr.WheelsetGeometry.build((tread, flange), nominal_radius=0.43, profile_distance=1.5)
track = wr.tangent_track(wr.rail_profile("uic50"), gauge=1.435, gauge_depth=0.014)
material = wr.Material(young_modulus=208e9, poisson_ratio=0.3, shear_modulus=80e9)  # Tab. 4
hertz = wr.ContactModel(method="hertz", material=material, friction=0.3)
kp = wr.ContactModel(method="nonhertz", material=material, friction=0.3, epsilon=0.55,
                     ds=DS, dtheta=math.radians(DTHETA_DEG))

# %% [markdown]
# `wr.static_contact(..., vertical_load=N)` solves the height itself. Here the height is
# iterated by hand instead (secant on N^(2/3), which is nearly linear in the height), so
# that each model compiles one evaluation at a prescribed height and reuses it.

# %%
def at_height(model, z):
    return wr.static_contact(model, geometry, track, height=z)


def right_tread(sol, field):
    return float(np.asarray(getattr(sol.result, field))[RIGHT, TREAD])


def solve_load(model, load, z_touch):
    def residual(z):
        sol = at_height(model, z)
        return right_tread(sol, "normal_force") ** (2 / 3) - load ** (2 / 3), sol

    z0, z1 = z_touch - 1e-5, z_touch - 3e-5
    (f0, _), (f1, sol) = residual(z0), residual(z1)
    for _ in range(30):
        if abs(right_tread(sol, "normal_force") - load) < 0.01 or f1 == f0:
            break
        z0, z1, f0 = z1, z1 - f1 * (z1 - z0) / (f1 - f0), f1
        f1, sol = residual(z1)
    return sol


probe = at_height(hertz, 0.43)
pen = float(np.asarray(probe.result.contacts.penetration)[RIGHT, TREAD])
z_touch = 0.43 + pen / float(np.asarray(probe.result.contacts.frame)[RIGHT, TREAD, 2, 2])
print(f"the wheels touch at height {z_touch * 1e3:.4f} mm")

solutions = {}
for name, load in LOADS.items():
    for label, model in (("Hertz", hertz), ("KP", kp)):
        solutions[name, label] = solve_load(model, load, z_touch)

# %%
print(f"{'load':>16} {'model':>6} {'δ [µm]':>8} {'N [N]':>9} {'L x W [mm]':>13} "
      f"{'a, b [mm]':>12} {'p_max [MPa]':>11}")
for (name, label), sol in solutions.items():
    print(f"{name:>9} {LOADS[name]:>6.0f} {label:>6} {right_tread(sol, 'penetration') * 1e6:8.2f} "
          f"{right_tread(sol, 'normal_force'):9.1f} "
          f"{right_tread(sol, 'length') * 1e3:6.2f} x {right_tread(sol, 'width') * 1e3:4.2f} "
          f"{right_tread(sol, 'a') * 1e3:5.2f}, {right_tread(sol, 'b') * 1e3:4.2f} "
          f"{right_tread(sol, 'max_pressure') / 1e6:11.0f}")

# %% [markdown]
# A closed-form check of the Hertzian rows: at fixed curvatures N = K_H δ^1.5, so the
# penetrations scale as the loads to the power 2/3.

# %%
d = {n: right_tread(solutions[n, "Hertz"], "penetration") for n in LOADS}
ratio = d["vehicle"] / d["wheelset"]
print(f"δ(23985 N) / δ(5440 N) = {ratio:.5f}; (23985 / 5440)^(2/3) = "
      f"{(23985 / 5440) ** (2 / 3):.5f}")

# %% [markdown]
# ## The undeformed distance on strips (Fig. 6)
#
# The KP patch is the set of strips where the undeformed distance g is below ε δ; the
# limiting strips at both ends (linear interpolation to g = ε δ) keep the patch edges, and
# hence the force, continuous as the contact moves (§4.2).

# %%
sol = solutions["vehicle", "KP"]
patch = sol.result.patch
y = np.asarray(patch.y)[RIGHT, TREAD]
g = np.asarray(patch.g_und)[RIGHT, TREAD]
inside = np.asarray(patch.inside)[RIGHT, TREAD]
delta = right_tread(sol, "penetration")
lo, hi = (float(np.asarray(v)[RIGHT, TREAD]) for v in (patch.y_lower, patch.y_upper))
near = np.abs(y) < 1.5 * max(-lo, hi)

fig, (ax_g, ax_p) = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
ax_g.plot(y[near] * 1e3, g[near] * 1e6, ".-", ms=3, label="undeformed distance g")
ax_g.axhline(0.55 * delta * 1e6, color="C3", ls="--", label="ε δ")
ax_g.plot([lo * 1e3, hi * 1e3], [0.55 * delta * 1e6] * 2, "ko", mfc="none",
          label="limiting points")
ax_g.set_xlabel("y_c [mm]")
ax_g.set_ylabel("g [µm]")
ax_g.set_title("(a) undeformed distance, 23985 N")
ax_g.legend()
x_lead = np.asarray(patch.x_lead)[RIGHT, TREAD]
ax_p.fill_between(y[inside] * 1e3, -x_lead[inside] * 1e3, x_lead[inside] * 1e3, step="mid",
                  alpha=0.4, label="KP strips")
ax_p.set_xlabel("y_c [mm]")
ax_p.set_ylabel("x_c [mm]")
ax_p.set_title("(b) contact patch")
ax_p.set_aspect("equal")
for ax in (ax_g, ax_p):
    ax.grid(True, alpha=0.3)
fig.savefig(OUT / "02_undeformed_distance.png", dpi=100)

# %% [markdown]
# ## Contact patches at the three loads (Fig. 10)
#
# As in the paper, the KP patch is shorter and wider than the Hertz ellipse and its
# maximum pressure lower.

# %%
t = np.linspace(0, 2 * np.pi, 200)
fig, axes = plt.subplots(1, 3, figsize=(14, 4.5), constrained_layout=True)
for ax, name in zip(axes, LOADS):
    h = solutions[name, "Hertz"]
    a, b = right_tread(h, "a"), right_tread(h, "b")
    ax.plot(b * 1e3 * np.cos(t), a * 1e3 * np.sin(t), "C1",
            label=f"Hertz, p_max {right_tread(h, 'max_pressure') / 1e6:.0f} MPa")
    s = solutions[name, "KP"]
    p = s.result.patch
    inside = np.asarray(p.inside)[RIGHT, TREAD]
    yy = np.asarray(p.y)[RIGHT, TREAD][inside]
    xx = np.asarray(p.x_lead)[RIGHT, TREAD][inside]
    ax.fill_between(yy * 1e3, -xx * 1e3, xx * 1e3, alpha=0.35, color="C0",
                    label=f"KP, p_max {right_tread(s, 'max_pressure') / 1e6:.0f} MPa")
    ax.set_title(f"{name}: N = {LOADS[name]:.0f} N")
    ax.set_xlabel("y_c [mm] (towards the gauge side)")
    ax.set_ylabel("x_c [mm]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower right", framealpha=0.9)
fig.suptitle(f"S1002 / UIC50 1:20, right tread; KP with Δs = {DS * 1e3:.1f} mm, "
             f"Δθ = {DTHETA_DEG:.0f}°")
fig.savefig(OUT / "02_patches.png", dpi=100)

# %% [markdown]
# ## The quadrature of the KP force
#
# Eq. 49 sums eq. 48 over a polar grid (Δθ, Δr = Δs). `kp_quadrature="strips"` (an
# extension) integrates eq. 48 exactly over x on every strip (π x_L²/4 and complete elliptic
# integrals) and leaves only the integral over y: no Δθ, a second-order error in Δs and a
# third of the time. On the vehicle-load patch above, against the polar grid refined to
# 0.5° and Δs / 10:

# %%
patch = solutions["vehicle", "KP"].result.patch
reference = wr.kp_normal_force(patch, material, dtheta=math.radians(0.5), dr=DS / 10).force
reference = float(np.asarray(reference)[RIGHT, TREAD])
for label, options in (("eq. 49, 10°", {"dtheta": math.radians(10.0)}),
                       ("eq. 49, 5°", {"dtheta": math.radians(5.0)}),
                       ("eq. 49, 2.5°", {"dtheta": math.radians(2.5)}),
                       ("strips", {"quadrature": "strips"})):
    force = float(np.asarray(wr.kp_normal_force(patch, material, **options).force)[RIGHT, TREAD])
    print(f"{label:>13}: N = {force:9.1f} N, {force / reference - 1:+.1e} from the refined grid")
