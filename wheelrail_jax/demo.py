"""The demonstration behind `wheelrail demo`: what the library does, with numbers measured
by the run itself, as a Markdown report with PNG plots (`run_demo`).

Sections:

1. profiles S1002 (tread/flange split), UIC60 1:40, UIC50 1:20;
2. rigid contact geometry of S1002 on UIC60 1:40 against the lateral shift (+-10 mm) and the
   equivalent conicity at 3 mm amplitude;
3. Hertz and Kik-Piotrowski static contact at the paper's three loads, S1002 on UIC50
   1:20, centred wheelset, Tab. 4 material (paper §7.1.1, Fig. 10; KP not in quick mode);
4. creep-force curves F/(mu N) against creepage for a circular patch: Kalker's linear
   theory, Polach, FASTSIM and KBTNH (when a table is found);
5. a gradient by `jax.grad` against a central finite difference;
6. a wheelset simulation: the paper's drop onto tangent track (Fig. 16), 1 s (0.06 s quick);
7. per-contact times of the Hertzian path at batch 1024 (compilation excluded).

The report is rewritten after every section, so an interrupted run keeps what it computed.
Uses built-in profiles only (no reference data).
"""

from __future__ import annotations

import math
import os
import pathlib
import sys
import time

import numpy as np

__all__ = ["run_demo"]

