"""Manchester benchmark (S1002 on UIC60 1:40, case A-2.2) with the static contact analysis,
beside CONTACT's results.

    python scripts/mbench_static.py [--shared ../shared] [--cases 1 2 ...] [--ds 1e-4]

For every case (lateral shift y_ws = 0 ... 10 mm with yaw 2.4 mrad per mm) the wheelset is
pressed down by 10 kN per wheel (height and roll solved, `contact.static_contact`) with
three models: `hertz`, `nonhertz` (the paper's KP patch, eps = 0.55) and `nh-ellip`
(the non-Hertzian path with the ellipticity-corrected KP scaling, `kp_scaling="ellipticity"`).
Printed per wheel and contact: penetration (CONTACT's approach), normal force, patch
length (x) and width (y), maximum pressure, and the ratios to CONTACT's exact solution
(`mbench_a22_left.ref_out`, `mbench_a22_right.ref_out`); CONTACT's KPEC variant
(`mbench_a22_kpec.ref_out`, right wheel, y_ws = 0, 0.5, 5 mm) is printed beside it.
CONTACT's extents are those of its elements in contact (0.2 x 0.2 mm, edge to edge).
Material: G = 82 GPa, nu = 0.28 (E = 2 G (1 + nu)), as in the benchmark.

Coordinates: CONTACT's y_ws is positive towards the right rail and its yaw turns the front
to the right; here shift = -y_ws and yaw = -yaw_CONTACT (track y to the left, z up).
The reference files are read-only data of ../shared (CONTACT, Apache-2.0), not part of
the project.
"""

from __future__ import annotations

import argparse
import pathlib
import re

import numpy as np

CONTACT_SYMBOLS = set("*S|+")  # adhesion, slip, (plastic) markers: elements in contact


def parse_ref_out(path):
    """Per case: y_ws [mm], yaw [rad], FN [N], approach [mm], pmax [MPa], extents [mm]."""
    text = pathlib.Path(path).read_text()
    cases = []
    for block in re.split(r"\n Case +\d+\n", text)[1:]:
        lines = block.splitlines()
        rec = {}
        for i, line in enumerate(lines):
            if line.strip().startswith("S_WS"):
                vals = lines[i + 1].split()
                rec["y_ws_mm"], rec["yaw_rad"] = float(vals[1]), float(vals[4])
            elif line.strip().startswith("FN ") and "FX" in line:
                rec["fn_N"] = float(lines[i + 1].split()[0])
            elif "APPROACH" in line and "PMAX" in line:
                vals = lines[i + 1].split()
                rec["approach_mm"], rec["pmax_MPa"] = float(vals[3]), float(vals[4])
            elif line.startswith(" FORM OF THE CONTACT"):
                rows, cols = [], []
                for row in lines[i + 1:]:
                    parts = row.split()
                    if len(parts) < 2 or not parts[0].isdigit():
                        break
                    # wide maps separate the symbols by blanks, narrow ones do not
                    symbols = parts[1:] if len(parts) > 2 else list(parts[1])
                    hit = [k for k, s in enumerate(symbols) if s in CONTACT_SYMBOLS]
                    if hit:
                        rows.append(int(parts[0]))
                        cols += hit
                rec["width_mm"] = 0.2 * (max(rows) - min(rows) + 1)
                rec["length_mm"] = 0.2 * (max(cols) - min(cols) + 1)
                break
        cases.append(rec)
    return cases


MODELS = {"hertz": ("hertz", "constant"), "nonhertz": ("nonhertz", "constant"),
          "nh-ellip": ("nonhertz", "ellipticity")}


