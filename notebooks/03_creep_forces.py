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
# # 03 Creep forces: Kalker, Polach, FASTSIM, KBTNH and the exact rolling-contact solver
#
# Tangential forces of one elliptic contact (a = b = 5 mm, N = 10 kN, μ = 0.3, steel:
# G = 80 GPa, ν = 0.3) against the creepages (paper §6):
#
# - Kalker's linear theory (no friction limit);
# - Polach (eq. 51), the Hertzian method's default;
# - FASTSIM (Kalker's simplified theory, three flexibilities);
# - KBTNH: interpolation in the shipped table of SDEC creep forces (eq. 52-56), the
#   non-Hertzian method's default;
# - the project's exact steady-rolling solver (`wheelrail_jax.rolling`, Kalker's theory on a
#   grid), which generated the table.
#
# With CONTACT's reference results beside the repository (`../shared`, optional) the models
# are compared with CONTACT's exact theory case by case, as the paper's Fig. 11-13 compare
# its methods with CONTACT. Conventions: creepages of the wheel relative to the rail, forces
# on the wheel (`docs/conventions.md`); shown as f = -F / (μN).
#
# `WHEELRAIL_FAST=1`: fewer points and a 16 x 16 grid for the exact solver.

# %%
import json
import os
import pathlib

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import wheelrail_jax as wr
from wheelrail_jax import rolling

FAST = os.environ.get("WHEELRAIL_FAST", "0") not in ("", "0")
OUT = pathlib.Path(os.environ.get("WHEELRAIL_NOTEBOOK_OUT", "notebook-output"))
OUT.mkdir(parents=True, exist_ok=True)
wr.enable_compilation_cache()


def repository_root():
    here = pathlib.Path(globals().get("__file__", pathlib.Path.cwd() / "x")).resolve().parent
    for folder in (here, *here.parents):
        if (folder / "pyproject.toml").is_file():
            return folder
    return pathlib.Path.cwd()


SHARED = repository_root().parent / "shared" / "data" / "contact-reference"

a = b = 5e-3
N, MU = 1e4, 0.3
material = wr.Material(young_modulus=208e9, poisson_ratio=0.3, shear_modulus=80e9)
G, NU = material.shear_modulus, material.poisson_ratio
M_GRID = 16 if FAST else 32
table = wr.default_kbtnh_table()  # the shipped table (or $WHEELRAIL_KBTNH_TABLE)
print("KBTNH table:", {k: table.info.get(k) for k in ("grid", "solver", "created_utc")})

# %% [markdown]
# Every model as one function of batched creepages (ξ, η, φ) returning (Fx, Fy, Mz).

# %%
grid = rolling.Grid.around_ellipse(a, b, M_GRID, M_GRID)
x, y = grid.centres()
pressure = 1.5 * N / (jnp.pi * a * b) * jnp.sqrt(jnp.clip(1 - (x / a) ** 2 - (y / b) ** 2, 0))


def kalker(xi, eta, phi):
    return wr.kalker_linear(a, b, xi, eta, phi, G, NU)[:3]


def polach(xi, eta, phi):
    return wr.polach(a, b, N, xi, eta, phi, MU, G, NU)[:3]


fastsim = jax.jit(jax.vmap(lambda xi, eta, phi: wr.fastsim_ellipse(
    a, b, N, xi, eta, phi, MU, material, n_strips=32 if FAST else 64,
    n_x=32 if FAST else 64)[:3]))


def kbtnh(xi, eta, phi):
    return wr.kbtnh_forces(table, a, b, b, N, xi, eta, phi, MU, material)[:3]


def exact(xi, eta, phi):
    sol = rolling.tangential_solve(grid, pressure, xi, eta, phi, MU, material)
    return sol.fx, sol.fy, sol.mz


MODELS = {"Kalker linear": kalker, "Polach": polach, "FASTSIM": fastsim, "KBTNH": kbtnh,
          f"exact {M_GRID}x{M_GRID}": exact}


def evaluate(model, xi, eta, phi):
    xi, eta, phi = (jnp.asarray(np.broadcast_to(v, np.shape(xi)), dtype=float)
                    for v in (xi, eta, phi))
    return [np.asarray(f) for f in model(xi, eta, phi)]


# %% [markdown]
# ## Creep curves
#
# At small creepage the models follow Kalker's linear theory (FASTSIM and the exact solver
# within their discretisation errors, the KBTNH table within its interpolation error,
# `tables/README.md`); at large creepage the friction models saturate at μN.

