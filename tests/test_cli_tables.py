"""`wheelrail tables generate`: settings checked before any work, Ctrl-C keeps the finished
shapes and the same command resumes from them."""

import json

import numpy as np
import pytest

import wheelrail_jax.tables as tables
from wheelrail_jax.cli import main

GRID = {"g": [0.5, 1.0], "psi": [-0.2, 0.2], "v": [0.0, 0.5, 2.0],
        "alpha": [0.0, 0.7], "chi": [0.0, 0.5]}
SETTINGS = json.dumps({"n_strips": 8, "n_x": 8})


@pytest.mark.parametrize("solver, settings, message", [
    ("fastsim", '{"n_strip": 8}', "'n_strip' is not a setting of the fastsim solver"),
    ("exact", '{"mx": 24, "speed": 3}', "'speed' is not a setting of the exact solver"),
    ("exact", '{"mx": "24"}', "'mx' must be a finite number"),
    ("exact", '{"mx": 24.5}', "'mx' must be a whole number"),
    ("exact", '{"tol": -1}', "'tol' must lie in"),
    ("fastsim", '[8]', "must be a JSON object"),
])
def test_bad_settings_refused_before_work(tmp_path, capsys, solver, settings, message):
    out = tmp_path / "t.npz"
    assert main(["tables", "generate", "--solver", solver, "--output", str(out),
                 "--settings", settings, "--no-progress", "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no empty .chunks folder


def test_output_folder_checked_first(tmp_path, capsys):
    assert main(["tables", "generate", "--output", str(tmp_path / "no" / "t.npz"),
                 "--no-progress", "--no-cache"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_ctrl_c_keeps_chunks_and_the_rerun_resumes(tmp_path, monkeypatch, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps(GRID))
    out = tmp_path / "t.npz"
    command = ["tables", "generate", "--solver", "fastsim", "--grid", str(grid), "--output",
               str(out), "--settings", SETTINGS, "--no-progress", "--no-cache"]
    real = tables.shape_solver
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(args[1:3])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(tables, "shape_solver", interrupted)
    assert main(command) == 130
    err = capsys.readouterr().err
    assert "2 shapes solved in this run, 2 kept in" in err and "resume" in err
    assert not out.exists()
    chunks = [f for f in (tmp_path / "t.npz.chunks").glob("*.npz")]
    assert len(chunks) == 2

    monkeypatch.setattr(tables, "shape_solver", real)
    assert main(command) == 0
    assert "2 shapes solved in this run" in capsys.readouterr().out
    resumed = tables.load_table(out)
    fresh = tables.generate_table(GRID, "fastsim", settings={"n_strips": 8, "n_x": 8},
                                  progress=False)
    np.testing.assert_array_equal(np.asarray(resumed.values), np.asarray(fresh.values))
