"""`wheelrail calibrate`: identify model parameters from measurements (least squares).

    wheelrail calibrate static --data measured.csv --params epsilon --method nonhertz \
        --out calib/

`static`: measured static contact quantities in a CSV with columns `shift_m, yaw_rad,
vertical_load_N, side, quantity, value` (`quantity`: penetration_m, patch_length_m,
patch_width_m, area_m2, max_pressure_Pa, normal_force_N); every (shift, yaw, load) is a
static analysis pressed down by the load per wheel, with the wheel, rail and material
options of `wheelrail static`. `--params NAME[=START] ...` (epsilon, young_modulus,
friction; default start: the model's value). `simulate`: a measured time history (CSV: `time_s`,
then results.csv columns: normal forces `ws<i>_<side>_<zone>_N_N`, lateral displacements
`ws<i>_y_m`) against the scenario's simulation (`--scenario NAME` or `--config FILE`);
`--params restitution[=START] ...`. Both write `OUT/calibration.json`
(`{"params", "std_error", "loss", "iterations", "converged"}`), `OUT/fit.png` (measured
against fitted) and `OUT/loss_history.csv`.
"""

from __future__ import annotations

import argparse
import json
import math

from ._options import CREEP_LAWS, METHODS, add_wheelset_options, build_wheelset


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "calibrate", help="identify model parameters from measurements (least squares)",
        description=__doc__.split("\n\n")[2])
    sub = p.add_subparsers(dest="target", required=True)
    s = sub.add_parser("static", help="against measured static contact quantities",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument("--data", required=True, help="CSV of measured quantities")
    s.add_argument("--params", nargs="+", required=True, metavar="NAME[=START]",
                   help="parameters to calibrate: epsilon, young_modulus, friction")
    s.add_argument("--out", required=True, help="output folder")
    add_wheelset_options(s)
    s.add_argument("--method", choices=METHODS, default="nonhertz")
    s.add_argument("--ds", type=float, default=1e-4, help="strip width Delta s [m]")
    s.add_argument("--dtheta-deg", type=float, default=5.0, help="angular step [deg]")
    s.add_argument("--epsilon", type=float, default=0.55, help="KP scaling eps [-]")
    s.add_argument("--max-half-width", type=float, default=0.02,
                   help="largest patch extent on either side of the contact point [m]")
    s.add_argument("--mu", type=float, default=0.3, help="friction coefficient [-]")
    s.add_argument("--young-modulus", type=float, default=208e9, help="E [Pa]")
    s.add_argument("--poisson-ratio", type=float, default=0.3, help="nu [-]")
    s.add_argument("--shear-modulus", type=float, default=80e9, help="G [Pa]")
    s.add_argument("--tangential", choices=CREEP_LAWS, default=None,
                   help="creep force model (default: kbtnh for nonhertz, polach for hertz)")
    s.add_argument("--max-iterations", type=int, default=30)
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=run_static)

    t = sub.add_parser("simulate", help="against a measured time history of a simulation",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    source = t.add_mutually_exclusive_group(required=True)
    source.add_argument("--scenario", help="shipped scenario name (wheelrail simulate "
                                           "--list-scenarios)")
    source.add_argument("--config", help="scenario TOML file")
    t.add_argument("--data", required=True,
                   help="CSV: time_s, then results.csv columns (ws<i>_<side>_<zone>_N_N, "
                        "ws<i>_y_m)")
    t.add_argument("--params", nargs="+", required=True, metavar="NAME[=START]",
                   help="parameters to calibrate: restitution, friction, epsilon, young_modulus")
    t.add_argument("--out", required=True, help="output folder")
    t.add_argument("--method", choices=METHODS, default=None,
                   help="contact method (default: the scenario's)")
    t.add_argument("--max-iterations", type=int, default=20)
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=run_simulate)


def _starts(args, defaults) -> dict:
    start = {}
    for item in args.params:
        name, _, value = item.partition("=")
        if name not in defaults:
            raise ValueError(f"--params: unknown parameter {name!r}; use "
                             f"{', '.join(defaults)}")
        try:
            start[name] = float(value) if value else defaults[name]
        except ValueError:
            raise ValueError(f"--params: start value of {name} must be a number, got "
                             f"{value!r}") from None
        if not math.isfinite(start[name]):
            raise ValueError(f"--params: start value of {name} must be finite")
    return start


def run_static(args) -> int:
    from ..calibrate import QUANTITIES, calibrate_static, read_static_data
    from ..contact import ContactModel
    from ..materials import Material

    if args.max_iterations < 1:
        raise ValueError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    start = _starts(args, {"epsilon": args.epsilon, "young_modulus": args.young_modulus,
                           "friction": args.mu})
    data = read_static_data(args.data)
    if not 0.0 < args.dtheta_deg <= 90.0:
        raise ValueError(f"--dtheta-deg must lie in (0, 90], got {args.dtheta_deg}")
    model = ContactModel(
        method=args.method, ds=args.ds, dtheta=math.radians(args.dtheta_deg),
        epsilon=args.epsilon, friction=args.mu, max_half_width=args.max_half_width,
        tangential=args.tangential,
        material=Material(args.young_modulus, args.poisson_ratio, args.shear_modulus))
    geometry, track = build_wheelset(args)
    result, fitted = calibrate_static(model, geometry, track, data, start,
                                      max_iterations=args.max_iterations,
                                      progress=not args.no_progress)
    units = {q: q.rsplit("_", 1)[1] for q in QUANTITIES}
    result.write(args.out, measured=data.value, fitted=fitted, groups=data.quantity,
                 units=units)
    print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    return 0


def run_simulate(args) -> int:
    import numpy as np

    from ..calibrate import calibrate_simulation, read_time_series
    from ..simulate import load_scenario, with_values

    if args.max_iterations < 1:
        raise ValueError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    scenario = load_scenario(args.scenario or args.config)
    if args.method is not None:
        scenario = with_values(scenario, {"contact.method": args.method})
    c = scenario.contact
    start = _starts(args, {"restitution": c.restitution, "friction": c.friction,
                           "epsilon": c.epsilon, "young_modulus": c.young_modulus_pa})
    data = read_time_series(args.data)
    if data.time[-1] > scenario.duration_s + 1e-9:
        scenario = with_values(scenario, {"duration_s": float(data.time[-1])})
    result, fitted = calibrate_simulation(scenario, data, start,
                                          max_iterations=args.max_iterations,
                                          progress=not args.no_progress)
    names = list(data.columns)
    result.write(args.out, measured=np.concatenate([data.columns[k] for k in names]),
                 fitted=np.concatenate([fitted[k] for k in names]),
                 groups=np.concatenate([[k] * data.time.size for k in names]))
    print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    return 0
