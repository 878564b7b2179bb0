"""The chunked simulation: one compilation for every chunk, results kept and status set on
interruption and on solver failure, and the columns of results.csv."""

import dataclasses
import logging

import numpy as np
import pytest

from wheelrail_jax.simulate import load_scenario, read_results, simulate


# One worker runs this module and the demo test, so that the wheelset chunk function they
# share (same scenario structure and solver settings) is compiled once (`--dist loadgroup`).
pytestmark = pytest.mark.xdist_group("wheelset-simulation")


@pytest.fixture(scope="module")
def short():
    """The paper's wheelset scenario cut to 0.06 s in three chunks (landing at ~0.02 s)."""
    sc = load_scenario("wheelset_tangent")
    return dataclasses.replace(sc, duration_s=0.06,
                               solver=dataclasses.replace(sc.solver, chunk_s=0.02))


def test_chunks_compile_once_and_columns(short, tmp_path, caplog):
    import jax

    jax.config.update("jax_log_compiles", True)
    try:
        with caplog.at_level(logging.WARNING):
            res = simulate(short, out_dir=tmp_path, progress=False)
    finally:
        jax.config.update("jax_log_compiles", False)
    assert res.status == "completed"
    # At most one compilation request for all three chunks (served by XLA or by the
    # persistent cache; none when the demo test in this worker compiled it already).
    chunk_compiles = [r for r in caplog.records if r.getMessage().startswith("Compiling jit(chunk)")]
    assert len(chunk_compiles) <= 1
    t = res.columns["time_s"]
    np.testing.assert_allclose(t, np.arange(13) * 0.005, atol=1e-12)
    expected = ["time_s", "ws1_s_m", "ws1_y_m", "ws1_z_m", "ws1_roll_rad", "ws1_yaw_rad"]
    for side in ("left", "right"):
        for zone in ("tread", "flange"):
            expected += [f"ws1_{side}_{zone}_{q}" for q in
                         ("N_N", "Fy_N", "Fz_N", "wheel_u_m", "xi", "eta", "phi_per_m")]
    assert list(res.columns) == expected
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header == expected
    # The wheelset falls freely until it lands: z(t) = z0 - g t^2 / 2 before contact.
    free = res.columns["ws1_left_tread_N_N"] == 0
    free &= res.columns["ws1_right_tread_N_N"] == 0
    free[np.argmax(~free):] = False
    z = res.columns["ws1_z_m"][free]
    np.testing.assert_allclose(z, short.initial.lift_m - 0.5 * 9.81 * t[free] ** 2, atol=1e-9)
    assert res.columns["ws1_left_tread_N_N"][-1] > 1000.0
    s = res.summary
    assert s["steps_accepted"] > 0 and s["rhs_evaluations"] >= 6 * s["steps_accepted"]
    assert s["scenario"]["total_mass_kg"] == 1109.0


def test_interrupted_run_keeps_its_rows(short, tmp_path, monkeypatch):
    from wheelrail_jax.simulate import _output

    calls = {"n": 0}
    original = _output.ResultsWriter.append

    def append(self, block):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return original(self, block)

    monkeypatch.setattr(_output.ResultsWriter, "append", append)
    res = simulate(short, out_dir=tmp_path, progress=False)
    assert res.status == "interrupted"
    assert "Ctrl-C" in res.summary["reason"]
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 + 4  # header and the first two chunks of 4 samples
    columns, summary = read_results(tmp_path)
    assert summary["status"] == "interrupted"
    np.testing.assert_allclose(columns["time_s"], res.columns["time_s"])


@pytest.mark.slow  # another chunk function (max_steps is static): minutes of compilation
def test_failed_solver_keeps_rows_and_says_why(short, tmp_path):
    sc = dataclasses.replace(short, solver=dataclasses.replace(short.solver, max_steps_per_chunk=30))
    res = simulate(sc, progress=False, out_dir=tmp_path)
    assert res.status == "failed"
    assert "steps" in res.summary["reason"]
    assert res.summary["stopped_at_s"] is not None
    assert np.all(np.isfinite(res.columns["ws1_z_m"]))