def benchmark_case(shared, ds=1e-4, dtheta_deg=5.0):
    """Builds the benchmark once; returns `solve(case, model_name)` -> list of contact dicts
    (side, zone, delta_um, fn_N, length_mm, width_mm, pmax_MPa, truncated) and the parsed
    CONTACT references `{"left": [...], "right": [...], "kpec": {y_ws: rec}}`."""
    import math

    import wheelrail_jax  # noqa: F401
    from wheelrail_jax.contact import ContactModel, static_contact
    from wheelrail_jax.geometry import WheelsetGeometry
    from wheelrail_jax.materials import Material
    from wheelrail_jax.profiles import rail_profile, split_tread_flange, wheel_profile
    from wheelrail_jax.track import tangent_track

    shared = pathlib.Path(shared)
    examples = shared / "data" / "contact-examples"
    refs = {
        "left": parse_ref_out(examples / "mbench_a22_left.ref_out"),
        "right": parse_ref_out(examples / "mbench_a22_right.ref_out"),
        # cases 1-3 of the file are KPEC (right wheel)
        "kpec": {round(r["y_ws_mm"], 3): r
                 for r in parse_ref_out(examples / "mbench_a22_kpec.ref_out")[:3]},
    }
    wheel = wheel_profile(shared / "data" / "profiles" / "MBench_S1002_v3.prw")
    rail = rail_profile(shared / "data" / "profiles" / "MBench_UIC60_v3.prr")
    geometry = WheelsetGeometry.build(split_tread_flange(wheel), nominal_radius=0.46,
                                      profile_distance=1.5)
    track = tangent_track(rail)
    g, nu = 82e9, 0.28
    material = Material(2 * g * (1 + nu), nu, g)
    models = {name: ContactModel(method=m, kp_scaling=sc, material=material, ds=ds,
                                 dtheta=math.radians(dtheta_deg))
              for name, (m, sc) in MODELS.items()}

    def solve(case, name):
        ref = refs["left"][case - 1]
        sol = static_contact(models[name], geometry, track, shift=-ref["y_ws_mm"] * 1e-3,
                             yaw=-ref["yaw_rad"], vertical_load=1e4)
        res = sol.result
        active = np.asarray(res.in_contact)
        out = []
        for side_name, side in (("left", 0), ("right", 1)):
            for zone in range(active.shape[1]):
                if active[side, zone]:
                    out.append({
                        "side": side_name, "zone": geometry.zone_names[zone],
                        "delta_um": float(res.penetration[side, zone]) * 1e6,
                        "fn_N": float(res.normal_force[side, zone]),
                        "length_mm": float(res.length[side, zone]) * 1e3,
                        "width_mm": float(res.width[side, zone]) * 1e3,
                        "pmax_MPa": float(res.max_pressure[side, zone]) / 1e6,
                        "truncated": bool(np.asarray(res.truncated)[side, zone]),
                        "converged": bool(sol.converged),
                    })
        return out

    return solve, refs


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shared", default=str(pathlib.Path(__file__).resolve().parents[2] / "shared"))
    parser.add_argument("--cases", type=int, nargs="+", default=list(range(1, 22)))
    parser.add_argument("--ds", type=float, default=1e-4)
    parser.add_argument("--dtheta-deg", type=float, default=5.0)
    args = parser.parse_args(argv)
    solve, refs = benchmark_case(args.shared, args.ds, args.dtheta_deg)

    print(f"{'case':>4} {'y_ws':>5} {'side':>5} {'zone':>6} {'source':>9} {'delta um':>9} "
          f"{'N':>7} {'L mm':>6} {'W mm':>6} {'pmax':>6} {'d/ref':>6} {'L/ref':>6} {'W/ref':>6}")
    for case in args.cases:
        y_ws = refs["left"][case - 1]["y_ws_mm"]
        sources = [("left", "exact", refs["left"][case - 1]),
                   ("right", "exact", refs["right"][case - 1])]
        if round(y_ws, 3) in refs["kpec"]:
            sources.append(("right", "KPEC", refs["kpec"][round(y_ws, 3)]))
        for side, source, r in sources:
            print(f"{case:4d} {y_ws:5.1f} {side:>5} {'':>6} {source:>9} "
                  f"{r['approach_mm'] * 1e3:9.2f} {r['fn_N']:7.0f} {r['length_mm']:6.2f} "
                  f"{r['width_mm']:6.2f} {r['pmax_MPa']:6.0f}")
        for name in MODELS:
            for c in solve(case, name):
                r = refs[c["side"]][case - 1]
                print(f"{case:4d} {y_ws:5.1f} {c['side']:>5} {c['zone']:>6} {name:>9} "
                      f"{c['delta_um']:9.2f} {c['fn_N']:7.0f} {c['length_mm']:6.2f} "
                      f"{c['width_mm']:6.2f} {c['pmax_MPa']:6.0f} "
                      f"{c['delta_um'] / (r['approach_mm'] * 1e3):6.3f} "
                      f"{c['length_mm'] / r['length_mm']:6.3f} {c['width_mm'] / r['width_mm']:6.3f}"
                      + (" (truncated)" if c["truncated"] else "")
                      + ("" if c["converged"] else " (load balance not converged)"), flush=True)


if __name__ == "__main__":
    main()