LOADS = (5440.0, 10301.0, 23985.0)  # N per wheel: wheelset, bogie, vehicle (Tab. 4)
LOAD_NAMES = ("wheelset", "bogie", "vehicle")
RIGHT, TREAD = 1, 0  # side and zone indices (docs/conventions.md)
TIMING_BATCH = 1024


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _log(message: str, start: float) -> None:
    print(f"[{time.perf_counter() - start:6.1f} s] {message}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- 1. profiles


def profiles_section(report, out: pathlib.Path, ctx: dict) -> None:
    from .profiles import plot_profiles, rail_profile, tread_flange_split, wheel_profile

    wheel = wheel_profile("s1002")
    split = tread_flange_split(wheel)
    uic60 = rail_profile("uic60")  # 1:40
    uic50 = rail_profile("uic50")  # 1:20
    ctx.update(wheel=wheel, split=split, uic60=uic60, uic50=uic50)

    plt = _plt()
    fig, (ax_w, ax_r) = plt.subplots(1, 2, figsize=(13, 4.8), constrained_layout=True)
    plot_profiles(ax_w, wheel, lw=2.5, color="0.75")
    plot_profiles(ax_w, split.tread, split.flange, lw=1.0)
    for y, label in ((split.tread_start, "tread start"), (split.flange_end, "flange end")):
        ax_w.axvline(y * 1e3, ls=":", lw=0.8, color="k")
        ax_w.annotate(label, (y * 1e3, float(wheel.z(y)) * 1e3), fontsize=8)
    ax_w.plot(split.crossing_y * 1e3, split.crossing_z * 1e3, "kx")
    ax_w.set_title("S1002 wheel and its tread/flange split (paper Fig. 9a)")
    plot_profiles(ax_r, uic60, uic50)
    ax_r.set_title("rails with inclination: UIC60 1:40, UIC50 1:20")
    for ax in (ax_w, ax_r):
        ax.grid(True, alpha=0.3)
    fig.savefig(out / "profiles.png", dpi=110)
    plt.close(fig)

    def z_range(p):
        y = np.linspace(p.y_min, p.y_max, 4001)
        return np.asarray(p.z(y))

    z_w = z_range(wheel)
    rows = [
        ["S1002 wheel", f"{wheel.y_min * 1e3:.2f} ... {wheel.y_max * 1e3:.2f}",
         f"flange height {np.max(z_w) * 1e3:.2f} mm (max z)"],
        ["S1002 tread part", f"{split.tread.y_min * 1e3:.2f} ... {split.tread.y_max * 1e3:.2f}",
         f"equals the wheel for y >= {split.tread_start * 1e3:.2f} mm"],
        ["S1002 flange part", f"{split.flange.y_min * 1e3:.2f} ... {split.flange.y_max * 1e3:.2f}",
         f"equals the wheel for y <= {split.flange_end * 1e3:.2f} mm"],
        ["UIC60 1:40", f"{uic60.y_min * 1e3:.2f} ... {uic60.y_max * 1e3:.2f}",
         f"slope at the top origin {float(uic60.dz(0.0)):.2e}"],
        ["UIC50 1:20", f"{uic50.y_min * 1e3:.2f} ... {uic50.y_max * 1e3:.2f}",
         f"slope at the top origin {float(uic50.dz(0.0)):.2e}"],
    ]
    report.add(
        "Built-in profiles (`wheelrail_jax.profiles`), profile coordinates: y towards the field "
        "side, z downwards (docs/conventions.md). The wheel is split into a tread and a flange "
        "profile (`tread_flange_split`, paper §4.1) whose straight continuations cross at "
        f"y = {split.crossing_y * 1e3:.2f} mm, z = {split.crossing_z * 1e3:.2f} mm.\n\n"
        + _table(["profile", "y range [mm]", "note"], rows)
        + "\n![profiles](profiles.png)\n"
    )


def _table(header, rows):
    from .report import markdown_table

    return markdown_table(header, rows)


# ----------------------------------------------------------------------- 2. rigid geometry


def rigid_section(report, out: pathlib.Path, ctx: dict, quick: bool) -> None:
    from .geometry import WheelsetGeometry
    from .rigid import equivalent_conicity, plot_contact_geometry, rigid_contact
    from .track import tangent_track

    split = ctx["split"]
    r0 = 0.460
    geometry = WheelsetGeometry.build((split.tread, split.flange), nominal_radius=r0,
                                      profile_distance=1.500)
    track = tangent_track(ctx["uic60"], gauge=1.435, gauge_depth=0.014)
    step = 1e-3 if quick else 5e-4
    shifts = np.round(np.arange(-0.010, 0.010 + 1e-12, step), 9)
    result = rigid_contact(geometry, track, shifts)
    converged = np.asarray(result.converged)
    delta_r = np.asarray(result.delta_r)
    conicity = {m: float(equivalent_conicity(shifts, delta_r, 0.003, nominal_radius=r0,
                                             method=m)) for m in ("klingel", "harmonic")}

    fig = plot_contact_geometry(result)
    fig.suptitle("S1002 on UIC60 1:40, r0 = 460 mm, gauge 1435 mm (zero load)")
    fig.savefig(out / "rigid_geometry.png", dpi=110)
    _plt().close(fig)

    wheel_y, rail_y = np.asarray(result.wheel_y), np.asarray(result.rail_y)
    angle = np.degrees(np.asarray(result.contact_angle))
    zone = np.asarray(result.zone)
    names = geometry.zone_names
    rows = []
    for i, s in enumerate(shifts):
        if abs(round(s * 1e3) - s * 1e3) > 1e-6 or round(s * 1e3) % 2:
            continue  # every 2 mm in the table; the plot has all points
        rows.append([
            f"{s * 1e3:+.0f}",
            f"{wheel_y[i, 0] * 1e3:.2f} / {wheel_y[i, 1] * 1e3:.2f}",
            f"{rail_y[i, 0] * 1e3:.2f} / {rail_y[i, 1] * 1e3:.2f}",
            f"{angle[i, 0]:.2f} / {angle[i, 1]:.2f}",
            f"{names[zone[i, 0]]} / {names[zone[i, 1]]}",
            f"{delta_r[i] * 1e3:.3f}",
            "yes" if converged[i] else "**no**",
        ])
    i0 = int(np.argmin(np.abs(shifts)))
    report.add(
        "`rigid_contact` solves, for every lateral shift y of the wheelset (positive to the "
        "left), its height and roll so that both wheels just touch their rails (contact "
        f"search of eq. 18 on the tread and flange zones); {len(shifts)} shifts from -10 to "
        f"+10 mm in one batched call ({int(converged.sum())} of {len(shifts)} converged). "
        "Left / right values; wheel and rail y are profile coordinates (field side +), "
        "contact angles positive towards the track centre, "
        "delta r = r_left - r_right.\n\n"
        + _table(["shift [mm]", "wheel y L/R [mm]", "rail y L/R [mm]",
                  "contact angle L/R [deg]", "zone L/R", "delta r [mm]", "converged"], rows)
        + f"\nCentred wheelset: contact at wheel y = {wheel_y[i0, 1] * 1e3:.2f} mm, rail y = "
        f"{rail_y[i0, 1] * 1e3:.2f} mm, contact angle {angle[i0, 1]:.3f} deg.\n\n"
        "**Equivalent conicity at 3 mm amplitude** (`equivalent_conicity`, EN 15302 "
        "reference principle: Klingel wavelength of the nonlinear kinematic oscillation, "
        "e = 0.75 m, r0 = 0.46 m): "
        f"tan(gamma_e) = **{conicity['klingel']:.4f}**; first-harmonic linearisation "
        f"{conicity['harmonic']:.4f}.\n\n![rigid geometry](rigid_geometry.png)\n"
    )


# ----------------------------------------------------------------- 3. static normal problem


def _record(sol):
    r = sol.result

    def f(v):
        return float(np.asarray(v)[RIGHT, TREAD])

    return dict(delta=f(r.penetration), n=f(r.normal_force), a=f(r.a), b=f(r.b),
                length=f(r.length), width=f(r.width), area=f(r.area), psi=f(r.psi),
                pmax=f(r.max_pressure), z=float(np.asarray(sol.state.z)),
                fz=float(np.asarray(sol.vertical_force)[RIGHT]),
                angle=f(r.contacts.contact_angle), wheel_y=f(r.contacts.wheel_y))


def _row(label, model, p):
    return [label, model, f"{p['delta'] * 1e6:.2f}", f"{p['n']:.1f}", f"{p['fz']:.1f}",
            f"{p['a'] * 1e3:.3f}", f"{p['b'] * 1e3:.3f}",
            f"{p['length'] * 1e3:.2f} x {p['width'] * 1e3:.2f}", f"{p['area'] * 1e6:.2f}",
            f"{p['pmax'] / 1e6:.0f}"]


def static_section(report, out: pathlib.Path, ctx: dict, quick: bool, start: float) -> None:
    from .contact import ContactModel, static_contact
    from .geometry import WheelsetGeometry
    from .materials import Material
    from .rigid import centred_height
    from .track import tangent_track

    split = ctx["split"]
    geometry = WheelsetGeometry.build((split.tread, split.flange), nominal_radius=0.430,
                                      profile_distance=1.500)
    track = tangent_track(ctx["uic50"], gauge=1.435, gauge_depth=0.014)
    material = Material(young_modulus=208e9, poisson_ratio=0.3, shear_modulus=80e9)
    z_touch = centred_height(geometry, track)
    hertz = ContactModel(method="hertz", material=material, friction=0.3)
    hertz_rows = []
    for load in LOADS:
        sol = static_contact(hertz, geometry, track, vertical_load=load)
        if not bool(sol.converged):
            raise RuntimeError(f"the Hertzian load equilibrium at {load} N did not converge")
        hertz_rows.append(_record(sol))
    ctx.update(hertz_model=hertz, static_geometry=geometry, static_track=track,
               hertz_rows=hertz_rows, z_touch=z_touch)
    _log("Hertz static problem done", start)

    header = ["load [N]", "model", "delta [um]", "N [N]", "F_z [N]", "a [mm]", "b [mm]",
              "length x width [mm]", "area [mm^2]", "p_max [MPa]"]
    rows = [_row(f"{load:.0f} ({name})", "Hertz", h)
            for load, name, h in zip(LOADS, LOAD_NAMES, hertz_rows)]
    text = (
        "S1002 (r0 = 430 mm) on UIC50 1:20, centred wheelset, E = 208 GPa, nu = 0.3, "
        "G = 80 GPa (paper Tab. 4). `contact.static_contact` solves the wheelset's height "
        "and roll (optimistix Newton) until the vertical contact force F_z on each wheel "
        "equals the load per wheel (paper §7.1.1; N cos(contact angle) = F_z without creep). "
        f"Unloaded, the wheels touch at height z = {z_touch * 1e3:.4f} mm "
        "(`rigid.centred_height`); the contact angle is "
        f"{math.degrees(hertz_rows[0]['angle']):.3f} deg at wheel y = "
        f"{hertz_rows[0]['wheel_y'] * 1e3:.2f} mm. Hertz: ellipse from the curvatures at the "
        "contact point (eq. 19-20), N = K_H delta^1.5 (eq. 39).\n\n"
    )

    kp_rows, kp_sols = None, None
    if quick:
        kp_note = "Non-Hertzian (KP) static analysis: skipped in `--quick` mode.\n"
    else:
        kp = ContactModel(method="nonhertz", material=material, friction=0.3, epsilon=0.55,
                          ds=1e-4, dtheta=math.radians(5.0))
        kp_rows, kp_sols = [], []
        for load in LOADS:
            sol = static_contact(kp, geometry, track, vertical_load=load)
            if not bool(sol.converged):
                raise RuntimeError(f"the KP load equilibrium at {load} N did not converge")
            kp_rows.append(_record(sol))
            kp_sols.append(sol)
        _log("KP static problem done", start)
        rows = [r for k, h in enumerate(rows) for r in (
            h, _row("", f"KP (SDEC a, b; psi = {kp_rows[k]['psi']:.3f})", kp_rows[k]))]
        text += (
            "Non-Hertzian: Kik-Piotrowski patch on 0.1 mm strips (eq. 22-33), eps = 0.55, "
            "normal force by the polar integral with Delta theta = 5 deg (eq. 44-49), SDEC "
            "semi-axes (eq. 55).\n\n"
        )
        kp_note = (
            "KP against Hertz at the same load: penetration "
            + ", ".join(f"{(pk['delta'] - hk['delta']) * 1e6:+.2f} um"
                        for pk, hk in zip(kp_rows, hertz_rows))
            + "; maximum pressure "
            + ", ".join(f"{100 * (pk['pmax'] / hk['pmax'] - 1):+.1f} %"
                        for pk, hk in zip(kp_rows, hertz_rows))
            + " (paper §7.1.1: Hertz is stiffer, 4, 8, 14 um less penetration than CONTACT; "
            "KP pressures about 10 % below CONTACT and Hertz).\n"
        )
    _plot_patches(out / "patches.png", hertz_rows, kp_sols)
    report.add(text + _table(header, rows) + "\n" + kp_note
               + "\n![contact patches](patches.png)\n")


def _plot_patches(path, hertz_rows, kp_sols) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(LOADS), figsize=(4.3 * len(LOADS), 4.6),
                             constrained_layout=True)
    t = np.linspace(0.0, 2.0 * np.pi, 200)
    for k, ax in enumerate(np.atleast_1d(axes)):
        h = hertz_rows[k]
        ax.plot(h["b"] * 1e3 * np.cos(t), h["a"] * 1e3 * np.sin(t), "C1", lw=1.5,
                label=f"Hertz, p_max {h['pmax'] / 1e6:.0f} MPa")
        if kp_sols is not None:
            patch = kp_sols[k].result.patch
            y = np.asarray(patch.y)[RIGHT, TREAD] * 1e3
            x_lead = np.asarray(patch.x_lead)[RIGHT, TREAD] * 1e3
            inside = np.asarray(patch.inside)[RIGHT, TREAD]
            lo = float(np.asarray(patch.y_lower)[RIGHT, TREAD]) * 1e3
            hi = float(np.asarray(patch.y_upper)[RIGHT, TREAD]) * 1e3
            yy = np.concatenate([[lo], y[inside], [hi]])
            xx = np.concatenate([[0.0], x_lead[inside], [0.0]])
            pmax = float(np.asarray(kp_sols[k].result.max_pressure)[RIGHT, TREAD])
            ax.fill_between(yy, -xx, xx, color="C0", alpha=0.35,
                            label=f"KP, p_max {pmax / 1e6:.0f} MPa")
        ax.set_title(f"N = {LOADS[k]:.0f} N ({LOAD_NAMES[k]})")
        ax.set_xlabel("y_c [mm] (towards the gauge side)")
        ax.set_ylabel("x_c [mm] (rolling direction)")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("S1002 / UIC50 1:20, right wheel tread: contact patches (paper Fig. 10)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------- 4. creep curves


def _find_table():
    """The KBTNH table (wheelrail_jax.tables_location.find_kbtnh_table), or None."""
    from .tables_location import find_kbtnh_table

    try:
        return find_kbtnh_table()
    except FileNotFoundError:
        return None


def creep_section(report, out: pathlib.Path, ctx: dict, quick: bool) -> None:
    import jax
    import jax.numpy as jnp

    from .materials import Material
    from .tables import load_table
    from .tangential import (fastsim_ellipse, kalker_coefficients, kalker_linear, kbtnh_forces,
                             polach)

    material = Material(young_modulus=208e9, poisson_ratio=0.3, shear_modulus=80e9)
    g, nu, mu = material.shear_modulus, material.poisson_ratio, 0.3
    a = b = 4e-3
    n_force = 10301.0
    count = 21 if quick else 61
    creep = np.linspace(0.0, 0.006, count)
    limit = mu * n_force
    zeros = jnp.zeros(count)
    curves = {}  # name -> (longitudinal, lateral) f = -F / (mu N)

    lin_x = kalker_linear(a, b, jnp.asarray(creep), zeros, zeros, g, nu)[0]
    lin_y = kalker_linear(a, b, zeros, jnp.asarray(creep), zeros, g, nu)[1]
    curves["Kalker linear"] = (-np.asarray(lin_x) / limit, -np.asarray(lin_y) / limit)
    pol_x = polach(a, b, n_force, jnp.asarray(creep), zeros, zeros, mu, g, nu)[0]
    pol_y = polach(a, b, n_force, zeros, jnp.asarray(creep), zeros, mu, g, nu)[1]
    curves["Polach"] = (-np.asarray(pol_x) / limit, -np.asarray(pol_y) / limit)
    for name, values in curves.items():
        for v in values:
            if not np.all(np.isfinite(v)):
                raise FloatingPointError(f"{name} creep forces are not finite")
    notes = []
    fast = jax.jit(jax.vmap(lambda x, y: fastsim_ellipse(a, b, n_force, x, y, 0.0, mu,
                                                         material)[:2]))
    fx_x, _ = fast(jnp.asarray(creep), zeros)
    _, fy_y = fast(zeros, jnp.asarray(creep))
    curves["FASTSIM (64 x 64)"] = (-np.asarray(fx_x) / limit, -np.asarray(fy_y) / limit)
    table_path = _find_table()
    if table_path is None:
        notes.append("KBTNH: no table found (shipped table or $WHEELRAIL_KBTNH_TABLE)")
    else:
        table = load_table(table_path)
        kx = kbtnh_forces(table, a, b, b, n_force, jnp.asarray(creep), zeros, zeros, mu,
                          material)
        ky = kbtnh_forces(table, a, b, b, n_force, zeros, jnp.asarray(creep), zeros, mu,
                          material)
        clipped = bool(np.any(np.asarray(kx[3])) or np.any(np.asarray(ky[3])))
        curves[f"KBTNH ({table_path.name})"] = (-np.asarray(kx[0]) / limit,
                                               -np.asarray(ky[1]) / limit)
        if clipped:
            notes.append("KBTNH: some points lie outside the table and were clipped")
    c11, c22, _, _ = (float(c) for c in kalker_coefficients(a / b, nu))

    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True)
    for k, (ax, label) in enumerate(zip(axes, ("longitudinal xi", "lateral eta"))):
        for j, (name, values) in enumerate(curves.items()):
            style = "--" if name.startswith("Kalker") else "-"
            ax.plot(creep * 1e3, values[k], style, color=f"C{j}", label=name)
        ax.set_ylim(0.0, 1.15)
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_xlabel(f"{label} [1e-3] (wheel relative to rail)")
        ax.set_ylabel("-F / (mu N)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Creep forces, circular patch a = b = {a * 1e3:.0f} mm, N = {n_force:.0f} N, "
                 f"mu = {mu}, G = 80 GPa, nu = 0.3")
    fig.savefig(out / "creep_curves.png", dpi=110)
    plt.close(fig)

    picks = [0.0003, 0.0006, 0.0009, 0.0015, 0.003, 0.006]
    rows = []
    for value in picks:
        i = int(np.argmin(np.abs(creep - value)))
        rows.append([f"{creep[i] * 1e3:.2f}"] + [f"{v[0][i]:.3f} / {v[1][i]:.3f}"
                                                for v in curves.values()])
    report.add(
        f"Tangential forces on the wheel for a circular patch (a = b = {a * 1e3:.0f} mm, "
        f"N = {n_force:.0f} N, mu = {mu}; Kalker c11 = {c11:.3f}, c22 = {c22:.3f} at nu = 0.3) "
        "under pure longitudinal or pure lateral creepage, as -F/(mu N) (forces oppose the "
        "creepage). Each cell: longitudinal / lateral.\n\n"
        + _table(["creepage [1e-3]"] + list(curves), rows)
        + ("\n" + "\n".join(f"- {n}" for n in notes) + "\n" if notes else "")
        + "\n![creep curves](creep_curves.png)\n"
    )


