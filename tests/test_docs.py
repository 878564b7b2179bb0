"""The user guide builds with `mkdocs build --strict`, documents every public name of
`wheelrail_jax.__all__` (an API entry generated from its docstring) and every `wheelrail`
subcommand (its `--help` text on a command-line page)."""

from __future__ import annotations

import html
import pathlib
import re
import subprocess
import sys

import pytest

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")
pytest.importorskip("mkdocstrings_handlers.python")

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
         str(ROOT / "mkdocs.yml"), "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return {path.relative_to(out).as_posix(): html.unescape(path.read_text(encoding="utf-8"))
            for path in out.rglob("*.html")}


def test_every_public_name_has_an_api_entry(site):
    import wheelrail_jax as wr

    anchors = set()
    for page, text in site.items():
        if page.startswith("api/"):
            anchors.update(re.findall(r'id="(wheelrail_jax(?:\.[\w]+)*)"', text))
    missing = []
    for name in wr.__all__:
        if name.startswith("__"):
            continue
        if not any(a == f"wheelrail_jax.{name}" or a.endswith(f".{name}") for a in anchors):
            missing.append(name)
    assert not missing, f"public names without an API entry in the docs: {missing}"


def _subcommands(parser, prefix=()):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from _subcommands(sub, (*prefix, name))


def test_every_cli_command_has_its_help_on_a_page(site):
    from wheelrail_jax.cli import build_parser

    commands = list(_subcommands(build_parser()))
    assert {"geometry", "static", "creep", "tables", "demo"} <= {c[0] for c in commands}
    cli_pages = "\n".join(text for page, text in site.items() if page.startswith("cli/"))
    missing = [" ".join(c) for c in commands
               if f"usage: wheelrail {' '.join(c)}" not in cli_pages]
    assert not missing, f"commands without a page in docs/cli: {missing}"
