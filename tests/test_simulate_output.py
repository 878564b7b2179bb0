"""Simulation output (`wheelrail_jax.simulate`): streamed results.csv that survives a killed
process, strict summary.json, non-finite values flagged, and the Fig. 16-21 type plots."""

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from wheelrail_jax.simulate import (
    NonFiniteResultError,
    ResultsWriter,
    plot_results,
    read_results,
)


def strict_load(path):
    """json.load that refuses NaN and Infinity (RFC 8259)."""
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    return json.loads(pathlib.Path(path).read_text(), parse_constant=refuse)


def block(t, **cols):
    return {"time_s": np.asarray(t, float), **{k: np.asarray(v, float) for k, v in cols.items()}}


def test_rows_and_summary_round_trip(tmp_path):
    out = tmp_path / "new" / "run"  # created with its parents
    w = ResultsWriter(out, ["time_s", "ws1_y_m", "ws1_left_tread_N_N"])
    assert strict_load(out / "summary.json")["status"] == "running"
    y = np.array([2e-3, 1.234567890123e-3, -7.5e-9])
    w.append(block([0.0, 0.005, 0.01], ws1_y_m=y, ws1_left_tread_N_N=[0.0, 5440.1, 5439.9]))
    assert strict_load(out / "summary.json")["rows"] == 3
    w.append(block([0.015], ws1_y_m=[1e-3], ws1_left_tread_N_N=[5440.0]))
    doc = w.finish({"status": "completed", "wall_s": 1.5, "steps": np.int64(12),
                    "scenario": {"speed_m_s": np.float64(10.0)}, "method": "hertz"})
    assert doc["rows"] == 4
    columns, summary = read_results(out)
    assert list(columns) == ["time_s", "ws1_y_m", "ws1_left_tread_N_N"]
    np.testing.assert_allclose(columns["time_s"], [0, 0.005, 0.01, 0.015], rtol=0, atol=1e-15)
    np.testing.assert_allclose(columns["ws1_y_m"][:3], y, rtol=1e-11)
    assert summary == strict_load(out / "summary.json")
    assert summary["steps"] == 12 and summary["scenario"]["speed_m_s"] == 10.0
    assert "warnings" not in summary


def test_summary_is_strict_json(tmp_path):
    w = ResultsWriter(tmp_path, ["time_s"])
    doc = w.finish({"status": "completed", "wall_s": float("nan"),
                    "nested": {"rtf": np.float32(np.inf)}, "list": [1.0, -np.inf]})
    loaded = strict_load(tmp_path / "summary.json")
    assert loaded == doc
    assert loaded["wall_s"] is None and loaded["nested"]["rtf"] is None
    assert loaded["list"] == [1.0, None]
    assert len(loaded["warnings"]) == 3
    assert any("summary.wall_s" in w for w in loaded["warnings"])
    assert not list(tmp_path.glob("*.tmp"))  # the temporary file was renamed


def test_non_finite_values_are_flagged_and_not_written(tmp_path):
    w = ResultsWriter(tmp_path, ["time_s", "ws1_y_m"])
    w.append(block([0.0, 0.005], ws1_y_m=[1.0, 2.0]))
    with pytest.raises(NonFiniteResultError, match=r"'ws1_y_m' at t = 0\.015 s; 3 finite "
                                                   r"rows kept") as info:
        w.append(block([0.01, 0.015, 0.02], ws1_y_m=[3.0, np.nan, 4.0]))
    assert (info.value.column, info.value.time_s) == ("ws1_y_m", 0.015)
    doc = w.finish({"status": "completed"})  # a completed run cannot hide the NaN
    assert doc["status"] == "failed" and "non-finite" in doc["reason"]
    assert doc["stopped_at_s"] == 0.01
    columns, _ = read_results(tmp_path)
    np.testing.assert_array_equal(columns["ws1_y_m"], [1.0, 2.0, 3.0])
    assert "nan" not in (tmp_path / "results.csv").read_text().lower()


def test_block_checks(tmp_path):
    w = ResultsWriter(tmp_path, ["time_s", "a"])
    with pytest.raises(ValueError, match="block lacks column 'a'"):
        w.append({"time_s": np.zeros(1)})
    with pytest.raises(ValueError, match="unknown column 'b'"):
        w.append(block([0.0], a=[1.0], b=[2.0]))
    with pytest.raises(ValueError, match="column 'a' has 2 values"):
        w.append(block([0.0], a=[1.0, 2.0]))
    w.append(block([0.0, 0.1], a=[1.0, 2.0]))
    with pytest.raises(ValueError, match="time_s must increase"):
        w.append(block([0.1], a=[3.0]))  # a chunk boundary written twice
    with pytest.raises(ValueError, match="summary.status"):
        w.finish({"status": "done"})
    with pytest.raises(ValueError, match="duplicate column 'x'"):
        ResultsWriter(tmp_path / "d", ["time_s", "x", "x"])


