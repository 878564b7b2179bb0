"""Reproduce the paper's §7 studies and write a report that puts each of its tables and
figures beside the library's result (Fig. 10-13, 15-21).

    python scripts/reproduce_paper.py [--work reproduction-work] [--out docs/reproduction]
                                      [--quick] [--only STAGE ...]

Stages (`--only` runs a subset; the report always covers every figure, from the stage
results stored in WORK):

- `static` (Fig. 10): the static normal problem of `scripts/paper_static.py` at the three
  loads, and the project's exact solver (`wheelrail_jax.rolling.normal_solve`) on the KP
  undeformed distance of each Delta s, which is what the paper gave CONTACT;
- `creep` (Fig. 11-13): the creepages of Tab. 5, prescribed at the contact of each static
  solution (`static_contact(creepage_override=...)`): Polach on the Hertz ellipse, KBTNH
  on the SDEC patch of the nine (Delta s, Delta theta), and the exact tangential solver on
  the exact pressure; eq. 57 against the paper's CONTACT values and against ours;
- `sweep` (Fig. 15): the shipped study `wheelrail_jax/sweep/studies/fig15_bogie_tangent.toml`
  in WORK/fig15 (it resumes by itself), eq. 58 by `sweep.fig15_table`;
- `wheelset` (Fig. 16), `bogie` (Fig. 17-18), `curve` (Fig. 19-21): the shipped scenarios
  with both methods and e = 1 and 0.75, each in `WORK/<scenario>-<method>-e<e>/`
  (`results.csv` and `summary.json` as `wheelrail simulate --out` writes them).

Resuming: a run folder whose `summary.json` says `completed` with the same parameters is
read back, not rerun; the static and creep results (`WORK/static.json`,
`WORK/creep.json`) are reused while their settings match (delete the file to recompute);
the stage results are strict JSON in WORK, so a rerun with everything done only rewrites
the report. The report says which runs were reused and their recorded times.

`--quick`: short simulations (0.1 s), fewer settings (Delta s = 0.3 mm; two sweep cases)
for development and tests, in WORK/quick (the full results are never touched) and, unless
`--out` is given, reported into WORK/quick/report; the report then says at its top that it
was generated in quick mode.

The persistent compilation cache is switched on first (`wheelrail_jax.compilation`; it
also sets `EQX_ON_ERROR=nan`, so that the simulation chunks, whose equinox runtime checks
are otherwise host callbacks that the cache does not store, are compiled once: about 20 s
instead of 75 s per kind of run in a second process).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import pathlib
import platform
import subprocess
import sys
import time

import numpy as np

STAGES = ("static", "creep", "sweep", "wheelset", "bogie", "curve")
REPO = pathlib.Path(__file__).resolve().parents[1]
SIM_SCENARIOS = {"wheelset": "wheelset_tangent", "bogie": "bogie_tangent",
                 "curve": "vehicle_curve"}
RESTITUTIONS = (1.0, 0.75)
FIG15_STUDY = "fig15_bogie_tangent.toml"

# Tab. 5: creepages (v_x, v_y, phi [1/m]) of the three cases. The lateral case uses
# v_y = -beta = -0.000745 (the table prints it rounded to -0.00074).
TAB5 = {"longitudinal": (-0.00077, 0.0, -0.01983), "lateral": (0.0, -0.000745, -0.01981),
        "spin": (0.0, 0.0, -0.54706)}
CASE_FIGURE = {"longitudinal": 11, "lateral": 12, "spin": 13}
LOAD_NAMES = ("wheelset", "bogie", "vehicle")
FRICTION = 0.3  # Tab. 4

# The paper's Fig. 11-13: CONTACT (Delta s = 0.1 mm) forces per load (Fx, Fy [kN],
# Mz [N m]) and the relative errors of eq. 57 [%] (wheelset, bogie, vehicle; Fx, Fy, Mz
# each; None where the paper prints "-"). Row keys: ("contact", ds_mm), ("hertz",),
# ("nonhertz", ds_mm, dtheta_deg).
_NH_ROWS = [("nonhertz", ds, dth) for ds in (0.1, 0.2, 0.3) for dth in (10.0, 5.0, 2.5)]
PAPER_CREEP = {
    "longitudinal": {
        "reference": ((1.002, 0.034, 0.063), (1.622, 0.067, 0.152), (3.023, 0.159, 0.518)),
        "errors": dict(zip([("contact", 0.2), ("contact", 0.3), ("hertz",)] + _NH_ROWS, [
            (-0.6, -1.4, -6.5, -0.7, -1.0, -5.0, -0.8, -1.6, -2.8),
            (-3.6, -6.0, -9.9, -1.5, -2.8, -10.6, -1.2, -2.0, -6.2),
            (-3.6, 91.1, None, -4.5, 89.3, None, -4.4, 86.2, None),
            (1.9, 10.3, -12.2, 2.1, 10.2, -16.7, 2.0, 10.2, -22.1),
            (1.9, 10.3, -12.2, 2.1, 10.3, -16.6, 2.0, 10.2, -22.1),
            (1.9, 10.3, -12.2, 2.1, 10.2, -16.7, 2.0, 10.2, -22.1),
            (1.3, 9.2, -14.4, 2.0, 10.0, -17.4, 1.9, 10.0, -22.5),
            (1.3, 9.2, -14.4, 1.9, 10.0, -17.5, 1.9, 10.0, -22.5),
            (1.3, 9.2, -14.4, 1.9, 10.0, -17.5, 1.9, 10.0, -22.5),
            (1.5, 9.6, -15.0, 1.2, 8.8, -19.6, 2.4, 10.8, -21.6),
            (1.4, 9.5, -15.1, 1.2, 8.8, -19.6, 2.4, 10.8, -21.6),
            (1.4, 9.5, -15.1, 1.2, 8.8, -19.6, 2.4, 10.8, -21.6)])),
    },
    "lateral": {
        "reference": ((0.000, 1.001, -0.561), (0.001, 1.626, -1.294), (0.007, 3.045, -3.626)),
        "errors": dict(zip([("contact", 0.2), ("contact", 0.3), ("hertz",)] + _NH_ROWS, [
            (-199.0, -0.5, 1.0, -17.8, -0.6, 1.1, -6.7, -1.0, 1.0),
            (195.9, -3.4, 6.2, -121.7, -1.4, 2.2, -37.2, -1.3, 1.4),
            (99.7, -2.0, None, 100.0, -3.1, None, 100.2, -3.7, None),
            (-116.8, 4.8, 6.4, -127.5, 4.4, 7.5, -76.0, 4.1, 8.6),
            (-117.1, 4.8, 6.3, -127.3, 4.4, 7.6, -76.1, 4.0, 8.6),
            (-117.0, 4.8, 6.3, -127.4, 4.4, 7.5, -76.1, 4.0, 8.6),
            (-120.5, 4.1, 6.0, -128.9, 4.3, 7.4, -76.7, 3.9, 8.5),
            (-120.2, 4.2, 6.1, -129.2, 4.2, 7.2, -76.7, 3.9, 8.5),
            (-120.3, 4.2, 6.1, -129.1, 4.2, 7.2, -76.6, 3.9, 8.6),
            (-122.2, 4.4, 6.1, -132.7, 3.5, 6.6, -75.5, 4.4, 8.9),
            (-123.2, 4.3, 5.7, -132.6, 3.5, 6.6, -75.6, 4.4, 8.9),
            (-122.9, 4.3, 5.8, -132.7, 3.5, 6.6, -75.6, 4.4, 8.9)])),
    },
    "spin": {
        "reference": ((0.032, 1.000, 0.369), (0.075, 1.898, 0.879), (0.239, 4.394, 2.812)),
        "errors": dict(zip([("contact", 0.2), ("contact", 0.3), ("hertz",)] + _NH_ROWS, [
            (-5.8, 0.9, -6.4, -1.9, 1.3, -4.9, -2.4, 0.6, -4.0),
            (-11.7, 2.4, -15.3, -5.5, 2.6, -9.5, -3.2, 1.5, -6.8),
            (99.9, 6.8, None, 100.0, 7.0, None, 100.1, 6.5, None),
            (-7.8, 14.8, -30.1, -33.8, 14.3, -30.3, -37.4, 12.6, -30.8),
            (-7.9, 14.8, -30.1, -33.8, 14.3, -30.3, -37.4, 12.6, -30.8),
            (-7.9, 14.8, -30.1, -33.8, 14.3, -30.3, -37.4, 12.6, -30.8),
            (-9.7, 13.9, -32.5, -34.6, 14.0, -30.8, -37.8, 12.4, -31.1),
            (-9.6, 13.9, -32.5, -34.8, 14.0, -30.8, -37.8, 12.4, -31.1),
            (-9.6, 13.9, -32.5, -34.7, 14.0, -30.8, -37.8, 12.4, -31.1),
            (-10.8, 14.2, -31.6, -36.5, 13.0, -33.4, -37.3, 13.1, -29.5),
            (-11.0, 14.1, -31.5, -36.5, 13.0, -33.4, -37.3, 13.1, -29.5),
            (-10.9, 14.1, -31.5, -36.5, 13.0, -33.4, -37.3, 13.1, -29.5)])),
    },
}
# A reference printed with fewer digits than this [kN or N m] is not compared (eq. 57 on
# a rounded 0.000 or 0.001 says nothing).
MIN_REFERENCE = 0.010

# The paper's text (§7.1.1, §7.2).
PAPER_FIG10 = {"kp_vs_contact_um": 0.7, "hertz_below_contact_um": (4.0, 8.0, 14.0),
               "kp_pmax_below_contact": 0.10, "dtheta_scatter_N": 28.0}
PAPER_FIG15 = {"t_ratio_range": (2.6, 8.0), "t_ratio_02_5": 3.8}
PAPER_FIG16 = {1.0: {"settle_s": 0.8, "range_kN": (0.5, 13.0)},
               0.75: {"settle_s": 0.3, "mean_kN": 5.4}}
PAPER_FIG17_N = 10301.0
PAPER_FIG19 = {"tread_u_mm": (5.5, 18.0), "flange_u_mm": -38.0}
PAPER_FIG20 = {"flange_N_kN": 11.2, "rear_flange_start_s": 8.3}
PAPER_FIG21 = {"psi_max": 0.05, "g_table_edge": 5.0, "alpha_deg": 45.0}


def settings(quick: bool) -> dict:
    """The stage settings (JSON-able; a stored result is reused only with equal ones)."""
    if quick:
        return dict(quick=True, loads=[5440.0, 10301.0, 23985.0], ds_m=[3e-4],
                    dtheta_deg=[10.0, 5.0], ellipticity=False, duration_s=0.1,
                    methods={"wheelset": ["nonhertz"], "bogie": ["hertz", "nonhertz"],
                             "curve": ["hertz", "nonhertz"]})
    return dict(quick=False, loads=[5440.0, 10301.0, 23985.0], ds_m=[1e-4, 2e-4, 3e-4],
                dtheta_deg=[10.0, 5.0, 2.5], ellipticity=True, duration_s=None,
                methods={stage: ["hertz", "nonhertz"] for stage in SIM_SCENARIOS})


# ----------------------------------------------------------------------------- JSON files

def strict(value):
    """`value` with NumPy types made plain and non-finite floats made None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(path: pathlib.Path, document) -> None:
    """Write strict JSON atomically (a killed run leaves the previous file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(strict(document), indent=1, allow_nan=False) + "\n")
    tmp.replace(path)


def read_json(path: pathlib.Path):
    """The document in `path`, or None when it is missing or not valid JSON."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def series(t, *values, max_points=4200, digits=6):
    """Time series for a plot, thinned by a constant stride to at most `max_points`
    samples and rounded to `digits` significant digits; NaN (no contact) becomes None."""
    stride = max(1, math.ceil(len(t) / max_points))

    def rounded(v):
        v = np.asarray(v, float)[::stride]
        return [float(f"{x:.{digits}g}") if math.isfinite(x) else None for x in v]

    return [rounded(t)] + [rounded(v) for v in values]


def _array(values):
    """A stored series back as a float array (None -> NaN)."""
    return np.array([np.nan if v is None else v for v in values], float)


# ------------------------------------------------------------------ static problem (Fig. 10)

def _patch(sol, side, zone, margin=2.0):
    """The KP patch of one contact on the strips where g_und < `margin` delta (with two
    more on each side): strip centres, g_und, x_L [m], R_Q [m], delta [m], ds [m]."""
    p = sol.result.patch
    y, g = np.asarray(p.y[side, zone]), np.asarray(p.g_und[side, zone])
    delta = float(p.delta[side, zone])
    keep = np.flatnonzero(g < margin * delta)
    lo, hi = max(keep[0] - 2, 0), min(keep[-1] + 3, y.size)
    return dict(y_m=y[lo:hi], g_und_m=g[lo:hi], x_lead_m=np.asarray(p.x_lead[side, zone])[lo:hi],
                rolling_radius_m=float(p.rolling_radius[side, zone]), delta_m=delta, ds_m=p.ds)


