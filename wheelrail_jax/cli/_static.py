"""`wheelrail static`: static contact analysis of a wheelset on a track (paper §7.1).

    wheelrail static --wheel s1002 --rail uic60 --rail-cant 0.025 --shift 0.002 \
        --vertical-load 10000 --method nonhertz --json

The wheelset is placed at `--shift` [m] and `--yaw` [rad] and either pressed down by
`--vertical-load` [N per wheel] (its height and roll are solved so that the vertical contact
force on each wheel equals the load) or placed at `--height` [m] (`--roll` [rad]). Rolling
at `--speed` V [m/s] with `--omega` [rad/s] about the axle (default V/r0, free rolling);
`--creepages XI ETA PHI` prescribes the creepages instead. Creep forces: `--tangential kbtnh`
(the paper's KBTNH, default for `--method nonhertz`, with the shipped table,
`$WHEELRAIL_KBTNH_TABLE` or `--kbtnh-table PATH`) or `--tangential polach` (default for
`--method hertz`). `--json` prints
`{"wheelset": {...}, "contacts": [...], "warnings": [...]}` (strict JSON: a value that is not
finite is null with a warning); `--plot FILE` draws the patches (paper Fig. 6, 10).
Implausible states are flagged in `warnings` (and on stderr): a penetration above 1 mm, a
contact point beyond the flange tip or off a profile, a truncated patch, a clipped KBTNH
input, a search that did not converge (`wheelrail_jax.diagnostics`).

Batch mode, one compilation for all cases:

    wheelrail static --input cases.jsonl --output results.jsonl --method hertz

One case per JSON line (or CSV row) with the keys `shift_m`, `yaw_rad`, `vertical_load_N`
or `height_m` (then `roll_rad`), `speed_m_per_s`, `omega_rad_per_s`, `xi`, `eta`,
`phi_per_m` (all three or none), and `id`, `case`, `name` (copied through); a key a case
does not give takes the option's value. Profiles, model and material are the options'.
Each output line holds `line`, `wheelset`, `contacts` and `warnings`, or `error`; lines are
written as they are computed (`<output>.partial` until complete, kept on Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from ._options import (CREEP_LAWS, KP_QUADRATURES, KP_SCALINGS, METHODS,
                       add_wheelset_options, build_wheelset)
from ._output import RowStream, check_output_path, dumps_strict, report_errors

SIDES = ("left", "right")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "static",
        help="static contact analysis: patch, normal and creep forces of a wheelset",
        description=__doc__.split("\n\n")[2],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    add_wheelset_options(p)
    p.add_argument("--shift", type=float, default=0.0, help="lateral wheelset shift [m] (+ left)")
    p.add_argument("--yaw", type=float, default=0.0, help="yaw angle [rad]")
    load = p.add_mutually_exclusive_group()
    load.add_argument("--vertical-load", type=float, default=None, help="load per wheel [N]")
    load.add_argument("--height", type=float, default=None, help="wheelset centre height z [m]")
    p.add_argument("--roll", type=float, default=0.0, help="roll angle with --height [rad]")
    p.add_argument("--speed", type=float, default=2.0, help="forward speed V [m/s]")
    p.add_argument("--omega", type=float, default=None,
                   help="rotation rate about the wheelset's (yawed, rolled) axle [rad/s] "
                        "(default V/r0)")
    p.add_argument("--creepages", type=float, nargs=3, metavar=("XI", "ETA", "PHI"), default=None,
                   help="prescribed creepages xi [-], eta [-], phi [1/m] at every contact")
    p.add_argument("--method", choices=METHODS, default="nonhertz")
    p.add_argument("--ds", type=float, default=1e-4, help="strip width Delta s [m]")
    p.add_argument("--dtheta-deg", type=float, default=5.0, help="angular step Delta theta [deg]")
    p.add_argument("--epsilon", type=float, default=0.55, help="KP scaling eps [-]")
    p.add_argument("--kp-scaling", choices=KP_SCALINGS, default="constant",
                   help="KP patch scaling: the paper's constant eps, or the strip-wise eps(y) "
                        "that reproduces Hertz ellipses (extension, after CONTACT's KPEC)")
    p.add_argument("--kp-quadrature", choices=KP_QUADRATURES, default="polar",
                   help="KP force quadrature: the paper's polar trapezoidal rule (eq. 49, "
                        "--dtheta-deg), or exact integrals over x on every strip (extension)")
    p.add_argument("--max-half-width", type=float, default=0.02,
                   help="largest patch extent on either side of the contact point [m]")
    p.add_argument("--mu", type=float, default=0.3, help="friction coefficient [-]")
    p.add_argument("--young-modulus", type=float, default=208e9, help="E [Pa]")
    p.add_argument("--poisson-ratio", type=float, default=0.3, help="nu [-]")
    p.add_argument("--shear-modulus", type=float, default=80e9, help="G [Pa]")
    p.add_argument("--tangential", choices=CREEP_LAWS, default=None,
                   help="creep force model (default: kbtnh for nonhertz, polach for hertz)")
    p.add_argument("--kbtnh-table", default=None,
                   help="KBTNH table file (default: $WHEELRAIL_KBTNH_TABLE or the shipped "
                        "kbtnh_extended_exact.npz, tables/ of the repository)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", default=None, metavar="FILE", help="draw the contact patches")
    p.add_argument("--input", default=None, metavar="CASES",
                   help="batch mode: cases file (.jsonl or .csv, '-' = stdin), see above")
    p.add_argument("--output", default="-", metavar="RESULTS",
                   help="batch mode: results file (JSON lines, '-' = stdout)")
    p.set_defaults(func=run)


def _check(args) -> None:
    for name in ("shift", "yaw", "roll", "speed", "omega", "ds", "epsilon", "mu",
                 "young_modulus", "poisson_ratio", "shear_modulus", "max_half_width"):
        value = getattr(args, name, None)
        if value is not None and not math.isfinite(value):
            raise ValueError(f"--{name.replace('_', '-')} must be finite, got {value}")
    if args.creepages is not None and not all(math.isfinite(c) for c in args.creepages):
        raise ValueError(f"--creepages must be finite, got {args.creepages}")
    if args.vertical_load is None and args.height is None:
        raise ValueError("give --vertical-load (N per wheel) or --height (m)")
    if args.height is not None and not (0.2 <= args.height <= 1.0):
        raise ValueError(f"--height is the wheelset centre height in metres, got {args.height}")
    if args.speed <= 0 or not math.isfinite(args.speed):
        raise ValueError(f"--speed must be positive [m/s], got {args.speed}")
    if not 0.0 < args.dtheta_deg <= 90.0:
        raise ValueError(f"--dtheta-deg must lie in (0, 90], got {args.dtheta_deg}")
    if args.vertical_load is not None and not (0.0 < args.vertical_load <= 5e5):
        raise ValueError(f"--vertical-load must lie in (0, 500 kN] [N per wheel], got {args.vertical_load}")
    if not (math.isfinite(args.shift) and abs(args.shift) < 0.05):
        raise ValueError(f"--shift is a lateral position in metres (|shift| < 0.05), got {args.shift}")
    if not (math.isfinite(args.yaw) and abs(args.yaw) <= 0.05):
        raise ValueError(f"--yaw is a small angle in radians (|yaw| <= 0.05), got {args.yaw}")


def build_case(args):
    """Profiles, geometry, track and model from the parsed arguments."""
    from ..contact import ContactModel
    from ..materials import Material

    material = Material(args.young_modulus, args.poisson_ratio, args.shear_modulus)
    tangential = args.tangential or ("kbtnh" if args.method == "nonhertz" else "polach")
    if args.kbtnh_table is not None and tangential != "kbtnh":
        raise ValueError("--kbtnh-table needs --tangential kbtnh")
    table = None
    if tangential == "kbtnh":
        from ..contact import default_kbtnh_table

        table = default_kbtnh_table(args.kbtnh_table)
    model = ContactModel(
        method=args.method, material=material, friction=args.mu, epsilon=args.epsilon,
        ds=args.ds, dtheta=math.radians(args.dtheta_deg), max_half_width=args.max_half_width,
        kp_scaling=args.kp_scaling, kp_quadrature=args.kp_quadrature, tangential=tangential,
        kbtnh_table=table,
    )
    geometry, track = build_wheelset(args)
    return geometry, track, model


def contact_records(solution, geometry, method: str, flags=None) -> list[dict]:
    """One JSON-ready record per active contact of a `StaticSolution` (unbatched); with
    `flags` (`diagnostics.contact_flags`) each record gets its `warnings`."""
    from ..diagnostics import flag_messages

    res = solution.result
    c = res.contacts
    out = []
    active = np.asarray(res.in_contact)
    for side in range(2):
        for zone in range(active.shape[1]):
            if not active[side, zone]:
                continue

            def f(v, side=side, zone=zone):
                return float(np.asarray(v)[side, zone])

            patch = {"length_m": f(res.length), "width_m": f(res.width), "area_m2": f(res.area),
                     "a_m": f(res.a), "b_m": f(res.b)}
            if method == "nonhertz":
                p = res.patch
                inside = np.asarray(p.inside)[side, zone]
                patch.update({
                    "y0_m": f(res.y0), "g": f(res.g), "psi": f(res.psi),
                    "y_lower_m": f(p.y_lower), "y_upper_m": f(p.y_upper),
                    "truncated": bool(np.asarray(res.truncated)[side, zone]),
                    "strips": {
                        "ds_m": p.ds,
                        "y_m": np.asarray(p.y)[side, zone][inside].tolist(),
                        "x_lead_m": np.asarray(p.x_lead)[side, zone][inside].tolist(),
                    },
                })
            out.append({
                "side": SIDES[side],
                "zone": geometry.zone_names[zone],
                "position_m": np.asarray(c.q_point)[side, zone].tolist(),
                "wheel_y_m": f(c.wheel_y),
                "rail_y_m": f(c.rail_y),
                "contact_angle_rad": f(c.contact_angle),
                "rolling_radius_m": f(c.rolling_radius),
                "penetration_m": f(res.penetration),
                "normal_force_N": f(res.normal_force),
                "patch": patch,
                "max_pressure_Pa": f(res.max_pressure),
                "xi": f(res.xi), "eta": f(res.eta), "phi_per_m": f(res.phi),
                "fx_N": f(res.fx), "fy_N": f(res.fy), "mz_Nm": f(res.mz),
                "kbtnh_clipped": bool(np.asarray(res.kbtnh_clipped)[side, zone]),
                "converged": bool(np.asarray(c.converged)[side, zone]),
                "warnings": ([] if flags is None else
                             flag_messages(flags, (side, zone), c, geometry)),
            })
    return out


def plot_patches(path, solution, geometry, method: str) -> None:
    """Patches of the active contacts: undeformed distance with eps delta (Fig. 6a) and
    the patch outline on its strips (Fig. 6b, 10); Hertz ellipses for `hertz`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = solution.result
    active = np.argwhere(np.asarray(res.in_contact))
    if active.size == 0:
        raise ValueError("no contact: nothing to plot")
    fig, axes = plt.subplots(2, len(active), figsize=(4.5 * len(active), 7), squeeze=False)
    for col, (side, zone) in enumerate(active):
        title = f"{SIDES[side]} {geometry.zone_names[zone]}"
        top, bottom = axes[0, col], axes[1, col]
        if method == "nonhertz":
            p = res.patch
            y = np.asarray(p.y)[side, zone] * 1e3
            g = np.asarray(p.g_und)[side, zone] * 1e6
            level = np.asarray(p.epsilon)[side, zone] * np.asarray(p.delta)[side, zone] * 1e6
            eps_delta = float(level[len(level) // 2]) * 1e-6
            inside = np.asarray(p.inside)[side, zone]
            lo, hi = float(np.asarray(p.y_lower)[side, zone]), float(np.asarray(p.y_upper)[side, zone])
            span = (hi - lo) * 1e3
            sel = (y > lo * 1e3 - 0.3 * span) & (y < hi * 1e3 + 0.3 * span)
            top.plot(y[sel], g[sel], ".-", ms=2, label="g_und")
            top.plot(y[sel], level[sel], color="k", lw=0.8, ls="--", label="eps delta")
            edges = np.array([lo, hi]) * 1e3
            top.plot(edges, np.interp(edges, y, level), "o", mfc="none", color="r",
                     label="limiting points")
            top.set_ylim(-0.05 * eps_delta * 1e6, 2.5 * eps_delta * 1e6)
            top.set_ylabel("undeformed distance [um]")
            xl = np.asarray(p.x_lead)[side, zone] * 1e3
            yy = np.concatenate([[lo * 1e3], y[inside], [hi * 1e3]])
            xx = np.concatenate([[0.0], xl[inside], [0.0]])
            bottom.fill_between(yy, -xx, xx, alpha=0.3, step=None)
            bottom.vlines(y[inside], -xl[inside], xl[inside], lw=0.3)
        else:
            a, b = float(np.asarray(res.a)[side, zone]), float(np.asarray(res.b)[side, zone])
            t = np.linspace(0, 2 * np.pi, 200)
            bottom.fill(b * 1e3 * np.cos(t), a * 1e3 * np.sin(t), alpha=0.3)
            top.axis("off")
        top.set_title(title)
        bottom.set_xlabel("y_c [mm]")
        bottom.set_ylabel("x_c [mm]")
        bottom.set_aspect("equal")
        bottom.xaxis.set_major_locator(plt.MaxNLocator(3))  # narrow flange patches
        n = float(np.asarray(res.normal_force)[side, zone])
        pm = float(np.asarray(res.max_pressure)[side, zone]) / 1e6
        bottom.set_title(f"N = {n:.0f} N, p_max = {pm:.0f} MPa", fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def prefetch_solve(args) -> None:
    """With `--vertical-load`, start loading the stored program of the last run with the
    same options (`wheelrail_jax.compilation`, stored programs) while the case is built:
    deserialising the loaded non-Hertzian solve takes about 2 s, as long as building it."""
    if args.vertical_load is None:
        return
    from .._stored import prefetch

    options = {k: v for k, v in sorted(vars(args).items()) if k != "func"}
    prefetch("wheelrail_jax.contact.solve_vertical_load", json.dumps(options, default=str))


def solve_case(args, geometry, track, model):
    """`static_contact` for the parsed (or batch-row) arguments; compiled once per mode."""
    from ..contact import static_contact

    return static_contact(
        model, geometry, track, shift=args.shift, yaw=args.yaw,
        vertical_load=args.vertical_load, height=args.height,
        roll=args.roll if args.height is not None else None,
        speed=args.speed, axle_spin=args.omega, creepage_override=args.creepages,
    )


def case_document(solution, geometry, track, model, method: str) -> dict:
    """`{"wheelset", "contacts", "warnings"}` of one solved case (JSON-ready; may hold
    non-finite numbers, which `dumps_strict` turns into null with a warning)."""
    from ..diagnostics import contact_flags, flag_messages

    res = solution.result
    flags = contact_flags(geometry, track, res.contacts, res)
    records = contact_records(solution, geometry, method, flags)
    wheelset = {
        "z_m": float(np.asarray(solution.state.z)),
        "roll_rad": float(np.asarray(solution.state.roll)),
        "vertical_force_N": np.asarray(solution.vertical_force).tolist(),
        "converged": bool(np.asarray(solution.converged)),
        "method": method,
        "tangential": model.tangential,
    }
    if method == "nonhertz":
        wheelset["kp_scaling"] = model.kp_scaling
        wheelset["kp_quadrature"] = model.kp_quadrature
    if model.tangential == "kbtnh":
        meta = model.kbtnh_table.info
        wheelset["kbtnh_table"] = {k: meta.get(k) for k in ("grid", "solver", "settings",
                                                              "created_utc")}
    warnings = []
    if not wheelset["converged"]:
        warnings.append("the load equilibrium (height, roll) did not converge")
    active = np.asarray(res.in_contact)
    for side in range(2):
        for zone in range(active.shape[1]):
            for message in flag_messages(flags, (side, zone), res.contacts, geometry):
                warnings.append(f"{SIDES[side]} {geometry.zone_names[zone]}: {message}")
    return {"wheelset": wheelset, "contacts": records, "warnings": warnings}


def run(args) -> int:
    check_output_path(args.plot, "--plot")
    if args.input is not None:
        return run_batch(args)
    if args.output != "-":
        raise ValueError("--output is for batch mode (--input); use --json for one case")
    _check(args)
    prefetch_solve(args)
    geometry, track, model = build_case(args)
    solution = solve_case(args, geometry, track, model)
    document = case_document(solution, geometry, track, model, args.method)
    wheelset, records = document["wheelset"], document["contacts"]
    if args.plot:
        plot_patches(args.plot, solution, geometry, args.method)
    if args.json:
        print(dumps_strict(document, indent=1))
    else:
        print(f"wheelset z = {wheelset['z_m']:.6f} m, roll = {wheelset['roll_rad']:.3e} rad, "
              f"Fz = {wheelset['vertical_force_N']} N, converged = {wheelset['converged']}")
        for r in records:
            print(f"{r['side']:5s} {r['zone']:6s} y_w={r['wheel_y_m'] * 1e3:8.3f} mm "
                  f"angle={r['contact_angle_rad']:+.4f} delta={r['penetration_m'] * 1e6:7.3f} um "
                  f"N={r['normal_force_N']:9.1f} N L={r['patch']['length_m'] * 1e3:6.2f} mm "
                  f"W={r['patch']['width_m'] * 1e3:6.2f} mm p={r['max_pressure_Pa'] / 1e6:7.1f} MPa "
                  f"Fx={r['fx_N']:8.1f} Fy={r['fy_N']:8.1f} N")
    for message in document["warnings"]:
        print(f"wheelrail static: warning: {message}", file=sys.stderr)
    return 0 if wheelset["converged"] else 1


# Batch keys -> option attributes.
BATCH_KEYS = {
    "shift_m": "shift", "yaw_rad": "yaw", "vertical_load_N": "vertical_load",
    "height_m": "height", "roll_rad": "roll", "speed_m_per_s": "speed",
    "omega_rad_per_s": "omega",
}
_CREEPAGE_KEYS = ("xi", "eta", "phi_per_m")
_PASSTHROUGH = ("id", "case", "name")


def case_arguments(args, record) -> argparse.Namespace | str:
    """The options with one batch case's values, checked; or an error naming the key."""
    from ._creep import _to_float, _unknown_key_message

    allowed = frozenset(BATCH_KEYS) | frozenset(_CREEPAGE_KEYS) | frozenset(_PASSTHROUGH)
    for key in record:
        message = _unknown_key_message(key, allowed)
        if message:
            return f"key {message}"
    values = vars(args).copy()
    for key, attribute in BATCH_KEYS.items():
        if key in record:
            value = _to_float(record[key])
            if value is None or not math.isfinite(value):
                return f"key '{key}': not a finite number ({str(record[key])[:60]!r})"
            values[attribute] = value
    if "vertical_load_N" in record and "height_m" not in record:
        values["height"] = None
    if "height_m" in record and "vertical_load_N" not in record:
        values["vertical_load"] = None
    if "vertical_load_N" in record and "height_m" in record:
        return "give one of the keys 'vertical_load_N' and 'height_m'"
    given = [k for k in _CREEPAGE_KEYS if k in record]
    if given:
        if len(given) != 3:
            missing = [k for k in _CREEPAGE_KEYS if k not in record]
            return f"key '{missing[0]}': missing (give xi, eta, phi_per_m together)"
        creepages = [_to_float(record[k]) for k in _CREEPAGE_KEYS]
        for key, value in zip(_CREEPAGE_KEYS, creepages):
            if value is None or not math.isfinite(value):
                return f"key '{key}': not a finite number ({str(record[key])[:60]!r})"
        values["creepages"] = creepages
    case = argparse.Namespace(**values)
    try:
        _check(case)
    except ValueError as err:
        return str(err).replace("--vertical-load", "vertical_load_N").replace(
            "--height", "height_m").replace("--shift", "shift_m").replace(
            "--yaw", "yaw_rad").replace("--speed", "speed_m_per_s")
    return case


def run_batch(args) -> int:
    """`--input` mode: every case with one model, geometry and track (compiled once)."""
    from ._creep import _format_of, _read_csv, _read_jsonl, check_paths

    if args.json:
        raise ValueError("--json is for one case; batch results are JSON lines (--output)")
    if args.plot:
        raise ValueError("--plot is for one case, not for --input")
    if _format_of(args.output, None) != "jsonl":
        raise ValueError(f"--output {args.output}: batch results are JSON lines (.jsonl)")
    check_paths(args.input, args.output)
    in_format = _format_of(args.input, None)
    allowed = frozenset(BATCH_KEYS) | frozenset(_CREEPAGE_KEYS) | frozenset(_PASSTHROUGH)
    records = _read_csv(args.input, allowed) if in_format == "csv" else _read_jsonl(args.input)
    geometry, track, model = build_case(args)
    errors, failed = [], 0
    with RowStream(args.output, "jsonl", command="static") as out:
        for line, record in records:
            row = {"line": line}
            if isinstance(record, dict):
                row.update({k: record[k] for k in _PASSTHROUGH if k in record})
                case = case_arguments(args, record)
            else:
                case = record
            if isinstance(case, str):
                row["error"] = f"line {line}: {case}"
                errors.append(row["error"])
            else:
                try:
                    solution = solve_case(case, geometry, track, model)
                except ValueError as err:
                    row["error"] = f"line {line}: {err}"
                    errors.append(row["error"])
                else:
                    document = case_document(solution, geometry, track, model, args.method)
                    clean = dumps_strict(document)  # non-finite values -> null + warning
                    row.update(json.loads(clean))
                    failed += not row["wheelset"]["converged"]
            out.write([row])
    report_errors("static", errors)
    return 1 if errors or failed else 0
