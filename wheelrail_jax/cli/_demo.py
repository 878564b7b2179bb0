"""`wheelrail demo --output DIR`: a worked tour of the library with numbers measured by the
run itself.

Writes `DIR/report.md` with PNG plots and prints its path: profiles, rigid contact
geometry and conicity, Hertzian and non-Hertzian static contact at the paper's loads
(§7.1.1), creep-force curves, a gradient against a finite difference, a wheelset
simulation (Fig. 16, 1 s) and per-contact timings (`wheelrail_jax.demo`). The report is
rewritten after every section, so an interrupted run keeps what it computed. Exit code 0
when the core sections succeeded, 1 otherwise.
"""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the demonstration and write a Markdown report with plots",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--output", required=True, help="folder for report.md and the PNG plots")
    parser.add_argument("--quick", action="store_true",
                        help="fewer points, no non-Hertzian static analysis and a 0.06 s "
                             "simulation (for tests)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from ..demo import run_demo

    return run_demo(args.output, quick=args.quick)