def exact_problem(patch):
    """The exact solver's grid and undeformed distance on a KP patch's strips: elements of
    Delta s x Delta s (CONTACT's Delta x = Delta y = Delta s in the paper) centred on the
    strips, h = g_und(y) + x^2 / (2 R_Q) as in the KP model, over |x| up to the rigid
    interpenetration at 1.5 delta. Grid origin at the contact point Q."""
    from wheelrail_jax.rolling import Grid

    ds, radius = patch["ds_m"], patch["rolling_radius_m"]
    y, g = np.asarray(patch["y_m"]), np.asarray(patch["g_und_m"])
    half = math.sqrt(2.0 * radius * 1.5 * patch["delta_m"]) + 2.0 * ds
    mx = 2 * math.ceil(half / ds) + 1
    x = (np.arange(mx) - (mx - 1) / 2) * ds
    grid = Grid(x0=x[0], y0=y[0], dx=ds, dy=ds, mx=mx, my=y.size)
    return grid, g[None, :] + x[:, None] ** 2 / (2.0 * radius)


_EXACT_NORMALS: dict = {}


def exact_normal(patch, normal_force, material):
    """Exact normal solution (`rolling.normal_solve`) on a KP patch's undeformed distance
    at the KP normal force: `(grid, solution)`. Solved once per patch, force and material
    in a process: Fig. 10 reports it and Fig. 11-13 solve the tangential problem on it."""
    from wheelrail_jax.rolling import normal_solve

    key = (float(normal_force), repr(material), patch["ds_m"], patch["rolling_radius_m"],
           patch["delta_m"], np.asarray(patch["y_m"], float).tobytes(),
           np.asarray(patch["g_und_m"], float).tobytes())
    if key not in _EXACT_NORMALS:
        grid, h = exact_problem(patch)
        _EXACT_NORMALS[key] = grid, normal_solve(grid, h, total_force=normal_force,
                                                 material=material)
    return _EXACT_NORMALS[key]


def exact_summary(patch, grid, sol):
    """Approach, maximum pressure, extents and the outline (x_L per strip) of an exact
    normal solution."""
    p = np.asarray(sol.pressure)
    ds = patch["ds_m"]
    x = float(grid.x0) + ds * np.arange(grid.mx)
    inside = p > 0
    x_lead = np.where(inside.any(axis=0), np.max(np.where(inside, x[:, None], -np.inf), axis=0)
                      + 0.5 * ds, 0.0)
    rows = np.flatnonzero(inside.any(axis=0))
    cols = np.flatnonzero(inside.any(axis=1))
    return dict(ds_m=ds, approach_m=float(sol.approach), max_pressure_Pa=float(p.max()),
                normal_force_N=float(sol.total_force), converged=bool(sol.converged),
                length_m=(cols[-1] - cols[0] + 1) * ds, width_m=(rows[-1] - rows[0] + 1) * ds,
                grid=[grid.mx, grid.my], y_m=patch["y_m"], x_lead_m=x_lead)


def run_static(cfg) -> dict:
    """Fig. 10: per load the cases of `paper_static.paper_cases` (penetration, force,
    patch, SDEC, maximum pressure, the KP patches) and the exact solutions per Delta s."""
    import paper_static as ps

    from wheelrail_jax import Material

    geometry, track = ps.paper_problem()
    material = Material()
    loads = []
    for load in cfg["loads"]:
        cases, exact = [], []
        for case in ps.paper_cases(load, geometry, track, cfg["ds_m"], cfg["dtheta_deg"],
                                   cfg["ellipticity"]):
            entry = dict(kind=case["kind"], ds_m=case["ds"], dtheta_deg=case["dtheta_deg"],
                         height_solved=case["height_solved"], height_m=case["height"],
                         **ps.quantities(case["solution"]))
            if case["kind"] == "nonhertz" and case["height_solved"]:
                entry["patch"] = _patch(case["solution"], ps.SIDE, ps.ZONE)
                grid, sol = exact_normal(entry["patch"], entry["normal_force_N"], material)
                exact.append(exact_summary(entry["patch"], grid, sol))
            cases.append(entry)
            print(f"static: {load:.0f} N {case['kind']} ds={case['ds']} "
                  f"dth={case['dtheta_deg']}: delta {entry['penetration_m'] * 1e6:.2f} um",
                  flush=True)
        loads.append(dict(load_N=load, cases=cases, exact=exact))
    return dict(loads=loads)


# ------------------------------------------------------------ creep forces (Fig. 11-13)

def run_creep(cfg, static) -> dict:
    """Fig. 11-13: the Tab. 5 creepages prescribed at every static solution (height as
    solved there): Fx, Fy, Mz on the right wheel's tread in its contact frame, and the
    exact tangential solution on the exact pressure of each Delta s."""
    import jax.numpy as jnp
    import paper_static as ps

    from wheelrail_jax import Material
    from wheelrail_jax.contact import static_contact
    from wheelrail_jax.rolling import tangential_solve

    geometry, track = ps.paper_problem()
    material = Material()
    creep = [jnp.asarray(np.array(c)) for c in zip(*TAB5.values())]
    loads = []
    for entry in static["loads"]:
        rows = []
        for case in entry["cases"]:
            model = ps.case_model(case["kind"], case["ds_m"], case["dtheta_deg"])
            forces = {}
            for name, override in TAB5.items():
                r = static_contact(model, geometry, track, height=case["height_m"],
                                   creepage_override=override).result
                forces[name] = [float(np.asarray(v)[ps.SIDE, ps.ZONE]) for v in (r.fx, r.fy, r.mz)]
            rows.append(dict(kind=case["kind"], ds_m=case["ds_m"],
                             dtheta_deg=case["dtheta_deg"], forces=forces))
        exact = []
        patches = [c["patch"] for c in entry["cases"] if "patch" in c]
        forces_n = [c["normal_force_N"] for c in entry["cases"] if "patch" in c]
        for patch, force in zip(patches, forces_n):
            grid, normal = exact_normal(patch, force, material)
            sol = tangential_solve(grid, normal.pressure, *creep, FRICTION, material)
            exact.append(dict(ds_m=patch["ds_m"], forces={
                name: [float(np.asarray(v)[k]) for v in (sol.fx, sol.fy, sol.mz)]
                for k, name in enumerate(TAB5)}))
        loads.append(dict(load_N=entry["load_N"], rows=rows, exact=exact))
        print(f"creep: {entry['load_N']:.0f} N done", flush=True)
    return dict(cases={k: list(v) for k, v in TAB5.items()}, friction=FRICTION, loads=loads)


def _row_key(row):
    if row["kind"] == "hertz":
        return ("hertz",)
    if row["kind"] == "ellipticity":
        return ("ellipticity", round(row["ds_m"] * 1e3, 3), row["dtheta_deg"])
    return ("nonhertz", round(row["ds_m"] * 1e3, 3), row["dtheta_deg"])


def row_label(key) -> str:
    """Readable label of a creep table row key."""
    if key[0] == "hertz":
        return "Hertzian (Polach)"
    if key[0] in ("contact", "exact"):
        return f"{'CONTACT' if key[0] == 'contact' else 'exact'} Δs = {key[1]:g} mm"
    extra = " (KP ellipticity)" if key[0] == "ellipticity" else ""
    return f"non-Hertzian Δs = {key[1]:g} mm, Δθ = {key[2]:g}°{extra}"


def relative_error(reference, value):
    """Eq. 57 in % (None without a reference); where the signs differ, on magnitudes, and
    flagged."""
    if reference is None or value is None or reference == 0.0:
        return None, False
    flipped = reference * value < 0
    if flipped:
        reference, value = abs(reference), abs(value)
    return 100.0 * (reference - value) / reference, flipped


def _comparable(reference):
    """The reference of eq. 57, or None where it is below `MIN_REFERENCE`."""
    return reference if reference is not None and abs(reference) >= MIN_REFERENCE else None


def creep_tables(creep) -> dict:
    """Per Tab. 5 case: our reference (exact, finest Delta s), the rows' forces, and eq. 57
    against the paper's CONTACT values and against our exact reference, beside the
    paper's errors. Forces in kN and N m as in the paper."""
    out = {}
    for case, paper in PAPER_CREEP.items():
        values, exact = {}, {}
        for k, entry in enumerate(creep["loads"]):
            for row in entry["rows"]:
                f = row["forces"][case]
                values.setdefault(_row_key(row), [None] * 9)[3 * k:3 * k + 3] = \
                    [f[0] * 1e-3, f[1] * 1e-3, f[2]]
            for row in entry["exact"]:
                f = row["forces"][case]
                exact.setdefault(round(row["ds_m"] * 1e3, 3), [None] * 9)[3 * k:3 * k + 3] = \
                    [f[0] * 1e-3, f[1] * 1e-3, f[2]]
        paper_ref = [v for load in paper["reference"] for v in load]
        finest = min(exact) if exact else None
        ours_ref = exact.get(finest, [None] * 9)
        vs_paper, vs_ours = {}, {}
        for key, row in list(values.items()) + [(("exact", ds), v) for ds, v in exact.items()]:
            vs_paper[key] = [relative_error(_comparable(r), v) for r, v in zip(paper_ref, row)]
            if not (key[0] == "exact" and key[1] == finest):
                vs_ours[key] = [relative_error(_comparable(r), v) for r, v in zip(ours_ref, row)]
            if key == ("hertz",):  # Polach has no spin moment: the paper's "-"
                for errors in (vs_paper, vs_ours):
                    errors[key][2::3] = [(None, False)] * 3
        out[case] = dict(values=values, exact=exact, finest_ds_mm=finest, paper_reference=paper_ref,
                         our_reference=ours_ref, vs_paper=vs_paper, vs_ours=vs_ours,
                         paper_errors=paper["errors"])
    return out


# ------------------------------------------------------------------------ sweep (Fig. 15)

def _study_path() -> pathlib.Path:
    import importlib.resources

    return pathlib.Path(str(importlib.resources.files("wheelrail_jax.sweep") / "studies"
                            / FIG15_STUDY))


def fig15_study(cfg):
    """The shipped Fig. 15 study; in quick mode its Hertzian and 0.2 mm / 5 deg cases at
    e = 0.75 for `duration_s` (the same runs as the quick bogie stage: one compilation)."""
    import tomllib

    from wheelrail_jax.sweep import Study, load_study

    path = _study_path()
    if not cfg["quick"]:
        return load_study(path)
    config = tomllib.loads(path.read_text())
    base = {**config["base"], "duration_s": cfg["duration_s"], "contact.restitution": 0.75}
    return Study.build("simulate", base=base, batch_size=1, name="fig15-quick", cases=[
        {"contact.method": "hertz"},
        {"contact.method": "nonhertz", "contact.ds_m": 2e-4, "contact.dtheta_deg": 5.0}])


def _rms_to_reference(records) -> dict:
    """Per case key: rms of the left leading wheel's N minus the reference run's (0.1 mm /
    2.5 deg, same e) after t = 1 s [N], None without a reference."""
    out = {}
    for r in records:
        e = r["params"].get("contact.restitution")
        refs = [q for q in records if q["params"].get("contact.restitution") == e
                and q["params"].get("contact.method") == "nonhertz"
                and math.isclose(q["params"].get("contact.ds_m", 0), 1e-4)
                and q["params"].get("contact.dtheta_deg") == 2.5 and q["status"] == "ok"]
        if not refs or r["status"] != "ok" or r is refs[0]:
            out[r["key"]] = None
            continue
        t = np.asarray(refs[0]["metrics"]["series_time_s"])
        n_ref = np.asarray(refs[0]["metrics"]["series_left_leading_N_N"])
        n = np.interp(t, r["metrics"]["series_time_s"], r["metrics"]["series_left_leading_N_N"])
        late = t > 1.0
        out[r["key"]] = float(np.sqrt(np.mean((n - n_ref)[late] ** 2))) if late.any() else None
    return out