# ----------------------------------------------------------------------- 5. gradient


def gradient_section(report, ctx: dict) -> None:
    import jax
    import jax.numpy as jnp

    from .contact import evaluate_contacts
    from .geometry import WheelsetState

    model, geometry, track = ctx["hertz_model"], ctx["static_geometry"], ctx["static_track"]
    z_ref = ctx["hertz_rows"][1]["z"]  # the bogie load case
    velocity = jnp.array([2.0, 0.0, 0.0])
    omega = jnp.array([0.0, 2.0 / float(geometry.nominal_radius), 0.0])

    def normal_force(z):
        state = WheelsetState(z=z)
        res = evaluate_contacts(model, geometry, track, state, velocity, omega)
        return res.normal_force[RIGHT, TREAD]

    value_and_grad = jax.jit(jax.value_and_grad(normal_force))
    n0, grad = (float(v) for v in value_and_grad(jnp.asarray(z_ref)))
    h = 1e-8
    # The finite difference from the values of the same compiled function.
    fd = (float(value_and_grad(jnp.asarray(z_ref + h))[0])
          - float(value_and_grad(jnp.asarray(z_ref - h))[0])) / (2 * h)
    rel = abs(grad - fd) / abs(fd)
    report.add(
        "The whole Hertzian pipeline (contact search eq. 18 -> curvatures -> Hertz ellipse -> "
        "N) is differentiable. Normal force of the right tread contact against the wheelset "
        f"height z at the bogie case (z = {z_ref * 1e3:.5f} mm, N = {n0:.1f} N):\n\n"
        + _table(["quantity", "value"], [
            ["dN/dz by `jax.grad`", f"{grad:.6e} N/m"],
            [f"dN/dz by central difference (h = {h:g} m)", f"{fd:.6e} N/m"],
            ["relative difference", f"{rel:.1e}"],
        ])
    )