def test_unwritable_folder_is_refused_before_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        ResultsWriter(blocker, ["time_s"])
    with pytest.raises(ValueError, match="cannot be created"):
        ResultsWriter(blocker / "sub", ["time_s"])
    (tmp_path / "ok" / "summary.json").mkdir(parents=True)
    with pytest.raises(ValueError, match="summary.json is a folder"):
        ResultsWriter(tmp_path / "ok", ["time_s"])


def test_interrupt_inside_the_writer_marks_the_run(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with ResultsWriter(tmp_path, ["time_s"]) as w:
            w.append(block([0.0, 0.005]))
            raise KeyboardInterrupt
    summary = strict_load(tmp_path / "summary.json")
    assert summary["status"] == "interrupted" and summary["stopped_at_s"] == 0.005
    assert summary["rows"] == 2


def test_rows_survive_a_killed_process(tmp_path):
    """SIGKILL right after two blocks: the rows are on disk and the summary says `running`,
    which marks the run as unfinished."""
    script = textwrap.dedent(f"""
        import os, signal
        import numpy as np
        from wheelrail_jax.simulate import ResultsWriter
        w = ResultsWriter({str(tmp_path)!r}, ["time_s", "x"])
        w.append({{"time_s": np.array([0.0, 0.005]), "x": np.array([1.0, 2.0])}})
        w.append({{"time_s": np.array([0.01]), "x": np.array([3.0])}})
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert proc.returncode == -9, proc.stderr.decode()
    columns, summary = read_results(tmp_path)
    np.testing.assert_array_equal(columns["x"], [1.0, 2.0, 3.0])
    assert summary["status"] == "running" and summary["rows"] == 3


def test_reader_drops_a_cut_last_line(tmp_path):
    (tmp_path / "results.csv").write_text("time_s,x\n0,1\n0.005,2\n0.01,")
    columns, summary = read_results(tmp_path)
    np.testing.assert_array_equal(columns["x"], [1.0, 2.0])
    assert summary["status"] == "unknown"
    assert "incomplete" in summary["warnings"][0]
    with pytest.raises(FileNotFoundError):
        read_results(tmp_path / "absent")


# ----------------------------------------------------------------------------- plots


def synthetic_run(n_wheelsets, kbtnh, n=60):
    """Results of the shape of results.csv: flange contact on the right wheels only."""
    t = np.linspace(0.0, 3.0, n)
    cols = {"time_s": t}
    for ws in range(1, n_wheelsets + 1):
        cols[f"ws{ws}_s_m"] = 18.3 * t - 2.0 * ws
        cols[f"ws{ws}_y_m"] = -2e-3 * np.exp(-t) * np.cos(4 * t)
        for side in ("left", "right"):
            for zone in ("tread", "flange"):
                stem = f"ws{ws}_{side}_{zone}"
                on = (zone == "tread") | ((side == "right") & (t > 1.0))
                cols[f"{stem}_N_N"] = np.where(on, 1.1e4 + 500 * np.sin(9 * t), 0.0)
                u = 0.010 if zone == "tread" else -0.038
                cols[f"{stem}_wheel_u_m"] = np.where(on, u + 1e-3 * np.sin(t), 0.0)
                if kbtnh:
                    for name in ("g", "psi", "nu", "alpha", "chi"):
                        cols[f"{stem}_{name}"] = np.where(on, 5.0 + np.sin(t), 0.0)
    return cols


def is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000


def test_plots_of_a_curving_vehicle(tmp_path):
    summary = {"method": "nonhertz", "scenario": {
        "curve_radius_m": -300.0, "curve_start_m": 10.0, "curve_end_m": 40.0,
        "total_mass_kg": 19560.0, "gravity_m_s2": 9.81}}
    paths = plot_results(synthetic_run(4, kbtnh=True), summary, tmp_path / "plots")
    # A curve to the right (R < 0): the outer wheel is the left one.
    assert [p.name for p in paths] == [
        "normal_force_ws1_left_tread.png", "lateral_ws1.png", "contact_points_ws1_left.png",
        "flange_normal_force.png", "kbtnh_inputs_ws1_left_flange.png"]
    assert all(is_png(p) for p in paths)


def test_plots_on_tangent_track_pick_the_flanging_wheel(tmp_path):
    paths = plot_results(synthetic_run(1, kbtnh=False), {"method": "hertz"}, tmp_path)
    assert [p.name for p in paths] == [
        "normal_force_ws1_left_tread.png", "lateral_ws1.png", "contact_points_ws1_right.png",
        "flange_normal_force.png"]  # no KBTNH inputs for hertz
    assert plot_results({"time_s": np.empty(0)}, {}, tmp_path / "empty") == []
    with pytest.raises(ValueError, match="time_s"):
        plot_results({"ws1_y_m": np.zeros(3)}, {}, tmp_path)
    assert not os.path.exists(tmp_path / "kbtnh_inputs_ws1_right_flange.png")