def run_fig15(cfg, work: pathlib.Path) -> dict:
    """Fig. 15: run (or resume) the study in WORK/fig15 and apply eq. 58."""
    from wheelrail_jax.sweep import fig15_table, run_sweep

    study = fig15_study(cfg)
    out = work / "fig15"
    before = {p.stem for p in (out / "cases").glob("*.json")}
    summary = run_sweep(study, out, progress=True)
    rows = fig15_table(summary.records)
    rms = _rms_to_reference(summary.records)
    cases = []
    for rec in summary.records:
        m = rec.get("metrics") or {}
        cases.append(dict(key=rec["key"], status=rec["status"], reused=rec["key"] in before,
                          method=rec["params"].get("contact.method"),
                          ds_mm=round(rec["params"].get("contact.ds_m", 0) * 1e3, 3),
                          dtheta_deg=rec["params"].get("contact.dtheta_deg"),
                          restitution=rec["params"].get("contact.restitution"),
                          sim_wall_s=m.get("sim_wall_s"), compile_s=m.get("compile_s"),
                          wall_time_s=rec.get("wall_time_s"), rms_N=rms.get(rec["key"])))
    return dict(folder=str(out), rows=rows, cases=cases, computed=summary.computed,
                skipped=summary.skipped, failed=summary.failed, n_cases=len(study.cases))


# --------------------------------------------------------------- simulations (Fig. 16-21)

def run_folder(work: pathlib.Path, scenario: str, method: str, restitution: float):
    return work / f"{scenario}-{method}-e{restitution:g}"


def simulation(work: pathlib.Path, scenario_name: str, method: str, restitution: float,
               duration_s=None):
    """One run in its folder, or the finished run already there: `(columns, summary,
    reused)`. A folder is reused when its summary says `completed` for the same
    parameters. Ctrl-C during the run stops the reproduction (the folder is then not
    reused next time)."""
    from wheelrail_jax.simulate import (load_scenario, read_results, simulate,
                                        validate_scenario, with_values)

    values = {"contact.method": method, "contact.restitution": restitution}
    if duration_s is not None:
        values["duration_s"] = duration_s
    scenario = validate_scenario(with_values(load_scenario(scenario_name), values))
    expected = json.loads(json.dumps(dataclasses.asdict(scenario)))
    folder = run_folder(work, scenario_name, method, restitution)
    done = read_json(folder / "summary.json") or {}
    if done.get("status") == "completed" and done.get("parameters") == expected:
        columns, summary = read_results(folder)
        return columns, summary, True
    print(f"simulate: {folder.name}", flush=True)
    result = simulate(scenario, out_dir=folder, progress=True)
    if result.status == "interrupted":
        raise KeyboardInterrupt
    return result.columns, result.summary, False


def run_record(folder: pathlib.Path, summary: dict, reused: bool, **extra) -> dict:
    """What the report says about one run: folder, status and recorded times."""
    keys = ("status", "reason", "simulated_s", "wall_s", "compile_s", "steps_accepted",
            "steps_rejected", "real_time_factor", "flags")
    return dict(folder=folder.name, reused=reused, **{k: summary.get(k) for k in keys}, **extra)


def _stats(v):
    v = np.asarray(v, float)
    if v.size == 0:
        return None
    return dict(mean=float(v.mean()), std=float(v.std()), min=float(v.min()),
                max=float(v.max()))


def settle_time(t, n, load, band=0.1):
    """First time after which |N - load| <= band load for the rest of the run [s]; None
    when the last sample is outside the band."""
    outside = np.flatnonzero(np.abs(np.asarray(n) - load) > band * load)
    if outside.size == 0:
        return float(t[0])
    return None if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1])


def wheelset_analysis(columns, summary, restitution) -> dict:
    """Fig. 16: the left tread's N: settling into a 10 % band about m g / 2, the last loss
    of contact, and its statistics after the paper's stabilisation time for this e."""
    p = summary["parameters"]
    load = 0.5 * p["vehicle"]["wheelset_mass_kg"] * p["gravity_m_s2"]
    t, n = columns["time_s"], columns["ws1_left_tread_N_N"]
    landed = np.flatnonzero(n > 0)
    lost = np.flatnonzero((n <= 0) & (t > (t[landed[0]] if landed.size else np.inf)))
    after = PAPER_FIG16.get(restitution, {}).get("settle_s", 1.0)
    return dict(static_load_N=load, first_contact_s=float(t[landed[0]]) if landed.size else None,
                settle_s=settle_time(t, n, load), last_loss_s=float(t[lost[-1]]) if lost.size
                else None, after_s=after, after=_stats(n[t > after]),
                series=series(t, n, max_points=2500))


def bogie_analysis(columns, summary) -> dict:
    """Fig. 17-18: N of the leading wheelset's left tread and the leading wheelset's
    lateral position; the mean N of every wheel after 1 s."""
    t = columns["time_s"]
    late = t > 1.0
    wheels = {f"ws{i}_{side}": float(np.mean((columns[f"ws{i}_{side}_tread_N_N"]
                                               + columns[f"ws{i}_{side}_flange_N_N"])[late]))
              for i in (1, 2) for side in ("left", "right")} if late.any() else {}
    n, y = columns["ws1_left_tread_N_N"], columns["ws1_y_m"]
    return dict(after=_stats(n[late]), wheel_means_N=wheels,
                y_after_mm=_stats(1e3 * y[late]), series=series(t, n, y, max_points=2500))


def bogie_comparison(runs) -> dict:
    """Fig. 17-18: per e, the two methods' difference in the leading wheelset's lateral
    motion (within 2 s and over the run) and the ratio of their N standard deviations
    after 1 s; per method, the effect of e on N after 1 s."""
    def get(method, e):
        return next((r for r in runs if r["method"] == method and r["restitution"] == e), None)

    out = {"methods": {}, "restitution": {}}
    for e in RESTITUTIONS:
        h, nh = get("hertz", e), get("nonhertz", e)
        if not (h and nh):
            continue
        t_h, _, y_h = (_array(v) for v in h["analysis"]["series"])
        t_n, _, y_n = (_array(v) for v in nh["analysis"]["series"])
        dy = np.abs(np.interp(t_h, t_n, y_n) - y_h) * 1e3
        ratio = None
        if h["analysis"]["after"] and nh["analysis"]["after"]:
            ratio = nh["analysis"]["after"]["std"] / max(h["analysis"]["after"]["std"], 1e-12)
        out["methods"][f"{e:g}"] = dict(dy_2s_mm=float(dy[t_h <= 2.0].max()),
                                        dy_max_mm=float(dy.max()), std_ratio=ratio)
    for method in ("hertz", "nonhertz"):
        a, b = get(method, 1.0), get(method, 0.75)
        if not (a and b):
            continue
        t_a, n_a, _ = (_array(v) for v in a["analysis"]["series"])
        t_b, n_b, _ = (_array(v) for v in b["analysis"]["series"])
        late = t_a > 1.0
        diff = np.abs(np.interp(t_a, t_b, n_b) - n_a)[late]
        out["restitution"][method] = dict(max_dN_N=float(diff.max()) if diff.size else None)
    return out


def _arc(columns, summary, ws):
    s = columns[f"ws{ws}_s_m"]
    c = summary["scenario"]
    return (s > c["curve_start_m"]) & (s < c["curve_end_m"])


def curve_analysis(columns, summary, method) -> dict:
    """Fig. 19-21 for one run: contact points of the outer (left) wheel of the leading
    wheelset, the flange forces of both bogies' leading wheelsets in the full arc, and at
    the outer leading flange the KBTNH inputs (non-Hertzian)."""
    t = columns["time_s"]
    landed = t > 1.0
    out = {"flange": {}, "points": {}}
    for ws in (1, 3):
        n = columns[f"ws{ws}_left_flange_N_N"]
        arc = _arc(columns, summary, ws)
        on = np.flatnonzero((n > 0) & landed)
        out["flange"][f"ws{ws}"] = dict(arc=_stats(n[arc]), first_contact_s=float(t[on[0]])
                                        if on.size else None,
                                        arc_s=[float(t[arc][0]), float(t[arc][-1])]
                                        if arc.any() else None)
    for zone in ("tread", "flange"):
        on = landed & (columns[f"ws1_left_{zone}_N_N"] > 0)
        out["points"][zone] = _stats(1e3 * columns[f"ws1_left_{zone}_wheel_u_m"][on])
    stems = [f"ws{i}_{side}_tread" for i in (1, 2, 3, 4) for side in ("left", "right")]
    treads = [1e3 * columns[f"{s}_wheel_u_m"][landed & (columns[f"{s}_N_N"] > 0)] for s in stems]
    out["points"]["all_treads"] = _stats(np.concatenate(treads))
    sc = summary["scenario"]
    centrifugal = sc["total_mass_kg"] * sc["speed_m_s"] ** 2 / abs(sc["curve_radius_m"])
    out["half_centrifugal_N"] = 0.5 * centrifugal
    out["half_uncompensated_N"] = 0.5 * (centrifugal - sc["total_mass_kg"] * sc["gravity_m_s2"]
                                         * math.sin(sc["cant_angle_rad"]))
    u = {z: np.where(columns[f"ws1_left_{z}_N_N"] > 0, columns[f"ws1_left_{z}_wheel_u_m"], np.nan)
         for z in ("tread", "flange")}
    keys = ["ws1_left_flange_N_N", "ws3_left_flange_N_N"]
    plot = [columns[k] for k in keys] + [u["tread"], u["flange"]]
    if method == "nonhertz":
        stem = "ws1_left_flange"
        on = columns[f"{stem}_N_N"] > 0
        arc = on & _arc(columns, summary, 1)
        k = {name: columns[f"{stem}_{name}"] for name in ("g", "psi", "nu", "alpha", "chi")}
        out["kbtnh"] = dict(
            psi_abs_max=float(np.abs(k["psi"][on]).max()) if on.any() else None,
            g=_stats(k["g"][on]), g_at_least_10=int(np.sum(k["g"][on] >= 10.0)),
            alpha_arc_deg=_stats(np.degrees(k["alpha"][arc])), nu=_stats(k["nu"][on]),
            chi=_stats(k["chi"][on]),
            clipped_samples=(summary.get("flags") or {}).get("kbtnh_clipped_samples"))
        plot += [np.where(on, k[name], np.nan) for name in ("g", "psi", "nu", "alpha", "chi")]
    out["series"] = series(t, *plot)
    return out


def wheel_profiles(conformal_radius) -> dict:
    """Fig. 19: S1002 and the tread and flange parts the simulations use, on u_w [m]."""
    from wheelrail_jax.profiles import tread_flange_split, wheel_profile

    wheel = wheel_profile("s1002")
    parts = tread_flange_split(wheel, conformal_radius=conformal_radius)
    u = np.linspace(-0.045, 0.030, 751)
    return dict(u_m=u, s1002_z_m=wheel.z_numpy(u), tread_z_m=parts.tread.z_numpy(u),
                flange_z_m=parts.flange.z_numpy(u), tread_start_m=parts.tread_start,
                flange_end_m=parts.flange_end, conformal_radius_m=conformal_radius)


def run_simulations(stage: str, cfg, work: pathlib.Path) -> dict:
    """A simulation stage: every method of the stage with both e, each run analysed."""
    name = SIM_SCENARIOS[stage]
    runs = []
    for method in cfg["methods"][stage]:
        for e in RESTITUTIONS:
            columns, summary, reused = simulation(work, name, method, e, cfg["duration_s"])
            if stage == "wheelset":
                analysis = wheelset_analysis(columns, summary, e)
            elif stage == "bogie":
                analysis = bogie_analysis(columns, summary)
            else:
                analysis = curve_analysis(columns, summary, method)
            runs.append(run_record(run_folder(work, name, method, e), summary, reused,
                                   method=method, restitution=e, analysis=analysis))
    out = dict(scenario=name, runs=runs)
    if stage == "bogie":
        out["comparison"] = bogie_comparison(runs)
    if stage == "curve":
        out["profiles"] = wheel_profiles(summary["parameters"]["wheel"]["tread_conformal_radius_m"])
        out["contact_point_deviation_um"] = profile_deviation(out["profiles"], runs)
    return out


def profile_deviation(profiles, runs) -> dict:
    """Largest |simplified - S1002| [um] over each zone's range of contact points."""
    u = np.asarray(profiles["u_m"])
    out = {}
    for zone in ("tread", "flange"):
        ranges = [r["analysis"]["points"][zone] for r in runs if r["analysis"]["points"][zone]]
        if not ranges:
            out[zone] = None
            continue
        lo, hi = min(p["min"] for p in ranges) * 1e-3, max(p["max"] for p in ranges) * 1e-3
        diff = np.abs(np.asarray(profiles[f"{zone}_z_m"]) - np.asarray(profiles["s1002_z_m"]))
        # the range's ends too: a narrow range (the flange's) may hold no sample of u
        inside = diff[(u >= lo) & (u <= hi)]
        out[zone] = float(max(np.max(inside, initial=0.0), *np.interp([lo, hi], u, diff)) * 1e6)
    return out