# %%
creep = np.linspace(0.0, 4e-3, 9 if FAST else 41)
zeros = np.zeros_like(creep)
curves = {name: (evaluate(m, creep, zeros, zeros)[0], evaluate(m, zeros, creep, zeros)[1])
          for name, m in MODELS.items()}

fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
for name, (fx, fy) in curves.items():
    style = ":" if name == "Kalker linear" else "-"
    axes[0].plot(creep * 1e3, -fx / (MU * N), style, label=name)
    axes[1].plot(creep * 1e3, -fy / (MU * N), style, label=name)
for ax, label in zip(axes, ("longitudinal ξ", "lateral η")):
    ax.set_xlabel(f"{label} [‰]")
    ax.set_ylabel("-F / (μN)")
    ax.set_ylim(0, 1.2)
    ax.grid(True, alpha=0.3)
axes[0].legend()
fig.suptitle("a = b = 5 mm, N = 10 kN, μ = 0.3")
fig.savefig(OUT / "03_creep_curves.png", dpi=100)

# Linear regime: each model's Fx at ξ = 1e-6 against Kalker's -G c^2 c11 ξ.
small = 1e-6
for name, m in MODELS.items():
    fx = evaluate(m, np.array([small]), np.zeros(1), np.zeros(1))[0][0]
    print(f"{name:>16}: Fx / Fx(Kalker linear) at ξ = 1e-6: "
          f"{fx / evaluate(kalker, np.array([small]), np.zeros(1), np.zeros(1))[0][0]:.4f}")

# %% [markdown]
# ## Against CONTACT's exact theory (Fig. 11-13)
#
# CONTACT's Hertzian records with a/b = 1 (12 creepage states: pure ξ, pure η, pure spin
# and combined, at |F| ≈ 0.15, 0.6 and 0.95 μN; exact theory on a 96 x 96 grid). The error of
# each model is |ΔF| / (μN) for the forces and |ΔMz| / (μN c), c = √(ab), for the spin
# moment (Polach neglects the spin moment, as in the paper).

# %%
path = SHARED / "hertz_exact_public.json"
if not path.is_file():
    print(f"{path} not found: the comparison with CONTACT is skipped")
else:
    records = json.loads(path.read_text())["records"]
    creepages = np.array([[r["inputs"]["xi"], r["inputs"]["eta"],
                           r["inputs"]["phi_per_mm"] * 1e3] for r in records])
    ref = np.array([[r["outputs"]["Fx_N"], r["outputs"]["Fy_N"], r["outputs"]["Mz_Nmm"] * 1e-3]
                    for r in records])
    c = np.sqrt(a * b)
    errors = {}
    for name, m in MODELS.items():
        if name == "Kalker linear":
            continue
        fx, fy, mz = evaluate(m, *creepages.T)
        errors[name] = (np.hypot(fx - ref[:, 0], fy - ref[:, 1]) / (MU * N),
                        np.abs(mz - ref[:, 2]) / (MU * N * c))
    ids = [r["id"].removeprefix("hertz_g1_") for r in records]
    clipped = wr.kbtnh_forces(table, a, b, b, N, *(jnp.asarray(v) for v in creepages.T), MU,
                              material)[3]
    clipped = np.asarray(clipped).reshape(len(ids), -1).any(axis=1)
    print("KBTNH inputs outside the table's domain (clipped to its edge):",
          [i for i, c in zip(ids, clipped) if c] or "none")
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    width = 0.8 / len(errors)
    for k, (name, (df, dm)) in enumerate(errors.items()):
        pos = np.arange(len(ids)) + (k - len(errors) / 2 + 0.5) * width
        axes[0].bar(pos, df, width, label=name)
        axes[1].bar(pos, dm, width, label=name)
        print(f"{name:>16}: |ΔF|/(μN) median {np.median(df):.4f} max {df.max():.4f}; "
              f"|ΔMz|/(μN c) max {dm.max():.4f}")
    for ax, label in zip(axes, ("|ΔF| / (μN)", "|ΔMz| / (μN c)")):
        ax.set_xticks(np.arange(len(ids)), ids, rotation=45)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle("errors against CONTACT's exact theory (96 x 96), a/b = 1")
    fig.savefig(OUT / "03_contact_errors.png", dpi=100)
