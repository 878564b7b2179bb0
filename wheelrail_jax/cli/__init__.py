"""The `wheelrail` command: one subcommand per module in this package.

Each subcommand module defines `register(subparsers)`, which adds its parser and sets
`func` to a callable taking the parsed arguments and returning an exit code. Building the
parser imports no JAX (`wheelrail --help` stays fast); subcommand modules import the
library inside their `run`.

Shared behaviour (`main`): every parser takes negative numbers in any notation
(`_output.FloatFriendlyParser`); every subcommand takes `--no-cache`, and unless it (or
`WHEELRAIL_NO_COMPILATION_CACHE=1`) is given the JAX persistent compilation cache is
switched on (`wheelrail_jax.compilation`); a float option that is not finite is refused
before any work; `ValueError`/`OSError` give one error line
and exit status 2; Ctrl-C gives a one-line message and exit status 130 (SIGTERM: 143).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys

from ._output import FloatFriendlyParser

# Subcommand modules, imported lazily so that `wheelrail --help` stays fast.
_SUBCOMMANDS = ("geometry", "creep", "static", "simulate", "tables", "demo", "calibrate",
                "sweep")


def build_parser() -> FloatFriendlyParser:
    parser = FloatFriendlyParser(
        prog="wheelrail",
        description="Differentiable wheel-rail contact mechanics (SI units throughout). "
        "JAX compilations are cached in the user's cache folder (off: --no-cache or "
        "WHEELRAIL_NO_COMPILATION_CACHE=1).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in _SUBCOMMANDS:
        try:
            module = importlib.import_module(f"wheelrail_jax.cli._{name}")
        except ModuleNotFoundError as err:
            if err.name == f"wheelrail_jax.cli._{name}":
                continue
            raise
        module.register(sub)
    for command in sub.choices.values():
        _add_no_cache(command)
    return parser


def _add_no_cache(parser) -> None:
    """`--no-cache` on every leaf command (`tables generate`, not `tables`)."""
    nested = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not nested:
        parser.add_argument("--no-cache", action="store_true",
                            help="do not use the persistent JAX compilation cache")
    for action in nested:
        for child in action.choices.values():
            _add_no_cache(child)


def check_finite_options(args) -> None:
    """Every float option (or list of floats) must be finite: `nan` or `inf` from a script
    is refused with the option's name before any work."""
    for name, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"--{name.replace('_', '-')} must be finite, got {value}")


def _enable_cache(args) -> None:
    from ..compilation import cache_disabled_by_environment, enable_compilation_cache

    if not getattr(args, "no_cache", False) and not cache_disabled_by_environment():
        try:
            enable_compilation_cache()
        except OSError as err:  # an unwritable cache folder must not stop the command
            print(f"wheelrail: warning: compilation cache off ({err})", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    name = f"wheelrail {args.command}"
    try:
        check_finite_options(args)
        _enable_cache(args)
        return int(args.func(args) or 0)
    except KeyboardInterrupt as err:
        print(f"{name}: interrupted", file=sys.stderr)
        return getattr(err, "exit_status", 130)
    except (ValueError, OSError) as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