# ----------------------------------------------------------------------------- the report

def fmt(value, spec=".1f", none="–"):
    """`value` formatted, or `none` for a missing value."""
    return none if value is None else format(value, spec)


def _table(header, rows) -> list:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def _not_run(stage) -> list:
    return [f"*Not run yet:* `python scripts/reproduce_paper.py --only {stage}`.", ""]


def _kp_label(case):
    return f"KP Δs = {case['ds_m'] * 1e3:g} mm, Δθ = {case['dtheta_deg']:g}°"


def static_comparison(static) -> dict:
    """The quantities the paper's text gives for Fig. 10, per load: KP minus exact
    approach (largest over Delta s, same Delta s) and Hertz's difference to the finest
    exact one [um], KP and Hertz maximum pressure relative to the exact one, and the
    largest spread of N over Delta theta at one penetration [N]."""
    out = []
    for entry in static["loads"]:
        cases, exact = entry["cases"], {round(e["ds_m"], 7): e for e in entry["exact"]}
        hertz = next(c for c in cases if c["kind"] == "hertz")
        solved = [c for c in cases if c["kind"] == "nonhertz" and c["height_solved"]]
        finest = exact[min(exact)] if exact else None
        kp_fine = min(solved, key=lambda c: c["ds_m"]) if solved else None
        kp_minus = [c["penetration_m"] - exact[round(c["ds_m"], 7)]["approach_m"]
                    for c in solved if round(c["ds_m"], 7) in exact]
        spreads = []
        for c in solved:
            forces = [d["normal_force_N"] for d in cases if d["kind"] == "nonhertz"
                      and d["ds_m"] == c["ds_m"]]
            spreads.append(max(forces) - min(forces))
        out.append(dict(
            load_N=entry["load_N"],
            kp_minus_exact_um=max(kp_minus, key=abs) * 1e6 if kp_minus else None,
            exact_minus_hertz_um=(finest["approach_m"] - hertz["penetration_m"]) * 1e6
            if finest else None,
            kp_pmax_rel=kp_fine["max_pressure_Pa"] / finest["max_pressure_Pa"] - 1
            if finest and kp_fine else None,
            hertz_pmax_rel=hertz["max_pressure_Pa"] / finest["max_pressure_Pa"] - 1
            if finest else None,
            kp_delta_change_um=(max(c["penetration_m"] for c in solved)
                                - min(c["penetration_m"] for c in solved)) * 1e6
            if solved else None,
            exact_length_rel=finest["length_m"] / kp_fine["length_m"] - 1
            if finest and kp_fine else None,
            exact_width_rel=finest["width_m"] / kp_fine["width_m"] - 1
            if finest and kp_fine else None,
            dtheta_spread_N=max(spreads) if spreads else None))
    return out


def section_fig10(doc, plots) -> list:
    lines = ["## Fig. 10: the static normal problem", "",
             "**Paper.** S1002 on UIC50 at 1:20, centred wheelset, loads of 5440, 10 301 and "
             "23 985 N per wheel (wheelset, bogie, vehicle); patches, penetration, normal force "
             "and maximum pressure of CONTACT, the non-Hertzian method (nine Δs, Δθ; for "
             "Δθ = 5 and 2.5° at the height found with 10°) and Hertz. Its numbers are drawn "
             "only; the text says: the non-Hertzian penetration is within 0.7 µm of CONTACT's, "
             "Hertz's is lower than CONTACT's by 4, 8 and 14 µm, the non-Hertzian maximum "
             "pressure is about 10 % below CONTACT's (Hertz agrees with CONTACT), and N "
             "scatters by at most 28 N over Δθ at one penetration.", ""]
    if doc is None:
        return lines + _not_run("static")
    st = doc["results"]
    lines += ["**Ours** (`scripts/paper_static.py`; right wheel's tread). In place of CONTACT, "
              "the project's exact solver (`wheelrail_jax.rolling.normal_solve`, Kalker's "
              "theory on CONTACT's grid, tested against CONTACT's module 3) solves the normal "
              "problem on the KP undeformed distance of each Δs, h = g_und(y) + x²/(2 R_Q), "
              "with Δx = Δy = Δs and the KP normal force: the input the paper gave CONTACT.",
              ""]
    header = ["load", "method", "δ µm", "N [N]", "L × W mm", "SDEC a, b mm, ψ", "p_max MPa"]
    rows = []
    for entry in st["loads"]:
        label = f"{entry['load_N']:.0f} N"
        for c in entry["cases"]:
            if c["kind"] == "nonhertz" and not c["height_solved"]:
                continue
            name = ("Hertz" if c["kind"] == "hertz" else _kp_label(c)
                    + (" (KP ellipticity, extension)" if c["kind"] == "ellipticity" else ""))
            rows.append([label, name, fmt(c["penetration_m"] * 1e6, ".2f"),
                         fmt(c["normal_force_N"], ".0f"),
                         f"{c['length_m'] * 1e3:.2f} × {c['width_m'] * 1e3:.2f}",
                         f"{c['a_m'] * 1e3:.2f}, {c['b_m'] * 1e3:.2f}, {c['psi']:.3f}",
                         fmt(c["max_pressure_Pa"] * 1e-6, ".0f")])
            label = ""
        for e in entry["exact"]:
            rows.append(["", f"exact, Δs = {e['ds_m'] * 1e3:g} mm ({e['grid'][0]} × "
                         f"{e['grid'][1]})", fmt(e["approach_m"] * 1e6, ".2f"),
                         fmt(e["normal_force_N"], ".0f"),
                         f"{e['length_m'] * 1e3:.2f} × {e['width_m'] * 1e3:.2f}", "",
                         fmt(e["max_pressure_Pa"] * 1e-6, ".0f")])
    lines += _table(header, rows) + [""]
    comp = static_comparison(st)
    paper = PAPER_FIG10
    cols = [f"{c['load_N']:.0f} N" for c in comp]
    lines += ["Side by side with the paper's statements (exact solver in place of CONTACT):", ""]
    rows = [["KP δ − exact δ, same Δs (largest) [µm]",
             f"within ±{paper['kp_vs_contact_um']:g}"]
            + [fmt(c["kp_minus_exact_um"], "+.2f") for c in comp],
            ["exact δ − Hertz δ [µm]",
             ", ".join(f"{v:g}" for v in paper["hertz_below_contact_um"])]
            + [fmt(c["exact_minus_hertz_um"], "+.2f") for c in comp],
            ["KP p_max / exact p_max − 1",
             f"about −{100 * paper['kp_pmax_below_contact']:.0f} %"]
            + [_percent(c["kp_pmax_rel"]) for c in comp],
            ["Hertz p_max / exact p_max − 1", "good agreement"]
            + [_percent(c["hertz_pmax_rel"]) for c in comp],
            ["spread of N over Δθ at one δ (largest over Δs) [N]",
             f"≤ {paper['dtheta_scatter_N']:g}"]
            + [fmt(c["dtheta_spread_N"], ".1f") for c in comp],
            ["change of the KP δ over Δs [µm]", "–"]
            + [fmt(c["kp_delta_change_um"], ".2f") for c in comp],
            ["exact patch length / KP length − 1", "CONTACT longer in x"]
            + [_percent(c["exact_length_rel"]) for c in comp],
            ["exact patch width / KP width − 1", "CONTACT shorter in y"]
            + [_percent(c["exact_width_rel"]) for c in comp]]
    lines += _table(["quantity", "paper"] + cols, rows) + [""]
    if "fig10" in plots:
        lines += [f"![Fig. 10: contact patches]({plots['fig10']})", ""]
    return lines + fig10_reasons(comp) + [""]


def _percent(value):
    return "–" if value is None else f"{100 * value:+.1f} %"


def fig10_reasons(comp) -> list:
    """The discussion of Fig. 10, with the signs of the measured differences."""
    def all_of(key, test):
        values = [c[key] for c in comp if c[key] is not None]
        return bool(values) and all(test(v) for v in values)

    hertz_above = all_of("exact_minus_hertz_um", lambda v: v < 0)
    kp_gap = max((abs(c["kp_minus_exact_um"]) for c in comp
                  if c["kp_minus_exact_um"] is not None), default=None)
    shape = all_of("exact_length_rel", lambda v: v > 0) and all_of("exact_width_rel",
                                                                   lambda v: v < 0)
    return ["**Differences and why.** As in the paper, N hardly depends on Δθ at one "
            "penetration, the KP results hardly on Δs, the KP patch is wider and shorter than "
            "Hertz's with a lower maximum pressure, "
            + ("and the exact patch is longer and narrower than the KP one (the paper: CONTACT's "
               "is larger in x and shorter in y). " if shape else "but the exact patch is not "
               "longer and narrower than the KP one in every case (the paper: CONTACT's is). ")
            + "With the paper's constant ε = 0.55 the KP patch is too wide on tread patches "
            "(about 15 % at the Manchester benchmark, README \"Validation\"), so its maximum "
            "pressure falls further below the exact one than the paper's 10 %, and its "
            "penetration lies below the exact approach (on the Manchester benchmark by 3 % of "
            f"CONTACT's), here by up to {fmt(kp_gap, '.2f')} µm (the paper: within 0.7 µm). "
            + ("Hertz's penetration is *above* the exact one, where the paper's is 4-14 µm "
               "below CONTACT's: the UIC50 head is reconstructed from its arcs (it could not be "
               "checked against a public drawing, `wheelrail_jax/profiles/_rails.py`, "
               "[Add a profile](../howto/profile.md)), and the curvatures of the gap that set "
               "Hertz's ellipse depend on it; on the Manchester benchmark (S1002 / UIC60, both "
               "exactly known) Hertz agrees with CONTACT's exact approach to 1 %."
               if hertz_above else "Hertz's penetration is below the exact one, as in the "
               "paper.")
            + " The spread of N over Δθ stays below the paper's 28 N."]


def _cell(ours, paper):
    """'ours (paper)' for an error table; † where eq. 57 was taken on magnitudes."""
    value, flipped = ours if isinstance(ours, tuple) else (ours, False)
    text = fmt(value, "+.1f") + ("†" if flipped else "")
    return f"{text} ({fmt(paper, '+.1f')})" if paper is not None or value is not None else "–"