# --------------------------------------------------------------------- 6. simulation


def simulation_section(report, out: pathlib.Path, quick: bool) -> None:
    from .simulate import load_scenario, plot_results, simulate, with_values

    # Quick: 0.06 s in 0.02 s chunks (the settings of tests/test_simulate.py, whose
    # compiled chunk function it reuses when both run in one process).
    duration, chunk = (0.06, 0.02) if quick else (1.0, 0.25)
    scenario = with_values(load_scenario("wheelset_tangent"),
                           {"duration_s": duration, "solver.chunk_s": chunk})
    start = time.perf_counter()
    result = simulate(scenario, out_dir=out / "simulation", progress=False)
    wall = time.perf_counter() - start
    if result.status != "completed":
        raise RuntimeError(f"the simulation ended as {result.status}: "
                           f"{result.summary.get('reason')}")
    plots = plot_results(result.columns, result.summary, out / "simulation")
    c, summary = result.columns, result.summary
    t = c["time_s"]
    landing = float(t[np.argmax((c["ws1_left_tread_N_N"] > 0) | (c["ws1_right_tread_N_N"] > 0))])
    late = t >= 0.5 * duration
    weight = summary["scenario"]["total_mass_kg"] * summary["scenario"]["gravity_m_s2"]
    vertical = sum(c[f"ws1_{side}_{zone}_Fz_N"] for side in ("left", "right")
                   for zone in ("tread", "flange"))
    rows = [
        ["first contact (landing)", f"{landing * 1e3:.1f} ms"],
        ["mean left / right tread N, second half",
         f"{np.mean(c['ws1_left_tread_N_N'][late]):.0f} / "
         f"{np.mean(c['ws1_right_tread_N_N'][late]):.0f} N (m g / 2 = {weight / 2:.0f} N)"],
        ["mean sum of vertical contact forces / m g, second half",
         f"{np.mean(vertical[late]) / weight:.4f}"],
        ["lateral displacement range", f"{np.min(c['ws1_y_m']) * 1e3:.3f} ... "
                                        f"{np.max(c['ws1_y_m']) * 1e3:.3f} mm"],
        ["solver steps accepted / rejected",
         f"{summary['steps_accepted']} / {summary['steps_rejected']}"],
        ["wall time (compilation included)", f"{wall:.1f} s"],
    ]
    links = "".join(f"\n![{p.stem}](simulation/{p.name})\n" for p in plots)
    report.add(
        f"The ML95 wheelset of Tab. 4 dropped from 0.2 mm onto tangent track (UIC50 1:20) at "
        f"10 m/s with 2 mm lateral offset, Hertz + Lankarani-Nikravesh (e = 0.75) + Polach, "
        f"{duration:g} s of the paper's 10 s run (Fig. 16; `wr.simulate` with the shipped "
        "scenario `wheelset_tangent`, diffrax Tsit5, rtol = atol = 1e-7). Results in "
        "`simulation/results.csv` and `simulation/summary.json`.\n\n"
        + _table(["quantity", "value"], rows) + links
    )


