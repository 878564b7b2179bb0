"""MkDocs hook: `<!-- wheelrail-help: static -->` in a page becomes the `--help` text of that
command, taken from the parser the `wheelrail` command builds (no JAX import), so that the
command-line pages cannot drift from the code."""

from __future__ import annotations

import argparse
import os
import re

_MARK = re.compile(r"<!--\s*wheelrail-help:\s*([\w -]*?)\s*-->")


def _subcommand(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # argparse keeps subparsers only here
        if isinstance(action, argparse._SubParsersAction) and name in action.choices:
            return action.choices[name]
    raise KeyError(f"no subcommand {name!r} in `{parser.prog}`")


def _help(words: list[str]) -> str:
    from wheelrail_jax.cli import build_parser

    parser = build_parser()
    for word in words:
        parser = _subcommand(parser, word)
    return parser.format_help()


def on_page_markdown(markdown, page, config, files):
    os.environ["COLUMNS"] = "96"  # argparse wraps to the terminal width

    def replace(match):
        words = match.group(1).split()
        return f"```text\n$ {' '.join(['wheelrail', *words])} --help\n{_help(words).rstrip()}\n```"

    return _MARK.sub(replace, markdown)