def section_creep(case, doc, plots) -> list:
    fig = CASE_FIGURE[case]
    vx, vy, phi = TAB5[case]
    lines = [f"## Fig. {fig}: creep forces, {case} slip (Tab. 5)", "",
             f"**Paper.** The wheel-rail contacts of Fig. 10 with the creepages of Tab. 5 "
             f"(v_x = {vx:g}, v_y = {vy:g}, φ = {phi:g} 1/m): CONTACT's Fx, Fy [kN] and Mz "
             "[N m] at Δs = 0.1 mm per load, and the relative errors of eq. 57, "
             "ΔF = (F_ref − F_sim) / F_ref, of CONTACT at Δs = 0.2 and 0.3 mm, the Hertzian "
             "method (Polach, no spin moment: \"-\") and the non-Hertzian one (KBTNH) at "
             "the nine (Δs, Δθ).", ""]
    if doc is None:
        return lines + _not_run("creep")
    tab = creep_tables(doc["results"])[case]
    loads = [f"{e['load_N']:.0f} N" for e in doc["results"]["loads"]]
    sub = [f"{name} {q}" for name in LOAD_NAMES[:len(loads)] for q in ("Fx", "Fy", "Mz")]
    lines += [f"**Ours.** The paper's creepages prescribed at the right wheel's tread contact "
              "of each static solution of Fig. 10 (`static_contact(height=..., "
              "creepage_override=(v_x, v_y, φ))`; the v_y of the lateral case is −β = "
              "−0.000745, printed −0.00074), forces on the wheel in its contact frame "
              "([Conventions](../conventions.md)). μ = 0.3, G = 80 GPa, ν = 0.3. The exact "
              "reference is the project's exact tangential solver (`rolling.tangential_solve`) "
              "on the exact pressure of Fig. 10 at the same Δs.", "",
              "Reference forces (Fx, Fy in kN, Mz in N m):", ""]
    n = 3 * len(loads)
    ref_rows = [["paper: CONTACT Δs = 0.1 mm"]
                + [fmt(v, ".3f") for v in tab["paper_reference"][:n]],
                [f"ours: exact Δs = {fmt(tab['finest_ds_mm'], 'g')} mm"]
                + [fmt(v, ".3f") for v in tab["our_reference"][:n]]]
    ref_rows.append(["ours / paper − 1"] + [
        fmt(100 * (o / p - 1), "+.1f") + " %" if o is not None and abs(p) >= MIN_REFERENCE
        else "–" for o, p in zip(tab["our_reference"], tab["paper_reference"])])
    lines += _table(["reference"] + sub, ref_rows) + [""]
    paper_err = tab["paper_errors"]
    model_keys = [k for k in tab["values"]]
    lines += ["Eq. 57 [%] **against the paper's CONTACT values** (our forces on our patch; the "
              "paper's own errors in brackets; † eq. 57 on magnitudes: opposite signs; – "
              "where the reference is below 0.010 kN or N m, or for Polach's spin moment):",
              ""]
    rows = []
    for key in model_keys + [("exact", ds) for ds in sorted(tab["exact"])]:
        paper_row = paper_err.get(key, [None] * 9) if key[0] != "exact" else [None] * 9
        rows.append([row_label(key)]
                    + [_cell(o, p) for o, p in zip(tab["vs_paper"][key], paper_row)])
    lines += _table(["simulation"] + sub, rows) + [""]
    lines += [f"Eq. 57 [%] **against our exact solution** (Δs = {fmt(tab['finest_ds_mm'], 'g')} "
              "mm, the same patch; the paper's errors against CONTACT in brackets):", ""]
    rows, worst = [], [[None, None] for _ in range(9)]
    coarser = [("exact", ds) for ds in sorted(tab["exact"]) if ds != tab["finest_ds_mm"]]
    for key in coarser + model_keys:
        pkey = ("contact", key[1]) if key[0] == "exact" else key
        paper_row = paper_err.get(pkey, [None] * 9)
        cells = tab["vs_ours"][key]
        rows.append([row_label(key)] + [_cell(o, p) for o, p in zip(cells, paper_row)])
        if key[0] in ("hertz", "nonhertz"):
            for k, ((v, _), p) in enumerate(zip(cells, paper_row)):
                for j, x in enumerate((v, p)):
                    if x is not None and (worst[k][j] is None or abs(x) > worst[k][j]):
                        worst[k][j] = abs(x)
    rows.append(["max \\|error\\| (Hertzian and non-Hertzian)"]
                + [f"{fmt(o, '.1f')} ({fmt(p, '.1f')})" for o, p in worst])
    lines += _table(["simulation"] + sub, rows) + [""]
    lines += ["Ranges of eq. 57 [%] over the loads (non-Hertzian: and the nine settings), "
              "ours against our exact solution beside the paper's against CONTACT:", ""]
    lines += _table(["simulations", "ΔFx ours (paper)", "ΔFy ours (paper)", "ΔMz ours (paper)"],
                    error_ranges(tab)) + [""]
    if f"fig{fig}" in plots:
        lines += [f"![Fig. {fig}: relative errors]({plots[f'fig{fig}']})", ""]
    return lines + creep_reasons(case, tab) + [""]


def error_ranges(tab) -> list:
    """Rows 'kind: min to max' per force of eq. 57 against our exact solution, beside the
    paper's range against CONTACT over the same rows (non-Hertzian, Hertzian, coarser
    Delta s of the reference solver)."""
    groups = [("non-Hertzian (KBTNH)", lambda k: k[0] == "nonhertz"),
              ("Hertzian (Polach)", lambda k: k[0] == "hertz"),
              ("exact (CONTACT) at Δs = 0.2, 0.3 mm", lambda k: k[0] in ("exact", "contact"))]
    rows = []
    for name, member in groups:
        ours = [v for k, v in tab["vs_ours"].items() if member(k)]
        paper = [v for k, v in tab["paper_errors"].items() if member(k)]
        cells = [name]
        for q in range(3):
            o = [r[j][0] for r in ours for j in range(q, 9, 3) if r[j][0] is not None]
            p = [r[j] for r in paper for j in range(q, 9, 3) if r[j] is not None]
            cells.append(f"{_range(o)} ({_range(p)})")
        rows.append(cells)
    return rows


def _range(values) -> str:
    return f"{min(values):+.1f} to {max(values):+.1f}" if values else "–"


def _flipped(tab) -> list:
    """Columns ('wheelset Fx', ...) where our exact reference and the paper's CONTACT one
    have opposite signs."""
    names = [f"{load} {q}" for load in LOAD_NAMES for q in ("Fx", "Fy", "Mz")]
    return [n for n, o, p in zip(names, tab["our_reference"], tab["paper_reference"])
            if o is not None and _comparable(p) is not None and o * p < 0]


def creep_reasons(case, tab) -> list:
    flipped = _flipped(tab)
    signs = (f"Our exact reference has the opposite sign of the paper's CONTACT value in "
             f"{', '.join(flipped)} (our KBTNH values share the exact solver's signs); there eq. "
             "57 is taken on magnitudes (†). " if flipped else "")
    specific = {
        "longitudinal": "Polach has no spin moment (the paper's \"-\") and takes the spin into "
                        "Fy only through its reduced spin creepage, hence its large Fy error, in "
                        "the paper and here. The small Mz of this case comes mostly from the "
                        "lever of the longitudinal tractions about Q on a patch that extends "
                        "further to one side of Q (ψ up to 0.22 in Fig. 10). ",
        "lateral": "The Fx of this case is a by-product of spin on the laterally asymmetric "
                   "patch and tiny (the paper's reference rounds to 0-7 N), so its relative "
                   "errors say little, as the paper notes for its 199 %. ",
        "spin": "Pure spin gives an Fx only through the lateral asymmetry of the patch; Polach "
                "gives neither Fx nor Mz. Of the large forces, Fy carries the largest "
                "non-Hertzian error, in the paper (its text: 14.8 %) as here: spin creep "
                "forces depend on the lateral extent of the patch, which the KP patch with "
                "ε = 0.55 overestimates. ",
    }
    return ["**Differences and why.** Against our exact solution on the same patch the errors "
            "measure the contact models alone, as the paper's do against CONTACT (ranges "
            "above). Against the paper's CONTACT values the geometry enters as well: the "
            "reconstructed UIC50 head gives another patch (a, b, ψ of Fig. 10), and our exact "
            "reference differs from CONTACT's by the \"ours / paper − 1\" row. "
            + specific[case] + signs
            + "The paper's transversal tangent t_wu (its eq. 4-7) points along u_w, towards "
            "the field side (its Fig. 19 puts the flange at u_w = −38 mm), our y_c from the "
            "field side to the gauge side ([Conventions](../conventions.md)): with the same "
            "creepages, the patch's lateral asymmetry (our ψ > 0: it extends further towards "
            "the gauge side) is mirrored between the two frames. The couplings through that "
            "asymmetry (Fx of the lateral and spin cases, the lever part of Mz in the "
            "longitudinal one) change sign under the mirror, the other forces keep theirs: "
            "the pattern of the sign differences found. The non-Hertzian forces come from "
            "the project's own KBTNH table (`tables/`, generated with the exact solver at "
            "24 × 24; interpolation p95 1-2 % of μN, `tables/README.md`) on the SDEC "
            "equivalent of the KP patch, which with ε = 0.55 is wider and shorter than the "
            "exact patch; the ellipticity-scaled KP (an extension), whose patch is closer to "
            "the exact one, reduces most non-Hertzian errors."]


def _fig15_label(method, ds_mm, dtheta):
    return "Hertzian" if method == "hertz" else f"{ds_mm:g} mm / {dtheta:g}°"


def section_fig15(doc, plots) -> list:
    lines = ["## Fig. 15: time and error ratios of the bogie batch", "",
             "**Paper.** The bogie on tangent track (10 s), Hertzian and non-Hertzian at the "
             "nine (Δs, Δθ), each with e = 0.75 and 1; eq. 58: t_ratio = t_sim / t_fastest, "
             "error_ratio = ∫|N_sim − N_ref| dt / ∫|N_max − N_ref| dt for the left leading "
             "wheel (reference 0.1 mm / 2.5°). The non-Hertzian method is 2.6-8.0 times "
             "slower than the Hertzian one, 3.8 at the chosen 0.2 mm / 5°; Δs = 0.3 mm has by "
             "far the largest errors.", ""]
    if doc is None:
        return lines + _not_run("sweep")
    res = doc["results"]
    lines += [f"**Ours.** The shipped study `wheelrail_jax/sweep/studies/{FIG15_STUDY}` "
              f"(`wheelrail sweep`, in `{pathlib.Path(res['folder']).name}/`; "
              f"{res['skipped']} of {res['n_cases']} cases reused, {res['computed']} computed "
              f"now, {res['failed']} failed), eq. 58 by `wheelrail_jax.sweep.fig15_table`; "
              "wall times of the integration without compilation; rms of N − N_ref after "
              "1 s.", ""]
    by = {}
    for row in res["rows"]:
        key = (row["method"], row["ds_mm"], row["dtheta_deg"])
        by.setdefault(key, {})[row["restitution"]] = row
    cases = {(c["method"], c["ds_mm"] if c["method"] == "nonhertz" else None,
              c["dtheta_deg"] if c["method"] == "nonhertz" else None, c["restitution"]): c
             for c in res["cases"]}
    rows = []
    for key in sorted(by, key=lambda k: (k[0] != "hertz", k[1] or 0, -(k[2] or 0))):
        r = by[key]
        cells = [_fig15_label(*key)]
        cells.append(" / ".join(fmt((cases.get(key + (e,)) or {}).get("sim_wall_s"), ".1f")
                                for e in (0.75, 1.0)))
        for name in ("t_ratio", "error_ratio"):
            for e in (0.75, 1.0):
                row = r.get(e, {})
                cells.append(f"{fmt(row.get(name), '.3f')} "
                             f"({fmt(row.get('paper_' + name), '.3f')})")
        cells.append(" / ".join(fmt((cases.get(key + (e,)) or {}).get("rms_N"), ".1f")
                                for e in (0.75, 1.0)))
        cells.append(" / ".join({True: "yes", False: "no"}.get(
            (cases.get(key + (e,)) or {}).get("reused"), "–") for e in (0.75, 1.0)))
        rows.append(cells)
    lines += _table(["case", "wall s (e = 0.75 / 1)", "t ratio e = 0.75 (paper)",
                     "t ratio e = 1 (paper)", "error ratio e = 0.75 (paper)",
                     "error ratio e = 1 (paper)", "rms to ref. N (0.75 / 1)",
                     "reused (0.75 / 1)"], rows) + [""]
    nh = [r["t_ratio"] for r in res["rows"] if r["method"] == "nonhertz" and r["t_ratio"]]
    chosen = [r for r in res["rows"] if r["method"] == "nonhertz" and r["ds_mm"] == 0.2
              and r["dtheta_deg"] == 5.0]
    hertz = {r["restitution"]: r for r in res["rows"] if r["method"] == "hertz"}
    rel = [r["t_ratio"] / hertz[r["restitution"]]["t_ratio"] for r in chosen
           if r["restitution"] in hertz and r["t_ratio"]]
    lo, hi = PAPER_FIG15["t_ratio_range"]
    lines += [f"Non-Hertzian time ratios: ours {fmt(min(nh) if nh else None, '.2f')}-"
              f"{fmt(max(nh) if nh else None, '.2f')} (paper {lo:g}-{hi:g}); at 0.2 mm / 5°: "
              + ", ".join(f"e = {r['restitution']:g}: {fmt(r['t_ratio'], '.2f')} "
                          f"({fmt(r['paper_t_ratio'], '.2f')})" for r in chosen)
              + f" (the paper's text: {PAPER_FIG15['t_ratio_02_5']:g}); to the Hertzian run of "
              "the same e: " + ", ".join(fmt(v, ".2f") for v in rel) + ".", ""]
    if "fig15" in plots:
        lines += [f"![Fig. 15: time and error ratios]({plots['fig15']})", ""]
    lines += ["**Differences and why.** Our non-Hertzian method costs less relative to the "
              "Hertzian one than the paper's MATLAB code: simulations evaluate the patch on a "
              "10 mm strip window, a wheel zone without contact (the flanges on tangent track) "
              "skips its strips and polar integral, and the profile splines are searched by "
              "bisection (README \"Simulation\"); the cost then depends little on Δθ, and single "
              "runs vary by about 15 % on a shared machine. The error ratios do not reproduce "
              "the paper's ordering: every non-Hertzian run follows the reference within a few "
              "newtons rms on 10 300 N, so eq. 58, normalised by the largest error, ranks the "
              "step-size noise of the adaptive integration more than the discretisation "
              "(README \"Calibration and parameter studies\").", ""]
    return lines


def _runs_of(doc, method=None, e=None):
    return [r for r in doc["results"]["runs"] if (method is None or r["method"] == method)
            and (e is None or r["restitution"] == e)]


def _span(stats, spec=".2f", scale=1.0, sep=" to "):
    """'min to max' of a `_stats` dict (scaled), '–' without one."""
    if not stats:
        return "–"
    return f"{stats['min'] * scale:{spec}}{sep}{stats['max'] * scale:{spec}}"