# ----------------------------------------------------------------------- 7. timings


def _time(fn, args, repeats: int) -> float:
    import jax

    jax.block_until_ready(fn(*args))  # compile, excluded
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t)
    return best


def timing_section(report, ctx: dict, quick: bool) -> None:
    import jax
    import jax.numpy as jnp

    from .contact import evaluate_contacts
    from .geometry import WheelsetState
    from .patch import hertz_ellipse_from_penetration
    from .tangential import polach

    model, geometry, track = ctx["hertz_model"], ctx["static_geometry"], ctx["static_track"]
    material = model.material
    n = TIMING_BATCH
    repeats = 3 if quick else 5
    rng = np.random.default_rng(0)
    rows = []

    # Contact laws alone: Hertz ellipse from (A, B, delta) + Polach with spin.
    curv_a = jnp.asarray(rng.uniform(3.0, 12.0, n))
    curv_b = jnp.asarray(rng.uniform(1.0, 1.3, n))
    delta = jnp.asarray(rng.uniform(10e-6, 80e-6, n))
    xi, eta = jnp.asarray(rng.uniform(-3e-3, 3e-3, n)), jnp.asarray(rng.uniform(-3e-3, 3e-3, n))
    phi = jnp.asarray(rng.uniform(-0.5, 0.5, n))

    @jax.jit
    def laws(curv_a, curv_b, delta, xi, eta, phi):
        e = hertz_ellipse_from_penetration(curv_a, curv_b, delta, material)
        fx, fy, _ = polach(e.a, e.b, e.normal_force, xi, eta, phi, 0.3,
                           material.shear_modulus, material.poisson_ratio)
        return e.normal_force, fx, fy

    t_laws = _time(laws, (curv_a, curv_b, delta, xi, eta, phi), repeats)
    rows.append(["Hertz ellipse + N (eq. 19-20, 39) + Polach (eq. 51)", f"{n} contacts",
                 f"{t_laws * 1e3:.2f}", f"{t_laws / n * 1e6:.3f}"])
    report.add(_table(["path", "batch", "time per call [ms]", "per contact [us]"], rows))
    if quick:
        report.add(f"Best of {repeats} calls after a warm-up call (compilation excluded). "
                   "Full-pipeline timing (contact search included): skipped in `--quick` mode.\n")
        return

    # Full pipeline per wheelset state: search of both wheels' zones + Hertz + creepages + Polach.
    z0 = ctx["hertz_rows"][1]["z"]
    states = WheelsetState(
        y=jnp.asarray(rng.uniform(-2e-3, 2e-3, n)),
        z=jnp.asarray(z0 + rng.uniform(-2e-5, 2e-5, n)),
        yaw=jnp.asarray(rng.uniform(-2e-3, 2e-3, n)),
    )
    velocity = jnp.array([10.0, 0.0, 0.0])
    omega = jnp.array([0.0, 10.0 / float(geometry.nominal_radius), 0.0])

    @jax.jit
    def pipeline(states):
        res = evaluate_contacts(model, geometry, track, states, velocity, omega)
        return res.normal_force, res.fx, res.fy

    t_full = _time(pipeline, (states,), 3)
    contacts = n * 2 * geometry.num_zones
    rows.append([f"full Hertzian pipeline (`evaluate_contacts`): search eq. 18 on 2 sides x "
                 f"{geometry.num_zones} zones, creepages, Hertz, Polach", f"{n} wheelsets",
                 f"{t_full * 1e3:.1f}",
                 f"{t_full / contacts * 1e6:.2f} per side x zone ({t_full / n * 1e6:.1f} per "
                 "wheelset)"])
    note = (f"\nBest of {repeats} (contact laws) and 3 (full pipeline) calls after a warm-up "
            f"call (compilation excluded), float64, {os.cpu_count()} CPU cores, JAX on "
            f"{jax.devices()[0].platform}.\n")
    report.parts[-1] = _table(["path", "batch", "time per call [ms]", "per contact [us]"],
                              rows) + note
    report.write()


