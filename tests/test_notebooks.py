"""Every notebook in notebooks/ (jupytext percent scripts) converts to a notebook without
outputs and runs end to end in fast mode (`WHEELRAIL_FAST=1`), so that none can rot."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.py"))


def test_notebooks_exist():
    names = [p.name[:2] for p in NOTEBOOKS]
    assert names == ["01", "02", "03", "04", "05", "06"], names
    assert not list((ROOT / "notebooks").glob("*.ipynb")), "commit the percent scripts only"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_converts_to_a_notebook(path):
    jupytext = pytest.importorskip("jupytext")
    nbformat = pytest.importorskip("nbformat")
    notebook = jupytext.read(path)
    nbformat.validate(notebook)
    kinds = [cell.cell_type for cell in notebook.cells]
    assert kinds.count("code") >= 3 and kinds[0] == "markdown", kinds


# Notebooks 04-06 compile simulations and the non-Hertzian static Jacobian (minutes each
# even in fast mode): they run in the slow suite (`pytest -m slow`).
HEAVY = ("04", "05", "06")


@pytest.mark.parametrize("path", [
    pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if p.name[:2] in HEAVY else [])
    for p in NOTEBOOKS])
def test_runs_in_fast_mode(path, tmp_path):
    env = {**os.environ, "WHEELRAIL_FAST": "1", "WHEELRAIL_NOTEBOOK_OUT": str(tmp_path),
           "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(path)], cwd=path.parent, env=env,
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, (
        f"{path.name} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    assert list(tmp_path.glob("*.png")), f"{path.name} wrote no figure"