def _mean_std(stats, spec=".2f", scale=1.0):
    if not stats:
        return "–"
    return f"{stats['mean'] * scale:{spec}} ± {stats['std'] * scale:{spec}}"


def section_fig16(doc, plots) -> list:
    lines = ["## Fig. 16: wheelset on tangent track, normal force of the left tread", "",
             "**Paper.** The ML95 wheelset dropped onto tangent track at 10 m/s with a 2 mm "
             "misalignment. With e = 1 the landing lasts 0.8 s and the force then varies at "
             "high frequency between 0.5 and 13 kN; with e = 0.75 the landing lasts 0.3 s and "
             "the force stays nearly constant at the weight per wheel, 5.4 kN.", ""]
    if doc is None:
        return lines + _not_run("wheelset")
    rows = []
    for r in doc["results"]["runs"]:
        a = r["analysis"]
        paper = PAPER_FIG16.get(r["restitution"], {})
        level = (f"{paper['range_kN'][0]:g}-{paper['range_kN'][1]:g} kN" if "range_kN" in paper
                 else f"≈ {paper.get('mean_kN')} kN")
        rows.append([r["method"], f"{r['restitution']:g}", fmt(a["first_contact_s"], ".3f"),
                     fmt(a["settle_s"], ".2f", "not within the run"),
                     fmt(a["last_loss_s"], ".2f", "none"), f"{a['after_s']:g}",
                     _mean_std(a["after"], ".3f", 1e-3), _span(a["after"], ".2f", 1e-3),
                     f"landing {paper.get('settle_s')} s; {level}"])
    lines += ["**Ours** (`wheelset_tangent`; m g / 2 = "
              f"{doc['results']['runs'][0]['analysis']['static_load_N']:.0f} N). Settled: the "
              "first time after which N stays within ±10 % of m g / 2; statistics after the "
              "paper's landing time for that e.", ""]
    lines += _table(["method", "e", "first contact s", "settled s", "last loss of contact s",
                     "after s", "mean ± std kN", "min to max kN", "paper"], rows) + [""]
    if "fig16" in plots:
        lines += [f"![Fig. 16: wheelset normal force]({plots['fig16']})", ""]
    elastic = [f"{r['method']}: {_span(r['analysis']['after'], '.1f', 1e-3)} kN"
               for r in _runs_of(doc, e=1.0) if r["analysis"]["after"]]
    lines += ["**Differences and why.** With e = 0.75 the force settles at the weight per "
              "wheel as in the paper. With e = 1 our force keeps oscillating, with a larger "
              "amplitude than the paper's 0.5-13 kN"
              + (f" ({'; '.join(elastic)} after 0.8 s)" if elastic else "")
              + ", and the wheel keeps leaving the rail: "
              "nothing but the creep forces dissipates the energy of the drop (README "
              "\"Validation\"). The paper integrates with ode15s at a 0.1 ms maximum step, "
              "whose numerical damping may account for part of its smaller amplitude; our "
              "Tsit5 runs without a step limit. The paper's eq. 43 itself restitutes "
              "e = 0.75 as about 0.82.", ""]
    return lines


def section_fig17(doc, plots) -> list:
    lines = ["## Fig. 17: bogie on tangent track, normal force of the leading left tread", "",
             "**Paper.** The ML95 bogie at 18.3 m/s with a 2 mm misalignment: the contact "
             "settles even with e = 1 (the primary dampers dissipate), e plays no key role, "
             "and the non-Hertzian force has a slightly larger amplitude than the Hertzian "
             f"one; about {PAPER_FIG17_N / 1e3:.1f} kN per wheel.", ""]
    if doc is None:
        return lines + _not_run("bogie")
    rows = []
    for r in doc["results"]["runs"]:
        a, wheels = r["analysis"]["after"], r["analysis"]["wheel_means_N"]
        rows.append([r["method"], f"{r['restitution']:g}", _mean_std(a, ".1f"),
                     _span(a, ".0f"),
                     f"{min(wheels.values()):.0f} to {max(wheels.values()):.0f}" if wheels
                     else "–"])
    lines += ["**Ours** (`bogie_tangent`; N of ws1's left tread after 1 s, and the range of "
              "the four wheels' mean N):", ""]
    lines += _table(["method", "e", "mean ± std N", "min to max N", "wheel means N"], rows)
    comp = doc["results"]["comparison"]
    rows = [[f"std of N after 1 s, non-Hertz / Hertz, e = {e}", fmt(c["std_ratio"], ".2f")]
            for e, c in comp["methods"].items()]
    rows += [[f"max \\|N(e = 1) − N(e = 0.75)\\| after 1 s, {m} [N]", fmt(c["max_dN_N"], ".1f")]
             for m, c in comp["restitution"].items()]
    lines += [""] + (_table(["comparison", "ours"], rows) + [""] if rows else [])
    if "fig17" in plots:
        lines += [f"![Fig. 17: bogie normal force]({plots['fig17']})", ""]
    lines += ["**Differences and why.** As in the paper the force settles at the weight per "
              "wheel with both e, and e changes little after the landing. The oscillation "
              "about the weight is small with both methods in our runs (the ratio above); the "
              "paper relates its difference between the methods to their lateral motions "
              "(Fig. 18), which in our runs stay close.", ""]
    return lines


def section_fig18(doc, plots) -> list:
    lines = ["## Fig. 18: bogie on tangent track, lateral motion of the leading wheelset", "",
             "**Paper.** Both methods decay from the 2 mm misalignment; their small difference "
             "comes from the different tangential models.", ""]
    if doc is None:
        return lines + _not_run("bogie")
    comp = doc["results"]["comparison"]["methods"]
    lines += ["**Ours** (ws1's lateral position y): the difference between the methods at "
              "equal e, and each run's range after 1 s.", ""]
    lines += _table(["e", "max \\|y_Hertz − y_non-Hertz\\|, first 2 s [mm]",
                     "over the run [mm]"],
                    [[e, fmt(c["dy_2s_mm"], ".3f"), fmt(c["dy_max_mm"], ".3f")]
                     for e, c in comp.items()]) + [""]
    lines += _table(["method", "e", "y after 1 s [mm]"],
                    [[r["method"], f"{r['restitution']:g}",
                      _span(r["analysis"]["y_after_mm"], ".3f")]
                     for r in doc["results"]["runs"]]) + [""]
    if "fig18" in plots:
        lines += [f"![Fig. 18: lateral motion]({plots['fig18']})", ""]
    lines += ["**Differences and why.** As in the paper the two methods stay close while "
              "both decay from the misalignment (README \"Simulation\": within 0.17 mm in the "
              "first 2 s and 0.66 mm by 10 s at e = 0.75, the non-Hertzian one slightly "
              "slower); the tangential models differ (Polach on the Hertz ellipse, KBTNH on "
              "the SDEC patch), as in the paper.", ""]
    return lines


def _curve_intro(doc):
    p = doc["results"]["runs"][0]["analysis"]
    return [f"Our curve (`vehicle_curve`): R = 300 m to the right, 60 m clothoids, 350 m arc, "
            f"60 mm cant (the paper's Fig. 14 gives no numbers; chosen so that half the car's "
            f"centrifugal force, {p['half_centrifugal_N'] * 1e-3:.1f} kN, would be the paper's "
            f"11.2 kN; {p['half_uncompensated_N'] * 1e-3:.1f} kN without the part the cant "
            "compensates), the strictly convex tread of Fig. 9a "
            "(`tread_conformal_radius_m = 2`).", ""]


def section_fig19(doc, plots) -> list:
    lo, hi = PAPER_FIG19["tread_u_mm"]
    lines = ["## Fig. 19: contact points on the outer wheel of the leading wheelset", "",
             f"**Paper.** The ML95 vehicle through its curve (Hertz, e = 0.75): tread contact "
             f"points span u_w = {lo:g} to {hi:g} mm, the flange contact lies near "
             f"u_w = {PAPER_FIG19['flange_u_mm']:g} mm, both where the simplified tread and "
             "flange profiles equal S1002.", ""]
    if doc is None:
        return lines + _not_run("curve")
    lines += _curve_intro(doc)
    rows = []
    for r in doc["results"]["runs"]:
        pts = r["analysis"]["points"]
        rows.append([r["method"], f"{r['restitution']:g}", _span(pts["tread"]),
                     _span(pts["all_treads"]), _span(pts["flange"]),
                     fmt(pts["flange"] and pts["flange"]["mean"], ".2f")])
    lines += ["**Ours** (u_w [mm] of ws1's left, the outer, wheel after 1 s; all treads: the "
              "eight wheels):", ""]
    lines += _table(["method", "e", "tread u_w", "all treads u_w", "flange u_w",
                     "flange mean u_w"], rows) + [""]
    dev = doc["results"]["contact_point_deviation_um"]
    lines += [f"Largest distance between the simplified profile and S1002 over the range of "
              f"contact points: tread {fmt(dev.get('tread'), '.1f')} µm, flange "
              f"{fmt(dev.get('flange'), '.1f')} µm.", ""]
    if "fig19" in plots:
        lines += [f"![Fig. 19: contact points]({plots['fig19']})", ""]
    treads = [r["analysis"]["points"]["tread"]["min"] for r in doc["results"]["runs"]
              if r["analysis"]["points"]["tread"]]
    lines += ["**Differences and why.** The flange point is the paper's. The tread points "
              "reach less far towards the flange ("
              + (f"from {min(treads):.1f} mm" if treads else "about 6 mm")
              + " instead of 5.5): the strictly "
              "convex tread replaces S1002's throat by a straight line from u_w = 12.8 mm, "
              "which lies inside the real wheel (22 µm at 6 mm, 118 µm at 0, README "
              "\"Vehicle simulation\"), and the outer wheels in the arc run on that line, the "
              "paper's approximation. The tread that keeps S1002's throat makes the contact "
              "jump across it near flange contact on UIC50 1:20, which stalled the "
              "integration.", ""]
    return lines


def section_fig20(doc, plots) -> list:
    lines = ["## Fig. 20: flange normal force of the leading wheelsets", "",
             f"**Paper.** Hertz and non-Hertz, e = 1 and 0.75: the flange force of the outer "
             f"leading wheel rises suddenly at the curve entry and stays at "
             f"{PAPER_FIG20['flange_N_kN']} kN in the arc (about half the centrifugal force), "
             f"the rear bogie's starts at t = {PAPER_FIG20['rear_flange_start_s']} s with a "
             "similar magnitude; methods and e differ where the force changes quickly.", ""]
    if doc is None:
        return lines + _not_run("curve")
    lines += _curve_intro(doc)
    rows = []
    for r in doc["results"]["runs"]:
        f = r["analysis"]["flange"]
        rows.append([r["method"], f"{r['restitution']:g}"]
                    + [v for ws in ("ws1", "ws3") for v in (_mean_std(f[ws]["arc"], ".2f", 1e-3),
                                                             fmt(f[ws]["first_contact_s"], ".2f"))])
    lines += ["**Ours** (the outer = left flange of ws1, front bogie, and ws3, rear bogie; mean "
              "± std over each wheelset's full arc):", ""]
    lines += _table(["method", "e", "ws1 flange N kN", "ws1 first flange contact s",
                     "ws3 flange N kN", "ws3 first flange contact s"], rows) + [""]
    if "fig20" in plots:
        lines += [f"![Fig. 20: flange normal force]({plots['fig20']})", ""]
    ratios = [r["analysis"]["flange"]["ws1"]["arc"]["mean"] / (PAPER_FIG20["flange_N_kN"] * 1e3)
              for r in doc["results"]["runs"] if r["analysis"]["flange"]["ws1"]["arc"]]
    lines += ["**Differences and why.** The pattern is the paper's: flange contact on the "
              "leading wheelset of each bogie only, constant through the arc, methods and e "
              "differing at the transitions. The level is not: the curve of Fig. 14 is our own "
              "choice (its radius, cant and clothoids are not given), and the flange force "
              "carries, besides the uncompensated centrifugal force, the lateral creep forces "
              "of the leading wheelsets and the bogies' yaw moments; ours is "
              + (f"{min(ratios):.1f}-{max(ratios):.1f}" if ratios else "about 1.8")
              + " times the paper's (ws1); through a 550 m curve the same car still presses "
              "ws1's flange with 16.9 kN (Hertz, README \"Vehicle simulation\"): the lateral "
              "creep forces of the leading wheelset's angle of attack are near saturation "
              "and hardly fall with the radius. The first flange contact times follow from "
              "where our car starts (100 m before the entry clothoid).", ""]
    return lines