# ----------------------------------------------------------------------------- driver


def run_demo(output, quick: bool = False) -> int:
    """Run the demonstration and write `output/report.md` with its plots.

    **Arguments:** `output`: folder (created; an existing file is refused before any
    work); `quick`: fewer points, no non-Hertzian static analysis, a 0.06 s simulation.

    **Returns:** 0 when the core sections (1-4) succeeded, 1 otherwise, 130 after Ctrl-C
    (the sections finished so far stay in the report). Prints the report's path.
    """
    start = time.perf_counter()
    out = pathlib.Path(output)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--output {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    quick = bool(quick)

    import jax

    from . import __version__
    from .report import Report

    report = Report(
        out / "report.md", "wheelrail-jax demonstration",
        f"wheelrail-jax {__version__}, JAX {jax.__version__} on "
        f"{jax.devices()[0].platform}; {'quick' if quick else 'full'} run started "
        f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}. SI units in the library; "
        "millimetres and micrometres in tables. All numbers below were computed by this run. "
        "Implements Magalhaes et al. (2020), equation numbers refer to it.",
    )
    ctx: dict = {}
    try:
        with report.section("1. Profiles", core=True):
            profiles_section(report, out, ctx)
        _log("profiles", start)
        with report.section("2. Rigid contact geometry and equivalent conicity", core=True):
            if "split" not in ctx:
                raise RuntimeError("needs the profiles of section 1")
            rigid_section(report, out, ctx, quick)
        _log("rigid geometry", start)
        with report.section("3. Static normal contact at the paper's loads", core=True):
            if "split" not in ctx:
                raise RuntimeError("needs the profiles of section 1")
            static_section(report, out, ctx, quick, start)
        _log("static contact", start)
        with report.section("4. Creep-force curves", core=True):
            creep_section(report, out, ctx, quick)
        _log("creep curves", start)
        with report.section("5. Differentiability: a gradient by jax.grad"):
            if "hertz_model" not in ctx:
                raise RuntimeError("needs the static solution of section 3")
            gradient_section(report, ctx)
        _log("gradient", start)
        with report.section("6. A wheelset simulation"):
            simulation_section(report, out, quick)
        _log("simulation", start)
        with report.section("7. Timings of the Hertzian path"):
            if "hertz_model" not in ctx:
                raise RuntimeError("needs the static solution of section 3")
            timing_section(report, ctx, quick)
        _log("timings", start)
    except KeyboardInterrupt:
        report.add("**Run interrupted**: the sections above are complete.\n")
        print(report.path)
        return 130
    status = ("all sections completed" if not report.failed
              else "sections not available: " + ", ".join(report.failed))
    report.add(f"## Summary\n\n{status}. Total wall time "
               f"{time.perf_counter() - start:.1f} s, process CPU time {time.process_time():.1f} s "
               "(JAX compilation included).\n")
    print(report.path)
    return 1 if report.core_failed else 0
