"""`wheelrail simulate`: run a vehicle simulation (paper §7.2) from a scenario.

    wheelrail simulate --scenario bogie_tangent --method nonhertz --out run/ --plot
    wheelrail simulate --print-scenario vehicle_curve > my.toml
    wheelrail simulate --config my.toml --duration 2 --out run2/

A scenario is a shipped one (`--list-scenarios`) or a TOML file (`--config`; start from
`--print-scenario NAME`). The options below replace the scenario's values; every value is
checked before any work (a bad key or value gives one error line naming it, exit status 2).
Writes DIR/results.csv (one row per output time, appended during the run) and
DIR/summary.json; with --plot PNG plots of the paper's Fig. 16-21 types. Exit status 0 when
the run completed, 130 when interrupted (Ctrl-C; what was computed is kept), 1 when the
solver failed (the summary says where and why).
"""

from __future__ import annotations

import argparse
import re
import sys

from ._options import KP_QUADRATURES, METHODS

# Option -> scenario key (`wheelrail_jax.simulate.with_values`).
_OVERRIDES = {
    "method": "contact.method",
    "restitution": "contact.restitution",
    "duration": "duration_s",
    "speed": "speed_m_s",
    "ds": "contact.ds_m",
    "dtheta_deg": "contact.dtheta_deg",
    "kp_quadrature": "contact.kp_quadrature",
    "solver": "solver.name",
    "rtol": "solver.rtol",
    "atol": "solver.atol",
    "max_step": "solver.max_step_s",
    "output_rate": "solver.output_rate_hz",
}
_EXIT_STATUS = {"completed": 0, "interrupted": 130, "failed": 1}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate a wheelset, bogie or vehicle on tangent track or in a curve",
        description=__doc__.split("\n\n", 2)[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--scenario", metavar="NAME",
                        help="a shipped scenario (see --list-scenarios)")
    source.add_argument("--config", metavar="FILE", help="a TOML scenario file")
    source.add_argument("--print-scenario", metavar="NAME",
                        help="print a shipped scenario as a TOML template and exit")
    source.add_argument("--list-scenarios", action="store_true",
                        help="list the shipped scenarios and exit")
    p.add_argument("--method", choices=METHODS, help="contact method")
    p.add_argument("--restitution", type=float, metavar="E",
                   help="coefficient of restitution e, in (0, 1]")
    p.add_argument("--duration", type=float, metavar="T", help="simulated time [s]")
    p.add_argument("--speed", type=float, metavar="V", help="forward speed [m/s]")
    p.add_argument("--ds", type=float, metavar="M", help="strip width Delta s [m] (nonhertz)")
    p.add_argument("--dtheta-deg", type=float, metavar="D",
                   help="angular step Delta theta [deg] (nonhertz)")
    p.add_argument("--kp-quadrature", choices=KP_QUADRATURES,
                   help="KP force quadrature: the paper's polar rule (eq. 49) or exact "
                        "integrals over x on every strip (nonhertz)")
    p.add_argument("--solver", metavar="NAME",
                   help="tsit5, dopri5 (explicit) or kvaerno5 (implicit)")
    p.add_argument("--rtol", type=float, metavar="R", help="relative tolerance")
    p.add_argument("--atol", type=float, metavar="A", help="absolute tolerance")
    p.add_argument("--max-step", type=float, metavar="H", help="largest step [s] (0: no limit)")
    p.add_argument("--output-rate", type=float, metavar="HZ",
                   help="output rows per simulated second [Hz]")
    p.add_argument("--plot", action="store_true",
                   help="write PNG plots (Fig. 16-21 types) into DIR")
    p.add_argument("--out", metavar="DIR", help="output folder (created if missing)")
    p.set_defaults(func=run)


def _with_overrides(scenario, args):
    from ..simulate import with_values

    values = {key: getattr(args, option) for option, key in _OVERRIDES.items()
              if getattr(args, option) is not None}
    try:
        return with_values(scenario, values)
    except ValueError as err:
        message = str(err)
        flags = {key: "--" + option.replace("_", "-") for option, key in _OVERRIDES.items()
                 if key in values}
        for key, flag in flags.items():  # a check on two values names both options
            message = re.sub(rf"(?<![\w.]){re.escape(key)}(?![\w.])",
                             f"{flag} ({key})", message)
        if message == str(err):
            raise
        raise ValueError(message) from None


def _summary_line(name: str, scenario, summary: dict, rows: int, out) -> str:
    def number(key, unit, fmt="{:.3g}"):
        value = summary.get(key)
        return fmt.format(value) + unit if isinstance(value, (int, float)) else "?"

    status = summary.get("status", "unknown")
    line = (f"{name} ({scenario.model.value}, {scenario.contact.method}): {status}; "
            f"{number('simulated_s', ' s', '{:.4g}')} simulated in {number('wall_s', ' s')} "
            f"wall (compile {number('compile_s', ' s')}, real-time factor "
            f"{number('real_time_factor', '')}), {summary.get('rows', rows)} rows in "
            f"{out / 'results.csv'}")
    if status != "completed":
        line += f"; stopped at t = {number('stopped_at_s', ' s', '{:.4g}')}: " \
                f"{summary.get('reason', 'no reason given')}"
    return line


def run(args) -> int:
    from ..simulate import (check_output_dir, load_scenario, plot_results, scenario_names,
                            scenario_template)

    if args.list_scenarios:
        for name in scenario_names():
            print(f"{name}: {load_scenario(name).description}")
        return 0
    if args.print_scenario is not None:
        sys.stdout.write(scenario_template(args.print_scenario))
        return 0
    if args.out is None:
        raise ValueError("--out DIR is required to run a simulation")
    scenario = _with_overrides(load_scenario(args.scenario or args.config), args)
    out = check_output_dir(args.out)
    if args.plot:
        try:
            import matplotlib  # noqa: F401  (fail before the run, not after it)
        except ImportError as err:
            raise ValueError(f"--plot needs matplotlib ({err})") from None

    from ..simulate import simulate  # the integration (imports JAX and diffrax)

    result = simulate(scenario, out_dir=out, progress=True)
    summary = dict(result.summary)
    print(_summary_line(scenario.name, scenario, summary, result.time.size, out))
    for warning in summary.get("warnings") or []:
        print(f"wheelrail simulate: warning: {warning}", file=sys.stderr)
    if args.plot and result.time.size:
        for path in plot_results(result.columns, summary, out):
            print(f"plot: {path}")
    return _EXIT_STATUS.get(str(summary.get("status", result.status)), 1)