KBTNH_NAMES = (("g", "g = a/b"), ("psi", "ψ"), ("nu", "ν"), ("alpha", "α [deg]"),
               ("chi", "χ"))


def section_fig21(doc, plots) -> list:
    lines = ["## Fig. 21: KBTNH inputs at the outer leading flange", "",
             f"**Paper.** Non-Hertz, e = 1 and 0.75: the flange patch is nearly elliptic "
             f"(|ψ| < {PAPER_FIG21['psi_max']}), g exceeds {PAPER_FIG21['g_table_edge']:g} and "
             "is truncated at the edge of the table, the creepages v and χ depend on e in the "
             f"transitions, α is about {PAPER_FIG21['alpha_deg']:g}° (Fx and Fy of the same "
             "order).", ""]
    if doc is None:
        return lines + _not_run("curve")
    rows, alphas = [], []
    for r in _runs_of(doc, "nonhertz"):
        k = r["analysis"].get("kbtnh") or {}
        alpha = k.get("alpha_arc_deg")
        if alpha and alpha.get("mean") is not None and alpha["mean"] > 90.0:
            alphas.append(alpha["mean"])
        rows.append([f"{r['restitution']:g}", fmt(k.get("psi_abs_max"), ".3f"),
                     _span(k.get("g")), fmt(k.get("g_at_least_10"), "d"),
                     fmt(k.get("clipped_samples"), "d"),
                     f"{fmt(alpha and alpha['mean'], '.1f')} ({_span(alpha, '.1f')})",
                     _span(k.get("nu"), ".3g"), _span(k.get("chi"), ".3g")])
    lines += ["**Ours** (ws1's left flange while in contact; α over the full arc):", ""]
    lines += _table(["e", "max \\|ψ\\|", "g", "samples g ≥ 10 (table edge)",
                     "clipped lookups (all contacts)", "α deg, arc mean (range)", "ν", "χ"],
                    rows) + [""]
    if "fig21" in plots:
        lines += [f"![Fig. 21: KBTNH inputs]({plots['fig21']})", ""]
    lines += ["**Differences and why.** As in the paper the flange patch is nearly elliptic "
              "and longer than the paper's table reaches (g ≤ 5). The project's extended "
              "table reaches g = 10 (`tables/README.md`); where the flange patch lies beyond "
              "it the lookups are clipped to g = 10 and counted in `summary.json` "
              "(`flags.kbtnh_clipped_samples`), as the paper truncates at 5. Our α is the "
              "direction of the creepage before the table's symmetries, atan2(η, ξ); "
              "with ξ < 0 the reversal symmetry of Tab. 3 (ξ → −ξ, η → −η) maps it to a "
              "table α of magnitude 180° − α"
              + (f" = {180.0 - alphas[0]:.1f}°" if alphas else "")
              + ", the paper's about 45°: |ξ| ≈ |η|, longitudinal and lateral creep forces "
              "of the same order. The creepages depend on our curve (Fig. 20).", ""]
    return lines


# -------------------------------------------------------------------------------- plots

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_fig10(doc, path):
    """Patches per load: KP (finest Delta s, Delta theta = 10 deg), the exact contact area
    on the same undeformed distance, and the Hertz ellipse."""
    plt = _pyplot()
    loads = doc["results"]["loads"]
    fig, axes = plt.subplots(1, len(loads), figsize=(4.2 * len(loads), 4.2), squeeze=False)
    for ax, entry in zip(axes[0], loads):
        hertz = next(c for c in entry["cases"] if c["kind"] == "hertz")
        t = np.linspace(0, 2 * np.pi, 200)
        ax.plot(1e3 * hertz["b_m"] * np.sin(t), 1e3 * hertz["a_m"] * np.cos(t), "C0",
                label="Hertz")
        kp = [c for c in entry["cases"] if "patch" in c]
        if kp:
            c = min(kp, key=lambda c: c["ds_m"])
            y, x = 1e3 * np.asarray(c["patch"]["y_m"]), 1e3 * np.asarray(c["patch"]["x_lead_m"])
            on = x > 0
            ax.fill_between(y[on], -x[on], x[on], color="C1", alpha=0.35, label=_kp_label(c))
        if entry["exact"]:
            e = min(entry["exact"], key=lambda e: e["ds_m"])
            y, x = 1e3 * np.asarray(e["y_m"]), 1e3 * np.asarray(e["x_lead_m"])
            on = x > 0
            ax.plot(y[on], x[on], "k.", ms=2, label=f"exact, Δs = {e['ds_m'] * 1e3:g} mm")
            ax.plot(y[on], -x[on], "k.", ms=2)
        ax.set_aspect("equal")
        ax.set_xlabel("y_c [mm] (field → gauge side)")
        ax.set_ylabel("x_c [mm] (rolling direction)")
        ax.set_title(f"{entry['load_N']:.0f} N per wheel")
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize="small", loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_creep(case, doc, path):
    """Eq. 57 per row: ours filled, the paper's open, one marker per load; against the
    paper's CONTACT values (top) and against our exact solution (bottom)."""
    plt = _pyplot()
    tab = creep_tables(doc["results"])[case]
    keys = list(tab["values"])
    fig, axes = plt.subplots(2, 3, figsize=(14, 0.35 * len(keys) * 2 + 3), sharey="row")
    markers = ("o", "s", "^")
    for row, (errors, title) in enumerate(((tab["vs_paper"], "against the paper's CONTACT"),
                                           (tab["vs_ours"], "against our exact solution"))):
        for q, name in enumerate(("ΔFx", "ΔFy", "ΔMz")):
            ax = axes[row][q]
            for i, key in enumerate(keys):
                paper = tab["paper_errors"].get(key, [None] * 9)
                for k in range(len(doc["results"]["loads"])):
                    j = 3 * k + q
                    ours = errors.get(key, [(None, False)] * 9)[j][0]
                    if ours is not None:
                        ax.plot(ours, i, markers[k], color=f"C{k}", ms=5)
                    if paper[j] is not None:
                        ax.plot(paper[j], i, markers[k], color=f"C{k}", mfc="none", ms=7)
            ax.axvline(0, color="0.5", lw=0.8)
            ax.set_yticks(range(len(keys)), [row_label(k) for k in keys], fontsize="small")
            ax.set_xlabel(f"{name} [%]")
            ax.set_title(f"{name} {title}", fontsize="medium")
            ax.grid(True, axis="x", alpha=0.3)
        axes[row][0].invert_yaxis()  # rows shared: once per row, the paper's order top down
    handles = [plt.Line2D([], [], marker=m, color=f"C{k}", ls="", label=f"{LOAD_NAMES[k]} (ours)")
               for k, m in enumerate(markers)]
    handles.append(plt.Line2D([], [], marker="o", color="0.3", mfc="none", ls="", label="paper"))
    axes[0][2].legend(handles=handles, fontsize="small", loc="best")
    fig.suptitle(f"Fig. {CASE_FIGURE[case]}: {case} slip, eq. 57")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_fig15(doc, path):
    plt = _pyplot()
    rows = doc["results"]["rows"]
    keys = sorted({(r["method"], r["ds_mm"], r["dtheta_deg"]) for r in rows},
                  key=lambda k: (k[0] != "hertz", k[1] or 0, -(k[2] or 0)))
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharey=True)
    for col, e in enumerate((0.75, 1.0)):
        for row, name in enumerate(("t_ratio", "error_ratio")):
            ax = axes[row][col]
            by = {(r["method"], r["ds_mm"], r["dtheta_deg"]): r for r in rows
                  if r["restitution"] == e}
            pos = np.arange(len(keys))
            ours = [(by.get(k) or {}).get(name) for k in keys]
            paper = [(by.get(k) or {}).get("paper_" + name) for k in keys]
            ax.barh(pos - 0.2, [v or 0 for v in ours], 0.4, label="ours")
            ax.barh(pos + 0.2, [v or 0 for v in paper], 0.4, label="paper", color="0.6")
            ax.set_yticks(pos, [_fig15_label(*k) for k in keys])
            ax.set_title(f"{name.replace('_', ' ')}, e = {e:g}")
            ax.grid(True, axis="x", alpha=0.3)
    axes[0][0].invert_yaxis()
    axes[0][0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _two_panels(doc, path, value, ylabel, title, hline=None, scale=1.0):
    """One panel per e, every method's run: `value(analysis) -> (t, v)`."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4), sharey=True)
    for ax, e, tag in zip(axes, RESTITUTIONS, ("a", "b")):
        for r in _runs_of(doc, e=e):
            t, v = value(r["analysis"])
            ax.plot(t, scale * v, lw=0.7, label=r["method"])
        if hline is not None:
            ax.axhline(hline, color="k", ls=":", lw=0.8, label=f"{hline:g}")
        ax.set_title(f"({tag}) e = {e:g}")
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[0].set_ylabel(ylabel)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_fig16(doc, path):
    load = doc["results"]["runs"][0]["analysis"]["static_load_N"] * 1e-3
    _two_panels(doc, path, lambda a: tuple(_array(v) for v in a["series"][:2]),
                "left tread N [kN]", "Fig. 16: wheelset, normal force of the left tread",
                hline=round(load, 2), scale=1e-3)


def plot_fig17(doc, path):
    _two_panels(doc, path, lambda a: tuple(_array(v) for v in a["series"][:2]),
                "ws1 left tread N [kN]", "Fig. 17: bogie, normal force of the leading left tread",
                hline=PAPER_FIG17_N * 1e-3, scale=1e-3)


def plot_fig18(doc, path):
    _two_panels(doc, path, lambda a: (_array(a["series"][0]), _array(a["series"][2])),
                "ws1 lateral position y [mm]", "Fig. 18: bogie, lateral motion of the leading "
                "wheelset", scale=1e3)


def _curve_run(doc, method, e):
    runs = _runs_of(doc, method, e)
    return runs[0] if runs else None


def plot_fig19(doc, path):
    """(a) The simplified tread and flange profiles' distance to S1002 with the ranges of
    contact points; (b) the contact points over time (the paper's Hertz, e = 0.75 run)."""
    plt = _pyplot()
    run = _curve_run(doc, "hertz", 0.75) or doc["results"]["runs"][0]
    prof = doc["results"]["profiles"]
    t, _, _, u_tread, u_flange = (_array(v) for v in run["analysis"]["series"][:5])
    fig, (ax_p, ax_t) = plt.subplots(1, 2, figsize=(13, 4.5))
    u = 1e3 * np.asarray(prof["u_m"])
    s1002 = np.asarray(prof["s1002_z_m"])
    for zone, colour in (("tread", "C0"), ("flange", "C3")):
        ax_p.plot(u, 1e6 * (np.asarray(prof[f"{zone}_z_m"]) - s1002), colour, lw=1,
                  label=f"{zone} part − S1002")
        pts = run["analysis"]["points"][zone]
        if pts:
            ax_p.axvspan(pts["min"], pts["max"], color=colour, alpha=0.2,
                         label=f"{zone} contact points ({pts['min']:.1f} to {pts['max']:.1f} mm)")
    lo, hi = PAPER_FIG19["tread_u_mm"]
    ax_p.axvline(lo, color="C0", ls=":", lw=0.8, label=f"paper: tread {lo:g}-{hi:g} mm")
    ax_p.axvline(hi, color="C0", ls=":", lw=0.8)
    ax_p.axvline(PAPER_FIG19["flange_u_mm"], color="C3", ls=":", lw=0.8,
                 label=f"paper: flange {PAPER_FIG19['flange_u_mm']:g} mm")
    ax_p.set_ylim(-20, 200)
    ax_p.set_xlabel("u_w [mm] (profile y, field side +)")
    ax_p.set_ylabel("simplified − S1002 profile height [µm] (z down +)")
    ax_p.grid(True, alpha=0.3)
    ax_p.legend(fontsize="small")
    ax_t.plot(t, 1e3 * u_tread, "C0.", ms=1.5, label="tread")
    ax_t.plot(t, 1e3 * u_flange, "C3.", ms=1.5, label="flange")
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("contact point u_w [mm]")
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(fontsize="small")
    fig.suptitle(f"Fig. 19: outer wheel of the leading wheelset ({run['method']}, "
                 f"e = {run['restitution']:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_fig20(doc, path):
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4), sharey=True)
    for ax, method, tag in zip(axes, ("hertz", "nonhertz"), ("a", "b")):
        for k, e in enumerate(RESTITUTIONS):
            run = _curve_run(doc, method, e)
            if run is None:
                continue
            t, n1, n3 = (_array(v) for v in run["analysis"]["series"][:3])
            ax.plot(t, 1e-3 * n1, f"C{k}", lw=0.8, label=f"ws1 (front), e = {e:g}")
            ax.plot(t, 1e-3 * n3, f"C{k}--", lw=0.8, label=f"ws3 (rear), e = {e:g}")
        ax.axhline(PAPER_FIG20["flange_N_kN"], color="k", ls=":", lw=0.8, label="paper 11.2 kN")
        ax.set_title(f"({tag}) {method}")
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[0].set_ylabel("outer flange N [kN]")
    fig.suptitle("Fig. 20: flange normal force, outer wheel of the leading wheelsets")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_fig21(doc, path):
    plt = _pyplot()
    runs = [_curve_run(doc, "nonhertz", e) for e in RESTITUTIONS]
    fig, axes = plt.subplots(len(KBTNH_NAMES), 2, figsize=(13, 10), sharex=True, sharey="row")
    for col, (run, e) in enumerate(zip(runs, RESTITUTIONS)):
        if run is None:
            continue
        s = [_array(v) for v in run["analysis"]["series"]]
        t, values = s[0], s[5:]
        for row, ((name, label), v) in enumerate(zip(KBTNH_NAMES, values)):
            ax = axes[row][col]
            ax.plot(t, np.degrees(v) if name == "alpha" else v, ".", ms=1.5)
            if name == "alpha":
                ax.axhline(PAPER_FIG21["alpha_deg"], color="k", ls=":", lw=0.8,
                           label="paper: about 45°")
                ax.legend(fontsize="small")
            if name == "g":
                ax.axhline(PAPER_FIG21["g_table_edge"], color="k", ls=":", lw=0.8,
                           label="paper's table edge 5")
                ax.axhline(10.0, color="C3", ls=":", lw=0.8, label="our table edge 10")
                ax.legend(fontsize="small")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0][col].set_title(f"e = {e:g}")
        axes[-1][col].set_xlabel("t [s]")
    fig.suptitle("Fig. 21: KBTNH inputs at the outer (left) flange of ws1, non-Hertzian")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def make_plots(docs, out: pathlib.Path) -> dict:
    """Every figure whose stage has results: {figure name: file name}."""
    jobs = {"fig10": ("static", plot_fig10), "fig15": ("sweep", plot_fig15),
            "fig16": ("wheelset", plot_fig16), "fig17": ("bogie", plot_fig17),
            "fig18": ("bogie", plot_fig18), "fig19": ("curve", plot_fig19),
            "fig20": ("curve", plot_fig20), "fig21": ("curve", plot_fig21)}
    for case, fig in CASE_FIGURE.items():
        jobs[f"fig{fig}"] = ("creep", lambda doc, path, case=case: plot_creep(case, doc, path))
    written = {}
    for name, (stage, plot) in sorted(jobs.items()):
        if docs.get(stage) is None:
            continue
        if name == "fig21" and not _runs_of(docs[stage], "nonhertz"):
            continue
        plot(docs[stage], out / f"{name}.png")
        written[name] = f"{name}.png"
    return written


# ------------------------------------------------------------------- header and the file

def section_header(docs, info) -> list:
    lines = ["# Reproduction of the paper's §7", ""]
    if info.get("quick"):
        lines += ["!!! warning \"Quick mode\"",
                  "    Generated with `--quick`: simulations of "
                  f"{settings(True)['duration_s']:g} s, Δs = 0.3 mm only and two sweep cases. "
                  "The numbers below only show that the pipeline runs; they are not the "
                  "reproduction. Run `python scripts/reproduce_paper.py` for it.", ""]
    lines += ["Each table and figure of the paper's §7 (Magalhães et al., *Implementation of a "
              "non-Hertzian contact model for railway dynamic application*, Multibody System "
              "Dynamics 48 (2020) 41-78) beside the library's result, with the differences and "
              "their reasons. Generated by `python scripts/reproduce_paper.py` (its docstring "
              "describes the stages and how a run resumes); the paper's numbers are those "
              "printed in its tables and text.", "",
              f"Generated {info.get('finished_utc', '?')}, commit `{info.get('commit') or '?'}`, "
              f"{info.get('machine', '?')}; JAX {info.get('jax', '?')}, "
              f"`EQX_ON_ERROR={info.get('eqx_on_error', '?')}`. This invocation: "
              f"{fmt(info.get('total_s'), '.0f')} s.", ""]
    rows = []
    for stage in STAGES:
        doc = docs.get(stage)
        now = info.get("stages", {}).get(stage)
        if doc is None:
            rows.append([stage, FIGURES[stage], "not run", "–", "–"])
            continue
        if doc.get("runs_reused") is not None:
            state = (f"run now ({doc['runs_reused']} of {doc['runs_total']} runs reused)"
                     if now else "from an earlier invocation")
        else:
            state = ("computed now" if now and not now["reused"] else
                     "reused (stored results)" if now else "from an earlier invocation")
        rows.append([stage, FIGURES[stage], state, fmt(now and now["wall_s"], ".0f"),
                     f"{fmt(doc.get('compute_s'), '.0f')} ({doc.get('computed_utc', '?')})"])
    lines += _table(["stage", "figures", "this invocation", "wall s (this invocation)",
                     "recorded compute s (when)"], rows)
    recorded = [d["compute_s"] for d in docs.values() if d and d.get("compute_s") is not None]
    lines += ["", f"Recorded compute time of the stages: {fmt(sum(recorded), '.0f')} s in all "
              "(a stage's own wall time when computed for static and creep; for the "
              "simulations and the sweep the sum of their runs' recorded integration and "
              "compilation times).", ""]
    return lines


FIGURES = {"static": "10", "creep": "11-13", "sweep": "15", "wheelset": "16", "bogie": "17-18",
           "curve": "19-21"}


def section_runs(docs) -> list:
    lines = ["## Simulation runs", "",
             "Each run's folder in the work folder holds `results.csv` and `summary.json` as "
             "`wheelrail simulate --out` writes them; a completed run with the same parameters is "
             "reused.", ""]
    rows = []
    for stage in ("wheelset", "bogie", "curve"):
        doc = docs.get(stage)
        for r in (doc["results"]["runs"] if doc else []):
            flags = r.get("flags") or {}
            rows.append([f"`{r['folder']}`", r["status"] or "?", "yes" if r["reused"] else "no",
                         fmt(r["simulated_s"], ".1f"), fmt(r["wall_s"], ".1f"),
                         fmt(r["compile_s"], ".1f"),
                         f"{fmt(r['steps_accepted'], 'd')} ({fmt(r['steps_rejected'], 'd')})",
                         fmt(flags.get("kbtnh_clipped_samples"), "d"),
                         fmt(flags.get("truncated_patch_samples"), "d")])
    if not rows:
        return lines + ["*No simulation stage has run yet.*", ""]
    lines += _table(["run", "status", "reused", "simulated s", "wall s", "compile s",
                     "steps (rejected)", "clipped KBTNH samples", "truncated patches"], rows)
    return lines + [""]


def report_text(docs, info, plots) -> str:
    """The report's Markdown from the stage documents (`docs[stage]` or None), the run
    information and the written plots."""
    lines = section_header(docs, info)
    lines += section_fig10(docs.get("static"), plots)
    for case in TAB5:
        lines += section_creep(case, docs.get("creep"), plots)
    lines += section_fig15(docs.get("sweep"), plots)
    lines += section_fig16(docs.get("wheelset"), plots)
    lines += section_fig17(docs.get("bogie"), plots)
    lines += section_fig18(docs.get("bogie"), plots)
    lines += section_fig19(docs.get("curve"), plots)
    lines += section_fig20(docs.get("curve"), plots)
    lines += section_fig21(docs.get("curve"), plots)
    lines += section_runs(docs)
    return "\n".join(lines).rstrip() + "\n"


def write_report(docs, out: pathlib.Path, info) -> pathlib.Path:
    """Write `out/index.md` and its PNG figures; returns the Markdown file."""
    out.mkdir(parents=True, exist_ok=True)
    plots = make_plots(docs, out)
    path = out / "index.md"
    path.write_text(report_text(docs, info, plots), encoding="utf-8")
    return path


# --------------------------------------------------------------------------------- main

def machine() -> str:
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs"


def commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                             capture_output=True, text=True, timeout=10)
    except OSError:
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True, timeout=10).stdout.strip()
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty else "")


def stage_path(work: pathlib.Path, stage: str) -> pathlib.Path:
    return work / f"{stage}.json"


def load_docs(work: pathlib.Path, cfg) -> dict:
    """The stored stage documents of this mode (None where missing or of other settings)."""
    docs = {}
    for stage in STAGES:
        doc = read_json(stage_path(work, stage))
        docs[stage] = doc if doc and doc.get("settings") == strict(cfg) else None
    return docs


def compute_stage(stage, cfg, work, docs):
    """Run one stage: `(results, compute_s or None)`."""
    if stage == "static":
        return run_static(cfg), None
    if stage == "creep":
        return run_creep(cfg, docs["static"]["results"]), None
    if stage == "sweep":
        res = run_fig15(cfg, work)
        return res, sum((c["sim_wall_s"] or 0) + (c["compile_s"] or 0) for c in res["cases"])
    res = run_simulations(stage, cfg, work)
    return res, sum((r["wall_s"] or 0) + (r["compile_s"] or 0) for r in res["runs"])


def run_stage(stage, cfg, work, docs) -> tuple[dict, bool]:
    """A stage's document, computed or (static, creep) reused: `(doc, reused)`."""
    stored = docs.get(stage)
    depends = docs["static"]["computed_utc"] if stage == "creep" else None
    if stage in ("static", "creep") and stored and stored.get("depends_on") == depends:
        return stored, True
    t0 = time.perf_counter()
    results, compute_s = compute_stage(stage, cfg, work, docs)
    wall = time.perf_counter() - t0
    doc = dict(stage=stage, settings=cfg, computed_utc=utc_now(), depends_on=depends,
               compute_s=wall if compute_s is None else compute_s, results=results)
    runs = results.get("runs") or results.get("cases")
    if stage in ("sweep", *SIM_SCENARIOS):
        doc.update(runs_reused=sum(1 for r in runs if r["reused"]), runs_total=len(runs))
    write_json(stage_path(work, stage), doc)
    return json.loads(json.dumps(strict(doc))), False


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 2)[2])
    parser.add_argument("--work", default="reproduction-work",
                        help="work folder for the runs and stage results (default "
                             "reproduction-work; --quick uses WORK/quick)")
    parser.add_argument("--out", help="report folder (default docs/reproduction; with --quick "
                                      "WORK/quick/report)")
    parser.add_argument("--quick", action="store_true",
                        help="short runs and few settings, for development and tests")
    parser.add_argument("--only", nargs="+", choices=STAGES, metavar="STAGE",
                        help=f"run these stages only ({', '.join(STAGES)}); the report "
                             "covers every figure from the stored results")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    t_start = time.perf_counter()
    import wheelrail_jax as wr

    # First, before JAX and equinox are imported: it also sets EQX_ON_ERROR (docstring).
    wr.enable_compilation_cache()
    from wheelrail_jax.simulate import check_output_dir

    cfg = settings(args.quick)
    work = pathlib.Path(args.work) / ("quick" if args.quick else "")
    out = pathlib.Path(args.out) if args.out else (
        work / "report" if args.quick else REPO / "docs" / "reproduction")
    try:
        work, out = check_output_dir(work), check_output_dir(out)
    except ValueError as err:
        print(f"reproduce_paper: {err}", file=sys.stderr)
        return 2
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))  # paper_static
    import jax

    docs = load_docs(work, cfg)
    selected = [s for s in STAGES if args.only is None or s in args.only]
    if "creep" in selected and "static" not in selected and docs["static"] is None:
        selected.insert(0, "static")  # creep needs the static solutions
    info = dict(quick=args.quick, machine=machine(), jax=jax.__version__, commit=commit(),
                eqx_on_error=os.environ.get("EQX_ON_ERROR", "raise"), stages={})
    try:
        for stage in selected:
            t0 = time.perf_counter()
            print(f"=== stage {stage}", flush=True)
            docs[stage], reused = run_stage(stage, cfg, work, docs)
            info["stages"][stage] = dict(wall_s=time.perf_counter() - t0, reused=reused)
            print(f"=== stage {stage}: {'reused' if reused else 'done'} in "
                  f"{info['stages'][stage]['wall_s']:.1f} s", flush=True)
    except KeyboardInterrupt:
        print("reproduce_paper: interrupted; finished runs and stages are kept in "
              f"{work} (rerun to resume)", file=sys.stderr)
        return 130
    info.update(total_s=time.perf_counter() - t_start, finished_utc=utc_now())
    path = write_report(docs, out, info)
    print(f"report: {path} ({info['total_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
